//! `cargo bench -p geosketch --bench sync`: live sync on loopback, through the code the
//! `geosketch sync` commands run (pairing, sealing, WebSocket, journal). A counting relay
//! between the joining device and the host measures every byte both ways, framing and
//! sealing included.
//!
//! - One 400-point river drawn on the joined device: bytes both ways until the host has it,
//!   and the time that took; the baseline is the edit's delta alone (what the merge bench
//!   reports), measured in the same run.
//! - Catching up after 1,000 edits made offline: bytes and time from connecting to both
//!   copies agreeing; the baseline is the pairing alone (a connection with nothing to send).
//!
//! Timings are single runs on loopback, printed, never asserted. Ends with one `name: value`
//! line per figure.
#![allow(
    clippy::unwrap_used,
    reason = "a benchmark whose setup fails should stop loudly"
)]

use std::io::{Read as _, Write as _};
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use geosketch::sync::copy::SharedCopy;
use geosketch::sync::session::{self, Until};
use geosketch::synthetic::sketched_scene;
use geosketch_core::event::{EventKind, River, RiverParams};
use geosketch_core::file::save_mergeable;
use geosketch_core::merge::{Mergeable, ReplicaId};
use geosketch_core::stroke::{Stroke, StrokePoint};

const CODE: &str = "1234-5678";

/// Relays connections from a port of its own to `to`, counting the bytes each way.
fn relay(to: std::net::SocketAddr, up: Arc<AtomicU64>, down: Arc<AtomicU64>) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let at = listener.local_addr().unwrap();
    std::thread::spawn(move || {
        for client in listener.incoming().flatten() {
            let host = TcpStream::connect(to).unwrap();
            let _ = (client.set_nodelay(true), host.set_nodelay(true));
            for (mut from, mut into, count) in [
                (
                    client.try_clone().unwrap(),
                    host.try_clone().unwrap(),
                    up.clone(),
                ),
                (host, client, down.clone()),
            ] {
                std::thread::spawn(move || {
                    let mut buf = [0u8; 64 << 10];
                    while let Ok(n) = from.read(&mut buf) {
                        if n == 0 || into.write_all(&buf[..n]).is_err() {
                            break;
                        }
                        count.fetch_add(n as u64, Ordering::Relaxed);
                    }
                    let _ = into.shutdown(std::net::Shutdown::Both);
                });
            }
        }
    });
    format!("ws://{at}")
}

fn shared(path: &Path, copy: &Mergeable, replica: u64) -> Arc<SharedCopy> {
    save_mergeable(path, copy).unwrap();
    Arc::new(
        SharedCopy::open(
            path,
            ReplicaId(replica),
            false,
            Duration::from_millis(200),
            Box::new(|_| {}),
        )
        .unwrap(),
    )
}

fn wait_until(what: &str, done: impl Fn() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(start.elapsed() < Duration::from_secs(60), "never: {what}");
        std::thread::sleep(Duration::from_micros(200));
    }
}

