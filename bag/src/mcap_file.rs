//! One MCAP file opened for reading: its channels, per-channel message counts and time range, and
//! how to get its messages back (through the chunk index, or by a linear scan when the file has no
//! usable index).
//!
//! Everything read is checked: the start and end magic, the footer, the summary CRC, every chunk
//! index and message index against the file's size and each other, and each chunk's CRC when it
//! is decompressed. A damaged file gives [`BagError::Corrupt`] or [`BagError::Truncated`], never
//! a panic. Every record goes through [`read_records`], which checks its length prefixes before
//! mcap parses it.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::read::ChannelAccumulator;
use mcap::records::{op, Record};
use mcap::sans_io::LinearReaderOptions;

use crate::error::BagError;
use crate::mcap_records::{check_chunk_records, read_records, RecordError};

/// The MCAP magic, at the start and at the end of every complete file.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// Footer record (opcode, length, 20-byte body) plus the end magic.
const FOOTER_AND_MAGIC: u64 = 1 + 8 + 20 + 8;
/// Largest chunk (uncompressed) or record this reader accepts (bytes): a damaged length field
/// must not make it allocate more.
pub(crate) const MAX_RECORD_BYTES: u64 = 1 << 30;

/// A channel (one topic) of one file.
#[derive(Debug, Clone)]
pub(crate) struct ChannelInfo {
    /// Topic name.
    pub topic: String,
    /// Schema name: the ROS type, e.g. `nav_msgs/msg/Odometry` (empty without schema).
    pub type_name: String,
    /// Message encoding, `cdr` for rosbag2.
    pub message_encoding: String,
}

/// Messages of one channel: how many and their log-time range (ns).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct ChannelStats {
    pub count: u64,
    pub first_ns: u64,
    pub last_ns: u64,
}

impl ChannelStats {
    fn add(&mut self, log_time: u64) {
        if self.count == 0 {
            self.first_ns = log_time;
            self.last_ns = log_time;
        } else {
            self.first_ns = self.first_ns.min(log_time);
            self.last_ns = self.last_ns.max(log_time);
        }
        self.count += 1;
    }
}

/// A chunk known from the summary's chunk index.
#[derive(Debug, Clone)]
pub(crate) struct ChunkInfo {
    pub start_offset: u64,
    pub length: u64,
    pub message_start_time: u64,
    pub compression: String,
    pub compressed_size: u64,
    pub uncompressed_size: u64,
    /// Channels with at least one message in the chunk.
    pub channels: BTreeSet<u16>,
}

/// How messages are found in a file.
#[derive(Debug, Clone)]
pub(crate) enum Layout {
    /// Through the chunk index in the summary.
    Indexed(Vec<ChunkInfo>),
    /// By reading the file from start to end (no summary, or an incomplete index). `salvage`:
    /// stop quietly at the first damaged record (a truncated file opened for recovery).
    Linear { salvage: bool },
}

/// One message as read from a file.
#[derive(Debug, Clone)]
pub(crate) struct FileMessage {
    pub channel_id: u16,
    pub sequence: u32,
    pub log_time: u64,
    pub publish_time: u64,
    pub data: Vec<u8>,
}

/// An opened MCAP file.
#[derive(Debug, Clone)]
pub(crate) struct McapFile {
    pub path: Arc<PathBuf>,
    pub channels: BTreeMap<u16, ChannelInfo>,
    pub stats: BTreeMap<u16, ChannelStats>,
    pub layout: Layout,
    /// Set when the file was truncated and only its complete messages are read.
    pub salvage_note: Option<String>,
}

fn read_at(file: &mut File, path: &Path, offset: u64, len: u64) -> Result<Vec<u8>, BagError> {
    let len_usize = usize::try_from(len)
        .map_err(|_| BagError::corrupt(path, format!("read of {len} bytes at byte {offset}")))?;
    file.seek(SeekFrom::Start(offset))
        .map_err(|e| BagError::io(path, "seek", e))?;
    let mut buf = vec![0u8; len_usize];
    file.read_exact(&mut buf)
        .map_err(|e| BagError::io(path, "read", e))?;
    Ok(buf)
}

