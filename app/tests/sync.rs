//! Live sync, end to end: real `geosketch sync` processes on loopback, editing the files they
//! share, dropping off, editing offline, coming back, being killed, being sent garbage.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use std::io::{BufRead as _, BufReader, Write as _};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use geosketch::sync::channel::{Handshake, Role};
use geosketch::sync::protocol::{Answer, Hello, decode, encode};

const TOKEN: &str = "2468-1357";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("geosketch-sync-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn geosketch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_geosketch"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> String {
    let out = geosketch(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A running `geosketch sync` process, killed when dropped; what it printed to stderr goes
/// to a log beside its scene.
struct Running {
    child: Child,
    log: PathBuf,
    /// Its standard output, kept open.
    out: Option<BufReader<std::process::ChildStdout>>,
}

impl Running {
    fn start(args: &[&str], log: PathBuf) -> Running {
        let mut child = Command::new(env!("CARGO_BIN_EXE_geosketch"))
            .args(args)
            .current_dir(root())
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap();
        let out = BufReader::new(child.stdout.take().unwrap());
        Running {
            child,
            log,
            out: Some(out),
        }
    }

    fn said(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// Kills it with SIGKILL: no chance to save or say goodbye.
    fn kill(mut self) -> String {
        let _ = self.child.kill();
        let _ = self.child.wait();
        self.said()
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Serves `scene`; returns the process and the address it printed.
fn serve(scene: &Path, extra: &[&str]) -> (Running, String) {
    serve_at(scene, "127.0.0.1:0", extra)
}

/// Serves `scene` at `listen`.
fn serve_at(scene: &Path, listen: &str, extra: &[&str]) -> (Running, String) {
    let mut args = vec![
        "sync",
        "serve",
        s(scene),
        "--listen",
        listen,
        "--token",
        TOKEN,
        "--name",
        "host",
    ];
    args.extend_from_slice(extra);
    let mut running = Running::start(&args, scene.with_extension("host.log"));
    let mut line = String::new();
    running.out.as_mut().unwrap().read_line(&mut line).unwrap();
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("ws://"))
        .unwrap_or_else(|| panic!("no address in {line:?}: {}", running.said()))
        .to_string();
    (running, url)
}

fn join_live(url: &str, scene: &Path, name: &str) -> Running {
    let args = [
        "sync",
        "join",
        url,
        s(scene),
        "--token",
        TOKEN,
        "--name",
        name,
    ];
    Running::start(&args, scene.with_extension(format!("{name}.log")))
}

fn join_once(url: &str, scene: &Path, token: &str) -> Output {
    geosketch(&[
        "sync",
        "join",
        url,
        s(scene),
        "--token",
        token,
        "--once",
        "--name",
        "once",
    ])
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_default()
}

fn events(p: &Path) -> usize {
    geosketch_core::file::load_scene(p).map_or(0, |s| s.events.len())
}

/// Waits (up to 30 s) until every file holds the same bytes and `n` events.
fn wait_for_agreement(files: &[&Path], n: usize, running: &[&Running]) {
    let start = Instant::now();
    loop {
        let first = bytes(files[0]);
        if !first.is_empty() && files.iter().all(|f| bytes(f) == first) && events(files[0]) == n {
            return;
        }
        if start.elapsed() > Duration::from_secs(30) {
            let counts: Vec<usize> = files.iter().map(|f| events(f)).collect();
            let logs: Vec<String> = running.iter().map(|r| r.said()).collect();
            panic!(
                "no agreement on {n} events: {counts:?}\n{}",
                logs.join("\n---\n")
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn replay(recording: &str, scene: &Path) {
    ok(&[
        "replay",
        &format!("tests/recordings/{recording}.jsonl"),
        "--scene",
        s(scene),
        "--out",
        s(scene),
    ]);
}

#[test]
fn three_devices_edit_live_and_offline_and_end_with_identical_files() {
    let d = dir("three");
    let (host, tablet, laptop) = (
        d.join("host.gsk"),
        d.join("tablet.gsk"),
        d.join("laptop.gsk"),
    );
    ok(&["convert", "assets/scenes/lakes.json", s(&host)]);
    let (server, url) = serve(&host, &[]);
    // Two devices join, with no copy of their own yet: each gets the host's.
    let t = join_live(&url, &tablet, "tablet");
    let l = join_live(&url, &laptop, "laptop");
    wait_for_agreement(&[&host, &tablet, &laptop], 5, &[&server, &t, &l]);
    // The tablet draws a river while connected: it reaches everyone.
    replay("river/river-000", &tablet);
    wait_for_agreement(&[&host, &tablet, &laptop], 6, &[&server, &t, &l]);
    // Both drop off (killed: the network gone), and each draws offline.
    let (t, l) = (t.kill(), l.kill());
    replay("layer/layer-000", &tablet);
    replay("deposit/deposit-000", &laptop);
    assert_eq!(events(&host), 6, "{t}\n{l}");
    // Back on the network: every edit made offline arrives everywhere.
    let t = join_live(&url, &tablet, "tablet");
    let l = join_live(&url, &laptop, "laptop");
    wait_for_agreement(&[&host, &tablet, &laptop], 8, &[&server, &t, &l]);
    // The host saw them come and go.
    let said = server.said();
    for line in ["tablet joined", "laptop joined", "merged edits from tablet"] {
        assert!(said.contains(line), "{said}");
    }
    // No journal is left beside a copy that exited cleanly.
    let once = d.join("once.gsk");
    let out = join_once(&url, &once, TOKEN);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(bytes(&once), bytes(&host));
    assert!(!d.join("once.gsk.journal").exists());
}

#[test]
fn a_wrong_token_is_refused_and_changes_nothing() {
    let d = dir("token");
    let (host, stranger) = (d.join("host.gsk"), d.join("stranger.gsk"));
    ok(&["convert", "assets/scenes/lakes.json", s(&host)]);
    // A stranger with a scene of its own, edited.
    ok(&["convert", "assets/scenes/lakes.json", s(&stranger)]);
    replay("river/river-000", &stranger);
    let (host_before, stranger_before) = (bytes(&host), bytes(&stranger));
    let (server, url) = serve(&host, &[]);
    let out = join_once(&url, &stranger, "2468-1358");
    assert_eq!(out.status.code(), Some(1));
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(said.contains("pairing code does not match"), "{said}");
    // A joiner with no copy gets none.
    let nothing = d.join("nothing.gsk");
    assert_eq!(
        join_once(&url, &nothing, "0000-0000").status.code(),
        Some(1)
    );
    std::thread::sleep(Duration::from_millis(400));
    assert_eq!(bytes(&host), host_before, "{}", server.said());
    assert_eq!(bytes(&stranger), stranger_before);
    assert!(!nothing.exists());
    assert!(server.said().contains("refused a device"));
}

#[test]
fn a_host_killed_after_acknowledging_loses_no_edit() {
    let d = dir("kill");
    let (host, tablet, check) = (
        d.join("host.gsk"),
        d.join("tablet.gsk"),
        d.join("check.gsk"),
    );
    let laptop = d.join("laptop.gsk");
    ok(&["convert", "assets/scenes/lakes.json", s(&host)]);
    let before = bytes(&host);
    // The host writes its file only after a long while: only its journal keeps the edit.
    let (server, url) = serve_at(&host, "127.0.0.1:0", &["--save-delay-ms", "600000"]);
    // A laptop stays joined throughout.
    let l = join_live(&url, &laptop, "laptop");
    assert!(join_once(&url, &tablet, TOKEN).status.success());
    replay("river/river-000", &tablet);
    let out = join_once(&url, &tablet, TOKEN);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Acknowledged: the joiner exited. Now the host dies before saving.
    let said = server.kill();
    assert_eq!(bytes(&host), before, "not saved yet: {said}");
    // Restarted at the same address, it recovers the edit from its journal and shares it.
    let (server, url) = serve_at(&host, url.trim_start_matches("ws://"), &[]);
    assert!(join_once(&url, &check, TOKEN).status.success());
    assert_eq!(events(&check), 6, "{}", server.said());
    assert!(server.said().contains("recovered 1 journalled edit"));
    wait_for_agreement(&[&host, &check, &tablet], 6, &[&server]);
    // The laptop (which had the river before the kill) reconnects by itself: an edit made
    // after the restart reaches it.
    replay("layer/layer-000", &check);
    assert!(join_once(&url, &check, TOKEN).status.success());
    wait_for_agreement(&[&host, &check, &laptop], 7, &[&server, &l]);
    assert!(l.said().contains("reconnected to host"), "{}", l.said());
}

/// Opens a WebSocket to the host and pairs with the right code, as a device would; returns
/// the socket and the sealed channel.
fn paired(
    url: &str,
) -> (
    tungstenite::WebSocket<TcpStream>,
    geosketch::sync::channel::Channel,
) {
    let stream = TcpStream::connect(url.trim_start_matches("ws://")).unwrap();
    let (mut ws, _) = tungstenite::client(url, stream).unwrap();
    let hs = Handshake::start(TOKEN, Role::Guest);
    ws.send(tungstenite::Message::Binary(
        encode(&Hello::new("prober", hs.message())).into(),
    ))
    .unwrap();
    let answer = loop {
        if let tungstenite::Message::Binary(b) = ws.read().unwrap() {
            break decode::<Answer>(&b).unwrap();
        }
    };
    let Answer::Welcome(hello) = answer else {
        panic!("refused: {answer:?}")
    };
    (ws, hs.finish(&hello.exchange).unwrap())
}

/// Whether the host ends the connection soon (it reads a close, or the socket ends).
fn closes(ws: &mut tungstenite::WebSocket<TcpStream>) -> bool {
    ws.get_mut()
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    loop {
        match ws.read() {
            Ok(tungstenite::Message::Close(_)) => return true,
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                return false;
            }
            Err(_) => return true,
        }
    }
}

#[test]
fn malformed_or_oversized_messages_close_that_connection_only() {
    let d = dir("garbage");
    let (host, tablet, late) = (d.join("host.gsk"), d.join("tablet.gsk"), d.join("late.gsk"));
    ok(&["convert", "assets/scenes/lakes.json", s(&host)]);
    let (server, url) = serve(&host, &[]);
    let t = join_live(&url, &tablet, "tablet");
    wait_for_agreement(&[&host, &tablet], 5, &[&server, &t]);
    let address = url.trim_start_matches("ws://").to_string();
    // Not a WebSocket at all.
    let mut raw = TcpStream::connect(&address).unwrap();
    raw.write_all(b"\x00\xffgarbage\r\n\r\n").unwrap();
    // A WebSocket whose first message is no hello.
    let (mut ws, _) = tungstenite::client(&url, TcpStream::connect(&address).unwrap()).unwrap();
    ws.send(tungstenite::Message::Binary(vec![0xff; 40].into()))
        .unwrap();
    assert!(closes(&mut ws), "garbage instead of a hello");
    // A hello far over the size a stranger may send.
    let (mut ws, _) = tungstenite::client(&url, TcpStream::connect(&address).unwrap()).unwrap();
    let _ = ws.send(tungstenite::Message::Binary(vec![7; 1 << 20].into()));
    assert!(closes(&mut ws), "an oversized hello");
    // A device of another protocol version is told which side to update.
    let (mut ws, _) = tungstenite::client(&url, TcpStream::connect(&address).unwrap()).unwrap();
    let newer = Hello {
        version: geosketch::sync::protocol::VERSION + 1,
        ..Hello::new("future", b"x")
    };
    ws.send(tungstenite::Message::Binary(encode(&newer).into()))
        .unwrap();
    let answer = loop {
        if let tungstenite::Message::Binary(b) = ws.read().unwrap() {
            break decode::<Answer>(&b).unwrap();
        }
    };
    assert!(
        matches!(&answer, Answer::Refused(why) if why.contains("update the older one")),
        "{answer:?}"
    );
    // Paired, then bytes that do not open, and a sealed message that does not decode.
    let (mut ws, _channel) = paired(&url);
    ws.send(tungstenite::Message::Binary(vec![1; 64].into()))
        .unwrap();
    assert!(closes(&mut ws), "a message that does not open");
    let (mut ws, mut channel) = paired(&url);
    ws.send(tungstenite::Message::Binary(
        channel.seal(&[0xee; 30]).into(),
    ))
    .unwrap();
    assert!(closes(&mut ws), "a sealed message that is no message");
    drop(raw);
    // The tablet's connection lives on, and so does the host: an edit still travels, and a
    // new device still joins.
    replay("river/river-000", &tablet);
    wait_for_agreement(&[&host, &tablet], 6, &[&server, &t]);
    assert!(join_once(&url, &late, TOKEN).status.success());
    assert_eq!(bytes(&late), bytes(&host));
    assert!(!t.said().contains("lost host"), "{}", t.said());
}

/// The interpretations of a scene travel and stay apart: the host's file has a fork with a
/// river drawn in it, a laptop's copy got a layer on the main line offline; after one
/// exchange both files have both interpretations, each with its own edits only, and each
/// still opens on the one it had open.
#[test]
fn interpretations_travel_and_stay_apart() {
    use geosketch_core::file::{load_mergeable, save_mergeable};
    use geosketch_core::merge::{MAIN, ReplicaId};
    let d = dir("interpretations");
    let (host, laptop) = (d.join("host.gsk"), d.join("laptop.gsk"));
    ok(&["convert", "assets/scenes/lakes.json", s(&host)]);
    std::fs::copy(&host, &laptop).unwrap();
    let mut copy = load_mergeable(&host, ReplicaId(5)).unwrap();
    // A photo of the outcrop behind the south face travels too.
    let mut scene = copy.scene().clone();
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.resize(300_000, 1);
    scene.backdrops.push(geosketch_core::backdrop::Backdrop {
        section: geosketch_core::section::Section {
            from: [0.0, 0.0],
            to: [1000.0, 0.0],
        },
        name: "outcrop.png".into(),
        bytes: png.into(),
        rect: [0.0, 0.0, 1000.0, 200.0],
        opacity: 0.7,
    });
    copy.commit(&scene);
    let fork = copy.fork("with a river").unwrap();
    save_mergeable(&host, &copy).unwrap();
    replay("river/river-000", &host);
    replay("layer/layer-000", &laptop);
    let (_server, url) = serve(&host, &[]);
    // Joined with the text of the app's QR code, which holds the code.
    let invitation = format!("geosketch://join?url={url}&code={TOKEN}");
    let out = geosketch(&["sync", "join", &invitation, s(&laptop), "--once"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // An address without its code says what is missing.
    let bare = url.trim_start_matches("ws://");
    let out = geosketch(&["sync", "join", bare, s(&d.join("x.gsk")), "--once"]);
    assert_eq!(out.status.code(), Some(1));
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(said.contains("--token is needed"), "{said}");
    let kinds = |scene: &geosketch_core::Scene| -> Vec<String> {
        scene
            .events
            .iter()
            .map(|e| e.kind.description().to_string())
            .collect()
    };
    let on_laptop = load_mergeable(&laptop, ReplicaId(6)).unwrap();
    // The host may write its file a moment after the exchange.
    let start = Instant::now();
    let on_host = loop {
        let h = load_mergeable(&host, ReplicaId(7)).unwrap();
        if h.alternative_scene(MAIN) == on_laptop.alternative_scene(MAIN)
            || start.elapsed() > Duration::from_secs(10)
        {
            break h;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    for copy in [&on_host, &on_laptop] {
        let names: Vec<String> = copy.alternatives().into_iter().map(|a| a.name).collect();
        assert_eq!(names, ["Main", "with a river"]);
        let main = kinds(&copy.alternative_scene(MAIN).unwrap());
        let river = kinds(&copy.alternative_scene(fork).unwrap());
        assert_eq!(main.len(), 6, "{main:?}");
        assert_eq!(river.len(), 6, "{river:?}");
        assert!(!main.iter().any(|k| k == "river"), "{main:?}");
        assert!(river.iter().any(|k| k == "river"), "{river:?}");
        assert_ne!(main, river);
    }
    assert_eq!(on_host.open_alternative(), fork);
    assert_eq!(on_laptop.open_alternative(), MAIN);
    assert_eq!(on_laptop.scene().backdrops, on_host.scene().backdrops);
    assert_eq!(on_laptop.scene().backdrops.len(), 1);
}

/// A scene on an elevation model syncs like any other: the ground (its elevations inside the
/// file) and what is drawn on it reach both copies, which end identical.
#[test]
fn a_terrain_and_the_edits_on_it_travel() {
    let d = dir("terrain");
    let (host, laptop) = (d.join("host.gsk"), d.join("laptop.gsk"));
    ok(&[
        "import-dem",
        "assets/scenes/valley.asc",
        "--out",
        s(&host),
        "--columns",
        "64",
    ]);
    std::fs::copy(&host, &laptop).unwrap();
    replay("layer/layer-000", &laptop);
    assert_eq!(events(&laptop), 2);
    let (server, url) = serve(&host, &[]);
    let out = join_once(&url, &laptop, TOKEN);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    wait_for_agreement(&[&host, &laptop], 2, &[&server]);
    let scene = geosketch_core::file::load_scene(&host).unwrap();
    let geosketch_core::EventKind::Terrain(t) = &scene.events[0].kind else {
        panic!(
            "the ground is not the first event: {:?}",
            scene.events[0].kind
        );
    };
    let dem = geosketch_core::interchange::dem::read_dem(
        "valley.asc",
        &std::fs::read(root().join("assets/scenes/valley.asc")).unwrap(),
    )
    .unwrap();
    assert_eq!(*t.elevations, dem.elevations);
}
