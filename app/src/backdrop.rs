//! Photos of an outcrop behind a section (Paper A's tracing): imported from JPEG or PNG with
//! a phone's EXIF orientation applied and very large photos downscaled, placed on the section,
//! decoded for display.

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context as _, bail};
use geosketch_core::backdrop::{Backdrop, ImageFormat, MAX_IMAGE_BYTES};
use image::{DynamicImage, ImageDecoder as _, ImageReader, metadata::Orientation};

use crate::section::SectionView;

/// Photos longer than this on their long side are downscaled to it on import.
pub const MAX_SIDE_PX: u32 = 4096;

/// The opacity a new backdrop gets.
pub const OPACITY: f64 = 0.6;

/// An imported photo, upright and at most [`MAX_SIDE_PX`] on its long side.
#[derive(Clone, Debug)]
pub struct Imported {
    /// Its file name (a plain name, for scene JSON).
    pub name: String,
    /// The encoded image.
    pub bytes: Vec<u8>,
    /// Width and height in pixels.
    pub size_px: [u32; 2],
}

/// Reads a photo file and prepares it ([`prepare`]).
pub fn import(path: &Path) -> anyhow::Result<Imported> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let name = path
        .file_name()
        .map_or_else(|| "photo.jpg".into(), |n| n.to_string_lossy().into_owned());
    import_bytes(&name, &bytes)
}

/// Prepares the bytes of a photo file named `name` that came without its folder (a browser's
/// upload, a tablet's camera), as [`import`] does.
pub fn import_bytes(name: &str, bytes: &[u8]) -> anyhow::Result<Imported> {
    prepare(&plain_name(name), bytes)
        .with_context(|| format!("{name} is not a photo geosketch can use"))
}

/// A file name safe beside a scene file: folders, separators and a leading dot taken out.
fn plain_name(name: &str) -> String {
    let cleaned: String = name
        .chars()
        .map(|c| {
            if matches!(c, '/' | '\\' | ':' | '\0') {
                '_'
            } else {
                c
            }
        })
        .collect();
    let cleaned = cleaned.trim_start_matches('.').trim().to_string();
    if cleaned.is_empty() {
        "photo.jpg".into()
    } else {
        cleaned
    }
}

/// Decodes a JPEG or PNG, applies its EXIF orientation and downscales it to
/// [`MAX_SIDE_PX`]; the original bytes are kept when neither changes anything, else it is
/// encoded again in its own format (JPEG at quality 90).
pub fn prepare(name: &str, bytes: &[u8]) -> anyhow::Result<Imported> {
    let Some(format) = ImageFormat::of(bytes) else {
        bail!("only JPEG and PNG photos can be imported");
    };
    let reader = ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .context("reading the image")?;
    let mut decoder = reader.into_decoder().context("reading the image")?;
    let orientation = decoder.orientation().unwrap_or(Orientation::NoTransforms);
    let mut image = DynamicImage::from_decoder(decoder).context("decoding the image")?;
    image.apply_orientation(orientation);
    let (w, h) = (image.width(), image.height());
    if w == 0 || h == 0 {
        bail!("the image has no pixels");
    }
    let longest = w.max(h);
    let downscale = longest > MAX_SIDE_PX;
    if downscale {
        let scale = f64::from(MAX_SIDE_PX) / f64::from(longest);
        let (nw, nh) = (
            ((f64::from(w) * scale).round() as u32).max(1),
            ((f64::from(h) * scale).round() as u32).max(1),
        );
        image = image.resize_exact(nw, nh, image::imageops::FilterType::Triangle);
    }
    let size_px = [image.width(), image.height()];
    let bytes = if downscale || orientation != Orientation::NoTransforms {
        let mut out = Vec::new();
        match format {
            ImageFormat::Jpeg => {
                let rgb = image.to_rgb8();
                image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 90)
                    .encode_image(&rgb)
                    .context("encoding the photo")?;
            }
            ImageFormat::Png => {
                image
                    .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
                    .context("encoding the photo")?;
            }
        }
        out
    } else {
        bytes.to_vec()
    };
    if bytes.len() > MAX_IMAGE_BYTES {
        bail!(
            "the photo takes {} MB even at {MAX_SIDE_PX} pixels; the most is {} MB",
            bytes.len() >> 20,
            MAX_IMAGE_BYTES >> 20
        );
    }
    Ok(Imported {
        name: name.to_string(),
        bytes,
        size_px,
    })
}

/// Decodes a backdrop's image for display (RGBA).
pub fn decode(bytes: &[u8]) -> anyhow::Result<image::RgbaImage> {
    Ok(image::load_from_memory(bytes)
        .context("decoding the photo")?
        .to_rgba8())
}

/// A new backdrop of `photo` on a section: as wide as the section, at the photo's aspect in
/// true metres (no taller than the box), standing on the floor.
pub fn placed(photo: Imported, view: &SectionView, box_height_m: f64) -> Backdrop {
    let len = view.section.length_m();
    let [w, h] = photo.size_px.map(f64::from);
    let mut width = len;
    let mut height = len * h / w.max(1.0);
    if height > box_height_m {
        width *= box_height_m / height;
        height = box_height_m;
    }
    let s0 = (len - width) / 2.0;
    Backdrop {
        section: view.section,
        name: photo.name,
        bytes: Arc::from(photo.bytes),
        rect: [s0, 0.0, s0 + width, height],
        opacity: OPACITY,
    }
}

