//! [`BagError`]: every failure of this crate, each a one-line message that names the file (and
//! the topic or type where one is involved).

use std::path::PathBuf;

/// What went wrong while encoding, writing, reading or decoding a bag.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BagError {
    /// The operating system refused a file operation.
    #[error("{path}: {action} failed: {source}", path = path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done (`open`, `read`, `create`, ...).
        action: &'static str,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a readable MCAP file, or is damaged.
    #[error("{path}: corrupt MCAP file: {reason}", path = path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong, e.g. `chunk at byte 1234: CRC mismatch`.
        reason: String,
    },
    /// The file ends early: its footer and end magic are missing.
    #[error(
        "{path}: truncated MCAP file ({len} bytes, no footer/end magic): the recording did not \
         finish; BagReader::open_recovering reads the complete messages before the cut",
        path = path.display()
    )]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Its length (bytes).
        len: u64,
    },
    /// The MCAP library failed while writing.
    #[error("{path}: writing MCAP failed: {source}", path = path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: mcap::McapError,
    },
    /// A rosbag2 `metadata.yaml` could not be used.
    #[error("{path}: bad rosbag2 metadata: {reason}", path = path.display())]
    Metadata {
        /// The metadata file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A folder holds neither `metadata.yaml` nor any `*.mcap` file.
    #[error("{path}: no metadata.yaml and no *.mcap file in this folder", path = path.display())]
    EmptyBag {
        /// The folder.
        path: PathBuf,
    },
    /// A requested topic is not in the bag.
    #[error("{bag}: topic {topic} not found; topics present: {}", available.join(", "), bag = bag.display())]
    MissingTopic {
        /// The bag (file or folder).
        bag: PathBuf,
        /// The topic asked for.
        topic: String,
        /// The topics present, sorted.
        available: Vec<String>,
    },
    /// A topic holds another message type than the one asked for (or written before).
    #[error("{bag}: topic {topic} has type {found}, expected {expected}", bag = bag.display())]
    TypeMismatch {
        /// The bag (file or folder).
        bag: PathBuf,
        /// The topic.
        topic: String,
        /// The type asked for.
        expected: String,
        /// The type recorded.
        found: String,
    },
    /// A topic's messages are not CDR (rosbag2 MCAP always uses `cdr`).
    #[error("{bag}: topic {topic} has message encoding {found:?}, expected \"cdr\"", bag = bag.display())]
    NotCdr {
        /// The bag (file or folder).
        bag: PathBuf,
        /// The topic.
        topic: String,
        /// The channel's message encoding.
        found: String,
    },
    /// CDR bytes could not be decoded (or a value could not be encoded) as the given type.
    #[error("CDR {type_name}: {reason}")]
    Cdr {
        /// The ROS type, e.g. `nav_msgs/msg/Odometry`.
        type_name: String,
        /// What is wrong (too short, bad header, trailing bytes, bad UTF-8, ...).
        reason: String,
    },
    /// A message of a bag could not be decoded.
    #[error("{file}: topic {topic}, message at {log_time_ns} ns: {source}", file = file.display())]
    Decode {
        /// The MCAP file holding the message.
        file: PathBuf,
        /// The topic.
        topic: String,
        /// The message's log time (ns).
        log_time_ns: u64,
        /// The CDR error.
        #[source]
        source: Box<BagError>,
    },
    /// A time in nanoseconds does not fit a ROS `Time`/`Duration` (or is negative where a `u64`
    /// is wanted).
    #[error("time {value} ns out of range: {reason}")]
    TimeRange {
        /// The value (ns), as text because it may be `i64` or `u64`.
        value: String,
        /// What range was expected.
        reason: &'static str,
    },
    /// An image could not be turned into pixels.
    #[error("image with encoding {encoding:?}: {reason}")]
    Image {
        /// The `encoding` (Image) or `format` (CompressedImage) found.
        encoding: String,
        /// What is wrong, naming what was expected.
        reason: String,
    },
    /// The writer was used wrongly (e.g. after a failed write).
    #[error("{path}: {reason}", path = path.display())]
    Usage {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        reason: String,
    },
}

impl BagError {
    /// A [`BagError::Corrupt`] for `path`.
    pub(crate) fn corrupt(path: &std::path::Path, reason: impl Into<String>) -> Self {
        Self::Corrupt {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    /// A [`BagError::Io`] for `path`.
    pub(crate) fn io(path: &std::path::Path, action: &'static str, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            action,
            source,
        }
    }
}
