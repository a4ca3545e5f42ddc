//! Conversions between ROS [`Time`]/[`Duration`] (seconds + nanoseconds) and integer nanoseconds,
//! the time unit of MCAP log times and of guider's clock.
//!
//! `ns = sec * 1_000_000_000 + nanosec`; from nanoseconds, `sec = floor(ns / 1e9)` and
//! `nanosec = ns - sec * 1e9` (always in `0..1e9`, also for negative values).

use crate::error::BagError;
use crate::msgs::builtin_interfaces::{Duration, Time};

const NS_PER_S: i64 = 1_000_000_000;

/// Splits `ns` into `(sec, nanosec)` with floor semantics, or `None` if `sec` leaves `i32`.
fn split(ns: i64) -> Option<(i32, u32)> {
    let sec = ns.div_euclid(NS_PER_S);
    let nanosec = ns.rem_euclid(NS_PER_S);
    Some((i32::try_from(sec).ok()?, u32::try_from(nanosec).ok()?))
}

/// `sec * 1e9 + nanosec`; exact for every `(i32, u32)` pair (at most about 6.5e18 < i64::MAX).
fn join(sec: i32, nanosec: u32) -> i64 {
    i64::from(sec) * NS_PER_S + i64::from(nanosec)
}

fn u64_to_i64(ns: u64) -> Result<i64, BagError> {
    i64::try_from(ns).map_err(|_| BagError::TimeRange {
        value: ns.to_string(),
        reason: "more than i64::MAX",
    })
}

macro_rules! nanos_impl {
    ($ty:ident, $what:literal) => {
        impl $ty {
            #[doc = concat!("The ", $what, " `ns` nanoseconds, normalised (`nanosec < 1e9`).")]
            ///
            /// # Errors
            /// [`BagError::TimeRange`] when the seconds do not fit `i32` (before 1901 or after
            /// 2038 for a time since the epoch).
            pub fn from_nanos(ns: i64) -> Result<Self, BagError> {
                let (sec, nanosec) = split(ns).ok_or(BagError::TimeRange {
                    value: ns.to_string(),
                    reason: "seconds outside i32 (about ±68 years from 0)",
                })?;
                Ok(Self { sec, nanosec })
            }

            #[doc = concat!("The ", $what, " `ns` nanoseconds, from an unsigned (MCAP) count.")]
            ///
            /// # Errors
            /// [`BagError::TimeRange`] when the seconds do not fit `i32`.
            pub fn from_nanos_u64(ns: u64) -> Result<Self, BagError> {
                Self::from_nanos(u64_to_i64(ns)?)
            }

            /// Total nanoseconds, `sec * 1e9 + nanosec` (exact; accepts non-normalised values).
            pub fn as_nanos(&self) -> i64 {
                join(self.sec, self.nanosec)
            }

            /// Total nanoseconds as an unsigned (MCAP) count.
            ///
            /// # Errors
            /// [`BagError::TimeRange`] when the value is negative.
            pub fn as_nanos_u64(&self) -> Result<u64, BagError> {
                let ns = self.as_nanos();
                u64::try_from(ns).map_err(|_| BagError::TimeRange {
                    value: ns.to_string(),
                    reason: "negative, expected at least 0",
                })
            }
        }
    };
}

nanos_impl!(Time, "time");
nanos_impl!(Duration, "duration");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_with_floor_semantics() {
        let t = Time::from_nanos(1_500_000_000).unwrap();
        assert_eq!((t.sec, t.nanosec), (1, 500_000_000));
        let d = Duration::from_nanos(-1_500_000_000).unwrap();
        assert_eq!((d.sec, d.nanosec), (-2, 500_000_000));
        let d = Duration::from_nanos(-1).unwrap();
        assert_eq!((d.sec, d.nanosec), (-1, 999_999_999));
        assert_eq!(d.as_nanos(), -1);
    }

    #[test]
    fn round_trips_at_the_i32_limits() {
        for ns in [
            0,
            1,
            999_999_999,
            i64::from(i32::MAX) * NS_PER_S + 999_999_999,
            i64::from(i32::MIN) * NS_PER_S,
        ] {
            assert_eq!(Time::from_nanos(ns).unwrap().as_nanos(), ns);
        }
        assert!(Time::from_nanos(i64::from(i32::MAX) * NS_PER_S + NS_PER_S).is_err());
        assert!(Time::from_nanos(i64::from(i32::MIN) * NS_PER_S - 1).is_err());
        assert!(Time::from_nanos_u64(u64::MAX).is_err());
    }

    #[test]
    fn unsigned_conversions_reject_negative_values() {
        let t = Time {
            sec: -1,
            nanosec: 0,
        };
        assert!(matches!(t.as_nanos_u64(), Err(BagError::TimeRange { .. })));
        let t = Time { sec: 3, nanosec: 7 };
        assert_eq!(t.as_nanos_u64().unwrap(), 3_000_000_007);
        // A non-normalised nanosec still counts in full.
        assert_eq!(
            Time {
                sec: 1,
                nanosec: 2_000_000_000
            }
            .as_nanos(),
            3_000_000_000
        );
    }
}
