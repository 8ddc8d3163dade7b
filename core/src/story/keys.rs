//! Stories told with key-frames (the thesis's Paper 2, figures 3.3 and 4.3; Paper C, figure
//! C.2): a story is a list of shots, each a few seconds long, and a shot's key-frames set, at
//! moments within it, the camera, the view, the state of events (a fault's slip, a fold's
//! amplitude, the sea level, how far an event has grown, the path of a river or the outline of
//! an area) and a caption. Between two key-frames that set a value it eases from one to the
//! other; before the first and after the last it holds. A curve goes from one key's shape to
//! the next by arc length, as a sequence's keys do ([`crate::imprint`]), so that its ends and
//! its even spacing are kept.
//!
//! Each shot stands alone: what its keys do not set is as the scene has it. A key-frame that
//! names an event the scene no longer has, or sets what that kind of event does not have, is
//! kept but does nothing, so that deleting a fault does not make the scene's story invalid.

use serde::{Deserialize, Serialize};

use super::{Ease, grown, history_at};
use crate::event::{EventKind, EventUid};
use crate::scene::Scene;
use crate::stroke::Stroke;

/// The most stories a scene holds, shots a story holds and key-frames a shot holds.
pub const MAX_STORIES: usize = 64;
/// See [`MAX_STORIES`].
pub const MAX_SHOTS: usize = 256;
/// See [`MAX_STORIES`].
pub const MAX_KEYS: usize = 256;
/// The longest shot, seconds.
pub const MAX_SHOT_S: f64 = 600.0;
/// The longest caption, characters.
pub const MAX_CAPTION: usize = 400;
/// The most events a key-frame hides.
pub const MAX_HIDDEN: usize = 4096;

/// A story: shots one after the other.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Story {
    /// Its name, unique in the scene (`geosketch animate --story NAME`).
    pub name: String,
    /// The shots, in the order they play.
    pub shots: Vec<Shot>,
}

/// A shot: a stretch of the story with key-frames in it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Shot {
    /// Its name (may be empty).
    pub name: String,
    /// How long it plays, seconds.
    pub duration_s: f64,
    /// Its key-frames, by time.
    pub keys: Vec<Key>,
}

/// A key-frame: what holds at a moment of a shot. Every part is optional.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Key {
    /// When, seconds from the start of the shot.
    pub at_s: f64,
    /// How values come to this key from the key before.
    pub ease: Ease,
    /// Where the camera is.
    pub camera: Option<CameraKey>,
    /// The gap between the layers of the exploded view, metres.
    pub exploded_gap_m: Option<f64>,
    /// The cut at this x, metres: the block east of it is removed (south-east of it when
    /// `cut_y_m` is set too).
    pub cut_x_m: Option<f64>,
    /// The cut at this y, metres: the block south of it is removed.
    pub cut_y_m: Option<f64>,
    /// How far through the scene's history the model is, in events ([`history_at`]):
    /// `2.5` shows the first two events whole and the third half made. The events' states
    /// the keys set apply to what the history shows.
    pub history: Option<f64>,
    /// The state of events.
    pub events: Vec<EventKey>,
    /// Text shown over the picture from this key on (an empty one ends the caption before).
    pub caption: Option<String>,
    /// The staircase view on or off, from this key on (it does not ease).
    pub staircase: Option<bool>,
    /// The events whose layers are hidden, from this key on (it does not ease). Events the
    /// scene no longer has are ignored.
    pub hidden: Option<Vec<EventUid>>,
    /// Only the layers of the scene's first this many events are shown, as they are at the
    /// end (the time slider's *final* mode), from this key on; `history` is its other mode.
    pub layers_shown: Option<u32>,
}

/// Where the camera is at a key-frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraKey {
    /// Compass direction the camera looks from, degrees. Not wrapped: from 0 to 360 is one
    /// turn around the block.
    pub azimuth_deg: f64,
    /// Angle above the horizon, degrees.
    pub elevation_deg: f64,
    /// Distance from the target, metres.
    pub distance_m: f64,
    /// The point looked at.
    pub target: [f64; 3],
    /// Vertical exaggeration.
    pub exaggeration: f64,
}

/// The state a key-frame gives one event.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventKey {
    /// The event.
    pub event: EventUid,
    /// What of it.
    pub value: EventValue,
}

/// What a key-frame sets of an event.
// wire: append only, do not reorder (the binary format stores the variant index).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum EventValue {
    /// A fault's slip in map view, metres.
    Slip([f64; 2]),
    /// A fold's displacement, as a share of the one drawn (1 as drawn, 0 flat).
    Amplitude(f64),
    /// A sea's level, metres above the floor of the box.
    SeaLevel(f64),
    /// How far the event is through its making, 0 to 1 ([`grown`]).
    Growth(f64),
    /// A river's path (its first) or an area's outline.
    Path(Stroke),
    /// A horizon's or a fold's curves, `[s, z]` (a fold's `[s, dz]`), one for each of the
    /// sections it is drawn on, in its order.
    Curves(Vec<Vec<[f64; 2]>>),
}

