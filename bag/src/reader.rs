//! [`BagReader`]: reads a recording (issue 4, item 7) given as one `.mcap` file or as a rosbag2
//! folder (`metadata.yaml` listing several `.mcap` files, or, without it, every `*.mcap` in the
//! folder sorted by name), with per-topic counts and time ranges and messages merged across
//! files in log-time order.
//!
//! A file with a summary is read through its chunk index. A complete file without one is read
//! by a linear scan (its messages are sorted in memory). A truncated file is an error
//! ([`BagError::Truncated`]) unless opened with [`BagReader::open_recovering`].

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::cdr::decode;
use crate::error::BagError;
use crate::mcap_file::McapFile;
use crate::messages::MessageIter;
use crate::msgs::RosMessage;
use crate::rosbag2_metadata::bag_files;

/// One topic of a bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// Topic name, e.g. `/odom`.
    pub topic: String,
    /// ROS type, e.g. `nav_msgs/msg/Odometry` (the MCAP schema name).
    pub type_name: String,
    /// Number of messages over all files.
    pub count: u64,
    /// Log time of the first message (ns; 0 when `count` is 0).
    pub first_ns: u64,
    /// Log time of the last message (ns; 0 when `count` is 0).
    pub last_ns: u64,
}

/// A message as stored: its topic, type, times and CDR payload (encapsulation header included).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    /// Topic name.
    pub topic: String,
    /// ROS type of the topic.
    pub type_name: String,
    /// Message encoding of the channel (`cdr` for rosbag2).
    pub message_encoding: String,
    /// Log (receive) time (ns).
    pub log_time_ns: u64,
    /// Publish time (ns).
    pub publish_time_ns: u64,
    /// Sequence number in its channel.
    pub sequence: u32,
    /// CDR bytes, encapsulation header included.
    pub data: Vec<u8>,
    /// The MCAP file the message came from.
    pub file: Arc<PathBuf>,
}

impl RawMessage {
    /// Decodes the payload as `T`.
    ///
    /// # Errors
    /// [`BagError::TypeMismatch`] naming the topic, `T::TYPE` and the recorded type when they
    /// differ; [`BagError::NotCdr`] when the channel is not CDR; [`BagError::Decode`] (file, topic,
    /// time and the CDR error) when the bytes do not decode.
    pub fn decode_as<T: RosMessage>(&self) -> Result<T, BagError> {
        if self.type_name != T::TYPE {
            return Err(BagError::TypeMismatch {
                bag: self.file.as_ref().clone(),
                topic: self.topic.clone(),
                expected: T::TYPE.to_string(),
                found: self.type_name.clone(),
            });
        }
        if self.message_encoding != "cdr" {
            return Err(BagError::NotCdr {
                bag: self.file.as_ref().clone(),
                topic: self.topic.clone(),
                found: self.message_encoding.clone(),
            });
        }
        decode::<T>(&self.data).map_err(|e| BagError::Decode {
            file: self.file.as_ref().clone(),
            topic: self.topic.clone(),
            log_time_ns: self.log_time_ns,
            source: Box::new(e),
        })
    }
}

/// An opened bag: one MCAP file or a rosbag2 folder of them.
///
/// # Example
/// ```no_run
/// use guider_bag::{BagReader, msgs::nav_msgs::Odometry};
/// let bag = BagReader::open("trial.mcap")?;
/// for info in bag.topics() {
///     println!("{} {} {}", info.topic, info.type_name, info.count);
/// }
/// for raw in bag.messages(&["/odom"])? {
///     let odom: Odometry = raw?.decode_as()?;
///     println!("{}", odom.pose.pose.position.x);
/// }
/// # Ok::<(), guider_bag::BagError>(())
/// ```
#[derive(Debug, Clone)]
pub struct BagReader {
    path: PathBuf,
    files: Vec<McapFile>,
    topics: Vec<TopicInfo>,
    warnings: Vec<String>,
}

