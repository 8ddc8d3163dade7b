//! Image tests of the renderer on the software adapter: each checks something that could be
//! wrong, at pixels found by projecting known points of the model. A failing check writes the
//! image to `target/test-images/NAME-actual.png`. The example scenes are also rendered to
//! `target/gallery/` for people to look at.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use std::path::PathBuf;
use std::sync::OnceLock;

use geosketch::camera::{Camera, Preset, Projection};
use geosketch::engine::{Engine, EngineChoice};
use geosketch::render::{BACKGROUND, Drawing, Frame, RenderSettings, Renderer, Traversal, shaded};
use geosketch_core::file::load_scene;
use geosketch_core::json::scene_from_json;
use geosketch_core::{Rgb, Scene};
use geosketch_platform::Gpu;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn gpu() -> &'static (Gpu, Renderer) {
    static GPU: OnceLock<(Gpu, Renderer)> = OnceLock::new();
    GPU.get_or_init(|| {
        let gpu = Gpu::headless().unwrap_or_else(|e| panic!("GPU tests need an adapter: {e}"));
        let renderer = Renderer::new(&gpu.device, &gpu.queue).unwrap();
        (gpu, renderer)
    })
}

fn example(name: &str) -> Scene {
    load_scene(&root().join(format!("assets/scenes/{name}.json"))).unwrap()
}

fn render(scene: &Scene, settings: &RenderSettings) -> (Frame, Drawing) {
    let (gpu, renderer) = gpu();
    let engine = Engine::new(gpu, scene.clone(), EngineChoice::Auto).unwrap();
    let mut view = renderer
        .prepare(engine.scene(), engine.columns(), settings)
        .unwrap();
    renderer.frame_model(&mut view).unwrap();
    renderer.draw(&view, Traversal::MaxMip);
    (renderer.read(&view).unwrap(), view)
}

/// Saves the image for a person to look at when a check fails.
fn keep(frame: &Frame, name: &str) -> String {
    let dir = root().join("target/test-images");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}-actual.png"));
    frame.save_png(&path).unwrap();
    path.display().to_string()
}

fn pixel_at(frame: &Frame, view: &Drawing, world: [f64; 3]) -> [u8; 3] {
    let p = view
        .project(world)
        .unwrap_or_else(|| panic!("{world:?} is not in the image"));
    let px = frame.pixel(p[0] as u32, p[1] as u32);
    [px[0], px[1], px[2]]
}

