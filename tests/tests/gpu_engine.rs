//! The GPU engine against the CPU reference: every column within 1e-4 of the box height, on
//! the example scenes and on random scenes and edits; and only dirty tiles are dispatched.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use geosketch_core::file::load_scene;
use geosketch_core::gpu::GpuEngine;
use geosketch_core::{Model, Scene};
use geosketch_tests::{apply_edit, arb_edit, arb_scene, columns_match, example_scenes, gpu};
use proptest::prelude::*;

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
        let unsupported = scene
            .events
            .iter()
            .any(|e| matches!(e.kind, geosketch_core::EventKind::Fault(_)))
            || scene.compaction.is_some();
        if unsupported {
            // Faults and compaction are evaluated on the CPU; the GPU engine says so.
            match GpuEngine::new(&g.device, &g.queue, scene.clone()) {
                Err(geosketch_core::Error::Gpu(reason)) => {
                    assert!(reason.contains("does not evaluate"))
                }
                other => panic!("{}: {other:?}", path.display()),
            }
            continue;
        }
        let engine = GpuEngine::new(&g.device, &g.queue, scene.clone()).unwrap();
        assert_eq!(
            engine.last_update().evaluated_tiles,
            scene.grid.tile_count()
        );
        parity(&engine, &scene).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Random scenes and edit sequences: after every edit the engine dispatched exactly the
    /// tiles the CPU model re-evaluated (unless it had to lay its buffers out anew), and its
    /// columns match a CPU evaluation from scratch.
    #[test]
    fn random_scenes_and_edits_match_the_cpu(scene in arb_scene(), edits in prop::collection::vec(arb_edit(), 1..4)) {
        let g = gpu();
        let mut engine = GpuEngine::new(&g.device, &g.queue, scene.clone()).unwrap();
        let mut model = Model::new(scene.clone()).unwrap();
        prop_assert!(parity(&engine, &scene).is_ok(), "{}", parity(&engine, &scene).unwrap_err());
        let mut current = scene;
        for edit in &edits {
            apply_edit(&mut current, edit);
            let cpu = model.update(current.clone()).unwrap();
            let dispatched = engine.update(current.clone()).unwrap();
            if !engine.buffers_replaced() {
                prop_assert_eq!(dispatched.evaluated_tiles, cpu.evaluated_tiles, "after {:?}", edit);
            }
            let check = parity(&engine, &current);
            prop_assert!(check.is_ok(), "after {:?}: {}", edit, check.unwrap_err());
        }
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
