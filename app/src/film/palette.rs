//! One palette of at most 256 colours for a whole film, and frames put into it.
//!
//! A GIF frame holds palette indices. The colours of every frame of a film are counted
//! ([`Histogram::add`]); the palette is cut from the counts by median cut, so that colours
//! that cover much of the film get entries of their own; frames are then put into it with
//! ordered (Bayer) dithering. Ordered dithering, unlike error diffusion, gives a pixel an index
//! that depends on its colour and place alone: what stays still in the film stays still in the
//! GIF, with no shimmer, and the unchanged part of a frame need not be written again.
//!
//! A film with 256 colours or fewer (a diagram drawn in flat colours) keeps them exactly and is
//! not dithered.

use std::collections::BTreeSet;

/// Bits kept of each channel when colours are counted: 32,768 bins.
const BITS: u32 = 5;
/// Bits kept of each channel when looking up the nearest palette colour.
const LOOKUP_BITS: u32 = 6;
/// The most colours a palette has.
pub const MAX_COLOURS: usize = 256;
/// The least and most that dithering moves a colour, from darkest to lightest offset, in
/// 0-255 units: the palette's own spacing between these.
const SPREAD: [f32; 2] = [4.0, 40.0];

/// The 8 x 8 Bayer threshold matrix: every value 0 to 63 once, neighbours far apart.
const BAYER: [[u8; 8]; 8] = bayer8();

const fn bayer8() -> [[u8; 8]; 8] {
    let mut m = [[0u8; 8]; 8];
    let mut y = 0;
    while y < 8 {
        let mut x = 0;
        while x < 8 {
            // Interleave the bits of x ^ y and y, from the lowest: the recursive definition.
            let (a, b) = (x ^ y, y);
            let mut v = 0;
            let mut bit = 0;
            while bit < 3 {
                v |= ((a >> bit) & 1) << (5 - 2 * bit);
                v |= ((b >> bit) & 1) << (4 - 2 * bit);
                bit += 1;
            }
            m[y][x] = v as u8;
            x += 1;
        }
        y += 1;
    }
    m
}

/// The colours of a film's frames, counted.
pub struct Histogram {
    /// Per bin: pixels, and the sums of their red, green and blue.
    bins: Vec<[u64; 4]>,
    /// The film's colours exactly, while there are no more than [`MAX_COLOURS`].
    exact: Option<BTreeSet<[u8; 3]>>,
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram {
            bins: vec![[0; 4]; 1 << (3 * BITS)],
            exact: Some(BTreeSet::new()),
        }
    }
}

impl std::fmt::Debug for Histogram {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Histogram")
            .field("exact", &self.exact.as_ref().map(BTreeSet::len))
            .finish_non_exhaustive()
    }
}

fn bin(c: [u8; 3]) -> usize {
    let s = 8 - BITS;
    (usize::from(c[0] >> s) << (2 * BITS))
        | (usize::from(c[1] >> s) << BITS)
        | usize::from(c[2] >> s)
}

impl Histogram {
    /// Counts the colours of a frame's RGBA pixels (alpha is not looked at).
    pub fn add(&mut self, rgba: &[u8]) {
        let mut last = None;
        for p in rgba.chunks_exact(4) {
            let c = [p[0], p[1], p[2]];
            let b = &mut self.bins[bin(c)];
            b[0] += 1;
            b[1] += u64::from(c[0]);
            b[2] += u64::from(c[1]);
            b[3] += u64::from(c[2]);
            if last != Some(c) {
                last = Some(c);
                if let Some(set) = &mut self.exact {
                    set.insert(c);
                    if set.len() > MAX_COLOURS {
                        self.exact = None;
                    }
                }
            }
        }
    }

    /// The palette for the colours counted: the colours themselves if there are no more
    /// than [`MAX_COLOURS`], else [`MAX_COLOURS`] cut from them by median cut.
    pub fn palette(&self) -> Palette {
        if let Some(set) = &self.exact {
            let colours: Vec<[u8; 3]> = set.iter().copied().collect();
            return Palette::new(
                if colours.is_empty() {
                    vec![[0; 3]]
                } else {
                    colours
                },
                false,
            );
        }
        // Each box holds bins; the busiest box with room to split is cut at its weighted median
        // along its widest channel, until there are enough boxes.
        let full: Vec<usize> = (0..self.bins.len())
            .filter(|&i| self.bins[i][0] > 0)
            .collect();
        let mut boxes: Vec<Vec<usize>> = vec![full];
        while boxes.len() < MAX_COLOURS {
            let pick = boxes
                .iter()
                .enumerate()
                .filter(|(_, b)| b.len() > 1)
                .map(|(i, b)| {
                    let (channel, range) = self.widest(b);
                    let count: u64 = b.iter().map(|&k| self.bins[k][0]).sum();
                    (i, channel, count as f64 * range)
                })
                .max_by(|a, b| a.2.total_cmp(&b.2).then(b.0.cmp(&a.0)));
            let Some((i, channel, _)) = pick else { break };
            let mut b = std::mem::take(&mut boxes[i]);
            b.sort_by(|&x, &y| {
                self.mean(x)[channel]
                    .total_cmp(&self.mean(y)[channel])
                    .then(x.cmp(&y))
            });
            let total: u64 = b.iter().map(|&k| self.bins[k][0]).sum();
            let mut acc = 0;
            let mut cut = 1;
            for (n, &k) in b.iter().enumerate() {
                acc += self.bins[k][0];
                if acc * 2 >= total {
                    cut = (n + 1).clamp(1, b.len() - 1);
                    break;
                }
            }
            let rest = b.split_off(cut);
            boxes[i] = b;
            boxes.push(rest);
        }
        let colours = boxes
            .iter()
            .map(|b| {
                let mut s = [0u64; 4];
                for &k in b {
                    for (a, v) in s.iter_mut().zip(self.bins[k]) {
                        *a += v;
                    }
                }
                let n = s[0].max(1);
                [1, 2, 3].map(|c| ((s[c] + n / 2) / n).min(255) as u8)
            })
            .collect();
        Palette::new(colours, true)
    }

