//! The browser app (built by `web/build` into `web/dist/`) served to the browsers around, by
//! `geosketch web` and by the app while it shares a scene: static files only, with their
//! MIME types, no directory listing, and nothing outside the build's folder.

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::{TcpListener, TcpStream};
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{Context as _, bail};

/// The port the browser app is served on unless told otherwise.
pub const PORT: u16 = 8787;

/// The longest request head read, bytes: a browser's GET is far shorter.
const MAX_HEAD: usize = 16 * 1024;

/// How long a closing connection is drained (see [`respond`]).
const LINGER: Duration = Duration::from_secs(1);

/// How long a connection may take to send its request.
const READ_TIMEOUT: Duration = Duration::from_secs(10);

/// The files of the build this program carries, by their path in it (none unless it was
/// built with the `embed-web` feature; see `build.rs`).
static CARRIED: &[(&str, &[u8])] = include!(concat!(env!("OUT_DIR"), "/web_files.rs"));

/// A build of the browser app to serve.
#[derive(Clone, Debug)]
pub enum Build {
    /// In a folder (canonical, so that nothing outside it is served).
    Folder(PathBuf),
    /// Carried in this program: each file's path in the build, and its bytes.
    Carried(&'static [(&'static str, &'static [u8])]),
}

impl Build {
    /// The build in `dir`, once it is known to hold one.
    pub fn folder(dir: &Path) -> anyhow::Result<Build> {
        let root = dir
            .canonicalize()
            .with_context(|| format!("{}: no such folder", dir.display()))?;
        if !root.join("index.html").is_file() {
            bail!(
                "{} holds no index.html: build the browser app first with ./web/build",
                root.display()
            );
        }
        Ok(Build::Folder(root))
    }

    /// The file at `relative` (`/`-separated, checked by [`resolve`]): `None` when there is
    /// none.
    fn read(&self, relative: &str) -> Option<std::io::Result<Vec<u8>>> {
        match self {
            Build::Folder(root) => {
                // Only files inside the build: no listing, no links out of it.
                let file = root
                    .join(relative)
                    .canonicalize()
                    .ok()
                    .filter(|p| p.starts_with(root) && p.is_file())?;
                Some(std::fs::read(file))
            }
            Build::Carried(files) => files
                .iter()
                .find(|(path, _)| *path == relative)
                .map(|(_, bytes)| Ok(bytes.to_vec())),
        }
    }

