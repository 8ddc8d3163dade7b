//! *Share* and *Join* in the app: the document's copy synced live with other devices.
//!
//! The app keeps a [`SharedCopy`] in its data folder (`sync/shared.gsk` when sharing,
//! `sync/joined.gsk` when joined), with its journal; connections merge into it on their own
//! threads. Once per frame the shell calls [`Live::sync`]: the document's new edits go into
//! the shared copy (and so out to the other devices), and the shared copy's new edits come
//! into the document (a merge, not an undo step).

#[cfg(not(target_arch = "wasm32"))]
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
#[cfg(not(target_arch = "wasm32"))]
use std::thread::JoinHandle;
use std::time::Duration;

#[cfg(not(target_arch = "wasm32"))]
use anyhow::Context as _;
#[cfg(not(target_arch = "wasm32"))]
use geosketch_core::file::save_mergeable;
use geosketch_core::merge::Mergeable;
use web_time::Instant;

#[cfg(not(target_arch = "wasm32"))]
use super::channel::pairing_code;
use super::copy::SharedCopy;
#[cfg(not(target_arch = "wasm32"))]
use super::copy::journal_path;
use super::protocol::Preview;
#[cfg(not(target_arch = "wasm32"))]
use super::session::{self, Until};

/// The port the app shares on (the command line's default too).
pub const PORT: u16 = 47_600;

/// Where a page opens its WebSocket to the sharing, on its own server.
pub const SYNC_PATH: &str = "sync";

/// Where the page server hands out the certificate of this machine's authority, for a tablet
/// to trust.
pub const AUTHORITY_PATH: &str = "geosketch-authority.crt";

/// The shortest time between two sends of the document's edits: a dragged slider's changes
/// go out 20 times a second, each one journalled, not once a frame.
pub const PUSH_INTERVAL: Duration = Duration::from_millis(50);

/// Which side of the sharing this device is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Role {
    /// This device shares: the others join at `address` with `code`.
    Host {
        /// `ws://ADDRESS:PORT` as the others reach it.
        address: String,
        /// The pairing code.
        code: String,
        /// Where the browser app is served beside the sharing, when this device has a build
        /// of it: a page opened there joins with the invitation.
        page: Option<Page>,
    },
    /// This device joined the scene shared at `url`.
    Guest {
        /// The host's address.
        url: String,
    },
}

/// The browser app served beside a sharing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Page {
    /// Its address, `https://ADDRESS:PORT/` (or `http://` where TLS could not be set up).
    pub url: String,
    /// The SHA-256 fingerprint of the authority that signs its certificate, over HTTPS.
    pub fingerprint: Option<String>,
}

impl Page {
    /// Where a page from it opens its WebSocket: on its own address (its server passes it on
    /// to the sharing), `wss://` from an HTTPS page.
    pub fn sync_url(&self) -> String {
        let (scheme, rest) = match self.url.strip_prefix("https://") {
            Some(rest) => ("wss", rest),
            None => ("ws", self.url.strip_prefix("http://").unwrap_or(&self.url)),
        };
        format!("{scheme}://{}/{}", rest.trim_end_matches('/'), SYNC_PATH)
    }

    /// The page's address with `code`'s invitation, which joins when opened: the
    /// invitation rides in the fragment, which the browser keeps to itself.
    pub fn joining(&self, code: &str) -> String {
        Invitation {
            url: self.sync_url(),
            code: code.to_string(),
        }
        .page_url(&self.url)
    }
}

/// What a device joins with: an address and a code, typed, or read from a QR code's text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Invitation {
    /// `ws://ADDRESS:PORT`.
    pub url: String,
    /// The pairing code.
    pub code: String,
}

impl Invitation {
    /// The text a QR code holds: `geosketch://join?url=ws://ADDRESS:PORT&code=CODE`.
    pub fn to_text(&self) -> String {
        format!("geosketch://join?url={}&code={}", self.url, self.code)
    }

    /// The address of the page `page` (`http://ADDRESS:PORT/`, where `geosketch web` serves
    /// the browser app) that joins this scene when opened: the invitation rides in the
    /// fragment, which the browser keeps to itself.
    pub fn page_url(&self, page: &str) -> String {
        format!("{page}#join?url={}&code={}", self.url, self.code)
    }

