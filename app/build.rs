//! With the `embed-web` feature, the program carries the browser app's build: this lists the
//! files of `web/dist` (or of the folder `GEOSKETCH_WEB_DIST` names) for `pages.rs` to
//! include. Without it the list is empty.

use std::error::Error;
use std::path::{Path, PathBuf};

fn main() -> Result<(), Box<dyn Error>> {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=GEOSKETCH_WEB_DIST");
    let out = PathBuf::from(std::env::var_os("OUT_DIR").ok_or("no OUT_DIR")?);
    let mut code = String::from("&[\n");
    if std::env::var_os("CARGO_FEATURE_EMBED_WEB").is_some() {
        let dir = match std::env::var_os("GEOSKETCH_WEB_DIST") {
            Some(d) => PathBuf::from(d),
            None => Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").ok_or("no manifest")?)
                .join("../web/dist"),
        };
        println!("cargo:rerun-if-changed={}", dir.display());
        let root = dir.canonicalize().map_err(|e| {
            format!(
                "the embed-web feature carries the browser app, and {} is not there ({e}): build it first with ./web/build",
                dir.display()
            )
        })?;
        if !root.join("index.html").is_file() {
            return Err(format!(
                "{} holds no index.html: build it with ./web/build",
                root.display()
            )
            .into());
        }
        let mut files = Vec::new();
        list(&root, &root, &mut files)?;
        files.sort();
        for (relative, path) in files {
            code.push_str(&format!("    ({relative:?}, include_bytes!({path:?})),\n"));
        }
    }
    code.push(']');
    std::fs::write(out.join("web_files.rs"), code)?;
    Ok(())
}

/// Every file under `dir`, as its `/`-separated path under `root` and its full path.
fn list(root: &Path, dir: &Path, files: &mut Vec<(String, String)>) -> Result<(), Box<dyn Error>> {
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.is_dir() {
            list(root, &path, files)?;
        } else if path.is_file() {
            let relative = path.strip_prefix(root)?;
            let parts: Vec<String> = relative
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            files.push((parts.join("/"), path.to_string_lossy().into_owned()));
        }
    }
    Ok(())
}
