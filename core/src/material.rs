//! Materials: what a layer is made of and how it looks.

use std::fmt;

use serde::{Deserialize, Serialize};

/// An sRGB colour, 8 bits per channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Rgb(pub [u8; 3]);

impl Rgb {
    /// Parses `#rrggbb` (case-insensitive).
    pub fn parse_hex(text: &str) -> Option<Rgb> {
        let hex = text.strip_prefix('#')?;
        if hex.len() != 6 || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
            return None;
        }
        let channel = |k: usize| u8::from_str_radix(&hex[2 * k..2 * k + 2], 16).ok();
        Some(Rgb([channel(0)?, channel(1)?, channel(2)?]))
    }

    /// The colour `t` of the way from `self` to `other`, blended per channel in sRGB.
    pub fn lerp(self, other: Rgb, t: f64) -> Rgb {
        let mix = |a: u8, b: u8| {
            (f64::from(a) + (f64::from(b) - f64::from(a)) * t.clamp(0.0, 1.0)).round() as u8
        };
        Rgb([
            mix(self.0[0], other.0[0]),
            mix(self.0[1], other.0[1]),
            mix(self.0[2], other.0[2]),
        ])
    }

    /// The colour in linear light, 0 to 1 per channel (sRGB's transfer function undone).
    pub fn linear(self) -> [f32; 3] {
        self.0.map(|v| {
            let s = f64::from(v) / 255.0;
            let l = if s <= 0.04045 {
                s / 12.92
            } else {
                ((s + 0.055) / 1.055).powf(2.4)
            };
            l as f32
        })
    }
}

impl fmt::Display for Rgb {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [r, g, b] = self.0;
        write!(f, "#{r:02x}{g:02x}{b:02x}")
    }
}

/// The rock (or water) a material stands for. It decides how a material behaves: water is
/// what deposits sink beneath, and compaction parameters follow the lithology.
// wire: append only, do not reorder (the binary format stores the variant index).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Lithology {
    /// Sand and sandstone.
    Sandstone,
    /// Mud, clay and shale.
    Shale,
    /// Silt and siltstone.
    Siltstone,
    /// Limestone.
    Limestone,
    /// Dolomite (dolostone).
    Dolomite,
    /// Chalk.
    Chalk,
    /// Gravel and conglomerate.
    Conglomerate,
    /// Coal and peat.
    Coal,
    /// Salt and other evaporites.
    Salt,
    /// Igneous and metamorphic basement.
    Crystalline,
    /// Water: lakes, river water. Deposits sink beneath it.
    Water,
    /// Anything else.
    Other,
}

impl Lithology {
    /// Every lithology, in the order of the binary format.
    pub const ALL: [Lithology; 12] = [
        Lithology::Sandstone,
        Lithology::Shale,
        Lithology::Siltstone,
        Lithology::Limestone,
        Lithology::Dolomite,
        Lithology::Chalk,
        Lithology::Conglomerate,
        Lithology::Coal,
        Lithology::Salt,
        Lithology::Crystalline,
        Lithology::Water,
        Lithology::Other,
    ];

    /// The name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Lithology::Sandstone => "sandstone",
            Lithology::Shale => "shale",
            Lithology::Siltstone => "siltstone",
            Lithology::Limestone => "limestone",
            Lithology::Dolomite => "dolomite",
            Lithology::Chalk => "chalk",
            Lithology::Conglomerate => "conglomerate",
            Lithology::Coal => "coal",
            Lithology::Salt => "salt",
            Lithology::Crystalline => "crystalline",
            Lithology::Water => "water",
            Lithology::Other => "other",
        }
    }

    /// The lithology with this scene-file name.
    pub fn from_name(name: &str) -> Option<Lithology> {
        Self::ALL.into_iter().find(|l| l.name() == name)
    }

    /// Its rock pattern by default ([`PATTERNS`]; 0: none).
    pub fn pattern(self) -> u16 {
        match self {
            Lithology::Sandstone => 607,
            Lithology::Shale => 620,
            Lithology::Siltstone => 616,
            Lithology::Limestone => 627,
            Lithology::Dolomite => 642,
            Lithology::Chalk => 626,
            Lithology::Conglomerate => 601,
            Lithology::Coal => 658,
            Lithology::Salt => 668,
            Lithology::Crystalline => 718,
            Lithology::Water | Lithology::Other => 0,
        }
    }
}

/// A material of the scene. Layers refer to materials by [`MaterialId`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Unique name, used by scene files to refer to the material.
    pub name: String,
    /// Display colour.
    pub color: Rgb,
    /// Opacity in `0..=1` (water is usually translucent).
    pub opacity: f64,
    /// What the material is.
    pub lithology: Lithology,
    /// Layers whose materials share a group draw no separator line between them.
    pub group: Option<String>,
    /// Athy's compaction parameters `[phi0, c per km]`, instead of the lithology's defaults
    /// ([`crate::compaction::default_athy`]).
    pub athy: Option<[f64; 2]>,
    /// The rock pattern drawn over the colour, an FGDC number of [`PATTERNS`], or 0 for none;
    /// `None` takes the lithology's ([`Lithology::pattern`]).
    pub pattern: Option<u16>,
    /// The pattern's size, times its nominal one (1).
    pub pattern_scale: f64,
}

