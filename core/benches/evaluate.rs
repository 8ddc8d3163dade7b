//! `cargo bench -p geosketch-core`: evaluation figures, each beside the baseline it is
//! compared with, measured in this run. Ends with one `name: value` line per figure.
//!
//! A plain harness: each figure is the median of repeated runs timed with `Instant`, and peak
//! memory comes from a counting allocator. Timings are printed, never asserted.
#![allow(
    clippy::unwrap_used,
    reason = "a benchmark whose setup fails should stop loudly"
)]

use std::hint::black_box;
use std::time::Duration;

use geosketch_core::event::{EventKind, Fold, Horizon, HorizonRule, Layer, River, RiverParams};
use geosketch_core::section::{Section, SectionCurve};
use geosketch_core::stroke::{Stroke, StrokePoint};
use geosketch_core::{MaterialId, Model, Scene, baseline, release_spare_memory};

mod harness;
use harness::scenes::{fault, playback_stories, scene};
use harness::{median, median_after, medians_interleaved, ms};

#[global_allocator]
static GLOBAL: harness::Counting = harness::Counting;

fn main() {
    // `cargo bench` passes `--bench`; `-- compaction`, `-- fault` or `-- export` runs only
    // those figures.
    println!(
        "geosketch-core evaluation benchmark ({} threads)",
        rayon::current_num_threads()
    );
    if std::env::args().skip(1).any(|a| a == "fault") {
        fault_figures(&scene(512, 50, 1));
        return;
    }
    if std::env::args().skip(1).any(|a| a == "export") {
        export_figures(&scene(512, 50, 1));
        return;
    }
    if std::env::args().skip(1).any(|a| a == "compaction") {
        let base = scene(512, 50, 1);
        let (cake, sketch) = compaction_figures(&base);
        println!("compaction_ns_per_column: {cake:.0}");
        println!("compaction_sketch_ns_per_column: {sketch:.0}");
        return;
    }

    // Full evaluation: 512 x 512, 50 events. Models are built and dropped in turn, as when
    // scenes are opened one after another: each fills the tile buffers the one before gave up.
    // The cold figure gives those back to the allocator before every run, so that each fills
    // fresh memory, as the first evaluation after starting does.
    let base = scene(512, 50, 1);
    let full = median(15, || {
        black_box(Model::new(base.clone()).unwrap());
    });
    let cold = median_after(9, release_spare_memory, || {
        black_box(Model::new(base.clone()).unwrap());
    });
    let literal = median(3, || {
        black_box(baseline::evaluate(&base).unwrap());
    });
    // The two must agree before their times mean anything.
    let model = Model::new(base.clone()).unwrap();
    let columns = baseline::evaluate(&base).unwrap();
    let agree = columns.iter().enumerate().all(|(k, c)| {
        let (i, j) = (k as u32 % 512, k as u32 / 512);
        model.column(i, j) == c.as_slice()
    });
    println!(
        "full evaluation 512x512, 50 events: {:.2} ms (into fresh memory: {:.2} ms); thesis-literal baseline (single thread): {:.1} ms; columns identical: {agree}",
        ms(full),
        ms(cold),
        ms(literal)
    );

    // Incremental: move a local river a fifth of the box long.
    let mut scene_a = base.clone();
    let local = |dx: f64| {
        EventKind::River(River {
            paths: vec![Stroke::from_xy(&[
                [400.0 + dx, 450.0],
                [460.0 + dx, 480.0],
                [520.0 + dx, 470.0],
                [600.0 + dx, 500.0],
            ])],
            params: RiverParams {
                width_m: 40.0,
                depth_m: 8.0,
                fill: Some(MaterialId(2)),
            },
        })
    };
    scene_a.insert(30, None, local(0.0));
    let mut scene_b = scene_a.clone();
    scene_b.events[30].kind = local(30.0);
    let mut model = Model::new(scene_a.clone()).unwrap();
    let mut flip = false;
    let mut tiles = 0;
    let incremental = median(31, || {
        flip = !flip;
        let next = if flip { &scene_b } else { &scene_a };
        tiles = model.update(next.clone()).unwrap().evaluated_tiles;
    });
    println!(
        "move a 200 m river by 30 m: {:.3} ms ({tiles} of {} tiles) against {:.2} ms full",
        ms(incremental),
        base.grid.tile_count(),
        ms(full)
    );

    // Live preview: a river being drawn grows by one 10 m segment per update.
    let mut drawing = base.clone();
    let drawn = drawing.push(
        None,
        EventKind::River(River {
            paths: vec![Stroke::from_xy(&[[100.0, 300.0], [110.0, 300.0]])],
            params: RiverParams {
                width_m: 40.0,
                depth_m: 8.0,
                fill: Some(MaterialId(2)),
            },
        }),
    );
    let index = drawing.index_of(drawn).unwrap_or(0);
    let mut model = Model::new(drawing.clone()).unwrap();
    let mut x = 110.0;
    let mut extend_tiles = Vec::new();
    let extend = median(60, || {
        x += 10.0;
        if let EventKind::River(r) = &mut drawing.events[index].kind {
            r.paths[0]
                .points
                .push(StrokePoint::new(x, 300.0 + 40.0 * (x / 90.0).sin()));
        }
        extend_tiles.push(model.update(drawing.clone()).unwrap().evaluated_tiles);
    });
    extend_tiles.sort_unstable();
    println!(
        "extend a river being drawn by 10 m: {:.3} ms (median {} tiles)",
        ms(extend),
        extend_tiles[extend_tiles.len() / 2]
    );

    // Events on sections (Paper A), last among the 50: adding a horizon or a fold against a
    // full evaluation, and a boundary being drawn (its curve grows by a point per update).
    let section = Section {
        from: [0.0, 500.0],
        to: [1000.0, 500.0],
    };
    let horizon = |curve: Vec<[f64; 2]>| {
        EventKind::Horizon(Horizon {
            sections: vec![SectionCurve { section, curve }],
            rule: HorizonRule::Deposit,
            material: Some(MaterialId(1)),
        })
    };
    let bump = |n: usize, amplitude: f64| -> Vec<[f64; 2]> {
        (0..n)
            .map(|k| {
                let s = 1000.0 * k as f64 / (n - 1).max(1) as f64;
                [s, amplitude * (std::f64::consts::PI * s / 1000.0).sin()]
            })
            .collect()
    };
    let mut section_figures = Vec::new();
    for (name, kind) in [
        (
            "horizon",
            horizon(bump(9, 60.0).iter().map(|p| [p[0], p[1] + 150.0]).collect()),
        ),
        (
            "fold",
            EventKind::Fold(Fold {
                sections: vec![SectionCurve {
                    section,
                    curve: bump(9, 40.0),
                }],
            }),
        ),
    ] {
        let mut with = base.clone();
        with.push(None, kind);
        let full_with = median(9, || {
            black_box(Model::new(with.clone()).unwrap());
        });
        let mut model = Model::new(base.clone()).unwrap();
        let mut flip = false;
        let mut tiles = 0;
        let added = median(9, || {
            flip = !flip;
            let stats = model
                .update(if flip { with.clone() } else { base.clone() })
                .unwrap();
            if flip {
                tiles = stats.evaluated_tiles;
            }
        });
        println!(
            "add a {name} drawn on a section last among 50 events: {:.2} ms ({tiles} of {} tiles) against {:.2} ms full",
            ms(added),
            base.grid.tile_count(),
            ms(full_with)
        );
        section_figures.push((name, added, full_with));
    }
    // Once as any model evaluates it, once keeping the columns before the last event (what
    // the app's live preview does): the redrawn boundary alone is evaluated.
    let mut boundary_figures = Vec::new();
    for keep in [false, true] {
        let mut drawing = base.clone();
        drawing.push(None, horizon(bump(2, 0.0)));
        let last = drawing.events.len() - 1;
        let mut model = Model::new(drawing.clone()).unwrap();
        model.keep_tail(keep);
        model.update(base.clone()).unwrap();
        model.update(drawing.clone()).unwrap();
        let mut n = 2;
        let boundary = median(15, || {
            n += 1;
            drawing.events[last].kind =
                horizon(bump(n, 60.0).iter().map(|p| [p[0], p[1] + 150.0]).collect());
            black_box(model.update(drawing.clone()).unwrap());
        });
        println!(
            "draw a boundary on a section (its curve one point longer per update), {}: {:.2} ms",
            if keep {
                "keeping the columns before it"
            } else {
                "every event evaluated"
            },
            ms(boundary)
        );
        boundary_figures.push(boundary);
    }
    let boundary = boundary_figures[0];
    let boundary_tail = boundary_figures[1];

    let fault_figures = fault_figures(&base);
    println!("faults and compaction on the GPU adapter: cargo bench -p geosketch --bench render");

    let story_figures = story_playback(&base);

    let (per_column_ns, sketch_ns) = compaction_figures(&base);

    // Peak memory: 1024 x 1024 with 100 events, from fresh memory (spare tile buffers held
    // before would hide what the evaluation needs).
    let big = scene(1024, 100, 2);
    release_spare_memory();
    let before = harness::Counting::current_bytes();
    harness::Counting::reset_peak();
    let model = Model::new(big).unwrap();
    let peak = harness::Counting::peak_bytes() - before;
    println!(
        "1024x1024, 100 events: peak heap during evaluation {:.1} MB, columns held {:.1} MB",
        peak as f64 / 1e6,
        model.heap_bytes() as f64 / 1e6
    );
    drop(model);

    println!("full_eval_ms: {:.2}", ms(full));
    println!("full_eval_cold_ms: {:.2}", ms(cold));
    println!("baseline_ms: {:.1}", ms(literal));
    // Against the cold figure: the baseline allocates afresh every time too.
    println!(
        "baseline_ratio: {:.1}",
        literal.as_secs_f64() / cold.as_secs_f64()
    );
    println!("incremental_ms: {:.3}", ms(incremental));
    println!(
        "incremental_ratio: {:.1}",
        full.as_secs_f64() / incremental.as_secs_f64()
    );
    println!("extend_ms: {:.3}", ms(extend));
    for (name, added, full_with) in &section_figures {
        println!("{name}_add_ms: {:.2}", ms(*added));
        println!("{name}_full_ms: {:.2}", ms(*full_with));
    }
    println!("boundary_preview_ms: {:.2}", ms(boundary));
    println!("boundary_preview_tail_ms: {:.2}", ms(boundary_tail));
    println!("peak_mem_mb: {:.1}", peak as f64 / 1e6);
    for (name, slip, full_fault, without) in fault_figures {
        println!("fault_{name}_full_ms: {:.2}", ms(full_fault));
        println!(
            "fault_{name}_full_ratio: {:.2}",
            full_fault.as_secs_f64() / without.as_secs_f64()
        );
        println!("fault_{name}_slip_update_ms: {:.2}", ms(slip));
        println!(
            "fault_{name}_slip_ratio: {:.1}",
            full_fault.as_secs_f64() / slip.as_secs_f64()
        );
    }
    println!("compaction_ns_per_column: {per_column_ns:.0}");
    println!("compaction_sketch_ns_per_column: {sketch_ns:.0}");
    for (name, incremental, whole) in story_figures {
        println!("story_{name}_frame_ms: {:.2}", ms(incremental));
        println!("story_{name}_whole_frame_ms: {:.2}", ms(whole));
    }
}

