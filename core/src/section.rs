//! Sections (Paper A): vertical planes through a segment of the map, the curves a user draws
//! on them, and the surface over the whole map that those curves make (`docs/design.md`,
//! "Surfaces from sections").
//!
//! A section runs from `from` to `to` (map metres); a point of it is `[s, z]`, `s` the
//! distance along it from `from`, `z` the elevation. A curve on a section is a list of
//! `[s, z]` points with increasing `s`, linear between them; beyond its first and last point
//! its end values hold. The surface `H(x, y)` of one or more curves:
//! - one curve: extruded perpendicular to its section across the map (a map point takes the
//!   curve's value where it projects onto the section's line);
//! - several parallel sections: linear between neighbouring sections along their normal,
//!   constant beyond the outermost;
//! - sections at angles: each section's extrusion, blended with weights `1 / d^2`, `d` the
//!   distance from the map point to that section's segment (Shepard's inverse-distance
//!   weighting over the sections). The surface passes exactly through every curve on its
//!   segment and varies smoothly between them; where segments cross, the surface takes the
//!   mean of their curves there.

use serde::{Deserialize, Serialize};

use std::sync::Arc;

use crate::event::Terrain;
use crate::geometry::point_segment_sq;

/// Sections closer to parallel than this (the sine of the angle between them) are parallel.
const PARALLEL_SIN: f64 = 1e-9;

/// A vertical section through the map.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Section {
    /// Where the section starts (`s = 0`), map metres.
    pub from: [f64; 2],
    /// Where it ends, map metres.
    pub to: [f64; 2],
}

impl Section {
    /// Its length in metres.
    pub fn length_m(&self) -> f64 {
        (self.to[0] - self.from[0]).hypot(self.to[1] - self.from[1])
    }

    /// The unit direction from `from` to `to` (`[1, 0]` for a section of no length).
    pub fn direction(&self) -> [f64; 2] {
        let len = self.length_m();
        if len > 0.0 && len.is_finite() {
            [
                (self.to[0] - self.from[0]) / len,
                (self.to[1] - self.from[1]) / len,
            ]
        } else {
            [1.0, 0.0]
        }
    }

    /// Where a map point lies for the section: `s` along its line (the projection, which may
    /// fall beyond its ends) and the signed distance `n` to its left, walking from `from`.
    pub fn coordinates(&self, p: [f64; 2]) -> (f64, f64) {
        let [dx, dy] = self.direction();
        let (ax, ay) = (p[0] - self.from[0], p[1] - self.from[1]);
        (ax * dx + ay * dy, dx * ay - dy * ax)
    }

    /// The map point at distance `s` along the section's line.
    pub fn point(&self, s: f64) -> [f64; 2] {
        let [dx, dy] = self.direction();
        [self.from[0] + dx * s, self.from[1] + dy * s]
    }

    /// Checks the section: finite ends at least a millimetre apart.
    pub fn check(&self) -> Result<(), String> {
        if !self.from.iter().chain(&self.to).all(|v| v.is_finite()) {
            return Err("a section's ends must be finite numbers".into());
        }
        if self.length_m() < 1e-3 {
            return Err("a section must be at least 1 mm long".into());
        }
        Ok(())
    }
}

/// A curve drawn on a section: `[s, z]` points with increasing `s`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SectionCurve {
    /// The section it is drawn on.
    pub section: Section,
    /// The points, `s` strictly increasing.
    pub curve: Vec<[f64; 2]>,
}

/// Checks a section curve's points: at least one, finite, `s` strictly increasing.
pub fn check_curve(curve: &[[f64; 2]]) -> Result<(), String> {
    if curve.is_empty() {
        return Err("a section curve needs at least one point".into());
    }
    if !curve.iter().flatten().all(|v| v.is_finite()) {
        return Err("a section curve's points must be finite numbers".into());
    }
    if curve.windows(2).any(|w| w[1][0] <= w[0][0]) {
        return Err("a section curve's distances along the section must increase".into());
    }
    Ok(())
}