    /// Where it is, for a message.
    pub fn describe(&self) -> String {
        match self {
            Build::Folder(root) => root.display().to_string(),
            Build::Carried(files) => {
                format!("the copy this program carries ({} files)", files.len())
            }
        }
    }
}

/// The built browser app: `web/dist` under the working folder, else in the checkout this
/// program was built in (`target/<profile>/geosketch` is two folders below it), else the
/// copy this program carries.
pub fn find_build() -> Option<Build> {
    let beside = std::env::current_exe()
        .ok()
        .and_then(|exe| Some(exe.parent()?.parent()?.parent()?.join("web/dist")));
    [Some(PathBuf::from("web/dist")), beside]
        .into_iter()
        .flatten()
        .find_map(|dir| Build::folder(&dir).ok())
        .or_else(|| (!CARRIED.is_empty()).then_some(Build::Carried(CARRIED)))
}

/// Answers the connections `listener` takes, each on a thread of its own (a classroom of
/// tablets, each asking for a few files), until `stop` is set.
pub fn serve_until(listener: TcpListener, build: Build, stop: &AtomicBool) -> std::io::Result<()> {
    crate::sync::session::accept_until(&listener, stop, |stream| {
        let Ok(stream) = stream else { return };
        let build = build.clone();
        let _ = std::thread::Builder::new()
            .name("geosketch web".into())
            .spawn(move || {
                if let Err(e) = serve(stream, &build) {
                    eprintln!("geosketch web: {e:#}");
                }
            });
    })
}

/// The browser app served on a thread of its own while this lives (the app's *Share*).
pub struct PageServer {
    /// The port it listens on.
    pub port: u16,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl PageServer {
    /// Serves `build` on `listen` (`0.0.0.0:8787`, say).
    pub fn start(listen: &str, build: Build) -> anyhow::Result<PageServer> {
        let listener =
            TcpListener::bind(listen).with_context(|| format!("could not listen on {listen}"))?;
        let port = listener.local_addr()?.port();
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let _ = serve_until(listener, build, &stop);
            })
        };
        Ok(PageServer {
            port,
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for PageServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A response's status line and body for an error.
fn status(code: u16) -> &'static str {
    match code {
        200 => "200 OK",
        400 => "400 Bad Request",
        404 => "404 Not Found",
        405 => "405 Method Not Allowed",
        _ => "500 Internal Server Error",
    }
}

/// Answers one request on `stream` (then closes it).
fn serve(stream: TcpStream, build: &Build) -> anyhow::Result<()> {
    stream.set_read_timeout(Some(READ_TIMEOUT))?;
    let mut reader = BufReader::new(stream.try_clone()?).take(MAX_HEAD as u64);
    let mut line = String::new();
    reader.read_line(&mut line)?;
    // The rest of the head, unread, is dropped with the connection.
    loop {
        let mut header = String::new();
        if reader.read_line(&mut header)? == 0 || header == "\r\n" || header == "\n" {
            break;
        }
    }
    let mut parts = line.split_whitespace();
    let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    let mut stream = stream;
    let head_only = method == "HEAD";
    if method != "GET" && !head_only {
        return respond(
            &mut stream,
            405,
            "text/plain",
            b"only GET and HEAD\n",
            false,
        );
    }
    let Some(path) = resolve(target) else {
        return respond(&mut stream, 400, "text/plain", b"bad path\n", head_only);
    };
    match build.read(&path) {
        Some(Ok(body)) => respond(&mut stream, 200, mime(Path::new(&path)), &body, head_only),
        Some(Err(_)) => respond(&mut stream, 500, "text/plain", b"unreadable\n", head_only),
        None => respond(&mut stream, 404, "text/plain", b"not found\n", head_only),
    }
}

/// The file a request target names under `root` (`/` is `index.html`), or `None` when it is
/// The file a request target names in the build, as a `/`-separated path (`/` is
/// `index.html`), or `None` when it is not a plain relative path (`..`, a backslash, a NUL,
/// bad percent-escapes).
fn resolve(target: &str) -> Option<String> {
    let path = target.split(['?', '#']).next()?;
    let path = percent_decode(path.strip_prefix('/')?)?;
    if path.contains(['\\', '\0']) {
        return None;
    }
    let relative = if path.is_empty() || path.ends_with('/') {
        format!("{path}index.html")
    } else {
        path
    };
    // Each part a name: no `..`, no `.`, no empty part (`//`), no root.
    let plain = relative.split('/').all(|part| {
        matches!(
            Path::new(part).components().next(),
            Some(Component::Normal(_))
        ) && part != "."
    });
    plain.then_some(relative)
}

/// `%XX` escapes decoded; `None` for a broken escape or bytes that are not UTF-8.
fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// The MIME type of a file of the build, by its extension.
fn mime(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()).unwrap_or("") {
        "html" => "text/html; charset=utf-8",
        "js" | "mjs" => "text/javascript; charset=utf-8",
        "wasm" => "application/wasm",
        "json" => "application/json",
        "webmanifest" => "application/manifest+json",
        "css" => "text/css; charset=utf-8",
        "svg" => "image/svg+xml",
        "png" => "image/png",
        "gsk" => "application/octet-stream",
        "txt" => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    }
}

fn respond(
    stream: &mut TcpStream,
    code: u16,
    content_type: &str,
    body: &[u8],
    head_only: bool,
) -> anyhow::Result<()> {
    // The page and its service worker are looked at again on every visit, so that a new build
    // reaches the browsers that have the old one cached.
    let head = format!(
        "HTTP/1.1 {}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\n\
         Cache-Control: no-cache\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
        status(code),
        body.len()
    );
    stream.write_all(head.as_bytes())?;
    if !head_only {
        stream.write_all(body)?;
    }
    stream.flush()?;
    // A close with unread bytes waiting (a header beyond the head's limit, a body sent with
    // a refused request) resets the connection and can lose the response: end our side,
    // then take what the browser still sends until it closes too, for a second at most.
    stream.shutdown(std::net::Shutdown::Write)?;
    stream.set_read_timeout(Some(LINGER))?;
    let mut sink = [0u8; 4096];
    while matches!(stream.read(&mut sink), Ok(n) if n > 0) {}
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_resolve_inside_the_build_only() {
        let at = |t: &str| resolve(t);
        assert_eq!(at("/").as_deref(), Some("index.html"));
        assert_eq!(at("/index.html?v=2").as_deref(), Some("index.html"));
        assert_eq!(at("/a%20b.js").as_deref(), Some("a b.js"));
        assert_eq!(at("/icons/").as_deref(), Some("icons/index.html"));
        for bad in [
            "/a//b",
            "/./a",
            "/../etc/passwd",
            "/a/../../b",
            "/%2e%2e/secret",
            "//etc/passwd",
            "/a\\b",
            "/%00",
            "/%zz",
            "/%e2%28",
            "relative",
            "",
        ] {
            assert_eq!(at(bad), None, "{bad}");
        }
    }

    /// A GET over loopback: the status line and the content type.
    fn get(port: u16, target: &str) -> (String, String) {
        let mut stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
        write!(stream, "GET {target} HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
        let mut answer = String::new();
        let _ = stream.read_to_string(&mut answer);
        let status = answer.lines().next().unwrap_or_default().to_string();
        let kind = answer
            .lines()
            .find_map(|l| l.strip_prefix("Content-Type: "))
            .unwrap_or_default()
            .to_string();
        (status, kind)
    }

    #[test]
    fn a_page_server_serves_the_build_while_it_lives() {
        let dir = std::env::temp_dir().join(format!("geosketch-pages-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("index.html"), "<!doctype html>").unwrap();
        std::fs::write(dir.join("app_bg.wasm"), b"\0asm").unwrap();
        assert!(Build::folder(&dir.join("missing")).is_err());
        let server = PageServer::start("127.0.0.1:0", Build::folder(&dir).unwrap()).unwrap();
        let port = server.port;
        assert_eq!(
            get(port, "/"),
            ("HTTP/1.1 200 OK".into(), "text/html; charset=utf-8".into())
        );
        assert_eq!(
            get(port, "/app_bg.wasm"),
            ("HTTP/1.1 200 OK".into(), "application/wasm".into())
        );
        assert_eq!(get(port, "/../index.html").0, "HTTP/1.1 400 Bad Request");
        assert_eq!(get(port, "/nothing.js").0, "HTTP/1.1 404 Not Found");
        drop(server);
        assert!(
            TcpStream::connect(("127.0.0.1", port)).is_err(),
            "it stops with the sharing"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_carried_build_is_served_from_memory() {
        static FILES: &[(&str, &[u8])] = &[
            ("index.html", b"<!doctype html>"),
            ("app_bg.wasm", b"\0asm"),
        ];
        let server = PageServer::start("127.0.0.1:0", Build::Carried(FILES)).unwrap();
        assert_eq!(
            get(server.port, "/"),
            ("HTTP/1.1 200 OK".into(), "text/html; charset=utf-8".into())
        );
        assert_eq!(get(server.port, "/app_bg.wasm").1, "application/wasm");
        assert_eq!(get(server.port, "/other.js").0, "HTTP/1.1 404 Not Found");
    }

    #[test]
    fn the_wasm_module_has_its_mime_type() {
        assert_eq!(
            mime(Path::new("x/geosketch_web_bg.wasm")),
            "application/wasm"
        );
        assert!(mime(Path::new("index.html")).starts_with("text/html"));
        assert!(mime(Path::new("geosketch_web.js")).starts_with("text/javascript"));
    }
}
