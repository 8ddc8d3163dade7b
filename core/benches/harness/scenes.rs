//! The scenes and stories the benchmarks measure, the same for every run and every benchmark
//! (`core`'s and the app's): a synthetic sketch of rivers, areas and sequences on a 1 km box,
//! and three stories played on it.
#![allow(
    clippy::unwrap_used,
    reason = "a benchmark whose setup fails should stop loudly"
)]

use geosketch_core::event::{
    Area, AreaParams, EventKind, Layer, River, RiverParams, Sequence, SequenceTemplate,
};
use geosketch_core::story::{Ease, EventKey, EventValue, Key, Shot, Story};
use geosketch_core::stroke::{Stroke, StrokePoint};
use geosketch_core::{Grid, Material, MaterialId, Rgb, Scene};

/// A small deterministic generator, so every run measures the same scenes.
pub(crate) struct Lcg(pub(crate) u64);

impl Lcg {
    pub(crate) fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// Three sediments and water (index 2), from the app's palette.
pub(crate) fn materials() -> Vec<Material> {
    geosketch_core::material::palette_of(&["sandstone", "shale", "water", "conglomerate"])
}

/// A hand-drawn-looking open curve: a wandering walk of `n` points `step_m` apart.
pub(crate) fn wander(
    rng: &mut Lcg,
    start: [f64; 2],
    heading: f64,
    n: usize,
    step_m: f64,
) -> Stroke {
    let mut p = start;
    let mut h = heading;
    let mut points = Vec::with_capacity(n);
    for _ in 0..n {
        points.push(StrokePoint::with_pressure(p[0], p[1], rng.range(0.3, 0.8)));
        h += rng.range(-0.25, 0.25);
        p = [p[0] + step_m * h.cos(), p[1] + step_m * h.sin()];
    }
    Stroke::new(points)
}

/// A closed blob of `n` points around `centre`.
pub(crate) fn blob(rng: &mut Lcg, centre: [f64; 2], radius: f64, n: usize) -> Stroke {
    let (a, b) = (rng.range(0.05, 0.2), rng.range(0.0, 6.3));
    Stroke::new(
        (0..n)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / n as f64;
                let r = radius * (1.0 + a * (3.0 * t + b).sin());
                StrokePoint::new(centre[0] + r * t.cos(), centre[1] + r * t.sin())
            })
            .collect(),
    )
}

/// A scene of `events` events on a `columns`² grid over a 1000 m box: constant layers,
/// rivers, areas and sequences in rotation.
pub(crate) fn scene(columns: u32, events: usize, seed: u64) -> Scene {
    let mut rng = Lcg(seed);
    let grid = Grid {
        columns: [columns, columns],
        size_m: [1000.0, 1000.0, 400.0],
    };
    let mut s = Scene::new(grid, materials());
    for k in 0..events {
        let kind = match k % 6 {
            0 => EventKind::Layer(Layer {
                thickness_m: rng.range(5.0, 15.0),
                material: MaterialId((k % 2) as u32),
            }),
            1 | 4 => {
                let len = rng.range(150.0, 1100.0);
                let start = [rng.range(0.0, 1000.0), rng.range(0.0, 1000.0)];
                let heading = rng.range(0.0, 6.3);
                EventKind::River(River {
                    paths: vec![wander(&mut rng, start, heading, 60, len / 60.0)],
                    params: RiverParams {
                        width_m: rng.range(30.0, 90.0),
                        depth_m: rng.range(4.0, 12.0),
                        fill: Some(MaterialId(if k % 4 == 1 { 2 } else { 3 })),
                    },
                })
            }
            2 | 5 => {
                let deposit = k % 4 == 2;
                let centre = [rng.range(100.0, 900.0), rng.range(100.0, 900.0)];
                let radius = rng.range(60.0, 220.0);
                let height = rng.range(5.0, 25.0);
                EventKind::Area(Area {
                    contour: blob(&mut rng, centre, radius, 40),
                    params: AreaParams {
                        height_m: if deposit { height } else { -height },
                        material: deposit.then_some(MaterialId(0)),
                        fill: (!deposit).then_some(MaterialId(2)),
                    },
                })
            }
            _ => {
                let start = [rng.range(0.0, 200.0), rng.range(200.0, 800.0)];
                let a = wander(&mut rng, start, 0.0, 40, 20.0);
                let b = wander(&mut rng, [start[0], start[1] + 120.0], 0.1, 40, 20.0);
                EventKind::Sequence(Sequence {
                    keys: vec![a, b],
                    steps: 2,
                    template: SequenceTemplate::River(RiverParams {
                        width_m: 50.0,
                        depth_m: 6.0,
                        fill: Some(MaterialId(0)),
                    }),
                    ramp: vec![Rgb([150, 100, 50]), Rgb([240, 220, 170])],
                })
            }
        };
        s.push(None, kind);
    }
    s
}

