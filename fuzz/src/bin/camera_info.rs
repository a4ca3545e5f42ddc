//! AFL++ target `camera_info`: [`guider_fuzz::targets::camera_info`] on each input.

fn main() {
    afl::fuzz!(|data: &[u8]| guider_fuzz::targets::camera_info(data));
}
