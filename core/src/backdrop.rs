//! Backdrops: photos of an outcrop placed behind a section, to trace its layers over (Paper A).
//!
//! The scene keeps each photo's encoded bytes (JPEG or PNG, upright: the app applies a phone's
//! EXIF orientation and downscales very large photos when it imports one), never decoded here.
//! Scene JSON refers to the image by a file name beside the scene file; `.gsk` embeds the bytes
//! in a section of their own (`docs/formats.md`).

use std::sync::Arc;

use crate::section::Section;

/// The largest photo a scene holds, encoded.
pub const MAX_IMAGE_BYTES: usize = 64 << 20;

/// A photo behind a section.
#[derive(Clone, Debug, PartialEq)]
pub struct Backdrop {
    /// The section it stands behind.
    pub section: Section,
    /// The image's file name (beside the scene file, in JSON): a plain name, no folders.
    pub name: String,
    /// The encoded image, JPEG or PNG.
    pub bytes: Arc<[u8]>,
    /// Where it is placed on the section, `[s0, z0, s1, z1]` metres (`s0 < s1`, `z0 < z1`):
    /// its left, bottom, right and top edges.
    pub rect: [f64; 4],
    /// Its opacity, 0 to 1.
    pub opacity: f64,
}

/// The formats a backdrop may be in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// JPEG (`FF D8 FF`).
    Jpeg,
    /// PNG (its eight-byte signature).
    Png,
}

impl ImageFormat {
    /// The format of encoded image bytes, from their signature.
    pub fn of(bytes: &[u8]) -> Option<ImageFormat> {
        if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
            Some(ImageFormat::Jpeg)
        } else if bytes.starts_with(&[0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A]) {
            Some(ImageFormat::Png)
        } else {
            None
        }
    }
}

/// Checks a file name for an image beside the scene file: not empty, no folders, not hidden.
pub fn check_name(name: &str) -> Result<(), String> {
    if name.trim().is_empty() {
        return Err("the file needs a name".into());
    }
    if name.contains(['/', '\\', ':', '\0']) || name.starts_with('.') {
        return Err(format!(
            "the file {name:?} must be a plain file name beside the scene file (no folders)"
        ));
    }
    Ok(())
}

impl Backdrop {
    /// Checks the backdrop: its section, name, image signature and size, placement and
    /// opacity.
    pub fn check(&self) -> Result<(), String> {
        self.section.check()?;
        check_name(&self.name)?;
        if ImageFormat::of(&self.bytes).is_none() {
            return Err(format!("the image {:?} is neither JPEG nor PNG", self.name));
        }
        if self.bytes.len() > MAX_IMAGE_BYTES {
            return Err(format!(
                "the image {:?} holds {} MB; a backdrop may hold at most {} MB",
                self.name,
                self.bytes.len() >> 20,
                MAX_IMAGE_BYTES >> 20
            ));
        }
        let [s0, z0, s1, z1] = self.rect;
        if !self.rect.iter().all(|v| v.is_finite()) || s0 >= s1 || z0 >= z1 {
            return Err(format!(
                "rect must be [s0, z0, s1, z1] with s0 < s1 and z0 < z1, got {:?}",
                self.rect
            ));
        }
        if !(self.opacity.is_finite() && (0.0..=1.0).contains(&self.opacity)) {
            return Err(format!(
                "opacity must be between 0 and 1, got {}",
                self.opacity
            ));
        }
        Ok(())
    }
}

/// What `.gsk`'s backdrop section holds per photo.
#[derive(serde::Serialize, serde::Deserialize)]
pub(crate) struct BackdropWire {
    section: Section,
    name: String,
    bytes: Vec<u8>,
    rect: [f64; 4],
    opacity: f64,
}

impl BackdropWire {
    pub(crate) fn from_backdrop(b: &Backdrop) -> BackdropWire {
        BackdropWire {
            section: b.section,
            name: b.name.clone(),
            bytes: b.bytes.to_vec(),
            rect: b.rect,
            opacity: b.opacity,
        }
    }

    pub(crate) fn into_backdrop(self) -> Backdrop {
        Backdrop {
            section: self.section,
            name: self.name,
            bytes: self.bytes.into(),
            rect: self.rect,
            opacity: self.opacity,
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A tiny valid PNG (1 x 1, grey), for tests.
    pub(crate) const PNG_1X1: [u8; 67] = [
        0x89, 0x50, 0x4E, 0x47, 0x0D, 0x0A, 0x1A, 0x0A, 0x00, 0x00, 0x00, 0x0D, 0x49, 0x48, 0x44,
        0x52, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x08, 0x00, 0x00, 0x00, 0x00, 0x3A,
        0x7E, 0x9B, 0x55, 0x00, 0x00, 0x00, 0x0A, 0x49, 0x44, 0x41, 0x54, 0x08, 0xD7, 0x63, 0x68,
        0x00, 0x00, 0x00, 0x82, 0x00, 0x81, 0x77, 0xCD, 0x72, 0xB6, 0x00, 0x00, 0x00, 0x00, 0x49,
        0x45, 0x4E, 0x44, 0xAE, 0x42, 0x60, 0x82,
    ];

    pub(crate) fn backdrop() -> Backdrop {
        Backdrop {
            section: Section {
                from: [0.0, 0.0],
                to: [1000.0, 0.0],
            },
            name: "outcrop.png".into(),
            bytes: PNG_1X1.to_vec().into(),
            rect: [0.0, 0.0, 1000.0, 300.0],
            opacity: 0.6,
        }
    }

    #[test]
    fn bad_backdrops_are_named() {
        assert!(backdrop().check().is_ok());
        type Spoil = fn(&mut Backdrop);
        let cases: [(Spoil, &str); 6] = [
            (|b| b.name = "../outcrop.png".into(), "plain file name"),
            (|b| b.name = " ".into(), "needs a name"),
            (
                |b| b.bytes = b"GIF89a".to_vec().into(),
                "neither JPEG nor PNG",
            ),
            (|b| b.rect = [10.0, 0.0, 5.0, 1.0], "s0 < s1"),
            (|b| b.rect[3] = f64::NAN, "s0 < s1"),
            (|b| b.opacity = 1.5, "opacity"),
        ];
        for (spoil, message) in cases {
            let mut b = backdrop();
            spoil(&mut b);
            let e = b.check().unwrap_err();
            assert!(e.contains(message), "{e}");
        }
    }
}
