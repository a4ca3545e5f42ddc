//! AFL++ target `rgb_png`: [`guider_fuzz::targets::rgb_png`] on each input.

fn main() {
    afl::fuzz!(|data: &[u8]| guider_fuzz::targets::rgb_png(data));
}
