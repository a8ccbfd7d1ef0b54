//! A recording its writer did not finish: a monitor killed mid-run leaves `recording.mcap`
//! without its summary and footer, its last record cut short. MCAP's own recovery applies:
//! keep every complete record, drop the torn one, and write a valid end (a data end record,
//! a footer without a summary, the magic), so that stock readers (Python's `mcap`,
//! Foxglove) open what was written. The recorder finishes a chunk at least once a second
//! ([`crate::recording::FLUSH_EVERY`]), so at most that much is lost.

use std::path::{Path, PathBuf};

use mcap::records::op;

/// What a recording's bytes are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Shape {
    /// Finished by its writer: a footer and the magic at its end.
    Finished,
    /// Torn: its complete records end at `complete` of its `total` bytes, and why it ends.
    Torn {
        /// Bytes up to the end of the last complete record of the data section.
        complete: usize,
        /// The file's length.
        total: usize,
        /// Why the next record is not complete.
        why: String,
    },
}

/// Length of a record's framing: its opcode (1 byte) and body length (8 bytes).
const FRAMING: usize = 9;

/// Whether `bytes` (which start with the MCAP magic) end as a finished recording, and if
/// not, where its complete records end.
pub fn shape(bytes: &[u8]) -> Shape {
    if mcap::read::footer(bytes).is_ok() && bytes.ends_with(mcap::MAGIC) {
        return Shape::Finished;
    }
    let mut at = mcap::MAGIC.len();
    let torn = |at: usize, why: String| Shape::Torn {
        complete: at,
        total: bytes.len(),
        why,
    };
    loop {
        let Some(framing) = bytes.get(at..at + FRAMING) else {
            return torn(at, format!("a record's header is cut short at byte {at}"));
        };
        let opcode = framing[0];
        let len = u64::from_le_bytes(framing[1..].try_into().expect("8 bytes"));
        let end = usize::try_from(len)
            .ok()
            .and_then(|len| (at + FRAMING).checked_add(len))
            .filter(|&end| end <= bytes.len());
        let Some(end) = end else {
            return torn(
                at,
                format!("the record at byte {at} claims {len} bytes, more than the file holds"),
            );
        };
        if opcode == op::DATA_END || opcode == op::FOOTER {
            // The data section ended; the summary after it is what is torn.
            return torn(at, format!("the summary after byte {at} is cut short"));
        }
        if let Err(e) = mcap::read::parse_record(opcode, &bytes[at + FRAMING..end]) {
            return torn(at, format!("the record at byte {at} is not readable: {e}"));
        }
        at = end;
    }
}

/// The bytes of `bytes` up to `complete` with a valid end: a data end record (CRC 0: not
/// computed), a footer with no summary, and the magic.
pub fn repaired(bytes: &[u8], complete: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(complete + 64);
    out.extend_from_slice(&bytes[..complete]);
    out.push(op::DATA_END);
    out.extend_from_slice(&4u64.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.push(op::FOOTER);
    out.extend_from_slice(&20u64.to_le_bytes());
    out.extend_from_slice(&0u64.to_le_bytes()); // summary start: none
    out.extend_from_slice(&0u64.to_le_bytes()); // summary offset start: none
    out.extend_from_slice(&0u32.to_le_bytes()); // summary CRC: none
    out.extend_from_slice(mcap::MAGIC);
    out
}

/// Put `fixed` (the [`repaired`] bytes of the torn recording at `path`) in its place: the torn
/// original is kept as `<path>.torn`, which is returned.
pub fn replace_with_repaired(path: &Path, fixed: &[u8]) -> std::io::Result<PathBuf> {
    let beside = |suffix: &str| {
        let mut p = path.as_os_str().to_owned();
        p.push(suffix);
        PathBuf::from(p)
    };
    let (torn, tmp) = (beside(".torn"), beside(".repairing"));
    std::fs::write(&tmp, fixed)?;
    std::fs::rename(path, &torn)?;
    std::fs::rename(&tmp, path)?;
    Ok(torn)
}

/// A recording a monitor finds where it is to write its own (a monitor before it in the same
/// run, killed or restarted): moved to `recording.part-N.mcap` (the first free N from 1),
/// repaired on the way if it is torn, so that the successor's file does not overwrite it.
/// Returns where it went and whether it was torn (why).
pub fn set_aside(path: &Path) -> std::io::Result<Option<(PathBuf, Option<String>)>> {
    // A regular file only: not a device or a link to one, which would read forever.
    if !std::fs::symlink_metadata(path).is_ok_and(|m| m.is_file()) {
        return Ok(None);
    }
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    let part = (1..)
        .map(|n| path.with_file_name(format!("{stem}.part-{n}.mcap")))
        .find(|p| !p.exists())
        .expect("a free part number");
    let bytes = std::fs::read(path)?;
    match shape(&bytes) {
        Shape::Finished => {
            std::fs::rename(path, &part)?;
            Ok(Some((part, None)))
        }
        Shape::Torn { complete, why, .. } => {
            std::fs::write(&part, repaired(&bytes, complete))?;
            std::fs::remove_file(path)?;
            Ok(Some((part, Some(why))))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn messages(bytes: &[u8]) -> usize {
        mcap::MessageStream::new(bytes)
            .unwrap()
            .try_fold(0, |n, m| m.map(|_| n + 1))
            .unwrap()
    }

    #[test]
    fn a_finished_recording_is_left_alone() {
        let bytes = written(35);
        assert_eq!(shape(&bytes), Shape::Finished);
        assert_eq!(messages(&bytes), 35);
    }

    /// Cut anywhere, a recording keeps every chunk finished before the cut, and stock
    /// reading of the repaired bytes gets exactly those messages.
    #[test]
    fn a_recording_cut_anywhere_keeps_its_complete_chunks() {
        let bytes = written(35);
        let mut before = 0;
        for cut in (mcap::MAGIC.len()..bytes.len() - 1).step_by(37) {
            let torn = &bytes[..cut];
            let Shape::Torn { complete, .. } = shape(torn) else {
                panic!("a cut at {cut} read as finished");
            };
            assert!(complete <= cut);
            let n = messages(&repaired(torn, complete));
            // Whole chunks of 10 (the last holds 5), never fewer for a later cut.
            assert!(
                [0, 10, 20, 30, 35].contains(&n) && n >= before,
                "cut {cut}: {n}"
            );
            before = n;
        }
        assert_eq!(before, 35);
    }

    fn written(n: usize) -> Vec<u8> {
        let mut cursor = std::io::Cursor::new(Vec::new());
        {
            let mut w = mcap::Writer::new(&mut cursor).unwrap();
            let channel = w.add_channel(0, "t", "raw", &BTreeMap::new()).unwrap();
            for i in 0..n {
                let header = mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: i as u32,
                    log_time: i as u64,
                    publish_time: i as u64,
                };
                w.write_to_known_channel(&header, &[i as u8; 100]).unwrap();
                if i % 10 == 9 {
                    w.flush().unwrap();
                }
            }
            w.finish().unwrap();
        }
        cursor.into_inner()
    }
}
