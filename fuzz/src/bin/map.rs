//! AFL++ target `map`: [`guider_fuzz::targets::map`] on each input.

fn main() {
    afl::fuzz!(|data: &[u8]| guider_fuzz::targets::map(data));
}