    fn mean(&self, k: usize) -> [f64; 3] {
        let b = self.bins[k];
        let n = b[0].max(1) as f64;
        [b[1] as f64 / n, b[2] as f64 / n, b[3] as f64 / n]
    }

    /// The channel along which a box's bins spread most, and how far.
    fn widest(&self, b: &[usize]) -> (usize, f64) {
        let mut lo = [f64::MAX; 3];
        let mut hi = [f64::MIN; 3];
        for &k in b {
            let m = self.mean(k);
            for c in 0..3 {
                lo[c] = lo[c].min(m[c]);
                hi[c] = hi[c].max(m[c]);
            }
        }
        (0..3)
            .map(|c| (c, hi[c] - lo[c]))
            .fold((0, -1.0), |a, b| if b.1 > a.1 { b } else { a })
    }
}

/// A film's palette and the way frames are put into it.
pub struct Palette {
    colours: Vec<[u8; 3]>,
    dither: bool,
    /// How far dithering moves a colour: as far as a colour is from its nearest neighbour in
    /// the palette (the median), so that the pattern's mean is the true colour.
    spread: f32,
    /// The nearest colour of each colour at [`LOOKUP_BITS`] a channel, found when first asked.
    nearest: Vec<u16>,
}

impl std::fmt::Debug for Palette {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Palette")
            .field("colours", &self.colours.len())
            .field("dither", &self.dither)
            .finish_non_exhaustive()
    }
}

const UNKNOWN: u16 = u16::MAX;

/// The squared distance between two colours.
fn distance2(a: &[u8; 3], b: &[u8; 3]) -> i32 {
    (0..3)
        .map(|i| {
            let e = i32::from(a[i]) - i32::from(b[i]);
            e * e
        })
        .sum()
}

