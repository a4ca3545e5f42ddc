//! [`MessageIter`]: a k-way merge of the messages of several MCAP files in (log time, file order,
//! position in file) order, loading each chunk only when the merge reaches its start time.
//!
//! Invariant: a pending message with log time `t` is yielded only once every chunk whose first
//! message is at or before `t` has been loaded, so no unread message can sort before it.

use std::cmp::{Ordering, Reverse};
use std::collections::{BTreeSet, BinaryHeap};
use std::fs::File;
use std::sync::Arc;

use crate::error::BagError;
use crate::mcap_file::{ChunkInfo, FileMessage, Layout, McapFile};
use crate::reader::RawMessage;

/// Sort key: log time, file index, chunk offset (0 for a scanned file), record position.
type Key = (u64, usize, u64, u64);

struct Pending {
    key: Key,
    msg: RawMessage,
}

impl PartialEq for Pending {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key
    }
}
impl Eq for Pending {}
impl PartialOrd for Pending {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Pending {
    fn cmp(&self, other: &Self) -> Ordering {
        self.key.cmp(&other.key)
    }
}

/// Reading state of one file.
struct FileCursor<'a> {
    file: &'a McapFile,
    /// Channels of this file on the wanted topics.
    wanted: BTreeSet<u16>,
    /// Chunks holding wanted channels, sorted by (first message time, offset).
    chunks: Vec<&'a ChunkInfo>,
    next_chunk: usize,
    /// A scanned (unindexed) file not read yet.
    linear_pending: bool,
    handle: Option<File>,
}

/// Iterator over [`RawMessage`]s; see [`crate::BagReader::messages`]. Ends after the first error.
pub struct MessageIter<'a> {
    cursors: Vec<FileCursor<'a>>,
    heap: BinaryHeap<Reverse<Pending>>,
    done: bool,
}

impl std::fmt::Debug for MessageIter<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MessageIter")
            .field("files", &self.cursors.len())
            .field("pending", &self.heap.len())
            .field("done", &self.done)
            .finish()
    }
}

impl<'a> MessageIter<'a> {
    pub(crate) fn new(files: &'a [McapFile], topics: &BTreeSet<String>) -> Self {
        let cursors = files
            .iter()
            .map(|file| {
                let wanted: BTreeSet<u16> = file
                    .channels
                    .iter()
                    .filter(|(_, ch)| topics.contains(&ch.topic))
                    .map(|(id, _)| *id)
                    .collect();
                let (chunks, linear_pending) = match &file.layout {
                    Layout::Indexed(chunks) => {
                        let mut c: Vec<&ChunkInfo> = chunks
                            .iter()
                            .filter(|c| !c.channels.is_disjoint(&wanted))
                            .collect();
                        c.sort_by_key(|c| (c.message_start_time, c.start_offset));
                        (c, false)
                    }
                    Layout::Linear { .. } => (Vec::new(), !wanted.is_empty()),
                };
                FileCursor {
                    file,
                    wanted,
                    chunks,
                    next_chunk: 0,
                    linear_pending,
                    handle: None,
                }
            })
            .collect();
        Self {
            cursors,
            heap: BinaryHeap::new(),
            done: false,
        }
    }

    fn push(&mut self, file_idx: usize, chunk_offset: u64, pos: u64, m: FileMessage) {
        let file = self.cursors[file_idx].file;
        let Some(ch) = file.channels.get(&m.channel_id) else {
            return;
        };
        let msg = RawMessage {
            topic: ch.topic.clone(),
            type_name: ch.type_name.clone(),
            message_encoding: ch.message_encoding.clone(),
            log_time_ns: m.log_time,
            publish_time_ns: m.publish_time,
            sequence: m.sequence,
            data: m.data,
            file: Arc::clone(&file.path),
        };
        self.heap.push(Reverse(Pending {
            key: (m.log_time, file_idx, chunk_offset, pos),
            msg,
        }));
    }

    /// Reads every pending scanned file into the heap.
    fn load_linear(&mut self) -> Result<(), BagError> {
        for i in 0..self.cursors.len() {
            if !self.cursors[i].linear_pending {
                continue;
            }
            self.cursors[i].linear_pending = false;
            let file = self.cursors[i].file;
            let wanted = self.cursors[i].wanted.clone();
            let mut found = Vec::new();
            let mut channels = std::collections::BTreeMap::new();
            file.for_each_linear(&mut channels, |m| {
                if wanted.contains(&m.channel_id) {
                    found.push(m);
                }
                Ok(())
            })?;
            for (pos, m) in found.into_iter().enumerate() {
                self.push(i, 0, pos as u64, m);
            }
        }
        Ok(())
    }

    /// The file whose next chunk starts earliest (ties: lower file index), with that start time.
    fn earliest_chunk(&self) -> Option<(u64, usize)> {
        self.cursors
            .iter()
            .enumerate()
            .filter_map(|(i, c)| {
                c.chunks
                    .get(c.next_chunk)
                    .map(|ch| (ch.message_start_time, i))
            })
            .min()
    }

    fn load_chunk(&mut self, file_idx: usize) -> Result<(), BagError> {
        let cursor = &mut self.cursors[file_idx];
        let file = cursor.file;
        let chunk = cursor.chunks[cursor.next_chunk];
        cursor.next_chunk += 1;
        if cursor.handle.is_none() {
            let path = file.path.as_ref();
            cursor.handle = Some(File::open(path).map_err(|e| BagError::io(path, "open", e))?);
        }
        let wanted = cursor.wanted.clone();
        let Some(handle) = cursor.handle.as_mut() else {
            return Ok(());
        };
        let msgs = file.read_chunk(handle, chunk, &wanted)?;
        let offset = chunk.start_offset;
        for (pos, m) in msgs {
            self.push(file_idx, offset, pos, m);
        }
        Ok(())
    }

    fn step(&mut self) -> Result<Option<RawMessage>, BagError> {
        self.load_linear()?;
        loop {
            let threshold = self.heap.peek().map(|p| p.0.key.0);
            match self.earliest_chunk() {
                Some((start, i)) if threshold.is_none_or(|t| start <= t) => self.load_chunk(i)?,
                _ => return Ok(self.heap.pop().map(|p| p.0.msg)),
            }
        }
    }
}

impl Iterator for MessageIter<'_> {
    type Item = Result<RawMessage, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        match self.step() {
            Ok(Some(m)) => Some(Ok(m)),
            Ok(None) => {
                self.done = true;
                None
            }
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }
}
