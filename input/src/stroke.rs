//! Building strokes from samples: dedupe, jitter filtering and pressure as samples arrive,
//! without allocating per sample; simplification for storage and recognition.

use geosketch_core::geometry::segment_distance;

use crate::filter::{OneEuro, PressureFilter, PressureSettings};
use crate::sample::{Hit, PointerKind, Sample};

/// Finds where a screen point lands on the block (the app ray casts; replay maps the view).
pub trait Surface {
    /// The hit of a screen point, or `None` when it misses the block.
    fn hit(&self, pos_in_screen: [f64; 2]) -> Option<Hit>;
}

/// How samples become stroke points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrokeSettings {
    /// Samples closer than this to the last kept one are dropped (points).
    pub dedupe_pt: f64,
    /// The jitter filter for pens and mice.
    pub filter: OneEuro,
    /// The pressure pipeline.
    pub pressure: PressureSettings,
}

impl Default for StrokeSettings {
    fn default() -> Self {
        Self {
            dedupe_pt: 0.5,
            filter: OneEuro::PEN,
            pressure: PressureSettings::default(),
        }
    }
}

/// One point of a stroke.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PenPoint {
    /// Filtered position on the screen, points.
    pub pos: [f64; 2],
    /// Where it lands on the block.
    pub hit: Option<Hit>,
    /// Pressure after the pressure pipeline (`None`: the device gave none and simulation is off).
    pub pressure: Option<f32>,
    /// Time, milliseconds.
    pub t_ms: f64,
}

/// A finished stroke.
#[derive(Clone, Debug, PartialEq)]
pub struct PenStroke {
    /// The pointer that drew it.
    pub pointer: u64,
    /// Its kind.
    pub kind: PointerKind,
    /// The points, in drawing order.
    pub points: Vec<PenPoint>,
    /// True when the device reported pressure (the pressures are not simulated).
    pub measured_pressure: bool,
    /// Where the pen lifted, as the device reported it: the jitter filter lags behind a fast
    /// pen, so the last point may fall short of it (`None` for strokes not built from
    /// samples).
    pub lifted_at: Option<[f64; 2]>,
}

#[cfg(test)]
impl PenStroke {
    /// A pen stroke through screen `points`, `ms_per_point` apart, every point on `face` at the
    /// same position in face coordinates (a map view at one metre per point), for tests.
    pub(crate) fn drawn(
        points: &[[f64; 2]],
        ms_per_point: f64,
        face: Option<crate::sample::Face>,
        pressure: Option<f32>,
    ) -> PenStroke {
        PenStroke {
            pointer: 1,
            kind: PointerKind::Pen,
            points: points
                .iter()
                .enumerate()
                .map(|(k, &pos)| PenPoint {
                    pos,
                    hit: face.map(|face| Hit { face, pos }),
                    pressure,
                    t_ms: k as f64 * ms_per_point,
                })
                .collect(),
            measured_pressure: pressure.is_some(),
            lifted_at: None,
        }
    }
}

impl PenStroke {
    /// Time from the first to the last point, milliseconds.
    pub fn duration_ms(&self) -> f64 {
        match (self.points.first(), self.points.last()) {
            (Some(a), Some(b)) => b.t_ms - a.t_ms,
            _ => 0.0,
        }
    }
}

/// Turns the samples of one pointer into a stroke as they arrive.
#[derive(Clone, Debug)]
pub struct StrokeBuilder {
    settings: StrokeSettings,
    filter: OneEuro,
    pressure: PressureFilter,
    points: Vec<PenPoint>,
    last_raw: Option<[f64; 2]>,
    pointer: u64,
    kind: PointerKind,
    measured: bool,
}

/// Points reserved per stroke, so that ordinary strokes never reallocate while drawn.
const RESERVED_POINTS: usize = 4096;

impl StrokeBuilder {
    /// A builder with these settings.
    pub fn new(settings: StrokeSettings) -> Self {
        Self {
            settings,
            filter: settings.filter,
            pressure: PressureFilter::new(settings.pressure),
            points: Vec::with_capacity(RESERVED_POINTS),
            last_raw: None,
            pointer: 0,
            kind: PointerKind::Pen,
            measured: false,
        }
    }

    /// The settings.
    pub fn settings(&self) -> &StrokeSettings {
        &self.settings
    }

    /// Changes the settings from the next stroke on (a stroke in progress keeps its own).
    pub fn set_settings(&mut self, settings: StrokeSettings) {
        self.settings = settings;
    }

    /// Starts a stroke at a down sample.
    pub fn begin(&mut self, sample: &Sample, surface: Option<&dyn Surface>) {
        self.filter = self.settings.filter;
        self.filter.reset();
        self.pressure = PressureFilter::new(self.settings.pressure);
        self.points.clear();
        if self.points.capacity() < RESERVED_POINTS {
            self.points.reserve(RESERVED_POINTS);
        }
        self.last_raw = None;
        self.pointer = sample.pointer;
        self.kind = sample.kind;
        self.measured = false;
        self.add(sample, surface, true);
    }

