//! CDR bytes derived by hand from the alignment rules, and decoding errors.
//!
//! Rules (XCDR1, little-endian): a 4-byte encapsulation header `00 01 00 00`, then each
//! primitive aligned to its size counted from the first byte after the header; a string is a
//! u32 length including the NUL, the bytes, the NUL; fixed arrays have no length prefix.

use guider_bag::msgs::builtin_interfaces::Time;
use guider_bag::msgs::geometry_msgs::*;
use guider_bag::msgs::nav_msgs::Odometry;
use guider_bag::msgs::std_msgs::{Header, String as RosString};
use guider_bag::{decode, encode, BagError};

/// Little builder for expected bytes; `pad` writes explicit zero padding.
#[derive(Default)]
struct Bytes(Vec<u8>);
impl Bytes {
    fn u32(mut self, v: u32) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn i32(mut self, v: i32) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn f64(mut self, v: f64) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn raw(mut self, v: &[u8]) -> Self {
        self.0.extend_from_slice(v);
        self
    }
    fn pad(mut self, n: usize) -> Self {
        self.0.extend(std::iter::repeat_n(0, n));
        self
    }
    /// The payload offset (after the 4-byte header) the next byte is written at.
    fn at(&self) -> usize {
        self.0.len() - 4
    }
}

#[test]
fn string_bytes() {
    // payload 0: u32 len 6 ("guide" + NUL), 4..10: bytes + NUL. 14 bytes in all.
    let expected = Bytes::default().raw(&[0, 1, 0, 0]).u32(6).raw(b"guide\0").0;
    let msg = RosString {
        data: "guide".into(),
    };
    assert_eq!(encode(&msg).unwrap(), expected);
    assert_eq!(decode::<RosString>(&expected).unwrap(), msg);
}

#[test]
fn header_bytes() {
    // payload 0: sec i32; 4: nanosec u32; 8: u32 len 4 ("map" + NUL); 12..16: "map\0".
    let expected = Bytes::default()
        .raw(&[0, 1, 0, 0])
        .i32(-3)
        .u32(7)
        .u32(4)
        .raw(b"map\0")
        .0;
    let msg = Header {
        stamp: Time {
            sec: -3,
            nanosec: 7,
        },
        frame_id: "map".into(),
    };
    assert_eq!(encode(&msg).unwrap(), expected);
    assert_eq!(expected.len(), 20);
    assert_eq!(decode::<Header>(&expected).unwrap(), msg);
}

#[test]
fn odometry_bytes() {
    // payload  0: header.stamp.sec, 4: nanosec, 8: len 5, 12..17 "odom\0",
    //         17: pad 3 to align the next u32 to 20, 20: len 10, 24..34 "base_link\0",
    //         34: pad 6 to align the first f64 to 40,
    //         40..96: position x y z, orientation x y z w (7 × 8),
    //         96..384: pose covariance (36 × 8), 384..432: twist linear, angular (6 × 8),
    //        432..720: twist covariance. 720 payload + 4 header bytes.
    let mut pose_cov = [0.0; 36];
    pose_cov[0] = 0.5;
    pose_cov[35] = 0.75;
    let mut twist_cov = [0.0; 36];
    twist_cov[7] = -1.0;
    let msg = Odometry {
        header: Header {
            stamp: Time {
                sec: 10,
                nanosec: 500,
            },
            frame_id: "odom".into(),
        },
        child_frame_id: "base_link".into(),
        pose: PoseWithCovariance {
            pose: Pose {
                position: Point {
                    x: 1.0,
                    y: 2.0,
                    z: 3.0,
                },
                orientation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                },
            },
            covariance: pose_cov,
        },
        twist: TwistWithCovariance {
            twist: Twist {
                linear: Vector3 {
                    x: 0.25,
                    y: 0.0,
                    z: 0.0,
                },
                angular: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: 0.125,
                },
            },
            covariance: twist_cov,
        },
    };
    let mut b = Bytes::default()
        .raw(&[0, 1, 0, 0])
        .i32(10)
        .u32(500)
        .u32(5)
        .raw(b"odom\0");
    assert_eq!(b.at(), 17);
    b = b.pad(3).u32(10).raw(b"base_link\0");
    assert_eq!(b.at(), 34);
    b = b.pad(6);
    assert_eq!(b.at(), 40);
    for v in [1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0] {
        b = b.f64(v);
    }
    for v in pose_cov {
        b = b.f64(v);
    }
    assert_eq!(b.at(), 384);
    for v in [0.25, 0.0, 0.0, 0.0, 0.0, 0.125] {
        b = b.f64(v);
    }
    for v in twist_cov {
        b = b.f64(v);
    }
    assert_eq!(b.at(), 720);
    let expected = b.0;
    assert_eq!(encode(&msg).unwrap(), expected);
    assert_eq!(decode::<Odometry>(&expected).unwrap(), msg);
}

#[test]
fn big_endian_payloads_decode() {
    // CDR big-endian header 00 00; the same Header as above in big-endian.
    let mut bytes = vec![0, 0, 0, 0];
    bytes.extend_from_slice(&(-3i32).to_be_bytes());
    bytes.extend_from_slice(&7u32.to_be_bytes());
    bytes.extend_from_slice(&4u32.to_be_bytes());
    bytes.extend_from_slice(b"map\0");
    let h = decode::<Header>(&bytes).unwrap();
    assert_eq!(
        (h.stamp.sec, h.stamp.nanosec, h.frame_id.as_str()),
        (-3, 7, "map")
    );
}

#[test]
fn up_to_three_padding_bytes_are_accepted_and_more_are_not() {
    let mut bytes = encode(&RosString { data: "a".into() }).unwrap(); // 4 + 4 + 2 = 10 bytes
    bytes.extend_from_slice(&[0, 0]);
    assert_eq!(decode::<RosString>(&bytes).unwrap().data, "a");
    bytes.extend_from_slice(&[0, 0]);
    let err = decode::<RosString>(&bytes).unwrap_err().to_string();
    assert!(
        err.contains("4 bytes left") && err.contains("std_msgs/msg/String"),
        "{err}"
    );
}

#[test]
fn every_truncation_of_an_odometry_is_an_error() {
    let bytes = encode(&crate::samples::odometry(1.0)).unwrap();
    for cut in 0..bytes.len() {
        let r = decode::<Odometry>(&bytes[..cut]);
        assert!(
            matches!(r, Err(BagError::Cdr { .. })),
            "cut at {cut}: {r:?}"
        );
    }
}

#[test]
fn bad_headers_are_named() {
    let err = decode::<Header>(&[0, 1]).unwrap_err().to_string();
    assert!(
        err.contains("shorter than the 4-byte encapsulation header"),
        "{err}"
    );
    let mut bytes = encode(&Header::default()).unwrap();
    bytes[1] = 0x07; // XCDR2 little-endian
    let err = decode::<Header>(&bytes).unwrap_err().to_string();
    assert!(err.contains("unsupported encapsulation 00 07"), "{err}");
}

#[test]
fn invalid_utf8_and_bools_are_errors() {
    let mut bytes = encode(&RosString { data: "ab".into() }).unwrap();
    bytes[8] = 0xFF;
    assert!(decode::<RosString>(&bytes).is_err());
    let mut roi = encode(&guider_bag::msgs::sensor_msgs::RegionOfInterest::default()).unwrap();
    *roi.last_mut().unwrap() = 2; // do_rectify must be 0 or 1
    assert!(decode::<guider_bag::msgs::sensor_msgs::RegionOfInterest>(&roi).is_err());
}
