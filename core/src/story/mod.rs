//! Stories: a scene played through time, for a film (the thesis's Paper 2, chapter 3.3).
//! Stories told with key-frames are in [`Story`]; this part is the quick story every scene
//! has, *the history*: each event appears in turn
//! over its own share of the film, grown instead of popping in. A layer or a deposit thickens
//! from nothing, a river or an erosion cuts down, a fault slips and a fold rises from zero, the
//! sea rises from where it stood before, and a sequence's keys come one after the other with
//! the steps that lead to them (the first two keys from the start). A horizon drawn on sections appears whole: how far it has
//! come depends on the surface it meets, which only an evaluation knows.
//!
//! Time is counted in events: at time `t` the first `floor(t)` events are whole and the next
//! one is `t - floor(t)` of the way through its making ([`history_at`]).

use serde::{Deserialize, Serialize};

use crate::event::{Event, EventKind};
use crate::scene::Scene;

pub(crate) mod json;
mod keys;
pub mod quick;
pub(crate) mod wire;
pub(crate) use keys::check_stories;
pub use keys::{
    CameraKey, EventKey, EventValue, Key, MAX_CAPTION, MAX_HIDDEN, MAX_KEYS, MAX_SHOT_S, MAX_SHOTS,
    MAX_STORIES, Shot, Story, StoryFrame,
};

/// How a value goes from where it starts to where it ends.
// wire: append only, do not reorder (the binary format stores the variant index).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Ease {
    /// At a constant rate.
    Linear,
    /// Slow at both ends, fastest halfway (smoothstep).
    #[default]
    InOut,
}

impl Ease {
    /// The share of the way done at the share `f` of the time (both 0 to 1; `f` outside is
    /// clamped, NaN is 0).
    pub fn at(self, f: f64) -> f64 {
        let f = if f.is_nan() { 0.0 } else { f.clamp(0.0, 1.0) };
        match self {
            Ease::Linear => f,
            Ease::InOut => f * f * (3.0 - 2.0 * f),
        }
    }
}

/// The event `kind` the share `f` (0 to 1) of the way through its making, in a scene whose
/// sea stood at `sea_before_m` before it (`None`: no sea yet, it rises from the floor).
/// `None` while nothing of it shows (`f` of 0 or less, or NaN); the event itself from 1 on.
pub fn grown(kind: &EventKind, f: f64, sea_before_m: Option<f64>) -> Option<EventKind> {
    if f.is_nan() || f <= 0.0 {
        return None;
    }
    if f >= 1.0 {
        return Some(kind.clone());
    }
    let mut k = kind.clone();
    match &mut k {
        EventKind::Layer(l) => l.thickness_m *= f,
        EventKind::River(r) => r.params.depth_m *= f,
        EventKind::Area(a) => a.params.height_m *= f,
        EventKind::Sequence(s) => {
            // A sequence has two keys at least: the first stretch from the start.
            let keys = s.keys.len();
            if keys > 2 {
                let stretches = (f * (keys - 1) as f64).ceil() as usize;
                s.keys.truncate((1 + stretches).clamp(2, keys));
            }
        }
        EventKind::Sea(s) => {
            let from = sea_before_m.unwrap_or(0.0);
            s.level_m = from + (s.level_m - from) * f;
        }
        EventKind::Fault(fault) => fault.slip_m = fault.slip_m.map(|v| v * f),
        EventKind::Fold(fold) => {
            for p in fold.sections.iter_mut().flat_map(|c| c.curve.iter_mut()) {
                p[1] *= f;
            }
        }
        // A surface appears whole.
        EventKind::Horizon(_) | EventKind::Terrain(_) => {}
    }
    Some(k)
}

