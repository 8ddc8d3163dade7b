//! Animated GIF films: frames are kept, deflated, in a spool beside the film (or in memory, for
//! a film the browser offers as a download) while their colours are counted; at the end the film's one palette is cut ([`super::palette`]) and each
//! frame is dithered into it and written, only the rectangle that changed since the frame
//! before.
//!
//! GIF counts time in hundredths of a second, and players slow down frames shorter than two
//! hundredths: a GIF film has at most 50 frames a second, its delays rounded so that the film
//! keeps time (at 12 frames a second: 8, 9, 8, 8, 9... hundredths).

use std::borrow::Cow;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context as _, ensure};
use flate2::Compression;
use flate2::read::DeflateDecoder;
use flate2::write::DeflateEncoder;

use super::palette::Histogram;

/// The most frames a second a GIF plays as it should.
pub(super) const MAX_FPS: u32 = 50;

/// Where a GIF's frames wait for its palette: beside its part.
pub(super) fn spool_of(part: &Path) -> PathBuf {
    let mut name = part.as_os_str().to_os_string();
    name.push(".frames");
    PathBuf::from(name)
}

/// The hundredths of a second each of `frames` frames is shown at `fps` frames a second.
pub(super) fn delays(fps: u32, frames: usize) -> Vec<u16> {
    let end = |k: usize| ((k as u64 * 100 + u64::from(fps) / 2) / u64::from(fps.max(1))) as u16;
    (0..frames).map(|k| end(k + 1) - end(k)).collect()
}

/// A GIF film's frames as they come.
pub(super) struct GifSpool {
    store: Store,
    histogram: Histogram,
    size: [u16; 2],
    fps: u32,
}

/// Where the deflated frames wait: each is its length (8 bytes) and its bytes.
enum Store {
    /// A file beside the film's part (`None` once finished).
    File(PathBuf, Option<BufWriter<File>>),
    /// Memory.
    Memory(Vec<u8>),
}

impl GifSpool {
    /// Starts the spool of the GIF film whose part is `part`, or in memory for `None`.
    /// The frame rate is checked by [`super::FilmFormat::check_fps`].
    pub(super) fn create(
        part: Option<&Path>,
        size: [u32; 2],
        fps: u32,
    ) -> anyhow::Result<GifSpool> {
        let size = size.map(|v| u16::try_from(v).ok().filter(|v| *v > 0));
        let [Some(w), Some(h)] = size else {
            anyhow::bail!("a GIF is 1 to 65,535 pixels wide and high");
        };
        let store = match part {
            Some(part) => {
                let path = spool_of(part);
                let file =
                    File::create(&path).with_context(|| format!("creating {}", path.display()))?;
                Store::File(path, Some(BufWriter::new(file)))
            }
            None => Store::Memory(Vec::new()),
        };
        Ok(GifSpool {
            store,
            histogram: Histogram::default(),
            size: [w, h],
            fps,
        })
    }

    /// Keeps a frame's pixels (of the film's size) and counts its colours.
    pub(super) fn add(&mut self, rgba: &[u8]) -> anyhow::Result<()> {
        self.histogram.add(rgba);
        let mut packed = DeflateEncoder::new(Vec::new(), Compression::fast());
        packed.write_all(rgba)?;
        let packed = packed.finish()?;
        let len = (packed.len() as u64).to_le_bytes();
        match &mut self.store {
            Store::File(path, spool) => {
                let spool = spool.as_mut().context("the film is finished")?;
                spool
                    .write_all(&len)
                    .and_then(|()| spool.write_all(&packed))
                    .with_context(|| format!("writing {}", path.display()))
            }
            Store::Memory(bytes) => {
                bytes.extend_from_slice(&len);
                bytes.extend_from_slice(&packed);
                Ok(())
            }
        }
    }

