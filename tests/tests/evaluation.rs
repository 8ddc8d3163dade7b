//! Property tests of evaluation: incremental == full, bit for bit; the tiled evaluation ==
//! the thesis-literal baseline; and the column semantics seen from a whole model.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use geosketch_core::column::with_bottoms;
use geosketch_core::{Interval, Model, Scene, baseline};
use geosketch_tests::{
    EventSpec, apply_edit, arb_edit_with_sections, arb_event_with_sections, arb_scene_with_sections,
};
use proptest::prelude::*;
// In a browser (web/test), the same tests run under wasm-bindgen-test in headless Chromium.
#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;
#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

fn bits(columns: &[Interval]) -> Vec<(u32, u32, u16, u16)> {
    columns.iter().map(Interval::bits).collect()
}

/// Every column of the tiled evaluation is, bit for bit, the literal evaluator's.
fn equals_baseline(scene: &geosketch_core::Scene) -> Result<(), TestCaseError> {
    let model = Model::new(scene.clone()).unwrap();
    let columns = baseline::evaluate(scene).unwrap();
    let [nx, _] = scene.grid.columns;
    for (k, col) in columns.iter().enumerate() {
        let (i, j) = (k as u32 % nx, k as u32 / nx);
        prop_assert_eq!(bits(model.column(i, j)), bits(col), "column ({}, {})", i, j);
    }
    Ok(())
}

/// The first column where two models differ, if any.
fn first_difference(a: &Model, b: &Model) -> Option<(u32, u32)> {
    let [nx, ny] = a.grid().columns;
    (0..ny)
        .flat_map(|j| (0..nx).map(move |i| (i, j)))
        .find(|&(i, j)| bits(a.column(i, j)) != bits(b.column(i, j)))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    /// After every edit of a random edit sequence, the incrementally updated model holds
    /// exactly the columns of a model evaluated from scratch.
    #[test]
    fn incremental_equals_full(scene in arb_scene_with_sections(), edits in prop::collection::vec(arb_edit_with_sections(), 1..6)) {
        let mut model = Model::new(scene.clone()).unwrap();
        let mut current = scene;
        for edit in &edits {
            apply_edit(&mut current, edit);
            model.update(current.clone()).unwrap();
            let full = Model::new(current.clone()).unwrap();
            let diff = first_difference(&model, &full);
            prop_assert!(diff.is_none(), "after {:?} column {:?} differs:\n{:?}\n{:?}",
                edit, diff, diff.map(|(i, j)| model.column(i, j).to_vec()),
                diff.map(|(i, j)| full.column(i, j).to_vec()));
        }
    }
}

/// What a live preview does to the scene's last event.
#[derive(Clone, Debug)]
enum Redraw {
    /// A new last event.
    Append(EventSpec),
    /// The last event drawn again (the same uid).
    Replace(EventSpec),
    /// The last event taken away.
    Remove,
    /// Any other edit.
    Other(geosketch_tests::Edit),
}

