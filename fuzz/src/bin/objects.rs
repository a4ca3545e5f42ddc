//! AFL++ target `objects`: [`guider_fuzz::targets::objects`] on each input.

fn main() {
    afl::fuzz!(|data: &[u8]| guider_fuzz::targets::objects(data));
}