    /// An invitation from what was typed: the QR code's text, a page address that holds one
    /// ([`Invitation::page_url`]), or an address (`ws://` and the port may be left out;
    /// `wss://` and the page server's `/sync` for a page) with a code typed apart.
    pub fn parse(address: &str, code: &str) -> Result<Invitation, String> {
        let address = address.trim();
        let query = address.strip_prefix("geosketch://join?").or_else(|| {
            (address.starts_with("http://") || address.starts_with("https://"))
                .then(|| address.split_once("#join?").map(|(_, q)| q))
                .flatten()
        });
        if let Some(query) = query {
            let mut url = None;
            let mut code = None;
            for pair in query.split('&') {
                match pair.split_once('=') {
                    Some(("url", v)) => url = Some(v.to_string()),
                    Some(("code", v)) => code = Some(v.to_string()),
                    _ => {}
                }
            }
            return match (url, code) {
                (Some(url), Some(code)) => Invitation::parse(&url, &code),
                _ => Err("that invitation lacks its address or its code".into()),
            };
        }
        if address.is_empty() {
            return Err("type the address the sharing device shows".into());
        }
        let code = code.trim();
        if code.chars().filter(char::is_ascii_alphanumeric).count() == 0 {
            return Err("type the pairing code the sharing device shows".into());
        }
        let (scheme, bare) = match address.strip_prefix("wss://") {
            Some(rest) => ("wss", rest),
            None => ("ws", address.strip_prefix("ws://").unwrap_or(address)),
        };
        let bare = bare.trim_end_matches('/');
        let sync = format!("/{}", SYNC_PATH);
        let (bare, path) = match bare.strip_suffix(sync.as_str()) {
            Some(b) => (b, sync.as_str()),
            None => (bare, ""),
        };
        if bare.is_empty() || bare.contains(char::is_whitespace) || bare.contains('/') {
            return Err(format!("{address:?} is not an address"));
        }
        // A port given, or the default (an IPv6 address in brackets may hold colons).
        let has_port = bare
            .rsplit_once(':')
            .is_some_and(|(host, port)| !host.ends_with(':') && port.parse::<u16>().is_ok());
        let url = if has_port {
            format!("{scheme}://{bare}{path}")
        } else {
            format!("{scheme}://{bare}:{PORT}{path}")
        };
        Ok(Invitation {
            url,
            code: code.to_string(),
        })
    }
}

/// This device's name as the others see it.
#[cfg(not(target_arch = "wasm32"))]
pub fn device_name() -> String {
    std::env::var("HOSTNAME")
        .ok()
        .or_else(|| std::env::var("COMPUTERNAME").ok())
        .or_else(|| {
            std::fs::read_to_string("/etc/hostname")
                .ok()
                .map(|s| s.trim().to_string())
        })
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| "geosketch".into())
}

/// A page's name as the others see it: the kind of device it runs on (pages are not told
/// the device's name) and four hex digits, so that a class of iPads can tell theirs apart.
#[cfg(target_arch = "wasm32")]
pub fn device_name() -> String {
    let agent = web_sys::window()
        .and_then(|w| w.navigator().user_agent().ok())
        .unwrap_or_default();
    let touch = web_sys::window().map_or(0, |w| w.navigator().max_touch_points());
    // iPadOS says "Macintosh" unless asked for the mobile site; a Mac has no touch screen.
    let kind = if agent.contains("iPad") || (agent.contains("Macintosh") && touch > 1) {
        "iPad"
    } else if agent.contains("Android") {
        "Android"
    } else if agent.contains("iPhone") {
        "iPhone"
    } else {
        "browser"
    };
    format!("{kind} {:04x}", crate::document::fresh_replica().0 & 0xffff)
}