fn distance(a: [u8; 3], b: [u8; 3]) -> f64 {
    a.iter()
        .zip(&b)
        .map(|(x, y)| (f64::from(*x) - f64::from(*y)).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn luminance(c: [u8; 3]) -> f64 {
    0.2126 * f64::from(c[0]) + 0.7152 * f64::from(c[1]) + 0.0722 * f64::from(c[2])
}

fn color(scene: &Scene, material: &str) -> Rgb {
    scene
        .material(scene.material_named(material).unwrap())
        .color
}

/// An orthographic camera looking level from the south at the middle of the box.
fn level_from_south(scene: &Scene, height_m: f64) -> Camera {
    let [lx, ly, _] = scene.grid.size_m;
    Camera {
        azimuth_deg: 180.0,
        elevation_deg: 0.0,
        distance_m: 3.0 * (lx + ly),
        target: [lx / 2.0, ly / 2.0, height_m / 2.0],
        projection: Projection::Orthographic {
            height_m: height_m * 1.3,
        },
        exaggeration: 1.0,
    }
}

#[test]
fn a_cut_through_the_lakes_shows_the_layers_in_order() {
    let scene = example("lakes");
    let mut settings = RenderSettings::new(
        480,
        320,
        Camera::preset(Preset::Oblique, [1000.0, 1000.0, 180.0], 1.5),
    );
    settings.cut_x = Some(500.0);
    let (frame, view) = render(&scene, &settings);
    // On the cut face (facing east) at y = 300: limestone 0-80, shale 80-130, sandstone 130-180.
    let east = [1.0, 0.0, 0.0];
    let expected: Vec<(&str, f64)> =
        vec![("limestone", 40.0), ("shale", 105.0), ("sandstone", 155.0)];
    let palette: Vec<[u8; 3]> = expected
        .iter()
        .map(|(m, _)| shaded(color(&scene, m), east))
        .collect();
    for (k, (material, z)) in expected.iter().enumerate() {
        let got = pixel_at(&frame, &view, [500.0, 300.0, *z]);
        let nearest = (0..palette.len())
            .min_by(|&a, &b| distance(got, palette[a]).total_cmp(&distance(got, palette[b])))
            .unwrap();
        assert_eq!(
            nearest,
            k,
            "at z = {z} expected {material} {:?}, got {got:?} ({})",
            palette[k],
            keep(&frame, "lakes-cut")
        );
        assert!(
            distance(got, palette[k]) < 12.0,
            "{material}: {got:?} vs {:?} ({})",
            palette[k],
            keep(&frame, "lakes-cut")
        );
    }
}

/// The section view shows the layers face-on where a horizon's curve put them: along a
/// section parallel to the one the curve was drawn on and along a diagonal one (the surface is
/// extruded), exaggerated, with nothing drawn above the model.
#[test]
fn a_section_shows_the_layers_where_the_curves_put_them() {
    use geosketch::section::SectionView;
    let scene = scene_from_json(
        r##"{"geosketch": 1, "grid": {"columns": [64, 64], "size": [1000.0, 1000.0, 300.0]},
            "materials": [{"name": "limestone", "color": "#9db8c8"}, {"name": "shale", "color": "#6f7d62"}],
            "events": [{"kind": "layer", "thickness": 60.0, "material": "limestone"},
                       {"kind": "horizon", "sections": [{"from": [0, 500], "to": [1000, 500],
                        "curve": [[0, 100], [1000, 200]]}], "rule": "deposit", "material": "shale"}]}"##,
    )
    .unwrap();
    let views = [
        SectionView {
            exaggeration: 2.0,
            ..SectionView::across([0.0, 300.0], [1000.0, 300.0], scene.grid.size_m).unwrap()
        },
        SectionView::across([1000.0, 100.0], [100.0, 1000.0], scene.grid.size_m).unwrap(),
    ];
    for (k, section) in views.into_iter().enumerate() {
        let mut settings = RenderSettings::new(
            600,
            300,
            Camera::preset(Preset::Oblique, scene.grid.size_m, 2.0),
        );
        settings.section = Some(section);
        let (frame, view) = render(&scene, &settings);
        let n = section.viewer_side();
        let face = |m: &str| {
            geosketch::render::shaded_by(color(&scene, m), [n[0], n[1], 0.0], section.light())
        };
        let palette = [face("limestone"), face("shale"), BACKGROUND.0];
        let len = section.section.length_m();
        for f in [0.15, 0.5, 0.85] {
            let p = section.section.point(len * f);
            let top = 100.0 + 100.0 * p[0] / 1000.0;
            for (expected, z) in [(0, 30.0), (1, top - 15.0), (2, top + 15.0)] {
                let got = pixel_at(&frame, &view, [p[0], p[1], z]);
                let nearest = (0..3)
                    .min_by(|&a, &b| {
                        distance(got, palette[a]).total_cmp(&distance(got, palette[b]))
                    })
                    .unwrap();
                assert!(
                    nearest == expected && distance(got, palette[expected]) < 12.0,
                    "section {k}, x = {:.0}, z = {z}: {got:?}, expected {:?} ({})",
                    p[0],
                    palette[expected],
                    keep(&frame, &format!("section-{k}"))
                );
            }
        }
    }
}

#[test]
fn a_section_through_a_reverse_fault_shows_the_layers_the_model_has() {
    // Between column centres the renderer merges the four columns' layers in stacking order;
    // where a reverse fault repeats layers, the hanging wall's copy merges with the same copy
    // next door. The SVG export merges the same way on the CPU: half way between its samples
    // (column centres along a row), in the middle of every layer at least 6 m thick, the
    // section view shows that layer's colour.
    use geosketch::section::SectionView;
    let scene = example("fault-reverse");
    let model = geosketch_core::Model::new(scene.clone()).unwrap();
    let y = 128.5 * scene.grid.cell_size_m()[1];
    let section = SectionView {
        exaggeration: 2.0,
        ..SectionView::across([0.0, y], [1000.0, y], scene.grid.size_m).unwrap()
    };
    let mut settings = RenderSettings::new(
        900,
        500,
        Camera::preset(Preset::Oblique, scene.grid.size_m, 1.8),
    );
    settings.section = Some(section);
    let (frame, view) = render(&scene, &settings);
    let n = section.viewer_side();
    let face = |c: Rgb| geosketch::render::shaded_by(c, [n[0], n[1], 0.0], section.light());
    let drawn = geosketch_core::svg::section_layers(&model, &section.section);
    let colours: Vec<[u8; 3]> = scene.materials.iter().map(|m| face(m.color)).collect();
    let (mut checked, mut wrong) = (0, Vec::new());
    for path in &drawn.paths {
        let material = scene
            .layers()
            .iter()
            .find(|l| l.id == path.layer)
            .unwrap()
            .material;
        let expected = colours[material.0 as usize];
        for (k, w) in path.spans.windows(2).enumerate() {
            let i = path.first + k;
            let (b, t) = ((w[0][0] + w[1][0]) / 2.0, (w[0][1] + w[1][1]) / 2.0);
            if t - b < 6.0 || w.iter().any(|[b, t]| t - b < 6.0) {
                continue;
            }
            let s = (drawn.s[i] + drawn.s[i + 1]) / 2.0;
            let p = section.section.point(s);
            let got = pixel_at(&frame, &view, [p[0], p[1], (b + t) / 2.0]);
            let nearest = (0..colours.len())
                .min_by(|&a, &c| distance(got, colours[a]).total_cmp(&distance(got, colours[c])))
                .unwrap();
            checked += 1;
            if colours[nearest] != expected {
                wrong.push((s.round(), ((b + t) / 2.0).round()));
            }
        }
    }
    assert!(checked > 500, "{checked} points checked");
    assert!(
        wrong.is_empty(),
        "{} of {checked} points show another layer, at (s, z) {:?} ({})",
        wrong.len(),
        &wrong[..wrong.len().min(12)],
        keep(&frame, "section-reverse-fault")
    );
}

/// Rock patterns darken a share of a layer's face (limestone's bricks); none where the view
/// turns them off or the material has none.
#[test]
fn rock_patterns_ink_the_faces_unless_turned_off() {
    use geosketch::section::SectionView;
    let scene_with = |pattern: &str| {
        scene_from_json(&format!(
            r##"{{"geosketch": 1, "grid": {{"columns": [64, 64], "size": [1000.0, 1000.0, 300.0]}},
            "materials": [{{"name": "limestone", "color": "#9db8c8", "lithology": "limestone"{pattern}}}],
            "events": [{{"kind": "layer", "thickness": 200.0, "material": "limestone"}}]}}"##
        ))
        .unwrap()
    };
    let section =
        SectionView::across([0.0, 500.0], [1000.0, 500.0], [1000.0, 1000.0, 300.0]).unwrap();
    let inked = |scene: &Scene, patterns: bool| -> f64 {
        let mut settings = RenderSettings::new(
            600,
            180,
            Camera::preset(Preset::Oblique, scene.grid.size_m, 2.0),
        );
        settings.section = Some(section);
        settings.style.patterns = patterns;
        let (frame, view) = render(scene, &settings);
        let n = section.viewer_side();
        let plain = geosketch::render::shaded_by(
            color(scene, "limestone"),
            [n[0], n[1], 0.0],
            section.light(),
        );
        let mut dark = 0;
        let mut total = 0;
        // Samples spread unevenly over the face, so that they do not fall in step with the
        // pattern.
        for k in 0..120 {
            let p = section.section.point(50.0 + 7.31 * f64::from(k));
            for m in 0..12 {
                let z = 30.0 + 12.77 * f64::from(m) + 0.37 * f64::from(k % 7);
                let got = pixel_at(&frame, &view, [p[0], p[1], z]);
                total += 1;
                if distance(got, plain) > 25.0 {
                    dark += 1;
                }
            }
        }
        f64::from(dark) / f64::from(total)
    };
    let limestone = scene_with("");
    let on = inked(&limestone, true);
    assert!(
        (0.05..0.6).contains(&on),
        "share of inked samples with bricks: {on}"
    );
    assert_eq!(inked(&limestone, false), 0.0);
    assert_eq!(inked(&scene_with(r#", "pattern": "none""#), true), 0.0);
    // Twice the scale, half the courses: fewer inked samples.
    let coarse = inked(&scene_with(r#", "pattern_scale": 2.0"#), true);
    assert!(coarse < on, "{coarse} vs {on}");
}

/// With height colours the top's colour follows its height: green low, brown high; without,
/// the layer's own colour everywhere.
#[test]
fn the_top_is_coloured_by_height_when_asked() {
    let scene = scene_from_json(
        r##"{"geosketch": 1, "grid": {"columns": [32, 32], "size": [1000.0, 1000.0, 300.0]},
            "materials": [{"name": "sand", "color": "#d9b45e", "pattern": "none"}],
            "events": [{"kind": "horizon", "sections": [{"from": [0, 500], "to": [1000, 500],
                        "curve": [[0, 10], [1000, 220]]}], "rule": "deposit", "material": "sand"}]}"##,
    )
    .unwrap();
    let tops = |height_colours: bool| -> ([u8; 3], [u8; 3]) {
        let mut settings = RenderSettings::new(
            300,
            300,
            Camera::preset(Preset::Map, scene.grid.size_m, 1.0),
        );
        settings.style.height_colours = height_colours;
        let (frame, view) = render(&scene, &settings);
        let low = pixel_at(&frame, &view, [60.0, 500.0, 22.0]);
        let high = pixel_at(&frame, &view, [940.0, 500.0, 207.0]);
        (low, high)
    };
    let (low, high) = tops(false);
    assert!(
        distance(low, high) < 6.0,
        "one colour without: {low:?} {high:?}"
    );
    let (low, high) = tops(true);
    assert!(low[1] > low[0], "green low: {low:?}");
    assert!(
        high[0] > high[1] && high[1] > high[2],
        "brown high: {high:?}"
    );
}

/// The top surface carries the pattern only when asked.
#[test]
fn patterns_on_the_top_only_when_asked() {
    let scene = scene_from_json(
        r##"{"geosketch": 1, "grid": {"columns": [32, 32], "size": [1000.0, 1000.0, 300.0]},
            "materials": [{"name": "limestone", "color": "#9db8c8", "lithology": "limestone"}],
            "events": [{"kind": "layer", "thickness": 100.0, "material": "limestone"}]}"##,
    )
    .unwrap();
    let spread = |on_top: bool| -> f64 {
        let mut settings = RenderSettings::new(
            300,
            300,
            Camera::preset(Preset::Map, scene.grid.size_m, 1.0),
        );
        settings.style.patterns = true;
        settings.style.patterns_on_top = on_top;
        let (frame, view) = render(&scene, &settings);
        // The spread of luminance over the flat, evenly lit top.
        let samples: Vec<f64> = (0..400)
            .filter_map(|k| {
                let p = [
                    100.0 + 1.93 * f64::from(k),
                    100.0 + 1.71 * f64::from(k * 7 % 400),
                    100.0,
                ];
                view.project(p)
                    .map(|_| luminance(pixel_at(&frame, &view, p)))
            })
            .collect();
        let mean = samples.iter().sum::<f64>() / samples.len() as f64;
        (samples.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / samples.len() as f64).sqrt()
    };
    let (plain, patterned) = (spread(false), spread(true));
    assert!(plain < 1.0, "the plain top is even: {plain}");
    assert!(patterned > 5.0, "the bricks show on the top: {patterned}");
}

/// The bedding of a pattern runs with the layer: on a layer dipping 20 degrees (a horizon
/// drawn as a straight slope), the dominant direction of the pattern's lines (from the image's
/// structure tensor inside the layer) is the dip within a few degrees.
/// The pixels of a section along y = 100 darkened by a pattern (below 80 % of the layer's
/// `plain` colour's luminance), over `along` metres and `depth` metres of a layer whose base
/// rises from 20 m at `dip`, starting 20 m above the base: sampled every 2 m.
fn inked_in_dipping_layer(
    frame: &Frame,
    view: &Drawing,
    plain: Rgb,
    dip: f64,
    along: std::ops::Range<f64>,
    depth: f64,
) -> Vec<[f64; 2]> {
    let mut inked: Vec<[f64; 2]> = Vec::new();
    let mut s = along.start;
    while s < along.end {
        let z0 = 20.0 + s * dip.tan();
        let mut z = z0 + 20.0;
        while z < z0 + 20.0 + depth {
            if let Some(p) = view.project([s, 100.0, z]) {
                for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
                    let (x, y) = (p[0] + dx, p[1] + dy);
                    let px = frame.pixel(x as u32, y as u32);
                    if luminance([px[0], px[1], px[2]]) < 0.8 * luminance(plain.0) {
                        inked.push([x.floor(), y.floor()]);
                    }
                }
            }
            z += 2.0;
        }
        s += 2.0;
    }
    inked.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    inked.dedup();
    inked
}

/// How well the inked pixels stack into lines rising at `angle` (radians from the screen's x
/// axis): the sum of squares of their counts across such lines (a Hough transform's score).
fn line_score(inked: &[[f64; 2]], angle: f64) -> f64 {
    let (sin, cos) = angle.sin_cos();
    let mut bins = std::collections::HashMap::new();
    for p in inked {
        // Distance across lines rising at `angle` (screen y grows downwards).
        let d = (p[1] * cos + p[0] * sin).round() as i64;
        *bins.entry(d).or_insert(0u32) += 1;
    }
    bins.values().map(|&c| f64::from(c * c)).sum()
}

/// The direction within `range` (half degrees) along which the inked pixels stack into the
/// fewest, fullest lines.
fn dominant_direction(inked: &[[f64; 2]], range: std::ops::RangeInclusive<u32>) -> f64 {
    range
        .map(|k| (f64::from(k) * 0.5).to_radians())
        .max_by(|a, b| line_score(inked, *a).total_cmp(&line_score(inked, *b)))
        .unwrap()
}

/// Limestone dipping 30 degrees in a section: its bricks' joints stand square to the bedding
/// when patterns turn, and vertical when they shear (the courses follow the dip either way).
#[test]
fn a_bricks_joints_turn_square_to_a_dipping_bed() {
    use geosketch::section::SectionView;
    let dip = 30f64.to_radians();
    let scene = scene_from_json(&format!(
        r##"{{"geosketch": 1, "grid": {{"columns": [96, 16], "size": [1000.0, 200.0, 800.0]}},
        "materials": [{{"name": "base", "color": "#9db8c8", "pattern": "none"}},
                      {{"name": "lime", "color": "#d9d4c0", "lithology": "limestone", "pattern_scale": 2.0}}],
        "events": [{{"kind": "horizon", "sections": [{{"from": [0, 100], "to": [1000, 100],
                     "curve": [[0, 20], [1000, {b}]]}}], "rule": "deposit", "material": "base"}},
                   {{"kind": "horizon", "sections": [{{"from": [0, 100], "to": [1000, 100],
                     "curve": [[0, 140], [1000, {t}]]}}], "rule": "deposit", "material": "lime"}}]}}"##,
        b = 20.0 + 1000.0 * dip.tan(),
        t = 140.0 + 1000.0 * dip.tan(),
    ))
    .unwrap();
    let section = SectionView::across([0.0, 100.0], [1000.0, 100.0], scene.grid.size_m).unwrap();
    let square = dip + std::f64::consts::FRAC_PI_2;
    let vertical = std::f64::consts::FRAC_PI_2;
    for (turn, joints, not) in [(true, square, vertical), (false, vertical, square)] {
        let mut settings = RenderSettings::new(
            1000,
            800,
            Camera::preset(Preset::Oblique, scene.grid.size_m, 1.25),
        );
        settings.section = Some(section);
        settings.style.patterns = true;
        settings.style.patterns_turn = turn;
        settings.supersample = 1;
        let (frame, view) = render(&scene, &settings);
        let inked = inked_in_dipping_layer(
            &frame,
            &view,
            color(&scene, "lime"),
            dip,
            250.0..750.0,
            80.0,
        );
        let image = keep(
            &frame,
            if turn {
                "joints-turned"
            } else {
                "joints-sheared"
            },
        );
        let courses = dominant_direction(&inked, 0..=90);
        assert!(
            (courses - dip).abs().to_degrees() < 3.0,
            "turn {turn}: courses at {:.1} degrees ({image})",
            courses.to_degrees()
        );
        // The joints line up square to the bedding, or vertically: the one direction gathers
        // the inked pixels into lines better than the other.
        let (want, other) = (line_score(&inked, joints), line_score(&inked, not));
        assert!(
            want > 1.1 * other,
            "turn {turn}: lines at {:.0} degrees score {want}, at {:.0} {other} ({image})",
            joints.to_degrees(),
            not.to_degrees()
        );
    }
}

