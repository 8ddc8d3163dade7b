//! The example scenes: each loads, evaluates, survives both file formats, and shows what its
//! figure in the thesis shows.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use geosketch_core::file::load_scene;
use geosketch_core::gsk::{scene_from_gsk, scene_to_gsk};
use geosketch_core::json::{scene_from_json_with_files, scene_to_json};
use geosketch_core::scene::LayerRole;
use geosketch_core::{Interval, Model, Scene};
use geosketch_tests::{example_scenes, files_beside, repo_root};

fn load(name: &str) -> Model {
    let path = repo_root()
        .join("assets/scenes")
        .join(format!("{name}.json"));
    Model::new(load_scene(&path).unwrap()).unwrap()
}

fn column(model: &Model, x: f64, y: f64) -> &[Interval] {
    model.column_at(x, y).unwrap()
}

fn material_of(model: &Model, iv: &Interval) -> String {
    let scene = model.scene();
    let layer = scene
        .layers()
        .into_iter()
        .find(|l| l.id == iv.layer())
        .unwrap();
    scene.material(layer.material).name.clone()
}

fn materials_up(model: &Model, x: f64, y: f64) -> Vec<String> {
    column(model, x, y)
        .iter()
        .map(|iv| material_of(model, iv))
        .collect()
}

/// Volume of each layer the scene makes, in the scene's layer order.
fn volumes(model: &Model) -> Vec<f64> {
    let v = model.layer_volumes_m3();
    model
        .scene()
        .layers()
        .iter()
        .map(|l| v.get(&l.id).copied().unwrap_or(0.0))
        .collect()
}

#[test]
fn every_example_loads_evaluates_and_round_trips() {
    let paths = example_scenes();
    assert!(paths.len() >= 5, "{paths:?}");
    for path in paths {
        let scene: Scene = load_scene(&path).unwrap();
        let model = Model::new(scene.clone()).unwrap();
        assert!(
            model.layer_volumes_m3().values().all(|&v| v > 0.0),
            "{}",
            path.display()
        );
        assert_eq!(
            scene_from_json_with_files(&scene_to_json(&scene), &mut files_beside(&scene)).unwrap(),
            scene
        );
        let back = scene_from_gsk(&scene_to_gsk(&scene).unwrap())
            .unwrap()
            .scene;
        if let Err(e) = geosketch_tests::stored_as(&scene, &back) {
            panic!("{}: {e}", path.display());
        }
    }
}

/// A real-looking landscape (a synthetic elevation model of a valley opening to the sea):
/// the ground is the model's, the river cuts its valley floor and fills the cut, and the delta
/// lies under the sea at the valley's mouth.
#[test]
fn valley_on_an_elevation_model() {
    let m = load("valley");
    let scene = m.scene();
    let geosketch_core::EventKind::Terrain(t) = &scene.events[0].kind else {
        panic!("the first event is the terrain");
    };
    let text = std::fs::read(repo_root().join("assets/scenes/valley.asc")).unwrap();
    let dem = geosketch_core::interchange::dem::read_dem("valley.asc", &text).unwrap();
    assert!(geosketch_core::interchange::dem::same_elevations(
        &dem.elevations,
        &t.elevations
    ));
    // On a hill, far from the river and the sea: the model's elevation less the datum.
    let (x, y) = (3900.0, 900.0);
    let top = f64::from(column(&m, x, y).last().unwrap().top);
    let (i, j) = m.grid().column_containing(x, y).unwrap();
    let centre = m.grid().column_center(i, j);
    assert!((top - t.height_at(centre)).abs() < 1e-3, "{top}");
    assert_eq!(materials_up(&m, x, y), ["bedrock"]);
    // The river's path in the upper valley: a channel cut and filled with sand.
    assert_eq!(
        materials_up(&m, 3208.8, 3300.0),
        ["bedrock", "channel sand"]
    );
    // The delta at the valley's mouth, under the sea.
    assert_eq!(materials_up(&m, 1050.0, 200.0), ["bedrock", "delta sand"]);
    let delta_top = f64::from(column(&m, 1050.0, 200.0).last().unwrap().top);
    assert!(delta_top < scene.sea_level_m().unwrap(), "{delta_top}");
}

