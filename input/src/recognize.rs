//! Naming the gesture of a finished stroke from its shape on the screen: tap, long press,
//! straight line, open curve, closed curve or scribble, each with a score, best first.

use crate::sample::{Face, PointerKind};
use crate::stroke::{PenStroke, simplify};

/// The shape of a stroke.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Gesture {
    /// A short touch in one place.
    Tap,
    /// A touch held in one place.
    LongPress,
    /// A straight line.
    Straight,
    /// An open curve.
    Open,
    /// A closed curve: its end comes back to its start.
    Closed,
    /// A quick back-and-forth scribble (delete what is under it).
    Scribble,
}

/// Thresholds of the recogniser, in screen points and milliseconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecognizerSettings {
    /// Largest movement of a tap with a pen or a mouse.
    pub tap_slop_pt: f64,
    /// Largest movement of a tap with a finger.
    pub touch_tap_slop_pt: f64,
    /// Longest tap.
    pub tap_ms: f64,
    /// Shortest long press.
    pub long_press_ms: f64,
    /// A curve is closed when its end comes back to within this fraction of its size (bounding
    /// box diagonal) of its start.
    pub closed_gap: f64,
    /// A turn sharper than this (radians) is a reversal.
    pub reversal_rad: f64,
    /// Reversals a scribble needs.
    pub scribble_reversals: usize,
    /// Ink per size (path length over bounding box diagonal) a scribble needs.
    pub scribble_density: f64,
    /// Largest deviation from the chord, as a fraction of the length, of a straight line.
    pub straight_deviation: f64,
}

impl Default for RecognizerSettings {
    fn default() -> Self {
        Self {
            tap_slop_pt: 6.0,
            touch_tap_slop_pt: 10.0,
            tap_ms: 350.0,
            long_press_ms: 500.0,
            closed_gap: 0.15,
            reversal_rad: 140f64.to_radians(),
            scribble_reversals: 5,
            scribble_density: 3.0,
            straight_deviation: 0.03,
        }
    }
}

/// Measurements of a stroke the scores are made of.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Features {
    /// Path length, points.
    pub length_pt: f64,
    /// Bounding box diagonal, points.
    pub diagonal_pt: f64,
    /// Largest distance from the first point, points.
    pub reach_pt: f64,
    /// Duration, milliseconds.
    pub duration_ms: f64,
    /// How close the end comes back to the start: the smallest distance from the start of a
    /// point in the last quarter of the stroke (tolerant of overshoot), over the diagonal.
    pub closure: f64,
    /// The same smallest distance over the stroke's length: the share of its outline left
    /// open. Unlike `closure` it does not grow for shapes started at a corner, whose box is
    /// small for their outline, and it keeps a horseshoe (a fifth or more left open) apart
    /// from a shape whose pen lifted just short of its start.
    pub gap_of_length: f64,
    /// Total absolute turning of the simplified stroke, radians.
    pub turning_rad: f64,
    /// Net signed turning, radians: about a full turn for a loop, whatever its wiggles.
    pub winding_rad: f64,
    /// Sharp reversals of the simplified stroke.
    pub reversals: usize,
    /// Largest distance from the chord between the ends, over the length.
    pub deviation: f64,
    /// The face most points hit, and the fraction of points that hit it.
    pub face: Option<(Face, f64)>,
}

/// The recogniser's answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Recognition {
    /// The best gesture.
    pub gesture: Gesture,
    /// Every gesture with a score in `0..=1`, best first.
    pub ranked: Vec<(Gesture, f32)>,
    /// The measurements.
    pub features: Features,
}

