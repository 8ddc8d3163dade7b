//! Property tests of the input pipeline: nothing panics on any input, and the invariants of
//! filtering and recognition hold.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use geosketch_core::geometry::segment_distance;
use geosketch_input::*;
use proptest::prelude::*;
// In a browser (web/test), the same tests run under wasm-bindgen-test in headless Chromium.
#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;
#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

fn arb_sample() -> impl Strategy<Value = Sample> {
    (
        (-1e4f64..1e4, -1e4f64..1e4),
        prop::option::of(prop_oneof![-1.0f32..2.0, Just(f32::NAN)]),
        0.0f64..1e5,
        0u64..4,
        prop_oneof![
            Just(PointerKind::Pen),
            Just(PointerKind::Touch),
            Just(PointerKind::Mouse),
            Just(PointerKind::Eraser)
        ],
        prop_oneof![
            Just(Phase::Hover),
            Just(Phase::Down),
            Just(Phase::Move),
            Just(Phase::Up),
            Just(Phase::Cancel)
        ],
    )
        .prop_map(|((x, y), pressure, t_ms, pointer, kind, phase)| Sample {
            pos: [x, y],
            hit: None,
            pressure,
            tilt: None,
            t_ms,
            pointer,
            kind,
            phase,
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, ..ProptestConfig::default() })]

    /// Any sequence of samples, in any order of phases and kinds: the router, the recogniser
    /// and the inference never panic, and every finished stroke has finite points and
    /// pressures in 0..=1.
    #[test]
    fn the_pipeline_takes_anything(mut samples in prop::collection::vec(arb_sample(), 0..200)) {
        samples.sort_by(|a, b| a.t_ms.total_cmp(&b.t_ms));
        let view = MapSurface { viewport_pt: [1000.0, 800.0], box_m: [1000.0, 1000.0] };
        let mut router = Router::new(RouterSettings::default(), StrokeSettings::default());
        let mut events = Vec::new();
        for s in &samples {
            router.handle(s, Some(&view), &mut events);
        }
        for e in &events {
            if let RouterEvent::StrokeFinished(stroke) = e {
                for p in &stroke.points {
                    prop_assert!(p.pos[0].is_finite() && p.pos[1].is_finite());
                    if let Some(q) = p.pressure {
                        prop_assert!((0.0..=1.0).contains(&q));
                    }
                }
                let inference = infer(stroke, &Context::default(), &RecognizerSettings::default());
                prop_assert!(inference.candidates.windows(2).all(|w| w[0].confidence >= w[1].confidence));
                prop_assert!(inference.recognition.ranked.iter().all(|(_, s)| (0.0..=1.0).contains(s)));
            }
        }
    }

    /// Garbage never panics the recording reader.
    #[test]
    fn recordings_reject_garbage(text in "\\PC{0,400}") {
        let _ = Recording::parse(&text);
    }

    /// Damaged recordings are refused or read; never a panic.
    #[test]
    fn damaged_recordings_are_handled(at in any::<prop::sample::Index>(), byte in any::<u8>()) {
        let good = "{\"geosketch_recording\": 1, \"viewport\": [100, 100], \"view\": \"map\"}\n{\"t_ms\": 0.0, \"id\": 1, \"kind\": \"pen\", \"phase\": \"down\", \"x\": 1.0, \"y\": 2.0, \"pressure\": 0.5}\n";
        let mut bytes = good.as_bytes().to_vec();
        let k = at.index(bytes.len());
        bytes[k] = byte;
        if let Ok(text) = String::from_utf8(bytes) {
            let _ = Recording::parse(&text);
        }
    }

    /// Written recordings read back the same.
    #[test]
    fn recordings_round_trip(mut samples in prop::collection::vec(arb_sample(), 0..50)) {
        samples.sort_by(|a, b| a.t_ms.total_cmp(&b.t_ms));
        for s in &mut samples {
            s.pressure = s.pressure.filter(|p| p.is_finite());
        }
        let r = Recording {
            header: Header { geosketch_recording: 1, viewport: [800.0, 600.0], view: "map".into(), section: None, exaggeration: None, tool: None, mode: None, label: None },
            samples,
        };
        prop_assert_eq!(Recording::parse(&r.to_jsonl()).unwrap(), r);
    }

    /// RDP keeps every dropped point within epsilon of the simplified line.
    #[test]
    fn simplification_stays_within_epsilon(points in prop::collection::vec((-500.0f64..500.0, -500.0f64..500.0), 2..80), eps in 0.1f64..20.0) {
        let pts: Vec<[f64; 2]> = points.iter().map(|&(x, y)| [x, y]).collect();
        let kept = simplify(&pts, eps);
        prop_assert_eq!(kept[0], 0);
        prop_assert_eq!(*kept.last().unwrap(), pts.len() - 1);
        for w in kept.windows(2) {
            for k in w[0]..w[1] {
                prop_assert!(segment_distance(pts[k], pts[w[0]], pts[w[1]]) <= eps + 1e-9);
            }
        }
    }
}
