//! MCAP records read through mcap's sans-io `LinearReader`, each checked against its layout
//! before mcap parses it.
//!
//! mcap parses a record with binrw, whose `count` helper reserves a `Vec` of a string's declared
//! `u32` length before reading it: a damaged length field (a schema encoding claiming
//! 3157274672 bytes, in a 4.7 kB file) made it reserve that much, which aborts under an
//! address-space limit (docs/reliability.md, "Fuzzing", finding 2); and its attachment parser
//! panics on a record too short for its CRC. [`check_record`] walks a record's body along the
//! layout the MCAP specification gives each record kind (<https://mcap.dev/spec>) and checks
//! that every fixed field is there and every length prefix (string, byte array, map, array) fits
//! inside the bytes left; [`read_records`] hands mcap's records on only once they pass it.
//! [`check_chunk_records`] checks that an uncompressed chunk's records fit the chunk, which
//! mcap's sans-io reader assumes.

use std::io::Read;

use mcap::records::op;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

/// A record whose fields do not fit its own bytes.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub(crate) enum LayoutError {
    /// A length prefix claims more bytes than are left.
    #[error("{record} record: {field} length {len} exceeds the {left} bytes left in {within}")]
    TooLong {
        /// The record kind, e.g. `schema`.
        record: &'static str,
        /// The field, e.g. `name`.
        field: &'static str,
        /// The declared length (bytes).
        len: u64,
        /// The bytes left after the length prefix.
        left: usize,
        /// What the bytes are left in: `the record` or a map.
        within: &'static str,
    },
    /// The bytes end inside a fixed-size field or a length prefix.
    #[error("{record} record: ends inside its {field} ({left} bytes left, {need} needed)")]
    Short {
        /// The record kind.
        record: &'static str,
        /// The field.
        field: &'static str,
        /// The bytes left.
        left: usize,
        /// The bytes the field takes.
        need: usize,
    },
    /// A record inside an uncompressed chunk that runs past the chunk's records.
    #[error(
        "chunk record: the record at byte {at} of its records takes {need} bytes (opcode and \
         length included), past the {left} bytes left"
    )]
    PastChunk {
        /// Where the record starts in the chunk's records (bytes).
        at: usize,
        /// The bytes it takes: 9 for a cut opcode and length, else 9 plus its length.
        need: u64,
        /// The bytes left in the chunk's records from `at`.
        left: usize,
    },
    /// A map or array of fixed-size entries whose byte length is not a whole number of entries.
    #[error(
        "{record} record: {field} of {len} bytes is not a whole number of {entry}-byte entries"
    )]
    Ragged {
        /// The record kind.
        record: &'static str,
        /// The field.
        field: &'static str,
        /// The declared length (bytes).
        len: u64,
        /// One entry's size (bytes).
        entry: usize,
    },
}

/// A cursor over a record body (or a map inside one).
struct Fields<'a> {
    /// The bytes not yet walked.
    rest: &'a [u8],
    /// The record kind, for messages.
    record: &'static str,
    /// What the bytes are: `the record` or a map of it.
    within: &'static str,
}

