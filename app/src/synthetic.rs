//! A sketched scene made up for measuring file sizes: strokes drawn as a pen draws them
//! (120 samples a second, on a screen of half-point resolution, with the pressure a
//! digitiser reports) and stored as the app stores them (`geosketch_input::map_curve`:
//! simplified and smoothed), as rivers and areas on a block of 1 x 1 km.

use geosketch_core::event::{Area, AreaParams, Layer, River, RiverParams};
use geosketch_core::stroke::Stroke;
use geosketch_core::{EventKind, MaterialId, Scene};
use geosketch_input::{Face, Hit, PenPoint, PenStroke, PointerKind};

/// Metres per screen point of the map view the strokes are drawn in.
const METRES_PER_POINT: f64 = 1.25;

/// A small deterministic generator (xorshift64*), so that every run measures the same scene.
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn between(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// A scene of `events` events (a base layer, then rivers and areas in turn) drawn with the
/// pen, the same for the same `seed`.
pub fn sketched_scene(events: usize, seed: u64) -> Scene {
    let mut scene = Scene::blank();
    let mut noise = Noise(seed.max(1));
    scene.push(
        None,
        EventKind::Layer(Layer {
            thickness_m: 40.0,
            material: MaterialId(0),
        }),
    );
    for k in 1..events {
        let closed = k % 2 == 0;
        let stroke = pen_stroke(&mut noise, closed);
        let points = geosketch_input::map_curve(&stroke, closed);
        let kind = if closed {
            EventKind::Area(Area {
                contour: Stroke::new(points),
                params: AreaParams {
                    height_m: 20.0,
                    material: Some(MaterialId(1)),
                    fill: None,
                },
            })
        } else {
            EventKind::River(River {
                paths: vec![Stroke::new(points)],
                params: RiverParams {
                    width_m: 30.0,
                    depth_m: 6.0,
                    fill: Some(MaterialId(2)),
                },
            })
        };
        scene.push(None, kind);
    }
    scene
}

/// The map point under a point of the view: the map seen from above, turned a little, as
/// picking through a camera gives it (no round numbers).
fn to_map(p: [f64; 2]) -> [f64; 2] {
    let (sin, cos) = 0.07f64.sin_cos();
    let s = METRES_PER_POINT * 1.003;
    [
        12.3 + s * (cos * p[0] - sin * p[1]),
        -7.9 + s * (sin * p[0] + cos * p[1]),
    ]
}

/// A stroke of five seconds across the map view: a wandering line, or a loop.
fn pen_stroke(noise: &mut Noise, closed: bool) -> PenStroke {
    let size_pt = 1000.0 / METRES_PER_POINT;
    let centre = [
        noise.between(0.3, 0.7) * size_pt,
        noise.between(0.3, 0.7) * size_pt,
    ];
    let waves: Vec<(f64, f64, f64)> = (0..4)
        .map(|_| {
            (
                noise.between(4.0, 30.0),
                noise.between(2.0, 11.0),
                noise.between(0.0, std::f64::consts::TAU),
            )
        })
        .collect();
    let n = 600;
    let mut points = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 / (n - 1) as f64;
        let wobble: f64 = waves
            .iter()
            .map(|(a, f, p)| a * (std::f64::consts::TAU * f * t + p).sin())
            .sum();
        let pos = if closed {
            let angle = std::f64::consts::TAU * t;
            let r = 0.18 * size_pt + wobble;
            [centre[0] + r * angle.cos(), centre[1] + r * angle.sin()]
        } else {
            [0.05 * size_pt + 0.9 * size_pt * t, centre[1] + 3.0 * wobble]
        };
        // The digitiser's resolution: half a point.
        let pos = pos.map(|v| (v * 2.0).round() / 2.0);
        let pressure = (0.55
            + 0.25 * (std::f64::consts::TAU * 1.3 * t).sin()
            + 0.02 * noise.between(-1.0, 1.0)) as f32;
        let pressure = (pressure.clamp(0.0, 1.0) * 1024.0).round() / 1024.0;
        points.push(PenPoint {
            pos,
            hit: Some(Hit {
                face: Face::Top,
                pos: to_map(pos),
            }),
            pressure: Some(pressure),
            t_ms: i as f64 * 1000.0 / 120.0,
        });
    }
    PenStroke {
        pointer: 1,
        kind: PointerKind::Pen,
        points,
        measured_pressure: true,
        lifted_at: None,
    }
}