impl EventValue {
    /// The name of what it sets, as files write it.
    pub fn name(&self) -> &'static str {
        match self {
            EventValue::Slip(_) => "slip",
            EventValue::Amplitude(_) => "amplitude",
            EventValue::SeaLevel(_) => "sea_level",
            EventValue::Growth(_) => "growth",
            EventValue::Path(_) => "path",
            EventValue::Curves(_) => "curves",
        }
    }

    /// Whether two values set the same thing (and so ease into one another).
    fn same_channel(&self, other: &EventValue) -> bool {
        std::mem::discriminant(self) == std::mem::discriminant(other)
    }

    /// Whether an event of `kind` has what this value sets.
    pub fn fits(&self, kind: &EventKind) -> bool {
        matches!(
            (self, kind),
            (EventValue::Slip(_), EventKind::Fault(_))
                | (EventValue::Amplitude(_), EventKind::Fold(_))
                | (EventValue::SeaLevel(_), EventKind::Sea(_))
                | (EventValue::Growth(_), _)
                | (
                    EventValue::Path(_),
                    EventKind::River(_) | EventKind::Area(_)
                )
                | (
                    EventValue::Curves(_),
                    EventKind::Horizon(_) | EventKind::Fold(_)
                )
        )
    }
}

/// A story at one moment: the scene as it then is, and the view's parts its keys set.
#[derive(Clone, Debug, PartialEq)]
pub struct StoryFrame {
    /// The scene, its events as the keys set them.
    pub scene: Scene,
    /// The camera, if a key sets it.
    pub camera: Option<CameraKey>,
    /// The exploded view's gap, if a key sets it.
    pub exploded_gap_m: Option<f64>,
    /// The cut at x, if a key sets it.
    pub cut_x_m: Option<f64>,
    /// The cut at y, if a key sets it.
    pub cut_y_m: Option<f64>,
    /// The caption shown, if any.
    pub caption: Option<String>,
    /// The staircase view, if a key sets it.
    pub staircase: Option<bool>,
    /// The events hidden, if a key sets them.
    pub hidden: Option<Vec<EventUid>>,
    /// Only the layers of the first this many events shown, if a key sets it.
    pub layers_shown: Option<usize>,
}

impl Story {
    /// How long the story plays, seconds.
    pub fn duration_s(&self) -> f64 {
        self.shots.iter().map(|s| s.duration_s).sum()
    }

    /// The story at `t_s` seconds from its start (clamped to the story; NaN is its start).
    pub fn at(&self, scene: &Scene, t_s: f64) -> StoryFrame {
        let mut t = if t_s.is_nan() { 0.0 } else { t_s.max(0.0) };
        for (k, shot) in self.shots.iter().enumerate() {
            if t <= shot.duration_s || k + 1 == self.shots.len() {
                return shot.at(scene, t.min(shot.duration_s));
            }
            t -= shot.duration_s;
        }
        StoryFrame {
            scene: scene.clone(),
            camera: None,
            exploded_gap_m: None,
            cut_x_m: None,
            cut_y_m: None,
            caption: None,
            staircase: None,
            hidden: None,
            layers_shown: None,
        }
    }

    /// What is wrong with the story, if anything (`at` names where, as in `shots[1].keys[0]`).
    pub fn check(&self) -> Result<(), (String, String)> {
        if self.name.trim().is_empty() {
            return Err((String::new(), "a story needs a name".into()));
        }
        if self.shots.len() > MAX_SHOTS {
            return Err((
                String::new(),
                format!(
                    "{} shots; a story holds at most {MAX_SHOTS}",
                    self.shots.len()
                ),
            ));
        }
        for (i, shot) in self.shots.iter().enumerate() {
            shot.check()
                .map_err(|(at, p)| (format!(".shots[{i}]{at}"), p))?;
        }
        Ok(())
    }
}

/// The values of one channel at the keys that set it: `(key index, value)`.
fn around<'a, T>(keys: &'a [Key], t: f64, get: impl Fn(&'a Key) -> Option<T>) -> Option<Span<T>> {
    let mut before: Option<(usize, T)> = None;
    let mut after: Option<(usize, T)> = None;
    for (k, key) in keys.iter().enumerate() {
        let Some(v) = get(key) else { continue };
        if key.at_s <= t {
            before = Some((k, v));
        } else {
            after = Some((k, v));
            break;
        }
    }
    match (before, after) {
        (Some((_, a)), None) => Some(Span::Hold(a)),
        (None, Some((_, b))) => Some(Span::Hold(b)),
        (Some((i, a)), Some((j, b))) => {
            let (t0, t1) = (keys[i].at_s, keys[j].at_s);
            let f = keys[j].ease.at((t - t0) / (t1 - t0));
            Some(Span::Between(a, b, f))
        }
        (None, None) => None,
    }
}

