//! Stories as version 9 of `.gsk` wrote them (section `stor`), before key-frames set the
//! staircase, the hidden layers and the layers shown; read and made into today's.

use serde::Deserialize;

use super::{CameraKey, Ease, EventKey, Key, Shot, Story};

#[derive(Deserialize)]
pub(crate) struct StoryV9 {
    name: String,
    shots: Vec<ShotV9>,
}

#[derive(Deserialize)]
struct ShotV9 {
    name: String,
    duration_s: f64,
    keys: Vec<KeyV9>,
}

#[derive(Deserialize)]
struct KeyV9 {
    at_s: f64,
    ease: Ease,
    camera: Option<CameraKey>,
    exploded_gap_m: Option<f64>,
    cut_x_m: Option<f64>,
    cut_y_m: Option<f64>,
    history: Option<f64>,
    events: Vec<EventKey>,
    caption: Option<String>,
}

impl From<StoryV9> for Story {
    fn from(s: StoryV9) -> Story {
        Story {
            name: s.name,
            shots: s
                .shots
                .into_iter()
                .map(|shot| Shot {
                    name: shot.name,
                    duration_s: shot.duration_s,
                    keys: shot
                        .keys
                        .into_iter()
                        .map(|k| Key {
                            at_s: k.at_s,
                            ease: k.ease,
                            camera: k.camera,
                            exploded_gap_m: k.exploded_gap_m,
                            cut_x_m: k.cut_x_m,
                            cut_y_m: k.cut_y_m,
                            history: k.history,
                            events: k.events,
                            caption: k.caption,
                            ..Key::default()
                        })
                        .collect(),
                })
                .collect(),
        }
    }
}
