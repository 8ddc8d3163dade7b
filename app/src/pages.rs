//! The browser app (built by `web/build` into `web/dist/`) served to the browsers around, by
//! `geosketch web` and by the app while it shares a scene: static files only, with their
//! MIME types, no directory listing, and nothing outside the build's folder.

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{Context as _, bail};

use crate::sync::live::{AUTHORITY_PATH, SYNC_PATH};
use crate::tls::{Identity, Wire};

/// The port the browser app is served on unless told otherwise.
pub const PORT: u16 = 8787;

/// The longest request head read, bytes: a browser's GET is far shorter.
const MAX_HEAD: usize = 16 * 1024;

/// How long a closing connection is drained (see [`respond`]).
const LINGER: Duration = Duration::from_secs(1);

/// How long passing a WebSocket on waits for one side before looking at the other.
const PASS_TICK: Duration = Duration::from_millis(4);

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

/// What a page server serves: the build, over TLS or not, and the sharing it passes
/// WebSockets on to.
#[derive(Clone)]
pub struct Site {
    /// The browser app.
    pub build: Build,
    /// TLS, when the browsers are to get HTTPS: a request in the clear is then sent on to
    /// the same address over HTTPS (all but the authority's certificate, which a tablet
    /// fetches before it trusts the page).
    pub tls: Option<Arc<Identity>>,
    /// Where the sharing listens: a WebSocket opened at `/sync` is passed on to it, so that
    /// a page joins on its own address (a browser lets an HTTPS page open only `wss://`, and
    /// a certificate accepted for the page holds for that address).
    pub sync: Option<SocketAddr>,
}

impl Site {
    /// `build`, in the clear, alone.
    pub fn plain(build: Build) -> Site {
        Site {
            build,
            tls: None,
            sync: None,
        }
    }
}

