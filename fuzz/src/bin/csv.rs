//! AFL++ target `csv`: [`guider_fuzz::targets::csv`] on each input.

fn main() {
    afl::fuzz!(|data: &[u8]| guider_fuzz::targets::csv(data));
}
