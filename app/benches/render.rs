//! `cargo bench -p geosketch --bench render`: renderer and GPU engine figures (frames, a river
//! edit, a fault's slip, compaction, story playback), each beside its baseline, on one adapter
//! in one run; `-- story` measures story playback alone, `-- pen` a pen stroke's way to the
//! screen. Ends with one `name: value` line per
//! figure.
//!
//! A plain harness: each figure is the median of a few runs timed with `Instant` around the
//! GPU work and a wait for it to finish. Timings are printed, never asserted.
#![allow(
    clippy::unwrap_used,
    reason = "a benchmark whose setup fails should stop loudly"
)]

use std::time::Duration;

use geosketch::camera::{Camera, Preset};
use geosketch::render::{RayStats, RenderSettings, Renderer, Traversal};
use geosketch_core::compaction::{Compaction, CompactionMode};
use geosketch_core::event::{Fault, Layer};
use geosketch_core::file::load_scene;
use geosketch_core::gpu::GpuEngine;
use geosketch_core::stroke::Stroke;
use geosketch_core::{EventKind, Grid, MaterialId, Scene};
use geosketch_platform::Gpu;

#[path = "../../core/benches/harness/mod.rs"]
mod harness;
use harness::{median, ms};

fn main() {
    let gpu = Gpu::headless().unwrap();
    println!("geosketch render benchmark on {}", gpu.describe());
    // `cargo bench -p geosketch --bench render -- story`: story playback alone; `-- pen`:
    // the pen's way to the screen alone.
    if std::env::args().any(|a| a == "story") {
        story_playback(&gpu);
        return;
    }
    if std::env::args().any(|a| a == "pen") {
        pen_to_screen(&gpu);
        return;
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap();
    let scene = load_scene(&root.join("assets/scenes/composite.json")).unwrap();
    let layers = scene.layers().len();

    // Frames at 1200 x 600, one ray per pixel, max-mip against fixed steps of half a cell.
    let engine = GpuEngine::new(&gpu.device, &gpu.queue, scene.clone()).unwrap();
    let renderer = Renderer::new(&gpu.device, &gpu.queue).unwrap();
    let mut settings = RenderSettings::new(
        1200,
        600,
        Camera::preset(Preset::Oblique, scene.grid.size_m, 2.0),
    );
    settings.supersample = 1;
    settings.frame = Some(Preset::Oblique);
    let mut view = renderer
        .prepare(engine.scene(), engine.columns(), &settings)
        .unwrap();
    renderer.frame_model(&mut view).unwrap();
    let frame_stats = |traversal: Traversal| -> (Duration, RayStats) {
        let time = median(3, || {
            renderer.draw(&view, traversal);
            renderer.wait().unwrap();
        });
        (time, renderer.read(&view).unwrap().stats)
    };
    let (fast, fast_stats) = frame_stats(Traversal::MaxMip);
    let (slow, slow_stats) = frame_stats(Traversal::FixedStep);
    println!(
        "composite ({layers} layers), 1200x600: max-mip {:.1} ms ({:.1} mean, {} max steps per ray); fixed step {:.1} ms ({:.1} mean, {} max)",
        ms(fast),
        fast_stats.mean_steps,
        fast_stats.max_steps,
        ms(slow),
        slow_stats.mean_steps,
        slow_stats.max_steps
    );

    // The same frame with each lithology's rock pattern on the faces (the frames above have
    // none).
    let mut patterned = settings.clone();
    patterned.style.patterns = true;
    let mut patterned_view = renderer
        .prepare(engine.scene(), engine.columns(), &patterned)
        .unwrap();
    renderer.frame_model(&mut patterned_view).unwrap();
    let patterned_frame = median(3, || {
        renderer.draw(&patterned_view, Traversal::MaxMip);
        renderer.wait().unwrap();
    });
    println!(
        "composite, 1200x600, with rock patterns: {:.1} ms against {:.1} ms without",
        ms(patterned_frame),
        ms(fast)
    );

    // The same scene in the section view (the south-west to north-east diagonal, face-on),
    // against the oblique frame above on the same adapter.
    let mut section_settings = settings.clone();
    section_settings.section =
        geosketch::section::SectionView::across([0.0, 0.0], [1.0, 1.0], scene.grid.size_m);
    let section_view = renderer
        .prepare(engine.scene(), engine.columns(), &section_settings)
        .unwrap();
    let section_frame = median(3, || {
        renderer.draw(&section_view, Traversal::MaxMip);
        renderer.wait().unwrap();
    });
    let section_stats = renderer.read(&section_view).unwrap().stats;
    println!(
        "composite, 1200x600, section view along the diagonal: {:.1} ms ({:.1} mean, {} max steps per ray) against the oblique frame's {:.1} ms",
        ms(section_frame),
        section_stats.mean_steps,
        section_stats.max_steps,
        ms(fast)
    );

    // GPU engine: move the present river by 30 m (dirty tiles only) against a full evaluation.
    let index = scene
        .events
        .iter()
        .position(|e| e.name.as_deref() == Some("present river"))
        .unwrap();
    let mut moved = scene.clone();
    if let EventKind::River(r) = &mut moved.events[index].kind {
        for p in &mut r.paths[0].points {
            p.x += 30.0;
        }
    }
    let mut engine = GpuEngine::new(&gpu.device, &gpu.queue, scene.clone()).unwrap();
    let mut flip = false;
    let mut tiles = 0;
    let incremental = median(7, || {
        flip = !flip;
        let next = if flip { &moved } else { &scene };
        tiles = engine.update(next.clone()).unwrap().evaluated_tiles;
        engine.wait().unwrap();
    });
    let full = median(5, || {
        let e = GpuEngine::new(&gpu.device, &gpu.queue, scene.clone()).unwrap();
        e.wait().unwrap();
    });
    println!(
        "GPU engine: move a river by 30 m {:.1} ms ({tiles} of {} tiles) against a full evaluation {:.1} ms",
        ms(incremental),
        scene.grid.tile_count(),
        ms(full)
    );

    // Faults on the GPU: 512 x 512 columns, 50 constant layers and a fault after them or in
    // their middle, its slip moved by 5 m per update (the slip slider) against evaluating
    // from scratch and against the layers without the fault; the same drag previewed on the
    // coarser grid (`Grid::for_preview`); and the cost of compaction, the same layers
    // evaluated with and without it.
    let cake = |slip_y: f64, fault_at: Option<usize>, compaction: bool| {
        let mut s = Scene::new(
            Grid {
                columns: [512, 512],
                size_m: [1000.0, 1000.0, 400.0],
            },
            // Sandstone, shale and conglomerate, as in `cargo bench -p geosketch-core`.
            geosketch_core::material::palette_of(&["sandstone", "shale", "conglomerate"]),
        );
        let dip = 60f64.to_radians().tan();
        let fault = EventKind::Fault(Fault {
            trace: Stroke::from_xy(&[[0.0, 500.0], [1000.0, 520.0]]),
            profile: vec![
                [-2000.0, 150.0 + 2000.0 * dip],
                [2000.0, 150.0 - 2000.0 * dip],
            ],
            slip_m: [0.0, slip_y],
            taper: false,
        });
        for k in 0..=50 {
            if fault_at == Some(k) {
                s.push(None, fault.clone());
            }
            if k < 50 {
                s.push(
                    None,
                    EventKind::Layer(Layer {
                        thickness_m: 4.0,
                        material: MaterialId(k as u32 % 3),
                    }),
                );
            }
        }
        s.compaction = compaction.then_some(Compaction {
            strength: 1.0,
            mode: CompactionMode::Irreversible,
        });
        s
    };
    let evaluate = |s: &Scene| {
        median(5, || {
            let e = GpuEngine::new(&gpu.device, &gpu.queue, s.clone()).unwrap();
            e.wait().unwrap();
        })
    };
    // Updates between two scenes in turn, and the tiles each evaluated.
    let updates = |a: &Scene, b: &Scene| {
        let mut engine = GpuEngine::new(&gpu.device, &gpu.queue, a.clone()).unwrap();
        let mut flip = false;
        let mut tiles = 0;
        let time = median(7, || {
            flip = !flip;
            tiles = engine
                .update(if flip { b.clone() } else { a.clone() })
                .unwrap()
                .evaluated_tiles;
            engine.wait().unwrap();
        });
        (time, tiles)
    };
    let without = evaluate(&cake(0.0, None, false));
    let mut fault_figures = Vec::new();
    for (place, at) in [("after", 50), ("in the middle of", 25)] {
        let (a, b) = (cake(-40.0, Some(at), false), cake(-45.0, Some(at), false));
        let full_fault = evaluate(&a);
        let (slip, fault_tiles) = updates(&a, &b);
        let coarse = |s: &Scene| Scene {
            grid: s.grid.for_preview().unwrap(),
            ..s.clone()
        };
        let (preview, _) = updates(&coarse(&a), &coarse(&b));
        println!(
            "GPU engine: move the slip of a fault {place} 50 layers by 5 m {:.1} ms ({fault_tiles} of {} tiles), previewed while dragged {:.1} ms, against a full evaluation {:.1} ms ({:.2}x the {:.1} ms without the fault)",
            ms(slip),
            a.grid.tile_count(),
            ms(preview),
            ms(full_fault),
            full_fault.as_secs_f64() / without.as_secs_f64(),
            ms(without)
        );
        fault_figures.push((full_fault, slip));
    }
    let (full_fault, slip) = fault_figures[0];
    let with = evaluate(&cake(0.0, None, true));
    let per_column_ns =
        (with.as_secs_f64() - without.as_secs_f64()).max(0.0) / (512.0 * 512.0) * 1e9;
    println!(
        "GPU engine: 50 layers with compaction {:.1} ms against {:.1} ms without ({:.2}x, {per_column_ns:.1} ns per column)",
        ms(with),
        ms(without),
        with.as_secs_f64() / without.as_secs_f64()
    );

    println!("frame_ms: {:.1}", ms(fast));
    println!("baseline_frame_ms: {:.1}", ms(slow));
    println!("section_frame_ms: {:.1}", ms(section_frame));
    println!("patterned_frame_ms: {:.1}", ms(patterned_frame));
    println!(
        "frame_ratio: {:.2}",
        slow.as_secs_f64() / fast.as_secs_f64()
    );
    println!("mean_steps: {:.1}", fast_stats.mean_steps);
    println!("max_steps: {}", fast_stats.max_steps);
    println!("baseline_mean_steps: {:.1}", slow_stats.mean_steps);
    println!("baseline_max_steps: {}", slow_stats.max_steps);
    println!("gpu_update_ms: {:.1}", ms(incremental));
    println!("gpu_full_ms: {:.1}", ms(full));
    println!(
        "gpu_update_ratio: {:.1}",
        full.as_secs_f64() / incremental.as_secs_f64()
    );
    println!("gpu_fault_full_ms: {:.1}", ms(full_fault));
    println!("gpu_fault_slip_update_ms: {:.1}", ms(slip));
    println!(
        "gpu_fault_slip_ratio: {:.1}",
        full_fault.as_secs_f64() / slip.as_secs_f64()
    );
    println!("gpu_compaction_ns_per_column: {per_column_ns:.1}");
    story_playback(&gpu);
}

/// Story playback on the GPU engine and on the CPU core, the same stories and frames as
/// `core`'s benchmark (the 512 x 512, 50-event scene, 12 frames a second): each frame made and
/// updated incrementally, against each frame evaluated whole, both engines in this run. The
/// last incremental frame's columns are compared with the whole evaluation of that frame.
fn story_playback(gpu: &Gpu) {
    use geosketch_core::Model;
    let base = harness::scenes::scene(512, 50, 1);
    for (name, scene, story) in harness::scenes::playback_stories(&base) {
        let frames = (story.duration_s() * 12.0).round() as usize;
        let times: Vec<f64> = (1..=frames).map(|k| k as f64 / 12.0).collect();
        let start = story.at(&scene, 0.0).scene;
        // Whole evaluations are slow on a software adapter: every third frame of them.
        let some: Vec<f64> = times.iter().copied().step_by(3).collect();
        let mut engine = GpuEngine::new(&gpu.device, &gpu.queue, start.clone()).unwrap();
        let gpu_played = median(1, || {
            engine.update(start.clone()).unwrap();
            for &t in &times {
                engine.update(story.at(&scene, t).scene).unwrap();
            }
            engine.wait().unwrap();
        }) / frames as u32;
        let gpu_whole = median(1, || {
            for &t in &some {
                let e = GpuEngine::new(&gpu.device, &gpu.queue, story.at(&scene, t).scene).unwrap();
                e.wait().unwrap();
            }
        }) / some.len() as u32;
        let end = story.at(&scene, story.duration_s()).scene;
        let fresh = GpuEngine::new(&gpu.device, &gpu.queue, end.clone()).unwrap();
        let agree = engine.read_columns().unwrap() == fresh.read_columns().unwrap();
        let mut model = Model::new(start.clone()).unwrap();
        let cpu_played = median(1, || {
            model.update(start.clone()).unwrap();
            for &t in &times {
                model.update(story.at(&scene, t).scene).unwrap();
            }
        }) / frames as u32;
        let cpu_whole = median(1, || {
            for &t in &some {
                std::hint::black_box(Model::new(story.at(&scene, t).scene).unwrap());
            }
        }) / some.len() as u32;
        println!(
            "story playback, {name} ({frames} frames): GPU engine {:.1} ms a frame against {:.1} ms evaluating each frame whole ({:.1}x; last frame identical: {agree}); CPU core {:.1} ms against {:.1} ms ({:.1}x)",
            ms(gpu_played),
            ms(gpu_whole),
            gpu_whole.as_secs_f64() / gpu_played.as_secs_f64(),
            ms(cpu_played),
            ms(cpu_whole),
            cpu_whole.as_secs_f64() / cpu_played.as_secs_f64()
        );
        println!("gpu_story_{name}_frame_ms: {:.1}", ms(gpu_played));
        println!("gpu_story_{name}_whole_frame_ms: {:.1}", ms(gpu_whole));
        println!("cpu_story_{name}_frame_ms: {:.1}", ms(cpu_played));
        println!("cpu_story_{name}_whole_frame_ms: {:.1}", ms(cpu_whole));
    }
}

/// A recorded river stroke replayed through the app's own path without a window: each
/// sample through the editor (routing, inference, the live preview), and every sample that
/// changes the preview drawn as the render worker draws it, waiting for the GPU after each
/// stage so that each has its own time. On the CPU engine and on the GPU engine, the example
/// scene, the view at half resolution as while drawing.
fn pen_to_screen(gpu: &Gpu) {
    use geosketch::document::Document;
    use geosketch::editor::Editor;
    use geosketch::engine::EngineChoice;
    use geosketch::worker::{Engines, FrameRequest, FrameStages, Reply, draw};
    use std::sync::Arc;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap();
    let text =
        std::fs::read_to_string(root.join("tests/recordings/river/river-000.jsonl")).unwrap();
    let recording = geosketch_input::Recording::parse(&text).unwrap();
    let scene = geosketch::shell::example_scene();
    let frames = geosketch::frames::Frames::new();
    let renderer = Renderer::new(&gpu.device, &gpu.queue).unwrap();
    for (name, choice) in [("CPU", EngineChoice::Cpu), ("GPU", EngineChoice::Gpu)] {
        let mut editor = Editor::new(Document::new(scene.clone(), None));
        editor.viewport_pt = recording.header.viewport;
        editor.camera =
            geosketch::editor::replay::view_camera("oblique", &scene, editor.viewport_pt).unwrap();
        let mut engines = Engines::on(choice);
        let mut id = 0;
        let mut frame = |editor: &Editor, engines: &mut Engines| {
            id += 1;
            let job = FrameRequest {
                scene: editor.shown_scene(),
                settings: frames.render_settings(editor, 0.5),
                id,
                preview: false,
            };
            match draw(gpu, &renderer, engines, &job, true) {
                Reply::Frame(drawn) => (drawn.stages, drawn.frame.width, drawn.frame.height),
                _ => panic!("no frame"),
            }
        };
        // The whole scene evaluated once, before the pen comes down.
        let (_, width, height) = frame(&editor, &mut engines);
        let mut shown: Arc<geosketch_core::Scene> = editor.shown_scene();
        let mut samples: Vec<(Duration, FrameStages)> = Vec::new();
        for sample in &recording.samples {
            editor.now = sample.t_ms / 1000.0;
            let since = std::time::Instant::now();
            editor.pointer(sample);
            let input = since.elapsed();
            let now = editor.shown_scene();
            if Arc::ptr_eq(&now, &shown) || *now == *shown {
                continue;
            }
            shown = now;
            let (stages, ..) = frame(&editor, &mut engines);
            samples.push((input, stages));
        }
        let totals: Vec<Duration> = samples.iter().map(|(i, s)| *i + s.total()).collect();
        let mut sorted = totals.clone();
        sorted.sort();
        let share = |f: &dyn Fn(&(Duration, FrameStages)) -> Duration| {
            let part: f64 = samples.iter().map(|s| f(s).as_secs_f64()).sum();
            let all: f64 = totals.iter().map(Duration::as_secs_f64).sum();
            100.0 * part / all.max(1e-12)
        };
        let median_ms = ms(sorted[sorted.len() / 2]);
        let p95_ms = ms(sorted[(sorted.len() * 95 / 100).min(sorted.len() - 1)]);
        println!(
            "pen to screen, {name} engine, {width} x {height} pixels, {} frames for {} samples: median {median_ms:.1} ms, 95th percentile {p95_ms:.1} ms; input {:.0} %, evaluation {:.0} %, upload {:.0} %, ray casting {:.0} %, read back {:.0} % (present: the display's next refresh, not measured here)",
            samples.len(),
            recording.samples.len(),
            share(&|s| s.0),
            share(&|s| s.1.evaluate),
            share(&|s| s.1.upload),
            share(&|s| s.1.ray_cast),
            share(&|s| s.1.read_back),
        );
        let key = name.to_lowercase();
        println!("pen_to_screen_{key}_median_ms: {median_ms:.1}");
        println!("pen_to_screen_{key}_p95_ms: {p95_ms:.1}");
    }
}
