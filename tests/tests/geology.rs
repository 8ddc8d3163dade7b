//! The geology of faults and compaction, property-tested (Paper C; the fault and compaction
//! issue): the foot wall does not move; the hanging wall keeps its vertical thicknesses and is
//! offset by the slip along the surface; layers younger than a fault are not cut; zero slip
//! changes nothing; compaction conserves solid thickness, never thickens under more burial,
//! follows Athy's law, and (irreversibly) does not re-inflate under erosion.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use geosketch_core::column::with_bottoms;
use geosketch_core::compaction::{Athy, Compaction, CompactionMode, default_athy};
use geosketch_core::event::{EventKind, Fault, Layer};
use geosketch_core::fault::FaultSurface;
use geosketch_core::stroke::Stroke;
use geosketch_core::{Grid, Interval, Lithology, MaterialId, Model, Scene};
use geosketch_tests::materials;
use proptest::prelude::*;

const SIZE: [f64; 3] = [1000.0, 1000.0, 600.0];

fn grid() -> Grid {
    Grid {
        columns: [48, 48],
        size_m: SIZE,
    }
}

/// Constant layers of these thicknesses, materials alternating sand and shale.
fn layer_cake(thicknesses: &[f64]) -> Scene {
    let mut scene = Scene::new(grid(), materials());
    for (k, &t) in thicknesses.iter().enumerate() {
        scene.push(
            None,
            EventKind::Layer(Layer {
                thickness_m: t,
                material: MaterialId(if k % 2 == 0 { 0 } else { 1 }),
            }),
        );
    }
    scene
}

fn fault(z0: f64, slope: f64, bend: f64, slip: [f64; 2], taper: bool) -> Fault {
    // A trace west to east through the middle; south is to the right. A profile that drops
    // `slope` per metre southwards and bends by `bend` (listric when positive).
    let profile = (-10..=10)
        .map(|k| {
            let d = f64::from(k) * 100.0;
            [d, z0 - slope * d + bend * d * d / 1000.0]
        })
        .collect::<Vec<_>>();
    // Keep z increasing away from the dip... any function of d is a valid height field.
    Fault {
        trace: Stroke::from_xy(&[[0.0, 500.0], [1000.0, 500.0]]),
        profile,
        slip_m: slip,
        taper,
    }
}

fn layer_at(column: &[Interval], z: f32) -> Option<u32> {
    with_bottoms(column)
        .find(|(b, iv)| *b <= z && z < iv.top)
        .map(|(_, iv)| iv.event)
}

fn top(column: &[Interval]) -> f32 {
    column.last().map_or(0.0, |iv| iv.top)
}

fn arb_cake() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(10.0f64..60.0, 2..6)
}

fn arb_fault() -> impl Strategy<Value = Fault> {
    (
        50.0f64..300.0,
        prop_oneof![0.3f64..3.0, -3.0f64..-0.3],
        -0.3f64..0.3,
        (-120.0f64..120.0, -120.0f64..120.0),
        any::<bool>(),
    )
        .prop_map(|(z0, slope, bend, (sx, sy), taper)| fault(z0, slope, bend, [sx, sy], taper))
}