    /// Writes the `frames` frames kept as a GIF into `out` (`what` names it in errors), and
    /// removes the spool; gives `out` back.
    pub(super) fn finish<W: Write>(
        mut self,
        out: W,
        what: &str,
        frames: usize,
    ) -> anyhow::Result<W> {
        let mut palette = self.histogram.palette();
        let [w, h] = self.size;
        let mut encoder =
            gif::Encoder::new(out, w, h, &palette.rgb()).context("writing the film's header")?;
        encoder.set_repeat(gif::Repeat::Infinite)?;
        let memory;
        let mut spool: Box<dyn Read + '_> = match &mut self.store {
            Store::File(path, spool) => {
                spool
                    .take()
                    .context("the film is finished")?
                    .into_inner()
                    .map_err(|e| e.into_error())
                    .and_then(|f| f.sync_all())
                    .with_context(|| format!("writing {}", path.display()))?;
                Box::new(BufReader::new(
                    File::open(&*path).with_context(|| format!("reading {}", path.display()))?,
                ))
            }
            Store::Memory(bytes) => {
                memory = std::mem::take(bytes);
                Box::new(memory.as_slice())
            }
        };
        let pixels = usize::from(w) * usize::from(h);
        let mut rgba = Vec::with_capacity(pixels * 4);
        let mut indices = Vec::with_capacity(pixels);
        let mut before: Vec<u8> = Vec::new();
        for (k, delay) in delays(self.fps, frames).into_iter().enumerate() {
            let mut len = [0u8; 8];
            spool
                .read_exact(&mut len)
                .with_context(|| format!("reading frame {} back", k + 1))?;
            rgba.clear();
            DeflateDecoder::new((&mut spool).take(u64::from_le_bytes(len)))
                .read_to_end(&mut rgba)
                .with_context(|| format!("reading frame {} back", k + 1))?;
            ensure!(
                rgba.len() == pixels * 4,
                "frame {} came back damaged",
                k + 1
            );
            palette.index(&rgba, usize::from(w), &mut indices);
            let [left, top, rw, rh] = changed(&before, &indices, usize::from(w));
            let mut sub = Vec::with_capacity(rw * rh);
            for y in top..top + rh {
                let row = y * usize::from(w);
                sub.extend_from_slice(&indices[row + left..row + left + rw]);
            }
            let frame = gif::Frame {
                delay,
                dispose: gif::DisposalMethod::Keep,
                left: left as u16,
                top: top as u16,
                width: rw as u16,
                height: rh as u16,
                buffer: Cow::Owned(sub),
                ..gif::Frame::default()
            };
            encoder
                .write_frame(&frame)
                .with_context(|| format!("writing frame {} to {what}", k + 1))?;
            std::mem::swap(&mut before, &mut indices);
        }
        drop(spool);
        encoder.into_inner().context("ending the film")
    }
}

impl Drop for GifSpool {
    fn drop(&mut self) {
        if let Store::File(path, spool) = &mut self.store {
            *spool = None;
            let _ = std::fs::remove_file(path);
        }
    }
}

/// The rectangle `[left, top, width, height]` of a frame `width` wide where `now` differs from
/// `before` (the whole frame when there is no frame before; one pixel when nothing changed,
/// for GIF has no empty frame).
fn changed(before: &[u8], now: &[u8], width: usize) -> [usize; 4] {
    let height = now.len() / width.max(1);
    if before.len() != now.len() {
        return [0, 0, width, height];
    }
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (y, (a, b)) in before
        .chunks_exact(width)
        .zip(now.chunks_exact(width))
        .enumerate()
    {
        if a == b {
            continue;
        }
        let first = a.iter().zip(b).position(|(p, q)| p != q).unwrap_or(0);
        let last = width
            - 1
            - a.iter()
                .rev()
                .zip(b.iter().rev())
                .position(|(p, q)| p != q)
                .unwrap_or(0);
        x0 = x0.min(first);
        x1 = x1.max(last);
        y0 = y0.min(y);
        y1 = y;
    }
    if x0 == usize::MAX {
        return [0, 0, 1, 1];
    }
    [x0, y0, x1 - x0 + 1, y1 - y0 + 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_keep_the_films_time() {
        assert_eq!(delays(10, 3), [10, 10, 10]);
        assert_eq!(delays(12, 6), [8, 9, 8, 8, 9, 8]);
        assert_eq!(delays(50, 4), [2, 2, 2, 2]);
        for fps in 1..=MAX_FPS {
            let d = delays(fps, fps as usize * 3);
            assert_eq!(d.iter().map(|&v| u32::from(v)).sum::<u32>(), 300, "{fps}");
            assert!(d.iter().all(|&v| v >= 2), "{fps}");
        }
    }

    #[test]
    fn only_what_changed_is_written_again() {
        let before = vec![0u8; 6 * 4];
        assert_eq!(changed(&[], &before, 6), [0, 0, 6, 4]);
        assert_eq!(changed(&before, &before, 6), [0, 0, 1, 1]);
        let mut now = before.clone();
        now[6 + 2] = 1;
        now[2 * 6 + 4] = 1;
        assert_eq!(changed(&before, &now, 6), [2, 1, 3, 2]);
    }
}
