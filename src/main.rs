//! `guider`: area and object intent of a teleoperator, from the command line.

use std::process::ExitCode;

fn main() -> ExitCode {
    guider::cli::main()
}
