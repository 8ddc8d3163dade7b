//! Property tests of the events drawn on sections (`docs/design.md`, "Surfaces from
//! sections"): what each horizon rule and a fold do to every column of a random scene.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use geosketch_core::event::{EventKind, Fold, HorizonRule};
use geosketch_core::section::{SectionCurve, SectionSurface};
use geosketch_core::{Interval, MaterialId, Model, Scene};
use geosketch_tests::{EventSpec, arb_fold, arb_horizon, arb_scene};
use proptest::prelude::*;

/// Tops are stored in `f32` and relative values under 0.1 mm do nothing.
const TOLERANCE_M: f64 = 5e-4;

fn sediment_top(column: &[Interval]) -> f64 {
    column
        .iter()
        .rev()
        .find(|i| !i.is_water())
        .map_or(0.0, |i| f64::from(i.top))
}

fn top(column: &[Interval]) -> f64 {
    column.last().map_or(0.0, |i| f64::from(i.top))
}

/// A random scene and, after it, a random horizon with the given rule.
fn with_horizon(rule: HorizonRule) -> impl Strategy<Value = (Scene, Scene, Vec<SectionCurve>)> {
    (arb_scene(), arb_horizon()).prop_filter_map(
        "a horizon that makes a surface",
        move |(scene, spec)| {
            let EventSpec::Horizon(sections, _, m) = spec else {
                return None;
            };
            let Some(EventKind::Horizon(mut h)) =
                EventSpec::Horizon(sections, 0, m).build(&scene.grid)
            else {
                return None;
            };
            h.rule = rule;
            h.material = (rule != HorizonRule::Erode).then_some(MaterialId(0));
            let sections = h.sections.clone();
            let mut after = scene.clone();
            after.push(None, EventKind::Horizon(h));
            Some((scene, after, sections))
        },
    )
}

