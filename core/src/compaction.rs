//! Compaction (Paper C; `docs/design.md`, "Compaction"): sediment loses porosity as it is buried, by Athy's law
//! `phi(z) = phi0 exp(-c z)` with `z` the depth below the sediment surface. Each interval keeps
//! its solid (grain) thickness; its thickness follows from its burial.
//!
//! The events build the columns as sketched (each deposit the thickness it has at the
//! surface); compaction then runs once per column, top down. In the irreversible mode (the
//! default) an interval is compacted for the deepest burial it has reached, so erosion does
//! not re-inflate it; in the elastic mode for its current burial, which decompacts rock under
//! a canyon (Paper C, Figure C.9).
//!
//! The deepest burial is recorded during evaluation, before each erosion: the depth of each
//! slab's top below the sediment surface then, in compacted metres (the slabs above it
//! compacted for their own deepest burials, as the final pass does). A fault's hanging wall
//! starts its record afresh at the fault. The tiled evaluation first keeps only a bound of it
//! and records it where the bound does not settle the result (`column::Burials`).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use serde::{Deserialize, Serialize};

use crate::column::LayerId;
use crate::material::Lithology;

/// Each compacting layer's law, looked up for every slab of every column: keyed by a hash
/// that is two multiplications for a layer's two numbers rather than SipHash's rounds (the
/// keys are the scene's own, so no one chooses them to collide).
pub(crate) type LayerLaws = HashMap<LayerId, Athy, BuildHasherDefault<LayerHasher>>;

/// The hasher of [`LayerLaws`]: multiply-rotate over the words written.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct LayerHasher(u64);

impl LayerHasher {
    fn mix(&mut self, word: u64) {
        self.0 = (self.0.rotate_left(5) ^ word).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
}

impl Hasher for LayerHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.mix(u64::from(b));
        }
    }

    fn write_u16(&mut self, v: u16) {
        self.mix(u64::from(v));
    }

    fn write_u32(&mut self, v: u32) {
        self.mix(u64::from(v));
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

/// The scene's compaction setting.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Compaction {
    /// 0 off, 1 physical, above 1 exaggerated (for teaching): the thickness change is scaled.
    pub strength: f64,
    /// Which burial sets the porosity.
    pub mode: CompactionMode,
}

/// Which burial sets an interval's porosity.
// wire: append only, do not reorder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CompactionMode {
    /// The deepest burial ever reached (compaction is permanent).
    Irreversible,
    /// The current burial.
    Elastic,
}

impl CompactionMode {
    /// The name in scene files.
    pub fn name(self) -> &'static str {
        match self {
            CompactionMode::Irreversible => "irreversible",
            CompactionMode::Elastic => "elastic",
        }
    }

    /// The mode with this name.
    pub fn from_name(name: &str) -> Option<CompactionMode> {
        match name {
            "irreversible" => Some(CompactionMode::Irreversible),
            "elastic" => Some(CompactionMode::Elastic),
            _ => None,
        }
    }
}

/// Athy's parameters of a material: surface porosity and the coefficient per kilometre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Athy {
    /// Porosity at the surface, `0..1`.
    pub phi0: f64,
    /// Coefficient `c`, per metre.
    pub c_per_m: f64,
}

/// The default Athy parameters `[phi0, c per km]` of a lithology (Sclater and Christie 1980
/// for sandstone, shale, siltstone and chalk; limestone and dolomite as in pyBacktrack;
/// conglomerate from pyBacktrack's extended table), or `None` for what does not compact:
/// salt, crystalline rock, water, coal (its compaction does not follow Athy) and the rest.
pub fn default_athy(lithology: Lithology) -> Option<[f64; 2]> {
    match lithology {
        Lithology::Sandstone => Some([0.49, 0.27]),
        Lithology::Shale => Some([0.63, 0.51]),
        Lithology::Siltstone => Some([0.56, 0.39]),
        Lithology::Limestone => Some([0.51, 0.22]),
        Lithology::Dolomite => Some([0.38, 0.50]),
        Lithology::Chalk => Some([0.70, 0.71]),
        Lithology::Conglomerate => Some([0.48, 0.37]),
        _ => None,
    }
}

