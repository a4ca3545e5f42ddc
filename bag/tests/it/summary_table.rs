//! `summary()` and its table.

use guider_bag::{summary, BagWriter};

use crate::samples::*;

#[test]
fn summary_counts_and_prints_a_table() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.mcap");
    let mut w = BagWriter::create(&path).unwrap();
    let t0 = 1_700_000_000_000_000_000u64;
    for i in 0..21u64 {
        w.write("/odom", t0 + i * 50_000_000, &odometry(0.0))
            .unwrap();
    }
    w.write("/guider/events", t0 + 250_000_000, &label("{}"))
        .unwrap();
    w.finish().unwrap();
    let s = summary(&path).unwrap();
    assert_eq!(
        (s.message_count, s.start_ns, s.end_ns, s.duration_ns()),
        (22, t0, t0 + 1_000_000_000, 1_000_000_000)
    );
    let text = s.to_string();
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines[0].starts_with("bag:") && lines[0].ends_with("s.mcap (1 file)"),
        "{text}"
    );
    assert_eq!(lines[1], "messages:  22 on 2 topics");
    assert_eq!(lines[2], "start:     1700000000.000000000 s");
    assert_eq!(lines[4], "duration:  1.000 s");
    assert_eq!(
        lines[6],
        "topic           type                   count  first (s)  last (s)  rate (Hz)"
    );
    assert_eq!(
        lines[7],
        "/guider/events  std_msgs/msg/String        1      0.250     0.250          -"
    );
    assert_eq!(
        lines[8],
        "/odom           nav_msgs/msg/Odometry     21      0.000     1.000      20.00"
    );
}
