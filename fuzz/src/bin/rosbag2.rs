//! AFL++ target `rosbag2`: [`guider_fuzz::targets::rosbag2`] on each input.

fn main() {
    afl::fuzz!(|data: &[u8]| guider_fuzz::targets::rosbag2(data));
}
