//! The pen settings: the pressure curve, and whether pressure is simulated from speed where the
//! device gives none. They belong to the device, not to a scene: kept beside the session
//! (`pen.json` in the application-data folder; in the browser, the page's local storage).

use geosketch_input::{PressureCurve, PressureSettings};
use serde::{Deserialize, Serialize};

/// How the pen's pressure is taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct PenSettings {
    /// The curve from the pen's pressure to the model's.
    pub curve: PressureCurve,
    /// Without pressure from the device, a slow stroke presses harder than a fast one.
    pub from_speed: bool,
}

impl Default for PenSettings {
    fn default() -> Self {
        Self {
            curve: PressureCurve::Linear,
            from_speed: true,
        }
    }
}

impl PenSettings {
    /// The pressure pipeline these settings make.
    pub fn pressure(&self) -> PressureSettings {
        PressureSettings {
            gamma: self.curve.gamma(),
            simulate: self.from_speed,
            ..PressureSettings::default()
        }
    }

    /// The settings as they are kept.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Settings kept earlier (fields it lacks keep their defaults; unknown ones are ignored).
    pub fn from_json(text: &str) -> anyhow::Result<PenSettings> {
        serde_json::from_str(text).map_err(|e| anyhow::anyhow!("the pen settings are damaged: {e}"))
    }
}

/// The settings' file in the application-data folder.
pub(crate) const FILE: &str = "pen.json";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pen_settings_round_trip_and_damage_is_said() {
        let pen = PenSettings {
            curve: PressureCurve::Firm,
            from_speed: false,
        };
        assert_eq!(PenSettings::from_json(&pen.to_json()).unwrap(), pen);
        assert_eq!(
            PenSettings::from_json(r#"{"curve":"Soft","later":1}"#).unwrap(),
            PenSettings {
                curve: PressureCurve::Soft,
                ..PenSettings::default()
            }
        );
        let e = PenSettings::from_json("{\"curve\": 7")
            .unwrap_err()
            .to_string();
        assert!(e.contains("pen settings"), "{e}");
        let p = pen.pressure();
        assert!(!p.simulate && p.gamma == PressureCurve::Firm.gamma());
    }
}
