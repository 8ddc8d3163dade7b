//! geosketch: sketch subsurface geology in 3D. This binary is the app and its command line.

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    cli::run(std::env::args_os())
}
