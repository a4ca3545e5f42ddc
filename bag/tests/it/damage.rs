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

/// Found by fuzzing (`fuzz/crashes/mcap/schema_name_length_4gib`, docs/reliability.md, finding
/// 2): a summary schema whose encoding claims 3157274672 bytes, in a 4.7 kB file, made mcap's
/// record parser reserve that much before reading it (an abort under an address-space limit).
/// Now every length prefix of a record is checked against the record's own bytes first.
#[test]
fn a_string_length_past_its_record_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.mcap");
    std::fs::write(
        &path,
        include_bytes!("../../../fuzz/crashes/mcap/schema_name_length_4gib"),
    )
    .unwrap();
    let e = read_all(&path, false).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "{}: corrupt MCAP file: summary: schema record: encoding length 3157274672 exceeds \
             the 967 bytes left in the record",
            path.display()
        )
    );
}

/// (offset, opcode, body length) of every record between the start magic and the footer.
fn top_records(bytes: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 9 <= bytes.len() - 8 {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        out.push((at, bytes[at], len));
        if bytes[at] == mcap::records::op::FOOTER {
            break;
        }
        at += 9 + len;
    }
    out
}

/// Offsets (in the record body) of the `u32` length prefixes of a header, schema or channel
/// record: its strings, a schema's data, a channel's metadata map.
fn length_prefixes(opcode: u8, body: &[u8]) -> Vec<(usize, &'static str)> {
    let u32_at = |at: usize| u32::from_le_bytes(body[at..at + 4].try_into().unwrap()) as usize;
    let (start, fields): (usize, &[&'static str]) = match opcode {
        mcap::records::op::HEADER => (0, &["profile", "library"]),
        mcap::records::op::SCHEMA => (2, &["name", "encoding", "data"]),
        mcap::records::op::CHANNEL => (4, &["topic", "message_encoding", "metadata"]),
        _ => return Vec::new(),
    };
    let mut at = start;
    let mut out = Vec::new();
    for field in fields {
        out.push((at, *field));
        at += 4 + u32_at(at);
    }
    out
}

/// An unchunked file without summary or index (read by the linear scan), with an attachment.
fn linear_bag(path: &Path) -> Vec<u8> {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .use_chunks(false)
        .emit_summary_records(false)
        .emit_message_indexes(false)
        .emit_chunk_indexes(false)
        .emit_statistics(false)
        .create(file)
        .unwrap();
    let schema = w
        .add_schema("std_msgs/msg/String", "ros2msg", b"string data")
        .unwrap();
    let mut meta = std::collections::BTreeMap::new();
    meta.insert("offered_qos_profiles".to_string(), String::new());
    let ch = w.add_channel(schema, "/s", "cdr", &meta).unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: ch,
        sequence: 0,
        log_time: 10,
        publish_time: 10,
    };
    w.write_to_known_channel(&header, &guider_bag::encode(&label("s0")).unwrap())
        .unwrap();
    w.attach(&mcap::Attachment {
        log_time: 10,
        create_time: 10,
        name: "calib".into(),
        media_type: "text/plain".into(),
        data: std::borrow::Cow::Borrowed(b"k = 1"),
    })
    .unwrap();
    w.finish().unwrap();
    drop(w);
    std::fs::read(path).unwrap()
}

/// `bytes` with its data end record's CRC set to 0 (not checked), so that a change before it is
/// seen by the record reader, not the data section CRC.
fn without_data_crc(mut bytes: Vec<u8>) -> Vec<u8> {
    let (at, _, _) = *top_records(&bytes)
        .iter()
        .find(|(_, op, _)| *op == mcap::records::op::DATA_END)
        .unwrap();
    bytes[at + 9..at + 13].fill(0);
    bytes
}