/// This device's address on the local network, as the others would reach it: the one its
/// route to the outside goes through (found without sending anything), or loopback.
#[cfg(not(target_arch = "wasm32"))]
pub fn local_address() -> std::net::IpAddr {
    let routed = std::net::UdpSocket::bind("0.0.0.0:0").and_then(|s| {
        // A UDP "connection" only picks the route; nothing is sent. 192.0.2.1 is an address
        // reserved for documentation, never a real host.
        s.connect("192.0.2.1:9")?;
        s.local_addr()
    });
    match routed {
        Ok(a) if !a.ip().is_unspecified() => a.ip(),
        _ => std::net::IpAddr::from([127, 0, 0, 1]),
    }
}

/// What keeps the connections going.
enum Driver {
    /// Threads of their own: the connections, and the keeper of the copy's file (the
    /// desktop).
    #[cfg(not(target_arch = "wasm32"))]
    Threads(Vec<JoinHandle<()>>),
    /// The page's WebSocket, driven at each [`Live::poll`].
    #[cfg(target_arch = "wasm32")]
    Page(super::page::PageLink),
}

/// The browser app served while the sharing lasts.
#[cfg(not(target_arch = "wasm32"))]
type Pages = Option<crate::pages::PageServer>;
#[cfg(target_arch = "wasm32")]
type Pages = ();

/// A live sharing or joining.
pub struct Live {
    /// Which side this device is.
    pub role: Role,
    copy: Arc<SharedCopy>,
    stop: Arc<AtomicBool>,
    driver: Driver,
    /// Stops serving the browser app when dropped.
    _pages: Pages,
    /// What happened, newest last (a few lines).
    log: Arc<Mutex<Vec<String>>>,
    /// Why joining stopped for good (a wrong code), if it did.
    failed: Arc<Mutex<Option<String>>>,
    /// The shared copy's generation the document has, and the document revision the shared
    /// copy has.
    pulled: u64,
    pushed: Option<u64>,
    pushed_at: Option<Instant>,
    /// The name this device's drawings go by (its name and replica, unique).
    drawing_key: String,
    /// The drawings' generation last handed out.
    drawings_seen: u64,
}

#[cfg(not(target_arch = "wasm32"))]
fn sync_path(dir: &Path, name: &str) -> anyhow::Result<PathBuf> {
    let dir = dir.join("sync");
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("could not make the folder {}", dir.display()))?;
    Ok(dir.join(name))
}

fn logger(
    log: &Arc<Mutex<Vec<String>>>,
    wake: Arc<dyn Fn() + Send + Sync>,
) -> Box<dyn Fn(&str) + Send + Sync> {
    let log = log.clone();
    Box::new(move |line: &str| {
        let mut l = log.lock().unwrap_or_else(|p| p.into_inner());
        l.push(line.to_string());
        let n = l.len();
        if n > 8 {
            l.drain(..n - 8);
        }
        drop(l);
        wake();
    })
}

