//! `gripper-min-width`: guider's command line with the `feas.min_width` check linked.

use std::process::ExitCode;

fn main() -> ExitCode {
    gripper_min_width::link();
    guider::cli::main()
}