/// Answers the connections `listener` takes, each on a thread of its own (a classroom of
/// tablets, each asking for a few files), until `stop` is set.
pub fn serve_until(listener: TcpListener, site: Site, stop: &AtomicBool) -> std::io::Result<()> {
    crate::sync::session::accept_until(&listener, stop, |stream| {
        let Ok(stream) = stream else { return };
        let site = site.clone();
        let _ = std::thread::Builder::new()
            .name("geosketch web".into())
            .spawn(move || {
                if let Err(e) = serve(stream, &site) {
                    eprintln!("the page server: {e:#}");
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
    /// Serves `site` on `listen` (`0.0.0.0:8787`, say).
    pub fn start(listen: &str, site: Site) -> anyhow::Result<PageServer> {
        let listener =
            TcpListener::bind(listen).with_context(|| format!("could not listen on {listen}"))?;
        let port = listener.local_addr()?.port();
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let _ = serve_until(listener, site, &stop);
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

/// A request's head: its first line and the headers this server reads.
#[derive(Debug, Default)]
struct Head {
    method: String,
    target: String,
    host: Option<String>,
    upgrade: bool,
    /// The head as it came, for passing on.
    raw: Vec<u8>,
}

/// Reads a request's head (at most [`MAX_HEAD`] bytes; the rest is left unread).
fn read_head(wire: &mut Wire) -> std::io::Result<Head> {
    let mut reader = BufReader::new(wire.take(MAX_HEAD as u64));
    let mut head = Head::default();
    let mut line = String::new();
    reader.read_line(&mut line)?;
    head.raw.extend_from_slice(line.as_bytes());
    let mut parts = line.split_whitespace();
    head.method = parts.next().unwrap_or("").to_string();
    head.target = parts.next().unwrap_or("").to_string();
    loop {
        let mut header = String::new();
        if reader.read_line(&mut header)? == 0 {
            break;
        }
        head.raw.extend_from_slice(header.as_bytes());
        if header == "\r\n" || header == "\n" {
            break;
        }
        if let Some((name, value)) = header.split_once(':') {
            let value = value.trim();
            match name.trim().to_ascii_lowercase().as_str() {
                "host" => head.host = Some(value.to_string()),
                "upgrade" => head.upgrade = value.eq_ignore_ascii_case("websocket"),
                _ => {}
            }
        }
    }
    // A client speaks first only after the head (a WebSocket after its answer), so nothing
    // read ahead is lost.
    head.raw.extend_from_slice(reader.buffer());
    Ok(head)
}

/// Answers one request on `stream` (then closes it), or passes a WebSocket on to the sharing.
fn serve(stream: TcpStream, site: &Site) -> anyhow::Result<()> {
    stream.set_read_timeout(Some(READ_TIMEOUT))?;
    stream.set_write_timeout(Some(READ_TIMEOUT))?;
    let mut wire = Wire::accept(stream, site.tls.as_ref().map(|t| &t.config))?;
    let head = match read_head(&mut wire) {
        Ok(head) => head,
        // A connection a browser opened ahead and never used, or closed: nothing to answer.
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::WouldBlock
                    | std::io::ErrorKind::TimedOut
                    | std::io::ErrorKind::UnexpectedEof
                    | std::io::ErrorKind::ConnectionReset
            ) =>
        {
            return Ok(());
        }
        Err(e) if refused_certificate(&e) => {
            anyhow::bail!(
                "a browser refused this machine's certificate (until its user accepts it, or \
                 the device trusts this machine's authority)"
            )
        }
        Err(e) => return Err(e.into()),
    };
    let head_only = head.method == "HEAD";
    if head.method != "GET" && !head_only {
        return respond(&mut wire, 405, "text/plain", b"only GET and HEAD\n", false);
    }
    let Some(path) = resolve(&head.target) else {
        return respond(&mut wire, 400, "text/plain", b"bad path\n", head_only);
    };
    if let Some(identity) = &site.tls {
        if path == AUTHORITY_PATH {
            let pem = identity.authority_pem.as_bytes();
            return respond(&mut wire, 200, "application/x-x509-ca-cert", pem, head_only);
        }
        if !wire.is_sealed() {
            let Some(host) = head.host.filter(|h| !h.contains(['\r', '\n'])) else {
                return respond(&mut wire, 400, "text/plain", b"no host\n", head_only);
            };
            let to = format!("https://{host}{}", head.target);
            return redirect(&mut wire, &to);
        }
    }
    if path == SYNC_PATH {
        return match (site.sync, head.upgrade) {
            (Some(to), true) => pass_on(wire, &head.raw, to),
            _ => respond(
                &mut wire,
                404,
                "text/plain",
                b"nothing shared here\n",
                head_only,
            ),
        };
    }
    match site.build.read(&path) {
        Some(Ok(body)) => respond(&mut wire, 200, mime(Path::new(&path)), &body, head_only),
        Some(Err(_)) => respond(&mut wire, 500, "text/plain", b"unreadable\n", head_only),
        None => respond(&mut wire, 404, "text/plain", b"not found\n", head_only),
    }
}

/// Whether `e` is a browser's refusal of this machine's certificate.
fn refused_certificate(e: &std::io::Error) -> bool {
    use rustls::AlertDescription as Alert;
    e.get_ref()
        .and_then(|inner| inner.downcast_ref::<rustls::Error>())
        .is_some_and(|tls| {
            matches!(
                tls,
                rustls::Error::AlertReceived(
                    Alert::CertificateUnknown | Alert::UnknownCA | Alert::BadCertificate
                )
            )
        })
}

/// Passes the WebSocket opened by `head` on to the sharing at `to`, and the bytes both ways
/// until either side closes. The sharing pairs and seals on its own; this only carries.
fn pass_on(mut wire: Wire, head: &[u8], to: SocketAddr) -> anyhow::Result<()> {
    let mut inside = TcpStream::connect_timeout(&to, READ_TIMEOUT)
        .with_context(|| format!("the sharing at {to} does not answer"))?;
    inside.set_nodelay(true)?;
    wire.tcp().set_nodelay(true)?;
    inside.set_read_timeout(Some(PASS_TICK))?;
    wire.tcp().set_read_timeout(Some(PASS_TICK))?;
    inside.set_write_timeout(Some(READ_TIMEOUT))?;
    inside.write_all(head)?;
    let mut buffer = vec![0u8; 64 * 1024];
    let waiting = |e: &std::io::Error| {
        matches!(
            e.kind(),
            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
        )
    };
    let result = loop {
        match wire.read(&mut buffer) {
            Ok(0) => break Ok(()),
            Ok(n) => inside.write_all(&buffer[..n])?,
            Err(e) if waiting(&e) => {}
            Err(e) => break Err(e),
        }
        match inside.read(&mut buffer) {
            Ok(0) => break Ok(()),
            Ok(n) => {
                wire.write_all(&buffer[..n])?;
                wire.flush()?;
            }
            Err(e) if waiting(&e) => {}
            Err(e) => break Err(e),
        }
    };
    let _ = wire.finish();
    let _ = inside.shutdown(std::net::Shutdown::Both);
    // A page gone without a goodbye is the sharing's to notice, not an error here.
    result.or_else(|e| match e.kind() {
        std::io::ErrorKind::ConnectionReset
        | std::io::ErrorKind::BrokenPipe
        | std::io::ErrorKind::UnexpectedEof => Ok(()),
        _ => Err(e.into()),
    })
}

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
    wire: &mut Wire,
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
    wire.write_all(head.as_bytes())?;
    if !head_only {
        wire.write_all(body)?;
    }
    close(wire)
}

/// Sends the browser on to `to`, permanently (the page is always on HTTPS there).
fn redirect(wire: &mut Wire, to: &str) -> anyhow::Result<()> {
    let head = format!(
        "HTTP/1.1 301 Moved Permanently\r\nLocation: {to}\r\nContent-Length: 0\r\n\
         Connection: close\r\n\r\n"
    );
    wire.write_all(head.as_bytes())?;
    close(wire)
}

/// Ends a response. A close with unread bytes waiting (a header beyond the head's limit, a
/// body sent with a refused request) resets the connection and can lose the response: end
/// our side, then take what the browser still sends until it closes too, for a second at
/// most.
fn close(wire: &mut Wire) -> anyhow::Result<()> {
    wire.flush()?;
    wire.finish()?;
    wire.tcp().set_read_timeout(Some(LINGER))?;
    let mut sink = [0u8; 4096];
    while matches!(wire.read(&mut sink), Ok(n) if n > 0) {}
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
        let server =
            PageServer::start("127.0.0.1:0", Site::plain(Build::folder(&dir).unwrap())).unwrap();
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
        let server = PageServer::start("127.0.0.1:0", Site::plain(Build::Carried(FILES))).unwrap();
        assert_eq!(
            get(server.port, "/"),
            ("HTTP/1.1 200 OK".into(), "text/html; charset=utf-8".into())
        );
        assert_eq!(get(server.port, "/app_bg.wasm").1, "application/wasm");
        assert_eq!(get(server.port, "/other.js").0, "HTTP/1.1 404 Not Found");
    }

    static PAGE: &[(&str, &[u8])] = &[("index.html", b"<!doctype html>")];

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("geosketch-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    /// A TLS connection to loopback's `port` from a client that trusts `authority` (PEM).
    fn tls_to(
        port: u16,
        authority: &str,
    ) -> std::io::Result<rustls::StreamOwned<rustls::ClientConnection, TcpStream>> {
        use rustls::pki_types::pem::PemObject as _;
        let mut roots = rustls::RootCertStore::empty();
        roots
            .add(rustls::pki_types::CertificateDer::from_pem_slice(authority.as_bytes()).unwrap())
            .unwrap();
        let config = rustls::ClientConfig::builder_with_provider(crate::tls::provider())
            .with_safe_default_protocol_versions()
            .unwrap()
            .with_root_certificates(roots)
            .with_no_client_auth();
        let name = rustls::pki_types::ServerName::try_from("127.0.0.1").unwrap();
        let connection = rustls::ClientConnection::new(Arc::new(config), name).unwrap();
        let mut stream =
            rustls::StreamOwned::new(connection, TcpStream::connect(("127.0.0.1", port))?);
        while stream.conn.is_handshaking() {
            stream.conn.complete_io(&mut stream.sock)?;
        }
        Ok(stream)
    }

    /// The whole answer to a GET of `target` over `stream`.
    fn answer(mut stream: impl std::io::Read + std::io::Write, target: &str) -> String {
        write!(stream, "GET {target} HTTP/1.1\r\nHost: 127.0.0.1:9\r\n\r\n").unwrap();
        let mut answer = Vec::new();
        let _ = stream.read_to_end(&mut answer);
        String::from_utf8_lossy(&answer).into_owned()
    }

    #[test]
    fn over_https_the_page_reaches_a_client_that_trusts_the_authority_only() {
        let dir = scratch("tls");
        // A network's address may be public (192.0.2.2 stands for one): the certificate
        // holds for it too, and still for loopback.
        let public = [std::net::IpAddr::from([192, 0, 2, 2])];
        let identity = Identity::load_or_make(&dir, &public).unwrap();
        let again = Identity::load_or_make(&dir, &public).unwrap();
        assert_eq!(
            again.fingerprint, identity.fingerprint,
            "the authority is kept"
        );
        assert_eq!(identity.fingerprint.len(), 32 * 3 - 1);
        let stranger = Identity::load_or_make(&scratch("tls-other"), &[]).unwrap();
        assert_ne!(stranger.fingerprint, identity.fingerprint);
        let site = Site {
            tls: Some(Arc::new(identity)),
            ..Site::plain(Build::Carried(PAGE))
        };
        let authority = site.tls.as_ref().unwrap().authority_pem.clone();
        let server = PageServer::start("127.0.0.1:0", site).unwrap();
        let port = server.port;

        let page = answer(tls_to(port, &authority).unwrap(), "/");
        assert!(page.starts_with("HTTP/1.1 200 OK"), "{page}");
        assert!(page.ends_with("<!doctype html>"), "{page}");
        assert!(
            tls_to(port, &stranger.authority_pem).is_err(),
            "another machine's authority does not vouch for this one"
        );

        let plain = || TcpStream::connect(("127.0.0.1", port)).unwrap();
        let moved = answer(plain(), "/index.html?v=1");
        assert!(moved.starts_with("HTTP/1.1 301"), "{moved}");
        assert!(
            moved.contains("Location: https://127.0.0.1:9/index.html?v=1\r\n"),
            "{moved}"
        );
        let offered = answer(plain(), &format!("/{AUTHORITY_PATH}"));
        assert!(offered.contains("application/x-x509-ca-cert"), "{offered}");
        assert!(offered.ends_with(&authority), "{offered}");
        let _ = std::fs::remove_dir_all(&dir);
        let _ = std::fs::remove_dir_all(scratch("tls-other"));
    }

    #[test]
    fn a_websocket_at_sync_is_passed_on_to_the_sharing() {
        // The sharing's stand-in: a WebSocket that sends back what it gets.
        let sharing = TcpListener::bind("127.0.0.1:0").unwrap();
        let to = sharing.local_addr().unwrap();
        std::thread::spawn(move || {
            let (stream, _) = sharing.accept().unwrap();
            let mut socket = tungstenite::accept(stream).unwrap();
            while let Ok(m) = socket.read() {
                if m.is_binary() && socket.send(m).is_err() {
                    break;
                }
            }
        });
        let dir = scratch("tls-sync");
        let site = Site {
            tls: Some(Arc::new(Identity::load_or_make(&dir, &[]).unwrap())),
            sync: Some(to),
            ..Site::plain(Build::Carried(PAGE))
        };
        let authority = site.tls.as_ref().unwrap().authority_pem.clone();
        let server = PageServer::start("127.0.0.1:0", site).unwrap();
        let url = format!("wss://127.0.0.1:{}/{SYNC_PATH}", server.port);
        let (mut socket, _) =
            tungstenite::client(url.as_str(), tls_to(server.port, &authority).unwrap()).unwrap();
        // Small, and larger than any one read or TLS record.
        for size in [5usize, 300_000] {
            let sent: Vec<u8> = (0..size).map(|i| (i % 251) as u8).collect();
            socket
                .send(tungstenite::Message::Binary(sent.clone().into()))
                .unwrap();
            let back = loop {
                match socket.read().unwrap() {
                    tungstenite::Message::Binary(b) => break b.to_vec(),
                    _ => continue,
                }
            };
            assert_eq!(back, sent);
        }
        let _ = socket.close(None);
        let _ = std::fs::remove_dir_all(&dir);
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