/// Where a channel stands between its keys.
enum Span<T> {
    /// At one value (before the first key, after the last, or at a key).
    Hold(T),
    /// The share `f` of the way from one value to the next.
    Between(T, T, f64),
}

impl<T: Clone> Span<T> {
    fn value(self, mix: impl Fn(&T, &T, f64) -> T) -> T {
        match self {
            Span::Hold(v) => v,
            Span::Between(a, _, f) if f <= 0.0 => a,
            Span::Between(_, b, f) if f >= 1.0 => b,
            Span::Between(a, b, f) => mix(&a, &b, f),
        }
    }
}

fn lerp(a: f64, b: f64, f: f64) -> f64 {
    a + (b - a) * f
}

impl Shot {
    /// The shot at `t` seconds from its start.
    pub fn at(&self, scene: &Scene, t: f64) -> StoryFrame {
        let keys = &self.keys;
        // The history first, counted in the scene's own events; then the events' states.
        let mut out = match around(keys, t, |k| k.history) {
            Some(span) => history_at(scene, span.value(|a, b, f| lerp(*a, *b, f)), Ease::Linear),
            None => scene.clone(),
        };
        // Each event and what of it the keys set, in the order first set.
        let mut channels: Vec<(EventUid, &EventValue)> = Vec::new();
        for e in keys.iter().flat_map(|k| &k.events) {
            if !channels
                .iter()
                .any(|(u, v)| *u == e.event && v.same_channel(&e.value))
            {
                channels.push((e.event, &e.value));
            }
        }
        let mut gone = Vec::new();
        for (uid, like) in channels {
            let Some(index) = out.index_of(uid) else {
                continue;
            };
            let span = around(keys, t, |k| {
                k.events
                    .iter()
                    .find(|e| e.event == uid && e.value.same_channel(like))
                    .map(|e| e.value.clone())
            });
            let Some(span) = span else { continue };
            let kind = &out.events[index].kind;
            let value = span.value(|a, b, f| mix(a, b, f, kind));
            let sea_before = out.events[..index]
                .iter()
                .rev()
                .find_map(|e| match &e.kind {
                    EventKind::Sea(s) => Some(s.level_m),
                    _ => None,
                });
            match apply(&out.events[index].kind, &value, sea_before) {
                Some(kind) => out.events[index].kind = kind,
                // Not grown at all yet: the event is not there.
                None => gone.push(uid),
            }
        }
        out.events.retain(|e| !gone.contains(&e.uid));
        StoryFrame {
            scene: out,
            camera: around(keys, t, |k| k.camera).map(|s| {
                s.value(|a, b, f| CameraKey {
                    azimuth_deg: lerp(a.azimuth_deg, b.azimuth_deg, f),
                    elevation_deg: lerp(a.elevation_deg, b.elevation_deg, f),
                    // Zooming feels even when the distance changes by equal ratios.
                    distance_m: (lerp(a.distance_m.ln(), b.distance_m.ln(), f)).exp(),
                    target: [0, 1, 2].map(|c| lerp(a.target[c], b.target[c], f)),
                    exaggeration: lerp(a.exaggeration, b.exaggeration, f),
                })
            }),
            exploded_gap_m: around(keys, t, |k| k.exploded_gap_m)
                .map(|s| s.value(|a, b, f| lerp(*a, *b, f))),
            cut_x_m: around(keys, t, |k| k.cut_x_m).map(|s| s.value(|a, b, f| lerp(*a, *b, f))),
            cut_y_m: around(keys, t, |k| k.cut_y_m).map(|s| s.value(|a, b, f| lerp(*a, *b, f))),
            // A caption holds until the next one; it does not ease.
            caption: keys
                .iter()
                .filter(|k| k.at_s <= t)
                .filter_map(|k| k.caption.clone())
                .next_back()
                .filter(|c| !c.is_empty()),
            // These switch at their key; they hold before the first as after the last.
            staircase: around(keys, t, |k| k.staircase).map(|s| s.value(|a, _, _| *a)),
            hidden: around(keys, t, |k| k.hidden.as_ref()).map(|s| s.value(|a, _, _| a).clone()),
            layers_shown: around(keys, t, |k| k.layers_shown)
                .map(|s| s.value(|a, _, _| *a) as usize),
        }
    }

    fn check(&self) -> Result<(), (String, String)> {
        let err = |at: String, p: String| Err((at, p));
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= MAX_SHOT_S)
        {
            return err(
                String::new(),
                format!(
                    "a shot lasts more than 0 and at most {MAX_SHOT_S} s, got {}",
                    self.duration_s
                ),
            );
        }
        if self.keys.len() > MAX_KEYS {
            return err(
                String::new(),
                format!(
                    "{} key-frames; a shot holds at most {MAX_KEYS}",
                    self.keys.len()
                ),
            );
        }
        let mut last = f64::NEG_INFINITY;
        for (i, k) in self.keys.iter().enumerate() {
            let at = format!(".keys[{i}]");
            if !(k.at_s.is_finite() && (0.0..=self.duration_s).contains(&k.at_s)) {
                return err(
                    at,
                    format!(
                        "a key-frame is within its shot (0 to {} s), got {}",
                        self.duration_s, k.at_s
                    ),
                );
            }
            if k.at_s <= last {
                return err(
                    at,
                    "key-frames are in time order, none at the same time".into(),
                );
            }
            last = k.at_s;
            k.check().map_err(|p| (at, p))?;
        }
        Ok(())
    }
}