/// Story playback on the 512 x 512, 50-event scene, each frame made and then updated in the
/// incremental core (the story's frame made, then `Model::update`), against evaluating each
/// frame whole, same frames. Returns per story the time a frame takes each way.
fn story_playback(base: &Scene) -> Vec<(&'static str, Duration, Duration)> {
    let stories = playback_stories(base);
    let mut out = Vec::new();
    for (name, scene, story) in &stories {
        let (name, scene, story) = (*name, scene, story);
        // 12 frames a second.
        let frames = (story.duration_s() * 12.0).round() as usize;
        let times: Vec<f64> = (1..=frames).map(|k| k as f64 / 12.0).collect();
        let mut model = Model::new(story.at(scene, 0.0).scene).unwrap();
        let mut tiles = Vec::new();
        let played = median(3, || {
            model.update(story.at(scene, 0.0).scene).unwrap();
            for &t in &times {
                tiles.push(
                    model
                        .update(story.at(scene, t).scene)
                        .unwrap()
                        .evaluated_tiles,
                );
            }
        }) / frames as u32;
        let whole = median(1, || {
            for &t in &times {
                black_box(Model::new(story.at(scene, t).scene).unwrap());
            }
        }) / frames as u32;
        let end = Model::new(story.at(scene, story.duration_s()).scene).unwrap();
        let agree = (0..512).all(|j| (0..512).all(|i| model.column(i, j) == end.column(i, j)));
        tiles.sort_unstable();
        println!(
            "story playback, {name}: {:.2} ms a frame ({:.0} frames a second; median {} of {} tiles) against {:.2} ms evaluating each frame whole ({:.1}x); last frame identical: {agree}",
            ms(played),
            1.0 / played.as_secs_f64(),
            tiles[tiles.len() / 2],
            scene.grid.tile_count(),
            ms(whole),
            whole.as_secs_f64() / played.as_secs_f64()
        );
        out.push((name, played, whole));
    }
    out
}

