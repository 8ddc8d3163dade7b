//! The compact encoding of a scene's drawn points (`.gsk`'s `PNTS` section): every stroke on
//! the map, every curve on a section and every fault profile, in the order
//! [`point_lists`] visits them.
//!
//! Positions are quantised to [`POSITION_QUANTUM_M`] (1 mm) and pressures to
//! 1/[`PRESSURE_STEPS`]. Each coordinate (and the pressure) is predicted from the points
//! before it by a difference of order 0 to 3, the order that codes that list shortest (a
//! stroke the app smoothed twice with Chaikin's corner cutting has second differences that
//! stay constant four points at a time, so order 3 leaves mostly zeros; a raw, noisy pen trace
//! does better at order 1 or 2), and only the difference from the prediction is written,
//! zig-zag mapped to an unsigned number and written in 7-bit groups (LEB128). Decoding gives
//! the quantised values exactly, and encoding them again gives the same bytes: what is read
//! back is what was written, and differs from what was drawn by at most half a quantum. The
//! `.gsk` writer deflates the whole when that pays ([`pack`]).
//!
//! The layout (all numbers LEB128, signed ones zig-zag mapped):
//! ```text
//! lists                       how many point lists follow
//! per list:
//!   n                         its points
//!   flags                     bits 0-1 pressures (0: none, 1: every point has one, 2: some do,
//!                             a bitmap follows), bits 2-3 the order of the positions'
//!                             differences, bits 4-5 the pressures'
//!   [bitmap]                  ceil(n / 8) bytes, bit k of byte k / 8: point k has a pressure
//!   x, y residuals            interleaved, one pair per point
//!   pressure residuals        one per point that has a pressure
//! ```

use crate::error::Error;
use crate::event::{Event, EventKind};
use crate::stroke::StrokePoint;

/// The quantum of positions, metres.
pub const POSITION_QUANTUM_M: f64 = 0.001;

/// Quanta per metre. Positions are divided by it when read (not multiplied by the quantum):
/// a correctly rounded division gives the double nearest the decimal, so a position written
/// with up to three decimals (`493.9`) reads back as exactly that number.
const QUANTA_PER_M: f64 = 1000.0;

/// Pressures are stored in this many steps from 0 to 1.
pub const PRESSURE_STEPS: f64 = 1024.0;

/// Positions this far from the origin (in quanta) cannot be stored exactly: 2^50 mm, about
/// 10^12 metres.
const MAX_QUANTA: f64 = (1u64 << 50) as f64;

/// A list of drawn points in a scene.
pub enum PointList<'a> {
    /// A stroke on the map: `[x, y]` and a pressure where it has one.
    Stroke(&'a mut Vec<StrokePoint>),
    /// A curve on a section (`[s, z]`) or a fault's profile (`[d, z]`).
    Curve(&'a mut Vec<[f64; 2]>),
}

impl PointList<'_> {
    fn len(&self) -> usize {
        match self {
            PointList::Stroke(p) => p.len(),
            PointList::Curve(p) => p.len(),
        }
    }
}

/// Every list of drawn points of `events`, in a fixed order: event by event, each kind's
/// lists in the order of its fields.
pub fn point_lists(events: &mut [Event]) -> Vec<PointList<'_>> {
    let mut out = Vec::new();
    for e in events {
        match &mut e.kind {
            EventKind::River(r) => {
                out.extend(r.paths.iter_mut().map(|s| PointList::Stroke(&mut s.points)));
            }
            EventKind::Area(a) => out.push(PointList::Stroke(&mut a.contour.points)),
            EventKind::Sequence(s) => {
                out.extend(s.keys.iter_mut().map(|k| PointList::Stroke(&mut k.points)));
            }
            EventKind::Fault(f) => {
                out.push(PointList::Stroke(&mut f.trace.points));
                out.push(PointList::Curve(&mut f.profile));
            }
            EventKind::Horizon(h) => {
                out.extend(
                    h.sections
                        .iter_mut()
                        .map(|c| PointList::Curve(&mut c.curve)),
                );
            }
            EventKind::Fold(f) => {
                out.extend(
                    f.sections
                        .iter_mut()
                        .map(|c| PointList::Curve(&mut c.curve)),
                );
            }
            EventKind::Layer(_) | EventKind::Sea(_) | EventKind::Terrain(_) => {}
        }
    }
    out
}