impl Key {
    fn check(&self) -> Result<(), String> {
        let finite = |what: &str, v: &[f64]| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(format!("{what} must be a number, got {v:?}"))
            }
        };
        if let Some(c) = &self.camera {
            finite(
                "the camera",
                &[c.azimuth_deg, c.elevation_deg, c.distance_m, c.exaggeration],
            )?;
            finite("the camera's target", &c.target)?;
            if !(c.distance_m > 0.0
                && (-90.0..=90.0).contains(&c.elevation_deg)
                && (1.0..=10.0).contains(&c.exaggeration))
            {
                return Err("the camera is at a positive distance, -90 to 90 degrees up, with an exaggeration of 1 to 10".into());
            }
        }
        if let Some(g) = self.exploded_gap_m {
            finite("the exploded gap", &[g])?;
            if g < 0.0 {
                return Err(format!("the exploded gap is 0 or more, got {g}"));
            }
        }
        finite(
            "the cuts",
            &[self.cut_x_m.unwrap_or(0.0), self.cut_y_m.unwrap_or(0.0)],
        )?;
        if let Some(h) = self.history {
            finite("the history", &[h])?;
            if h < 0.0 {
                return Err(format!("the history is 0 or more events, got {h}"));
            }
        }
        if self.hidden.as_ref().is_some_and(|h| h.len() > MAX_HIDDEN) {
            return Err(format!("a key-frame hides at most {MAX_HIDDEN} events"));
        }
        if self
            .caption
            .as_ref()
            .is_some_and(|c| c.chars().count() > MAX_CAPTION)
        {
            return Err(format!("a caption has at most {MAX_CAPTION} characters"));
        }
        for (j, e) in self.events.iter().enumerate() {
            let bad = |p: String| format!("events[{j}] ({}): {p}", e.value.name());
            match &e.value {
                EventValue::Slip(s) => finite("the slip", s).map_err(bad)?,
                EventValue::Amplitude(a) => finite("the amplitude", &[*a]).map_err(bad)?,
                EventValue::SeaLevel(l) => finite("the sea level", &[*l]).map_err(bad)?,
                EventValue::Growth(g) => {
                    finite("the growth", &[*g]).map_err(bad)?;
                    if !(0.0..=1.0).contains(g) {
                        return Err(bad(format!("the growth is 0 to 1, got {g}")));
                    }
                }
                EventValue::Path(p) => {
                    if p.len() < 2
                        || p.points
                            .iter()
                            .any(|q| !(q.x.is_finite() && q.y.is_finite()))
                    {
                        return Err(bad("a path has two points or more, each a number".into()));
                    }
                }
                EventValue::Curves(curves) => {
                    for c in curves {
                        crate::section::check_curve(c).map_err(bad)?;
                    }
                }
            }
            if self.events[..j]
                .iter()
                .any(|o| o.event == e.event && o.value.same_channel(&e.value))
            {
                return Err(bad("the key-frame sets it twice".into()));
            }
        }
        Ok(())
    }
}

/// The value the share `f` of the way from `a` to `b` (of the same channel), for an event of
/// `kind` (an area's outline is closed).
fn mix(a: &EventValue, b: &EventValue, f: f64, kind: &EventKind) -> EventValue {
    match (a, b) {
        (EventValue::Slip(a), EventValue::Slip(b)) => {
            EventValue::Slip([lerp(a[0], b[0], f), lerp(a[1], b[1], f)])
        }
        (EventValue::Amplitude(a), EventValue::Amplitude(b)) => {
            EventValue::Amplitude(lerp(*a, *b, f))
        }
        (EventValue::SeaLevel(a), EventValue::SeaLevel(b)) => EventValue::SeaLevel(lerp(*a, *b, f)),
        (EventValue::Growth(a), EventValue::Growth(b)) => EventValue::Growth(lerp(*a, *b, f)),
        (EventValue::Path(a), EventValue::Path(b)) => {
            let closed = matches!(kind, EventKind::Area(_));
            EventValue::Path(crate::imprint::morph(a, b, f, closed))
        }
        (EventValue::Curves(a), EventValue::Curves(b)) if a.len() == b.len() => {
            EventValue::Curves(a.iter().zip(b).map(|(a, b)| morph_curve(a, b, f)).collect())
        }
        _ => a.clone(),
    }
}