/// Measures a stroke.
pub fn features(stroke: &PenStroke) -> Features {
    let pts: Vec<[f64; 2]> = stroke.points.iter().map(|p| p.pos).collect();
    let Some(&first) = pts.first() else {
        return Features::default();
    };
    let mut length = 0.0;
    let (mut lo, mut hi) = (first, first);
    let mut reach = 0.0f64;
    for w in pts.windows(2) {
        length += (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
    }
    for p in &pts {
        lo = [lo[0].min(p[0]), lo[1].min(p[1])];
        hi = [hi[0].max(p[0]), hi[1].max(p[1])];
        reach = reach.max((p[0] - first[0]).hypot(p[1] - first[1]));
    }
    let diagonal = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
    let tail_start = pts.len() * 3 / 4;
    // The stroke's last quarter, and where the pen lifted (the filtered end lags behind a
    // fast pen; the first point is where it came down).
    let gap = pts[tail_start.min(pts.len() - 1)..]
        .iter()
        .chain(&stroke.lifted_at)
        .map(|p| (p[0] - first[0]).hypot(p[1] - first[1]))
        .fold(f64::INFINITY, f64::min);
    let closure = if diagonal > 0.0 { gap / diagonal } else { 0.0 };
    let gap_of_length = if length > 0.0 { gap / length } else { 0.0 };
    // Turning on the lightly simplified stroke (jitter does not count, arcs keep most of
    // their turn); sharp reversals on the strongly simplified one.
    let turning_of = |eps: f64| {
        let kept = simplify(&pts, eps);
        let simple: Vec<[f64; 2]> = kept.iter().map(|&k| pts[k]).collect();
        let (mut turning, mut winding) = (0.0, 0.0);
        let mut sharp = 0;
        for w in simple.windows(3) {
            let a = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
            let b = [w[2][0] - w[1][0], w[2][1] - w[1][1]];
            let turn = (a[0] * b[1] - a[1] * b[0]).atan2(a[0] * b[0] + a[1] * b[1]);
            turning += turn.abs();
            winding += turn;
            if turn.abs() > RecognizerSettings::default().reversal_rad {
                sharp += 1;
            }
        }
        (turning, winding, sharp)
    };
    let (turning, winding, _) = turning_of((0.004 * diagonal).max(1.0));
    let (_, _, sharp) = turning_of((0.015 * diagonal).max(2.0));
    // Back-and-forth along the stroke's main direction, with hysteresis: rounded reversals
    // of a fast scribble count too.
    let reversals = sharp.max(axis_reversals(&pts));
    let last = *pts.last().unwrap_or(&first);
    let deviation = if length > 0.0 {
        pts.iter()
            .map(|&p| geosketch_core::geometry::segment_distance(p, first, last))
            .fold(0.0, f64::max)
            / length
    } else {
        0.0
    };
    // The face most points land on.
    let mut counts: Vec<(Face, usize)> = Vec::new();
    for p in &stroke.points {
        if let Some(h) = p.hit {
            match counts.iter_mut().find(|(f, _)| *f == h.face) {
                Some(c) => c.1 += 1,
                None => counts.push((h.face, 1)),
            }
        }
    }
    let face = counts
        .iter()
        .max_by_key(|(_, n)| *n)
        .map(|&(f, n)| (f, n as f64 / stroke.points.len() as f64));
    Features {
        length_pt: length,
        diagonal_pt: diagonal,
        reach_pt: reach,
        duration_ms: stroke.duration_ms(),
        closure,
        gap_of_length,
        turning_rad: turning,
        winding_rad: winding,
        reversals,
        deviation,
        face,
    }
}

/// How often the stroke turns back along its principal axis, counting a turn only when it
/// retreats by a quarter of the stroke's extent along that axis.
fn axis_reversals(pts: &[[f64; 2]]) -> usize {
    let n = pts.len() as f64;
    if pts.len() < 3 {
        return 0;
    }
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0] / n, y + p[1] / n));
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p[0] - mx, p[1] - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    // Along the direction of largest spread (the principal eigenvector of the covariance) and
    // across it: a scribble that drifts as it goes back and forth spreads most along the drift.
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let along = |a: f64| {
        let (ux, uy) = (a.cos(), a.sin());
        let s: Vec<f64> = pts
            .iter()
            .map(|p| (p[0] - mx) * ux + (p[1] - my) * uy)
            .collect();
        turn_backs(&s)
    };
    along(angle).max(along(angle + std::f64::consts::FRAC_PI_2))
}

/// Turn-backs of a signal that retreat by a quarter of its range.
fn turn_backs(s: &[f64]) -> usize {
    let (lo, hi) = s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let h = 0.25 * (hi - lo);
    if h <= 0.0 {
        return 0;
    }
    let mut count = 0;
    let mut extreme = s[0];
    let mut rising: Option<bool> = None;
    for &v in &s[1..] {
        match rising {
            None => {
                if (v - extreme).abs() > h {
                    rising = Some(v > extreme);
                    extreme = v;
                }
            }
            Some(true) => {
                if v > extreme {
                    extreme = v;
                } else if extreme - v > h {
                    count += 1;
                    rising = Some(false);
                    extreme = v;
                }
            }
            Some(false) => {
                if v < extreme {
                    extreme = v;
                } else if v - extreme > h {
                    count += 1;
                    rising = Some(true);
                    extreme = v;
                }
            }
        }
    }
    count
}