/// Takes every drawn point out of `events` (leaving the lists empty) and encodes them.
pub fn take_points(events: &mut [Event]) -> Result<Vec<u8>, Error> {
    let mut lists = point_lists(events);
    let mut out = Vec::new();
    put(&mut out, lists.len() as u64);
    for list in &mut lists {
        put(&mut out, list.len() as u64);
        match list {
            PointList::Stroke(points) => {
                let xy: Vec<[f64; 2]> = points.iter().map(|p| [p.x, p.y]).collect();
                let pressures: Vec<Option<f64>> = points.iter().map(|p| p.pressure).collect();
                write_list(&mut out, &xy, &pressures)?;
                points.clear();
            }
            PointList::Curve(points) => {
                write_list(&mut out, points, &vec![None; points.len()])?;
                points.clear();
            }
        }
    }
    Ok(out)
}

/// Puts the points `bytes` holds back into `events`, whose lists must be empty (as
/// [`take_points`] left them). Damaged bytes give an error, never a panic, and no list larger
/// than the bytes could hold.
pub fn restore_points(events: &mut [Event], bytes: &[u8]) -> Result<(), Error> {
    let mut lists = point_lists(events);
    let mut r = Reader { bytes, at: 0 };
    let count = r.get()?;
    if count != lists.len() as u64 {
        return Err(damaged(format!(
            "PNTS holds {count} point lists; the events have {}",
            lists.len()
        )));
    }
    for (k, list) in lists.iter_mut().enumerate() {
        if list.len() != 0 {
            return Err(damaged(format!("point list {k} is in both SCEN and PNTS")));
        }
        // Each point takes at least two bytes: no list can be longer than what is left.
        let n = r.get()?;
        if n > (r.left() / 2) as u64 {
            return Err(damaged(format!(
                "point list {k} claims {n} points in {} bytes",
                r.left()
            )));
        }
        let n = n as usize;
        let flags = r.byte()?;
        if flags >> 6 != 0 {
            return Err(damaged(format!("point list {k}: flags {flags:#x}")));
        }
        let (mode, order, pressure_order) = (flags & 3, (flags >> 2) & 3, (flags >> 4) & 3);
        let has: Vec<bool> = match mode {
            0 => vec![false; n],
            1 => vec![true; n],
            2 => {
                let bitmap = r.take(n.div_ceil(8))?;
                (0..n)
                    .map(|i| bitmap[i / 8] & (1 << (i % 8)) != 0)
                    .collect()
            }
            _ => return Err(damaged(format!("point list {k}: pressure mode {mode}"))),
        };
        let mut xs = Vec::with_capacity(n);
        let mut ys = Vec::with_capacity(n);
        for _ in 0..n {
            xs.push(next(&mut r, &xs, order)?);
            ys.push(next(&mut r, &ys, order)?);
        }
        let with = has.iter().filter(|h| **h).count();
        let mut ps = Vec::with_capacity(with);
        for _ in 0..with {
            let p = next(&mut r, &ps, pressure_order)?;
            if !(0..=PRESSURE_STEPS as i64).contains(&p) {
                return Err(damaged(format!(
                    "point list {k}: a pressure of {p} / {PRESSURE_STEPS}"
                )));
            }
            ps.push(p);
        }
        let position = |q: i64| -> Result<f64, Error> {
            if (q as f64).abs() >= MAX_QUANTA {
                return Err(damaged("a point lies too far out".into()));
            }
            Ok(q as f64 / QUANTA_PER_M)
        };
        match list {
            PointList::Stroke(points) => {
                let mut pressures = ps.into_iter();
                for ((x, y), h) in xs.into_iter().zip(ys).zip(has) {
                    points.push(StrokePoint {
                        x: position(x)?,
                        y: position(y)?,
                        pressure: if h {
                            pressures.next().map(|p| p as f64 / PRESSURE_STEPS)
                        } else {
                            None
                        },
                    });
                }
            }
            PointList::Curve(points) => {
                if mode != 0 {
                    return Err(damaged(format!(
                        "point list {k} is a curve and has pressures"
                    )));
                }
                for (x, y) in xs.into_iter().zip(ys) {
                    points.push([position(x)?, position(y)?]);
                }
            }
        }
    }
    if r.left() != 0 {
        return Err(damaged(format!(
            "{} bytes follow the last point list",
            r.left()
        )));
    }
    Ok(())
}

