//! The part of rosbag2's `metadata.yaml` needed to find a bag's files:
//! `rosbag2_bagfile_information.relative_file_paths` (in recording order), the storage plugin and
//! the file-compression mode. Other keys (topics, QoS, counts) are ignored: the MCAP files
//! themselves are the reference.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::BagError;

#[derive(Debug, Deserialize)]
struct MetadataFile {
    rosbag2_bagfile_information: BagfileInformation,
}

#[derive(Debug, Deserialize)]
struct BagfileInformation {
    #[serde(default)]
    storage_identifier: Option<String>,
    relative_file_paths: Vec<String>,
    #[serde(default)]
    compression_mode: Option<String>,
    #[serde(default)]
    compression_format: Option<String>,
}

/// The MCAP files listed by the `metadata.yaml` at `metadata_path`, resolved against the bag
/// folder `dir`, in the order listed.
///
/// Paths are taken relative to the bag folder; a path that only exists relative to the folder's
/// parent (old rosbag2 versions wrote `bagname/bagname_0.mcap`) is accepted too.
///
/// # Errors
/// [`BagError::Metadata`] when the YAML does not parse, lists no file, names a storage other than
/// `mcap`, or uses file-level compression; [`BagError::Io`] when a listed file is missing.
pub(crate) fn bag_files(dir: &Path, metadata_path: &Path) -> Result<Vec<PathBuf>, BagError> {
    let bad = |reason: String| BagError::Metadata {
        path: metadata_path.to_path_buf(),
        reason,
    };
    let text = std::fs::read_to_string(metadata_path)
        .map_err(|e| BagError::io(metadata_path, "read", e))?;
    let meta: MetadataFile = serde_norway::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let info = meta.rosbag2_bagfile_information;
    if let Some(storage) = info.storage_identifier.as_deref() {
        if !storage.is_empty() && storage != "mcap" {
            return Err(bad(format!(
                "storage_identifier is {storage:?}; only \"mcap\" bags can be read (convert with \
                 `ros2 bag convert`)"
            )));
        }
    }
    let mode = info.compression_mode.unwrap_or_default();
    if !mode.is_empty() && !mode.eq_ignore_ascii_case("none") {
        return Err(bad(format!(
            "compression_mode {mode:?} (format {:?}) is rosbag2's own file or message compression; \
             decompress the bag first with `ros2 bag convert` (MCAP chunk compression is supported)",
            info.compression_format.unwrap_or_default()
        )));
    }
    if info.relative_file_paths.is_empty() {
        return Err(bad("relative_file_paths is empty".into()));
    }
    let mut files = Vec::with_capacity(info.relative_file_paths.len());
    for rel in &info.relative_file_paths {
        let direct = dir.join(rel);
        let from_parent = dir.parent().map(|p| p.join(rel));
        let path = match from_parent {
            Some(p) if !direct.exists() && p.exists() => p,
            _ => direct,
        };
        if !path.is_file() {
            return Err(BagError::Io {
                path,
                action: "open (listed in metadata.yaml)",
                source: std::io::Error::from(std::io::ErrorKind::NotFound),
            });
        }
        files.push(path);
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    const JAZZY: &str = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
        duration:\n    nanoseconds: 10\n  starting_time:\n    nanoseconds_since_epoch: 5\n  \
        message_count: 2\n  topics_with_message_count:\n    - topic_metadata:\n        name: /a\n        \
        type: std_msgs/msg/String\n        serialization_format: cdr\n        offered_qos_profiles: []\n      \
        message_count: 2\n  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    \
        - b_1.mcap\n    - b_0.mcap\n  files: []\n  custom_data: ~\n  ros_distro: jazzy\n";

    #[test]
    fn lists_files_in_metadata_order() {
        let d = tempfile::tempdir().unwrap();
        write(d.path(), "b_0.mcap", "x");
        write(d.path(), "b_1.mcap", "x");
        let meta = write(d.path(), "metadata.yaml", JAZZY);
        let files = bag_files(d.path(), &meta).unwrap();
        let names: Vec<_> = files
            .iter()
            .map(|p| p.file_name().unwrap().to_str().unwrap())
            .collect();
        assert_eq!(names, ["b_1.mcap", "b_0.mcap"]);
    }

    #[test]
    fn a_missing_file_is_named() {
        let d = tempfile::tempdir().unwrap();
        write(d.path(), "b_1.mcap", "x");
        let meta = write(d.path(), "metadata.yaml", JAZZY);
        let err = bag_files(d.path(), &meta).unwrap_err().to_string();
        assert!(err.contains("b_0.mcap"), "{err}");
    }

    #[test]
    fn sqlite_and_file_compression_are_refused_with_reasons() {
        let d = tempfile::tempdir().unwrap();
        write(d.path(), "b_0.mcap", "x");
        write(d.path(), "b_1.mcap", "x");
        let meta = write(
            d.path(),
            "metadata.yaml",
            &JAZZY.replace("storage_identifier: mcap", "storage_identifier: sqlite3"),
        );
        let err = bag_files(d.path(), &meta).unwrap_err().to_string();
        assert!(
            err.contains("sqlite3") && err.contains("metadata.yaml"),
            "{err}"
        );
        let meta = write(
            d.path(),
            "metadata.yaml",
            &JAZZY.replace("compression_mode: \"\"", "compression_mode: FILE"),
        );
        let err = bag_files(d.path(), &meta).unwrap_err().to_string();
        assert!(err.contains("FILE"), "{err}");
        let meta = write(
            d.path(),
            "metadata.yaml",
            "rosbag2_bagfile_information: {version: 5}\n",
        );
        let err = bag_files(d.path(), &meta).unwrap_err().to_string();
        assert!(err.contains("relative_file_paths"), "{err}");
    }
}