/// The event `kind` with `value` set; `None` when a growth of 0 leaves nothing of it. A value
/// the kind does not have changes nothing.
fn apply(kind: &EventKind, value: &EventValue, sea_before_m: Option<f64>) -> Option<EventKind> {
    let mut k = kind.clone();
    match (value, &mut k) {
        (EventValue::Slip(s), EventKind::Fault(f)) => f.slip_m = *s,
        (EventValue::Amplitude(a), EventKind::Fold(fold)) => {
            for p in fold.sections.iter_mut().flat_map(|c| c.curve.iter_mut()) {
                p[1] *= a;
            }
        }
        (EventValue::SeaLevel(l), EventKind::Sea(s)) => s.level_m = *l,
        (EventValue::Growth(g), _) => return grown(kind, *g, sea_before_m),
        (EventValue::Path(p), EventKind::River(r)) => {
            if let Some(first) = r.paths.first_mut() {
                *first = p.clone();
            }
        }
        (EventValue::Path(p), EventKind::Area(a)) => a.contour = p.clone(),
        (EventValue::Curves(c), EventKind::Horizon(h)) if c.len() == h.sections.len() => {
            for (section, curve) in h.sections.iter_mut().zip(c) {
                section.curve = curve.clone();
            }
        }
        (EventValue::Curves(c), EventKind::Fold(f)) if c.len() == f.sections.len() => {
            for (section, curve) in f.sections.iter_mut().zip(c) {
                section.curve = curve.clone();
            }
        }
        _ => {}
    }
    Some(k)
}

/// The curve the share `f` (0 to 1) of the way from section curve `a` to `b` (`[s, z]`, `s`
/// increasing): points at the same share of each one's length blended, so that the ends go to
/// the ends and the spacing stays even. Both run the same way along the section, so neither
/// is turned round, and the blend's `s` still increases. A curve of one point blends with the
/// other's first.
fn morph_curve(a: &[[f64; 2]], b: &[[f64; 2]], f: f64) -> Vec<[f64; 2]> {
    if f <= 0.0 {
        return a.to_vec();
    }
    if f >= 1.0 {
        return b.to_vec();
    }
    if a.len() < 2 || b.len() < 2 {
        let (p, q) = (a[0], b[0]);
        return vec![[lerp(p[0], q[0], f), lerp(p[1], q[1], f)]];
    }
    let n = (a.len() + b.len()).clamp(2, 512);
    let from = Stroke::from_xy(a).resample(n, false);
    let to = Stroke::from_xy(b).resample(n, false);
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(n);
    for p in Stroke::blend(&from, &to, f).points {
        if out.last().is_none_or(|l| p.x > l[0]) {
            out.push([p.x, p.y]);
        }
    }
    out
}