/// Every column of both scenes' models with the surface's height there.
fn columns(
    before: &Scene,
    after: &Scene,
    sections: &[SectionCurve],
) -> Vec<(Vec<Interval>, Vec<Interval>, f64)> {
    let surface = SectionSurface::new(sections).unwrap();
    let (a, b) = (
        Model::new(before.clone()).unwrap(),
        Model::new(after.clone()).unwrap(),
    );
    let [nx, ny] = before.grid.columns;
    (0..ny)
        .flat_map(|j| (0..nx).map(move |i| (i, j)))
        .map(|(i, j)| {
            let h = surface.height_at(before.grid.column_center(i, j));
            (a.column(i, j).to_vec(), b.column(i, j).to_vec(), h)
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// A deposit never erodes and never raises the sediment above the surface: it fills up
    /// to it where the column is lower (onlap where it is higher).
    #[test]
    fn a_deposit_fills_up_to_its_surface_and_never_erodes((before, after, sections) in with_horizon(HorizonRule::Deposit)) {
        for (b, a, h) in columns(&before, &after, &sections) {
            let (sb, sa) = (sediment_top(&b), sediment_top(&a));
            prop_assert!(top(&a) >= top(&b) - TOLERANCE_M, "eroded: {b:?} -> {a:?}");
            if sb < h {
                prop_assert!((sa - h).abs() <= TOLERANCE_M, "filled to {sa}, not {h}");
            } else {
                prop_assert_eq!(&a, &b, "a higher column is left alone");
            }
        }
    }

    /// An erosion surface never deposits and leaves nothing above it.
    #[test]
    fn an_erosion_surface_leaves_nothing_above_it((before, after, sections) in with_horizon(HorizonRule::Erode)) {
        for (b, a, h) in columns(&before, &after, &sections) {
            prop_assert!(top(&a) <= top(&b) + TOLERANCE_M, "deposited: {b:?} -> {a:?}");
            prop_assert!(top(&a) <= h.max(0.0) + TOLERANCE_M, "{} above {h}", top(&a));
            prop_assert!(a.len() <= b.len());
        }
    }

    /// `both` leaves every column's sediment top at the surface (at the floor where the
    /// surface is below it).
    #[test]
    fn both_puts_the_sediment_top_on_the_surface((before, after, sections) in with_horizon(HorizonRule::Both)) {
        for (_, a, h) in columns(&before, &after, &sections) {
            prop_assert!((sediment_top(&a) - h.max(0.0)).abs() <= TOLERANCE_M, "{} vs {h}", sediment_top(&a));
        }
    }
}

/// A random scene and a random fold of it.
fn with_fold() -> impl Strategy<Value = (Scene, Fold)> {
    (arb_scene(), arb_fold()).prop_filter_map("a fold that makes a surface", |(scene, spec)| {
        match spec.build(&scene.grid) {
            Some(EventKind::Fold(f)) => Some((scene, f)),
            _ => None,
        }
    })
}

fn folded(scene: &Scene, fold: &Fold) -> Scene {
    let mut s = scene.clone();
    s.push(None, EventKind::Fold(fold.clone()));
    s
}

/// The fold with every displacement times `k`.
fn scaled(fold: &Fold, k: f64) -> Fold {
    let mut f = fold.clone();
    for c in &mut f.sections {
        for p in &mut c.curve {
            p[1] *= k;
        }
    }
    f
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// A fold moves every interval by its displacement there: thicknesses and order are kept
    /// (the lowest layer goes on below the floor), and what moves below the floor is gone.
    #[test]
    fn a_fold_moves_every_interval_by_its_displacement((scene, fold) in with_fold()) {
        let surface = SectionSurface::new(&fold.sections).unwrap();
        let a = Model::new(scene.clone()).unwrap();
        let b = Model::new(folded(&scene, &fold)).unwrap();
        let [nx, ny] = scene.grid.columns;
        for j in 0..ny {
            for i in 0..nx {
                let dz = surface.height_at(scene.grid.column_center(i, j));
                let want: Vec<(f64, geosketch_core::LayerId)> = a
                    .column(i, j)
                    .iter()
                    .map(|iv| (f64::from(iv.top) + dz, iv.layer()))
                    .filter(|(top, _)| *top > TOLERANCE_M)
                    .collect();
                // What lies within the tolerance of the floor may round either way.
                let got: Vec<&Interval> = b
                    .column(i, j)
                    .iter()
                    .filter(|iv| f64::from(iv.top) > TOLERANCE_M)
                    .collect();
                prop_assert_eq!(got.len(), want.len(), "column ({}, {}) moved by {}", i, j, dz);
                for (g, (top, layer)) in got.iter().zip(&want) {
                    prop_assert_eq!(g.layer(), *layer);
                    prop_assert!((f64::from(g.top) - top).abs() <= TOLERANCE_M);
                }
            }
        }
    }

    /// A fold of no displacement changes nothing; folding and then unfolding restores every
    /// column that stayed inside the box.
    #[test]
    fn unfolding_restores_what_stayed_in_the_box((scene, fold) in with_fold()) {
        let base = Model::new(scene.clone()).unwrap();
        let still = Model::new(folded(&scene, &scaled(&fold, 0.0))).unwrap();
        let both = Model::new(folded(&folded(&scene, &fold), &scaled(&fold, -1.0))).unwrap();
        let surface = SectionSurface::new(&fold.sections).unwrap();
        let [nx, ny] = scene.grid.columns;
        for j in 0..ny {
            for i in 0..nx {
                prop_assert_eq!(still.column(i, j), base.column(i, j));
                let dz = surface.height_at(scene.grid.column_center(i, j));
                let inside = base
                    .column(i, j)
                    .first()
                    .is_none_or(|iv| f64::from(iv.top) + dz > TOLERANCE_M);
                if inside {
                    let (x, y) = (base.column(i, j), both.column(i, j));
                    prop_assert_eq!(x.len(), y.len());
                    for (p, q) in x.iter().zip(y) {
                        prop_assert_eq!(p.layer(), q.layer());
                        prop_assert!(f64::from((p.top - q.top).abs()) <= TOLERANCE_M);
                    }
                }
            }
        }
    }
}