impl Athy {
    /// From `[phi0, c per km]`; `None` when it does not compact.
    pub fn from_pair(pair: [f64; 2]) -> Option<Athy> {
        let [phi0, c_km] = pair;
        (phi0 > 0.0 && c_km > 0.0).then_some(Athy {
            phi0,
            c_per_m: c_km / 1000.0,
        })
    }

    /// Solid thickness of `thickness` metres of this sediment with its top at the surface.
    pub fn solid(&self, thickness: f64) -> f64 {
        let k = self.phi0 / self.c_per_m;
        thickness - k * (1.0 - (-self.c_per_m * thickness).exp())
    }

    /// Thickness of `solid` metres of grains with the top at depth `z_top` (Newton on
    /// `t - phi0/c e^(-c z) (1 - e^(-c t)) = solid`, which is increasing in `t`).
    pub fn thickness(&self, solid: f64, z_top: f64) -> f64 {
        if solid <= 0.0 {
            return 0.0;
        }
        let (phi0, c) = (self.phi0, self.c_per_m);
        let at_top = (-c * z_top.max(0.0)).exp();
        let k = phi0 / c * at_top;
        let mut t = solid / (1.0 - phi0 * at_top);
        for _ in 0..8 {
            let f = t - k * (1.0 - (-c * t).exp()) - solid;
            let fp = 1.0 - phi0 * at_top * (-c * t).exp();
            let step = f / fp;
            t -= step;
            if step.abs() < 1e-9 * t.max(1.0) {
                break;
            }
        }
        t.max(solid)
    }

    /// The thickness `t0` metres of this sediment, deposited at the surface, has with its top
    /// at depth `z_top`: [`Athy::thickness`] of [`Athy::solid`], solved with fewer
    /// exponentials (what compaction does for every slab of every column).
    ///
    /// In units of `1 / c`, with `x0 = c t0`, the solid is `s = x0 - phi0 (1 - e^-x0)` and
    /// the thickness `x` solves `x - a (1 - e^-x) = s` with `a = phi0 e^(-c z)`, or, with
    /// `b = 1 - a`, `u = s / b` and `r = a / b`, `u = x + r (e^-x - 1 + x)`. Where `u (1 + r)`
    /// is at most 1/50, as it is for a slab of tens of metres, `x` is that equation's series
    /// in `u` to the 9th power (its reversion; see [`SERIES_REACH`]). Elsewhere the series to
    /// the third power starts Halley's steps, which triple the digits each (the equation is
    /// increasing and convex). Where `x0` and `c z` are small, `1 - e^-x0` and `e^(-c z)` are
    /// Taylor series, which need no exponential. A solve waits for the slab above it (its
    /// depth is theirs added up), so what a column costs is the length of that chain: the
    /// series needs one division and no step. Tests hold this within 1e-12 of the Newton
    /// solve, relative.
    #[inline]
    pub fn compacted_thickness(&self, t0: f64, z_top: f64) -> f64 {
        let (phi0, c) = (self.phi0, self.c_per_m);
        // Worked out aside while the chain of the solve waits for the depth.
        let per_c = 1.0 / c;
        let x0 = c * t0;
        let s = x0 - phi0 * one_minus_exp(x0);
        if s <= 0.0 {
            return 0.0;
        }
        let y = c * z_top.max(0.0);
        let a = if y < 0.0625 {
            phi0 - phi0 * one_minus_exp(y)
        } else {
            phi0 * (-y).exp()
        };
        let b = 1.0 - a;
        let per_b = 1.0 / b;
        let u = s * per_b;
        let r = a * per_b;
        if u * (1.0 + r) <= SERIES_REACH {
            return reverted_series(u, r).max(s) * per_c;
        }
        // The root lies between `s` and `u` (the equation is below zero at one, above at
        // the other); the series' guess is kept within them.
        let mut x = (u * (1.0 + u * (-0.5 * r + u * (0.5 * r * r + r / 6.0)))).clamp(s, u);
        for _ in 0..8 {
            let g = one_minus_exp(x);
            let h = x - a * g - s;
            let h1 = 1.0 - a * (1.0 - g);
            let h2 = a * (1.0 - g);
            let step = 2.0 * h * h1 / (2.0 * h1 * h1 - h * h2);
            x -= step;
            // The error left is about the cube of the step's (in units of 1 / c, where the
            // equation's derivatives are below 7): below 1e-14 of `x` after a step of 1e-5.
            if step.abs() <= 1e-5 * x {
                break;
            }
        }
        x.max(s) * per_c
    }
}

