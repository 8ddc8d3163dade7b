//! `cargo bench -p geosketch-input`: recognition and filtering figures. Ends with one
//! `name: value` line per figure.
//!
//! A plain harness: medians of repeated runs timed with `Instant`; allocations are counted by
//! a counting allocator. Timings are printed, never asserted.
#![allow(
    clippy::expect_used,
    reason = "a benchmark whose setup fails should stop loudly"
)]

use std::hint::black_box;
use std::time::{Duration, Instant};

use geosketch_input::*;

#[path = "../../core/benches/harness/mod.rs"]
mod harness;
use harness::median;

#[global_allocator]
static GLOBAL: harness::Counting = harness::Counting;

/// `n` samples of a pen drawing a meander at 240 Hz.
fn pen_samples(n: usize) -> Vec<Sample> {
    (0..n)
        .map(|k| {
            let t = k as f64 / n as f64;
            Sample {
                pos: [
                    100.0 + 800.0 * t,
                    400.0 + 120.0 * (t * 25.0).sin() + 0.3 * (k as f64 * 1.7).sin(),
                ],
                hit: None,
                pressure: Some(0.5 + 0.2 * (t * 9.0).sin() as f32),
                tilt: None,
                t_ms: k as f64 * 1000.0 / 240.0,
                pointer: 1,
                kind: PointerKind::Pen,
                phase: match k {
                    0 => Phase::Down,
                    _ if k + 1 == n => Phase::Up,
                    _ => Phase::Move,
                },
            }
        })
        .collect()
}

fn main() {
    let view = MapSurface {
        viewport_pt: [1000.0, 800.0],
        box_m: [1000.0, 1000.0],
    };
    let samples = pen_samples(2000);

    // Filtering: every sample through the router (dedupe, One Euro, pressure, picking).
    let mut router = Router::new(RouterSettings::default(), StrokeSettings::default());
    let mut events = Vec::with_capacity(4);
    let mut stroke = None;
    let mut per_sample = Duration::ZERO;
    let mut allocations_in_moves = 0;
    for _ in 0..20 {
        let t = Instant::now();
        for s in &samples {
            events.clear();
            if s.phase == Phase::Move {
                let before = harness::Counting::allocations();
                router.handle(s, Some(&view), &mut events);
                allocations_in_moves += harness::Counting::allocations() - before;
            } else {
                router.handle(s, Some(&view), &mut events);
            }
            if let Some(RouterEvent::StrokeFinished(st)) = events.pop() {
                stroke = Some(st);
            }
        }
        per_sample = per_sample.max(t.elapsed() / samples.len() as u32);
    }
    let stroke = stroke.expect("the stroke finished");
    let moves = 20 * (samples.len() - 2);
    let budget_240 = Duration::from_secs_f64(1.0 / 240.0);
    println!(
        "filtering: {:.2} µs per sample (worst of 20 runs), {:.0} times faster than 240 Hz input; {allocations_in_moves} allocations in {moves} move samples",
        per_sample.as_secs_f64() * 1e6,
        budget_240.as_secs_f64() / per_sample.as_secs_f64()
    );

    // Recognition and inference of the 2,000-sample stroke.
    let settings = RecognizerSettings::default();
    let recognise = median(200, || {
        black_box(recognize(black_box(&stroke), &settings));
    });
    let inference = median(200, || {
        black_box(infer(black_box(&stroke), &Context::default(), &settings));
    });
    println!(
        "a {}-point stroke ({} samples): recognise {:.3} ms, infer the operator {:.3} ms (best: {})",
        stroke.points.len(),
        samples.len(),
        recognise.as_secs_f64() * 1e3,
        inference.as_secs_f64() * 1e3,
        infer(&stroke, &Context::default(), &settings)
            .best()
            .map_or("none", Operator::name)
    );
    println!(
        "filter_us_per_sample: {:.2}",
        per_sample.as_secs_f64() * 1e6
    );
    println!(
        "filter_allocations_per_sample: {:.4}",
        allocations_in_moves as f64 / moves as f64
    );
    println!("recognize_ms: {:.3}", recognise.as_secs_f64() * 1e3);
    println!("infer_ms: {:.3}", inference.as_secs_f64() * 1e3);
}