fn le_u64(b: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    if let Some(s) = b.get(at..at + 8) {
        a.copy_from_slice(s);
    }
    u64::from_le_bytes(a)
}

fn le_u32(b: &[u8], at: usize) -> u32 {
    let mut a = [0u8; 4];
    if let Some(s) = b.get(at..at + 4) {
        a.copy_from_slice(s);
    }
    u32::from_le_bytes(a)
}

/// Options for reading records held in memory: a summary section or a block of message indexes
/// (no magic; a chunk record among them is handed on whole, not decompressed).
fn slice_options(len: usize) -> LinearReaderOptions {
    LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_skip_end_magic(true)
        .with_emit_chunks(true)
        .with_record_length_limit(len)
}

/// Options for reading the records inside one chunk record, fed alone (opcode and length
/// first), whose header declares `uncompressed_size`: the chunk CRC checked before any record is
/// read, and no record longer than the chunk's own uncompressed size.
fn chunk_options(uncompressed_size: u64) -> LinearReaderOptions {
    let limit =
        usize::try_from(MAX_RECORD_BYTES.min(uncompressed_size.max(9))).unwrap_or(usize::MAX);
    LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_skip_end_magic(true)
        .with_record_length_limit(limit)
        .with_validate_chunk_crcs(true)
        .with_prevalidate_chunk_crcs(true)
}

/// The opcode and length that come before `body` in a chunk record.
fn chunk_prefix(body: &[u8]) -> [u8; 9] {
    let mut head = [0u8; 9];
    head[0] = op::CHUNK;
    head[1..].copy_from_slice(&(body.len() as u64).to_le_bytes());
    head
}

/// Why [`McapFile::for_each_linear`] stopped.
enum Stop {
    /// The file is damaged (mcap's message, or the layout check's).
    Damaged(String),
    /// Reading the file failed.
    Io(std::io::Error),
    /// The caller's function failed.
    Failed(BagError),
}

impl From<RecordError> for Stop {
    fn from(e: RecordError) -> Self {
        match e {
            RecordError::Damaged(what) => Self::Damaged(what),
            RecordError::Io(e) => Self::Io(e),
        }
    }
}

/// [`RecordError`] as the reason of a [`BagError::Corrupt`] (an I/O error stays one).
fn record_error<'a>(
    path: &'a Path,
    context: impl Fn(String) -> String + 'a,
) -> impl Fn(RecordError) -> BagError + 'a {
    move |e| match e {
        RecordError::Damaged(what) => BagError::corrupt(path, context(what)),
        RecordError::Io(source) => BagError::io(path, "read", source),
    }
}