/// The rock patterns geosketch draws, by their numbers in the FGDC Digital Cartographic
/// Standard for Geologic Map Symbolization (FGDC-STD-013-2006, section 37), with their names.
pub const PATTERNS: [(u16, &str); 12] = [
    (601, "conglomerate"),
    (607, "massive sandstone"),
    (608, "bedded sandstone"),
    (616, "siltstone"),
    (620, "shale"),
    (626, "chalk"),
    (627, "limestone"),
    (642, "dolomite"),
    (658, "coal"),
    (668, "salt"),
    (705, "schist"),
    (718, "granite"),
];

/// The range a pattern's scale may take.
pub const PATTERN_SCALES: std::ops::RangeInclusive<f64> = 0.25..=8.0;

impl Material {
    /// A material of `lithology` without a group or Athy parameters of its own.
    pub fn new(name: &str, color: [u8; 3], lithology: Lithology, opacity: f64) -> Material {
        Material {
            name: name.into(),
            color: Rgb(color),
            opacity,
            lithology,
            group: None,
            athy: None,
            pattern: None,
            pattern_scale: 1.0,
        }
    }

    /// The rock pattern drawn over it (an FGDC number of [`PATTERNS`], 0 for none).
    pub fn pattern_code(&self) -> u16 {
        self.pattern.unwrap_or(self.lithology.pattern())
    }

    /// Checks the pattern: a known number or 0, a scale in [`PATTERN_SCALES`].
    pub fn check_pattern(&self) -> Result<(), String> {
        if let Some(code) = self.pattern
            && code != 0
            && !PATTERNS.iter().any(|(c, _)| *c == code)
        {
            let known: Vec<String> = PATTERNS.iter().map(|(c, _)| c.to_string()).collect();
            return Err(format!(
                "pattern {code} is not one geosketch draws; known: {} (or \"none\")",
                known.join(", ")
            ));
        }
        if !(self.pattern_scale.is_finite() && PATTERN_SCALES.contains(&self.pattern_scale)) {
            return Err(format!(
                "pattern_scale must be between {} and {}, got {}",
                PATTERN_SCALES.start(),
                PATTERN_SCALES.end(),
                self.pattern_scale
            ));
        }
        Ok(())
    }

    /// True for water, which deposits sink beneath.
    pub fn is_water(&self) -> bool {
        self.lithology == Lithology::Water
    }

    /// How the material compacts, if it does.
    pub fn compaction(&self) -> Option<crate::compaction::Athy> {
        if self.is_water() {
            return None;
        }
        self.athy
            .or_else(|| crate::compaction::default_athy(self.lithology))
            .and_then(crate::compaction::Athy::from_pair)
    }
}

/// The palette a new sketch starts from: common sediments and translucent water. Tests and
/// benchmarks take their materials from it too, so there is one set of colours.
pub fn palette() -> Vec<Material> {
    vec![
        Material::new("sandstone", [0xd9, 0xb4, 0x5e], Lithology::Sandstone, 1.0),
        Material::new("shale", [0x6f, 0x7d, 0x62], Lithology::Shale, 1.0),
        Material::new("limestone", [0x9d, 0xb8, 0xc8], Lithology::Limestone, 1.0),
        Material::new("mudstone", [0xa3, 0x92, 0x7a], Lithology::Shale, 1.0),
        Material::new(
            "conglomerate",
            [0xb0, 0x8a, 0x60],
            Lithology::Conglomerate,
            1.0,
        ),
        Material::new("water", [0x3d, 0x7f, 0xd9], Lithology::Water, 0.6),
    ]
}

/// Materials of [`palette`] picked by name, in the order given (names not in the palette are
/// left out).
pub fn palette_of(names: &[&str]) -> Vec<Material> {
    let all = palette();
    names
        .iter()
        .filter_map(|n| all.iter().find(|m| m.name == *n).cloned())
        .collect()
}

/// Index of a material in the scene's material list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct MaterialId(pub u32);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_colours() {
        assert_eq!(Rgb::parse_hex("#e6c35c"), Some(Rgb([0xe6, 0xc3, 0x5c])));
        assert_eq!(Rgb::parse_hex("#E6C35C"), Some(Rgb([0xe6, 0xc3, 0x5c])));
        assert_eq!(Rgb::parse_hex("e6c35c"), None);
        assert_eq!(Rgb::parse_hex("#e6c35"), None);
        assert_eq!(Rgb::parse_hex("#e6c35g"), None);
        assert_eq!(Rgb::parse_hex("#é6c35c"), None);
        assert_eq!(Rgb([0xe6, 0xc3, 0x5c]).to_string(), "#e6c35c");
    }

    #[test]
    fn lithology_names_round_trip() {
        for l in Lithology::ALL {
            assert_eq!(Lithology::from_name(l.name()), Some(l));
        }
        assert_eq!(Lithology::from_name("granite"), None);
    }
}