/// True when a backdrop stands behind this section (the same ends, within a millimetre).
pub fn on_section(b: &Backdrop, view: &SectionView) -> bool {
    let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-3;
    close(b.section.from, view.section.from) && close(b.section.to, view.section.to)
}

#[cfg(test)]
mod tests {
    use super::*;
    use geosketch_core::geometry::Face;

    fn encoded(w: u32, h: u32, format: image::ImageFormat) -> Vec<u8> {
        let img = image::RgbImage::from_fn(w, h, |x, y| {
            image::Rgb([(x % 256) as u8, (y % 256) as u8, 90])
        });
        let mut out = Vec::new();
        DynamicImage::ImageRgb8(img)
            .write_to(&mut std::io::Cursor::new(&mut out), format)
            .unwrap();
        out
    }

    /// A JPEG with an EXIF orientation tag (APP1 segment right after SOI).
    fn with_orientation(jpeg: &[u8], orientation: u16) -> Vec<u8> {
        let mut tiff = Vec::new();
        tiff.extend_from_slice(b"MM\0\x2a\0\0\0\x08");
        tiff.extend_from_slice(&1u16.to_be_bytes());
        tiff.extend_from_slice(&0x0112u16.to_be_bytes());
        tiff.extend_from_slice(&3u16.to_be_bytes());
        tiff.extend_from_slice(&1u32.to_be_bytes());
        tiff.extend_from_slice(&orientation.to_be_bytes());
        tiff.extend_from_slice(&[0, 0]);
        tiff.extend_from_slice(&0u32.to_be_bytes());
        let mut app1 = b"Exif\0\0".to_vec();
        app1.extend_from_slice(&tiff);
        let mut out = jpeg[..2].to_vec();
        out.extend_from_slice(&[0xFF, 0xE1]);
        out.extend_from_slice(&((app1.len() + 2) as u16).to_be_bytes());
        out.extend_from_slice(&app1);
        out.extend_from_slice(&jpeg[2..]);
        out
    }

    #[test]
    fn a_phone_photo_is_turned_upright() {
        let jpeg = encoded(40, 20, image::ImageFormat::Jpeg);
        let plain = prepare("a.jpg", &jpeg).unwrap();
        assert_eq!(plain.size_px, [40, 20]);
        assert_eq!(plain.bytes, jpeg, "nothing to change: the bytes are kept");
        // Orientation 6: the camera was turned; the photo must be rotated a quarter turn.
        let turned = prepare("b.jpg", &with_orientation(&jpeg, 6)).unwrap();
        assert_eq!(turned.size_px, [20, 40]);
        assert_eq!(ImageFormat::of(&turned.bytes), Some(ImageFormat::Jpeg));
        assert_eq!(decode(&turned.bytes).unwrap().dimensions(), (20, 40));
    }

    #[test]
    fn a_large_photo_is_downscaled() {
        let png = encoded(MAX_SIDE_PX + 904, 100, image::ImageFormat::Png);
        let p = prepare("wide.png", &png).unwrap();
        assert_eq!(p.size_px[0], MAX_SIDE_PX);
        assert_eq!(p.size_px[1], 82);
        assert_eq!(ImageFormat::of(&p.bytes), Some(ImageFormat::Png));
    }

    #[test]
    fn damaged_and_foreign_images_are_refused_clearly() {
        let mut jpeg = encoded(40, 20, image::ImageFormat::Jpeg);
        jpeg.truncate(30);
        let e = format!("{:#}", prepare("cut.jpg", &jpeg).unwrap_err());
        assert!(e.contains("image"), "{e}");
        let e = format!("{:#}", prepare("x.gif", b"GIF89a....").unwrap_err());
        assert!(e.contains("only JPEG and PNG"), "{e}");
        assert!(prepare("empty", &[]).is_err());
    }

    #[test]
    fn an_upload_gets_a_plain_name_and_its_name_in_errors() {
        let png = encoded(30, 10, image::ImageFormat::Png);
        let p = import_bytes("../cliff:face.png", &png).unwrap();
        assert_eq!(p.name, "_cliff_face.png");
        assert_eq!(p.size_px, [30, 10]);
        let e = format!(
            "{:#}",
            import_bytes("notes.png", b"not a photo").unwrap_err()
        );
        assert!(e.starts_with("notes.png is not a photo"), "{e}");
    }

    #[test]
    fn a_new_backdrop_fits_the_section_at_true_scale() {
        let view = SectionView::face(Face::South, [1000.0, 800.0, 300.0]).unwrap();
        let wide = Imported {
            name: "w.png".into(),
            bytes: encoded(8, 2, image::ImageFormat::Png),
            size_px: [400, 100],
        };
        let b = placed(wide, &view, 300.0);
        assert_eq!(b.rect, [0.0, 0.0, 1000.0, 250.0]);
        assert!(b.check().is_ok());
        let tall = Imported {
            name: "t.png".into(),
            bytes: encoded(2, 8, image::ImageFormat::Png),
            size_px: [100, 400],
        };
        let b = placed(tall, &view, 300.0);
        assert_eq!(b.rect, [462.5, 0.0, 537.5, 300.0]);
        assert_eq!(plain_name("../../etc/passwd"), "_.._etc_passwd");
        assert_eq!(plain_name(".hidden.jpg"), "hidden.jpg");
    }
}