#[test]
fn a_patterns_bedding_follows_the_dip() {
    let dip = 20f64.to_radians();
    let scene = scene_from_json(&format!(
        r##"{{"geosketch": 1, "grid": {{"columns": [96, 16], "size": [1000.0, 200.0, 500.0]}},
        "materials": [{{"name": "base", "color": "#9db8c8", "pattern": "none"}},
                      {{"name": "beds", "color": "#d9b45e", "pattern": 608, "pattern_scale": 2.0}}],
        "events": [{{"kind": "horizon", "sections": [{{"from": [0, 100], "to": [1000, 100],
                     "curve": [[0, 20], [1000, {b}]]}}], "rule": "deposit", "material": "base"}},
                   {{"kind": "horizon", "sections": [{{"from": [0, 100], "to": [1000, 100],
                     "curve": [[0, 120], [1000, {t}]]}}], "rule": "deposit", "material": "beds"}}]}}"##,
        b = 20.0 + 1000.0 * dip.tan(),
        t = 120.0 + 1000.0 * dip.tan(),
    ))
    .unwrap();
    let (frame, view) = section_along_y100(&scene, 1000, 500);
    // The inked pixels inside the patterned layer, away from its boundaries.
    let inked = inked_in_dipping_layer(
        &frame,
        &view,
        color(&scene, "beds"),
        dip,
        200.0..800.0,
        60.0,
    );
    // The direction along which the inked pixels stack into the fewest, fullest rows: the
    // bedding lines'.
    let measured = dominant_direction(&inked, 0..=90);
    assert!(
        (measured - dip).abs().to_degrees() < 4.0,
        "bedding at {:.1} degrees, the layer dips {:.1} ({})",
        measured.to_degrees(),
        dip.to_degrees(),
        keep(&frame, "dipping-pattern")
    );
}

/// The dark rows crossed going down `ys` through the columns `xs`: each row's ink (how much
/// darker than `plain` it is, averaged across `xs`), and a row counted where the ink rises
/// past half its most. Courses of bricks are dark rows; their joints add little.
fn dark_rows(
    frame: &Frame,
    plain: [u8; 3],
    xs: std::ops::Range<u32>,
    ys: std::ops::Range<u32>,
) -> usize {
    let width = f64::from(xs.end - xs.start);
    let ink: Vec<f64> = ys
        .map(|y| {
            xs.clone()
                .map(|x| {
                    let p = frame.pixel(x, y);
                    (luminance(plain) - luminance([p[0], p[1], p[2]])).max(0.0)
                })
                .sum::<f64>()
                / width
        })
        .collect();
    let most = ink.iter().copied().fold(0.0, f64::max);
    ink.windows(2)
        .filter(|w| w[1] > 0.5 * most && w[0] <= 0.5 * most)
        .count()
}

/// A section view face-on along y = 100 of a box 1000 m long, `width` x `height` pixels, with
/// the patterns, one ray a pixel.
fn section_along_y100(scene: &Scene, width: u32, height: u32) -> (Frame, Drawing) {
    use geosketch::section::SectionView;
    let section = SectionView::across([0.0, 100.0], [1000.0, 100.0], scene.grid.size_m).unwrap();
    let mut settings = RenderSettings::new(
        width,
        height,
        Camera::preset(Preset::Oblique, scene.grid.size_m, 2.0),
    );
    settings.section = Some(section);
    settings.style.patterns = true;
    settings.supersample = 1;
    render(scene, &settings)
}

/// A flat layer whose pattern follows a direction guide drawn rising 20 degrees in the
/// section: its bedding leans with the guide across the whole section, not with its flat base.
#[test]
fn a_direction_guide_leans_a_flat_layers_bedding() {
    let rise = 20f64.to_radians().tan();
    let scene = scene_from_json(&format!(
        r##"{{"geosketch": 1, "grid": {{"columns": [96, 16], "size": [1000.0, 200.0, 300.0]}},
        "materials": [{{"name": "base", "color": "#9db8c8", "pattern": "none"}},
                      {{"name": "beds", "color": "#d9b45e", "pattern": 608, "pattern_scale": 2.0}}],
        "events": [{{"kind": "layer", "thickness": 20, "material": "base"}},
                   {{"kind": "layer", "thickness": 120, "material": "beds"}}],
        "guides": [{{"event": 1, "from": [0, 100], "to": [1000, 100],
                     "curves": [[[400, 60], [600, {z}]]]}}]}}"##,
        z = 60.0 + 200.0 * rise,
    ))
    .unwrap();
    let (frame, view) = section_along_y100(&scene, 1000, 300);
    let inked = inked_in_dipping_layer(
        &frame,
        &view,
        color(&scene, "beds"),
        0.0,
        100.0..900.0,
        80.0,
    );
    let measured = dominant_direction(&inked, 0..=90);
    assert!(
        (measured - rise.atan()).abs().to_degrees() < 4.0,
        "bedding at {:.1} degrees, the guide rises 20 ({})",
        measured.to_degrees(),
        keep(&frame, "guide-direction")
    );
}

