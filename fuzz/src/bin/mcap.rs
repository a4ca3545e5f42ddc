//! AFL++ target `mcap`: [`guider_fuzz::targets::mcap`] on each input.

fn main() {
    afl::fuzz!(|data: &[u8]| guider_fuzz::targets::mcap(data));
}
