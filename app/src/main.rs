//! geosketch: sketch subsurface geology in 3D.

fn main() -> std::process::ExitCode {
    geosketch::cli::run(std::env::args_os())
}
