//! The labelled recording corpus (tests/recordings, made by generate.py there) through the
//! exact path the app uses: the router, the recogniser, the inference and the tools, in the
//! map view and in the section view. Prints the accuracy per class and in all, and fails
//! below the thresholds below.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use std::collections::BTreeMap;
use std::path::PathBuf;

use geosketch::editor::replay::replay;
use geosketch_core::EventKind;
use geosketch_core::Scene;
use geosketch_core::event::{River, RiverParams};
use geosketch_core::stroke::Stroke;
use geosketch_input::Recording;

/// Share of each class's recordings that must come out as meant. Taps, rivers, scribbles,
/// palms and navigation are unambiguous and must all pass; closed curves include curves
/// drawn with a gap of up to 9 % of their perimeter, which a user may fairly see either way,
/// so a few may be taken for rivers (the runner-up the app offers with one tap).
const THRESHOLDS: &[(&str, f64)] = &[
    ("layer", 1.0),
    ("river", 0.95),
    ("deposit", 0.95),
    ("erode", 0.95),
    ("delete", 0.95),
    ("palm", 1.0),
    ("navigate", 1.0),
    ("horizon", 0.95),
    ("section-fault", 0.95),
    ("sea", 1.0),
];

/// The least share of the whole corpus recognised.
const OVERALL: f64 = 0.98;

/// The scene the section-view recordings are drawn over: three flat layers, on a coarse grid
/// (the section's boundaries are all they need).
fn layered() -> Scene {
    let blank = Scene::blank();
    let mut scene = Scene::new(
        geosketch_core::Grid {
            columns: [128, 128],
            size_m: blank.grid.size_m,
        },
        blank.materials,
    );
    for m in 0..3 {
        scene.push(
            None,
            EventKind::Layer(geosketch_core::event::Layer {
                thickness_m: 50.0,
                material: geosketch_core::MaterialId(m),
            }),
        );
    }
    scene
}

#[test]
fn the_corpus_is_recognised() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .join("tests/recordings");
    // The base scene has a river along the middle of the map for the scribbles to delete.
    let mut base = Scene::blank();
    base.push(
        Some("target".into()),
        EventKind::River(River {
            paths: vec![Stroke::from_xy(&[[0.0, 500.0], [1000.0, 500.0]])],
            params: RiverParams {
                width_m: 60.0,
                depth_m: 10.0,
                fill: None,
            },
        }),
    );
    let mut results: BTreeMap<String, (usize, usize, Vec<String>)> = BTreeMap::new();
    let mut files: Vec<PathBuf> = walk(&root);
    files.sort();
    assert!(files.len() >= 250, "{} recordings", files.len());
    for file in &files {
        let recording = Recording::parse(&std::fs::read_to_string(file).unwrap()).unwrap();
        let label = recording
            .header
            .label
            .clone()
            .expect("every corpus recording is labelled");
        // Taps go on the empty box: a tap on a stroke selects its event (tested in the tools'
        // tests), and the river is there only for the scribbles.
        let start = match label.as_str() {
            "layer" => Scene::blank(),
            "horizon" | "section-fault" | "sea" => layered(),
            _ => base.clone(),
        };
        let (scene, log) = replay(&recording, start).unwrap();
        let applied: Vec<&str> = log
            .outcomes
            .iter()
            .filter_map(|o| o.applied.as_ref().map(|a| a.name()))
            .collect();
        let ok = match label.as_str() {
            "layer" | "river" | "deposit" | "erode" => applied == [label.as_str()],
            "delete" => applied == ["delete"] && scene.events.is_empty(),
            "palm" => applied == ["river"],
            "navigate" => applied.is_empty(),
            "horizon" => applied == ["horizon"],
            "sea" => applied == ["sea level"],
            "section-fault" => {
                applied == ["fault curve", "fault"]
                    && matches!(
                        scene.events.last().map(|e| &e.kind),
                        Some(EventKind::Fault(_))
                    )
            }
            other => panic!("unknown label {other}"),
        };
        let entry = results.entry(label).or_default();
        entry.0 += 1;
        if ok {
            entry.1 += 1;
        } else {
            let features: Vec<String> = log
                .outcomes
                .iter()
                .map(|o| {
                    let f = &o.inference.recognition.features;
                    format!(
                        "closure {:.3} (of the length {:.3}) turning {:.2} winding {:.2} reversals {} length {:.0} diagonal {:.0}",
                        f.closure, f.gap_of_length, f.turning_rad, f.winding_rad, f.reversals, f.length_pt, f.diagonal_pt
                    )
                })
                .collect();
            entry.2.push(format!(
                "{}: {applied:?} {features:?}",
                file.file_name().unwrap().to_string_lossy()
            ));
        }
    }
    let mut failed = Vec::new();
    println!("class          recordings  recognised");
    for (label, (n, ok, misses)) in &results {
        let share = *ok as f64 / *n as f64;
        println!("{label:<14} {n:>10}  {ok:>4} ({:.1} %)", share * 100.0);
        for m in misses {
            println!("    missed {m}");
        }
        let threshold = THRESHOLDS
            .iter()
            .find(|(l, _)| l == label)
            .map_or(1.0, |t| t.1);
        if share < threshold {
            failed.push(format!(
                "{label}: {:.1} % < {:.0} %",
                share * 100.0,
                threshold * 100.0
            ));
        }
    }
    let (n, ok) = results
        .values()
        .fold((0, 0), |(n, ok), r| (n + r.0, ok + r.1));
    let overall = ok as f64 / n as f64;
    println!("all            {n:>10}  {ok:>4} ({:.1} %)", overall * 100.0);
    if overall < OVERALL {
        failed.push(format!(
            "all: {:.1} % < {:.0} %",
            overall * 100.0,
            OVERALL * 100.0
        ));
    }
    assert!(failed.is_empty(), "below threshold: {failed:?}");
}

fn walk(dir: &std::path::Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(walk(&path));
        } else if path.extension().is_some_and(|e| e == "jsonl") {
            out.push(path);
        }
    }
    out
}