/// A packed section inflates to at most this many times its size: deflate itself reaches
/// about 1000, which damaged or hostile bytes could ask for; the writer keeps to the limit,
/// storing what would deflate further than this as it is.
const MAX_INFLATE_RATIO: usize = 32;

/// The bytes of a section, deflated when that is shorter: a method byte (0 stored, 1
/// deflated), then for deflate the length inflated and the deflate stream.
pub fn pack(raw: &[u8]) -> Vec<u8> {
    use std::io::Write as _;
    let mut z = flate2::write::DeflateEncoder::new(Vec::new(), flate2::Compression::best());
    let deflated = z.write_all(raw).and_then(|()| z.finish()).ok();
    match deflated {
        Some(d) if d.len() + 10 < raw.len() && raw.len() <= MAX_INFLATE_RATIO * (d.len() + 1) => {
            let mut out = vec![1];
            put(&mut out, raw.len() as u64);
            out.extend(d);
            out
        }
        _ => {
            let mut out = vec![0];
            out.extend_from_slice(raw);
            out
        }
    }
}

/// What [`pack`] packed, or an error for damaged bytes (never more than
/// `MAX_INFLATE_RATIO` times their size).
pub fn unpack(bytes: &[u8]) -> Result<std::borrow::Cow<'_, [u8]>, Error> {
    use std::io::Read as _;
    let (&method, rest) = bytes
        .split_first()
        .ok_or_else(|| damaged("the section is empty".into()))?;
    match method {
        0 => Ok(std::borrow::Cow::Borrowed(rest)),
        1 => {
            let mut r = Reader { bytes: rest, at: 0 };
            let len = r.get()?;
            let stream = &rest[r.at..];
            if len > (MAX_INFLATE_RATIO * (stream.len() + 1)) as u64 {
                return Err(damaged(format!(
                    "{} deflated bytes claim to hold {len}",
                    stream.len()
                )));
            }
            let len = len as usize;
            let mut out = Vec::with_capacity(len);
            flate2::read::DeflateDecoder::new(stream)
                .take(len as u64 + 1)
                .read_to_end(&mut out)
                .map_err(|e| damaged(format!("they do not inflate: {e}")))?;
            if out.len() != len {
                return Err(damaged(format!(
                    "they inflate to {} bytes, not {len}",
                    out.len()
                )));
            }
            Ok(std::borrow::Cow::Owned(out))
        }
        _ => Err(damaged(format!("packing method {method}"))),
    }
}

/// A position in quanta, or an error for one too far out to store exactly.
fn quantise(v: f64) -> Result<i64, Error> {
    let q = (v * QUANTA_PER_M).round();
    if q.is_finite() && q.abs() < MAX_QUANTA {
        Ok(q as i64)
    } else {
        Err(damaged(format!("a point at {v} m is too far out to store")))
    }
}

