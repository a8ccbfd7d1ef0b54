//! `trajectory.csv`: one header line, one row per tick, floats written so they read back
//! bit-exact (Rust's `{}` for f64 is the shortest representation that round-trips).

use std::io::Write;

use crate::tick::TickRecord;

/// The header line for `n` agents (with their headings, for unicycles).
pub fn header(n: usize, unicycles: bool) -> String {
    let mut h = String::from("step,t,target_x,target_y");
    for k in 0..n {
        h.push_str(&format!(",agent{k}_x,agent{k}_y"));
    }
    h.push_str(",alpha_o,s_o,gamma,gamma_minus");
    if unicycles {
        for k in 0..n {
            h.push_str(&format!(",heading{k}"));
        }
    }
    h
}

/// Write one row.
pub fn write_row(out: &mut impl Write, r: &TickRecord) -> std::io::Result<()> {
    write!(out, "{},{},{},{}", r.tick, r.t, r.target.x, r.target.y)?;
    for a in &r.agents {
        write!(out, ",{},{}", a.x, a.y)?;
    }
    write!(
        out,
        ",{},{},{},{}",
        r.alpha_o, r.s_o, r.gamma, r.gamma_minus
    )?;
    for h in &r.headings {
        write!(out, ",{h}")?;
    }
    writeln!(out)
}

/// Cut the file at `path` after its last newline, so that it ends with a whole row (a
/// full disk can leave part of one).
pub fn cut_to_last_row(path: &std::path::Path) -> std::io::Result<()> {
    use std::os::unix::fs::FileExt;
    let file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(path)?;
    let len = file.metadata()?.len();
    let tail_len = len.min(1 << 20);
    let mut tail = vec![0; tail_len as usize];
    file.read_exact_at(&mut tail, len - tail_len)?;
    let keep = tail
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(len - tail_len, |i| len - tail_len + i as u64 + 1);
    file.set_len(keep)
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::Vec2;

    #[test]
    fn a_cut_row_is_cut_off() {
        let path = std::env::temp_dir().join(format!("enclose-cut-{}.csv", std::process::id()));
        std::fs::write(&path, "a,b\n1,2\n3,").unwrap();
        cut_to_last_row(&path).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "a,b\n1,2\n");
        cut_to_last_row(&path).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "a,b\n1,2\n");
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn rows_read_back_bit_exact() {
        let r = TickRecord {
            tick: 7,
            t: 0.07,
            target: Vec2::new(0.1 + 0.2, -1e-300),
            agents: vec![Vec2::new(1.0 / 3.0, 2.0f64.sqrt())],
            alpha_o: std::f64::consts::PI,
            s_o: 0.97,
            gamma: 1e-17,
            gamma_minus: 0.0,
            centroid_distance: 0.0,
            headings: vec![0.25],
        };
        let mut buf = Vec::new();
        write_row(&mut buf, &r).unwrap();
        let line = String::from_utf8(buf).unwrap();
        let fields: Vec<f64> = line.trim().split(',').map(|f| f.parse().unwrap()).collect();
        assert_eq!(fields.len(), header(1, true).split(',').count());
        assert_eq!(fields[2].to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(fields[4].to_bits(), (1.0f64 / 3.0).to_bits());
        assert_eq!(fields[5].to_bits(), 2.0f64.sqrt().to_bits());
    }
}