/// How far [`reverted_series`] is used: `u (1 + r)` up to this. The first term it leaves out,
/// `c10 u^10`, is below `9.5 (u (1 + r))^9` of `x` for any `r` (`c10 (r) / (1 + r)^9` grows
/// towards 2431/256), so below 5e-15 of it here; for the tables' laws (`r` at most 2.33,
/// chalk at the surface) below 6e-16.
const SERIES_REACH: f64 = 0.02;

/// The root `x` of `u = x + r (e^-x - 1 + x)` as the series `x = u + c2 u^2 + ... + c9 u^9`,
/// the equation reverted (Lagrange's inversion), each `c_n` a polynomial in `r`. Summed by
/// Estrin's scheme, in `r` for the coefficients and in `u` for the series: what the chain of a
/// column's solves waits for is a few multiply-adds deep.
fn reverted_series(u: f64, r: f64) -> f64 {
    let [_, c2, c3, c4, c5, c6, c7, c8, c9] = reversion(r);
    let u2 = u * u;
    let u4 = u2 * u2;
    let low = (1.0 + c2 * u) + (c3 + c4 * u) * u2;
    let high = (c5 + c6 * u) + (c7 + c8 * u) * u2;
    u * (low + (high + c9 * u4) * u4)
}

/// The coefficients `c1` (1) to `c9` of [`reverted_series`] for `r`.
#[inline(always)]
fn reversion(r: f64) -> [f64; 9] {
    let r2 = r * r;
    let r4 = r2 * r2;
    let r6 = r4 * r2;
    let c2 = -0.5 * r;
    let c3 = r * (1.0 / 6.0 + 0.5 * r);
    let c4 = -r * ((1.0 / 24.0 + 5.0 / 12.0 * r) + 5.0 / 8.0 * r2);
    let c5 = r * ((1.0 / 120.0 + 5.0 / 24.0 * r) + (7.0 / 8.0 + 7.0 / 8.0 * r) * r2);
    let c6 = -r
        * ((1.0 / 720.0 + 7.0 / 90.0 * r) + (49.0 / 72.0 + 7.0 / 4.0 * r) * r2 + 21.0 / 16.0 * r4);
    let c7 = r
        * ((1.0 / 5040.0 + 17.0 / 720.0 * r)
            + (137.0 / 360.0 + 15.0 / 8.0 * r) * r2
            + (55.0 / 16.0 + 33.0 / 16.0 * r) * r4);
    let c8 = -r
        * ((1.0 / 40320.0 + 41.0 / 6720.0 * r)
            + (65.0 / 384.0 + 407.0 / 288.0 * r) * r2
            + (605.0 / 128.0 + 429.0 / 64.0 * r) * r4
            + 429.0 / 128.0 * r6);
    let c9 = r
        * ((1.0 / 362_880.0 + 167.0 / 120_960.0 * r)
            + (1529.0 / 24_192.0 + 8657.0 / 10_368.0 * r) * r2
            + (15_587.0 / 3456.0 + 13_013.0 / 1152.0 * r) * r4
            + (5005.0 / 384.0 + 715.0 / 128.0 * r) * r6);
    [1.0, c2, c3, c4, c5, c6, c7, c8, c9]
}