/// One list: its flags, its bitmap, its positions' and its pressures' residuals.
fn write_list(out: &mut Vec<u8>, xy: &[[f64; 2]], pressures: &[Option<f64>]) -> Result<(), Error> {
    let xs = xy
        .iter()
        .map(|p| quantise(p[0]))
        .collect::<Result<Vec<_>, _>>()?;
    let ys = xy
        .iter()
        .map(|p| quantise(p[1]))
        .collect::<Result<Vec<_>, _>>()?;
    let mut ps = Vec::new();
    for p in pressures.iter().flatten() {
        if !(p.is_finite() && (0.0..=1.0).contains(p)) {
            return Err(damaged(format!("a pressure of {p} cannot be stored")));
        }
        ps.push((p * PRESSURE_STEPS).round() as i64);
    }
    let order = (0..4u8)
        .min_by_key(|&o| coded_len(&xs, o) + coded_len(&ys, o))
        .unwrap_or(0);
    let pressure_order = (0..4u8).min_by_key(|&o| coded_len(&ps, o)).unwrap_or(0);
    let mode = if ps.is_empty() {
        0
    } else if ps.len() == pressures.len() {
        1
    } else {
        2
    };
    out.push(mode | order << 2 | pressure_order << 4);
    if mode == 2 {
        let mut bitmap = vec![0u8; pressures.len().div_ceil(8)];
        for (i, p) in pressures.iter().enumerate() {
            if p.is_some() {
                bitmap[i / 8] |= 1 << (i % 8);
            }
        }
        out.extend(bitmap);
    }
    for k in 0..xs.len() {
        put(out, zigzag(xs[k].wrapping_sub(predict(&xs[..k], order))));
        put(out, zigzag(ys[k].wrapping_sub(predict(&ys[..k], order))));
    }
    for k in 0..ps.len() {
        put(
            out,
            zigzag(ps[k].wrapping_sub(predict(&ps[..k], pressure_order))),
        );
    }
    Ok(())
}

/// The bytes the residuals of `values` take at difference order `order`.
fn coded_len(values: &[i64], order: u8) -> usize {
    (0..values.len())
        .map(|k| varint_len(zigzag(values[k].wrapping_sub(predict(&values[..k], order)))))
        .sum()
}

fn varint_len(v: u64) -> usize {
    (64 - v.max(1).leading_zeros() as usize).div_ceil(7)
}

/// The next value of a channel: its residual read and added to the prediction.
fn next(r: &mut Reader<'_>, before: &[i64], order: u8) -> Result<i64, Error> {
    Ok(predict(before, order).wrapping_add(unzigzag(r.get()?)))
}

/// The prediction of the value after `before` by a difference of order `order` (fewer where
/// fewer values came before): 0; the last; the last two's line; the last three's parabola.
fn predict(before: &[i64], order: u8) -> i64 {
    let at = |back: usize| before[before.len() - back];
    match (usize::from(order)).min(before.len()) {
        0 => 0,
        1 => at(1),
        2 => at(1).wrapping_mul(2).wrapping_sub(at(2)),
        _ => at(1)
            .wrapping_sub(at(2))
            .wrapping_mul(3)
            .wrapping_add(at(3)),
    }
}

fn zigzag(v: i64) -> u64 {
    ((v << 1) ^ (v >> 63)) as u64
}

fn unzigzag(v: u64) -> i64 {
    ((v >> 1) as i64) ^ -((v & 1) as i64)
}

