//! `cargo bench -p geosketch --bench merge`: what merging costs. A copy of a sketched scene
//! (`geosketch::synthetic`) is made mergeable, edited (one event, as a slider does) and
//! written with its registers; two copies of a 500-event scene, each with 50 events edited
//! and 25 added apart, are merged. The baseline of each figure is measured in the same run:
//! the plain scene's own clone and `.gsk` encoding. Ends with one `name: value` line per
//! figure.
//!
//! Timings are medians of a few runs timed with `Instant`; they are printed, never asserted.
#![allow(
    clippy::unwrap_used,
    reason = "a benchmark whose setup fails should stop loudly"
)]

use geosketch::synthetic::sketched_scene;
use geosketch_core::event::EventKind;
use geosketch_core::merge::{Mergeable, ReplicaId};
use geosketch_core::{Scene, gsk};

#[path = "../../core/benches/harness/mod.rs"]
mod harness;
use harness::{median, median_after, ms};

/// `scene` with the thickness of its `k`-th layer (or the depth of its `k`-th river) changed.
fn edited(scene: &Scene, k: usize, by: f64) -> Scene {
    let mut s = scene.clone();
    let n = s.events.len();
    match &mut s.events[k % n].kind {
        EventKind::Layer(l) => l.thickness_m += by,
        EventKind::River(r) => r.params.depth_m += by,
        EventKind::Area(a) => a.params.height_m *= 1.0 + by / 100.0,
        _ => s.events[k % n].name = Some(format!("edited {by}")),
    }
    s
}

fn main() {
    let runs = 7;
    let mut figures: Vec<(&str, f64)> = Vec::new();
    let scene = sketched_scene(60, 7);
    println!("geosketch merge benchmark: {} events", scene.events.len());
    let origin = ReplicaId::of_content(&scene);
    let copy = Mergeable::from_scene(&scene, origin, ReplicaId(1));
    let make = median(runs, || {
        std::hint::black_box(Mergeable::from_scene(&scene, origin, ReplicaId(1)));
    });
    let clone = median(runs, || {
        std::hint::black_box(scene.clone());
    });
    let one = edited(&scene, 5, 1.0);
    let fresh = std::cell::RefCell::new(copy.clone());
    let commit = median_after(
        runs,
        || *fresh.borrow_mut() = copy.clone(),
        || {
            std::hint::black_box(fresh.borrow_mut().commit(&one));
        },
    );
    let section = copy.to_section();
    let plain = gsk::scene_to_gsk(&scene).unwrap();
    let write = median(runs, || {
        std::hint::black_box(copy.to_section());
    });
    let encode = median(runs, || {
        std::hint::black_box(gsk::scene_to_gsk(&scene).unwrap());
    });
    let read = median(runs, || {
        std::hint::black_box(Mergeable::from_section(&scene, &section, ReplicaId(2)).unwrap());
    });
    println!(
        "60 events: made mergeable in {:.2} ms (a clone of the scene: {:.2} ms); one edit \
         committed in {:.2} ms",
        ms(make),
        ms(clone),
        ms(commit),
    );
    println!(
        "60 events: registers {} bytes beside the {}-byte .gsk; written in {:.2} ms (the \
         .gsk in {:.2} ms), read in {:.2} ms",
        section.len(),
        plain.len(),
        ms(write),
        ms(encode),
        ms(read)
    );
    figures.push(("make_ms", ms(make)));
    figures.push(("commit_one_edit_ms", ms(commit)));
    figures.push(("registers_bytes", section.len() as f64));
    figures.push(("gsk_bytes", plain.len() as f64));

    // Two copies of a 500-event scene edited apart.
    let big = sketched_scene(500, 11);
    let origin = ReplicaId::of_content(&big);
    let mut a = Mergeable::from_scene(&big, origin, ReplicaId(10));
    let mut b = Mergeable::from_scene(&big, origin, ReplicaId(11));
    for i in 0..50 {
        let s = edited(a.scene(), i * 7, 2.0);
        a.commit(&s);
        let s = edited(b.scene(), i * 11 + 3, 3.0);
        b.commit(&s);
    }
    let extra = sketched_scene(25, 99);
    for (copy, at) in [(&mut a, 100), (&mut b, 300)] {
        let mut s = copy.scene().clone();
        for e in &extra.events[1..] {
            s.insert(at, e.name.clone(), e.kind.clone());
        }
        copy.commit(&s);
    }
    let fresh = std::cell::RefCell::new(a.clone());
    let merge = median_after(
        runs,
        || *fresh.borrow_mut() = a.clone(),
        || {
            std::hint::black_box(fresh.borrow_mut().merge(&b));
        },
    );
    let clone_a = median(runs, || {
        std::hint::black_box(a.clone());
    });
    let mut m = a.clone();
    m.merge(&b);
    println!(
        "{} + {} events: merged into {} in {:.1} ms (a clone of one copy: {:.1} ms)",
        a.scene().events.len(),
        b.scene().events.len(),
        m.scene().events.len(),
        ms(merge),
        ms(clone_a)
    );
    figures.push(("merge_500_events_ms", ms(merge)));
    for (name, value) in figures {
        println!("{name}: {value:.3}");
    }
}