/// Compaction: 50 constant layers, and the 50-event sketch, each evaluated with and without
/// it. Returns the ns per column on one thread that compaction adds to each.
fn compaction_figures(base: &Scene) -> (f64, f64) {
    let columns = (512 * 512) as f64;
    let threads = rayon::current_num_threads() as f64;
    let mut cake = Scene::new(base.grid, base.materials.clone());
    for k in 0..50 {
        cake.push(
            None,
            EventKind::Layer(Layer {
                thickness_m: 4.0,
                material: MaterialId([0, 1, 3][k % 3]),
            }),
        );
    }
    let mut out = Vec::new();
    for (name, plain) in [
        ("50 constant layers", cake),
        ("the 50-event sketch", base.clone()),
    ] {
        let mut compacted = plain.clone();
        compacted.compaction = Some(geosketch_core::compaction::Compaction {
            strength: 1.0,
            mode: geosketch_core::compaction::CompactionMode::Irreversible,
        });
        let (without, with) = medians_interleaved(
            15,
            || {
                black_box(Model::new(plain.clone()).unwrap());
            },
            || {
                black_box(Model::new(compacted.clone()).unwrap());
            },
        );
        // Dragging the strength: 1.0 and 1.2 in turn, each an update of the model.
        let mut stronger = compacted.clone();
        if let Some(c) = stronger.compaction.as_mut() {
            c.strength = 1.2;
        }
        let mut model = Model::new(compacted.clone()).unwrap();
        let mut flip = false;
        let strength_change = median(9, || {
            flip = !flip;
            model
                .update(if flip {
                    stronger.clone()
                } else {
                    compacted.clone()
                })
                .unwrap();
        });
        // The same drag previewed on fewer columns.
        let (weaker, stronger) = (preview_of(&compacted), preview_of(&stronger));
        let mut preview = Model::new(weaker.clone()).unwrap();
        let preview_change = median(9, || {
            flip = !flip;
            black_box(
                preview
                    .update(if flip {
                        stronger.clone()
                    } else {
                        weaker.clone()
                    })
                    .unwrap(),
            );
        });
        println!(
            "strength of {name} moved 1.0 <-> 1.2: {:.2} ms an update; previewed on {}x{} columns while dragged, {:.2} ms",
            ms(strength_change),
            weaker.grid.columns[0],
            weaker.grid.columns[1],
            ms(preview_change)
        );
        let per_column_ns =
            (with.as_secs_f64() - without.as_secs_f64()).max(0.0) / columns * 1e9 * threads;
        println!(
            "compaction of {name}: {:.2} ms with against {:.2} ms without ({:.2}x); {:.0} ns per column on one thread",
            ms(with),
            ms(without),
            with.as_secs_f64() / without.as_secs_f64(),
            per_column_ns
        );
        out.push(per_column_ns);
    }
    (out[0], out[1])
}

