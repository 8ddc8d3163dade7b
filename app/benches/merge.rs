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
    // An edit of the copy's own scene (whose drawn points are rounded as a file has them).
    let one = edited(copy.scene(), 5, 1.0);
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

    // Interpretations: forking the merged copy, drawing the one not shown, and what a save
    // writes beside the scene once forked (the baseline: the same copy never forked).
    let plain_sections = median(runs, || {
        std::hint::black_box(m.sections());
    });
    let fresh = std::cell::RefCell::new(m.clone());
    let fork = median_after(
        runs,
        || *fresh.borrow_mut() = m.clone(),
        || {
            fresh.borrow_mut().fork("other reading").unwrap();
        },
    );
    let mut forked = m.clone();
    forked.fork("other reading").unwrap();
    let main = forked.alternatives()[0].id;
    let beside = median(runs, || {
        std::hint::black_box(forked.alternative_scene(main));
    });
    // The first save after the others changed encodes them; a save after an edit of the open
    // one reuses that.
    let fresh = std::cell::RefCell::new(forked.clone());
    let first_save = median_after(
        runs,
        || {
            let mut f = forked.clone();
            f.rename_alternative(main, "main reading").unwrap();
            *fresh.borrow_mut() = f;
        },
        || {
            std::hint::black_box(fresh.borrow().sections());
        },
    );
    forked.sections();
    let edit = edited(forked.scene(), 9, 1.0);
    let after_edit = median_after(
        runs,
        || {
            let mut f = forked.clone();
            f.commit(&edit);
            *fresh.borrow_mut() = f;
        },
        || {
            std::hint::black_box(fresh.borrow().sections());
        },
    );
    let bytes = |sections: Vec<gsk::Section>| sections.iter().map(|s| s.1.len()).sum::<usize>();
    let (plain_bytes, forked_bytes) = (bytes(m.sections()), bytes(forked.sections()));
    println!(
        "{} events: forked in {:.1} ms; the other interpretation's scene made in {:.1} ms",
        m.scene().events.len(),
        ms(fork),
        ms(beside),
    );
    println!(
        "  registers once forked: {forked_bytes} bytes, written in {:.1} ms after the others \
         changed, {:.1} ms after an edit of the open one ({plain_bytes} bytes in {:.1} ms \
         never forked)",
        ms(first_save),
        ms(after_edit),
        ms(plain_sections),
    );
    figures.push(("fork_548_events_ms", ms(fork)));
    figures.push(("forked_sections_first_ms", ms(first_save)));
    figures.push(("forked_sections_after_edit_ms", ms(after_edit)));
    figures.push(("forked_sections_bytes", forked_bytes as f64));

    // What one new stroke costs to send: a 400-point river drawn on one copy, as the edits
    // the other lacks, against the same event alone in a .gsk.
    let mut tablet = Mergeable::from_scene(&scene, ReplicaId::of_content(&scene), ReplicaId(20));
    let laptop = tablet.clone();
    let path: Vec<geosketch_core::stroke::StrokePoint> = (0..400)
        .map(|i| {
            let t = f64::from(i) / 399.0;
            geosketch_core::stroke::StrokePoint {
                x: 1000.0 * t,
                y: 500.0 + 120.0 * (6.0 * t).sin(),
                pressure: Some(0.4 + 0.3 * (9.0 * t).cos()),
            }
        })
        .collect();
    let mut s = tablet.scene().clone();
    let river = EventKind::River(geosketch_core::event::River {
        paths: vec![geosketch_core::stroke::Stroke::new(path)],
        params: geosketch_core::event::RiverParams {
            width_m: 60.0,
            depth_m: 12.0,
            fill: None,
        },
    });
    s.push(None, river.clone());
    tablet.commit(&s);
    let stroke = tablet.delta_since(&laptop.versions());
    let mut alone = Scene::new(scene.grid, scene.materials.clone());
    alone.push(None, river);
    let alone = gsk::scene_to_gsk(&alone).unwrap().len()
        - gsk::scene_to_gsk(&Scene::new(scene.grid, scene.materials.clone()))
            .unwrap()
            .len();
    println!(
        "one 400-point stroke: {} bytes to send ({} bytes for the same event in a .gsk)",
        stroke.len(),
        alone
    );
    figures.push(("stroke_delta_bytes", stroke.len() as f64));

    // Catching up after 1,000 edits made offline (thickness and depth changes, new layers).
    let mut offline = laptop.clone();
    offline.set_replica(ReplicaId(21));
    for i in 0..1000 {
        let s = if i % 10 == 0 {
            let mut s = offline.scene().clone();
            s.push(None, s.events[0].kind.clone());
            s
        } else {
            edited(offline.scene(), i, 0.5)
        };
        s.validate().unwrap();
        offline.commit(&s);
    }
    let seen = laptop.versions();
    let delta = offline.delta_since(&seen);
    let make_delta = median(runs, || {
        std::hint::black_box(offline.delta_since(&seen));
    });
    let fresh = std::cell::RefCell::new(laptop.clone());
    let apply = median_after(
        runs,
        || *fresh.borrow_mut() = laptop.clone(),
        || {
            std::hint::black_box(fresh.borrow_mut().apply_delta(&delta).unwrap());
        },
    );
    println!(
        "catching up on 1,000 offline edits: {} bytes, made in {:.1} ms, applied in {:.1} ms",
        delta.len(),
        ms(make_delta),
        ms(apply)
    );
    figures.push(("catch_up_1000_bytes", delta.len() as f64));
    figures.push(("catch_up_1000_ms", ms(make_delta) + ms(apply)));
    for (name, value) in figures {
        println!("{name}: {value:.3}");
    }
}