impl McapFile {
    /// Opens `path`. With `recover`, a truncated file (no footer) is read up to its first damaged
    /// record instead of failing.
    pub(crate) fn open(path: &Path, recover: bool) -> Result<Self, BagError> {
        let mut file = File::open(path).map_err(|e| BagError::io(path, "open", e))?;
        let len = file
            .metadata()
            .map_err(|e| BagError::io(path, "stat", e))?
            .len();
        if len < MAGIC.len() as u64 {
            return Err(BagError::corrupt(
                path,
                format!("not an MCAP file: only {len} bytes"),
            ));
        }
        let head = read_at(&mut file, path, 0, MAGIC.len() as u64)?;
        if head != MAGIC {
            return Err(BagError::corrupt(
                path,
                "not an MCAP file: bad magic at byte 0",
            ));
        }
        let complete = len >= MAGIC.len() as u64 + FOOTER_AND_MAGIC
            && read_at(
                &mut file,
                path,
                len - MAGIC.len() as u64,
                MAGIC.len() as u64,
            )? == MAGIC;
        if !complete {
            if !recover {
                return Err(BagError::Truncated {
                    path: path.to_path_buf(),
                    len,
                });
            }
            let mut f = Self::empty(path, Layout::Linear { salvage: true });
            f.scan_linear()?;
            let total: u64 = f.stats.values().map(|s| s.count).sum();
            f.salvage_note = Some(format!(
                "{}: truncated at {len} bytes; read the {total} complete messages before the cut",
                path.display()
            ));
            return Ok(f);
        }
        let footer = read_at(
            &mut file,
            path,
            len - FOOTER_AND_MAGIC,
            FOOTER_AND_MAGIC - 8,
        )?;
        if footer[0] != op::FOOTER || le_u64(&footer, 1) != 20 {
            return Err(BagError::corrupt(
                path,
                "no footer record before the end magic",
            ));
        }
        let summary_start = le_u64(&footer, 9);
        let summary_crc = le_u32(&footer, 25);
        if summary_start == 0 {
            let mut f = Self::empty(path, Layout::Linear { salvage: false });
            f.scan_linear()?;
            return Ok(f);
        }
        let footer_start = len - FOOTER_AND_MAGIC;
        if summary_start < MAGIC.len() as u64 || summary_start > footer_start {
            return Err(BagError::corrupt(
                path,
                format!("footer points the summary at byte {summary_start}, outside the file"),
            ));
        }
        // The summary CRC covers the summary section and the footer up to its CRC field.
        let crc_end = len - MAGIC.len() as u64 - 4;
        let covered = read_at(&mut file, path, summary_start, crc_end - summary_start)?;
        if summary_crc != 0 {
            let computed = crc32fast::hash(&covered);
            if computed != summary_crc {
                return Err(BagError::corrupt(
                    path,
                    format!(
                        "summary CRC mismatch (stored {summary_crc:08x}, computed {computed:08x})"
                    ),
                ));
            }
        }
        let summary = &covered[..(footer_start - summary_start) as usize];
        let mut f = Self::empty(path, Layout::Linear { salvage: false });
        match f.read_summary(&mut file, summary, summary_start)? {
            Some(chunks) => f.layout = Layout::Indexed(chunks),
            None => f.scan_linear()?,
        }
        Ok(f)
    }

    fn empty(path: &Path, layout: Layout) -> Self {
        Self {
            path: Arc::new(path.to_path_buf()),
            channels: BTreeMap::new(),
            stats: BTreeMap::new(),
            layout,
            salvage_note: None,
        }
    }