/// A ramp from 0 at `zero` to 1 at `one` (either direction).
fn ramp(x: f64, zero: f64, one: f64) -> f64 {
    ((x - zero) / (one - zero)).clamp(0.0, 1.0)
}

/// Names the gesture of a finished stroke.
pub fn recognize(stroke: &PenStroke, settings: &RecognizerSettings) -> Recognition {
    let f = features(stroke);
    let slop = if stroke.kind == PointerKind::Touch {
        settings.touch_tap_slop_pt
    } else {
        settings.tap_slop_pt
    };
    let still = ramp(f.reach_pt, 2.0 * slop, slop);
    let tap = still * ramp(f.duration_ms, settings.long_press_ms, settings.tap_ms);
    let long_press = still * ramp(f.duration_ms, settings.tap_ms, settings.long_press_ms);
    let moving = 1.0 - still;
    // Closed: the end returns to the start and the stroke turned most of a full turn (a U
    // whose ends are close is not a loop); or, with a wider gap, it turned nearly a full turn
    // but not so much more that it is a spiral.
    let pi = std::f64::consts::PI;
    let w = f.winding_rad.abs();
    let tight = ramp(
        f.closure,
        settings.closed_gap * 1.6,
        settings.closed_gap * 0.7,
    ) * ramp(w, pi, 1.5 * pi);
    let wide = ramp(
        f.closure,
        settings.closed_gap * 3.0,
        settings.closed_gap * 2.0,
    ) * ramp(w, 1.45 * pi, 1.7 * pi)
        * ramp(w, 2.7 * pi, 2.45 * pi);
    // Or, measured against its length, little of the outline is left open and it turned
    // well past a U: a shape started at a corner turns at its other corners only, so a
    // triangle whose pen lifts short of its apex winds 240 degrees. A horseshoe river leaves a
    // fifth of its length open or more.
    let short = ramp(
        f.gap_of_length,
        settings.closed_gap * 1.1,
        settings.closed_gap * 0.87,
    ) * ramp(w, 1.05 * pi, 1.25 * pi)
        * ramp(w, 2.7 * pi, 2.45 * pi);
    let closed = moving * tight.max(wide).max(short) * ramp(f.length_pt, 20.0, 60.0);
    let density = if f.diagonal_pt > 0.0 {
        f.length_pt / f.diagonal_pt
    } else {
        0.0
    };
    let scribble = moving
        * ramp(
            f.reversals as f64,
            (settings.scribble_reversals - 2) as f64,
            settings.scribble_reversals as f64,
        )
        * ramp(
            density,
            settings.scribble_density * 0.7,
            settings.scribble_density,
        );
    let straight = moving
        * ramp(
            f.deviation,
            settings.straight_deviation * 2.5,
            settings.straight_deviation,
        )
        * (1.0 - closed)
        * (1.0 - scribble);
    let open = moving * (1.0 - closed) * (1.0 - scribble) * (1.0 - 0.5 * straight);
    let mut ranked: Vec<(Gesture, f32)> = vec![
        (Gesture::Tap, tap as f32),
        (Gesture::LongPress, long_press as f32),
        (Gesture::Closed, closed as f32),
        (Gesture::Scribble, scribble as f32),
        (Gesture::Straight, straight as f32),
        (Gesture::Open, open as f32),
    ];
    ranked.sort_by(|a, b| b.1.total_cmp(&a.1));
    Recognition {
        gesture: ranked[0].0,
        ranked,
        features: f,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stroke(points: &[[f64; 2]], ms_per_point: f64) -> PenStroke {
        PenStroke::drawn(points, ms_per_point, None, None)
    }

    fn circle(n: usize, sweep: f64) -> Vec<[f64; 2]> {
        (0..=n)
            .map(|k| {
                let t = sweep * k as f64 / n as f64;
                [200.0 + 100.0 * t.cos(), 200.0 + 100.0 * t.sin()]
            })
            .collect()
    }

    fn best(points: &[[f64; 2]], ms: f64) -> Gesture {
        recognize(&stroke(points, ms), &RecognizerSettings::default()).gesture
    }

    #[test]
    fn basic_shapes() {
        assert_eq!(
            best(&[[10.0, 10.0], [11.0, 10.5], [10.5, 11.0]], 50.0),
            Gesture::Tap
        );
        assert_eq!(
            best(&[[10.0, 10.0], [11.0, 10.5], [10.5, 11.0]], 400.0),
            Gesture::LongPress
        );
        let line: Vec<[f64; 2]> = (0..50).map(|k| [f64::from(k) * 8.0, 100.0]).collect();
        assert_eq!(best(&line, 8.0), Gesture::Straight);
        assert_eq!(
            best(&circle(80, std::f64::consts::TAU), 8.0),
            Gesture::Closed
        );
        // Overshoot past the start still closes; a half circle does not.
        assert_eq!(
            best(&circle(80, std::f64::consts::TAU * 1.1), 8.0),
            Gesture::Closed
        );
        assert_eq!(best(&circle(80, std::f64::consts::PI), 8.0), Gesture::Open);
        let scribble: Vec<[f64; 2]> = (0..12)
            .flat_map(|k| {
                [
                    [100.0, 100.0 + f64::from(k) * 3.0],
                    [180.0, 102.0 + f64::from(k) * 3.0],
                ]
            })
            .collect();
        assert_eq!(best(&scribble, 10.0), Gesture::Scribble);
    }

    #[test]
    fn a_u_turn_with_close_ends_is_open() {
        // Up, over a tight bend, and down again: the ends are 30 points apart on a 200 point
        // tall stroke, but it turned half a turn, not a full one.
        let mut u: Vec<[f64; 2]> = (0..40)
            .map(|k| [100.0, 100.0 + f64::from(k) * 5.0])
            .collect();
        u.extend((0..=20).map(|k| {
            let t = std::f64::consts::PI * (1.0 - f64::from(k) / 20.0);
            [115.0 + 15.0 * t.cos(), 300.0 + 15.0 * t.sin()]
        }));
        u.extend((0..40).map(|k| [130.0, 300.0 - f64::from(k) * 5.0]));
        assert_ne!(best(&u, 8.0), Gesture::Closed);
    }

    #[test]
    fn empty_and_single_point_strokes_do_not_panic() {
        let r = recognize(&stroke(&[], 1.0), &RecognizerSettings::default());
        assert_eq!(r.ranked.len(), 6);
        let r = recognize(&stroke(&[[1.0, 1.0]], 1.0), &RecognizerSettings::default());
        assert_eq!(r.gesture, Gesture::Tap);
    }

    /// The outline of a triangle from its apex, `share` of the way round (more than 1 runs
    /// past the apex again), `n` points a side.
    fn triangle(share: f64, n: usize) -> Vec<[f64; 2]> {
        let corners = [
            [300.0, 100.0],
            [420.0, 320.0],
            [170.0, 300.0],
            [300.0, 100.0],
        ];
        let all: Vec<[f64; 2]> = corners
            .windows(2)
            .flat_map(|w| {
                (0..n).map(move |k| {
                    let u = k as f64 / n as f64;
                    [
                        w[0][0] + (w[1][0] - w[0][0]) * u,
                        w[0][1] + (w[1][1] - w[0][1]) * u,
                    ]
                })
            })
            .collect();
        let keep = ((all.len() as f64) * share).round() as usize;
        all.iter().cycle().take(keep).copied().collect()
    }

    #[test]
    fn a_shape_started_at_a_corner_is_closed_with_a_gap_or_an_overshoot() {
        // Lifted 2 to 8 % of the way short of the apex, or run up to 5 % past it.
        for share in [0.92, 0.95, 0.98, 1.0, 1.03, 1.05] {
            assert_eq!(best(&triangle(share, 40), 8.0), Gesture::Closed, "{share}");
        }
        // A horseshoe whose ends come within a fifth of its length of each other is a river.
        for sweep_deg in [250.0, 270.0, 290.0] {
            assert_eq!(
                best(&circle(90, f64::to_radians(sweep_deg)), 8.0),
                Gesture::Open,
                "{sweep_deg}"
            );
        }
    }

    /// The jitter filter lags behind a fast pen: the gap is measured to where the pen lifted.
    #[test]
    fn the_gap_is_measured_to_where_the_pen_lifted() {
        let mut drawn = stroke(&triangle(0.97, 40), 8.0);
        let lifted = drawn.points.last().unwrap().pos;
        // A lagging filter left the last points short of the lift.
        let kept = drawn.points.len() * 9 / 10;
        drawn.points.truncate(kept);
        let short = features(&drawn).gap_of_length;
        drawn.lifted_at = Some(lifted);
        let whole = features(&drawn).gap_of_length;
        assert!(whole < short * 0.5, "{whole} against {short}");
    }
}