/// Limestone between a flat bottom guide and a top guide that comes down to half the gap:
/// between the two guides the face shows as many courses where they are close as where they
/// are far apart (the courses close up), where without guides it shows half as many.
#[test]
fn two_guides_close_up_a_layers_courses() {
    let scene_with = |guides: &str| {
        scene_from_json(&format!(
            r##"{{"geosketch": 1, "grid": {{"columns": [32, 32], "size": [400.0, 400.0, 200.0]}},
            "materials": [{{"name": "base", "color": "#9db8c8", "pattern": "none"}},
                          {{"name": "lime", "color": "#d9d4c0", "lithology": "limestone", "pattern_scale": 2.0}}],
            "events": [{{"kind": "layer", "thickness": 20, "material": "base"}},
                       {{"kind": "layer", "thickness": 170, "material": "lime"}}]{guides}}}"##
        ))
        .unwrap()
    };
    let guided = scene_with(
        r#", "guides": [{"event": 1, "from": [0, 0], "to": [400, 0],
             "curves": [[[0, 150], [400, 90]], [[0, 30], [400, 30]]]}]"#,
    );
    let lime = shaded(color(&guided, "lime"), [0.0, -1.0, 0.0]);
    // The courses crossed going up the south face at x from 30 m below the top guide to 10 m
    // over the bottom one.
    let courses = |scene: &Scene, x: f64, name: &str| -> usize {
        let mut settings = RenderSettings::new(600, 300, level_from_south(scene, 200.0));
        settings.style.patterns = true;
        settings.supersample = 1;
        let (frame, view) = render(scene, &settings);
        let top = 150.0 - 60.0 * x / 400.0;
        let y0 = view.project([x, 0.0, top]).unwrap()[1] as u32;
        let y1 = view.project([x, 0.0, 40.0]).unwrap()[1] as u32;
        let x0 = view.project([x, 0.0, 100.0]).unwrap()[0] as u32;
        keep(&frame, name);
        dark_rows(&frame, lime, x0 - 8..x0 + 8, y0..y1)
    };
    let (wide, narrow) = (
        courses(&guided, 40.0, "guides-pair"),
        courses(&guided, 360.0, "guides-pair"),
    );
    assert!(
        wide >= 5 && wide.abs_diff(narrow) <= 1,
        "guided: {wide} and {narrow} courses"
    );
    let plain = scene_with("");
    let (wide, narrow) = (
        courses(&plain, 40.0, "guides-none"),
        courses(&plain, 360.0, "guides-none"),
    );
    assert!(
        narrow + 2 <= wide,
        "without guides: {wide} and {narrow} courses"
    );
}

#[test]
fn separator_lines_mark_boundaries_except_inside_a_group() {
    let scene = scene_from_json(
        r##"{"geosketch": 1, "grid": {"columns": [96, 96], "size": [1000, 1000, 200]},
        "materials": [{"name": "a", "color": "#d9b45e", "group": "soil"},
                      {"name": "b", "color": "#c9a04e", "group": "soil"},
                      {"name": "c", "color": "#9db8c8"},
                      {"name": "d", "color": "#b0a0c0"}],
        "events": [{"kind": "layer", "thickness": 40, "material": "a"},
                   {"kind": "layer", "thickness": 40, "material": "b"},
                   {"kind": "layer", "thickness": 40, "material": "c"},
                   {"kind": "layer", "thickness": 40, "material": "d"}]}"##,
    )
    .unwrap();
    let settings = RenderSettings::new(400, 300, level_from_south(&scene, 160.0));
    let (frame, view) = render(&scene, &settings);
    // The darkest pixel within 3 pixels above and below a boundary on the south face.
    let darkest = |z: f64| {
        let p = view.project([500.0, 0.0, z]).unwrap();
        (-3..=3)
            .map(|dy| {
                let px = frame.pixel(p[0] as u32, (p[1] as i32 + dy) as u32);
                luminance([px[0], px[1], px[2]])
            })
            .fold(f64::INFINITY, f64::min)
    };
    let face = |m: &str| luminance(shaded(color(&scene, m), [0.0, -1.0, 0.0]));
    let image = keep(&frame, "separators");
    // a | b share a group: no line.
    assert!(
        darkest(40.0) > 0.85 * face("b").min(face("a")),
        "line inside the group ({image})"
    );
    // b | c and c | d: lines.
    assert!(
        darkest(80.0) < 0.5 * face("c").min(face("b")),
        "no line at 80 m ({image})"
    );
    assert!(
        darkest(120.0) < 0.5 * face("c").min(face("d")),
        "no line at 120 m ({image})"
    );
    // And none in the middle of a layer.
    assert!(
        darkest(100.0) > 0.85 * face("c"),
        "a line inside a layer ({image})"
    );
}

#[test]
fn water_is_translucent() {
    let base = example("lakes");
    let water = base.material_named("water").unwrap().0 as usize;
    let settings = RenderSettings::new(
        400,
        300,
        Camera::preset(Preset::Map, [1000.0, 1000.0, 180.0], 4.0 / 3.0),
    );
    let lake_surface = [720.0, 460.0, 180.0];
    let at = |opacity: f64| {
        let mut scene = base.clone();
        scene.materials[water].opacity = opacity;
        let (frame, view) = render(&scene, &settings);
        (pixel_at(&frame, &view, lake_surface), frame)
    };
    let (clear, _) = at(0.0);
    let (opaque, _) = at(1.0);
    let (tinted, frame) = at(0.6);
    let image = keep(&frame, "water");
    // What lies below shows through, tinted by the water: between the two, unlike both.
    for c in 0..3 {
        let (lo, hi) = (clear[c].min(opaque[c]), clear[c].max(opaque[c]));
        assert!(
            tinted[c] >= lo.saturating_sub(2) && tinted[c] <= hi.saturating_add(2),
            "{tinted:?} not between {clear:?} and {opaque:?} ({image})"
        );
    }
    assert!(
        distance(tinted, clear) > 20.0 && distance(tinted, opaque) > 20.0,
        "{tinted:?} vs {clear:?} and {opaque:?} ({image})"
    );
    // Bluer than the lake bed alone.
    let blue = |c: [u8; 3]| f64::from(c[2]) - f64::from(c[0]);
    assert!(
        blue(tinted) > blue(clear) + 20.0,
        "{tinted:?} vs {clear:?} ({image})"
    );
}

#[test]
fn the_vertical_exaggeration_draws_heights_taller() {
    // The lakes' limestone, 0 to 80 m, seen level from the south with the same view height
    // (in exaggerated metres): three times exaggerated, it is three times as many rows tall,
    // in its own colour, the boxes equally wide.
    let scene = example("lakes");
    let lime = shaded(color(&scene, "limestone"), [0.0, -1.0, 0.0]);
    let background = [BACKGROUND.0[0], BACKGROUND.0[1], BACKGROUND.0[2]];
    let mut rows = Vec::new();
    let mut widths = Vec::new();
    for e in [1.0, 3.0] {
        let mut camera = level_from_south(&scene, 330.0 * 3.0);
        camera.target[2] = 330.0 * 3.0 / 2.0 / e;
        camera.exaggeration = e;
        let settings = RenderSettings::new(400, 400, camera);
        let (frame, view) = render(&scene, &settings);
        let image = keep(&frame, &format!("exaggeration-{e}"));
        let got = pixel_at(&frame, &view, [500.0, 0.0, 40.0]);
        assert!(
            distance(got, lime) < 12.0,
            "{e}: {got:?} vs {lime:?} ({image})"
        );
        let x = frame.width / 2;
        rows.push(
            (0..frame.height)
                .filter(|&y| {
                    let p = frame.pixel(x, y);
                    distance([p[0], p[1], p[2]], lime) < 12.0
                })
                .count() as f64,
        );
        let y = view.project([500.0, 0.0, 40.0]).unwrap()[1] as u32;
        widths.push(
            (0..frame.width)
                .filter(|&x| {
                    let p = frame.pixel(x, y);
                    distance([p[0], p[1], p[2]], background) > 4.0
                })
                .count(),
        );
    }
    // 80 m of the 1287 m the view shows, over 400 rows, less the separator lines at the
    // layer's top and bottom (the same few rows at any exaggeration): the difference is two
    // true heights.
    let true_rows = 80.0 / (330.0 * 3.0 * 1.3) * 400.0;
    let grown = (rows[1] - rows[0]) / 2.0;
    assert!(
        (grown - true_rows).abs() < 1.5,
        "{rows:?}: {grown} rows, not {true_rows}"
    );
    assert!((rows[0] - true_rows).abs() < 6.0, "{rows:?}");
    assert!(widths[0].abs_diff(widths[1]) <= 1, "{widths:?}");
}