    /// Reads the summary. Returns the chunk list when the index covers every message, `None` when
    /// the file must be scanned instead.
    fn read_summary(
        &mut self,
        file: &mut File,
        summary: &[u8],
        summary_start: u64,
    ) -> Result<Option<Vec<ChunkInfo>>, BagError> {
        let path = self.path.as_ref().clone();
        let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
        let mut channels = Vec::new();
        let mut chunk_indexes = Vec::new();
        let mut statistics = None;
        let summary_error = |what: String| BagError::corrupt(&path, format!("summary: {what}"));
        read_records(
            summary,
            slice_options(summary.len()),
            |opcode, body| {
                match mcap::parse_record(opcode, body).map_err(|e| summary_error(e.to_string()))? {
                    Record::Schema { header, .. } => {
                        schemas.insert(header.id, header.name);
                    }
                    Record::Channel(c) => channels.push(c),
                    Record::ChunkIndex(c) => chunk_indexes.push(c),
                    Record::Statistics(s) => statistics = Some(s),
                    _ => {}
                }
                Ok(())
            },
            record_error(&path, |what| format!("summary: {what}")),
        )?;
        for c in channels {
            let type_name = match c.schema_id {
                0 => String::new(),
                id => schemas.get(&id).cloned().ok_or_else(|| {
                    BagError::corrupt(
                        &path,
                        format!("channel {} ({}) names unknown schema {id}", c.id, c.topic),
                    )
                })?,
            };
            self.channels.insert(
                c.id,
                ChannelInfo {
                    topic: c.topic,
                    type_name,
                    message_encoding: c.message_encoding,
                },
            );
        }
        let Some(statistics) = statistics else {
            return Ok(None);
        };
        if chunk_indexes.is_empty() && statistics.message_count > 0 {
            return Ok(None);
        }
        let mut chunks = Vec::with_capacity(chunk_indexes.len());
        let mut stats: BTreeMap<u16, ChannelStats> = BTreeMap::new();
        for ci in chunk_indexes {
            let at = ci.chunk_start_offset;
            let bad = |what: String| {
                BagError::corrupt(&path, format!("chunk index for byte {at}: {what}"))
            };
            let chunk_end = at
                .checked_add(ci.chunk_length)
                .filter(|&end| at >= MAGIC.len() as u64 && end <= summary_start)
                .ok_or_else(|| {
                    bad(format!(
                        "chunk of {} bytes lies outside the data section",
                        ci.chunk_length
                    ))
                })?;
            if ci.uncompressed_size > MAX_RECORD_BYTES || ci.compressed_size > ci.chunk_length {
                return Err(bad(format!(
                    "implausible sizes (compressed {}, uncompressed {}, record {})",
                    ci.compressed_size, ci.uncompressed_size, ci.chunk_length
                )));
            }
            if !matches!(ci.compression.as_str(), "" | "zstd" | "lz4") {
                return Err(bad(format!(
                    "unsupported compression {:?} (supported: none, zstd, lz4)",
                    ci.compression
                )));
            }
            if ci.message_start_time > ci.message_end_time {
                return Err(bad("message start time after end time".into()));
            }
            if ci.message_index_offsets.is_empty() {
                // No message index (allowed by MCAP): count by scanning instead.
                return Ok(None);
            }
            let index_end = chunk_end
                .checked_add(ci.message_index_length)
                .filter(|&end| end <= summary_start)
                .ok_or_else(|| bad("message index lies outside the data section".into()))?;
            let block = read_at(file, &path, chunk_end, index_end - chunk_end)?;
            let mut seen = BTreeSet::new();
            let known = &self.channels;
            read_records(
                &block[..],
                slice_options(block.len()),
                |opcode, body| {
                    let index = match mcap::parse_record(opcode, body) {
                        Ok(Record::MessageIndex(index)) => index,
                        Ok(_) => {
                            return Err(bad("non-index record among the message indexes".into()))
                        }
                        Err(e) => return Err(bad(format!("message index: {e}"))),
                    };
                    if !ci.message_index_offsets.contains_key(&index.channel_id)
                        || !known.contains_key(&index.channel_id)
                        || !seen.insert(index.channel_id)
                    {
                        return Err(bad(format!(
                            "unexpected message index for channel {}",
                            index.channel_id
                        )));
                    }
                    let s = stats.entry(index.channel_id).or_default();
                    for e in &index.records {
                        if e.log_time < ci.message_start_time
                            || e.log_time > ci.message_end_time
                            || e.offset >= ci.uncompressed_size
                        {
                            return Err(bad(format!(
                                "message index entry (time {}, offset {}) outside the chunk",
                                e.log_time, e.offset
                            )));
                        }
                        s.add(e.log_time);
                    }
                    Ok(())
                },
                record_error(&path, |what| {
                    format!("chunk index for byte {at}: message index: {what}")
                }),
            )?;
            if seen.len() != ci.message_index_offsets.len() {
                return Err(bad("message indexes missing".into()));
            }
            chunks.push(ChunkInfo {
                start_offset: at,
                length: ci.chunk_length,
                message_start_time: ci.message_start_time,
                compression: ci.compression,
                compressed_size: ci.compressed_size,
                uncompressed_size: ci.uncompressed_size,
                channels: seen,
            });
        }
        // The index must account for every message the statistics count; otherwise some
        // messages lie outside chunks and only a scan finds them.
        let indexed_total: u64 = stats.values().map(|s| s.count).sum();
        let counts_agree = indexed_total == statistics.message_count
            && stats.iter().all(|(id, s)| {
                statistics
                    .channel_message_counts
                    .get(id)
                    .copied()
                    .unwrap_or(0)
                    == s.count
            });
        if !counts_agree {
            return Ok(None);
        }
        self.stats = stats;
        Ok(Some(chunks))
    }