fn main() {
    let dir = std::env::temp_dir().join(format!("geosketch-sync-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = sketched_scene(60, 7);
    let base = Mergeable::from_scene(&scene, ReplicaId::of_content(&scene), ReplicaId(1));
    println!(
        "geosketch sync benchmark: {} events on loopback",
        scene.events.len()
    );
    let mut figures: Vec<(&str, f64)> = Vec::new();

    // The host.
    let host = shared(&dir.join("host.gsk"), &base, 10);
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let at = listener.local_addr().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    {
        let (host, stop) = (host.clone(), stop.clone());
        std::thread::spawn(move || {
            session::serve(listener, host, CODE.into(), "host".into(), stop)
        });
    }
    let (up, down) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0)));
    let url = relay(at, up.clone(), down.clone());
    let total = || up.load(Ordering::Relaxed) + down.load(Ordering::Relaxed);
    let reset = || {
        up.store(0, Ordering::Relaxed);
        down.store(0, Ordering::Relaxed);
    };

    // Baseline: a connection with nothing to exchange (pairing, versions, empty edits, acks).
    let tablet = shared(&dir.join("tablet.gsk"), &base, 20);
    let never = AtomicBool::new(false);
    // Joins once, exchanging what each side lacks; returns the milliseconds it took.
    let exchange = || {
        let start = Instant::now();
        session::join(
            &url,
            &tablet,
            CODE,
            "tablet",
            Until::Exchanged,
            Duration::from_secs(5),
            &never,
        )
        .unwrap();
        start.elapsed().as_secs_f64() * 1e3
    };
    let pairing_ms = exchange();
    println!(
        "a connection with nothing to send: {} bytes, {pairing_ms:.1} ms",
        total()
    );
    figures.push(("nothing_to_send_bytes", total() as f64));

    // One stroke, live: the tablet stays joined and draws a 400-point river.
    let live_stop = Arc::new(AtomicBool::new(false));
    let live = {
        let (tablet, url, live_stop) = (tablet.clone(), url.clone(), live_stop.clone());
        std::thread::spawn(move || {
            session::join(
                &url,
                &tablet,
                CODE,
                "tablet",
                Until::Stopped,
                Duration::from_secs(5),
                &live_stop,
            )
        })
    };
    wait_until("the tablet connected", || host.lock().devices.len() == 2);
    std::thread::sleep(Duration::from_millis(100));
    let mut drawn = tablet.lock().copy.clone();
    let path: Vec<StrokePoint> = (0..400)
        .map(|i| {
            let t = f64::from(i) / 399.0;
            StrokePoint {
                x: 1000.0 * t,
                y: 500.0 + 120.0 * (6.0 * t).sin(),
                pressure: Some(0.4 + 0.3 * (9.0 * t).cos()),
            }
        })
        .collect();
    let mut s = drawn.scene().clone();
    s.push(
        None,
        EventKind::River(River {
            paths: vec![Stroke::new(path)],
            params: RiverParams {
                width_m: 60.0,
                depth_m: 12.0,
                fill: None,
            },
        }),
    );
    let seen = drawn.versions();
    drawn.commit(&s);
    let delta = drawn.delta_since(&seen);
    let delta_alone = delta.len();
    // Baseline: merging those edits into a copy, without the network or the journal.
    let mut trial = host.lock().copy.clone();
    let t = Instant::now();
    trial.apply_delta(&delta).unwrap();
    let apply_ms = t.elapsed().as_secs_f64() * 1e3;
    let n = host.lock().copy.scene().events.len();
    reset();
    let start = Instant::now();
    tablet.merge_in(&drawn).unwrap();
    wait_until("the host has the river", || {
        host.lock().copy.scene().events.len() == n + 1
    });
    let stroke_ms = start.elapsed().as_secs_f64() * 1e3;
    let tablet_ms = {
        // How long the tablet's own merge took (the edit is in; this merges nothing new).
        let t = Instant::now();
        tablet.merge_in(&drawn).unwrap();
        t.elapsed().as_secs_f64() * 1e3
    };
    // The acknowledgement follows.
    std::thread::sleep(Duration::from_millis(50));
    println!(
        "one 400-point stroke, live: {} bytes to the host, {} back, {stroke_ms:.2} ms until the host had it ({delta_alone} bytes of edits alone)",
        up.load(Ordering::Relaxed),
        down.load(Ordering::Relaxed),
    );
    figures.push(("stroke_wire_bytes", total() as f64));
    figures.push(("stroke_delta_bytes", delta_alone as f64));
    println!(
        "  of which merging the edits into a copy takes {apply_ms:.2} ms (twice on the way: the tablet's copy, then the host's); a merge with nothing new {tablet_ms:.2} ms"
    );
    figures.push(("stroke_ms", stroke_ms));
    figures.push(("stroke_apply_ms", apply_ms));
    live_stop.store(true, Ordering::Relaxed);
    live.join().unwrap().unwrap();

    // 1,000 edits offline, then a reconnection.
    let mut offline = tablet.lock().copy.clone();
    for i in 0..1000 {
        let mut s = offline.scene().clone();
        if i % 10 == 0 {
            s.push(None, s.events[0].kind.clone());
        } else {
            let k = i % s.events.len();
            match &mut s.events[k].kind {
                EventKind::Layer(l) => l.thickness_m += 0.5,
                EventKind::River(r) => r.params.depth_m += 0.5,
                _ => s.events[k].name = Some(format!("edit {i}")),
            }
        }
        offline.commit(&s);
    }
    tablet.merge_in(&offline).unwrap();
    reset();
    let catch_up_ms = exchange();
    assert_eq!(
        host.lock().copy.scene(),
        tablet.lock().copy.scene(),
        "caught up"
    );
    println!(
        "catching up on 1,000 offline edits: {} bytes both ways, {catch_up_ms:.1} ms from connecting (a connection with nothing to send: {pairing_ms:.1} ms)",
        total()
    );
    figures.push(("catch_up_1000_wire_bytes", total() as f64));
    figures.push(("catch_up_1000_ms", catch_up_ms));
    figures.push(("nothing_to_send_ms", pairing_ms));
    stop.store(true, Ordering::Relaxed);
    let _ = std::fs::remove_dir_all(&dir);
    for (name, value) in figures {
        println!("{name}: {value:.3}");
    }
}
