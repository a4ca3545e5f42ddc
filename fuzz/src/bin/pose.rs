//! AFL++ target `pose`: [`guider_fuzz::targets::pose`] on each input.

fn main() {
    afl::fuzz!(|data: &[u8]| guider_fuzz::targets::pose(data));
}