impl SectionCurve {
    /// Checks the section and the curve: at least one point, finite, `s` strictly increasing.
    pub fn check(&self) -> Result<(), String> {
        self.section.check()?;
        check_curve(&self.curve)
    }

    /// The curve's elevation at distance `s` along its section: linear between points, the
    /// end values beyond the ends.
    pub fn z_at(&self, s: f64) -> f64 {
        let c = &self.curve;
        let (Some(first), Some(last)) = (c.first(), c.last()) else {
            return 0.0;
        };
        if s <= first[0] {
            return first[1];
        }
        if s >= last[0] {
            return last[1];
        }
        // The first point at or beyond `s`; `s` lies inside, so there is one before it.
        let k = c.partition_point(|p| p[0] < s).max(1);
        let (a, b) = (c[k - 1], c[k]);
        a[1] + (b[1] - a[1]) * (s - a[0]) / (b[0] - a[0])
    }

    /// The curve extruded perpendicular to its section: its value at map point `p`.
    pub fn extruded_at(&self, p: [f64; 2]) -> f64 {
        self.z_at(self.section.coordinates(p).0)
    }
}

/// The surface a set of section curves makes over the map (see the module's description).
#[derive(Clone, Debug, PartialEq)]
pub enum SectionSurface {
    /// One curve, extruded.
    Single(SectionCurve),
    /// Parallel sections, sorted by their offset along the common normal from the
    /// `reference` section's line.
    Parallel {
        /// The line offsets are measured from.
        reference: Section,
        /// Each curve with its offset, in increasing offset.
        sorted: Vec<(f64, SectionCurve)>,
    },
    /// Sections at angles, blended by inverse squared distance.
    Blended(Vec<SectionCurve>),
    /// A terrain's ground: not drawn on sections but sampled from an elevation model, and
    /// evaluated as a horizon's surface is.
    Terrain(Arc<Terrain>),
}

impl SectionSurface {
    /// The surface of `curves`; an error names what is wrong with them.
    pub fn new(curves: &[SectionCurve]) -> Result<SectionSurface, String> {
        for c in curves {
            c.check()?;
        }
        let Some(first) = curves.first() else {
            return Err("a surface needs at least one section curve".into());
        };
        if curves.len() == 1 {
            return Ok(SectionSurface::Single(first.clone()));
        }
        let [dx, dy] = first.section.direction();
        let parallel = curves.iter().all(|c| {
            let [ex, ey] = c.section.direction();
            (dx * ey - dy * ex).abs() < PARALLEL_SIN
        });
        if !parallel {
            return Ok(SectionSurface::Blended(curves.to_vec()));
        }
        let mut sorted: Vec<(f64, SectionCurve)> = curves
            .iter()
            .map(|c| (first.section.coordinates(c.section.from).1, c.clone()))
            .collect();
        sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
        if sorted.windows(2).any(|w| w[1].0 - w[0].0 < 1e-3) {
            return Err(
                "two parallel sections lie on one line: draw both curves on one section".into(),
            );
        }
        Ok(SectionSurface::Parallel {
            reference: first.section,
            sorted,
        })
    }