/// `1 - e^-x` for `x >= 0`: its Taylor series to the 9th power below 1/16 (the first term
/// left out is under 1e-17 of the sum there), else from `exp_m1`. The series is summed in
/// pairs of terms and powers of `x^2` (Estrin's scheme), not term by term (Horner's): a
/// chain of four multiply-adds where Horner's has nine, each waiting for the one before.
fn one_minus_exp(x: f64) -> f64 {
    /// `(-1)^k / (k + 1)!` for `k = 0` to 8: `1 - e^-x = x (T0 + T1 x + ... + T8 x^8)`.
    const T: [f64; 9] = [
        1.0,
        -1.0 / 2.0,
        1.0 / 6.0,
        -1.0 / 24.0,
        1.0 / 120.0,
        -1.0 / 720.0,
        1.0 / 5_040.0,
        -1.0 / 40_320.0,
        1.0 / 362_880.0,
    ];
    if x < 0.0625 {
        let x2 = x * x;
        let x4 = x2 * x2;
        let low = (T[0] + T[1] * x) + (T[2] + T[3] * x) * x2;
        let high = (T[4] + T[5] * x) + (T[6] + T[7] * x) * x2 + T[8] * x4;
        (low + high * x4) * x
    } else {
        -(-x).exp_m1()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn athy(l: Lithology) -> Athy {
        default_athy(l).and_then(Athy::from_pair).unwrap()
    }

    #[test]
    fn athy_matches_the_worked_numbers() {
        // 100 m deposited at the surface, then buried with its top at 2 km.
        let shale = athy(Lithology::Shale);
        let t = shale.thickness(shale.solid(100.0), 2000.0);
        assert!((t - 49.7).abs() < 0.05, "{t}");
        let sand = athy(Lithology::Sandstone);
        let t = sand.thickness(sand.solid(100.0), 2000.0);
        assert!((t - 72.0).abs() < 0.05, "{t}");
        // At the surface it is as deposited; deeper is never thicker.
        assert!((shale.thickness(shale.solid(100.0), 0.0) - 100.0).abs() < 1e-6);
        let mut last = f64::INFINITY;
        for z in (0..50).map(|k| f64::from(k) * 100.0) {
            let t = shale.thickness(shale.solid(100.0), z);
            assert!(t <= last + 1e-9);
            last = t;
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 2000, ..Default::default() })]

        /// The solve compaction uses is the Newton solve of the thickness of the solid, to
        /// 1e-12 relative, from millimetres to kilometres, at the surface and kilometres
        /// down, for any law of the tables' range and beyond. The Newton solve itself is no
        /// closer than a few `f64::EPSILON / c` (`1 - e^(-c t)` of a thin slab loses digits);
        /// at the surface, where the thickness is the one deposited, the fast solve is
        /// exact to 1e-14.
        #[test]
        fn the_compacted_thickness_is_the_newton_solve(
            phi0 in 0.05..0.85f64,
            c_per_km in 0.05..1.5f64,
            log_t0 in -3.0..3.7f64,
            z in proptest::prop_oneof![0.0..10.0f64, 0.0..12000.0f64],
        ) {
            let law = Athy { phi0, c_per_m: c_per_km / 1000.0 };
            let t0 = 10f64.powf(log_t0);
            let newton = law.thickness(law.solid(t0), z);
            let fast = law.compacted_thickness(t0, z);
            let rounding = 8.0 * f64::EPSILON / law.c_per_m;
            proptest::prop_assert!(
                (fast - newton).abs() <= 1e-12 * newton + rounding,
                "{t0} m at {z} m: {fast} against {newton}"
            );
            let at_surface = law.compacted_thickness(t0, 0.0);
            proptest::prop_assert!((at_surface - t0).abs() <= 1e-14 * t0, "{t0}: {at_surface}");
        }
    }

    /// The reverted series is the equation's inverse to its last power: put into
    /// `x + r (e^-x - 1 + x)` as a power series in `u`, it gives `u` and nothing else up to
    /// `u^9`, for small, table-like and large `r`.
    #[test]
    fn the_reversion_inverts_the_equation() {
        /// `p q` to the 9th power, both and the product as their coefficients of `u^0` to
        /// `u^9`.
        fn times(p: &[f64; 10], q: &[f64; 10]) -> [f64; 10] {
            let mut out = [0.0; 10];
            for (i, a) in p.iter().enumerate() {
                for (j, b) in q.iter().enumerate().take(10 - i) {
                    out[i + j] += a * b;
                }
            }
            out
        }
        for r in [0.01, 0.3, 1.0, 2.33, 5.7, 40.0] {
            let c = reversion(r);
            // `x (u)`, coefficients of `u^0` to `u^9`.
            let mut x = [0.0; 10];
            x[1..].copy_from_slice(&c);
            // `e^-x - 1 + x` is the sum of `(-x)^k / k!` for `k` from 2.
            let mut power = times(&x, &x);
            let mut factorial = 2.0;
            let mut composed = x;
            for k in 2..=9 {
                let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                for (out, p) in composed.iter_mut().zip(&power) {
                    *out += r * sign * p / factorial;
                }
                power = times(&power, &x);
                factorial *= f64::from(k + 1);
            }
            // Each coefficient is made of terms as large as `(1 + r)^n`: it cancels to
            // rounding against that.
            for (n, &coefficient) in composed.iter().enumerate() {
                let expected = if n == 1 { 1.0 } else { 0.0 };
                let scale = (1.0 + r).powi(n as i32);
                assert!(
                    (coefficient - expected).abs() <= 1e-13 * scale,
                    "r {r}: u^{n} has {coefficient}"
                );
            }
        }
    }

    /// On both sides of where the reverted series gives way to Halley's steps, and far
    /// from it, the solve is the Newton solve: every law of the tables and the extremes of
    /// their range, at the surface and kilometres down, for slabs from a millimetre to
    /// kilometres in small steps.
    #[test]
    fn the_series_and_the_steps_agree_where_they_meet() {
        let mut laws: Vec<Athy> = [Lithology::Sandstone, Lithology::Shale, Lithology::Chalk]
            .into_iter()
            .map(athy)
            .collect();
        for phi0 in [0.05, 0.85] {
            for c_per_km in [0.05, 1.5] {
                laws.push(Athy {
                    phi0,
                    c_per_m: c_per_km / 1000.0,
                });
            }
        }
        let mut by_series = 0;
        for law in &laws {
            for z in [0.0, 30.0, 800.0, 6000.0] {
                for k in 0..=600 {
                    let t0 = 10f64.powf(-3.0 + f64::from(k) / 100.0);
                    let newton = law.thickness(law.solid(t0), z);
                    let fast = law.compacted_thickness(t0, z);
                    let rounding = 8.0 * f64::EPSILON / law.c_per_m;
                    assert!(
                        (fast - newton).abs() <= 1e-12 * newton + rounding,
                        "{law:?}, {t0} m at {z} m: {fast} against {newton}"
                    );
                    let a = law.phi0 * (-law.c_per_m * z).exp();
                    let s = law.c_per_m * law.solid(t0);
                    by_series += usize::from(s / ((1.0 - a) * (1.0 - a)) <= SERIES_REACH);
                }
            }
        }
        // Both ways are taken, each for many of them.
        let all = laws.len() * 4 * 601;
        assert!(
            by_series > all / 10 && by_series < all * 9 / 10,
            "{by_series} of {all}"
        );
    }

    #[test]
    fn the_series_is_the_exponential() {
        for k in 0..=400 {
            let x = f64::from(k) / 400.0 * 0.2;
            let exact = -(-x).exp_m1();
            assert!(
                (one_minus_exp(x) - exact).abs() <= 4.0 * f64::EPSILON * exact,
                "{x}"
            );
        }
    }

    #[test]
    fn what_does_not_compact() {
        for l in [Lithology::Salt, Lithology::Crystalline, Lithology::Water] {
            assert_eq!(default_athy(l), None);
        }
        assert_eq!(Athy::from_pair([0.0, 0.5]), None);
    }
}