impl BagReader {
    /// Opens a `.mcap` file or a rosbag2 folder, checking every file's magic, footer, summary CRC
    /// and index.
    ///
    /// # Errors
    /// [`BagError::Io`], [`BagError::Corrupt`], [`BagError::Truncated`] naming the file;
    /// [`BagError::Metadata`] or [`BagError::EmptyBag`] for a folder; [`BagError::TypeMismatch`]
    /// when one topic is recorded with two types.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, BagError> {
        Self::open_impl(path.as_ref(), false)
    }

    /// Like [`open`](Self::open), but a truncated file (a recorder that crashed) is read up to its
    /// last complete record instead of failing; [`warnings`](Self::warnings) says which files were
    /// cut. Other damage is still an error.
    ///
    /// # Errors
    /// As [`open`](Self::open), except [`BagError::Truncated`].
    pub fn open_recovering(path: impl AsRef<Path>) -> Result<Self, BagError> {
        Self::open_impl(path.as_ref(), true)
    }

    fn open_impl(path: &Path, recover: bool) -> Result<Self, BagError> {
        let meta = std::fs::metadata(path).map_err(|e| BagError::io(path, "open", e))?;
        let paths = if meta.is_dir() {
            folder_files(path)?
        } else {
            vec![path.to_path_buf()]
        };
        let mut files = Vec::with_capacity(paths.len());
        for p in &paths {
            files.push(McapFile::open(p, recover)?);
        }
        let warnings = files
            .iter()
            .filter_map(|f| f.salvage_note.clone())
            .collect();
        let topics = collect_topics(&files)?;
        Ok(Self {
            path: path.to_path_buf(),
            files,
            topics,
            warnings,
        })
    }

    /// The path given to [`open`](Self::open).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The MCAP files of the bag, in reading order.
    pub fn files(&self) -> Vec<&Path> {
        self.files.iter().map(|f| f.path.as_path()).collect()
    }

    /// Every topic, sorted by name.
    pub fn topics(&self) -> &[TopicInfo] {
        &self.topics
    }

    /// The topic named `topic`.
    ///
    /// # Errors
    /// [`BagError::MissingTopic`] naming it and listing the topics present.
    pub fn topic(&self, topic: &str) -> Result<&TopicInfo, BagError> {
        self.topics
            .iter()
            .find(|t| t.topic == topic)
            .ok_or_else(|| BagError::MissingTopic {
                bag: self.path.clone(),
                topic: topic.to_string(),
                available: self.topics.iter().map(|t| t.topic.clone()).collect(),
            })
    }

    /// Checks that `topic` exists and holds `T`.
    ///
    /// # Errors
    /// [`BagError::MissingTopic`] or [`BagError::TypeMismatch`] (naming the type found).
    pub fn expect_type<T: RosMessage>(&self, topic: &str) -> Result<&TopicInfo, BagError> {
        let info = self.topic(topic)?;
        if info.type_name != T::TYPE {
            return Err(BagError::TypeMismatch {
                bag: self.path.clone(),
                topic: topic.to_string(),
                expected: T::TYPE.to_string(),
                found: info.type_name.clone(),
            });
        }
        Ok(info)
    }

    /// Notes on recovered (truncated) files; empty for a bag opened with [`open`](Self::open).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The messages on `topics`, merged over all files in order of log time, then file order
    /// (the order of [`files`](Self::files)), then position in the file (for one channel, that is
    /// sequence order).
    ///
    /// Memory: one decompressed chunk per file at a time (plus chunks that overlap in time), or,
    /// for a file without index, all its requested messages.
    ///
    /// # Errors
    /// [`BagError::MissingTopic`] for a topic that is not in the bag, before anything is read.
    /// The iterator yields [`BagError::Corrupt`] or [`BagError::Io`] for damage found while
    /// reading, then ends.
    pub fn messages(&self, topics: &[&str]) -> Result<MessageIter<'_>, BagError> {
        let mut wanted = BTreeSet::new();
        for t in topics {
            wanted.insert(self.topic(t)?.topic.clone());
        }
        Ok(MessageIter::new(&self.files, &wanted))
    }

    /// The messages on every topic, in the order of [`messages`](Self::messages).
    pub fn all_messages(&self) -> MessageIter<'_> {
        let wanted = self.topics.iter().map(|t| t.topic.clone()).collect();
        MessageIter::new(&self.files, &wanted)
    }

    /// Every message of `topic` decoded as `T`, with its log time (ns), in log-time order.
    ///
    /// # Errors
    /// [`BagError::MissingTopic`], [`BagError::TypeMismatch`] (checked before reading), and any
    /// read or decode error.
    pub fn read_topic<T: RosMessage>(&self, topic: &str) -> Result<Vec<(u64, T)>, BagError> {
        let info = self.expect_type::<T>(topic)?;
        let mut out = Vec::with_capacity(usize::try_from(info.count).unwrap_or(0).min(1 << 20));
        for raw in self.messages(&[topic])? {
            let raw = raw?;
            out.push((raw.log_time_ns, raw.decode_as::<T>()?));
        }
        Ok(out)
    }
}

/// The MCAP files of a rosbag2 folder.
fn folder_files(dir: &Path) -> Result<Vec<PathBuf>, BagError> {
    let metadata = dir.join("metadata.yaml");
    if metadata.is_file() {
        return bag_files(dir, &metadata);
    }
    let entries = std::fs::read_dir(dir).map_err(|e| BagError::io(dir, "list", e))?;
    let mut files = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| BagError::io(dir, "list", e))?;
        let p = entry.path();
        if p.is_file() && p.extension().is_some_and(|e| e == "mcap") {
            files.push(p);
        }
    }
    files.sort();
    if files.is_empty() {
        return Err(BagError::EmptyBag {
            path: dir.to_path_buf(),
        });
    }
    Ok(files)
}

/// Per-topic counts and ranges over all files; one type per topic.
fn collect_topics(files: &[McapFile]) -> Result<Vec<TopicInfo>, BagError> {
    let mut topics: BTreeMap<String, TopicInfo> = BTreeMap::new();
    for f in files {
        for (id, ch) in &f.channels {
            let s = f.stats.get(id).copied().unwrap_or_default();
            let entry = topics.entry(ch.topic.clone()).or_insert_with(|| TopicInfo {
                topic: ch.topic.clone(),
                type_name: ch.type_name.clone(),
                count: 0,
                first_ns: 0,
                last_ns: 0,
            });
            if entry.type_name != ch.type_name {
                return Err(BagError::TypeMismatch {
                    bag: f.path.as_ref().clone(),
                    topic: ch.topic.clone(),
                    expected: entry.type_name.clone(),
                    found: ch.type_name.clone(),
                });
            }
            if s.count > 0 {
                if entry.count == 0 {
                    entry.first_ns = s.first_ns;
                    entry.last_ns = s.last_ns;
                } else {
                    entry.first_ns = entry.first_ns.min(s.first_ns);
                    entry.last_ns = entry.last_ns.max(s.last_ns);
                }
                entry.count += s.count;
            }
        }
    }
    Ok(topics.into_values().collect())
}