/// The scene on the grid a drag previews on (see `Grid::for_preview`).
fn preview_of(scene: &Scene) -> Scene {
    Scene {
        grid: scene.grid.for_preview().unwrap(),
        ..scene.clone()
    }
}

/// Faults: see the comments inside. Returns (name, slip update, full evaluation, the same
/// layers without the fault) per place.
fn fault_figures(base: &Scene) -> Vec<(&'static str, Duration, Duration, Duration)> {
    // Faults: 50 constant layers and one fault, its slip moved by 5 m per update (the slip
    // slider), against evaluating the faulted scene from scratch. Once with the fault after
    // all the layers, once with it in the middle of them (the layers after it are evaluated
    // again too).
    let cake = |n: usize, fault_at: usize, slip: f64| {
        let mut s = Scene::new(base.grid, base.materials.clone());
        for k in 0..n {
            if k == fault_at {
                s.push(None, fault(slip));
            }
            s.push(
                None,
                EventKind::Layer(Layer {
                    thickness_m: 4.0,
                    // Sand, shale, gravel: sediments only (water would rise to the top).
                    material: MaterialId([0, 1, 3][k % 3]),
                }),
            );
        }
        if fault_at >= n {
            s.push(None, fault(slip));
        }
        s
    };
    let mut fault_figures = Vec::new();
    // The same layers without the fault: what the goal compares a faulted evaluation with.
    let plain = cake(50, usize::MAX, 0.0);
    let plain = Scene {
        events: plain.events[..50].to_vec(),
        ..plain
    };
    for (name, at) in [("last", 50), ("middle", 25)] {
        let a = cake(50, at, -40.0);
        let b = cake(50, at, -45.0);
        // Each run of the faulted scene right after one of the same layers without the
        // fault, so that both see the machine alike.
        let (without, full_fault) = medians_interleaved(
            9,
            || {
                black_box(Model::new(plain.clone()).unwrap());
            },
            || {
                black_box(Model::new(a.clone()).unwrap());
            },
        );
        let mut model = Model::new(a.clone()).unwrap();
        let mut flip = false;
        let mut tiles = 0;
        let slip = median(21, || {
            flip = !flip;
            tiles = model
                .update(if flip { b.clone() } else { a.clone() })
                .unwrap()
                .evaluated_tiles;
        });
        // The incremental result is the full one.
        let again = Model::new(if flip { b.clone() } else { a.clone() }).unwrap();
        let agree = (0..512).all(|j| (0..512).all(|i| model.column(i, j) == again.column(i, j)));
        println!(
            "a fault {name} among 50 constant layers: {:.2} ms full, against {:.2} ms without it ({:.2}x)",
            ms(full_fault),
            ms(without),
            full_fault.as_secs_f64() / without.as_secs_f64()
        );
        println!(
            "  its slip moved by 5 m: {:.2} ms ({tiles} of {} tiles, from the fault on), {:.1}x faster than full; identical: {agree}",
            ms(slip),
            base.grid.tile_count(),
            full_fault.as_secs_f64() / slip.as_secs_f64()
        );
        // A drag previews on a grid with half the columns along each side, and the full grid
        // is evaluated once when it stops (the update above): the preview's slip updates,
        // and what starting it costs (the coarse scene evaluated whole).
        let (ca, cb) = (preview_of(&a), preview_of(&b));
        let start = median(9, || {
            black_box(Model::new(ca.clone()).unwrap());
        });
        let mut preview = Model::new(ca.clone()).unwrap();
        let preview_slip = median(21, || {
            flip = !flip;
            black_box(
                preview
                    .update(if flip { cb.clone() } else { ca.clone() })
                    .unwrap(),
            );
        });
        println!(
            "  dragging it, previewed on {}x{} columns: {:.2} ms a 5 m step ({:.1}x faster than the full grid's update, {:.1}x than a full evaluation), {:.2} ms to start",
            ca.grid.columns[0],
            ca.grid.columns[1],
            ms(preview_slip),
            ms(slip) / ms(preview_slip),
            ms(full_fault) / ms(preview_slip),
            ms(start)
        );
        fault_figures.push((name, slip, full_fault, without));
    }
    fault_figures
}

