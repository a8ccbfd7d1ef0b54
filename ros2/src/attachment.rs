//! The attachment rmw_zenoh_cpp puts on every sample it publishes: the publisher's
//! sequence number, the source timestamp (ns since the Unix epoch) and the publisher's
//! 16-byte GID, in Zenoh's own serialization (`zenoh-ext`).

use zenoh::bytes::ZBytes;
use zenoh_ext::{ZDeserializeError, ZDeserializer, ZSerializer};

/// The size of a GID in ROS 2 (`RMW_GID_STORAGE_SIZE`).
pub const GID_BYTES: usize = 16;

/// What rides along with a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    pub sequence_number: i64,
    pub source_timestamp: i64,
    pub source_gid: [u8; GID_BYTES],
}

impl Attachment {
    /// As Zenoh serializes it: two `i64`, then the GID (its length, then its bytes).
    pub fn to_zbytes(&self) -> ZBytes {
        let mut s = ZSerializer::new();
        s.serialize(self.sequence_number);
        s.serialize(self.source_timestamp);
        s.serialize(self.source_gid);
        s.finish()
    }

    /// Read back from what a sample carries.
    pub fn from_zbytes(bytes: &ZBytes) -> Result<Self, ZDeserializeError> {
        let mut d = ZDeserializer::new(bytes);
        Ok(Self {
            sequence_number: d.deserialize()?,
            source_timestamp: d.deserialize()?,
            source_gid: d.deserialize()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The layout the Python SDK reads: u64 LE, u64 LE, a one-byte length 16, the GID.
    #[test]
    fn an_attachment_is_two_longs_and_a_sized_gid() {
        let a = Attachment {
            sequence_number: 5,
            source_timestamp: 1_700_000_000_000_000_000,
            source_gid: [7; GID_BYTES],
        };
        let z = a.to_zbytes();
        let b = z.to_bytes();
        assert_eq!(b.len(), 8 + 8 + 1 + GID_BYTES);
        assert_eq!(&b[..8], &5i64.to_le_bytes());
        assert_eq!(&b[8..16], &a.source_timestamp.to_le_bytes());
        assert_eq!(b[16], GID_BYTES as u8);
        assert_eq!(Attachment::from_zbytes(&z).unwrap(), a);
    }
}