/// Calls `keep` on the copy every so often until `stop`.
#[cfg(not(target_arch = "wasm32"))]
fn keeper(copy: Arc<SharedCopy>, stop: Arc<AtomicBool>) -> JoinHandle<()> {
    std::thread::spawn(move || {
        while !stop.load(Ordering::Relaxed) {
            if let Err(e) = copy.keep() {
                (copy.say)(&format!("could not write the shared copy: {e:#}"));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    })
}

impl Live {
    /// Shares `doc` (the document's copy) on `listen` (`0.0.0.0:47600`, say), as the device
    /// named `me`. `wake` is called from other threads when something changed.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn share(
        doc: &Mergeable,
        data_dir: &Path,
        listen: &str,
        me: &str,
        wake: Arc<dyn Fn() + Send + Sync>,
    ) -> anyhow::Result<Live> {
        let path = sync_path(data_dir, "shared.gsk")?;
        // A shared copy left by an earlier sharing of another scene is not this one's.
        let _ = std::fs::remove_file(&path);
        let _ = std::fs::remove_file(journal_path(&path));
        save_mergeable(&path, doc)?;
        let log = Arc::new(Mutex::new(Vec::new()));
        let mut copy = SharedCopy::open(
            &path,
            doc.replica(),
            false,
            Duration::from_millis(200),
            logger(&log, wake.clone()),
        )?;
        copy.notify = Box::new(move || wake());
        let copy = Arc::new(copy);
        let listener = std::net::TcpListener::bind(listen)
            .with_context(|| format!("could not listen on {listen}"))?;
        let port = listener.local_addr()?.port();
        let ip = listener.local_addr()?.ip();
        let shown = if ip.is_unspecified() {
            local_address()
        } else {
            ip
        };
        let address = format!("ws://{}", std::net::SocketAddr::new(shown, port));
        let code = pairing_code();
        anyhow::ensure!(
            !code.is_empty(),
            "this system gives no randomness for a pairing code"
        );
        let stop = Arc::new(AtomicBool::new(false));
        let serving = {
            let (copy, code, me, stop) = (copy.clone(), code.clone(), me.to_string(), stop.clone());
            std::thread::spawn(move || {
                if let Err(e) = session::serve(listener, copy.clone(), code, me, stop) {
                    (copy.say)(&format!("sharing stopped: {e}"));
                }
            })
        };
        let threads = vec![serving, keeper(copy.clone(), stop.clone())];
        // The browser app beside it, on the same address, when this device has a build:
        // tablets open it and join through it, over HTTPS when this machine's certificate
        // could be made.
        let inside = if ip.is_unspecified() {
            std::net::IpAddr::from([127, 0, 0, 1])
        } else {
            ip
        };
        let mut identity = None;
        let pages = crate::pages::find_build().and_then(|build| {
            identity = crate::tls::Identity::load_or_make(data_dir, &[shown])
                .map_err(|e| (copy.say)(&format!("the browser app goes without HTTPS: {e:#}")))
                .ok()
                .map(Arc::new);
            let site = crate::pages::Site {
                build,
                tls: identity.clone(),
                sync: Some(std::net::SocketAddr::new(inside, port)),
            };
            let at = |port| std::net::SocketAddr::new(ip, port).to_string();
            crate::pages::PageServer::start(&at(crate::pages::PORT), site.clone())
                .or_else(|_| crate::pages::PageServer::start(&at(0), site))
                .ok()
        });
        let scheme = if identity.is_some() { "https" } else { "http" };
        let page = pages.as_ref().map(|p| Page {
            url: format!("{scheme}://{}/", std::net::SocketAddr::new(shown, p.port)),
            fingerprint: identity.as_ref().map(|i| i.fingerprint.clone()),
        });
        Ok(Live {
            role: Role::Host {
                address,
                code,
                page,
            },
            copy,
            stop,
            driver: Driver::Threads(threads),
            _pages: pages,
            log,
            failed: Arc::new(Mutex::new(None)),
            pulled: 0,
            pushed: None,
            pushed_at: None,
            drawing_key: format!("{me}#{:016x}", doc.replica().0),
            drawings_seen: 0,
        })
    }

    /// Joins the scene `invitation` names, as the device named `me`; the shared scene comes
    /// with the first edits.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn join(
        invitation: &Invitation,
        data_dir: &Path,
        me: &str,
        wake: Arc<dyn Fn() + Send + Sync>,
    ) -> anyhow::Result<Live> {
        let path = sync_path(data_dir, "joined.gsk")?;
        let _ = std::fs::remove_file(&path);
        let _ = std::fs::remove_file(journal_path(&path));
        let log = Arc::new(Mutex::new(Vec::new()));
        let mut copy = SharedCopy::open(
            &path,
            crate::document::fresh_replica(),
            true,
            Duration::from_millis(200),
            logger(&log, wake.clone()),
        )?;
        let notify = wake.clone();
        copy.notify = Box::new(move || notify());
        let drawing_key = format!("{me}#{:016x}", copy.lock().copy.replica().0);
        let copy = Arc::new(copy);
        let stop = Arc::new(AtomicBool::new(false));
        let failed = Arc::new(Mutex::new(None));
        let joining = {
            let (copy, stop, failed) = (copy.clone(), stop.clone(), failed.clone());
            let (url, code, me) = (
                invitation.url.clone(),
                invitation.code.clone(),
                me.to_string(),
            );
            std::thread::spawn(move || {
                let result = session::join(
                    &url,
                    &copy,
                    &code,
                    &me,
                    Until::Stopped,
                    Duration::MAX,
                    &stop,
                );
                if let Err(e) = result {
                    *failed.lock().unwrap_or_else(|p| p.into_inner()) = Some(e.to_string());
                    wake();
                }
            })
        };
        let threads = vec![joining, keeper(copy.clone(), stop.clone())];
        Ok(Live {
            role: Role::Guest {
                url: invitation.url.clone(),
            },
            copy,
            stop,
            driver: Driver::Threads(threads),
            _pages: None,
            log,
            failed,
            pulled: 0,
            pushed: None,
            pushed_at: None,
            drawing_key,
            drawings_seen: 0,
        })
    }

    /// Joins the scene `invitation` names from a page, as the device named `me`: the copy
    /// lives in memory (the page keeps the document in the browser's storage), and the
    /// connection is driven at each [`Live::poll`].
    #[cfg(target_arch = "wasm32")]
    pub fn join(
        invitation: &Invitation,
        me: &str,
        wake: Arc<dyn Fn() + Send + Sync>,
    ) -> anyhow::Result<Live> {
        let log = Arc::new(Mutex::new(Vec::new()));
        let shown = logger(&log, wake.clone());
        // The page's console keeps every line, for whoever looks into a connection.
        let say = Box::new(move |line: &str| {
            web_sys::console::info_1(&format!("geosketch sync: {line}").into());
            shown(line);
        });
        let mut copy = SharedCopy::in_memory(
            Mergeable::blank(crate::document::fresh_replica()),
            false,
            say,
        );
        let notify = wake.clone();
        copy.notify = Box::new(move || notify());
        let drawing_key = format!("{me}#{:016x}", copy.lock().copy.replica().0);
        let copy = Arc::new(copy);
        let link = super::page::PageLink::join(
            &invitation.url,
            &invitation.code,
            me,
            Arc::clone(&copy),
            wake,
        );
        Ok(Live {
            role: Role::Guest {
                url: invitation.url.clone(),
            },
            copy,
            stop: Arc::new(AtomicBool::new(false)),
            driver: Driver::Page(link),
            _pages: (),
            log,
            failed: Arc::new(Mutex::new(None)),
            pulled: 0,
            pushed: None,
            pushed_at: None,
            drawing_key,
            drawings_seen: 0,
        })
    }

    /// Takes in what the connections brought and sends what is due, where no thread does it
    /// (a page, whose timer also does it between frames); call it once per frame.
    pub fn poll(&mut self) {
        #[cfg(target_arch = "wasm32")]
        {
            let Driver::Page(link) = &mut self.driver;
            if let Some(e) = link.poll() {
                *self.failed.lock().unwrap_or_else(|p| p.into_inner()) = Some(e.to_string());
            }
        }
    }

    /// Takes the document's edits since the last call to the other devices, and returns the
    /// edits the shared copy has beyond the document when there are new ones (to merge into
    /// it: [`crate::document::Document::merge_delta`]). `revision` is the document's
    /// ([`crate::document::Document::revision`]).
    ///
    /// While edits keep coming (a slider dragged), they go out at most every
    /// [`PUSH_INTERVAL`]: call again within that while [`Live::behind`] says so.
    pub fn sync(&mut self, doc: &Mergeable, revision: u64) -> Option<Vec<u8>> {
        let due = self.pushed_at.is_none_or(|t| t.elapsed() >= PUSH_INTERVAL);
        if self.pushed != Some(revision) && due && self.has_scene() {
            if let Err(e) = self.copy.merge_in(doc) {
                (self.copy.say)(&format!("could not share an edit: {e:#}"));
            }
            self.pushed = Some(revision);
            self.pushed_at = Some(Instant::now());
        }
        let s = self.copy.lock();
        if s.generation == self.pulled || !s.has_scene {
            return None;
        }
        let (delta, covered) = s.copy.delta_covering(&doc.versions());
        // Photos past one delta's share come with the next call.
        if !s.copy.versions().is_ahead_of(&covered) {
            self.pulled = s.generation;
        }
        Some(delta)
    }

    /// The shared scene, once it has arrived, for a joining device to open (once).
    pub fn take_scene(&mut self) -> Option<Mergeable> {
        let s = self.copy.lock();
        if !s.has_scene {
            return None;
        }
        self.pulled = s.generation;
        Some(s.copy.clone())
    }

    /// Whether the document has edits not yet sent (held back by [`PUSH_INTERVAL`]).
    pub fn behind(&self, revision: u64) -> bool {
        self.pushed != Some(revision)
    }

    /// Says what this device draws now (the event its stroke would make; `None` when not
    /// drawing), for the other devices to show.
    pub fn set_drawing(&self, preview: Option<Preview>) {
        let changed = self
            .copy
            .lock()
            .set_drawing(&self.drawing_key, preview, None);
        if changed {
            (self.copy.notify)();
        }
    }

    /// What the other devices draw now, when it changed since the last call.
    pub fn other_drawings(&mut self) -> Option<Vec<Preview>> {
        let s = self.copy.lock();
        if s.drawings_generation == self.drawings_seen {
            return None;
        }
        self.drawings_seen = s.drawings_generation;
        Some(
            s.drawings
                .values()
                .filter(|(_, from)| from.is_some())
                .map(|(p, _)| p.clone())
                .collect(),
        )
    }

    /// Whether the shared copy holds a scene yet (a joining device waits for the first
    /// edits).
    pub fn has_scene(&self) -> bool {
        self.copy.lock().has_scene
    }

    /// The devices sharing the scene, the sharing one first.
    pub fn devices(&self) -> Vec<String> {
        self.copy.lock().devices.clone()
    }

    /// What happened lately, newest last.
    pub fn log(&self) -> Vec<String> {
        self.log.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }

    /// Why joining stopped for good, if it did.
    pub fn failed(&self) -> Option<String> {
        self.failed
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
    }

    /// Stops sharing or leaves, saying goodbye, and writes the shared copy.
    pub fn stop(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        match &mut self.driver {
            #[cfg(not(target_arch = "wasm32"))]
            Driver::Threads(threads) => {
                for t in threads.drain(..) {
                    let _ = t.join();
                }
            }
            #[cfg(target_arch = "wasm32")]
            Driver::Page(link) => link.close(),
        }
        let _ = self.copy.finish();
    }
}