/// Exports of the 512 x 512, 50-event scene: the time to make each file's bytes from the
/// evaluated model and its size, beside the full evaluation that makes the model.
fn export_figures(base: &Scene) {
    use geosketch_core::interchange::{GridOf, model_grid, vtk::model_vtu};
    let evaluation = median(5, || drop(black_box(Model::new(base.clone()).unwrap())));
    let model = Model::new(base.clone()).unwrap();
    println!(
        "full evaluation 512x512, 50 events (the baseline): {:.2} ms",
        ms(evaluation)
    );
    let mut size = 0;
    let grid = median(5, || {
        size = black_box(model_grid(&model, GridOf::Top).to_text()).len();
    });
    println!(
        "export the top surface as an ESRI ASCII grid: {:.2} ms, {:.1} MB",
        ms(grid),
        size as f64 / 1e6
    );
    let vtu = median(5, || size = black_box(model_vtu(&model)).len());
    let cells: usize = (0..512)
        .flat_map(|j| (0..512).map(move |i| (i, j)))
        .map(|(i, j)| model.column(i, j).len())
        .sum();
    println!(
        "export the model's {cells} cells as VTK (.vtu): {:.2} ms, {:.1} MB",
        ms(vtu),
        size as f64 / 1e6
    );
    use geosketch_core::interchange::mesh::{MeshOptions, model_mesh};
    use geosketch_core::interchange::{gltf, obj, tsurf};
    let mut triangles = 0;
    let meshing = median(5, || {
        let mesh = black_box(model_mesh(&model, &MeshOptions::default()).unwrap());
        triangles = mesh.layers.iter().map(|l| l.triangles.len()).sum::<usize>();
    });
    let mesh = model_mesh(&model, &MeshOptions::default()).unwrap();
    let full_resolution: usize = mesh.layers.iter().map(|_| 4 * 513 * 513 + 8 * 513).sum();
    println!(
        "the meshes of {} layers: {:.2} ms, {triangles} triangles ({:.0} % of the {full_resolution} a closed solid per layer at full resolution would have)",
        mesh.layers.len(),
        ms(meshing),
        100.0 * triangles as f64 / full_resolution as f64
    );
    let glb = median(5, || size = black_box(gltf::model_glb(&mesh, true)).len());
    println!(
        "and as glTF (.glb) with the patterns as textures: {:.2} ms, {:.1} MB",
        ms(glb),
        size as f64 / 1e6
    );
    let obj_text = median(3, || {
        size = black_box(obj::model_obj(&mesh, "m.mtl")).0.len()
    });
    println!(
        "as OBJ: {:.2} ms, {:.1} MB",
        ms(obj_text),
        size as f64 / 1e6
    );
    let ts = median(3, || size = black_box(tsurf::model_tsurf(&mesh)).len());
    println!(
        "the layers' tops as GOCAD TSurf (.ts): {:.2} ms, {:.1} MB",
        ms(ts),
        size as f64 / 1e6
    );
    println!("export_asc_ms: {:.2}", ms(grid));
    println!("export_vtu_ms: {:.2}", ms(vtu));
    println!("export_mesh_ms: {:.2}", ms(meshing));
}