    /// Adds a move sample; returns whether it was kept.
    pub fn push(&mut self, sample: &Sample, surface: Option<&dyn Surface>) -> bool {
        self.add(sample, surface, false)
    }

    /// Ends the stroke with an up sample (always kept) and returns it.
    pub fn finish(&mut self, sample: &Sample, surface: Option<&dyn Surface>) -> PenStroke {
        let kept = self.add(sample, surface, true);
        PenStroke {
            pointer: self.pointer,
            kind: self.kind,
            points: std::mem::take(&mut self.points),
            measured_pressure: self.measured,
            lifted_at: kept.then_some(sample.pos),
        }
    }

    /// The points so far (for ink and the live preview).
    pub fn points(&self) -> &[PenPoint] {
        &self.points
    }

    fn add(&mut self, sample: &Sample, surface: Option<&dyn Surface>, keep: bool) -> bool {
        let raw = sample.pos;
        if !(raw[0].is_finite() && raw[1].is_finite() && sample.t_ms.is_finite()) {
            return false;
        }
        if !keep
            && let Some(last) = self.last_raw
            && (raw[0] - last[0]).hypot(raw[1] - last[1]) < self.settings.dedupe_pt
        {
            return false;
        }
        self.last_raw = Some(raw);
        let pos = self.filter.filter(raw, sample.t_ms);
        let speed = match self.points.last() {
            Some(p) if sample.t_ms > p.t_ms => {
                (pos[0] - p.pos[0]).hypot(pos[1] - p.pos[1]) / ((sample.t_ms - p.t_ms) / 1000.0)
            }
            _ => 0.0,
        };
        let raw_pressure = sample.pressure.filter(|p| p.is_finite());
        self.measured |= raw_pressure.is_some();
        let pressure = self.pressure.filter(raw_pressure, speed);
        let hit = match surface {
            Some(s) => s.hit(pos),
            None => sample.hit,
        };
        self.points.push(PenPoint {
            pos,
            hit,
            pressure,
            t_ms: sample.t_ms,
        });
        true
    }
}

/// Ramer-Douglas-Peucker simplification: the indices of the points kept so that no dropped
/// point is farther than `epsilon` from the simplified polyline. Keeps both ends.
pub fn simplify(points: &[[f64; 2]], epsilon: f64) -> Vec<usize> {
    let n = points.len();
    if n <= 2 {
        return (0..n).collect();
    }
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut stack = vec![(0usize, n - 1)];
    while let Some((a, b)) = stack.pop() {
        let (mut far, mut far_d) = (a, -1.0f64);
        for k in a + 1..b {
            let d = segment_distance(points[k], points[a], points[b]);
            if d > far_d {
                far_d = d;
                far = k;
            }
        }
        if far_d > epsilon {
            keep[far] = true;
            stack.push((a, far));
            stack.push((far, b));
        }
    }
    (0..n).filter(|&k| keep[k]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sample::Phase;

    fn sample(x: f64, t: f64, phase: Phase) -> Sample {
        Sample {
            pos: [x, 10.0],
            hit: None,
            pressure: Some(0.6),
            tilt: None,
            t_ms: t,
            pointer: 1,
            kind: PointerKind::Pen,
            phase,
        }
    }

    #[test]
    fn dedupes_but_keeps_the_ends() {
        let mut b = StrokeBuilder::new(StrokeSettings::default());
        b.begin(&sample(0.0, 0.0, Phase::Down), None);
        assert!(!b.push(&sample(0.1, 4.0, Phase::Move), None));
        assert!(b.push(&sample(5.0, 8.0, Phase::Move), None));
        let s = b.finish(&sample(5.1, 12.0, Phase::Up), None);
        assert_eq!(s.points.len(), 3);
        assert!(s.measured_pressure);
        assert_eq!(s.duration_ms(), 12.0);
    }

    #[test]
    fn nan_samples_are_ignored() {
        let mut b = StrokeBuilder::new(StrokeSettings::default());
        b.begin(&sample(0.0, 0.0, Phase::Down), None);
        assert!(!b.push(&sample(f64::NAN, 4.0, Phase::Move), None));
        let mut nan_pressure = sample(9.0, 8.0, Phase::Move);
        nan_pressure.pressure = Some(f32::NAN);
        assert!(b.push(&nan_pressure, None));
        assert!(
            b.points()
                .iter()
                .all(|p| p.pressure.is_some_and(f32::is_finite))
        );
    }

    #[test]
    fn simplification_keeps_corners() {
        let pts: Vec<[f64; 2]> = (0..=10)
            .map(|k| [f64::from(k), 0.0])
            .chain((1..=10).map(|k| [10.0, f64::from(k)]))
            .collect();
        let kept = simplify(&pts, 0.1);
        assert_eq!(kept, vec![0, 10, 20]);
    }
}