impl Palette {
    fn new(colours: Vec<[u8; 3]>, dither: bool) -> Palette {
        debug_assert!(!colours.is_empty() && colours.len() <= MAX_COLOURS);
        let nearest = if dither {
            vec![UNKNOWN; 1 << (3 * LOOKUP_BITS)]
        } else {
            Vec::new()
        };
        let mut gaps: Vec<f32> = colours
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let d = colours
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, b)| distance2(a, b))
                    .min()
                    .unwrap_or(0);
                (d as f32).sqrt()
            })
            .collect();
        gaps.sort_by(f32::total_cmp);
        let spread = gaps
            .get(gaps.len() / 2)
            .copied()
            .unwrap_or(0.0)
            .clamp(SPREAD[0], SPREAD[1]);
        Palette {
            colours,
            dither,
            spread,
            nearest,
        }
    }

    /// The colours, as GIF wants them: red, green, blue, one after the other.
    pub fn rgb(&self) -> Vec<u8> {
        self.colours.iter().flatten().copied().collect()
    }

    /// The palette's colours.
    pub fn colours(&self) -> &[[u8; 3]] {
        &self.colours
    }

    /// Whether frames are dithered into it (it holds fewer colours than the film).
    pub fn dithers(&self) -> bool {
        self.dither
    }

    fn closest(&self, c: [u8; 3]) -> u8 {
        let mut best = (0, i32::MAX);
        for (i, p) in self.colours.iter().enumerate() {
            let e = distance2(p, &c);
            if e < best.1 {
                best = (i, e);
            }
        }
        best.0 as u8
    }

    /// The palette index of each pixel of a frame `width` pixels wide, into `out`.
    pub fn index(&mut self, rgba: &[u8], width: usize, out: &mut Vec<u8>) {
        out.clear();
        out.reserve(rgba.len() / 4);
        if !self.dither {
            let mut last = None;
            for p in rgba.chunks_exact(4) {
                let c = [p[0], p[1], p[2]];
                let i = match last {
                    Some((l, i)) if l == c => i,
                    _ => match self.colours.binary_search(&c) {
                        Ok(i) => i as u8,
                        Err(_) => self.closest(c),
                    },
                };
                last = Some((c, i));
                out.push(i);
            }
            return;
        }
        let s = 8 - LOOKUP_BITS;
        for (n, p) in rgba.chunks_exact(4).enumerate() {
            let (x, y) = (n % width.max(1), n / width.max(1));
            let offset = (f32::from(BAYER[y & 7][x & 7]) + 0.5) / 64.0 - 0.5;
            let moved = [0, 1, 2].map(|c| {
                (f32::from(p[c]) + offset * self.spread)
                    .round()
                    .clamp(0.0, 255.0) as u8
            });
            let key = (usize::from(moved[0] >> s) << (2 * LOOKUP_BITS))
                | (usize::from(moved[1] >> s) << LOOKUP_BITS)
                | usize::from(moved[2] >> s);
            if self.nearest[key] == UNKNOWN {
                // The middle of the lookup cell stands for it.
                let half = 1u8 << (s - 1);
                let centre = [
                    moved[0] >> s << s | half,
                    moved[1] >> s << s | half,
                    moved[2] >> s << s | half,
                ];
                self.nearest[key] = u16::from(self.closest(centre));
            }
            out.push(self.nearest[key] as u8);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pixels(colours: &[[u8; 3]]) -> Vec<u8> {
        colours
            .iter()
            .flat_map(|c| [c[0], c[1], c[2], 255])
            .collect()
    }

    #[test]
    fn the_bayer_matrix_holds_each_threshold_once() {
        let mut seen: Vec<u8> = BAYER.iter().flatten().copied().collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..64).collect::<Vec<u8>>());
        // Neighbours differ by half the range: the pattern is fine-grained.
        assert_eq!(BAYER[0][..4], [0, 32, 8, 40]);
        assert_eq!(BAYER[1][..4], [48, 16, 56, 24]);
    }

    #[test]
    fn a_few_colours_are_kept_exactly_and_not_dithered() {
        let colours = [[10, 20, 30], [200, 100, 0], [10, 20, 31], [255, 255, 255]];
        let mut h = Histogram::default();
        let rgba = pixels(&colours.repeat(10));
        h.add(&rgba);
        let mut p = h.palette();
        assert!(!p.dithers());
        assert_eq!(p.colours().len(), 4);
        let mut out = Vec::new();
        p.index(&rgba, 8, &mut out);
        let back: Vec<[u8; 3]> = out.iter().map(|&i| p.colours()[usize::from(i)]).collect();
        assert_eq!(back, colours.repeat(10));
    }

    #[test]
    fn many_colours_get_256_and_a_dithered_gradient_keeps_its_mean() {
        // A smooth ramp of 64 x 64 colours: far more than a palette holds.
        let (w, h) = (256usize, 64usize);
        let mut rgba = Vec::new();
        for y in 0..h {
            for x in 0..w {
                rgba.extend([x as u8, (y * 4) as u8, 128, 255]);
            }
        }
        let mut hist = Histogram::default();
        hist.add(&rgba);
        let mut p = hist.palette();
        assert!(p.dithers());
        assert_eq!(p.colours().len(), MAX_COLOURS);
        let mut out = Vec::new();
        p.index(&rgba, w, &mut out);
        assert_eq!(out.len(), w * h);
        // Over each 8 x 8 block the dithered colours average close to the true ones (but for
        // the ramp's ends, where the palette's colours, means of boxes, stop short).
        let mut worst = 0.0f64;
        for by in (0..h).step_by(8) {
            for bx in (8..w - 8).step_by(8) {
                let mut e = [0.0f64; 3];
                for y in by..by + 8 {
                    for x in bx..bx + 8 {
                        let n = y * w + x;
                        let got = p.colours()[usize::from(out[n])];
                        for c in 0..3 {
                            e[c] += f64::from(got[c]) - f64::from(rgba[4 * n + c]);
                        }
                    }
                }
                worst = e.iter().fold(worst, |w, v| w.max((v / 64.0).abs()));
            }
        }
        assert!(
            worst < 2.0,
            "an 8 x 8 block is off by {worst:.1} on average"
        );
    }

    #[test]
    fn a_pixel_gets_the_same_index_wherever_the_frame_changes() {
        let mut rgba = pixels(&[[90, 140, 200]; 64]);
        let mut hist = Histogram::default();
        for k in 0..300u32 {
            hist.add(&pixels(&[[(k % 256) as u8, (k * 7 % 256) as u8, 33]]));
        }
        hist.add(&rgba);
        let mut p = hist.palette();
        let mut a = Vec::new();
        p.index(&rgba, 8, &mut a);
        rgba[..4].copy_from_slice(&[0, 0, 0, 255]);
        let mut b = Vec::new();
        p.index(&rgba, 8, &mut b);
        assert_ne!(a[0], b[0]);
        assert_eq!(
            a[1..],
            b[1..],
            "ordered dithering carries no error to other pixels"
        );
    }
}