#[test]
fn each_string_length_past_its_record_is_an_error_in_the_data_section_and_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.mcap");
    // The linear scan of a file without summary: its header, schema and channel records.
    let linear = linear_bag(&dir.path().join("linear.mcap"));
    // The summary of an indexed file: its schemas and channels (the CRC cleared).
    let indexed_path = dir.path().join("indexed.mcap");
    small_bag(&indexed_path);
    let mut indexed = std::fs::read(&indexed_path).unwrap();
    let crc_at = indexed.len() - 8 - 4;
    indexed[crc_at..crc_at + 4].fill(0);
    let summary_start = mcap::read::footer(&indexed).unwrap().summary_start as usize;
    let mut checked = 0;
    for (bytes, section, from) in [
        (without_data_crc(linear), "reading records", 0),
        (indexed, "summary", summary_start),
    ] {
        assert!(read_all(
            &{
                std::fs::write(&bad, &bytes).unwrap();
                bad.clone()
            },
            false
        )
        .is_ok());
        for (at, opcode, len) in top_records(&bytes) {
            if at < from {
                continue;
            }
            let body = at + 9;
            for (prefix, field) in length_prefixes(opcode, &bytes[body..body + len]) {
                let mut damaged = bytes.clone();
                damaged[body + prefix..body + prefix + 4].copy_from_slice(&u32::MAX.to_le_bytes());
                std::fs::write(&bad, &damaged).unwrap();
                let e = read_all(&bad, false).unwrap_err().to_string();
                let expected = format!(
                    "{}: corrupt MCAP file: {section}: {} record: {field} length 4294967295 exceeds",
                    bad.display(),
                    match opcode {
                        mcap::records::op::HEADER => "header",
                        mcap::records::op::SCHEMA => "schema",
                        _ => "channel",
                    }
                );
                assert!(e.starts_with(&expected), "{e}");
                checked += 1;
            }
        }
    }
    // Linear: header 2, schema 3, channel 3; summary: 7 schemas, 7 channels.
    assert!(checked >= 8 + 2 * 3, "{checked} length fields");
}

/// An attachment record too short for its CRC: mcap's parser slices its data up to 4 bytes
/// before the record's end, which there starts after it ends, and panics. The layout check
/// refuses it first.
#[test]
fn an_attachment_without_its_crc_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.mcap");
    let bytes = linear_bag(&dir.path().join("linear.mcap"));
    let (at, _, len) = *top_records(&bytes)
        .iter()
        .find(|(_, op, _)| *op == mcap::records::op::ATTACHMENT)
        .unwrap();
    // Drop the CRC and the data: the record ends just after the data length (set to 0).
    let mut cut = bytes[..at + 9 + len - 4 - 5 - 8].to_vec();
    cut.extend(0u64.to_le_bytes());
    cut[at + 1..at + 9].copy_from_slice(&((len - 9) as u64).to_le_bytes());
    cut.extend_from_slice(&bytes[at + 9 + len..]);
    std::fs::write(&path, without_data_crc(cut)).unwrap();
    let e = read_all(&path, false).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "{}: corrupt MCAP file: reading records: attachment record: ends inside its crc \
             (0 bytes left, 4 needed)",
            path.display()
        )
    );
}

/// Found by fuzzing (`fuzz/crashes/mcap/uncompressed_chunk_record_past_chunk`): a record inside
/// an uncompressed chunk that runs past the chunk's records made mcap's sans-io reader subtract
/// past zero ("attempt to subtract with overflow" with overflow checks on, as in debug and test
/// builds). Now an uncompressed chunk's records are checked to fit it first.
#[test]
fn a_record_running_past_its_uncompressed_chunk_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.mcap");
    std::fs::write(
        &path,
        include_bytes!("../../../fuzz/crashes/mcap/uncompressed_chunk_record_past_chunk"),
    )
    .unwrap();
    let e = read_all(&path, false).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "{}: corrupt MCAP file: reading records: chunk record: the record at byte 0 of its \
             records takes 12345 bytes (opcode and length included), past the 12336 bytes left",
            path.display()
        )
    );
}