#[test]
fn compaction_compresses_the_pattern_with_the_layer() {
    // Shale 200 m (drawn with limestone's bricks, whose courses are easy to count) under
    // 150 m of sand, compacted at twice the physical strength: on the south face the courses
    // lie closer by the shale's compaction ratio (its thickness over its sketched thickness),
    // as the layer does.
    let scene = scene_from_json(
        r##"{"geosketch": 1, "grid": {"columns": [32, 32], "size": [1000.0, 1000.0, 400.0]},
          "compaction": {"strength": 2.0},
          "materials": [{"name": "lime", "color": "#9db8c8", "lithology": "shale", "pattern": 627},
                        {"name": "shale", "color": "#d9b45e", "lithology": "sandstone"}],
          "events": [{"kind": "layer", "thickness": 200.0, "material": "lime"},
                     {"kind": "layer", "thickness": 150.0, "material": "shale"}]}"##,
    )
    .unwrap();
    let model = geosketch_core::Model::new(scene.clone()).unwrap();
    let lime_top = f64::from(model.column_at(500.0, 500.0).unwrap()[0].top);
    let ratio = lime_top / 200.0;
    assert!(ratio < 0.9, "compaction squeezes the limestone: {ratio}");
    let lime = shaded(color(&scene, "lime"), [0.0, -1.0, 0.0]);
    let (gpu, renderer) = gpu();
    // Courses crossed per pixel of height in the shale.
    let courses_per_px = |scene: &Scene, top: f64, squeezed: bool| -> f64 {
        let mut settings = RenderSettings::new(300, 400, level_from_south(scene, 400.0));
        settings.style.patterns = true;
        let engine = Engine::new(gpu, scene.clone(), EngineChoice::Auto).unwrap();
        let twin = geosketch::engine::sketched_scene(scene)
            .map(|s| Engine::new(gpu, s, EngineChoice::Auto).unwrap());
        assert_eq!(twin.is_some(), squeezed);
        let view = match &twin {
            Some(t) => renderer
                .prepare_compacted(
                    engine.scene(),
                    engine.columns(),
                    t.columns(),
                    &settings,
                    u32::MAX,
                )
                .unwrap(),
            None => renderer
                .prepare(engine.scene(), engine.columns(), &settings)
                .unwrap(),
        };
        renderer.draw(&view, Traversal::MaxMip);
        let frame = renderer.read(&view).unwrap();
        keep(
            &frame,
            if squeezed {
                "compaction-on"
            } else {
                "compaction-off"
            },
        );
        let y0 = view.project([500.0, 0.0, top]).unwrap()[1] as u32 + 4;
        let y1 = view.project([500.0, 0.0, 0.5]).unwrap()[1] as u32 - 4;
        dark_rows(&frame, lime, 50..250, y0..y1) as f64 / f64::from(y1 - y0)
    };
    let squeezed = courses_per_px(&scene, lime_top, true);
    let mut sketched = scene.clone();
    sketched.compaction = None;
    let plain = courses_per_px(&sketched, 200.0, false);
    let measured = plain / squeezed;
    eprintln!(
        "courses per pixel {squeezed:.4} compacted, {plain:.4} without: ratio {measured:.3}, compaction ratio {ratio:.3}"
    );
    assert!(
        (measured - ratio).abs() < 0.12 * ratio,
        "the courses close up by {measured:.3}, the layer by {ratio:.3}"
    );
}

#[test]
fn the_exploded_view_has_gaps_of_background() {
    let scene = example("lakes");
    let mut settings = RenderSettings::new(400, 300, level_from_south(&scene, 330.0));
    settings.style.exploded_gap_m = 40.0;
    let (frame, view) = render(&scene, &settings);
    let image = keep(&frame, "exploded");
    let background = [BACKGROUND.0[0], BACKGROUND.0[1], BACKGROUND.0[2]];
    // Limestone 0-80; the shale raised by 40 starts at 120; the sandstone at 170 + 40.
    for z in [100.0, 190.0] {
        let got = pixel_at(&frame, &view, [500.0, 0.0, z]);
        assert!(
            distance(got, background) < 4.0,
            "z = {z}: {got:?} ({image})"
        );
    }
    for (m, z) in [("limestone", 40.0), ("shale", 145.0)] {
        let got = pixel_at(&frame, &view, [500.0, 0.0, z]);
        let want = shaded(color(&scene, m), [0.0, -1.0, 0.0]);
        assert!(
            distance(got, want) < 12.0,
            "{m} at {z}: {got:?} vs {want:?} ({image})"
        );
    }
}

#[test]
fn the_staircase_cuts_each_layer_at_its_own_offset() {
    let scene = example("lakes");
    let mut settings = RenderSettings::new(600, 200, level_from_south(&scene, 200.0));
    settings.style.staircase = true;
    let (frame, view) = render(&scene, &settings);
    let image = keep(&frame, "staircase");
    // Four layers shown (limestone, shale, sandstone, water): each keeps x <= X_r with
    // X_r = 1000 (1 - 0.7 r / 3).
    let x = |r: f64| 1000.0 * (1.0 - 0.7 * r / 3.0);
    let south = [0.0, -1.0, 0.0];
    for (m, r, z) in [("shale", 1.0, 105.0), ("sandstone", 2.0, 155.0)] {
        let want = shaded(color(&scene, m), south);
        let inside = pixel_at(&frame, &view, [x(r) - 60.0, 0.0, z]);
        let outside = pixel_at(&frame, &view, [x(r) + 60.0, 0.0, z]);
        assert!(
            distance(inside, want) < 12.0,
            "{m} west of its step: {inside:?} vs {want:?} ({image})"
        );
        assert!(
            distance(outside, want) > 40.0,
            "{m} east of its step: {outside:?} ({image})"
        );
    }
    // The limestone is not cut at all.
    let lime = pixel_at(&frame, &view, [880.0, 0.0, 40.0]);
    assert!(
        distance(lime, shaded(color(&scene, "limestone"), south)) < 12.0,
        "{lime:?} ({image})"
    );
}

#[test]
fn the_state_at_an_event_shows_what_a_later_river_removed() {
    let scene = scene_from_json(
        r##"{"geosketch": 1, "grid": {"columns": [128, 128], "size": [1000, 1000, 200]},
        "materials": [{"name": "sand", "color": "#d9b45e"}, {"name": "shale", "color": "#6f7d62"},
                      {"name": "water", "color": "#3d7fd9", "opacity": 0.6, "lithology": "water"}],
        "events": [{"kind": "layer", "thickness": 60, "material": "sand"},
                   {"kind": "layer", "thickness": 40, "material": "shale"},
                   {"kind": "river", "path": [[0, 500], [1000, 500]], "width": 300, "depth": 80, "fill": "water"}]}"##,
    )
    .unwrap();
    let settings = RenderSettings::new(
        300,
        300,
        Camera::preset(Preset::Map, [1000.0, 1000.0, 100.0], 1.0),
    );
    let up = [0.0, 0.0, 1.0];
    let centre = [500.0, 500.0, 20.0];
    // The true state before the river: shale on top.
    let (state, view) = render(&scene.truncated(2), &settings);
    let got = pixel_at(&state, &view, centre);
    assert!(
        distance(got, shaded(color(&scene, "shale"), up)) < 12.0,
        "state: {got:?} ({})",
        keep(&state, "time-state")
    );
    // The final geometry of the first two layers: the river removed the shale there.
    let mut final_settings = settings.clone();
    final_settings.style.visible_events = Some(2);
    let (fin, view) = render(&scene, &final_settings);
    let got = pixel_at(&fin, &view, centre);
    assert!(
        distance(got, shaded(color(&scene, "sand"), up)) < 12.0,
        "final: {got:?} ({})",
        keep(&fin, "time-final")
    );
    // And the whole scene: water over the sand.
    let (all, view) = render(&scene, &settings);
    let got = pixel_at(&all, &view, centre);
    assert!(
        distance(got, shaded(color(&scene, "sand"), up)) > 20.0,
        "water: {got:?} ({})",
        keep(&all, "time-all")
    );
}

#[test]
fn the_fixed_step_baseline_draws_the_same_picture() {
    let scene = example("composite");
    let settings = RenderSettings::new(
        240,
        160,
        Camera::preset(Preset::Oblique, [1000.0, 1000.0, 330.0], 1.5),
    );
    let (gpu, renderer) = gpu();
    let engine = Engine::new(gpu, scene, EngineChoice::Auto).unwrap();
    let view = renderer
        .prepare(engine.scene(), engine.columns(), &settings)
        .unwrap();
    renderer.draw(&view, Traversal::MaxMip);
    let fast = renderer.read(&view).unwrap();
    renderer.draw(&view, Traversal::FixedStep);
    let slow = renderer.read(&view).unwrap();
    let differing = fast
        .rgba
        .chunks(4)
        .zip(slow.rgba.chunks(4))
        .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 8))
        .count();
    // Both find the exact first contact; they start the leaf test from different t, so a few
    // grazing contacts at silhouettes round differently (seen: about 0.2 % of the pixels).
    assert!(
        differing * 100 < fast.rgba.len() / 4,
        "{differing} pixels differ ({}, {})",
        keep(&fast, "maxmip"),
        keep(&slow, "fixed-step")
    );
    // The pyramid takes far fewer steps.
    assert!(
        fast.stats.mean_steps * 2.0 < slow.stats.mean_steps,
        "{:?} vs {:?}",
        fast.stats,
        slow.stats
    );
}

