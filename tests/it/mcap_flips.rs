//! Random byte flips in a valid MCAP never make `guider inspect` or `guider replay` panic, die by
//! a signal or hang (issue 17, item 5): each ends within the time limit with exit 0, or exit 2
//! and one `error:` line (after `warning:` lines only).
//!
//! Two valid files are flipped: the simulated trial as guider writes it (zstd chunks with CRCs,
//! so most flips end at a CRC check), and the same messages uncompressed with every CRC field
//! zeroed ("not computed" in the MCAP spec), so that flips reach the record, CDR and image
//! decoders behind the CRCs.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use guider_bag::msgs::{geometry_msgs, nav_msgs, sensor_msgs, std_msgs, tf2_msgs};
use guider_bag::writer::{Compression, WriterOptions};
use guider_bag::{BagReader, BagWriter};
use proptest::prelude::*;

/// Where a flip lands: anywhere, or in the first or last 4 KiB (header, summary, footer and the
/// first records, where most of the structure is).
fn offset(len: usize, region: u8, frac: f64) -> usize {
    let span = len.min(4096);
    match region {
        0 => ((len - 1) as f64 * frac) as usize,
        1 => ((span - 1) as f64 * frac) as usize,
        _ => len - 1 - ((span - 1) as f64 * frac) as usize,
    }
}

/// The fixture trial rewritten without compression and with its CRC fields zeroed.
fn crc_free_trial() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| {
        let f = crate::bad_inputs::fixtures();
        // Beside the trials folder, not in it: the corpus evaluates that folder.
        let path = f.dir.join("uncompressed_no_crc.mcap");
        let bag = BagReader::open(&f.trial_path).unwrap();
        let options = WriterOptions {
            compression: Compression::None,
            ..WriterOptions::default()
        };
        let mut w = BagWriter::create_with(&path, options).unwrap();
        for m in bag.all_messages() {
            let m = m.unwrap();
            let (topic, t) = (m.topic.as_str(), m.log_time_ns);
            match m.type_name.as_str() {
                "nav_msgs/msg/OccupancyGrid" => {
                    w.write(topic, t, &m.decode_as::<nav_msgs::OccupancyGrid>().unwrap())
                }
                "nav_msgs/msg/Odometry" => {
                    w.write(topic, t, &m.decode_as::<nav_msgs::Odometry>().unwrap())
                }
                "tf2_msgs/msg/TFMessage" => {
                    w.write(topic, t, &m.decode_as::<tf2_msgs::TFMessage>().unwrap())
                }
                "geometry_msgs/msg/PoseStamped" => w.write(
                    topic,
                    t,
                    &m.decode_as::<geometry_msgs::PoseStamped>().unwrap(),
                ),
                "sensor_msgs/msg/Image" => {
                    w.write(topic, t, &m.decode_as::<sensor_msgs::Image>().unwrap())
                }
                "sensor_msgs/msg/CameraInfo" => {
                    w.write(topic, t, &m.decode_as::<sensor_msgs::CameraInfo>().unwrap())
                }
                "sensor_msgs/msg/PointCloud2" => w.write(
                    topic,
                    t,
                    &m.decode_as::<sensor_msgs::PointCloud2>().unwrap(),
                ),
                "std_msgs/msg/String" => {
                    w.write(topic, t, &m.decode_as::<std_msgs::String>().unwrap())
                }
                other => panic!("the fixture trial holds a type this test does not copy: {other}"),
            }
            .unwrap();
        }
        w.finish().unwrap();
        let mut bytes = std::fs::read(&path).unwrap();
        zero_crcs(&mut bytes);
        std::fs::write(&path, &bytes).unwrap();
        path
    })
}

/// Zeroes the CRC fields of every chunk, the data-end record and the footer.
fn zero_crcs(b: &mut [u8]) {
    let u64_at = |b: &[u8], i: usize| u64::from_le_bytes(b[i..i + 8].try_into().unwrap());
    let mut i = 8; // after the start magic
    while i + 9 <= b.len() - 8 {
        let (op, len, body) = (b[i], u64_at(b, i + 1) as usize, i + 9);
        let crc = match op {
            0x06 => Some(body + 24), // chunk: start, end, uncompressed size, then its CRC
            0x0F => Some(body),      // data end: the data section's CRC
            0x02 => Some(body + 16), // footer: summary start, summary offset start, then its CRC
            _ => None,
        };
        if let Some(c) = crc {
            b[c..c + 4].fill(0);
        }
        i = body + len;
    }
    assert_eq!(i, b.len() - 8, "the records end at the end magic");
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 32,
        max_shrink_iters: 16,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn mcap_flips(
        crc_free in any::<bool>(),
        flips in prop::collection::vec((0u8..3, 0.0f64..1.0, 1u8..=255), 1..=8),
    ) {
        let valid = if crc_free {
            crc_free_trial().to_path_buf()
        } else {
            crate::bad_inputs::fixtures().trial_path.clone()
        };
        let mut bytes = std::fs::read(&valid).unwrap();
        let len = bytes.len();
        for &(region, frac, mask) in &flips {
            bytes[offset(len, region, frac)] ^= mask;
        }
        let d = crate::tmp();
        let file = d.path().join("flipped.mcap");
        std::fs::write(&file, &bytes).unwrap();
        let file = file.to_str().unwrap().to_string();
        let out = d.path().join("out").to_str().unwrap().to_string();
        let runs: Vec<Vec<String>> = vec![
            vec!["inspect".into(), file.clone()],
            vec!["replay".into(), file.clone(), "--out".into(), out],
        ];
        // Both commands at once: the case takes the longer of the two.
        let results: Vec<_> = std::thread::scope(|s| {
            let handles: Vec<_> = runs
                .iter()
                .map(|args| s.spawn(|| crate::bad_inputs::run_guider(args, d.path())))
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        for (args, r) in runs.iter().zip(&results) {
            let verdict = match r.0 {
                Some(0) if !r.3 && !r.2.contains("panicked") => None,
                _ => crate::bad_inputs::judge(r, 2, &[], false),
            };
            prop_assert!(
                verdict.is_none(),
                "guider {} on {} with flips {:?}: {}",
                args[0],
                valid.display(),
                flips,
                verdict.unwrap()
            );
        }
    }
}

/// The uncompressed, CRC-free copy is itself valid: what the flips start from replays cleanly.
#[test]
fn mcap_flips_crc_free_copy_replays() {
    let path = crc_free_trial();
    let d = crate::tmp();
    let out = d.path().join("out");
    let args: Vec<String> = [
        "replay",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let r = crate::bad_inputs::run_guider(&args, d.path());
    assert_eq!(r.0, Some(0), "{}", r.2);
}