/// What is wrong with a scene's stories, if anything.
pub(crate) fn check_stories(stories: &[Story]) -> Result<(), (String, String)> {
    if stories.len() > MAX_STORIES {
        return Err((
            "stories".into(),
            format!(
                "{} stories; a scene holds at most {MAX_STORIES}",
                stories.len()
            ),
        ));
    }
    for (i, s) in stories.iter().enumerate() {
        s.check()
            .map_err(|(at, p)| (format!("stories[{i}]{at}"), p))?;
        if stories[..i].iter().any(|o| o.name == s.name) {
            return Err((
                format!("stories[{i}]"),
                format!("two stories are named {:?}", s.name),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Model;

    /// The graben of figure 4.3 on a small grid, and a story that opens it: both faults'
    /// slip from nothing to as drawn, the camera turning, a caption.
    fn graben() -> (Scene, Story) {
        let mut scene =
            crate::json::scene_from_json(include_str!("../../../assets/scenes/graben.json"))
                .unwrap();
        scene.grid.columns = [48, 48];
        let faults: Vec<(EventUid, [f64; 2])> = scene
            .events
            .iter()
            .filter_map(|e| match &e.kind {
                EventKind::Fault(f) => Some((e.uid, f.slip_m)),
                _ => None,
            })
            .collect();
        assert_eq!(faults.len(), 2);
        let slips = |share: f64| -> Vec<EventKey> {
            faults
                .iter()
                .map(|(uid, s)| EventKey {
                    event: *uid,
                    value: EventValue::Slip(s.map(|v| v * share)),
                })
                .collect()
        };
        let camera = |azimuth_deg| CameraKey {
            azimuth_deg,
            elevation_deg: 30.0,
            distance_m: 2500.0,
            target: [500.0, 500.0, 100.0],
            exaggeration: 1.0,
        };
        let story = Story {
            name: "graben forming".into(),
            shots: vec![Shot {
                name: "opening".into(),
                duration_s: 4.0,
                keys: vec![
                    Key {
                        at_s: 0.0,
                        camera: Some(camera(200.0)),
                        events: slips(0.0),
                        caption: Some("Extension begins".into()),
                        ..Key::default()
                    },
                    Key {
                        at_s: 4.0,
                        ease: Ease::Linear,
                        camera: Some(camera(240.0)),
                        events: slips(1.0),
                        ..Key::default()
                    },
                ],
            }],
        };
        (scene, story)
    }

    fn columns(scene: &Scene) -> Vec<Vec<crate::column::Interval>> {
        let model = Model::new(scene.clone()).unwrap();
        let [nx, ny] = scene.grid.columns;
        (0..ny)
            .flat_map(|j| (0..nx).map(move |i| (i, j)))
            .map(|(i, j)| model.column(i, j).to_vec())
            .collect()
    }

    #[test]
    fn at_each_key_frame_the_model_is_the_state_it_sets() {
        let (scene, story) = graben();
        story.check().unwrap();
        // At the end: the scene as drawn, every column the same.
        let end = story.at(&scene, 4.0);
        assert_eq!(end.scene, scene);
        assert_eq!(columns(&end.scene), columns(&scene));
        // At the start: the faults have not moved; the layers lie flat as without them.
        let start = story.at(&scene, 0.0);
        let mut closed = scene.clone();
        for e in &mut closed.events {
            if let EventKind::Fault(f) = &mut e.kind {
                f.slip_m = [0.0, 0.0];
            }
        }
        assert_eq!(start.scene, closed);
        assert_eq!(columns(&start.scene), columns(&closed));
        assert_ne!(columns(&start.scene), columns(&scene));
        assert_eq!(start.camera.unwrap().azimuth_deg, 200.0);
        assert_eq!(start.caption.as_deref(), Some("Extension begins"));
    }

    #[test]
    fn between_key_frames_values_ease_and_hold_outside() {
        let (scene, story) = graben();
        let slip = |t: f64| match &story.at(&scene, t).scene.events[4].kind {
            EventKind::Fault(f) => f.slip_m[0],
            _ => unreachable!(),
        };
        // The second key eases linearly: a quarter of the way, a quarter of the slip.
        assert!((slip(1.0) - 10.0).abs() < 1e-9, "{}", slip(1.0));
        assert!((slip(3.0) - 30.0).abs() < 1e-9);
        assert_eq!(slip(-2.0), 0.0);
        assert_eq!(slip(9.0), 40.0);
        assert_eq!(slip(f64::NAN), 0.0);
        let az = story.at(&scene, 2.0).camera.unwrap().azimuth_deg;
        assert!((az - 220.0).abs() < 1e-9);
        // An in-out key: slow from the start.
        let mut eased = story.clone();
        eased.shots[0].keys[1].ease = Ease::InOut;
        let early = match &eased.at(&scene, 0.4).scene.events[4].kind {
            EventKind::Fault(f) => f.slip_m[0],
            _ => unreachable!(),
        };
        assert!(early > 0.0 && early < 4.0, "{early}");
        // The caption holds over the shot.
        assert_eq!(
            story.at(&scene, 3.9).caption.as_deref(),
            Some("Extension begins")
        );
    }

    #[test]
    fn shots_play_in_turn_and_a_key_for_a_missing_event_does_nothing() {
        let (scene, mut story) = graben();
        let mut second = story.shots[0].clone();
        second.name = "held".into();
        second.duration_s = 2.0;
        second.keys.truncate(1);
        second.keys[0].events[0].event = EventUid(999);
        second.keys[0].caption = Some(String::new());
        story.shots.push(second);
        assert_eq!(story.duration_s(), 6.0);
        story.check().unwrap();
        let frame = story.at(&scene, 5.0);
        // The second shot sets the east fault's slip to zero; the west one's key names an
        // event there is not: that fault stays as drawn.
        let slips: Vec<[f64; 2]> = frame
            .scene
            .events
            .iter()
            .filter_map(|e| match &e.kind {
                EventKind::Fault(f) => Some(f.slip_m),
                _ => None,
            })
            .collect();
        assert_eq!(slips, [[40.0, 0.0], [0.0, 0.0]]);
        assert_eq!(frame.caption, None, "an empty caption ends the one before");
    }

    #[test]
    fn growth_makes_an_event_appear_and_history_counts_events() {
        let (scene, _) = graben();
        let top = scene.events[3].uid;
        let story = Story {
            name: "deposit".into(),
            shots: vec![Shot {
                name: String::new(),
                duration_s: 2.0,
                keys: vec![
                    Key {
                        at_s: 0.0,
                        events: vec![EventKey {
                            event: top,
                            value: EventValue::Growth(0.0),
                        }],
                        history: Some(4.0),
                        ..Key::default()
                    },
                    Key {
                        at_s: 2.0,
                        ease: Ease::Linear,
                        events: vec![EventKey {
                            event: top,
                            value: EventValue::Growth(1.0),
                        }],
                        ..Key::default()
                    },
                ],
            }],
        };
        story.check().unwrap();
        // The first four events (the layers), the top one not there yet, then half as thick.
        assert_eq!(story.at(&scene, 0.0).scene.events.len(), 3);
        let half = story.at(&scene, 1.0).scene;
        assert_eq!(half.events.len(), 4);
        match &half.events[3].kind {
            EventKind::Layer(l) => assert!((l.thickness_m - 15.0).abs() < 1e-9),
            _ => unreachable!(),
        }
    }

    #[test]
    fn a_morphed_path_keeps_its_ends_and_even_spacing() {
        let line = |a: [f64; 2], b: [f64; 2], n: usize| {
            Stroke::new(
                (0..n)
                    .map(|k| {
                        let f = k as f64 / (n - 1) as f64;
                        crate::stroke::StrokePoint::new(
                            a[0] + (b[0] - a[0]) * f,
                            a[1] + (b[1] - a[1]) * f,
                        )
                    })
                    .collect(),
            )
        };
        // Drawn with different numbers of points, unevenly along one of them.
        let a = line([0.0, 100.0], [1000.0, 100.0], 5);
        let mut b = line([0.0, 700.0], [1000.0, 300.0], 40);
        b.points.truncate(30);
        b.points
            .push(crate::stroke::StrokePoint::new(1000.0, 300.0));
        for t in [0.0, 0.25, 0.5, 0.9, 1.0] {
            let m = crate::imprint::morph(&a, &b, t, false);
            if t == 0.0 {
                assert_eq!(m, a);
                continue;
            }
            if t == 1.0 {
                assert_eq!(m, b);
                continue;
            }
            let first = m.points[0].pos();
            let last = m.points[m.len() - 1].pos();
            assert!(
                (first[1] - (100.0 + 600.0 * t)).abs() < 1e-9,
                "{t}: {first:?}"
            );
            assert!(
                (last[1] - (100.0 + 200.0 * t)).abs() < 1e-9,
                "{t}: {last:?}"
            );
            // Both are straight: the blend is straight and evenly spaced along it.
            let gaps: Vec<f64> = m
                .points
                .windows(2)
                .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y))
                .collect();
            let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
            assert!(
                gaps.iter().all(|g| (g - mean).abs() < 1e-6 * mean),
                "{t}: uneven spacing"
            );
        }
    }

    #[test]
    fn bad_stories_are_named_where() {
        let (mut scene, story) = graben();
        let mut bad = story.clone();
        bad.shots[0].keys[1].at_s = 9.0;
        scene.stories = vec![bad];
        let e = scene.validate().unwrap_err().to_string();
        assert!(e.contains("stories[0].shots[0].keys[1]"), "{e}");
        let mut twice = story.clone();
        twice.shots[0].keys[0].at_s = 4.0;
        assert!(twice.check().is_err());
        let mut nan = story.clone();
        nan.shots[0].keys[0].camera.as_mut().unwrap().distance_m = f64::NAN;
        assert!(nan.check().is_err());
        scene.stories = vec![story.clone(), story];
        let e = scene.validate().unwrap_err().to_string();
        assert!(e.contains("two stories are named"), "{e}");
    }

    #[test]
    fn stories_round_trip_through_json_gsk_and_merges() {
        let (mut scene, story) = graben();
        scene.stories = vec![story];
        scene.validate().unwrap();
        let json = crate::json::scene_to_json(&scene);
        assert!(json.contains("\"stories\""));
        assert_eq!(crate::json::scene_from_json(&json).unwrap(), scene);
        let gsk = crate::gsk::scene_to_gsk(&scene).unwrap();
        assert_eq!(crate::gsk::scene_from_gsk(&gsk).unwrap().scene, scene);
        // A story edited on one copy reaches the other.
        use crate::merge::{Mergeable, ReplicaId};
        let mut plain = scene.clone();
        plain.stories.clear();
        let origin = ReplicaId::of_content(&plain);
        let mut a = Mergeable::from_scene(&plain, origin, ReplicaId(1));
        let mut b = Mergeable::from_scene(&plain, origin, ReplicaId(2));
        a.commit(&scene);
        assert!(b.merge(&a));
        assert_eq!(b.scene().stories, scene.stories);
        // A key for an event in JSON that the scene has not is an error that says where.
        let broken = json.replacen("\"event\": 4", "\"event\": 40", 1);
        let e = crate::json::scene_from_json(&broken)
            .unwrap_err()
            .to_string();
        assert!(e.contains("stories[0].shots[0].keys[0].events[0]"), "{e}");
    }

    /// A horizon's and a fold's curves: at each key the model is the one the key's curves
    /// make (columns compared), and between keys the curves keep their ends, their order
    /// along the section and the shape of a straight curve.
    #[test]
    fn horizon_and_fold_curves_morph_between_key_frames() {
        let mut scene = crate::json::scene_from_json(include_str!(
            "../../../assets/scenes/paper-a-fold-river.json"
        ))
        .unwrap();
        scene.grid.columns = [32, 32];
        let curves_of = |kind: &EventKind| match kind {
            EventKind::Horizon(h) => h.sections.iter().map(|c| c.curve.clone()).collect(),
            EventKind::Fold(f) => f.sections.iter().map(|c| c.curve.clone()).collect(),
            _ => Vec::<Vec<[f64; 2]>>::new(),
        };
        let mut keys = vec![
            Key {
                at_s: 0.0,
                ..Key::default()
            },
            Key {
                at_s: 2.0,
                ease: Ease::Linear,
                ..Key::default()
            },
        ];
        let mut moved = Vec::new();
        for e in &scene.events {
            let drawn: Vec<Vec<[f64; 2]>> = curves_of(&e.kind);
            if drawn.is_empty() {
                continue;
            }
            // From the drawn curves lowered by 20 m to the drawn curves raised by 15 m.
            let shift = |curves: &[Vec<[f64; 2]>], dz: f64| -> Vec<Vec<[f64; 2]>> {
                curves
                    .iter()
                    .map(|c| c.iter().map(|p| [p[0], p[1] + dz]).collect())
                    .collect()
            };
            for (key, dz) in keys.iter_mut().zip([-20.0, 15.0]) {
                key.events.push(EventKey {
                    event: e.uid,
                    value: EventValue::Curves(shift(&drawn, dz)),
                });
            }
            moved.push((e.uid, shift(&drawn, -20.0), shift(&drawn, 15.0)));
        }
        assert_eq!(moved.len(), 2, "the scene has a horizon and a fold");
        let story = Story {
            name: "curves".into(),
            shots: vec![Shot {
                name: String::new(),
                duration_s: 2.0,
                keys,
            }],
        };
        story.check().unwrap();
        let set = |scene: &Scene, which: usize| {
            let mut s = scene.clone();
            for (uid, a, b) in &moved {
                let curves = if which == 0 { a } else { b };
                let i = s.index_of(*uid).unwrap();
                s.events[i].kind =
                    apply(&s.events[i].kind, &EventValue::Curves(curves.clone()), None).unwrap();
            }
            s
        };
        for (t, which) in [(0.0, 0), (2.0, 1)] {
            let at = story.at(&scene, t);
            assert_eq!(at.scene, set(&scene, which));
            assert_eq!(columns(&at.scene), columns(&set(&scene, which)));
        }
        for k in 1..8 {
            let f = f64::from(k) / 8.0;
            let at = story.at(&scene, 2.0 * f);
            at.scene.validate().unwrap();
            for (uid, a, b) in &moved {
                let got = curves_of(&at.scene.events[at.scene.index_of(*uid).unwrap()].kind);
                for ((got, a), b) in got.iter().zip(a).zip(b) {
                    crate::section::check_curve(got).unwrap();
                    let (first, last) = (got[0], got[got.len() - 1]);
                    for (end, pa, pb) in
                        [(first, a[0], b[0]), (last, a[a.len() - 1], b[b.len() - 1])]
                    {
                        assert!((end[0] - lerp(pa[0], pb[0], f)).abs() < 1e-9, "{end:?}");
                        assert!((end[1] - lerp(pa[1], pb[1], f)).abs() < 1e-9, "{end:?}");
                    }
                }
            }
        }
        // Two straight curves of different slopes: every point of the blend lies on the
        // straight line between the blended ends, evenly spaced.
        let a = [[0.0, 100.0], [300.0, 130.0], [1000.0, 200.0]];
        let b = [[0.0, 50.0], [1000.0, 50.0]];
        let mid = morph_curve(&a, &b, 0.5);
        let n = mid.len() - 1;
        for (i, p) in mid.iter().enumerate() {
            let share = i as f64 / n as f64;
            assert!((p[0] - 1000.0 * share).abs() < 1e-6, "{p:?} at {i}");
            assert!((p[1] - (75.0 + 50.0 * share)).abs() < 1e-6, "{p:?} at {i}");
        }
    }

    /// The staircase, the hidden layers and the layers shown switch at their key-frames and
    /// hold before the first and after the last; they reach JSON and `.gsk` and back.
    #[test]
    fn view_switches_hold_from_their_key_frames() {
        let (mut scene, mut story) = graben();
        let first = scene.events[0].uid;
        story.shots[0].keys[0].staircase = Some(false);
        story.shots[0].keys[0].layers_shown = Some(2);
        story.shots[0].keys[1].staircase = Some(true);
        story.shots[0].keys[1].hidden = Some(vec![first]);
        story.shots[0].keys[1].layers_shown = Some(4);
        let at = |t: f64| {
            let f = story.at(&scene, t);
            (f.staircase, f.hidden, f.layers_shown)
        };
        assert_eq!(at(0.0), (Some(false), Some(vec![first]), Some(2)));
        assert_eq!(at(3.99), (Some(false), Some(vec![first]), Some(2)));
        assert_eq!(at(4.0), (Some(true), Some(vec![first]), Some(4)));
        scene.stories = vec![story];
        scene.validate().unwrap();
        let json = crate::json::scene_to_json(&scene);
        assert!(json.contains("\"hidden\": [0]"), "{json}");
        assert_eq!(crate::json::scene_from_json(&json).unwrap(), scene);
        let gsk = crate::gsk::scene_to_gsk(&scene).unwrap();
        assert_eq!(crate::gsk::scene_from_gsk(&gsk).unwrap().scene, scene);
    }
}