    /// Counts messages by reading the whole file (layout `Linear`).
    fn scan_linear(&mut self) -> Result<(), BagError> {
        let mut stats: BTreeMap<u16, ChannelStats> = BTreeMap::new();
        let mut channels = BTreeMap::new();
        self.for_each_linear(&mut channels, |m| {
            stats.entry(m.channel_id).or_default().add(m.log_time);
            Ok(())
        })?;
        self.channels = channels;
        self.stats = stats;
        Ok(())
    }

    /// Reads every message of a `Linear` file in file order, collecting its channels.
    ///
    /// As mcap's `io::MessageReader` does (schemas and channels linked by its
    /// `ChannelAccumulator`, a message on an unknown channel refused, the records after the data
    /// end record parsed but not linked, a data end record inside a chunk skipped), except that
    /// each chunk is read by [`chunk_options`]' reader, so that every record, inside a chunk or
    /// not, passes [`read_records`]' length check before it is parsed, and the records of an
    /// uncompressed chunk are checked to fit it first ([`check_chunk_records`]).
    pub(crate) fn for_each_linear(
        &self,
        channels: &mut BTreeMap<u16, ChannelInfo>,
        mut f: impl FnMut(FileMessage) -> Result<(), BagError>,
    ) -> Result<(), BagError> {
        let path = self.path.as_ref();
        let salvage = matches!(self.layout, Layout::Linear { salvage: true });
        let file = File::open(path).map_err(|e| BagError::io(path, "open", e))?;
        let len = file
            .metadata()
            .map_err(|e| BagError::io(path, "stat", e))?
            .len();
        let limit = usize::try_from(len.min(MAX_RECORD_BYTES)).unwrap_or(usize::MAX);
        let options = LinearReaderOptions::default()
            .with_record_length_limit(limit)
            .with_emit_chunks(true)
            .with_validate_data_section_crc(!salvage)
            .with_validate_summary_section_crc(!salvage);
        let mut links = ChannelAccumulator::default();
        let mut past_data_end = false;
        // One record outside the summary: schemas and channels linked, messages handed to `f`.
        let mut link = |opcode: u8, body: &[u8]| -> Result<(), Stop> {
            match mcap::parse_record(opcode, body).map_err(|e| Stop::Damaged(e.to_string()))? {
                Record::Schema { header, data } => links
                    .add_schema_from_slice(header, &data)
                    .map_err(|e| Stop::Damaged(e.to_string())),
                Record::Channel(c) => links
                    .add_channel(c)
                    .map_err(|e| Stop::Damaged(e.to_string())),
                Record::Message { header, data } => {
                    let ch = links.get(header.channel_id).ok_or_else(|| {
                        Stop::Damaged(
                            mcap::McapError::UnknownChannel(header.sequence, header.channel_id)
                                .to_string(),
                        )
                    })?;
                    channels.entry(ch.id).or_insert_with(|| ChannelInfo {
                        topic: ch.topic.clone(),
                        type_name: ch
                            .schema
                            .as_ref()
                            .map(|s| s.name.clone())
                            .unwrap_or_default(),
                        message_encoding: ch.message_encoding.clone(),
                    });
                    f(FileMessage {
                        channel_id: ch.id,
                        sequence: header.sequence,
                        log_time: header.log_time,
                        publish_time: header.publish_time,
                        data: data.into_owned(),
                    })
                    .map_err(Stop::Failed)
                }
                _ => Ok(()),
            }
        };
        let read = read_records(
            BufReader::with_capacity(1 << 20, file),
            options,
            |opcode, body| {
                if past_data_end {
                    // The summary repeats schemas and channels: parsed, not linked again.
                    return mcap::parse_record(opcode, body)
                        .map(|_| ())
                        .map_err(|e| Stop::Damaged(e.to_string()));
                }
                match opcode {
                    op::DATA_END => {
                        past_data_end = true;
                        Ok(())
                    }
                    op::CHUNK => {
                        let Record::Chunk { header, data } = mcap::parse_record(opcode, body)
                            .map_err(|e| Stop::Damaged(e.to_string()))?
                        else {
                            return Err(Stop::Damaged("not a chunk record".into()));
                        };
                        if header.compression.is_empty() {
                            check_chunk_records(&data).map_err(|e| Stop::Damaged(e.to_string()))?;
                        }
                        let head = chunk_prefix(body);
                        read_records(
                            head.as_slice().chain(body),
                            chunk_options(header.uncompressed_size),
                            |opcode, body| match opcode {
                                // Not allowed in a chunk; skipped, as mcap skips it.
                                op::DATA_END => Ok(()),
                                _ => link(opcode, body),
                            },
                            Stop::from,
                        )
                    }
                    _ => link(opcode, body),
                }
            },
            Stop::from,
        );
        match read {
            Ok(()) => Ok(()),
            // A truncated file opened for recovery: its complete messages are kept.
            Err(Stop::Damaged(_) | Stop::Io(_)) if salvage => Ok(()),
            Err(Stop::Damaged(what)) => {
                Err(BagError::corrupt(path, format!("reading records: {what}")))
            }
            Err(Stop::Io(e)) => Err(BagError::io(path, "read", e)),
            Err(Stop::Failed(e)) => Err(e),
        }
    }

