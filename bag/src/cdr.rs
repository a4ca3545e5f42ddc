//! CDR (OMG Common Data Representation, XCDR1 as ROS 2 uses it) encoding and decoding of
//! [`RosMessage`]s, with the 4-byte encapsulation header rosbag2 stores in front of each payload.
//!
//! Layout: `00 01 00 00` (CDR little-endian, options 0), then the fields in declaration order, each
//! primitive aligned to its own size (1, 2, 4 or 8) counted from the first byte *after* the
//! header; strings as a `u32` length that counts a trailing NUL, the bytes and the NUL; sequences
//! as a `u32` element count and the elements; fixed arrays as the elements only.

use byteorder::{BigEndian, LittleEndian};

use crate::error::BagError;
use crate::msgs::RosMessage;

/// The encapsulation header this crate writes: CDR little-endian, no options.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Most trailing bytes a payload may carry after the last field (DDS pads payloads to a multiple
/// of 4 bytes).
const MAX_TRAILING_PADDING: usize = 3;

/// Serialises `msg` as rosbag2 stores it: the header `00 01 00 00`, then little-endian CDR.
///
/// # Errors
/// [`BagError::Cdr`] if the value cannot be represented (only possible for hand-written
/// [`RosMessage`] types with maps or unsized sequences; never for this crate's messages).
///
/// # Example
/// ```
/// use guider_bag::{decode, encode, msgs::std_msgs::String};
/// let bytes = encode(&String { data: "hi".into() }).unwrap();
/// assert_eq!(bytes, [0, 1, 0, 0, 3, 0, 0, 0, b'h', b'i', 0]);
/// assert_eq!(decode::<String>(&bytes).unwrap().data, "hi");
/// ```
pub fn encode<T: RosMessage>(msg: &T) -> Result<Vec<u8>, BagError> {
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(&CDR_LE_HEADER);
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, msg).map_err(|e| BagError::Cdr {
        type_name: T::TYPE.to_string(),
        reason: e.to_string(),
    })?;
    Ok(out)
}

/// Decodes a rosbag2 CDR payload (encapsulation header included) as `T`.
///
/// Accepts CDR little-endian (`00 01`) and big-endian (`00 00`) headers; ignores the two option
/// bytes; allows up to 3 bytes of trailing padding.
///
/// # Errors
/// [`BagError::Cdr`] naming `T::TYPE` when the payload is shorter than its header, has another
/// encapsulation (XCDR2, parameter lists), ends inside a field, holds an invalid bool or UTF-8
/// string, or has more than 3 bytes left after the last field.
pub fn decode<T: RosMessage>(bytes: &[u8]) -> Result<T, BagError> {
    let err = |reason: String| BagError::Cdr {
        type_name: T::TYPE.to_string(),
        reason,
    };
    let Some((header, body)) = bytes.split_first_chunk::<4>() else {
        return Err(err(format!(
            "payload is {} bytes, shorter than the 4-byte encapsulation header",
            bytes.len()
        )));
    };
    let decoded = match (header[0], header[1]) {
        (0x00, 0x01) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (0x00, 0x00) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (a, b) => {
            return Err(err(format!(
                "unsupported encapsulation {a:02x} {b:02x} (expected 00 01 CDR little-endian or \
                 00 00 CDR big-endian)"
            )))
        }
    };
    let (value, consumed) =
        decoded.map_err(|e| err(format!("{e} (payload {} bytes)", bytes.len())))?;
    let trailing = body.len().saturating_sub(consumed);
    if trailing > MAX_TRAILING_PADDING {
        return Err(err(format!(
            "{trailing} bytes left after the last field (payload {} bytes; at most \
             {MAX_TRAILING_PADDING} bytes of padding allowed): wrong type?",
            bytes.len()
        )));
    }
    Ok(value)
}
