//! AFL++ target `config`: [`guider_fuzz::config_target::config`] on each input.

fn main() {
    afl::fuzz!(|data: &[u8]| guider_fuzz::config_target::config(data));
}
