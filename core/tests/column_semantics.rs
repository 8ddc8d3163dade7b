//! Property tests of the column semantics (`docs/design.md`, "Column semantics", items 1-5) against a reference written
//! the other way round: a list of thicknesses instead of a list of tops.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use geosketch_core::EventUid;
use geosketch_core::column::{Column, ColumnLayer, LayerId, MIN_EFFECT_M};
use proptest::prelude::*;
// In a browser (web/test), the same tests run under wasm-bindgen-test in headless Chromium.
#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;
#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

/// The reference: `(thickness, layer)` from the bottom up.
#[derive(Default)]
struct Reference(Vec<(f64, ColumnLayer)>);

impl Reference {
    fn erode(&mut self, mut depth: f64) -> f64 {
        let mut removed = 0.0;
        while depth > 0.0 {
            let Some(last) = self.0.last_mut() else { break };
            if last.0 <= depth {
                depth -= last.0;
                removed += last.0;
                self.0.pop();
            } else {
                last.0 -= depth;
                removed += depth;
                depth = 0.0;
            }
        }
        removed
    }

    fn deposit(&mut self, thickness: f64, layer: ColumnLayer) {
        // Beneath the run of water at the top, unless the deposit is water itself.
        let mut k = self.0.len();
        while !layer.water && k > 0 && self.0[k - 1].1.water {
            k -= 1;
        }
        self.0.insert(k, (thickness, layer));
        // The water above shrinks from its bottom by the deposited thickness.
        let mut left = thickness;
        for slab in &mut self.0[k + 1..] {
            let take = slab.0.min(left);
            slab.0 -= take;
            left -= take;
        }
        self.0.retain(|s| s.0 > 0.0);
    }

    fn apply(&mut self, r: f64, layer: Option<ColumnLayer>) {
        // A value within 0.1 mm of zero does nothing (the feather edges of areas and rivers).
        if r.abs() < MIN_EFFECT_M {
            return;
        }
        if r > 0.0 {
            if let Some(l) = layer {
                self.deposit(r, l);
            }
        } else if r < 0.0 {
            let removed = self.erode(-r);
            if let (Some(l), true) = (layer, removed > 0.0) {
                self.deposit(removed, l);
            }
        }
    }

    fn tops(&self) -> Vec<(f64, LayerId)> {
        let mut z = 0.0;
        self.0
            .iter()
            .map(|(t, l)| {
                z += t;
                (z, l.id)
            })
            .collect()
    }
}

fn arb_step() -> impl Strategy<Value = (f64, Option<ColumnLayer>)> {
    (
        // Values near the threshold below which nothing happens are rare in the wide range,
        // so they get a range of their own.
        prop_oneof![
            4 => -50.0f64..50.0,
            1 => Just(0.0),
            1 => -3.0 * MIN_EFFECT_M..3.0 * MIN_EFFECT_M,
        ],
        prop::option::of((0u32..6, any::<bool>())),
    )
        .prop_map(|(r, layer)| {
            (
                r,
                layer.map(|(e, water)| ColumnLayer {
                    id: LayerId {
                        event: EventUid(e),
                        step: 0,
                    },
                    water,
                }),
            )
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn column_matches_the_reference(steps in prop::collection::vec(arb_step(), 0..40)) {
        let mut column = Column::new();
        let mut reference = Reference::default();
        for (r, layer) in &steps {
            let before = column.top();
            let removed = column.apply(*r, *layer);
            reference.apply(*r, *layer);
            // Erosion never takes more than asked for nor goes below the floor.
            if *r <= -MIN_EFFECT_M {
                prop_assert!((removed - (-r).min(before)).abs() < 1e-9);
            } else {
                prop_assert_eq!(removed, 0.0);
            }
            let got: Vec<(f64, LayerId)> = column.intervals().map(|(_, t, l)| (t, l.id)).collect();
            let want = reference.tops();
            prop_assert_eq!(got.len(), want.len(), "{:?} vs {:?}", got, want);
            for ((gt, gl), (wt, wl)) in got.iter().zip(&want) {
                prop_assert_eq!(gl, wl);
                prop_assert!((gt - wt).abs() < 1e-9, "{:?} vs {:?}", got, want);
            }
            // Every interval has positive thickness and sits on the floor or the one below.
            let mut bottom = 0.0;
            for (b, t, _) in column.intervals() {
                prop_assert_eq!(b, bottom);
                prop_assert!(t > b);
                bottom = t;
            }
        }
    }

    /// Deposits never change what lies below the surface they land on, and a fill has
    /// exactly the thickness its erosion removed.
    #[test]
    fn fills_take_what_was_removed(base in prop::collection::vec(1.0f64..20.0, 1..5), depth in 0.1f64..100.0) {
        let mut column = Column::new();
        for (k, t) in base.iter().enumerate() {
            column.apply(*t, Some(ColumnLayer { id: LayerId { event: EventUid(k as u32), step: 0 }, water: false }));
        }
        let total: f64 = base.iter().sum();
        let fill = ColumnLayer { id: LayerId { event: EventUid(99), step: 0 }, water: true };
        let removed = column.apply(-depth, Some(fill));
        prop_assert!((removed - depth.min(total)).abs() < 1e-9);
        let fill_thickness: f64 = column.intervals().filter(|i| i.2 == fill).map(|(b, t, _)| t - b).sum();
        prop_assert!((fill_thickness - removed).abs() < 1e-9);
        prop_assert!((column.top() - total).abs() < 1e-9);
    }
}
