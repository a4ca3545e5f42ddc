//! Truncated and corrupted files: the reader returns an error naming the file, or (for damage
//! in bytes that carry no message data) exactly the original messages, and never panics.
//! Runs a few hundred opens of a ~9 kB bag (under a second in a debug build).

use std::path::Path;

use guider_bag::{BagError, BagReader, WriterOptions};

use crate::samples::*;

/// (topic, log time, payload) of every message, or the first error.
fn read_all(path: &Path, recover: bool) -> Result<Vec<(String, u64, Vec<u8>)>, BagError> {
    let bag = if recover {
        BagReader::open_recovering(path)?
    } else {
        BagReader::open(path)?
    };
    bag.all_messages()
        .map(|m| m.map(|m| (m.topic, m.log_time_ns, m.data)))
        .collect()
}

fn small_bag(path: &Path) {
    let mut w = guider_bag::BagWriter::create_with(
        path,
        WriterOptions {
            chunk_size_bytes: 700,
            ..Default::default()
        },
    )
    .unwrap();
    w.write("/map", 0, &occupancy_grid()).unwrap();
    for i in 0..6u64 {
        w.write("/odom", i * 50_000_000, &odometry(i as f64))
            .unwrap();
        w.write("/tf", i * 50_000_000, &tf_message()).unwrap();
        w.write("/tcp", i * 50_000_000 + 1, &pose_stamped(i as f64 * 0.1))
            .unwrap();
    }
    w.write("/camera/color/image_raw", 60_000_000, &image_rgb8())
        .unwrap();
    w.write(
        "/guider/events",
        70_000_000,
        &label("{\"event\":\"scan_end\"}"),
    )
    .unwrap();
    w.finish().unwrap();
}

#[test]
fn truncated_files_are_errors_or_recover_a_prefix() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.mcap");
    small_bag(&path);
    let bytes = std::fs::read(&path).unwrap();
    let original = read_all(&path, false).unwrap();
    assert_eq!(original.len(), 21);
    let cut_path = dir.path().join("cut.mcap");
    let mut cuts: Vec<usize> = (0..bytes.len()).step_by(37).collect();
    cuts.extend(bytes.len().saturating_sub(64)..bytes.len());
    let mut recovered_some = 0;
    for cut in cuts {
        std::fs::write(&cut_path, &bytes[..cut]).unwrap();
        let strict = read_all(&cut_path, false);
        let err = strict.expect_err(&format!("cut at {cut} of {} read as complete", bytes.len()));
        assert!(err.to_string().contains("cut.mcap"), "cut {cut}: {err}");
        // Recovery: a subset of the original messages (complete chunks before the cut), or an
        // error for a file too short to be MCAP at all.
        match read_all(&cut_path, true) {
            Ok(msgs) => {
                for m in &msgs {
                    assert!(
                        original.contains(m),
                        "cut {cut}: recovered a message not written"
                    );
                }
                if !msgs.is_empty() {
                    recovered_some += 1;
                }
            }
            Err(e) => assert!(
                cut < 8 || e.to_string().contains("cut.mcap"),
                "cut {cut}: {e}"
            ),
        }
    }
    assert!(
        recovered_some > 10,
        "recovery found messages in only {recovered_some} cuts"
    );
    // Cutting just the end magic keeps every message for recovery.
    std::fs::write(&cut_path, &bytes[..bytes.len() - 8]).unwrap();
    assert_eq!(read_all(&cut_path, true).unwrap().len(), original.len());
    let bag = BagReader::open_recovering(&cut_path).unwrap();
    assert_eq!(bag.warnings().len(), 1);
    assert!(
        bag.warnings()[0].contains("truncated"),
        "{:?}",
        bag.warnings()
    );
}

#[test]
fn flipped_bytes_give_errors_or_the_original_messages() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.mcap");
    small_bag(&path);
    let bytes = std::fs::read(&path).unwrap();
    let original = read_all(&path, false).unwrap();
    let bad_path = dir.path().join("flip.mcap");
    let (mut errors, mut same) = (0, 0);
    // Every 13th byte of the data section, every 5th of the summary, every byte of the last 80
    // (statistics, summary offsets, footer, magic); low and high bit alternately.
    let summary_start = mcap::read::footer(&bytes).unwrap().summary_start as usize;
    let tail = bytes.len() - 80;
    let mut positions: Vec<usize> = (0..summary_start).step_by(13).collect();
    positions.extend((summary_start..tail).step_by(5));
    positions.extend(tail..bytes.len());
    for (i, pos) in positions.into_iter().enumerate() {
        {
            let mask = if i % 2 == 0 { 0x01u8 } else { 0x80 };
            let mut damaged = bytes.clone();
            damaged[pos] ^= mask;
            std::fs::write(&bad_path, &damaged).unwrap();
            match read_all(&bad_path, false) {
                Ok(msgs) => {
                    // Undetectable damage may only touch bytes no message depends on.
                    assert_eq!(msgs, original, "flip {mask:#x} at {pos} changed messages");
                    same += 1;
                }
                Err(e) => {
                    assert!(e.to_string().contains("flip.mcap"), "flip at {pos}: {e}");
                    errors += 1;
                }
            }
        }
    }
    assert!(errors > same, "{errors} errors, {same} unchanged reads");
}

#[test]
fn not_an_mcap_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.mcap");
    std::fs::write(&p, b"").unwrap();
    let e = BagReader::open(&p).unwrap_err().to_string();
    assert!(e.contains("x.mcap") && e.contains("only 0 bytes"), "{e}");
    std::fs::write(&p, b"#ROSBAG V2.0\nsome ros1 bag").unwrap();
    let e = BagReader::open(&p).unwrap_err().to_string();
    assert!(e.contains("bad magic"), "{e}");
    let e = BagReader::open(dir.path().join("absent.mcap"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("absent.mcap") && e.contains("open"), "{e}");
}

/// Found by fuzzing (`fuzz/crashes/mcap/chunk_record_length_2e56`, docs/reliability.md): a record
/// inside a compressed chunk whose length field says 2^56 bytes made mcap's `ChunkReader`
/// allocate that much and abort the process. Now the chunk's records are read with a length limit.
#[test]
fn huge_record_length_inside_a_compressed_chunk_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.mcap");
    std::fs::write(
        &path,
        include_bytes!("../../../fuzz/crashes/mcap/chunk_record_length_2e56"),
    )
    .unwrap();
    let e = read_all(&path, false).unwrap_err().to_string();
    let head = format!("{}: corrupt MCAP file: chunk at byte ", path.display());
    assert!(e.starts_with(&head) && !e.contains('\n'), "{e}");
}