impl<'a> Fields<'a> {
    /// The `n` next bytes (a fixed-size field or a length prefix).
    fn take(&mut self, n: usize, field: &'static str) -> Result<&'a [u8], LayoutError> {
        if self.rest.len() < n {
            return Err(LayoutError::Short {
                record: self.record,
                field,
                left: self.rest.len(),
                need: n,
            });
        }
        let (head, tail) = self.rest.split_at(n);
        self.rest = tail;
        Ok(head)
    }

    /// Skips fixed-size fields of `n` bytes in all.
    fn fixed(&mut self, n: usize, field: &'static str) -> Result<(), LayoutError> {
        self.take(n, field).map(|_| ())
    }

    /// A length prefix of `width` bytes (4 or 8, little-endian), then that many bytes, which
    /// must be left.
    fn prefixed(&mut self, width: usize, field: &'static str) -> Result<&'a [u8], LayoutError> {
        let mut le = [0u8; 8];
        le[..width].copy_from_slice(self.take(width, field)?);
        let len = u64::from_le_bytes(le);
        match usize::try_from(len) {
            Ok(n) if n <= self.rest.len() => self.take(n, field),
            _ => Err(LayoutError::TooLong {
                record: self.record,
                field,
                len,
                left: self.rest.len(),
                within: self.within,
            }),
        }
    }

    /// A string (or byte array) with a `u32` length prefix.
    fn string(&mut self, field: &'static str) -> Result<(), LayoutError> {
        self.prefixed(4, field).map(|_| ())
    }

    /// A byte array with a `u64` length prefix.
    fn bytes_u64(&mut self, field: &'static str) -> Result<(), LayoutError> {
        self.prefixed(8, field).map(|_| ())
    }

    /// A map of string keys to string values: a `u32` byte length, then key and value strings
    /// filling exactly that many bytes.
    fn string_map(&mut self, field: &'static str, within: &'static str) -> Result<(), LayoutError> {
        let mut map = Fields {
            rest: self.prefixed(4, field)?,
            record: self.record,
            within,
        };
        while !map.rest.is_empty() {
            map.string("map key")?;
            map.string("map value")?;
        }
        Ok(())
    }

    /// A map or array of `entry`-byte entries: a `u32` byte length, a whole number of entries.
    fn entries(&mut self, field: &'static str, entry: usize) -> Result<(), LayoutError> {
        let len = self.prefixed(4, field)?.len();
        if len % entry != 0 {
            return Err(LayoutError::Ragged {
                record: self.record,
                field,
                len: len as u64,
                entry,
            });
        }
        Ok(())
    }
}

/// The record kind of `opcode`, as the MCAP specification names it.
fn record_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        _ => "unknown",
    }
}

/// Checks that `body`, the body of a record with `opcode` (after its opcode and length), holds
/// every field the MCAP layout gives that record kind, and that every length prefix fits inside
/// the bytes left. Bytes after the last field are allowed (the specification lets records grow
/// new fields at their end); records of unknown opcodes are not checked (mcap does not parse
/// them).
///
/// # Errors
/// The first field that does not fit, as a [`LayoutError`].
pub(crate) fn check_record(opcode: u8, body: &[u8]) -> Result<(), LayoutError> {
    let mut f = Fields {
        rest: body,
        record: record_name(opcode),
        within: "the record",
    };
    match opcode {
        op::HEADER => {
            f.string("profile")?;
            f.string("library")?;
        }
        // summary_start, summary_offset_start, summary_crc.
        op::FOOTER => f.fixed(8 + 8 + 4, "fields")?,
        op::SCHEMA => {
            f.fixed(2, "id")?;
            f.string("name")?;
            f.string("encoding")?;
            f.string("data")?;
        }
        op::CHANNEL => {
            f.fixed(2 + 2, "id and schema_id")?;
            f.string("topic")?;
            f.string("message_encoding")?;
            f.string_map("metadata", "the metadata map")?;
        }
        // channel_id, sequence, log_time, publish_time; the data is the rest.
        op::MESSAGE => f.fixed(2 + 4 + 8 + 8, "header")?,
        op::CHUNK => {
            // message_start_time, message_end_time, uncompressed_size, uncompressed_crc.
            f.fixed(8 + 8 + 8 + 4, "times, size and CRC")?;
            f.string("compression")?;
            f.bytes_u64("records")?;
        }
        op::MESSAGE_INDEX => {
            f.fixed(2, "channel_id")?;
            // (log_time, offset) pairs.
            f.entries("records", 8 + 8)?;
        }
        op::CHUNK_INDEX => {
            // message_start_time, message_end_time, chunk_start_offset, chunk_length.
            f.fixed(8 * 4, "times and chunk position")?;
            // channel id (u16) to offset (u64).
            f.entries("message_index_offsets", 2 + 8)?;
            f.fixed(8, "message_index_length")?;
            f.string("compression")?;
            f.fixed(8 + 8, "compressed_size and uncompressed_size")?;
        }
        op::ATTACHMENT => {
            f.fixed(8 + 8, "log_time and create_time")?;
            f.string("name")?;
            f.string("media_type")?;
            f.bytes_u64("data")?;
            f.fixed(4, "crc")?;
        }
        op::ATTACHMENT_INDEX => {
            // offset, length, log_time, create_time, data_size.
            f.fixed(8 * 5, "offsets, times and size")?;
            f.string("name")?;
            f.string("media_type")?;
        }
        op::STATISTICS => {
            // message_count, schema_count, channel_count, attachment_count, metadata_count,
            // chunk_count, message_start_time, message_end_time.
            f.fixed(8 + 2 + 4 * 4 + 8 + 8, "counts and times")?;
            // channel id (u16) to message count (u64).
            f.entries("channel_message_counts", 2 + 8)?;
        }
        op::METADATA => {
            f.string("name")?;
            f.string_map("metadata", "the metadata map")?;
        }
        op::METADATA_INDEX => {
            f.fixed(8 + 8, "offset and length")?;
            f.string("name")?;
        }
        // group_opcode, group_start, group_length.
        op::SUMMARY_OFFSET => f.fixed(1 + 8 + 8, "fields")?,
        op::DATA_END => f.fixed(4, "data_section_crc")?,
        _ => {}
    }
    Ok(())
}

