//! The GPU engine against the CPU reference: every column within 1e-4 of the box height, on
//! the example scenes and on random scenes and edits (with faults, horizons and folds drawn on
//! sections, and compaction too); and
//! only dirty tiles are dispatched.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use geosketch_core::file::load_scene;
use geosketch_core::gpu::GpuEngine;
use geosketch_core::{Model, Scene};
use geosketch_tests::{
    Edit, apply_edit, arb_edit, arb_edit_with_sections, arb_scene, arb_scene_with_sections,
    columns_match, example_scenes, gpu,
};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// Compares every column of the engine with the CPU model of the same scene.
fn parity(engine: &GpuEngine, scene: &Scene) -> Result<(), String> {
    let model = Model::new(scene.clone()).unwrap();
    let columns = engine.read_columns().map_err(|e| e.to_string())?;
    let tol = 1e-4 * scene.grid.size_m[2] as f32;
    let [nx, _] = scene.grid.columns;
    for (k, gpu_column) in columns.iter().enumerate() {
        let (i, j) = (k as u32 % nx, k as u32 / nx);
        columns_match(model.column(i, j), gpu_column, tol)
            .map_err(|e| format!("column ({i}, {j}): {e}"))?;
    }
    Ok(())
}

#[test]
fn example_scenes_match_the_cpu() {
    let g = gpu();
    for path in example_scenes() {
        let scene = load_scene(&path).unwrap();
        let engine = GpuEngine::new(&g.device, &g.queue, scene.clone()).unwrap();
        assert_eq!(
            engine.last_update().evaluated_tiles,
            scene.grid.tile_count()
        );
        parity(&engine, &scene).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
}

/// Runs `edits` on the engine and on the CPU model. After every edit the engine's columns
/// match a CPU evaluation from scratch, and, unless it laid its buffers out anew, it
/// dispatched the tiles the model re-evaluated: exactly those, or with `exact` false at least
/// those (after a slip change the GPU's and the CPU's highest tops may round differently).
fn edits_match(scene: Scene, edits: &[Edit], exact: bool) -> Result<(), TestCaseError> {
    let g = gpu();
    let mut engine = GpuEngine::new(&g.device, &g.queue, scene.clone()).unwrap();
    let mut model = Model::new(scene.clone()).unwrap();
    let check = parity(&engine, &scene);
    prop_assert!(check.is_ok(), "{}", check.unwrap_err());
    let mut current = scene;
    for edit in edits {
        apply_edit(&mut current, edit);
        let cpu = model.update(current.clone()).unwrap();
        let dispatched = engine.update(current.clone()).unwrap();
        if !engine.buffers_replaced() {
            if exact {
                prop_assert_eq!(
                    dispatched.evaluated_tiles,
                    cpu.evaluated_tiles,
                    "after {:?}",
                    edit
                );
            }
            let missed = model
                .last_dirty()
                .iter()
                .filter(|t| !engine.last_dirty().contains(*t))
                .count();
            prop_assert_eq!(missed, 0, "after {:?}", edit);
        }
        let check = parity(&engine, &current);
        prop_assert!(check.is_ok(), "after {:?}: {}", edit, check.unwrap_err());
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Random scenes and edit sequences.
    #[test]
    fn random_scenes_and_edits_match_the_cpu(scene in arb_scene(), edits in prop::collection::vec(arb_edit(), 1..4)) {
        edits_match(scene, &edits, true)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Random scenes with faults, horizons and folds drawn on sections, and compaction, and
    /// edits that add, replace and slide faults and add horizons and folds.
    #[test]
    fn random_faulted_scenes_and_edits_match_the_cpu(
        scene in arb_scene_with_sections(),
        edits in prop::collection::vec(arb_edit_with_sections(), 1..4),
    ) {
        edits_match(scene, &edits, false)?;
    }
}

/// An edit far from most tiles dispatches only the tiles it dirties.
#[test]
fn an_edit_dispatches_only_dirty_tiles() {
    let g = gpu();
    let path = geosketch_tests::repo_root().join("assets/scenes/lakes.json");
    let mut scene = load_scene(&path).unwrap();
    let mut engine = GpuEngine::new(&g.device, &g.queue, scene.clone()).unwrap();
    let mut model = Model::new(scene.clone()).unwrap();
    assert_eq!(engine.last_update().evaluated_tiles, 256);
    // Deepen the filled lake.
    if let geosketch_core::EventKind::Area(a) = &mut scene.events[4].kind {
        a.params.height_m *= 1.5;
    }
    let cpu = model.update(scene.clone()).unwrap();
    let gpu_stats = engine.update(scene.clone()).unwrap();
    assert!(!engine.buffers_replaced());
    assert_eq!(gpu_stats.evaluated_tiles, cpu.evaluated_tiles);
    assert!(gpu_stats.evaluated_tiles < 256 / 4, "{gpu_stats:?}");
    parity(&engine, &scene).unwrap();
}

/// Irreversible compaction on the GPU remembers the deepest burial through an erosion, as the
/// CPU does: 100 m of shale under 1000 m of sand, most of the sand then eroded.
#[test]
fn burial_survives_erosion_on_the_gpu() {
    use geosketch_core::Grid;
    use geosketch_core::compaction::CompactionMode;
    let g = gpu();
    let shale_top = |mode| {
        let grid = Grid {
            columns: [40, 40],
            size_m: [1000.0, 1000.0, 2000.0],
        };
        let scene = geosketch_tests::buried_then_eroded(grid, true, mode);
        let engine = GpuEngine::new(&g.device, &g.queue, scene.clone()).unwrap();
        parity(&engine, &scene).unwrap();
        engine.read_columns().unwrap()[20 * 40 + 20][0].top
    };
    let kept = shale_top(CompactionMode::Irreversible);
    let rebounded = shale_top(CompactionMode::Elastic);
    assert!(
        rebounded > kept + 5.0,
        "irreversible {kept}, elastic {rebounded}"
    );
}

/// Horizons with each rule and a fold, under water and with irreversible compaction: the GPU
/// matches the CPU, and the fold moved the layers.
#[test]
fn sections_match_the_cpu() {
    let g = gpu();
    let scene = |fold_m: f64| {
        geosketch_core::json::scene_from_json(&format!(
            r##"{{"geosketch": 1, "grid": {{"columns": [40, 36], "size": [1000.0, 900.0, 300.0]}},
            "compaction": {{"strength": 1.0, "mode": "irreversible"}},
            "materials": [{{"name": "sand", "color": "#e6c35c", "lithology": "sandstone"}},
                          {{"name": "shale", "color": "#6b7a80", "lithology": "shale"}}],
            "events": [{{"kind": "layer", "thickness": 50.0, "material": "sand"}},
                       {{"kind": "sea", "level": 120.0}},
                       {{"kind": "horizon", "sections": [{{"from": [0, 450], "to": [1000, 450],
                        "curve": [[0, 60], [500, 110], [1000, 80]]}}], "rule": "deposit", "material": "shale"}},
                       {{"kind": "fold", "sections": [{{"from": [0, 450], "to": [1000, 450],
                        "curve": [[0, -30], [500, {fold_m}], [1000, -30]]}}]}},
                       {{"kind": "horizon", "sections": [{{"from": [100, 0], "to": [100, 900],
                        "curve": [[0, 90], [900, 140]]}}, {{"from": [900, 0], "to": [900, 900],
                        "curve": [[0, 120], [900, 70]]}}], "rule": "erode"}},
                       {{"kind": "horizon", "sections": [{{"from": [0, 0], "to": [1000, 900],
                        "curve": [[0, 100], [1345, 130]]}}], "rule": "both", "material": "sand"}}]}}"##
        ))
        .unwrap()
    };
    let mut tops = Vec::new();
    for fold_m in [0.0, 40.0] {
        let scene = scene(fold_m);
        let engine = GpuEngine::new(&g.device, &g.queue, scene.clone()).unwrap();
        parity(&engine, &scene).unwrap();
        let columns = engine.read_columns().unwrap();
        tops.push(columns[18 * 40 + 20][0].top);
    }
    assert!(
        tops[1] > tops[0] + 30.0,
        "the fold lifts the sand: {tops:?}"
    );
}