/// The source column the model takes a destination's hanging wall from, and the point
/// `p - V` itself.
fn source(grid: &Grid, surface: &FaultSurface, i: u32, j: u32) -> (u32, u32, [f64; 2]) {
    let p = grid.column_center(i, j);
    let (_, s) = surface.coordinates(p);
    let w = surface.taper_at(s);
    let v = surface.slip();
    let [dx, dy] = grid.cell_size_m();
    let q = [p[0] - v[0] * w, p[1] - v[1] * w];
    let clamp = |x: f64, n: u32| ((x.floor().max(0.0)) as u32).min(n - 1);
    (
        clamp(q[0] / dx, grid.columns[0]),
        clamp(q[1] / dy, grid.columns[1]),
        q,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Below the fault surface every column is as it was; above it, the column is the source
    /// column's hanging wall moved along the surface: the same layers with the same vertical
    /// thicknesses, offset by the throw f(p) - f(p - V) (the heave being the slip V).
    #[test]
    fn the_foot_wall_stays_and_the_hanging_wall_moves_along_the_surface(cake in arb_cake(), f in arb_fault()) {
        let before = Model::new(layer_cake(&cake)).unwrap();
        let mut scene = layer_cake(&cake);
        scene.push(None, EventKind::Fault(f.clone()));
        let after = Model::new(scene).unwrap();
        let surface = FaultSurface::new(&f);
        let g = grid();
        let [nx, ny] = g.columns;
        for j in 0..ny {
            for i in 0..nx {
                let (old, new) = (before.column(i, j), after.column(i, j));
                let f_p = surface.elevation(g.column_center(i, j)) as f32;
                let surface_here = f_p.min(top(old));
                // The foot wall.
                for (b, iv) in with_bottoms(old) {
                    let z = (b + iv.top.min(surface_here)) / 2.0;
                    if z < surface_here - 0.01 && iv.top.min(surface_here) - b > 0.02 {
                        prop_assert_eq!(layer_at(new, z), Some(iv.event), "foot wall of ({}, {}) at {}", i, j, z);
                    }
                }
                // The hanging wall: horizons of the source above its surface, shifted.
                let (qi, qj, q) = source(&g, &surface, i, j);
                let src = before.column(qi, qj);
                let f_q = surface.elevation(q) as f32;
                let shift = surface_here - f_q;
                for (b, iv) in with_bottoms(src) {
                    if b >= f_q && iv.top - b > 0.02 {
                        let z = (b + iv.top) / 2.0 + shift;
                        if z > 0.01 {
                            prop_assert_eq!(layer_at(new, z), Some(iv.event), "hanging wall of ({}, {}) at {}", i, j, z);
                        }
                        // Thickness preserved: the same layer from just above its moved
                        // bottom to just below its moved top. The model takes the surface
                        // between column centres bilinearly, which cuts the corner at each
                        // vertex of the profile by up to a quarter of a cell times the change of
                        // slope there: 20.8 m / 4 x 0.06 = 0.31 m at the strongest bend drawn.
                        if b > f_q + 0.5 && b + shift > 0.5 && iv.top - b > 1.5 {
                            for z in [b + shift + 0.45, iv.top + shift - 0.45] {
                                prop_assert_eq!(layer_at(new, z), Some(iv.event), "moved interval of ({}, {}) at {}", i, j, z);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Layers deposited after the fault are not cut: they drape the offset surface with their
    /// full thickness everywhere.
    #[test]
    fn younger_layers_drape_the_fault(cake in arb_cake(), f in arb_fault(), younger in prop::collection::vec(5.0f64..30.0, 1..3)) {
        let mut scene = layer_cake(&cake);
        scene.push(None, EventKind::Fault(f));
        let mut uids = Vec::new();
        for &t in &younger {
            uids.push(scene.push(None, EventKind::Layer(Layer { thickness_m: t, material: MaterialId(3) })));
        }
        let model = Model::new(scene).unwrap();
        let [nx, ny] = grid().columns;
        for j in 0..ny {
            for i in 0..nx {
                let column = model.column(i, j);
                let n = column.len();
                prop_assert!(n >= younger.len());
                for (k, &t) in younger.iter().enumerate() {
                    let at = n - younger.len() + k;
                    let bottom = if at == 0 { 0.0 } else { column[at - 1].top };
                    prop_assert_eq!(column[at].event, uids[k].0);
                    prop_assert!((f64::from(column[at].top - bottom) - t).abs() < 1e-3);
                }
            }
        }
    }

    /// A fault with no slip changes nothing; a tapered fault changes nothing beyond the ends
    /// of its trace.
    #[test]
    fn zero_slip_changes_nothing(cake in arb_cake(), f in arb_fault()) {
        let plain = Model::new(layer_cake(&cake)).unwrap();
        let mut still = f.clone();
        still.slip_m = [0.0, 0.0];
        let mut scene = layer_cake(&cake);
        scene.push(None, EventKind::Fault(still));
        let faulted = Model::new(scene).unwrap();
        let [nx, ny] = grid().columns;
        for j in 0..ny {
            for i in 0..nx {
                let (a, b) = (plain.column(i, j), faulted.column(i, j));
                prop_assert_eq!(a.len(), b.len());
                for (x, y) in a.iter().zip(b) {
                    prop_assert!(x.event == y.event && (x.top - y.top).abs() < 1e-3);
                }
            }
        }
    }
}

#[test]
fn a_tapered_fault_dies_out_at_its_ends() {
    let cake = [40.0, 30.0, 50.0];
    let plain = Model::new(layer_cake(&cake)).unwrap();
    let mut f = fault(150.0, 1.0, 0.0, [0.0, -80.0], true);
    f.trace = Stroke::from_xy(&[[300.0, 500.0], [700.0, 500.0]]);
    let mut scene = layer_cake(&cake);
    scene.push(None, EventKind::Fault(f));
    let faulted = Model::new(scene).unwrap();
    let g = grid();
    let (mut same, mut moved) = (0, 0);
    for j in 0..48 {
        for i in 0..48 {
            let x = g.column_center(i, j)[0];
            let equal = plain.column(i, j) == faulted.column(i, j);
            if !(300.0..=700.0).contains(&x) {
                assert!(equal, "column ({i}, {j}) beyond the trace changed");
                same += 1;
            } else if !equal {
                moved += 1;
            }
        }
    }
    assert!(same > 0 && moved > 0);
}

#[test]
fn reverse_faults_repeat_the_section_and_normal_faults_leave_a_scarp() {
    let cake = [40.0, 40.0, 40.0];
    // Dipping south at 45 degrees from 200 m at the trace: the hanging wall is to the south.
    // Reverse: moves north (up the dip) by 60 m, throw +60.
    let mut scene = layer_cake(&cake);
    scene.push(
        None,
        EventKind::Fault(fault(100.0, 1.0, 0.0, [0.0, 60.0], false)),
    );
    let model = Model::new(scene).unwrap();
    let surface = FaultSurface::new(&fault(100.0, 1.0, 0.0, [0.0, 60.0], false));
    assert_eq!(surface.summary().kind.name(), "reverse");
    assert!((surface.summary().throw_m - 60.0).abs() < 1e-9);
    // Where the fault is at about 60 m, 40 m south of the trace: the foot wall's first layer
    // and part of the second, then the hanging wall's section raised by the throw.
    let g = grid();
    let (i, j) = g.column_containing(500.0, 460.0).unwrap();
    let column = model.column(i, j);
    let events: Vec<u32> = column.iter().map(|iv| iv.event).collect();
    assert_eq!(events, vec![0, 1, 0, 1, 2], "{column:?}");
    let (_, _, q) = source(&g, &surface, i, j);
    let throw = surface.elevation(g.column_center(i, j)) - surface.elevation(q);
    assert!(
        (f64::from(top(column)) - (120.0 + throw)).abs() < 0.01,
        "{column:?} {throw}"
    );
    assert!((throw - 60.0).abs() < 1e-6);
    // Normal: moves south by 60, the block drops 60; a scarp where the footwall is exposed.
    let mut scene = layer_cake(&cake);
    scene.push(
        None,
        EventKind::Fault(fault(100.0, 1.0, 0.0, [0.0, -60.0], false)),
    );
    let model = Model::new(scene).unwrap();
    let north = top(model.column_at(500.0, 700.0).unwrap());
    let south = top(model.column_at(500.0, 200.0).unwrap());
    assert!(
        (north - 120.0).abs() < 1e-3 && (south - 60.0).abs() < 0.01,
        "{north} {south}"
    );
}

fn athy(l: Lithology) -> Athy {
    default_athy(l).and_then(Athy::from_pair).unwrap()
}

/// Solid thickness of an interval `t` thick with its top at depth `z`.
fn solid_at(a: Athy, t: f64, z: f64) -> f64 {
    t - a.phi0 / a.c_per_m * (-a.c_per_m * z).exp() * (1.0 - (-a.c_per_m * t).exp())
}

fn compacted(mut scene: Scene, mode: CompactionMode, strength: f64) -> Scene {
    scene.compaction = Some(Compaction { strength, mode });
    scene
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// With strength 1, every interval keeps its solid thickness (within 0.1 %), and more
    /// burial never makes an interval thicker.
    #[test]
    fn compaction_conserves_solids_and_burial_only_thins(
        cake in prop::collection::vec(20.0f64..300.0, 1..6),
        extra in 10.0f64..500.0,
        elastic in any::<bool>(),
    ) {
        let mode = if elastic { CompactionMode::Elastic } else { CompactionMode::Irreversible };
        let sketched = Model::new(layer_cake(&cake)).unwrap();
        let model = Model::new(compacted(layer_cake(&cake), mode, 1.0)).unwrap();
        let (a, b) = (sketched.column(10, 10), model.column(10, 10));
        prop_assert_eq!(a.len(), b.len());
        let lith = |k: usize| if k.is_multiple_of(2) { Lithology::Sandstone } else { Lithology::Shale };
        let top_now = f64::from(top(b));
        // Tops are stored in `f32`: a thickness read back from two of them is off by up to an
        // ulp of each (1.2e-4 m a kilometre up).
        let slack = |height: f32| 1e-4 + 2.0 * f64::from(f32::EPSILON) * f64::from(height);
        for (k, ((a0, ia), (b0, ib))) in with_bottoms(a).zip(with_bottoms(b)).enumerate() {
            let t0 = f64::from(ia.top - a0);
            let t = f64::from(ib.top - b0);
            let z = top_now - f64::from(ib.top);
            let law = athy(lith(k));
            let (s0, s) = (law.solid(t0), solid_at(law, t, z));
            prop_assert!((s - s0).abs() <= 1e-3 * s0 + 1e-3, "layer {}: solid {} vs {}", k, s, s0);
            prop_assert!(t <= t0 + slack(ia.top), "layer {}: {} thicker than {}", k, t, t0);
        }
        // One more layer on top: nothing below gets thicker.
        let mut deeper = layer_cake(&cake);
        deeper.push(None, EventKind::Layer(Layer { thickness_m: extra, material: MaterialId(3) }));
        let deeper = Model::new(compacted(deeper, mode, 1.0)).unwrap();
        let c = deeper.column(10, 10);
        for ((b0, ib), (c0, ic)) in with_bottoms(b).zip(with_bottoms(c)) {
            prop_assert!(f64::from(ic.top - c0) <= f64::from(ib.top - b0) + slack(ic.top));
        }
    }
}

#[test]
fn athy_numbers_on_a_single_layer_column() {
    // 100 m of shale (or sandstone) under 2 km of crystalline rock, which does not compact.
    for (lithology, expected) in [(Lithology::Shale, 49.7), (Lithology::Sandstone, 72.0)] {
        let mut scene = Scene::new(
            Grid {
                columns: [4, 4],
                size_m: [100.0, 100.0, 3000.0],
            },
            materials(),
        );
        scene.materials[0].lithology = lithology;
        scene.materials[1].lithology = Lithology::Crystalline;
        for (t, m) in [(100.0, 0), (2000.0, 1)] {
            scene.push(
                None,
                EventKind::Layer(Layer {
                    thickness_m: t,
                    material: MaterialId(m),
                }),
            );
        }
        let model = Model::new(compacted(scene, CompactionMode::Irreversible, 1.0)).unwrap();
        let column = model.column(1, 1);
        assert!(
            (f64::from(column[0].top) - expected).abs() < 0.05,
            "{lithology:?}: {column:?}"
        );
        assert!((f64::from(column[1].top - column[0].top) - 2000.0).abs() < 1e-3);
    }
}

#[test]
fn erosion_does_not_reinflate_unless_elastic() {
    // 100 m of shale under 1000 m of sand, then most of the sand eroded by a basin far wider
    // than the box (nearly uniform inside it).
    let build = |erode: bool, mode| {
        let grid = Grid {
            columns: [8, 8],
            size_m: [100.0, 100.0, 2000.0],
        };
        let model = Model::new(geosketch_tests::buried_then_eroded(grid, erode, mode)).unwrap();
        f64::from(model.column(4, 4)[0].top)
    };
    let buried = build(false, CompactionMode::Irreversible);
    let kept = build(true, CompactionMode::Irreversible);
    assert!(
        (kept - buried).abs() < 1e-3,
        "irreversible: {buried} then {kept}"
    );
    let elastic_buried = build(false, CompactionMode::Elastic);
    let rebounded = build(true, CompactionMode::Elastic);
    assert!((elastic_buried - buried).abs() < 1e-6);
    assert!(
        rebounded > elastic_buried + 5.0,
        "elastic: {elastic_buried} then {rebounded}"
    );
}

#[test]
fn compaction_strength_exaggerates_the_change() {
    let scene = layer_cake(&[200.0, 200.0, 200.0]);
    let off = Model::new(compacted(scene.clone(), CompactionMode::Irreversible, 0.0)).unwrap();
    let one = Model::new(compacted(scene.clone(), CompactionMode::Irreversible, 1.0)).unwrap();
    let two = Model::new(compacted(scene.clone(), CompactionMode::Irreversible, 2.0)).unwrap();
    let sketched = Model::new(scene).unwrap();
    let t = |m: &Model| f64::from(m.column(3, 3)[0].top);
    assert_eq!(t(&off), t(&sketched));
    let (d1, d2) = (t(&sketched) - t(&one), t(&sketched) - t(&two));
    // Twice the change per layer (a little less in all: each layer then lies shallower).
    assert!(d1 > 1.0 && d2 > 1.8 * d1 && d2 < 2.0 * d1, "{d1} {d2}");
}

#[test]
fn moving_the_slip_updates_only_where_the_fault_displaces_and_matches_a_full_evaluation() {
    let mut scene = layer_cake(&[40.0, 30.0, 50.0]);
    scene.grid.columns = [128, 128];
    scene.push(
        None,
        EventKind::Fault(fault(60.0, 1.5, 0.0, [0.0, -30.0], false)),
    );
    scene.push(
        None,
        EventKind::Layer(Layer {
            thickness_m: 10.0,
            material: MaterialId(3),
        }),
    );
    let mut model = Model::new(scene.clone()).unwrap();
    for slip in [-35.0, -10.0, 0.0, 25.0, -50.0] {
        let index = scene.events.len() - 2;
        if let EventKind::Fault(f) = &mut scene.events[index].kind {
            f.slip_m = [0.0, slip];
        }
        let stats = model.update(scene.clone()).unwrap();
        let full = Model::new(scene.clone()).unwrap();
        for j in 0..128 {
            for i in 0..128 {
                assert_eq!(
                    model.column(i, j),
                    full.column(i, j),
                    "slip {slip} at ({i}, {j})"
                );
            }
        }
        // North of the trace the surface is far above the 120 m of layers: nothing moves.
        assert!(
            stats.evaluated_tiles < stats.total_tiles,
            "slip {slip}: {} of {} tiles",
            stats.evaluated_tiles,
            stats.total_tiles
        );
    }
}