/// Appends `v` in 7-bit groups, low first, the high bit set on all but the last.
pub fn put(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn damaged(what: String) -> Error {
    Error::Damaged(format!("the drawn points are damaged: {what}"))
}

/// Reads what [`put`] wrote, refusing truncation and overlong numbers.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn left(&self) -> usize {
        self.bytes.len() - self.at
    }

    fn byte(&mut self) -> Result<u8, Error> {
        let b = *self
            .bytes
            .get(self.at)
            .ok_or_else(|| damaged("they end too soon".into()))?;
        self.at += 1;
        Ok(b)
    }

    fn take(&mut self, n: usize) -> Result<&[u8], Error> {
        if n > self.left() {
            return Err(damaged("they end too soon".into()));
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }

    fn get(&mut self) -> Result<u64, Error> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = self.byte()?;
            let bits = u64::from(b & 0x7f);
            if shift == 63 && bits > 1 {
                return Err(damaged("a number is too large".into()));
            }
            v |= bits << shift;
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err(damaged("a number is too long".into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::event::{Area, AreaParams, EventUid, Fault, River, RiverParams};
    use crate::stroke::Stroke;
    use proptest::prelude::*;

    fn events(strokes: Vec<Vec<StrokePoint>>, profile: Vec<[f64; 2]>) -> Vec<Event> {
        let mut out: Vec<Event> = strokes
            .into_iter()
            .enumerate()
            .map(|(k, points)| Event {
                uid: EventUid(k as u32),
                name: None,
                kind: if k % 2 == 0 {
                    EventKind::River(River {
                        paths: vec![Stroke::new(points)],
                        params: RiverParams {
                            width_m: 10.0,
                            depth_m: 2.0,
                            fill: None,
                        },
                    })
                } else {
                    EventKind::Area(Area {
                        contour: Stroke::new(points),
                        params: AreaParams {
                            height_m: 5.0,
                            material: None,
                            fill: None,
                        },
                    })
                },
            })
            .collect();
        out.push(Event {
            uid: EventUid(99),
            name: None,
            kind: EventKind::Fault(Fault {
                trace: Stroke::from_xy(&[[1.0, 2.0], [3.0, 4.0]]),
                profile,
                slip_m: [1.0, 0.0],
                taper: false,
            }),
        });
        out
    }

    fn point() -> impl Strategy<Value = StrokePoint> {
        (
            -2000.0f64..12000.0,
            -2000.0f64..12000.0,
            prop::option::of(0.0f64..=1.0),
        )
            .prop_map(|(x, y, pressure)| StrokePoint { x, y, pressure })
    }

    fn all_points(events: &mut [Event]) -> Vec<[f64; 3]> {
        point_lists(events)
            .into_iter()
            .flat_map(|l| match l {
                PointList::Stroke(p) => p
                    .iter()
                    .map(|p| [p.x, p.y, p.pressure.unwrap_or(-1.0)])
                    .collect::<Vec<_>>(),
                PointList::Curve(p) => p.iter().map(|p| [p[0], p[1], -1.0]).collect(),
            })
            .collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// What is read back differs from what was drawn by at most half a quantum, keeps
        /// which points have a pressure, and encodes to the same bytes again.
        #[test]
        fn points_come_back_within_half_a_quantum_and_encode_the_same_again(
            strokes in prop::collection::vec(prop::collection::vec(point(), 0..60), 0..6),
            profile in prop::collection::vec((-500.0f64..500.0, -100.0f64..400.0), 0..10),
        ) {
            let profile: Vec<[f64; 2]> = profile.into_iter().map(|(a, b)| [a, b]).collect();
            let mut original = events(strokes, profile);
            let drawn = all_points(&mut original);
            let mut stripped = original.clone();
            let bytes = take_points(&mut stripped).unwrap();
            prop_assert!(all_points(&mut stripped).is_empty());
            let mut back = stripped.clone();
            restore_points(&mut back, &bytes).unwrap();
            let read = all_points(&mut back);
            prop_assert_eq!(read.len(), drawn.len());
            for (a, b) in drawn.iter().zip(&read) {
                prop_assert!((a[0] - b[0]).abs() <= 0.5 * POSITION_QUANTUM_M + 1e-9);
                prop_assert!((a[1] - b[1]).abs() <= 0.5 * POSITION_QUANTUM_M + 1e-9);
                prop_assert_eq!(a[2] < 0.0, b[2] < 0.0);
                if a[2] >= 0.0 {
                    prop_assert!((a[2] - b[2]).abs() <= 0.5 / PRESSURE_STEPS + 1e-12);
                }
            }
            let mut again = back.clone();
            prop_assert_eq!(take_points(&mut again).unwrap(), bytes);
        }

        /// Damaged encodings (bytes changed, cut short or made up) give an error or some
        /// points, never a panic or a list longer than the bytes allow.
        #[test]
        fn damaged_points_are_refused_not_panicked_on(
            strokes in prop::collection::vec(prop::collection::vec(point(), 1..30), 1..4),
            flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..4),
            cut in any::<prop::sample::Index>(),
            garbage in prop::collection::vec(any::<u8>(), 0..64),
        ) {
            let mut stripped = events(strokes, vec![[0.0, 1.0], [2.0, 3.0]]);
            let mut bytes = take_points(&mut stripped).unwrap();
            for (at, v) in flips {
                let k = at.index(bytes.len());
                bytes[k] ^= v;
            }
            let short = &bytes[..cut.index(bytes.len() + 1)];
            for input in [&bytes[..], short, &garbage[..]] {
                let mut back = stripped.clone();
                if restore_points(&mut back, input).is_ok() {
                    let n = all_points(&mut back).len();
                    prop_assert!(n <= input.len() / 2);
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Packing gives back the bytes; damaged packed bytes give an error or bytes, never
        /// a panic or more than the ratio allows.
        #[test]
        fn packing_round_trips_and_damage_is_bounded(
            raw in prop::collection::vec(prop_oneof![Just(0u8), any::<u8>()], 0..3000),
            flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..3),
        ) {
            let packed = pack(&raw);
            prop_assert_eq!(&unpack(&packed).unwrap()[..], &raw[..]);
            let mut damaged = packed.clone();
            for (at, v) in flips {
                let k = at.index(damaged.len());
                damaged[k] ^= v;
            }
            if let Ok(out) = unpack(&damaged) {
                prop_assert!(out.len() <= MAX_INFLATE_RATIO * damaged.len());
            }
        }
    }

    /// Positions of up to three decimals come back as the same numbers.
    #[test]
    fn millimetres_come_back_exactly() {
        let drawn: Vec<StrokePoint> = (0..2000)
            .map(|k| {
                // The doubles nearest 0.003, 0.103, ... and 1000.0, 999.3, ...: as a file's
                // decimals parse.
                let x: f64 = format!("{}.{:03}", k / 10, (k % 10) * 100 + 3)
                    .parse()
                    .unwrap();
                let y: f64 = format!("{:.1}", 1000.0 - f64::from(k) * 0.7)
                    .parse()
                    .unwrap();
                StrokePoint::new(x, y)
            })
            .collect();
        let mut e = events(vec![drawn.clone()], Vec::new());
        let bytes = take_points(&mut e).unwrap();
        restore_points(&mut e, &bytes).unwrap();
        let EventKind::River(r) = &e[0].kind else {
            panic!()
        };
        assert_eq!(r.paths[0].points, drawn);
    }

    #[test]
    fn numbers_too_long_or_too_far_out_are_refused() {
        let mut r = Reader {
            bytes: &[0xff; 11],
            at: 0,
        };
        assert!(r.get().is_err());
        let mut r = Reader {
            bytes: &[0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x02],
            at: 0,
        };
        assert!(r.get().is_err());
        for v in [0i64, 1, -1, 63, -64, i64::MAX, i64::MIN] {
            let mut out = Vec::new();
            put(&mut out, zigzag(v));
            let mut r = Reader { bytes: &out, at: 0 };
            assert_eq!(unzigzag(r.get().unwrap()), v);
        }
        let mut far = events(vec![vec![StrokePoint::new(1e13, 0.0)]], Vec::new());
        assert!(take_points(&mut far).is_err());
    }
}
