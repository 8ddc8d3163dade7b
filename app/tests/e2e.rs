//! End to end: the real binary in a real (virtual) X display. It plays a pen recording into
//! the window, is killed with SIGKILL in the middle of the session, starts again, and must
//! find the sketch (and its undo history) recovered. Screenshots of both runs are written to
//! `target/e2e/`, and the app's CPU use while idle is measured and printed.
//!
//! Needs `Xvfb` (package `xvfb`) and `import` (package `imagemagick`); `.ci/run` installs both.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use geosketch::document::Document;
use geosketch_core::EventKind;
use geosketch_input::{Header, Phase, PointerKind, Recording, Sample, Tool};

/// A virtual X server, stopped when dropped.
struct Display {
    server: Child,
    name: String,
}

impl Drop for Display {
    fn drop(&mut self) {
        let _ = self.server.kill();
        let _ = self.server.wait();
    }
}

fn start_display() -> Display {
    let mut server = Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "1280x800x24",
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("the end-to-end test needs Xvfb (apt-get install xvfb)");
    let mut line = String::new();
    BufReader::new(server.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let number: u32 = line
        .trim()
        .parse()
        .expect("Xvfb printed its display number");
    Display {
        server,
        name: format!(":{number}"),
    }
}

fn out_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .join("target/e2e");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn screenshot(display: &Display, path: &Path) {
    let status = Command::new("import")
        .args(["-display", &display.name, "-window", "root"])
        .arg(path)
        .status()
        .expect("the end-to-end test needs import (apt-get install imagemagick)");
    assert!(status.success(), "taking {}", path.display());
}

fn app(display: &Display, data: &Path, args: &[&str]) -> Child {
    let runtime = std::env::temp_dir().join("geosketch-e2e-runtime");
    std::fs::create_dir_all(&runtime).unwrap();
    Command::new(env!("CARGO_BIN_EXE_geosketch"))
        .arg("--data-dir")
        .arg(data)
        .args(["--window-size", "1280x800"])
        .args(args)
        .env("DISPLAY", &display.name)
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_RUNTIME_DIR", &runtime)
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap()
}

/// A pen drawing a river across the middle of the oblique view.
fn recording() -> Recording {
    let n = 90;
    let samples = (0..n)
        .map(|k| {
            let t = f64::from(k) / f64::from(n - 1);
            Sample {
                pos: [300.0 + 420.0 * t, 330.0 + 40.0 * (t * 9.0).sin()],
                hit: None,
                pressure: Some(0.55),
                tilt: None,
                t_ms: 400.0 + 8.0 * f64::from(k),
                pointer: 1,
                kind: PointerKind::Pen,
                phase: match k {
                    0 => Phase::Down,
                    k if k == n - 1 => Phase::Up,
                    _ => Phase::Move,
                },
            }
        })
        .collect();
    Recording {
        header: Header {
            geosketch_recording: 1,
            viewport: [1000.0, 700.0],
            view: "oblique".into(),
            section: None,
            exaggeration: None,
            tool: Some(Tool::River),
            mode: None,
            label: None,
        },
        samples,
    }
}

/// The session files in the data folder, decoded.
fn sessions(data: &Path) -> Vec<(PathBuf, Document)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(data).into_iter().flatten().flatten() {
        let path = e.path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with("session-")
            && name.ends_with(".gsk")
            && let Ok(bytes) = std::fs::read(&path)
            && let Ok(doc) = Document::from_autosave(&bytes)
        {
            out.push((path, doc));
        }
    }
    out
}

fn wait_for<T>(what: &str, timeout: Duration, mut f: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(start.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// CPU seconds (user + system) a process has used, from /proc.
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    // The fields after the command name, which is in parentheses.
    let rest = &stat[stat.rfind(')').unwrap() + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields[11].parse::<f64>().unwrap() + fields[12].parse::<f64>().unwrap();
    ticks / 100.0
}

#[test]
fn a_session_killed_with_sigkill_is_recovered() {
    let display = start_display();
    let data = std::env::temp_dir().join(format!("geosketch-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&data);
    std::fs::create_dir_all(&data).unwrap();
    let rec = data.join("river.jsonl");
    std::fs::write(&rec, recording().to_jsonl()).unwrap();
    let out = out_dir();

    // First run: the example scene, and a river drawn by the recording.
    let mut first = app(&display, &data, &["--play", rec.to_str().unwrap()]);
    let (crash_file, before) = wait_for(
        "the river in the autosave",
        Duration::from_secs(300),
        || {
            sessions(&data).into_iter().find(|(_, d)| {
                d.scene().events.len() == 5
                    && matches!(d.scene().events[4].kind, EventKind::River(_))
            })
        },
    );
    assert_eq!(before.undo_depth(), 1);
    std::thread::sleep(Duration::from_secs(8));
    screenshot(&display, &out.join("before-kill.png"));
    first.kill().unwrap(); // SIGKILL
    first.wait().unwrap();
    assert!(crash_file.exists(), "a killed session leaves its file");

    // Second run: recovered without asking, saved to a file.
    let saved = data.join("recovered.gsk");
    let mut second = app(
        &display,
        &data,
        &["--recover", "--save-as", saved.to_str().unwrap()],
    );
    let scene = wait_for(
        "the recovered scene saved",
        Duration::from_secs(120),
        || geosketch_core::file::load_scene(&saved).ok(),
    );
    assert_eq!(
        &scene,
        before.scene(),
        "the recovered scene is the one killed"
    );
    // The new session has the history too, and the crashed file is gone.
    let (_, resumed) = wait_for(
        "the new session's autosave",
        Duration::from_secs(60),
        || sessions(&data).into_iter().find(|(p, _)| *p != crash_file),
    );
    assert_eq!(resumed.scene(), before.scene());
    assert_eq!(
        resumed.undo_depth(),
        1,
        "the undo history survives the crash"
    );
    assert!(
        !crash_file.exists(),
        "the recovered session file is removed"
    );

    // Idle: nothing changes, so the app should sleep.
    std::thread::sleep(Duration::from_secs(10));
    screenshot(&display, &out.join("recovered.png"));
    std::thread::sleep(Duration::from_secs(2));
    let pid = second.id();
    let (c0, t0) = (cpu_seconds(pid), Instant::now());
    std::thread::sleep(Duration::from_secs(10));
    let (c1, t1) = (cpu_seconds(pid), Instant::now());
    let share = (c1 - c0) / (t1 - t0).as_secs_f64() * 100.0;
    println!(
        "idle CPU of the app under Xvfb: {:.2} % of one core ({:.2} s of CPU in {:.1} s)",
        share,
        c1 - c0,
        (t1 - t0).as_secs_f64()
    );
    second.kill().unwrap();
    second.wait().unwrap();
    let _ = std::fs::remove_dir_all(&data);
}