#[test]
fn an_image_drawn_in_tiles_is_the_image_drawn_whole() {
    // Tiles that do not divide the image, a cut, patterns and supersampling: each tile's
    // rays are the whole image's rays, so the joined tiles are the same picture.
    let scene = example("fault-reverse");
    let mut settings = RenderSettings::new(
        230,
        150,
        Camera::preset(Preset::Oblique, [1000.0, 1000.0, 330.0], 230.0 / 150.0),
    );
    settings.cut_x = Some(600.0);
    settings.style.patterns = true;
    let (gpu, renderer) = gpu();
    let engine = Engine::new(gpu, scene, EngineChoice::Auto).unwrap();
    let mut whole_view = renderer
        .prepare(engine.scene(), engine.columns(), &settings)
        .unwrap();
    let whole = renderer
        .render_in_tiles(&mut whole_view, Traversal::MaxMip, &mut |_, _| {})
        .unwrap();
    let mut tiled_view = renderer
        .prepare_in_tiles(engine.scene(), engine.columns(), &settings, 64)
        .unwrap();
    assert_eq!(tiled_view.tiles().len(), 4 * 3);
    let mut seen = Vec::new();
    let tiled = renderer
        .render_in_tiles(&mut tiled_view, Traversal::MaxMip, &mut |done, total| {
            seen.push((done, total));
        })
        .unwrap();
    assert_eq!(seen.last(), Some(&(12, 12)));
    assert_eq!((tiled.width, tiled.height), (230, 150));
    assert_eq!(tiled.stats.rays, whole.stats.rays, "every ray cast once");
    // The tiles' matrices differ from the whole's by rounding, which may move a grazing
    // contact or a line's edge by a fraction of a ray.
    let differing = whole
        .rgba
        .chunks(4)
        .zip(tiled.rgba.chunks(4))
        .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 8))
        .count();
    assert!(
        differing * 200 < whole.rgba.len() / 4,
        "{differing} pixels differ ({}, {})",
        keep(&whole, "whole"),
        keep(&tiled, "tiled")
    );
    let background = whole
        .rgba
        .chunks(4)
        .filter(|p| p[..3] == tiled.rgba[..3])
        .count();
    assert!(
        background > 0 && background < whole.rgba.len() / 4,
        "the block is in the image"
    );
}

#[test]
fn a_large_export_reports_each_tile_and_writes_the_whole_image() {
    use geosketch::worker::{Export, FrameRequest, RenderWorker, Reply};
    let gpu = std::sync::Arc::new(Gpu::headless().unwrap());
    let worker = RenderWorker::start(gpu, Box::new(|| {})).unwrap();
    let scene = std::sync::Arc::new(example("lakes"));
    let width = 2 * geosketch::render::TILE_PX + 40;
    let mut settings = RenderSettings::new(
        width,
        90,
        Camera::preset(Preset::Oblique, scene.grid.size_m, f64::from(width) / 90.0),
    );
    settings.supersample = 1;
    let path = std::env::temp_dir().join(format!("geosketch-tiles-{}.png", std::process::id()));
    worker.export(Export {
        job: FrameRequest {
            scene,
            settings,
            id: 1,
            preview: false,
        },
        path: path.clone(),
        legend: None,
        overlay: None,
    });
    let mut progress = Vec::new();
    loop {
        match worker.wait(std::time::Duration::from_secs(300)) {
            Some(Reply::Progress { done, total, .. }) => progress.push((done, total)),
            Some(Reply::Exported { result, .. }) => {
                result.unwrap();
                break;
            }
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(progress, vec![(1, 3), (2, 3), (3, 3)]);
    let image = image::open(&path).unwrap();
    assert_eq!((image.width(), image.height()), (width, 90));
    let _ = std::fs::remove_file(&path);
}

#[test]
fn a_larger_image_with_its_ink_scaled_looks_like_the_smaller_one() {
    // Lines and patterns scaled with the image: the large image shrunk to the small one's
    // size is the small image, and far closer to it than the large one without the scale.
    let scene = example("composite");
    let camera = |w: u32, h: u32| {
        Camera::preset(
            Preset::Oblique,
            [1000.0, 1000.0, 330.0],
            f64::from(w) / f64::from(h),
        )
    };
    let settings = |w: u32, h: u32, ink: f64| {
        let mut s = RenderSettings::new(w, h, camera(w, h));
        s.style.patterns = true;
        s.ink_scale = ink;
        s
    };
    let (small, _) = render(&scene, &settings(160, 110, 1.0));
    let shrunk = |big: &Frame| -> Vec<f64> {
        let mut out = Vec::new();
        for y in 0..small.height {
            for x in 0..small.width {
                for c in 0..3 {
                    let sum: f64 = [(0, 0), (1, 0), (0, 1), (1, 1)]
                        .iter()
                        .map(|(dx, dy)| f64::from(big.pixel(2 * x + dx, 2 * y + dy)[c]))
                        .sum();
                    out.push(sum / 4.0);
                }
            }
        }
        out
    };
    let difference = |big: &Frame| {
        let reference: Vec<f64> = small
            .rgba
            .chunks(4)
            .flat_map(|p| p[..3].iter().map(|v| f64::from(*v)).collect::<Vec<_>>())
            .collect();
        let s = shrunk(big);
        s.iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).abs())
            .sum::<f64>()
            / s.len() as f64
    };
    let (scaled, _) = render(&scene, &settings(320, 220, 2.0));
    let (unscaled, _) = render(&scene, &settings(320, 220, 1.0));
    let (with, without) = (difference(&scaled), difference(&unscaled));
    eprintln!(
        "mean difference from the small image: {with:.2} with the ink scaled, {without:.2} without"
    );
    assert!(
        with * 1.5 < without,
        "mean difference {with:.2} with the ink scaled, {without:.2} without ({}, {}, {})",
        keep(&small, "ink-small"),
        keep(&scaled, "ink-scaled"),
        keep(&unscaled, "ink-unscaled")
    );
}

/// Renders every example scene into target/gallery, and checks that each shows its layers
/// where the CPU model has them: on the south face, in the middle of the thickest sediment
/// opaque interval of columns along it, the picture has that layer's colour as lit from the
/// south.
#[test]
fn gallery_of_the_example_scenes() {
    let dir = root().join("target/gallery");
    std::fs::create_dir_all(&dir).unwrap();
    let mut checked_scenes = 0;
    let mut differences = Vec::new();
    for path in std::fs::read_dir(root().join("assets/scenes")).unwrap() {
        let path = path.unwrap().path();
        // The scenes; beside them, the files they name (an elevation model).
        if path.extension().is_none_or(|x| x != "json") {
            continue;
        }
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let scene = load_scene(&path).unwrap();
        let mut settings = RenderSettings::new(
            600,
            400,
            Camera::preset(Preset::Oblique, scene.grid.size_m, 1.5),
        );
        settings.frame = Some(Preset::Oblique);
        settings.style.patterns = true;
        let (frame, view) = render(&scene, &settings);
        frame.save_png(&dir.join(format!("{name}.png"))).unwrap();
        compare_with_reference(&frame, &name, &mut differences);
        let model = geosketch_core::Model::new(scene.clone()).unwrap();
        let layers = scene.layers();
        let sea = view.sea_level_m().unwrap_or(f64::NEG_INFINITY);
        let [nx, _] = scene.grid.columns;
        let mut checked = 0;
        for i in [nx / 4, nx / 2, 3 * nx / 4] {
            let column = model.column(i, 0);
            let mut bottom = 0.0f64;
            let mut thickest: Option<(f64, f64, geosketch_core::LayerId)> = None;
            for interval in column {
                let top = f64::from(interval.top);
                let mid = 0.5 * (bottom + top);
                let opaque = layers
                    .iter()
                    .find(|l| l.id == interval.layer())
                    .is_some_and(|l| scene.material(l.material).opacity >= 1.0);
                if opaque && mid > sea && thickest.is_none_or(|(t, _, _)| top - bottom > t) {
                    thickest = Some((top - bottom, mid, interval.layer()));
                }
                bottom = top;
            }
            let Some((thickness, mid, layer)) = thickest else {
                continue;
            };
            let x = scene.grid.column_center(i, 0)[0];
            // Thick enough on the picture to hold a pixel away from the separator lines.
            let (Some(a), Some(b)) = (
                view.project([x, 0.0, mid - thickness / 2.0]),
                view.project([x, 0.0, mid + thickness / 2.0]),
            ) else {
                continue;
            };
            if (a[1] - b[1]).abs() < 8.0 {
                continue;
            }
            let color = layers
                .iter()
                .find(|l| l.id == layer)
                .map(|l| l.color)
                .unwrap();
            // The pattern's ink only darkens: the brightest pixel near the point shows the
            // layer's own colour.
            let p = view.project([x, 0.0, mid]).unwrap();
            let got = (-2i32..=2)
                .flat_map(|dy| (-2i32..=2).map(move |dx| (dx, dy)))
                .map(|(dx, dy)| {
                    let q = frame.pixel((p[0] as i32 + dx) as u32, (p[1] as i32 + dy) as u32);
                    [q[0], q[1], q[2]]
                })
                .max_by(|a, b| luminance(*a).total_cmp(&luminance(*b)))
                .unwrap();
            let want = shaded(color, [0.0, -1.0, 0.0]);
            assert!(
                distance(got, want) < 16.0,
                "{name}: column {i} shows {got:?} at {mid:.1} m, its layer is {want:?} ({})",
                keep(&frame, &format!("gallery-{name}"))
            );
            checked += 1;
        }
        checked_scenes += usize::from(checked > 0);
    }
    // Most scenes have a layer thick enough to check on the south face.
    assert!(
        checked_scenes >= 8,
        "only {checked_scenes} scenes were checked"
    );
    assert!(
        differences.is_empty(),
        "pictures that changed (look at them; UPDATE_GALLERY=1 makes them the references):\n{}",
        differences.join("\n")
    );
}