    /// The surface's elevation at map point `p`.
    pub fn height_at(&self, p: [f64; 2]) -> f64 {
        match self {
            SectionSurface::Single(c) => c.extruded_at(p),
            SectionSurface::Terrain(t) => t.height_at(p),
            SectionSurface::Parallel { reference, sorted } => {
                let n = reference.coordinates(p).1;
                let k = sorted.partition_point(|(o, _)| *o < n);
                match k {
                    0 => sorted[0].1.extruded_at(p),
                    k if k == sorted.len() => sorted[k - 1].1.extruded_at(p),
                    k => {
                        let (o0, c0) = &sorted[k - 1];
                        let (o1, c1) = &sorted[k];
                        let t = (n - o0) / (o1 - o0);
                        let (z0, z1) = (c0.extruded_at(p), c1.extruded_at(p));
                        z0 + (z1 - z0) * t
                    }
                }
            }
            SectionSurface::Blended(curves) => {
                let mut on = (0.0, 0usize);
                let (mut sum, mut weights) = (0.0, 0.0);
                for c in curves {
                    let z = c.extruded_at(p);
                    let d2 = point_segment_sq(p, c.section.from, c.section.to).0;
                    if d2 <= 0.0 {
                        on = (on.0 + z, on.1 + 1);
                    } else {
                        sum += z / d2;
                        weights += 1.0 / d2;
                    }
                }
                if on.1 > 0 {
                    on.0 / on.1 as f64
                } else {
                    sum / weights
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A curve of 1 to 6 points with increasing distances (some beyond the section's ends).
    fn arb_curve(section: Section) -> impl Strategy<Value = SectionCurve> {
        prop::collection::vec((1.0f64..300.0, -50.0f64..400.0), 1..=6).prop_map(move |steps| {
            let mut s = -100.0;
            let curve = steps
                .into_iter()
                .map(|(ds, z)| {
                    s += ds;
                    [s, z]
                })
                .collect();
            SectionCurve { section, curve }
        })
    }

    fn arb_section() -> impl Strategy<Value = Section> {
        (
            (0.0f64..1000.0, 0.0f64..1000.0),
            (0.0f64..std::f64::consts::TAU),
            50.0f64..1000.0,
        )
            .prop_map(|((x, y), angle, len)| Section {
                from: [x, y],
                to: [x + len * angle.cos(), y + len * angle.sin()],
            })
    }

    fn near(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn a_curve_holds_its_points_and_its_end_values(c in arb_section().prop_flat_map(arb_curve)) {
            for p in &c.curve {
                prop_assert!(near(c.z_at(p[0]), p[1]));
            }
            let (first, last) = (c.curve[0], c.curve[c.curve.len() - 1]);
            prop_assert_eq!(c.z_at(first[0] - 500.0), first[1]);
            prop_assert_eq!(c.z_at(last[0] + 500.0), last[1]);
            for w in c.curve.windows(2) {
                let z = c.z_at(0.5 * (w[0][0] + w[1][0]));
                prop_assert!(near(z, 0.5 * (w[0][1] + w[1][1])));
            }
        }

        #[test]
        fn one_curve_is_extruded_perpendicular_to_its_section(
            c in arb_section().prop_flat_map(arb_curve),
            s in -200.0f64..1200.0,
            n in -2000.0f64..2000.0,
        ) {
            let surface = SectionSurface::new(std::slice::from_ref(&c)).unwrap();
            let on = c.section.point(s);
            let [dx, dy] = c.section.direction();
            let off = [on[0] - dy * n, on[1] + dx * n];
            prop_assert!(near(surface.height_at(on), c.z_at(s)));
            prop_assert!((surface.height_at(off) - c.z_at(s)).abs() < 1e-6);
        }

        #[test]
        fn parallel_sections_are_joined_linearly_along_their_normal(
            base in arb_section(),
            gaps in prop::collection::vec((20.0f64..400.0, any::<bool>()), 1..=3),
            seeds in prop::collection::vec(arb_curve(Section { from: [0.0, 0.0], to: [1.0, 0.0] }), 4),
            s in 0.0f64..1.0,
        ) {
            // Sections offset along the normal, some drawn the other way round.
            let [dx, dy] = base.direction();
            let normal = [-dy, dx];
            let mut offset = 0.0;
            let mut sections = vec![(0.0, base)];
            for (gap, reversed) in &gaps {
                offset += gap;
                let shift = |p: [f64; 2]| [p[0] + normal[0] * offset, p[1] + normal[1] * offset];
                let (a, b) = (shift(base.from), shift(base.to));
                let section = if *reversed { Section { from: b, to: a } } else { Section { from: a, to: b } };
                sections.push((offset, section));
            }
            let curves: Vec<SectionCurve> = sections
                .iter()
                .zip(&seeds)
                .map(|((_, section), seed)| SectionCurve { section: *section, curve: seed.curve.clone() })
                .collect();
            let surface = SectionSurface::new(&curves).unwrap();
            let parallel = matches!(surface, SectionSurface::Parallel { .. });
            prop_assert!(parallel);
            let along = s * base.length_m();
            let at = |o: f64| {
                let p = base.point(along);
                [p[0] + normal[0] * o, p[1] + normal[1] * o]
            };
            // Through every curve.
            for ((o, _), c) in sections.iter().zip(&curves) {
                let p = at(*o);
                prop_assert!((surface.height_at(p) - c.extruded_at(p)).abs() < 1e-6);
            }
            // Halfway between neighbours, the mean of the two.
            for (k, w) in sections.windows(2).enumerate() {
                let p = at(0.5 * (w[0].0 + w[1].0));
                let mean = 0.5 * (curves[k].extruded_at(p) + curves[k + 1].extruded_at(p));
                prop_assert!((surface.height_at(p) - mean).abs() < 1e-6);
            }
            // Constant beyond the outermost.
            let last = sections.len() - 1;
            prop_assert!((surface.height_at(at(-300.0)) - curves[0].extruded_at(at(-300.0))).abs() < 1e-6);
            prop_assert!((surface.height_at(at(offset + 300.0)) - curves[last].extruded_at(at(offset + 300.0))).abs() < 1e-6);
        }

        #[test]
        fn sections_at_angles_pass_through_every_curve(
            a in arb_section().prop_flat_map(arb_curve),
            b in arb_section().prop_flat_map(arb_curve),
            s in 0.0f64..1.0,
            p in (-200.0f64..1200.0, -200.0f64..1200.0),
        ) {
            let surface = SectionSurface::new(&[a.clone(), b.clone()]).unwrap();
            prop_assume!(matches!(surface, SectionSurface::Blended(_)));
            for (c, other) in [(&a, &b), (&b, &a)] {
                let along = s * c.section.length_m();
                let on = c.section.point(along);
                // Away from the other segment (where the two may disagree).
                if point_segment_sq(on, other.section.from, other.section.to).0 > 1.0 {
                    prop_assert!((surface.height_at(on) - c.z_at(along)).abs() < 1e-6);
                }
            }
            // Elsewhere a weighted mean of the two extrusions.
            let p = [p.0, p.1];
            let (za, zb) = (a.extruded_at(p), b.extruded_at(p));
            let h = surface.height_at(p);
            prop_assert!(h >= za.min(zb) - 1e-9 && h <= za.max(zb) + 1e-9);
        }

        #[test]
        fn garbage_is_refused_not_panicked_on(
            from in prop::array::uniform2(prop_oneof![Just(f64::NAN), -1e9f64..1e9]),
            to in prop::array::uniform2(prop_oneof![Just(f64::INFINITY), -1e9f64..1e9]),
            curve in prop::collection::vec(prop::array::uniform2(prop_oneof![Just(f64::NAN), -1e3f64..1e3]), 0..5),
        ) {
            let c = SectionCurve { section: Section { from, to }, curve };
            if let Ok(surface) = SectionSurface::new(std::slice::from_ref(&c)) {
                prop_assert!(surface.height_at([10.0, 20.0]).is_finite());
            }
        }
    }

    #[test]
    fn degenerate_sets_of_sections_are_refused() {
        assert!(SectionSurface::new(&[]).is_err());
        let s = Section {
            from: [0.0, 500.0],
            to: [1000.0, 500.0],
        };
        let c = SectionCurve {
            section: s,
            curve: vec![[0.0, 10.0], [0.0, 20.0]],
        };
        assert!(
            SectionSurface::new(&[c]).is_err(),
            "distances must increase"
        );
        let flat = SectionCurve {
            section: s,
            curve: vec![[0.0, 10.0]],
        };
        let again = SectionCurve {
            section: Section {
                from: [1000.0, 500.0],
                to: [0.0, 500.0],
            },
            curve: vec![[0.0, 30.0]],
        };
        assert!(
            SectionSurface::new(&[flat, again]).is_err(),
            "two sections on one line"
        );
    }
}
