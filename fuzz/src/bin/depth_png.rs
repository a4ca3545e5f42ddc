//! AFL++ target `depth_png`: [`guider_fuzz::targets::depth_png`] on each input.

fn main() {
    afl::fuzz!(|data: &[u8]| guider_fuzz::targets::depth_png(data));
}