/// The stories played on `base` (the 512 x 512, 50-event scene), each with the scene it
/// plays on: a river of the scene meanders 60 m north; a deposit grows from nothing; a fault
/// last among the events opens by 20 m.
pub(crate) fn playback_stories(base: &Scene) -> Vec<(&'static str, Scene, Story)> {
    let two_keys = |name: &str, seconds: f64, a: EventKey, b: EventKey| Story {
        name: name.into(),
        shots: vec![Shot {
            name: String::new(),
            duration_s: seconds,
            keys: vec![
                Key {
                    at_s: 0.0,
                    events: vec![a],
                    ..Key::default()
                },
                Key {
                    at_s: seconds,
                    ease: Ease::Linear,
                    events: vec![b],
                    ..Key::default()
                },
            ],
        }],
    };
    let river = base
        .events
        .iter()
        .find(|e| matches!(e.kind, EventKind::River(_)))
        .unwrap();
    let EventKind::River(r) = &river.kind else {
        unreachable!()
    };
    let moved = Stroke::new(
        r.paths[0]
            .points
            .iter()
            .map(|p| StrokePoint::new(p.x, p.y + 60.0))
            .collect(),
    );
    let meander = two_keys(
        "meander",
        2.0,
        EventKey {
            event: river.uid,
            value: EventValue::Path(r.paths[0].clone()),
        },
        EventKey {
            event: river.uid,
            value: EventValue::Path(moved),
        },
    );
    let deposit = base
        .events
        .iter()
        .find(|e| matches!(&e.kind, EventKind::Area(a) if a.params.height_m > 0.0))
        .unwrap()
        .uid;
    let grow = two_keys(
        "grow",
        2.0,
        EventKey {
            event: deposit,
            value: EventValue::Growth(0.0),
        },
        EventKey {
            event: deposit,
            value: EventValue::Growth(1.0),
        },
    );
    let mut faulted = base.clone();
    let f = faulted.push(None, fault(20.0));
    let open = two_keys(
        "fault",
        1.0,
        EventKey {
            event: f,
            value: EventValue::Slip([0.0, 0.0]),
        },
        EventKey {
            event: f,
            value: EventValue::Slip([0.0, 20.0]),
        },
    );
    vec![
        ("meander", base.clone(), meander),
        ("grow", base.clone(), grow),
        ("fault", faulted, open),
    ]
}

/// A planar normal fault dipping south at 60 degrees through the middle of the 1 km box.
pub(crate) fn fault(slip_y: f64) -> EventKind {
    let k = 60f64.to_radians().tan();
    EventKind::Fault(geosketch_core::event::Fault {
        trace: Stroke::from_xy(&[[0.0, 500.0], [1000.0, 520.0]]),
        profile: vec![[-2000.0, 150.0 + 2000.0 * k], [2000.0, 150.0 - 2000.0 * k]],
        slip_m: [0.0, slip_y],
        taper: false,
    })
}