/// Checks that `records`, the records field of an uncompressed chunk, is a sequence of whole
/// records: mcap's sans-io reader subtracts each record's length from the chunk's bytes left
/// without checking it, which overflows (a panic with overflow checks on) for a record that runs
/// past the chunk.
///
/// # Errors
/// The first record that does not fit, as [`LayoutError::PastChunk`].
pub(crate) fn check_chunk_records(records: &[u8]) -> Result<(), LayoutError> {
    let mut at = 0;
    while at < records.len() {
        let left = records.len() - at;
        let need = match records.get(at + 1..at + 9) {
            Some(le) => {
                let mut len = [0u8; 8];
                len.copy_from_slice(le);
                u64::from_le_bytes(len).saturating_add(9)
            }
            None => 9,
        };
        match usize::try_from(need) {
            Ok(n) if n <= left => at += n,
            _ => return Err(LayoutError::PastChunk { at, need, left }),
        }
    }
    Ok(())
}

/// Why [`read_records`] stopped.
#[derive(Debug, thiserror::Error)]
pub(crate) enum RecordError {
    /// mcap's reader refused the bytes, or a record failed [`check_record`].
    #[error("{0}")]
    Damaged(String),
    /// Reading the source failed.
    #[error("{0}")]
    Io(std::io::Error),
}

