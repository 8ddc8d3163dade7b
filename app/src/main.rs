//! geosketch: sketch subsurface geology in 3D. (In the browser the library's `web` module is
//! the entry point; this program is the desktop app and its command line.)

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    geosketch::cli::run(std::env::args_os())
}

#[cfg(target_arch = "wasm32")]
fn main() {}