/// Compares a gallery picture with its reference in `app/tests/gallery` (with `UPDATE_GALLERY=1`,
/// writes the reference instead). Software and hardware rasterisers round a little
/// differently, so a picture matches when its pixels differ from the reference's by 3 levels
/// on average and at most 0.5 % of them by more than 48 (an edge moved by a pixel).
fn compare_with_reference(frame: &Frame, name: &str, differences: &mut Vec<String>) {
    let path = root().join(format!("app/tests/gallery/{name}.png"));
    if std::env::var_os("UPDATE_GALLERY").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        frame.save_png(&path).unwrap();
        return;
    }
    let Ok(reference) = image::open(&path) else {
        differences.push(format!("{name}: no reference at {}", path.display()));
        return;
    };
    let reference = reference.to_rgba8();
    if reference.dimensions() != (frame.width, frame.height) {
        differences.push(format!(
            "{name}: the reference is {:?}",
            reference.dimensions()
        ));
        return;
    }
    let (mut sum, mut far) = (0u64, 0usize);
    for (a, b) in reference.as_raw().chunks(4).zip(frame.rgba.chunks(4)) {
        let d = (0..3).map(|k| a[k].abs_diff(b[k])).max().unwrap_or(0);
        sum += u64::from(d);
        far += usize::from(d > 48);
    }
    let n = (frame.width * frame.height) as usize;
    let mean = sum as f64 / n as f64;
    if mean > 3.0 || far * 200 > n {
        differences.push(format!(
            "{name}: mean difference {mean:.2}, {far} of {n} pixels far off ({})",
            keep(frame, &format!("gallery-{name}"))
        ));
    }
}

/// Every pipeline of the engine and the renderer is created on this adapter inside a
/// validation error scope (creation returns the error the scope caught).
#[test]
fn every_pipeline_is_valid_on_this_adapter() {
    let (gpu, _) = gpu();
    // The scope both are created in turns a pipeline the device refuses into an error.
    let device = &gpu.device;
    let refused = geosketch_core::gpu::validated(device, "the test pipelines", || {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("resolve.wgsl"),
            source: wgpu::ShaderSource::Wgsl(geosketch_shaders::RESOLVE.into()),
        });
        device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("no such entry"),
            layout: None,
            module: &module,
            entry_point: Some("no_such_entry_point"),
            compilation_options: Default::default(),
            cache: None,
        })
    });
    let message = refused.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(
        message.contains("the test pipelines are invalid"),
        "a missing entry point got through: {message:?}"
    );
    // The real ones pass, and each does its work.
    let renderer = Renderer::new(&gpu.device, &gpu.queue).unwrap();
    let scene = example("lakes");
    let engine =
        geosketch_core::gpu::GpuEngine::new(&gpu.device, &gpu.queue, scene.clone()).unwrap();
    let settings = RenderSettings::new(
        64,
        48,
        Camera::preset(Preset::Oblique, scene.grid.size_m, 64.0 / 48.0),
    );
    let view = renderer
        .prepare(&scene, engine.columns(), &settings)
        .unwrap();
    renderer.draw(&view, Traversal::MaxMip);
    let frame = renderer.read(&view).unwrap();
    let background = [BACKGROUND.0[0], BACKGROUND.0[1], BACKGROUND.0[2]];
    let drawn = frame
        .rgba
        .chunks(4)
        .filter(|p| distance([p[0], p[1], p[2]], background) > 6.0)
        .count();
    assert!(drawn > 64 * 48 / 10, "only {drawn} pixels show the block");
}

#[test]
fn a_cut_across_the_reverse_fault_shows_the_offset() {
    use geosketch_core::EventKind;
    use geosketch_core::fault::FaultSurface;
    let scene = example("fault-reverse");
    let Some(EventKind::Fault(fault)) = scene
        .events
        .iter()
        .map(|e| &e.kind)
        .find(|k| matches!(k, EventKind::Fault(_)))
    else {
        panic!("the example has a fault");
    };
    let surface = FaultSurface::new(fault);
    let mut settings = RenderSettings::new(
        600,
        400,
        Camera::preset(Preset::Oblique, scene.grid.size_m, 1.5),
    );
    settings.cut_x = Some(500.0);
    let (frame, view) = render(&scene, &settings);
    let east = [1.0, 0.0, 0.0];
    let palette: Vec<(&str, [u8; 3])> = ["limestone", "shale", "sandstone"]
        .iter()
        .map(|m| (*m, shaded(color(&scene, m), east)))
        .collect();
    let nearest = |got: [u8; 3]| {
        palette
            .iter()
            .min_by(|a, b| distance(got, a.1).total_cmp(&distance(got, b.1)))
            .map(|p| p.0)
            .unwrap()
    };
    // Layers: limestone 0-70, shale 70-120, sandstone 120-170. The fault dips south, so north
    // of it (the foot wall, below the surface) they are in place; far south (the hanging
    // wall, entirely above the surface) the whole section is raised by the throw there.
    let y_foot = 850.0;
    let y_hang = 250.0;
    let p = [500.0, y_hang];
    let throw =
        surface.elevation(p) - surface.elevation([p[0] - fault.slip_m[0], p[1] - fault.slip_m[1]]);
    assert!(throw > 40.0, "the example's throw {throw}");
    for (z, material) in [(35.0, "limestone"), (95.0, "shale"), (145.0, "sandstone")] {
        let foot = pixel_at(&frame, &view, [500.0, y_foot, z]);
        assert_eq!(
            nearest(foot),
            material,
            "foot wall at z {z}: {foot:?} ({})",
            keep(&frame, "fault-cut")
        );
        let hang = pixel_at(&frame, &view, [500.0, y_hang, z + throw]);
        assert_eq!(
            nearest(hang),
            material,
            "hanging wall at z {}: {hang:?} ({})",
            z + throw,
            keep(&frame, "fault-cut")
        );
    }
    // And the hanging wall's raised limestone sits where the foot wall has shale.
    let offset = pixel_at(&frame, &view, [500.0, y_hang, 95.0]);
    assert_eq!(
        nearest(offset),
        "limestone",
        "{offset:?} ({})",
        keep(&frame, "fault-cut")
    );
}

