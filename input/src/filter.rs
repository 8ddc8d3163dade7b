//! Filters for samples as they arrive: the One Euro jitter filter, and the pressure pipeline
//! (clamp, dead zone, curve, smoothing, or pressure simulated from speed).

use serde::{Deserialize, Serialize};

/// A low-pass filter whose cutoff rises with speed (Casiez, Roussel and Vogel, CHI 2012): slow
/// movements are smoothed hard (no jitter), fast ones lightly (no lag).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneEuro {
    /// Cutoff at rest, Hz.
    pub min_cutoff_hz: f64,
    /// How much the cutoff rises per unit of speed (per point per second).
    pub beta: f64,
    /// Cutoff for the speed estimate, Hz.
    pub d_cutoff_hz: f64,
    state: Option<OneEuroState>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct OneEuroState {
    x: [f64; 2],
    dx: [f64; 2],
    t_ms: f64,
}

fn alpha(cutoff_hz: f64, dt_s: f64) -> f64 {
    let tau = 1.0 / (2.0 * std::f64::consts::PI * cutoff_hz);
    1.0 / (1.0 + tau / dt_s)
}

impl OneEuro {
    /// Defaults for a pen drawing: `min_cutoff 1.5 Hz`, `beta 0.01`, `d_cutoff 1 Hz`.
    pub const PEN: OneEuro = OneEuro::new(1.5, 0.01, 1.0);

    /// A filter with these parameters.
    pub const fn new(min_cutoff_hz: f64, beta: f64, d_cutoff_hz: f64) -> Self {
        Self {
            min_cutoff_hz,
            beta,
            d_cutoff_hz,
            state: None,
        }
    }

    /// Forgets the past (a new stroke).
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Filters a position at time `t_ms`.
    pub fn filter(&mut self, x: [f64; 2], t_ms: f64) -> [f64; 2] {
        let Some(s) = self.state else {
            self.state = Some(OneEuroState {
                x,
                dx: [0.0; 2],
                t_ms,
            });
            return x;
        };
        // Samples at the same instant (a burst) still move the filter a little.
        let dt_s = ((t_ms - s.t_ms) / 1000.0).max(1e-4);
        let a_d = alpha(self.d_cutoff_hz, dt_s);
        let mut out = [0.0; 2];
        let mut dx = [0.0; 2];
        for k in 0..2 {
            let raw_dx = (x[k] - s.x[k]) / dt_s;
            dx[k] = s.dx[k] + a_d * (raw_dx - s.dx[k]);
        }
        let speed = dx[0].hypot(dx[1]);
        let a = alpha(self.min_cutoff_hz + self.beta * speed, dt_s);
        for k in 0..2 {
            out[k] = s.x[k] + a * (x[k] - s.x[k]);
        }
        self.state = Some(OneEuroState { x: out, dx, t_ms });
        out
    }
}

/// How raw pen pressure becomes the pressure the model uses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PressureSettings {
    /// Raw pressure below this counts as none (the pen resting on the glass).
    pub dead_zone: f32,
    /// The curve `p^gamma` after the dead zone: below 1 softer, above 1 firmer.
    pub gamma: f32,
    /// Exponential smoothing weight of each new sample, `0..=1` (1: no smoothing).
    pub smoothing: f32,
    /// Simulate pressure from speed when the device reports none (faster: lighter).
    pub simulate: bool,
    /// Speed in points per second at which simulated pressure is lightest.
    pub fast_pt_per_s: f32,
}

impl Default for PressureSettings {
    fn default() -> Self {
        Self {
            dead_zone: 0.02,
            gamma: 1.0,
            smoothing: 0.3,
            simulate: true,
            fast_pt_per_s: 2000.0,
        }
    }
}

/// The pressure curves offered to the user: how hard one presses for a given pressure.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum PressureCurve {
    /// A light touch goes far (`p^0.6`): for a firm pen or a light hand.
    Soft,
    /// As the pen measures it.
    #[default]
    Linear,
    /// Only a firm press gives much (`p^1.7`): for a soft pen or a heavy hand.
    Firm,
}

impl PressureCurve {
    /// Every curve, softest first.
    pub const ALL: [PressureCurve; 3] = [
        PressureCurve::Soft,
        PressureCurve::Linear,
        PressureCurve::Firm,
    ];

    /// The exponent of [`PressureSettings::gamma`] the curve stands for.
    pub fn gamma(self) -> f32 {
        match self {
            PressureCurve::Soft => 0.6,
            PressureCurve::Linear => 1.0,
            PressureCurve::Firm => 1.7,
        }
    }

    /// Its name in the UI.
    pub fn name(self) -> &'static str {
        match self {
            PressureCurve::Soft => "Soft",
            PressureCurve::Linear => "Linear",
            PressureCurve::Firm => "Firm",
        }
    }
}

/// The neutral pressure ([`geosketch_core::NEUTRAL_PRESSURE`]) in the pen pipeline's `f32`:
/// what a sample without pressure stands for (nominal depth or height).
pub const NEUTRAL_PRESSURE: f32 = geosketch_core::NEUTRAL_PRESSURE as f32;

