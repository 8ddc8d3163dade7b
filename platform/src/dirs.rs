//! Where the app keeps its own files: the platform's application-data folder.

use std::path::PathBuf;

/// The folder for geosketch's own files (autosave, session lock): `$GEOSKETCH_DATA_DIR` if set,
/// else the platform's application-data folder (`$XDG_DATA_HOME/geosketch` or
/// `~/.local/share/geosketch` on Linux, `~/Library/Application Support/geosketch` on macOS,
/// `%APPDATA%\geosketch` on Windows), else a folder beside the working directory.
pub fn data_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("GEOSKETCH_DATA_DIR").filter(|d| !d.is_empty()) {
        return PathBuf::from(dir);
    }
    let home = std::env::var_os("HOME").map(PathBuf::from);
    let base = if cfg!(target_os = "windows") {
        std::env::var_os("APPDATA").map(PathBuf::from)
    } else if cfg!(target_os = "macos") {
        home.map(|h| h.join("Library/Application Support"))
    } else {
        std::env::var_os("XDG_DATA_HOME")
            .filter(|d| !d.is_empty())
            .map(PathBuf::from)
            .or_else(|| home.map(|h| h.join(".local/share")))
    };
    base.unwrap_or_else(|| PathBuf::from(".")).join("geosketch")
}

/// True when a process with this id is running (known on Linux; elsewhere assumed not, which
/// at worst offers to recover a session that is still open in another window).
pub fn process_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        std::path::Path::new(&format!("/proc/{pid}")).exists()
    } else {
        false
    }
}