fn arb_redraw() -> impl Strategy<Value = Redraw> {
    prop_oneof![
        2 => arb_event_with_sections().prop_map(Redraw::Append),
        4 => arb_event_with_sections().prop_map(Redraw::Replace),
        1 => Just(Redraw::Remove),
        1 => arb_edit_with_sections().prop_map(Redraw::Other),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// A model that keeps the columns before the last event (a live preview's) holds exactly
    /// the columns of a full evaluation after the last event is appended, redrawn, taken
    /// away, and after any other edit.
    #[test]
    fn keeping_the_tail_equals_full(scene in arb_scene_with_sections(), redraws in prop::collection::vec(arb_redraw(), 1..8)) {
        let mut model = Model::new(scene.clone()).unwrap();
        model.keep_tail(true);
        let mut current = scene;
        for redraw in &redraws {
            let grid = current.grid;
            match redraw {
                Redraw::Append(spec) => {
                    if let Some(kind) = spec.build(&grid) {
                        current.push(None, kind);
                    }
                }
                Redraw::Replace(spec) => {
                    if let (Some(kind), Some(last)) = (spec.build(&grid), current.events.last_mut()) {
                        last.kind = kind;
                    }
                }
                Redraw::Remove => {
                    current.events.pop();
                }
                Redraw::Other(edit) => apply_edit(&mut current, edit),
            }
            if model.update(current.clone()).is_err() {
                continue;
            }
            let full = Model::new(current.clone()).unwrap();
            let diff = first_difference(&model, &full);
            prop_assert!(diff.is_none(), "after {:?} column {:?} differs:\n{:?}\n{:?}",
                redraw, diff, diff.map(|(i, j)| model.column(i, j).to_vec()),
                diff.map(|(i, j)| full.column(i, j).to_vec()));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// The tiled, culled, parallel evaluation gives exactly what the literal method gives.
    #[test]
    fn tiled_evaluation_equals_baseline(scene in arb_scene_with_sections()) {
        equals_baseline(&scene)?;
    }

    /// With compaction on, the tiled evaluation, which lets a column take the compacted
    /// slabs of the column before it where the two are alike from the top, gives exactly what
    /// solving every slab of every column gives.
    #[test]
    fn compacted_evaluation_equals_baseline(
        scene in arb_scene_with_sections(),
        strength in 0.2f64..3.0,
        elastic in any::<bool>(),
    ) {
        use geosketch_core::compaction::{Compaction, CompactionMode};
        let mode = if elastic { CompactionMode::Elastic } else { CompactionMode::Irreversible };
        let mut scene = scene;
        scene.compaction = Some(Compaction { strength, mode });
        equals_baseline(&scene)?;
    }

    /// Every column is a valid stack: positive thicknesses, inside the box floor, and a
    /// volume that adds up.
    #[test]
    fn columns_are_valid_stacks(scene in arb_scene_with_sections()) {
        let model = Model::new(scene.clone()).unwrap();
        let [nx, ny] = scene.grid.columns;
        let mut total = 0.0f64;
        for j in 0..ny {
            for i in 0..nx {
                for (bottom, iv) in with_bottoms(model.column(i, j)) {
                    prop_assert!(iv.top > bottom && bottom >= 0.0 && iv.top.is_finite());
                    total += f64::from(iv.top - bottom);
                }
            }
        }
        let volumes: f64 = model.layer_volumes_m3().values().sum();
        let expected = total * scene.grid.cell_area_m2();
        prop_assert!((volumes - expected).abs() <= 1e-9 * expected.max(1.0));
    }

    /// The model at event t is the model of the scene's first t events; the last t is the
    /// model itself.
    #[test]
    fn state_at_event_is_the_prefix(scene in arb_scene_with_sections(), t in 0usize..10) {
        let model = Model::new(scene.clone()).unwrap();
        let t = t.min(scene.events.len());
        let at = model.at_event(t).unwrap();
        let prefix = Model::new(Scene { events: scene.events[..t].to_vec(), ..scene.clone() }).unwrap();
        prop_assert!(first_difference(&at, &prefix).is_none());
        let all = model.at_event(scene.events.len()).unwrap();
        prop_assert!(first_difference(&all, &model).is_none());
    }
}

/// Burials are first only bounded, from the thicknesses as sketched, and recorded where the
/// bound does not settle them. With the erosion last, the record decides how thick the
/// shale is (it differs from compacting for the burial now), and the tiles are evaluated
/// again recording it; with sand laid again above what was eroded, the shale lies deeper
/// than its bound and compacts for its burial now. Both are the literal evaluation's.
#[test]
fn bounded_or_recorded_burials_give_the_literal_evaluation() {
    use geosketch_core::compaction::CompactionMode;
    use geosketch_core::event::{EventKind, Layer};
    use geosketch_core::{Grid, MaterialId};
    let grid = Grid {
        columns: [32, 32],
        size_m: [1000.0, 1000.0, 2000.0],
    };
    let scene = |mode, again: bool| {
        let mut scene = geosketch_tests::buried_then_eroded(grid, true, mode);
        if again {
            scene.push(
                None,
                EventKind::Layer(Layer {
                    thickness_m: 1500.0,
                    material: MaterialId(0),
                }),
            );
        }
        scene
    };
    let column = |scene: Scene| bits(Model::new(scene).unwrap().column(5, 7));
    for again in [false, true] {
        let irreversible = scene(CompactionMode::Irreversible, again);
        equals_baseline(&irreversible).unwrap();
        let elastic = column(scene(CompactionMode::Elastic, again));
        assert_eq!(column(irreversible) == elastic, again, "again: {again}");
    }
}

/// Burials are recorded only in the blocks where their bounds do not settle the result: an
/// erosion over part of the one tile, after a fault that cuts it, needs the records where it
/// eroded (there the irreversible mode differs from the elastic one) and not elsewhere (there
/// the two agree); both parts, and the block that holds the erosion's edge, are the literal
/// evaluation's.
#[test]
fn burials_are_recorded_only_where_needed() {
    use geosketch_core::Grid;
    use geosketch_core::compaction::CompactionMode;
    use geosketch_core::event::{EventKind, Fault};
    use geosketch_core::stroke::Stroke;
    let grid = Grid {
        columns: [32, 32],
        size_m: [1000.0, 1000.0, 2000.0],
    };
    let scene = |mode| {
        let mut scene = geosketch_tests::buried_then_eroded(grid, false, mode);
        let k = 60f64.to_radians().tan();
        scene.push(
            None,
            EventKind::Fault(Fault {
                trace: Stroke::from_xy(&[[250.0, -100.0], [200.0, 1100.0]]),
                profile: vec![[-2000.0, 900.0 + 2000.0 * k], [2000.0, 900.0 - 2000.0 * k]],
                slip_m: [-40.0, 15.0],
                taper: false,
            }),
        );
        // Erodes the columns west of x = 400 m: those of the first blocks of each row and
        // part of the blocks beside them.
        scene.push(None, geosketch_tests::basin_west_of(400.0, 5000.0));
        scene
    };
    let irreversible = scene(CompactionMode::Irreversible);
    equals_baseline(&irreversible).unwrap();
    let (a, b) = (
        Model::new(irreversible).unwrap(),
        Model::new(scene(CompactionMode::Elastic)).unwrap(),
    );
    for (i, eroded) in [(3, true), (10, true), (28, false)] {
        let same = bits(a.column(i, 20)) == bits(b.column(i, 20));
        assert_eq!(same, !eroded, "column ({i}, 20)");
    }
}

/// A local edit re-evaluates only the tiles near it.
#[test]
fn moving_a_local_river_touches_few_tiles() {
    use geosketch_core::event::{EventKind, River, RiverParams};
    use geosketch_core::stroke::Stroke;
    let grid = geosketch_core::Grid {
        columns: [256, 256],
        size_m: [1000.0, 1000.0, 100.0],
    };
    let mut scene = Scene::new(grid, geosketch_tests::materials());
    scene.push(
        None,
        EventKind::Layer(geosketch_core::event::Layer {
            thickness_m: 30.0,
            material: geosketch_core::MaterialId(0),
        }),
    );
    let river = |x: f64| {
        EventKind::River(River {
            paths: vec![Stroke::from_xy(&[
                [x, 400.0],
                [x + 150.0, 500.0],
                [x + 200.0, 450.0],
            ])],
            params: RiverParams {
                width_m: 40.0,
                depth_m: 5.0,
                fill: Some(geosketch_core::MaterialId(2)),
            },
        })
    };
    scene.push(None, river(100.0));
    let mut model = Model::new(scene.clone()).unwrap();
    assert_eq!(model.last_update().evaluated_tiles, 64);
    scene.events[1].kind = river(140.0);
    let stats = model.update(scene.clone()).unwrap();
    // Old and new influence: about 300 x 170 m, 8 x 8 columns of tiles are 125 m each.
    assert!(stats.evaluated_tiles <= 12, "{stats:?}");
    assert!(first_difference(&model, &Model::new(scene).unwrap()).is_none());
}

/// A fault that dips across the box cuts the columns its surface passes through and moves
/// its hanging wall, and leaves the foot wall's side beneath its surface as it was (those
/// tiles keep the stage's columns: `model.rs`'s tests count them). Full evaluation, slip
/// updates and the literal evaluator agree bit for bit.
#[test]
fn a_fault_cuts_what_its_surface_passes_through() {
    use geosketch_core::event::{EventKind, Fault, Layer};
    use geosketch_core::stroke::Stroke;
    let grid = geosketch_core::Grid {
        columns: [128, 128],
        size_m: [1000.0, 1000.0, 400.0],
    };
    let mut plain = Scene::new(grid, geosketch_tests::materials());
    for k in 0..6 {
        plain.push(
            None,
            EventKind::Layer(Layer {
                thickness_m: 20.0,
                material: geosketch_core::MaterialId([0, 1, 3][k % 3]),
            }),
        );
    }
    let faulted = |slip: f64| {
        let k = 60f64.to_radians().tan();
        let mut s = plain.clone();
        s.push(
            None,
            EventKind::Fault(Fault {
                trace: Stroke::from_xy(&[[0.0, 200.0], [1000.0, 220.0]]),
                profile: vec![[-2000.0, 60.0 + 2000.0 * k], [2000.0, 60.0 - 2000.0 * k]],
                slip_m: [0.0, slip],
                taper: false,
            }),
        );
        s
    };
    equals_baseline(&faulted(-30.0)).unwrap();
    let mut model = Model::new(faulted(-30.0)).unwrap();
    for slip in [-35.0, -20.0, -30.0] {
        model.update(faulted(slip)).unwrap();
        let full = Model::new(faulted(slip)).unwrap();
        assert!(first_difference(&model, &full).is_none(), "slip {slip}");
    }
}