impl std::fmt::Debug for Live {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Live")
            .field("role", &self.role)
            .finish_non_exhaustive()
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invitations_read_from_a_qr_code_or_typed() {
        let i = Invitation {
            url: "ws://192.168.1.20:47600".into(),
            code: "4821-0937".into(),
        };
        assert_eq!(Invitation::parse(&i.to_text(), ""), Ok(i.clone()));
        assert_eq!(
            Invitation::parse(&i.page_url("http://192.168.1.20:8787/"), ""),
            Ok(i.clone())
        );
        let page = Page {
            url: "https://192.168.1.20:8787/".into(),
            fingerprint: None,
        };
        assert_eq!(page.sync_url(), "wss://192.168.1.20:8787/sync");
        assert_eq!(
            Invitation::parse(&page.joining("4821-0937"), ""),
            Ok(Invitation {
                url: page.sync_url(),
                code: "4821-0937".into()
            })
        );
        assert_eq!(
            Invitation::parse("ws://192.168.1.20:8787/sync", "1").map(|i| i.url),
            Ok("ws://192.168.1.20:8787/sync".to_string())
        );
        assert_eq!(
            Invitation::parse("192.168.1.20", "4821-0937"),
            Ok(i.clone())
        );
        assert_eq!(
            Invitation::parse(" ws://192.168.1.20:47600/ ", "4821-0937"),
            Ok(i)
        );
        assert_eq!(
            Invitation::parse("laptop.local:5000", "1").map(|i| i.url),
            Ok("ws://laptop.local:5000".to_string())
        );
        assert_eq!(
            Invitation::parse("[::1]:5000", "1").map(|i| i.url),
            Ok("ws://[::1]:5000".to_string())
        );
        for (address, code) in [
            ("", "1234"),
            ("192.168.1.20", " - "),
            ("two words", "1234"),
            ("geosketch://join?url=ws://a:1", ""),
            ("http://192.168.1.20:8787/#join?code=1234", ""),
            ("ws://192.168.1.20:8787/other", "1234"),
        ] {
            assert!(Invitation::parse(address, code).is_err(), "{address:?}");
        }
    }
}