impl PressureSettings {
    /// Raw pressure through the clamp, dead zone and curve (no smoothing).
    pub fn shape(&self, raw: f32) -> f32 {
        let p = if raw.is_finite() {
            raw.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let dz = self.dead_zone.clamp(0.0, 0.99);
        let p = ((p - dz) / (1.0 - dz)).max(0.0);
        let gamma = if self.gamma.is_finite() && self.gamma > 0.0 {
            self.gamma
        } else {
            1.0
        };
        p.powf(gamma)
    }

    /// Simulated pressure for a sample moving at `speed_pt_per_s`: the neutral pressure at
    /// rest, down to a quarter at full speed and beyond.
    pub fn simulated(&self, speed_pt_per_s: f64) -> f32 {
        let fast = f64::from(self.fast_pt_per_s.max(1.0));
        let s = (speed_pt_per_s / fast).clamp(0.0, 1.0) as f32;
        NEUTRAL_PRESSURE * (1.0 - 0.75 * s)
    }
}

/// The pressure of one stroke as samples arrive: shaped, smoothed, or simulated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PressureFilter {
    settings: PressureSettings,
    smoothed: Option<f32>,
}

impl PressureFilter {
    /// A filter with these settings.
    pub fn new(settings: PressureSettings) -> Self {
        Self {
            settings,
            smoothed: None,
        }
    }

    /// Forgets the past (a new stroke).
    pub fn reset(&mut self) {
        self.smoothed = None;
    }

    /// The pressure of a sample, or `None` when the device gives none and simulation is off.
    pub fn filter(&mut self, raw: Option<f32>, speed_pt_per_s: f64) -> Option<f32> {
        let target = match raw {
            Some(r) => self.settings.shape(r),
            None if self.settings.simulate => self.settings.simulated(speed_pt_per_s),
            None => return None,
        };
        let w = self.settings.smoothing.clamp(0.01, 1.0);
        let p = match self.smoothed {
            None => target,
            Some(prev) => prev + w * (target - prev),
        };
        self.smoothed = Some(p);
        Some(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_euro_smooths_jitter_at_rest_and_follows_fast_moves() {
        let mut f = OneEuro::PEN;
        let mut worst = 0.0f64;
        for k in 0..200 {
            let jitter = if k % 2 == 0 { 0.8 } else { -0.8 };
            let out = f.filter([100.0 + jitter, 50.0], f64::from(k) * 4.0);
            if k > 20 {
                worst = worst.max((out[0] - 100.0).abs());
            }
        }
        assert!(worst < 0.3, "jitter {worst}");
        // A fast move: the lag stays small relative to the distance covered.
        let mut f = OneEuro::PEN;
        let mut out = [0.0; 2];
        for k in 0..100 {
            out = f.filter([f64::from(k) * 10.0, 0.0], f64::from(k) * 4.0);
        }
        assert!(990.0 - out[0] < 60.0, "lag {}", 990.0 - out[0]);
    }

    #[test]
    fn pressure_is_clamped_and_dead_zone_applies() {
        let s = PressureSettings::default();
        assert_eq!(s.shape(0.01), 0.0);
        assert_eq!(s.shape(1.7), 1.0);
        assert_eq!(s.shape(f32::NAN), 0.0);
        assert!((s.shape(0.51) - 0.5).abs() < 1e-6);
        let firm = PressureSettings { gamma: 2.0, ..s };
        assert!(firm.shape(0.51) < 0.3);
    }

    #[test]
    fn a_softer_curve_gives_more_for_the_same_press_and_all_keep_the_ends() {
        let shaped = |c: PressureCurve, p: f32| {
            PressureSettings {
                gamma: c.gamma(),
                ..PressureSettings::default()
            }
            .shape(p)
        };
        for k in 1..20 {
            let p = k as f32 / 20.0 + 0.01;
            let [soft, linear, firm] = PressureCurve::ALL.map(|c| shaped(c, p));
            assert!(
                soft > linear && linear > firm,
                "{p}: {soft} {linear} {firm}"
            );
        }
        for c in PressureCurve::ALL {
            assert_eq!(shaped(c, 0.0), 0.0);
            assert_eq!(shaped(c, 1.0), 1.0);
        }
    }

    #[test]
    fn simulated_pressure_falls_with_speed_and_can_be_off() {
        let s = PressureSettings::default();
        assert_eq!(s.simulated(0.0), NEUTRAL_PRESSURE);
        assert!(s.simulated(1000.0) < s.simulated(100.0));
        let mut f = PressureFilter::new(PressureSettings {
            simulate: false,
            ..s
        });
        assert_eq!(f.filter(None, 10.0), None);
        let mut f = PressureFilter::new(PressureSettings {
            smoothing: 1.0,
            ..s
        });
        assert_eq!(f.filter(None, 0.0), Some(NEUTRAL_PRESSURE));
    }
}
