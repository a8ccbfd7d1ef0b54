//! CDR as rmw_zenoh_cpp sends it: the 4-byte encapsulation header (representation
//! `CDR_LE` or `CDR_BE`, options 0) then the message in plain CDR, written and read by
//! `cdr-encoding` (alignment counts from after the header, as CDR wants).

use byteorder::{BigEndian, LittleEndian};
use serde::{de::DeserializeOwned, Serialize};

/// Plain CDR, little-endian: what ROS 2 sends from x86 and ARM alike.
const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// Plain CDR, big-endian: read, never written.
const CDR_BE: [u8; 2] = [0x00, 0x00];

/// Why bytes are not the message they were taken for.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    #[error("{0} bytes: shorter than CDR's 4-byte encapsulation header")]
    Short(usize),
    #[error("encapsulation {0:02x?} is not plain CDR (00 00 or 00 01): XCDR2 is not read")]
    Encapsulation([u8; 2]),
    #[error("CDR: {0}")]
    Body(#[from] cdr_encoding::Error),
}

/// `msg` with its encapsulation header, little-endian.
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>, CdrError> {
    let body = cdr_encoding::to_vec::<T, LittleEndian>(msg)?;
    let mut bytes = Vec::with_capacity(4 + body.len());
    bytes.extend_from_slice(&CDR_LE);
    bytes.extend_from_slice(&body);
    Ok(bytes)
}

/// The message in `bytes`, of either byte order.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CdrError> {
    if bytes.len() < 4 {
        return Err(CdrError::Short(bytes.len()));
    }
    let (head, body) = bytes.split_at(4);
    let (msg, _) = match [head[0], head[1]] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<T, LittleEndian>(body)?,
        r if r == CDR_BE => cdr_encoding::from_bytes::<T, BigEndian>(body)?,
        other => return Err(CdrError::Encapsulation(other)),
    };
    Ok(msg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Header, Pose, PoseStamped, Quaternion, Time, Twist, Vector3};

    /// geometry_msgs/Twist (1, 0, 0; 0, 0, 0.5): the header, then six doubles, no padding
    /// (8-aligned from the body's start).
    #[test]
    fn a_twist_is_its_header_and_six_doubles() {
        let t = Twist {
            linear: Vector3 {
                x: 1.0,
                ..Default::default()
            },
            angular: Vector3 {
                z: 0.5,
                ..Default::default()
            },
        };
        let b = encode(&t).unwrap();
        assert_eq!(b.len(), 4 + 48);
        assert_eq!(&b[..4], &CDR_LE);
        assert_eq!(&b[4..12], &1.0f64.to_le_bytes());
        assert_eq!(&b[44..52], &0.5f64.to_le_bytes());
        assert_eq!(decode::<Twist>(&b).unwrap(), t);
    }

    /// A header's string is a u32 length with its NUL, then the pose's doubles from the
    /// next multiple of 8.
    #[test]
    fn a_pose_stamped_pads_after_its_frame_id() {
        let p = PoseStamped {
            header: Header {
                stamp: Time { sec: 7, nanosec: 9 },
                frame_id: "map".into(),
            },
            pose: Pose {
                orientation: Quaternion::from_yaw(1.0),
                ..Default::default()
            },
        };
        let b = encode(&p).unwrap();
        // sec, nanosec, len = 4, "map\0" -> 16 bytes, already 8-aligned; 7 doubles.
        assert_eq!(&b[12..16], &4u32.to_le_bytes());
        assert_eq!(&b[16..20], b"map\0");
        assert_eq!(b.len(), 4 + 16 + 56);
        assert_eq!(decode::<PoseStamped>(&b).unwrap(), p);
    }

    #[test]
    fn bytes_that_are_not_plain_cdr_are_refused() {
        assert!(matches!(decode::<Twist>(&[0, 1]), Err(CdrError::Short(2))));
        let mut b = encode(&Twist::default()).unwrap();
        b[1] = 0x07;
        assert!(matches!(
            decode::<Twist>(&b),
            Err(CdrError::Encapsulation([0, 7]))
        ));
        assert!(decode::<Twist>(&b[..20].iter().map(|_| 0).collect::<Vec<u8>>()).is_err());
    }
}