/// The scene at time `t` of its history (in events, 0 to its event count; clamped): the
/// events before `floor(t)` whole, the next one grown by `ease` of the share of its time gone.
/// Each event keeps its uid, so an engine updates only what the growing event changes.
pub fn history_at(scene: &Scene, t: f64, ease: Ease) -> Scene {
    let n = scene.events.len();
    let t = if t.is_nan() {
        0.0
    } else {
        t.clamp(0.0, n as f64)
    };
    let whole = (t.floor() as usize).min(n);
    let mut out = scene.truncated(whole);
    if let Some(next) = scene.events.get(whole)
        && let Some(kind) = grown(&next.kind, ease.at(t - whole as f64), out.sea_level_m())
    {
        out.events.push(Event {
            kind,
            ..next.clone()
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::event::SequenceTemplate;

    fn scene(json: &str) -> Scene {
        crate::json::scene_from_json(json).unwrap()
    }

    /// Scenes with every kind of event between them.
    fn examples() -> Vec<Scene> {
        vec![
            scene(include_str!("../../../assets/scenes/composite.json")),
            scene(include_str!(
                "../../../assets/scenes/paper-a7-fold-fault.json"
            )),
            scene(include_str!(
                "../../../assets/scenes/paper-a-fold-river.json"
            )),
        ]
    }

    #[test]
    fn easing_keeps_its_ends_and_never_goes_back() {
        for ease in [Ease::Linear, Ease::InOut] {
            assert_eq!(ease.at(0.0), 0.0);
            assert_eq!(ease.at(1.0), 1.0);
            assert_eq!(ease.at(-3.0), 0.0);
            assert_eq!(ease.at(f64::NAN), 0.0);
            let mut last = 0.0;
            for k in 0..=100 {
                let v = ease.at(f64::from(k) / 100.0);
                assert!(v >= last && v <= 1.0, "{ease:?} at {k}");
                last = v;
            }
        }
        assert!(Ease::InOut.at(0.1) < 0.1 && Ease::InOut.at(0.9) > 0.9);
    }

    #[test]
    fn at_each_event_the_history_is_the_scene_cut_there() {
        for s in examples() {
            let n = s.events.len();
            for i in 0..=n {
                for ease in [Ease::Linear, Ease::InOut] {
                    assert_eq!(history_at(&s, i as f64, ease), s.truncated(i), "at {i}");
                }
            }
            assert_eq!(history_at(&s, n as f64 + 5.0, Ease::Linear), s.truncated(n));
            assert_eq!(history_at(&s, -1.0, Ease::Linear), s.truncated(0));
        }
    }

    #[test]
    fn between_events_the_next_one_grows_and_the_scene_stays_valid() {
        for s in examples() {
            for k in 0..(s.events.len() * 8) {
                let t = k as f64 / 8.0 + 0.01;
                let h = history_at(&s, t, Ease::InOut);
                assert!(h.validate().is_ok(), "at {t}: {:?}", h.validate());
                let whole = t.floor() as usize;
                assert_eq!(h.events.len(), (whole + 1).min(s.events.len()));
                assert_eq!(h.events[..whole], s.events[..whole]);
                let (grown, event) = (&h.events[whole], &s.events[whole]);
                assert_eq!((grown.uid, &grown.name), (event.uid, &event.name));
            }
        }
    }

    #[test]
    fn each_kind_grows_from_nothing_to_itself() {
        let mut kinds: Vec<EventKind> = examples()
            .into_iter()
            .flat_map(|s| s.events.into_iter().map(|e| e.kind))
            .collect();
        kinds.dedup_by_key(|k| k.name());
        for kind in &kinds {
            assert_eq!(grown(kind, 0.0, None), None);
            assert_eq!(grown(kind, 1.0, None).as_ref(), Some(kind));
            let half = grown(kind, 0.5, Some(10.0)).unwrap();
            match (&half, kind) {
                (EventKind::Layer(a), EventKind::Layer(b)) => {
                    assert_eq!(a.thickness_m, b.thickness_m / 2.0);
                }
                (EventKind::River(a), EventKind::River(b)) => {
                    assert_eq!(a.params.depth_m, b.params.depth_m / 2.0);
                    assert_eq!(a.paths, b.paths);
                }
                (EventKind::Area(a), EventKind::Area(b)) => {
                    assert_eq!(a.params.height_m, b.params.height_m / 2.0);
                }
                (EventKind::Sea(a), EventKind::Sea(b)) => {
                    assert_eq!(a.level_m, 10.0 + (b.level_m - 10.0) / 2.0);
                }
                (EventKind::Fault(a), EventKind::Fault(b)) => {
                    assert_eq!(a.slip_m, b.slip_m.map(|v| v / 2.0));
                    assert_eq!(a.trace, b.trace);
                }
                (EventKind::Fold(a), EventKind::Fold(b)) => {
                    let dz = |f: &crate::event::Fold| -> Vec<f64> {
                        f.sections
                            .iter()
                            .flat_map(|c| c.curve.iter().map(|p| p[1]))
                            .collect()
                    };
                    let halved: Vec<f64> = dz(b).iter().map(|v| v / 2.0).collect();
                    assert_eq!(dz(a), halved);
                }
                (EventKind::Sequence(a), EventKind::Sequence(b)) => {
                    assert!(a.keys.len() >= 2 && a.keys.len() <= b.keys.len());
                    assert_eq!(a.keys[..], b.keys[..a.keys.len()]);
                    assert!(matches!(
                        (&a.template, &b.template),
                        (SequenceTemplate::River(_), SequenceTemplate::River(_))
                            | (SequenceTemplate::Area(_), SequenceTemplate::Area(_))
                    ));
                }
                (EventKind::Horizon(_), EventKind::Horizon(_)) => assert_eq!(&half, kind),
                (a, b) => panic!("{} grew into {}", b.name(), a.name()),
            }
        }
        let names: Vec<&str> = kinds.iter().map(EventKind::name).collect();
        for name in [
            "layer", "river", "area", "sequence", "sea", "fault", "fold", "horizon",
        ] {
            assert!(
                names.contains(&name),
                "no {name} among the examples: {names:?}"
            );
        }
    }
}
