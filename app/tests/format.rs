//! The compact scene format on a sketched scene: its size against the other encodings.
#![allow(clippy::unwrap_used, reason = "a failing test panics")]

use geosketch::synthetic::sketched_scene;
use geosketch_core::compact::point_lists;
use std::io::Write as _;

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut z = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(bytes).unwrap();
    z.finish().unwrap()
}

/// The scene: 60 events drawn with the pen. `.gsk` takes at most 3 bytes a point,
/// everything included, and less than the scene's JSON gzipped.
#[test]
fn a_sketched_scene_takes_at_most_three_bytes_a_point() {
    let scene = sketched_scene(60, 7);
    let mut events = scene.events.clone();
    let points: usize = point_lists(&mut events)
        .iter()
        .map(|l| match l {
            geosketch_core::compact::PointList::Stroke(p) => p.len(),
            geosketch_core::compact::PointList::Curve(p) => p.len(),
        })
        .sum();
    let gsk = geosketch_core::gsk::scene_to_gsk(&scene).unwrap();
    let json = geosketch_core::json::scene_to_json(&scene);
    let gzipped = gzip(json.as_bytes());
    let per_point = gsk.len() as f64 / points as f64;
    eprintln!(
        "{points} points: .gsk {} bytes ({per_point:.2} a point), JSON {}, JSON gzipped {}",
        gsk.len(),
        json.len(),
        gzipped.len()
    );
    assert!(points > 20_000, "{points} points");
    assert!(per_point <= 3.0, "{per_point:.2} bytes a point");
    assert!(gsk.len() < gzipped.len());
    // What is read back encodes to the same bytes.
    let back = geosketch_core::gsk::scene_from_gsk(&gsk).unwrap().scene;
    assert_eq!(geosketch_core::gsk::scene_to_gsk(&back).unwrap(), gsk);
}
