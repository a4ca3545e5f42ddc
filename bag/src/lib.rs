//! `guider-bag`: ROS 2 recordings for guider, without ROS. Standard messages as serde structs
//! ([`msgs`]), their CDR encoding ([`encode`], [`decode`]), a rosbag2-compatible MCAP writer
//! ([`BagWriter`]) and a reader for one `.mcap` file or a rosbag2 folder ([`BagReader`]), plus
//! pixel helpers for images and a summary for `guider inspect`. [`recording`] reads a whole
//! trial recording (topics named by a config's `[input]` table) into the core's observation types;
//! [`formats`] holds guider's other file formats (maps, CSV streams, camera files, NPY, PLY).
//! These two are the modules here that depend on `guider-core`.
//!
//! This is the recording format of the synthetic benchmark (issue 4, items 6 and 7; the paper's
//! "Experimental Evaluation" trials T1-T5): files open in the Python `mcap` +
//! `mcap-ros2-support` readers, in Foxglove and in `ros2 bag`.
//!
//! # Example
//! ```
//! use guider_bag::{BagReader, BagWriter, msgs::nav_msgs::Odometry};
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("trial.mcap");
//! let mut w = BagWriter::create(&path)?;
//! let mut odom = Odometry::default();
//! odom.pose.pose.position.x = 1.5;
//! w.write("/odom", 50_000_000, &odom)?;
//! w.finish()?;
//!
//! let bag = BagReader::open(&path)?;
//! let odoms = bag.read_topic::<Odometry>("/odom")?;
//! assert_eq!(odoms[0].0, 50_000_000);
//! assert_eq!(odoms[0].1.pose.pose.position.x, 1.5);
//! # Ok::<(), guider_bag::BagError>(())
//! ```

pub mod atomic;
pub mod cdr;
pub mod compressed_depth;
pub mod compressed_image;
pub mod depth_registration;
pub mod error;
pub mod formats;
pub mod image_decode;
pub mod input_topics;
mod mcap_file;
mod mcap_records;
mod messages;
pub mod msgs;
pub mod output_dir;
mod png_palette;
pub mod reader;
pub mod recording;
mod rosbag2_metadata;
pub mod summary;
pub mod time_nanos;
pub mod writer;

pub use cdr::{decode, encode};
pub use compressed_image::compressed_to_rgb8;
pub use error::BagError;
pub use image_decode::{
    image_to_depth_m, image_to_depth_mm, image_to_mono8, image_to_rgb8, DecodedImage,
};
pub use messages::MessageIter;
pub use msgs::RosMessage;
pub use reader::{BagReader, RawMessage, TopicInfo};
pub use summary::{summary, BagSummary};
pub use writer::{BagWriter, Compression, WriterOptions};
