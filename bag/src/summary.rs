//! [`BagSummary`]: what `guider inspect` prints about a recording: files, topics with their
//! types, counts, time ranges and rates, and the bag's start, end and duration.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::error::BagError;
use crate::reader::{BagReader, TopicInfo};

/// Overview of a bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagSummary {
    /// The path given (file or folder).
    pub path: PathBuf,
    /// Its MCAP files, in reading order.
    pub files: Vec<PathBuf>,
    /// Topics sorted by name.
    pub topics: Vec<TopicInfo>,
    /// Messages over all topics.
    pub message_count: u64,
    /// Log time of the first message (ns; 0 for an empty bag).
    pub start_ns: u64,
    /// Log time of the last message (ns; 0 for an empty bag).
    pub end_ns: u64,
    /// Recovery notes (see [`BagReader::open_recovering`]).
    pub warnings: Vec<String>,
}

impl BagSummary {
    /// Summarises an opened bag (reads only the index, no message).
    pub fn of(bag: &BagReader) -> Self {
        let topics = bag.topics().to_vec();
        let with_msgs = || topics.iter().filter(|t| t.count > 0);
        Self {
            path: bag.path().to_path_buf(),
            files: bag.files().into_iter().map(Path::to_path_buf).collect(),
            message_count: topics.iter().map(|t| t.count).sum(),
            start_ns: with_msgs().map(|t| t.first_ns).min().unwrap_or(0),
            end_ns: with_msgs().map(|t| t.last_ns).max().unwrap_or(0),
            warnings: bag.warnings().to_vec(),
            topics,
        }
    }

    /// `end_ns - start_ns` (ns).
    pub fn duration_ns(&self) -> u64 {
        self.end_ns.saturating_sub(self.start_ns)
    }
}

/// Opens `path` (file or rosbag2 folder) and summarises it.
///
/// # Errors
/// Any error of [`BagReader::open`].
pub fn summary(path: impl AsRef<Path>) -> Result<BagSummary, BagError> {
    Ok(BagSummary::of(&BagReader::open(path)?))
}

/// `ns` as seconds with `decimals` digits (integer arithmetic, no rounding: truncated).
fn seconds(ns: u64, decimals: u32) -> String {
    let whole = ns / 1_000_000_000;
    let frac = ns % 1_000_000_000 / 10u64.pow(9 - decimals);
    format!("{whole}.{frac:0width$}", width = decimals as usize)
}

impl fmt::Display for BagSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let files = self.files.len();
        writeln!(
            f,
            "bag:       {} ({files} file{})",
            self.path.display(),
            if files == 1 { "" } else { "s" }
        )?;
        writeln!(
            f,
            "messages:  {} on {} topics",
            self.message_count,
            self.topics.len()
        )?;
        writeln!(f, "start:     {} s", seconds(self.start_ns, 9))?;
        writeln!(f, "end:       {} s", seconds(self.end_ns, 9))?;
        writeln!(f, "duration:  {} s", seconds(self.duration_ns(), 3))?;
        for w in &self.warnings {
            writeln!(f, "warning:   {w}")?;
        }
        let head = [
            "topic",
            "type",
            "count",
            "first (s)",
            "last (s)",
            "rate (Hz)",
        ];
        let rows: Vec<[String; 6]> = self
            .topics
            .iter()
            .map(|t| {
                let rel = |ns: u64| {
                    if t.count == 0 {
                        "-".to_string()
                    } else {
                        seconds(ns.saturating_sub(self.start_ns), 3)
                    }
                };
                let span = t.last_ns.saturating_sub(t.first_ns);
                let rate = if t.count >= 2 && span > 0 {
                    format!("{:.2}", (t.count - 1) as f64 / (span as f64 * 1e-9))
                } else {
                    "-".to_string()
                };
                [
                    t.topic.clone(),
                    t.type_name.clone(),
                    t.count.to_string(),
                    rel(t.first_ns),
                    rel(t.last_ns),
                    rate,
                ]
            })
            .collect();
        let mut width = head.map(str::len);
        for r in &rows {
            for (w, cell) in width.iter_mut().zip(r) {
                *w = (*w).max(cell.chars().count());
            }
        }
        writeln!(f)?;
        let line = |f: &mut fmt::Formatter<'_>, cells: [&str; 6]| -> fmt::Result {
            writeln!(
                f,
                "{:<w0$}  {:<w1$}  {:>w2$}  {:>w3$}  {:>w4$}  {:>w5$}",
                cells[0],
                cells[1],
                cells[2],
                cells[3],
                cells[4],
                cells[5],
                w0 = width[0],
                w1 = width[1],
                w2 = width[2],
                w3 = width[3],
                w4 = width[4],
                w5 = width[5]
            )
        };
        line(f, head)?;
        for r in &rows {
            line(f, [&r[0], &r[1], &r[2], &r[3], &r[4], &r[5]])?;
        }
        Ok(())
    }
}