#[test]
fn lakes_figure_b9() {
    let m = load("lakes");
    // Away from the lakes: the three constant layers in order.
    assert_eq!(
        materials_up(&m, 950.0, 950.0),
        ["limestone", "shale", "sandstone"]
    );
    // The filled lake: cut through the sandstone into the shale, water up to the old surface.
    let lake = column(&m, 720.0, 460.0);
    assert_eq!(
        materials_up(&m, 720.0, 460.0),
        ["limestone", "shale", "water"]
    );
    assert!((lake.last().unwrap().top - 180.0).abs() < 1e-3);
    // The empty basin: no water, and its floor cut through the sandstone to the limestone.
    let basin = column(&m, 290.0, 540.0);
    assert!(!basin.iter().any(Interval::is_water));
    assert!(basin.last().unwrap().top < 90.0, "{basin:?}");
}

#[test]
fn river_evolution_figure_b3() {
    let m = load("river-evolution");
    let layers = m.scene().layers();
    let fills: Vec<_> = layers
        .iter()
        .filter(|l| l.role == LayerRole::Fill)
        .collect();
    assert_eq!(fills.len(), 7, "a start, an end and five steps");
    // Every step left some channel sand behind, and the ramp runs from dark to light.
    let v = volumes(&m);
    assert!(v[3..].iter().all(|&v| v > 0.0), "{v:?}");
    let light = |c: geosketch_core::Rgb| c.0.iter().map(|&x| u32::from(x)).sum::<u32>();
    assert!(light(fills[0].color) < light(fills[6].color));
}

#[test]
fn mountains_figure_b10() {
    let m = load("mountains");
    let peak = column(&m, 420.0, 580.0).last().unwrap().top;
    assert!(peak > 300.0, "{peak}");
    assert_eq!(materials_up(&m, 420.0, 580.0).last().unwrap(), "granite");
    assert_eq!(column(&m, 990.0, 990.0).last().unwrap().top, 150.0);
}

#[test]
fn delta_figure_4_8() {
    let m = load("delta");
    let deltas: Vec<_> = m
        .scene()
        .layers()
        .into_iter()
        .filter(|l| m.scene().material(l.material).name == "delta sand")
        .collect();
    assert_eq!(
        deltas.len(),
        13,
        "four sketches and three steps between each pair"
    );
    // Near the mouth the delta plain stands above the sea; its front lies below it.
    let (i, j) = m.grid().column_containing(100.0, 500.0).unwrap();
    assert!(m.sea_over(i, j).is_none());
    let (i, j) = m.grid().column_containing(500.0, 500.0).unwrap();
    assert!(m.sea_over(i, j).is_some());
    // Coarse near the mouth, fine far out: the first step is darker than the last.
    let light = |c: geosketch_core::Rgb| c.0.iter().map(|&x| u32::from(x)).sum::<u32>();
    assert!(light(deltas[0].color) < light(deltas[12].color));
}

#[test]
fn composite_figure_b1() {
    let m = load("composite");
    let v = volumes(&m);
    assert!(v.len() >= 20, "{} layers", v.len());
    assert!(v.iter().all(|&v| v > 0.0));
    // Mountain, lake, river, delta and sea.
    assert_eq!(materials_up(&m, 800.0, 810.0).last().unwrap(), "granite");
    assert_eq!(materials_up(&m, 210.0, 780.0).last().unwrap(), "water");
    assert!(materials_up(&m, 520.0, 300.0).contains(&"delta sand".to_string()));
    let (i, j) = m.grid().column_containing(200.0, 150.0).unwrap();
    assert!(m.sea_over(i, j).is_some());
}