/// Reads the records of `source` with mcap's sans-io [`LinearReader`] set up by `options`, checks
/// each with [`check_record`] and hands its opcode and body to `on_record` (which may parse it
/// with `mcap::parse_record`), in file order.
///
/// # Errors
/// `error` of a [`RecordError`] when mcap's reader or the layout check refuses the bytes or the
/// source cannot be read; any error of `on_record` as it is. Nothing is read after an error.
pub(crate) fn read_records<R: Read, E>(
    mut source: R,
    options: LinearReaderOptions,
    mut on_record: impl FnMut(u8, &[u8]) -> Result<(), E>,
    error: impl Fn(RecordError) -> E,
) -> Result<(), E> {
    let mut reader = LinearReader::new_with_options(options);
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| error(RecordError::Damaged(e.to_string())))? {
            LinearReadEvent::ReadRequest(need) => {
                // `Read` says retry on `Interrupted`; notifying zero bytes would mean EOF.
                let read = loop {
                    match source.read(reader.insert(need)) {
                        Ok(n) => break n,
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                        Err(e) => return Err(error(RecordError::Io(e))),
                    }
                };
                reader.notify_read(read);
            }
            LinearReadEvent::Record { opcode, data } => {
                check_record(opcode, data)
                    .map_err(|e| error(RecordError::Damaged(e.to_string())))?;
                on_record(opcode, data)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `s` with its `u32` length prefix.
    fn string(s: &[u8]) -> Vec<u8> {
        let mut v = (s.len() as u32).to_le_bytes().to_vec();
        v.extend_from_slice(s);
        v
    }

    /// A schema record body: id 1, `name`, `encoding`, `data`.
    fn schema(name: &[u8], encoding: &[u8], data: &[u8]) -> Vec<u8> {
        let mut b = 1u16.to_le_bytes().to_vec();
        b.extend(string(name));
        b.extend(string(encoding));
        b.extend(string(data));
        b
    }

    /// A channel record body: id 1, schema 1, `topic`, `cdr`, the metadata map `map` (its entries
    /// already encoded).
    fn channel(topic: &[u8], map: &[u8]) -> Vec<u8> {
        let mut b = 1u16.to_le_bytes().to_vec();
        b.extend(1u16.to_le_bytes());
        b.extend(string(topic));
        b.extend(string(b"cdr"));
        b.extend(string(map));
        b
    }

    /// A message record body: channel 1, sequence 7, both times 5, `data`.
    fn message(data: &[u8]) -> Vec<u8> {
        let mut b = 1u16.to_le_bytes().to_vec();
        b.extend(7u32.to_le_bytes());
        b.extend(5u64.to_le_bytes());
        b.extend(5u64.to_le_bytes());
        b.extend_from_slice(data);
        b
    }

    /// `body` with the `u32` at byte `at` replaced by `len`.
    fn with_u32(mut body: Vec<u8>, at: usize, len: u32) -> Vec<u8> {
        body[at..at + 4].copy_from_slice(&len.to_le_bytes());
        body
    }

    /// Each record as the mcap crate writes it, and as guider's own writer leaves it.
    fn valid_records() -> Vec<(u8, Vec<u8>)> {
        let mut out = Vec::new();
        let mut buf = Vec::new();
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .create(std::io::Cursor::new(&mut buf))
            .unwrap();
        let schema = w
            .add_schema("std_msgs/msg/String", "ros2msg", b"string data")
            .unwrap();
        let mut meta = std::collections::BTreeMap::new();
        meta.insert(
            "offered_qos_profiles".to_string(),
            "- history: 3".to_string(),
        );
        let ch = w.add_channel(schema, "/a", "cdr", &meta).unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: 0,
                log_time: 1,
                publish_time: 1,
            },
            b"\x00\x01\x00\x00\x02\x00\x00\x00x\x00",
        )
        .unwrap();
        w.attach(&mcap::Attachment {
            log_time: 1,
            create_time: 1,
            name: "calib".into(),
            media_type: "text/plain".into(),
            data: std::borrow::Cow::Borrowed(b"k = 1"),
        })
        .unwrap();
        let mut m = std::collections::BTreeMap::new();
        m.insert("robot".to_string(), "tiago".to_string());
        w.write_metadata(&mcap::records::Metadata {
            name: "trial".into(),
            metadata: m,
        })
        .unwrap();
        w.finish().unwrap();
        drop(w);
        read_records(
            &buf[..],
            LinearReaderOptions::default().with_emit_chunks(true),
            |opcode, body| {
                out.push((opcode, body.to_vec()));
                Ok::<(), RecordError>(())
            },
            |e| e,
        )
        .unwrap();
        out
    }

    #[test]
    fn every_record_mcap_writes_passes() {
        let records = valid_records();
        let mut opcodes: Vec<u8> = records.iter().map(|(o, _)| *o).collect();
        opcodes.sort();
        opcodes.dedup();
        // Header, footer, schema, channel, message (in its chunk), chunk, message index, chunk
        // index, attachment, attachment index, statistics, metadata, metadata index, summary
        // offset, data end.
        for opcode in [
            op::HEADER,
            op::FOOTER,
            op::SCHEMA,
            op::CHANNEL,
            op::CHUNK,
            op::MESSAGE_INDEX,
            op::CHUNK_INDEX,
            op::ATTACHMENT,
            op::ATTACHMENT_INDEX,
            op::STATISTICS,
            op::METADATA,
            op::METADATA_INDEX,
            op::SUMMARY_OFFSET,
            op::DATA_END,
        ] {
            assert!(opcodes.contains(&opcode), "no record {opcode:#04x} written");
        }
        for (opcode, body) in &records {
            assert_eq!(check_record(*opcode, body), Ok(()), "opcode {opcode:#04x}");
        }
    }

    #[test]
    fn hand_built_schema_channel_and_message_pass() {
        let s = schema(
            b"nav_msgs/msg/Odometry",
            b"ros2msg",
            b"std_msgs/Header header",
        );
        assert_eq!(check_record(op::SCHEMA, &s), Ok(()));
        // An empty schema (a schemaless channel's) and trailing bytes of a later version.
        assert_eq!(check_record(op::SCHEMA, &schema(b"", b"", b"")), Ok(()));
        let mut longer = s.clone();
        longer.extend([1, 2, 3]);
        assert_eq!(check_record(op::SCHEMA, &longer), Ok(()));
        let mut map = string(b"offered_qos_profiles");
        map.extend(string(b""));
        assert_eq!(check_record(op::CHANNEL, &channel(b"/odom", &map)), Ok(()));
        assert_eq!(check_record(op::CHANNEL, &channel(b"/odom", b"")), Ok(()));
        assert_eq!(check_record(op::MESSAGE, &message(b"")), Ok(()));
        assert_eq!(check_record(op::MESSAGE, &message(&[0; 100])), Ok(()));
    }

    #[test]
    fn each_oversize_schema_length_fails() {
        // Offsets of the three length prefixes: name, encoding, data.
        let s = schema(b"abc", b"ros2msg", b"xy");
        let name_at = 2;
        let encoding_at = name_at + 4 + 3;
        let data_at = encoding_at + 4 + 7;
        for (at, field, left) in [
            (name_at, "name", s.len() - name_at - 4),
            (encoding_at, "encoding", s.len() - encoding_at - 4),
            (data_at, "data", 2),
        ] {
            for len in [left as u32 + 1, u32::MAX] {
                let err = check_record(op::SCHEMA, &with_u32(s.clone(), at, len)).unwrap_err();
                assert_eq!(
                    err,
                    LayoutError::TooLong {
                        record: "schema",
                        field,
                        len: u64::from(len),
                        left,
                        within: "the record",
                    }
                );
            }
        }
        // The data's length exactly the bytes left is fine.
        assert_eq!(
            check_record(op::SCHEMA, &with_u32(s.clone(), data_at, 2)),
            Ok(())
        );
        let msg = check_record(op::SCHEMA, &with_u32(s, name_at, u32::MAX))
            .unwrap_err()
            .to_string();
        assert_eq!(
            msg,
            "schema record: name length 4294967295 exceeds the 20 bytes left in the record"
        );
    }

    #[test]
    fn each_oversize_channel_length_fails() {
        let mut map = string(b"key");
        map.extend(string(b"value"));
        let c = channel(b"/odom", &map);
        let topic_at = 4;
        let encoding_at = topic_at + 4 + 5;
        let map_at = encoding_at + 4 + 3;
        for (at, field) in [
            (topic_at, "topic"),
            (encoding_at, "message_encoding"),
            (map_at, "metadata"),
        ] {
            let err = check_record(op::CHANNEL, &with_u32(c.clone(), at, u32::MAX)).unwrap_err();
            assert!(
                matches!(err, LayoutError::TooLong { record: "channel", field: f, .. } if f == field),
                "{field}: {err:?}"
            );
        }
        // A key or value longer than the map (the map itself fits in the record).
        let key_at = map_at + 4;
        let value_at = key_at + 4 + 3;
        for (at, field) in [(key_at, "map key"), (value_at, "map value")] {
            let err = check_record(op::CHANNEL, &with_u32(c.clone(), at, 1000)).unwrap_err();
            assert!(
                matches!(err, LayoutError::TooLong { field: f, within: "the metadata map", .. } if f == field),
                "{field}: {err:?}"
            );
        }
        // A map whose entries stop short of its length.
        let mut short_map = map.clone();
        short_map.extend([0, 0]);
        let err = check_record(op::CHANNEL, &channel(b"/odom", &short_map)).unwrap_err();
        assert!(
            matches!(
                err,
                LayoutError::Short {
                    field: "map key",
                    left: 2,
                    ..
                }
            ),
            "{err:?}"
        );
    }

    #[test]
    fn short_records_and_ragged_maps_fail() {
        let err = check_record(op::MESSAGE, &message(b"")[..21]).unwrap_err();
        assert_eq!(
            err,
            LayoutError::Short {
                record: "message",
                field: "header",
                left: 21,
                need: 22,
            }
        );
        // A schema cut inside its name's length prefix.
        let err = check_record(op::SCHEMA, &[1, 0, 3, 0]).unwrap_err();
        assert!(matches!(
            err,
            LayoutError::Short {
                field: "name",
                left: 2,
                need: 4,
                ..
            }
        ));
        // A message index whose records are not whole 16-byte entries.
        let mut index = 1u16.to_le_bytes().to_vec();
        index.extend(string(&[0; 17]));
        let err = check_record(op::MESSAGE_INDEX, &index).unwrap_err();
        assert_eq!(
            err,
            LayoutError::Ragged {
                record: "message index",
                field: "records",
                len: 17,
                entry: 16,
            }
        );
    }

    #[test]
    fn an_attachment_without_room_for_its_crc_fails() {
        // mcap's parser slices the data up to 4 bytes before the end: without those 4 bytes the
        // slice would start after it ends.
        let mut a = 1u64.to_le_bytes().to_vec();
        a.extend(1u64.to_le_bytes());
        a.extend(string(b"calib"));
        a.extend(string(b"text/plain"));
        a.extend(0u64.to_le_bytes());
        let err = check_record(op::ATTACHMENT, &a).unwrap_err();
        assert!(
            matches!(
                err,
                LayoutError::Short {
                    field: "crc",
                    left: 0,
                    need: 4,
                    ..
                }
            ),
            "{err:?}"
        );
        a.extend(0u32.to_le_bytes());
        assert_eq!(check_record(op::ATTACHMENT, &a), Ok(()));
        // A data length past the CRC.
        let at = a.len() - 12;
        let mut long = a.clone();
        long[at..at + 8].copy_from_slice(&5u64.to_le_bytes());
        let err = check_record(op::ATTACHMENT, &long).unwrap_err();
        assert!(
            matches!(
                err,
                LayoutError::TooLong {
                    field: "data",
                    len: 5,
                    left: 4,
                    ..
                }
            ),
            "{err:?}"
        );
    }

    /// The records field of the first chunk mcap writes uncompressed.
    fn chunk_records() -> Vec<u8> {
        let (_, body) = valid_records()
            .into_iter()
            .find(|(opcode, _)| *opcode == op::CHUNK)
            .unwrap();
        match mcap::parse_record(op::CHUNK, &body).unwrap() {
            mcap::records::Record::Chunk { header, data } => {
                assert_eq!(header.compression, "");
                data.into_owned()
            }
            _ => unreachable!(),
        }
    }

    #[test]
    fn an_uncompressed_chunk_of_whole_records_passes_and_one_running_past_it_fails() {
        let records = chunk_records();
        assert_eq!(check_chunk_records(&records), Ok(()));
        assert_eq!(check_chunk_records(&[]), Ok(()));
        // The first record one byte longer than the chunk's records hold.
        let mut long = records.clone();
        let first = u64::from_le_bytes(long[1..9].try_into().unwrap());
        let rest = records.len() - 9 - first as usize;
        long[1..9].copy_from_slice(&(first + rest as u64 + 1).to_le_bytes());
        assert_eq!(
            check_chunk_records(&long),
            Err(LayoutError::PastChunk {
                at: 0,
                need: 9 + first + rest as u64 + 1,
                left: records.len(),
            })
        );
        // A length of 2^64 - 1 does not wrap.
        long[1..9].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(matches!(
            check_chunk_records(&long),
            Err(LayoutError::PastChunk { need: u64::MAX, .. })
        ));
        // Five stray bytes after the last record: a cut opcode and length.
        let mut stray = records.clone();
        stray.extend([5, 0, 0, 0, 0]);
        assert_eq!(
            check_chunk_records(&stray),
            Err(LayoutError::PastChunk {
                at: records.len(),
                need: 9,
                left: 5,
            })
        );
    }

    #[test]
    fn read_records_refuses_a_schema_name_of_4_gib_before_mcap_parses_it() {
        let mut file = Vec::new();
        let body = with_u32(schema(b"abc", b"ros2msg", b"xy"), 2, u32::MAX);
        file.push(op::SCHEMA);
        file.extend((body.len() as u64).to_le_bytes());
        file.extend(&body);
        let mut parsed = 0;
        let err = read_records(
            &file[..],
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true),
            |opcode, body| {
                parsed += 1;
                mcap::parse_record(opcode, body)
                    .map(|_| ())
                    .map_err(|e| RecordError::Damaged(e.to_string()))
            },
            |e| e,
        )
        .unwrap_err();
        assert_eq!(parsed, 0);
        assert_eq!(
            err.to_string(),
            "schema record: name length 4294967295 exceeds the 20 bytes left in the record"
        );
    }
}
