//! `cargo bench -p geosketch --bench format`: the size of one sketched scene (60 events drawn
//! with the pen, `geosketch::synthetic`) in each encoding, bytes per drawn point, and the time
//! to encode and decode it, all in one run. Ends with one `name: value` line per figure.
//!
//! Timings are medians of a few runs timed with `Instant`; they are printed, never asserted.
#![allow(
    clippy::unwrap_used,
    reason = "a benchmark whose setup fails should stop loudly"
)]

use std::io::{Read as _, Write as _};

use geosketch::synthetic::sketched_scene;
use geosketch_core::compact::{PointList, point_lists};
use geosketch_core::{Scene, gsk, json};

#[path = "../../core/benches/harness/mod.rs"]
mod harness;
use harness::{median, ms};

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut z = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(bytes).unwrap();
    z.finish().unwrap()
}

fn gunzip(bytes: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    flate2::read::GzDecoder::new(bytes)
        .read_to_end(&mut out)
        .unwrap();
    out
}

fn main() {
    let scene = sketched_scene(60, 7);
    let mut events = scene.events.clone();
    let points: usize = point_lists(&mut events)
        .iter()
        .map(|l| match l {
            PointList::Stroke(p) => p.len(),
            PointList::Curve(p) => p.len(),
        })
        .sum();
    println!(
        "geosketch format benchmark: {} events, {points} drawn points",
        scene.events.len()
    );
    let runs = 9;
    let mut figures: Vec<(String, f64)> = Vec::new();
    let mut report = |name: &str, bytes: usize, encode: f64, decode: f64| {
        println!(
            "{name:>13}: {bytes:>8} bytes, {:>5.2} bytes a point, encode {encode:>7.2} ms, decode {decode:>7.2} ms",
            bytes as f64 / points as f64
        );
        let key = name.replace(' ', "_");
        figures.push((
            format!("{key}_bytes_per_point"),
            bytes as f64 / points as f64,
        ));
        figures.push((format!("{key}_encode_ms"), encode));
        figures.push((format!("{key}_decode_ms"), decode));
    };

    let file = gsk::scene_to_gsk(&scene).unwrap();
    let encode = ms(median(runs, || drop(gsk::scene_to_gsk(&scene).unwrap())));
    let decode = ms(median(runs, || drop(gsk::scene_from_gsk(&file).unwrap())));
    report(".gsk", file.len(), encode, decode);

    // The baseline: the scene as postcard encodes it (as `.gsk` did before version 4).
    let raw = postcard::to_stdvec(&scene).unwrap();
    let encode = ms(median(runs, || drop(postcard::to_stdvec(&scene).unwrap())));
    let decode = ms(median(runs, || {
        drop(postcard::from_bytes::<Scene>(&raw).unwrap());
    }));
    report("raw postcard", raw.len(), encode, decode);

    let text = json::scene_to_json(&scene);
    let encode = ms(median(runs, || drop(json::scene_to_json(&scene))));
    let decode = ms(median(runs, || drop(json::scene_from_json(&text).unwrap())));
    report("JSON", text.len(), encode, decode);

    let zipped = gzip(text.as_bytes());
    let encode = ms(median(runs, || {
        drop(gzip(json::scene_to_json(&scene).as_bytes()))
    }));
    let decode = ms(median(runs, || {
        let text = String::from_utf8(gunzip(&zipped)).unwrap();
        drop(json::scene_from_json(&text).unwrap());
    }));
    report("JSON gzipped", zipped.len(), encode, decode);

    for (name, value) in figures {
        println!("{name}: {value:.3}");
    }
}
