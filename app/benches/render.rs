//! `cargo bench -p geosketch --bench render`: renderer and GPU engine figures, each beside its
//! baseline, on one adapter in one run. Ends with one `name: value` line per figure.
//!
//! A plain harness: each figure is the median of a few runs timed with `Instant` around the
//! GPU work and a wait for it to finish. Timings are printed, never asserted.
#![allow(
    clippy::unwrap_used,
    reason = "a benchmark whose setup fails should stop loudly"
)]

use std::time::{Duration, Instant};

use geosketch::render::camera::{Camera, Preset};
use geosketch::render::{RayStats, RenderSettings, Renderer, Traversal};
use geosketch_core::EventKind;
use geosketch_core::file::load_scene;
use geosketch_core::gpu::GpuEngine;
use geosketch_platform::Gpu;

fn median(runs: usize, mut f: impl FnMut()) -> Duration {
    f();
    let mut times: Vec<Duration> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed()
        })
        .collect();
    times.sort();
    times[times.len() / 2]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn main() {
    let gpu = Gpu::headless().unwrap();
    println!("geosketch render benchmark on {}", gpu.describe());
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
    let view = renderer
        .prepare(engine.scene(), engine.columns(), &settings)
        .unwrap();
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

    println!("frame_ms: {:.1}", ms(fast));
    println!("baseline_frame_ms: {:.1}", ms(slow));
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
}
