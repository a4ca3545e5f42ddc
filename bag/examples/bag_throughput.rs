//! Measures writing and reading back a trial-sized bag: 30 s with 20 Hz odometry and TF, 250 Hz
//! TCP poses, and 7 pairs of 640×480 rgb8 + 16UC1 images with their camera infos.
//!
//! Run: `cargo run --release --example bag_throughput [OUT.mcap]`

use std::time::Instant;

use guider_bag::msgs::builtin_interfaces::Time;
use guider_bag::msgs::geometry_msgs::{PoseStamped, TransformStamped};
use guider_bag::msgs::nav_msgs::Odometry;
use guider_bag::msgs::sensor_msgs::{CameraInfo, Image};
use guider_bag::msgs::std_msgs::Header;
use guider_bag::msgs::tf2_msgs::TFMessage;
use guider_bag::{image_to_depth_mm, image_to_rgb8, BagError, BagReader, BagWriter};

const W: u32 = 640;
const H: u32 = 480;

/// Image-like content: smooth gradients plus a little deterministic noise.
fn images(k: u64) -> (Image, Image) {
    let mut s = 0x9E37_79B9_7F4A_7C15u64 ^ k;
    let mut noise = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 61) as u8
    };
    let mut rgb = Vec::with_capacity((W * H * 3) as usize);
    let mut depth = Vec::with_capacity((W * H * 2) as usize);
    for v in 0..H {
        for u in 0..W {
            rgb.extend_from_slice(&[
                (u / 3) as u8 + noise(),
                (v / 2) as u8 + noise(),
                120 + noise(),
            ]);
            let mm = 800 + (v * 3) as u16 + u16::from(noise());
            depth.extend_from_slice(&mm.to_le_bytes());
        }
    }
    let header = |frame: &str| Header {
        stamp: Time {
            sec: k as i32,
            nanosec: 0,
        },
        frame_id: frame.into(),
    };
    let color = Image {
        header: header("camera_color_optical_frame"),
        height: H,
        width: W,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: W * 3,
        data: rgb,
    };
    let depth = Image {
        header: header("camera_depth_optical_frame"),
        height: H,
        width: W,
        encoding: "16UC1".into(),
        is_bigendian: 0,
        step: W * 2,
        data: depth,
    };
    (color, depth)
}

fn main() -> Result<(), BagError> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "/tmp/bag_throughput.mcap".into());
    let pairs: Vec<_> = (0..7).map(images).collect();
    let t0 = Instant::now();
    let mut w = BagWriter::create(&out)?;
    let (mut n_odom, mut n_tcp) = (0, 0);
    for ms in 0..=30_000u64 {
        let t = ms * 1_000_000;
        if ms % 4 == 0 {
            // 250 Hz
            let mut tcp = PoseStamped::default();
            tcp.pose.position.x = ms as f64 * 1e-5;
            w.write("/tcp", t, &tcp)?;
            n_tcp += 1;
        }
        if ms % 50 == 0 {
            // 20 Hz
            let mut odom = Odometry::default();
            odom.pose.pose.position.x = ms as f64 * 1e-4;
            w.write("/odom", t, &odom)?;
            let tf = TFMessage {
                transforms: vec![TransformStamped::default(); 2],
            };
            w.write("/tf", t, &tf)?;
            n_odom += 1;
        }
        if ms % 4000 == 2000 && ms / 4000 < 7 {
            let (color, depth) = &pairs[(ms / 4000) as usize];
            w.write("/camera/color/image_raw", t, color)?;
            w.write("/camera/color/camera_info", t, &CameraInfo::default())?;
            w.write("/camera/depth/image_rect_raw", t, depth)?;
            w.write("/camera/depth/camera_info", t, &CameraInfo::default())?;
        }
    }
    w.finish()?;
    let write_s = t0.elapsed().as_secs_f64();
    let size = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);

    let t1 = Instant::now();
    let bag = BagReader::open(&out)?;
    let open_s = t1.elapsed().as_secs_f64();
    let mut decoded = 0usize;
    for raw in bag.all_messages() {
        let raw = raw?;
        match raw.type_name.as_str() {
            "nav_msgs/msg/Odometry" => {
                raw.decode_as::<Odometry>()?;
            }
            "geometry_msgs/msg/PoseStamped" => {
                raw.decode_as::<PoseStamped>()?;
            }
            "tf2_msgs/msg/TFMessage" => {
                raw.decode_as::<TFMessage>()?;
            }
            "sensor_msgs/msg/CameraInfo" => {
                raw.decode_as::<CameraInfo>()?;
            }
            "sensor_msgs/msg/Image" => {
                let img = raw.decode_as::<Image>()?;
                if img.encoding == "rgb8" {
                    image_to_rgb8(&img)?;
                } else {
                    image_to_depth_mm(&img)?;
                }
            }
            _ => {}
        }
        decoded += 1;
    }
    let read_s = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let odom = bag.read_topic::<Odometry>("/odom")?;
    let odom_s = t2.elapsed().as_secs_f64();
    println!(
        "{n_tcp} TCP, {n_odom} odometry + TF, 7 image pairs -> {out}: {:.1} MB",
        size as f64 / 1e6
    );
    println!("write {write_s:.3} s; open {open_s:.4} s; read+decode all {decoded} messages {read_s:.3} s; /odom only ({} msgs) {odom_s:.4} s", odom.len());
    Ok(())
}
