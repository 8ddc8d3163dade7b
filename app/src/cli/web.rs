//! `geosketch web`: serves the browser app (built by `web/build` into `web/dist/`) to the
//! browsers around: static files only, with their MIME types, no directory listing, and
//! nothing outside the build's folder.

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::{TcpListener, TcpStream};
use std::path::{Component, Path, PathBuf};
use std::time::Duration;

use anyhow::{Context as _, bail};

/// The port `geosketch web` listens on unless told otherwise.
pub(super) const PORT: u16 = 8787;

/// The longest request head read, bytes: a browser's GET is far shorter.
const MAX_HEAD: usize = 16 * 1024;

/// How long a closing connection is drained (see [`respond`]).
const LINGER: Duration = Duration::from_secs(1);

/// How long a connection may take to send its request.
const READ_TIMEOUT: Duration = Duration::from_secs(10);

/// `geosketch web`'s options.
#[derive(clap::Args, Debug)]
pub(super) struct WebArgs {
    /// The address and port to listen on (0.0.0.0 for every network of this machine).
    #[arg(long, value_name = "ADDR:PORT", default_value_t = format!("0.0.0.0:{PORT}"))]
    listen: String,
    /// The built browser app to serve (default: web/dist under the working folder, else
    /// beside this program's checkout).
    #[arg(long, value_name = "DIR")]
    dir: Option<PathBuf>,
}

/// Runs the server until the process is stopped.
pub(super) fn run(args: WebArgs) -> anyhow::Result<()> {
    let dir = match args.dir {
        Some(d) => d,
        None => default_dir()?,
    };
    let root = dir
        .canonicalize()
        .with_context(|| format!("{}: no such folder", dir.display()))?;
    if !root.join("index.html").is_file() {
        bail!(
            "{} holds no index.html: build the browser app first with ./web/build",
            root.display()
        );
    }
    let listener =
        TcpListener::bind(&args.listen).with_context(|| format!("listening on {}", args.listen))?;
    let address = listener.local_addr().context("the listening address")?;
    let mut banner = if address.ip().is_unspecified() {
        format!(
            "serving the browser app on http://127.0.0.1:{port}/ (this machine) and on port {port} of this machine's network addresses\n",
            port = address.port()
        )
    } else {
        format!("serving the browser app on http://{address}/\n")
    };
    if !address.ip().is_loopback() {
        banner.push_str(
            "note: browsers draw with WebGPU and work offline only on pages from localhost or over HTTPS; \
             a tablet that opens this machine's address over plain HTTP gets the page without them\n",
        );
    }
    banner.push_str(&format!("from {}\n", root.display()));
    // The server goes on when nobody reads what it prints (its output closed).
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(banner.as_bytes()).and_then(|()| out.flush());
    drop(out);
    for stream in listener.incoming() {
        let Ok(stream) = stream else { continue };
        let root = root.clone();
        // One thread per connection: a classroom of tablets, each asking for a few files.
        let _ = std::thread::Builder::new()
            .name("geosketch web".into())
            .spawn(move || {
                if let Err(e) = serve(stream, &root) {
                    eprintln!("geosketch web: {e:#}");
                }
            });
    }
    Ok(())
}

/// `web/dist` under the working folder, else in the checkout this program was built in
/// (`target/<profile>/geosketch` is two folders below it).
fn default_dir() -> anyhow::Result<PathBuf> {
    let here = PathBuf::from("web/dist");
    if here.join("index.html").is_file() {
        return Ok(here);
    }
    let beside = std::env::current_exe()
        .ok()
        .and_then(|exe| Some(exe.parent()?.parent()?.parent()?.join("web/dist")))
        .filter(|d| d.join("index.html").is_file());
    beside.context(
        "no built browser app in web/dist: build it with ./web/build, or name its folder with --dir",
    )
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
fn serve(stream: TcpStream, root: &Path) -> anyhow::Result<()> {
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
    let Some(path) = resolve(root, target) else {
        return respond(&mut stream, 400, "text/plain", b"bad path\n", head_only);
    };
    // Only files inside the build: no listing, no links out of it.
    let file = path
        .canonicalize()
        .ok()
        .filter(|p| p.starts_with(root) && p.is_file());
    match file.map(std::fs::read) {
        Some(Ok(body)) => respond(&mut stream, 200, mime(&path), &body, head_only),
        Some(Err(_)) => respond(&mut stream, 500, "text/plain", b"unreadable\n", head_only),
        None => respond(&mut stream, 404, "text/plain", b"not found\n", head_only),
    }
}

/// The file a request target names under `root` (`/` is `index.html`), or `None` when it is
/// not a plain relative path (`..`, a backslash, a NUL, bad percent-escapes).
fn resolve(root: &Path, target: &str) -> Option<PathBuf> {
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
    let relative = Path::new(&relative);
    if !relative
        .components()
        .all(|c| matches!(c, Component::Normal(_)))
    {
        return None;
    }
    Some(root.join(relative))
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
    fn targets_resolve_inside_the_root_only() {
        let root = Path::new("/srv/app");
        let at = |t: &str| resolve(root, t);
        assert_eq!(at("/"), Some(root.join("index.html")));
        assert_eq!(at("/index.html?v=2"), Some(root.join("index.html")));
        assert_eq!(at("/a%20b.js"), Some(root.join("a b.js")));
        assert_eq!(at("/icons/"), Some(root.join("icons/index.html")));
        for bad in [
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