    /// Decompresses `chunk` (checking its CRC) and returns its messages on `wanted` channels with
    /// their record position, in file order.
    pub(crate) fn read_chunk(
        &self,
        file: &mut File,
        chunk: &ChunkInfo,
        wanted: &BTreeSet<u16>,
    ) -> Result<Vec<(u64, FileMessage)>, BagError> {
        let path = self.path.as_ref();
        let at = chunk.start_offset;
        let bad = |what: String| BagError::corrupt(path, format!("chunk at byte {at}: {what}"));
        let bytes = read_at(file, path, at, chunk.length)?;
        if bytes.len() < 9 || bytes[0] != op::CHUNK || le_u64(&bytes, 1) != chunk.length - 9 {
            return Err(bad(
                "the chunk index does not point at a chunk record".into()
            ));
        }
        crate::mcap_records::check_record(op::CHUNK, &bytes[9..])
            .map_err(|e| bad(e.to_string()))?;
        let (header, data) = match mcap::parse_record(op::CHUNK, &bytes[9..]) {
            Ok(Record::Chunk { header, data }) => (header, data),
            Ok(_) => return Err(bad("not a chunk record".into())),
            Err(e) => return Err(bad(e.to_string())),
        };
        if header.compression != chunk.compression
            || header.compressed_size != chunk.compressed_size
            || header.uncompressed_size != chunk.uncompressed_size
        {
            return Err(bad("chunk header disagrees with the chunk index".into()));
        }
        if header.compression.is_empty() {
            check_chunk_records(&data).map_err(|e| bad(e.to_string()))?;
        }
        // The chunk's records through the sans-io reader with the record-length limit and the
        // chunk CRC checked before any record is read. `mcap::read::ChunkReader` has neither: a
        // corrupt record length inside a compressed chunk made it reserve that many bytes and
        // panic with "capacity overflow" (found by tests/it/mcap_flips.rs).
        let mut out = Vec::new();
        let mut pos = 0u64;
        read_records(
            &bytes[..],
            chunk_options(chunk.uncompressed_size),
            |opcode, data| {
                let record = mcap::parse_record(opcode, data).map_err(|e| bad(e.to_string()))?;
                let at = pos;
                pos += 1;
                let Record::Message { header, data } = record else {
                    return Ok(());
                };
                if !self.channels.contains_key(&header.channel_id) {
                    return Err(bad(format!(
                        "message on unknown channel {}",
                        header.channel_id
                    )));
                }
                if wanted.contains(&header.channel_id) {
                    out.push((
                        at,
                        FileMessage {
                            channel_id: header.channel_id,
                            sequence: header.sequence,
                            log_time: header.log_time,
                            publish_time: header.publish_time,
                            data: data.into_owned(),
                        },
                    ));
                }
                Ok(())
            },
            record_error(path, |what| format!("chunk at byte {at}: {what}")),
        )?;
        Ok(out)
    }
}