/// Where a river's erosion cuts through a layer, the outcrop on the top face follows the river,
/// not a staircase along the column centres where the layer ends: a straight river crossing
/// the grid at an angle leaves an outcrop within 0.6 of a cell of a straight line (steps along
/// the column centres stray more than a cell; what remains is a ripple within each quad, where
/// the thickness is interpolated from corners that clamp it at zero).
#[test]
fn outcrops_are_smooth_lines_not_steps_of_a_cell() {
    let scene = scene_from_json(
        r##"{"geosketch": 1, "grid": {"columns": [64, 64], "size": [1000, 1000, 200]},
        "materials": [
            {"name": "shale", "color": "#6f7d62", "lithology": "shale"},
            {"name": "sand", "color": "#e0b040", "lithology": "sandstone"},
            {"name": "mud", "color": "#9a8f86", "lithology": "shale"}],
        "events": [
            {"kind": "layer", "thickness": 50, "material": "shale"},
            {"kind": "layer", "thickness": 20, "material": "sand"},
            {"kind": "layer", "thickness": 50, "material": "mud"},
            {"kind": "river", "path": [[-200, 100], [1200, 800]], "width": 500, "depth": 90}]}"##,
    )
    .unwrap();
    let mut settings = RenderSettings::new(
        800,
        800,
        Camera::preset(Preset::Map, scene.grid.size_m, 1.0),
    );
    settings.supersample = 1;
    let (frame, view) = render(&scene, &settings);
    // Sand against mud, told apart by chromaticity (the flank's shading changes brightness).
    let chroma = |c: [u8; 3]| {
        let s = (f64::from(c[0]) + f64::from(c[1]) + f64::from(c[2])).max(1.0);
        [
            f64::from(c[0]) / s,
            f64::from(c[1]) / s,
            f64::from(c[2]) / s,
        ]
    };
    let target = |name: &str| {
        let Rgb(c) = color(&scene, name);
        chroma(c)
    };
    let (sand, mud) = (target("sand"), target("mud"));
    let is_sand = |c: [u8; 3]| {
        let k = chroma(c);
        let d = |t: [f64; 3]| (0..3).map(|i| (k[i] - t[i]).powi(2)).sum::<f64>();
        d(sand) < d(mud)
    };
    // Walking east along each row north of the river, the first sand is the outcrop of the
    // sand's top (the river runs from south-west to north-east, its north flank above it).
    let mut points = Vec::new();
    for step in 0..60 {
        let y = 650.0 + 5.0 * f64::from(step);
        let edge = (0..1000).map(f64::from).find(|&x| {
            let here = pixel_at(&frame, &view, [x, y, 100.0]);
            is_sand(here)
        });
        if let Some(x) = edge
            && x > 1.0
        {
            points.push([y, x]);
        }
    }
    assert!(
        points.len() > 20,
        "the outcrop crosses the rows: {} ({})",
        points.len(),
        keep(&frame, "outcrop")
    );
    // Least squares x = a + b y, and the largest distance from it along x.
    let n = points.len() as f64;
    let (sy, sx) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p[0], b + p[1]));
    let (my, mx) = (sy / n, sx / n);
    let b = points
        .iter()
        .map(|p| (p[0] - my) * (p[1] - mx))
        .sum::<f64>()
        / points.iter().map(|p| (p[0] - my).powi(2)).sum::<f64>();
    let worst = points
        .iter()
        .map(|p| (p[1] - (mx + b * (p[0] - my))).abs())
        .fold(0.0, f64::max);
    let cell = scene.grid.cell_size_m()[0];
    assert!(
        worst < 0.6 * cell,
        "the outcrop strays {worst:.1} m from a straight line (a cell is {cell:.1} m; {})",
        keep(&frame, "outcrop")
    );
}

/// Shape morphing against texture morphing (Paper 2, figure 3.3), in a story seen face-on in
/// a section: as the story lifts a fold by 40 m, the limestone's courses rise as far with the
/// layer; as the story's river cuts down, the pattern stays where it was and only what the
/// channel removes is gone.
#[test]
fn a_storys_fold_carries_the_pattern_and_its_river_cuts_it() {
    use geosketch::section::SectionView;
    let scene = scene_from_json(
        r##"{"geosketch": 1, "grid": {"columns": [200, 8], "size": [1000.0, 200.0, 400.0]},
        "materials": [{"name": "base", "color": "#9db8c8", "pattern": "none"},
                      {"name": "lime", "color": "#d9d4c0", "lithology": "limestone"},
                      {"name": "sand", "color": "#e8c87a", "pattern": "none"}],
        "events": [{"kind": "layer", "thickness": 100, "material": "base"},
                   {"kind": "layer", "thickness": 120, "material": "lime"},
                   {"kind": "fold", "sections": [{"from": [0, 100], "to": [1000, 100],
                     "curve": [[0, 40], [1000, 40]]}]},
                   {"kind": "river", "path": [[500, -50], [500, 250]], "width": 150,
                    "depth": 60, "fill": "sand"}],
        "stories": [{"name": "fold, then river", "shots": [
            {"seconds": 2, "keys": [{"at": 0, "events": [{"event": 2, "amplitude": 0}]},
                                    {"at": 2, "events": [{"event": 2, "amplitude": 1}]}]},
            {"seconds": 2, "keys": [{"at": 0, "events": [{"event": 3, "growth": 0.3}]},
                                    {"at": 2, "events": [{"event": 3, "growth": 1}]}]}]}]}"##,
    )
    .unwrap();
    let story = &scene.stories[0];
    let section = SectionView::across([0.0, 100.0], [1000.0, 100.0], scene.grid.size_m).unwrap();
    let frame_at = |t: f64| {
        let mut settings = RenderSettings::new(
            1000,
            400,
            Camera::preset(Preset::Oblique, scene.grid.size_m, 1.0),
        );
        settings.section = Some(section);
        settings.style.patterns = true;
        settings.supersample = 1;
        render(&story.at(&scene, t).scene, &settings)
    };
    let same = |a: [u8; 3], b: [u8; 3]| distance(a, b) < 10.0;
    let (flat, flat_view) = frame_at(0.0);
    let (folded, folded_view) = frame_at(2.0);
    // The mean lightness of each row of pixels over a band of the face clear of the river:
    // the pattern's courses make it rise and fall with height.
    let profile = |frame: &Frame, view: &Drawing| -> (Vec<f64>, [u32; 2]) {
        let left = view.project([60.0, 100.0, 150.0]).unwrap()[0] as u32;
        let right = view.project([360.0, 100.0, 150.0]).unwrap()[0] as u32;
        let rows = (0..frame.height)
            .map(|y| {
                (left..right)
                    .map(|x| {
                        let p = frame.pixel(x, y);
                        luminance([p[0], p[1], p[2]])
                    })
                    .sum::<f64>()
                    / f64::from(right - left)
            })
            .collect();
        let y = |z: f64| view.project([200.0, 100.0, z]).unwrap()[1] as u32;
        (rows, [y(210.0), y(110.0)])
    };
    let (a, lime_rows) = profile(&flat, &flat_view);
    let (b, _) = profile(&folded, &folded_view);
    let misfit = |shift: i64| -> f64 {
        let rows = lime_rows[0]..lime_rows[1];
        rows.clone()
            .map(|y| (a[y as usize] - b[(i64::from(y) + shift) as usize]).abs())
            .sum::<f64>()
            / rows.len() as f64
    };
    let best = (-60..=60)
        .min_by(|&s, &t| misfit(s).total_cmp(&misfit(t)))
        .unwrap();
    let lift = folded_view.project([200.0, 100.0, 190.0]).unwrap()[1]
        - folded_view.project([200.0, 100.0, 150.0]).unwrap()[1];
    let image = keep(&folded, "story-fold-pattern");
    assert!(
        (best as f64 - lift).abs() <= 1.0 && misfit(best) < 0.25 * misfit(0),
        "the pattern rose {best} px with the layer's {lift:.1} px (misfit {:.2} there, {:.2} unmoved; {image})",
        misfit(best),
        misfit(0)
    );
    // The river cuts from 18 m deep to 60 m deep at its middle (the top at 260 m).
    let (shallow, shallow_view) = frame_at(2.0 + 1e-9);
    let (deep, deep_view) = frame_at(4.0);
    let pair = |x: f64, z: f64| {
        (
            pixel_at(&shallow, &shallow_view, [x, 100.0, z]),
            pixel_at(&deep, &deep_view, [x, 100.0, z]),
        )
    };
    let kept: Vec<[f64; 2]> = (0..40)
        .flat_map(|i| (0..8).map(move |k| [30.0 + 24.0 * f64::from(i), 150.0 + 5.0 * f64::from(k)]))
        .collect();
    let unchanged = kept.iter().filter(|p| {
        let (a, b) = pair(p[0], p[1]);
        same(a, b)
    });
    let image = keep(&deep, "story-river-cut");
    assert_eq!(
        unchanged.count(),
        kept.len(),
        "below the deepest cut the pattern is where it was ({image})"
    );
    // Between the two channel floors, at the middle: limestone before, the channel's sand
    // after.
    let sand = [0xe8, 0xc8, 0x7a];
    let cut: Vec<(f64, f64)> = (0..4)
        .flat_map(|i| {
            (0..4).map(move |k| (485.0 + 10.0 * f64::from(i), 212.0 + 5.0 * f64::from(k)))
        })
        .collect();
    let removed = cut
        .iter()
        .filter(|&&(x, z)| {
            let (a, b) = pair(x, z);
            distance(a, sand) > 40.0 && distance(b, sand) < 40.0
        })
        .count();
    assert_eq!(
        removed,
        cut.len(),
        "where the channel deepened the sand fills it ({image})"
    );
}
