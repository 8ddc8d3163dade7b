//! Stories in scene JSON (`"stories"`; see `docs/formats.md`): events by their index in
//! `events`, times in seconds, a key-frame's event states as `{"event": 3, "slip": [0, 120]}`.

use serde::{Deserialize, Serialize};

use super::{CameraKey, Ease, EventKey, EventValue, Key, Shot, Story};
use crate::error::Error;
use crate::event::EventUid;
use crate::scene::Scene;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct StoryFile {
    name: String,
    #[serde(default)]
    shots: Vec<ShotFile>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShotFile {
    #[serde(default, skip_serializing_if = "String::is_empty")]
    name: String,
    seconds: f64,
    #[serde(default)]
    keys: Vec<KeyFile>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct KeyFile {
    at: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ease: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    camera: Option<CameraFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    exploded_gap: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    cut_x: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    cut_y: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    history: Option<f64>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    events: Vec<EventKeyFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    caption: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    staircase: Option<bool>,
    /// Events by index.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    hidden: Option<Vec<usize>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    layers_shown: Option<u32>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    azimuth: f64,
    elevation: f64,
    distance: f64,
    target: [f64; 3],
    #[serde(default = "one")]
    exaggeration: f64,
}

fn one() -> f64 {
    1.0
}

/// One event's state: exactly one of the values.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct EventKeyFile {
    event: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    slip: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    amplitude: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    sea_level: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    growth: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    path: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    curves: Option<Vec<Vec<[f64; 2]>>>,
}

fn ease_name(e: Ease) -> &'static str {
    match e {
        Ease::Linear => "linear",
        Ease::InOut => "in-out",
    }
}

impl StoryFile {
    /// The story of `stories[i]`, its events by index among `uids` (a scene's events').
    pub(crate) fn into_story(self, i: usize, uids: &[EventUid]) -> Result<Story, Error> {
        let mut shots = Vec::with_capacity(self.shots.len());
        for (s, shot) in self.shots.into_iter().enumerate() {
            let mut keys = Vec::with_capacity(shot.keys.len());
            for (k, key) in shot.keys.into_iter().enumerate() {
                let at = |more: &str| format!("stories[{i}].shots[{s}].keys[{k}]{more}");
                let ease = match key.ease.as_deref() {
                    None | Some("in-out") => Ease::InOut,
                    Some("linear") => Ease::Linear,
                    Some(other) => {
                        return Err(Error::Invalid {
                            at: at(""),
                            problem: format!(
                                "ease must be \"linear\" or \"in-out\", got {other:?}"
                            ),
                        });
                    }
                };
                let mut events = Vec::with_capacity(key.events.len());
                for (j, e) in key.events.into_iter().enumerate() {
                    let at = || at(&format!(".events[{j}]"));
                    let event = *uids.get(e.event).ok_or_else(|| Error::Invalid {
                        at: at(),
                        problem: format!(
                            "event {} is not among the scene's {} events",
                            e.event,
                            uids.len()
                        ),
                    })?;
                    let mut values = Vec::new();
                    values.extend(e.slip.map(EventValue::Slip));
                    values.extend(e.amplitude.map(EventValue::Amplitude));
                    values.extend(e.sea_level.map(EventValue::SeaLevel));
                    values.extend(e.growth.map(EventValue::Growth));
                    if let Some(p) = &e.path {
                        let path = crate::json::stroke("path", p)
                            .map_err(|problem| Error::Invalid { at: at(), problem })?;
                        values.push(EventValue::Path(path));
                    }
                    values.extend(e.curves.map(EventValue::Curves));
                    let [value] =
                        <[EventValue; 1]>::try_from(values).map_err(|v| Error::Invalid {
                            at: at(),
                            problem: format!(
                                "an event's key sets one of slip, amplitude, sea_level, growth, \
                                 path or curves; this one sets {}",
                                v.len()
                            ),
                        })?;
                    events.push(EventKey { event, value });
                }
                let hidden = match key.hidden {
                    None => None,
                    Some(list) => Some(
                        list.into_iter()
                            .map(|e| {
                                uids.get(e).copied().ok_or_else(|| Error::Invalid {
                                    at: at(".hidden"),
                                    problem: format!(
                                        "event {e} is not among the scene's {} events",
                                        uids.len()
                                    ),
                                })
                            })
                            .collect::<Result<Vec<_>, _>>()?,
                    ),
                };
                keys.push(Key {
                    at_s: key.at,
                    ease,
                    camera: key.camera.map(|c| CameraKey {
                        azimuth_deg: c.azimuth,
                        elevation_deg: c.elevation,
                        distance_m: c.distance,
                        target: c.target,
                        exaggeration: c.exaggeration,
                    }),
                    exploded_gap_m: key.exploded_gap,
                    cut_x_m: key.cut_x,
                    cut_y_m: key.cut_y,
                    history: key.history,
                    events,
                    caption: key.caption,
                    staircase: key.staircase,
                    hidden,
                    layers_shown: key.layers_shown,
                });
            }
            shots.push(Shot {
                name: shot.name,
                duration_s: shot.seconds,
                keys,
            });
        }
        Ok(Story {
            name: self.name,
            shots,
        })
    }

    /// The story as scene JSON writes it; keys for events `scene` does not have are left
    /// out.
    pub(crate) fn from_story(story: &Story, scene: &Scene) -> StoryFile {
        StoryFile {
            name: story.name.clone(),
            shots: story
                .shots
                .iter()
                .map(|shot| ShotFile {
                    name: shot.name.clone(),
                    seconds: shot.duration_s,
                    keys: shot
                        .keys
                        .iter()
                        .map(|k| KeyFile {
                            at: k.at_s,
                            ease: (k.ease != Ease::InOut).then(|| ease_name(k.ease).to_string()),
                            camera: k.camera.map(|c| CameraFile {
                                azimuth: c.azimuth_deg,
                                elevation: c.elevation_deg,
                                distance: c.distance_m,
                                target: c.target,
                                exaggeration: c.exaggeration,
                            }),
                            exploded_gap: k.exploded_gap_m,
                            cut_x: k.cut_x_m,
                            cut_y: k.cut_y_m,
                            history: k.history,
                            events: k
                                .events
                                .iter()
                                .filter_map(|e| {
                                    let mut f = EventKeyFile {
                                        event: scene.index_of(e.event)?,
                                        slip: None,
                                        amplitude: None,
                                        sea_level: None,
                                        growth: None,
                                        path: None,
                                        curves: None,
                                    };
                                    match &e.value {
                                        EventValue::Slip(v) => f.slip = Some(*v),
                                        EventValue::Amplitude(v) => f.amplitude = Some(*v),
                                        EventValue::SeaLevel(v) => f.sea_level = Some(*v),
                                        EventValue::Growth(v) => f.growth = Some(*v),
                                        EventValue::Path(p) => {
                                            f.path = Some(crate::json::points_file(p));
                                        }
                                        EventValue::Curves(c) => f.curves = Some(c.clone()),
                                    }
                                    Some(f)
                                })
                                .collect(),
                            caption: k.caption.clone(),
                            staircase: k.staircase,
                            hidden: k
                                .hidden
                                .as_ref()
                                .map(|h| h.iter().filter_map(|&u| scene.index_of(u)).collect()),
                            layers_shown: k.layers_shown,
                        })
                        .collect(),
                })
                .collect(),
        }
    }
}
