//! A story shown in the view: the frame at a moment of one of the scene's stories, scrubbed
//! or played at the machine's frame rate. Each frame is the document's scene with the
//! story's states set (event uids kept, so the engine evaluates only what a frame changes)
//! and the camera, cuts, exploded gap, staircase and layers shown it sets.

use geosketch_core::story::{CameraKey, Key, StoryFrame};

use super::Editor;

/// The story the view shows, and where in it.
#[derive(Clone, Debug, PartialEq)]
pub struct StoryView {
    /// The story, by its place in the scene's stories.
    pub story: usize,
    /// Seconds from its start.
    pub t_s: f64,
    /// While it plays: the time (the editor's clock) when it stood at `t_s`.
    pub playing: Option<f64>,
}

impl Editor {
    /// The frame the view shows of a story, if it shows one.
    pub fn story_frame(&self) -> Option<StoryFrame> {
        let view = self.story.as_ref()?;
        let scene = self.doc.scene();
        let story = scene.stories.get(view.story)?;
        Some(story.at(scene, view.t_s))
    }

    /// Shows story `story` at `t_s` seconds (stopped there).
    pub fn show_story(&mut self, story: usize, t_s: f64) {
        self.story = Some(StoryView {
            story,
            t_s: t_s.max(0.0),
            playing: None,
        });
    }

    /// Plays the story shown (from its start when it is at its end), or pauses it.
    pub fn play_story(&mut self) {
        let now = self.now;
        let duration = self.shown_story_duration();
        if let Some(v) = &mut self.story {
            if v.playing.is_some() {
                v.playing = None;
            } else {
                if v.t_s >= duration {
                    v.t_s = 0.0;
                }
                v.playing = Some(now);
            }
        }
    }

    /// Leaves the story: the view shows the scene as it is again.
    pub fn close_story(&mut self) {
        self.story = None;
    }

    /// Closes the story shown, if any, keeping the camera it shows, so that the picture
    /// stays where it is and a stroke or a gesture starts from it.
    pub(super) fn leave_story_for_the_pen(&mut self) {
        let Some(frame) = self.story_frame() else {
            self.story = None;
            return;
        };
        if let Some(c) = &frame.camera {
            self.camera.take_key(c);
        }
        self.story = None;
    }

    fn shown_story_duration(&self) -> f64 {
        self.story
            .as_ref()
            .and_then(|v| self.doc.scene().stories.get(v.story))
            .map_or(0.0, |s| s.duration_s())
    }

    /// Moves a playing story on to the clock's time; it stops at its end. Returns whether it
    /// plays on.
    pub(super) fn play_story_on(&mut self) -> bool {
        let now = self.now;
        let duration = self.shown_story_duration();
        let Some(v) = &mut self.story else {
            return false;
        };
        if self.doc.scene().stories.get(v.story).is_none() {
            self.story = None;
            return false;
        }
        let Some(since) = v.playing else {
            return false;
        };
        v.t_s += (now - since).max(0.0);
        v.playing = Some(now);
        if v.t_s >= duration {
            v.t_s = duration;
            v.playing = None;
        }
        v.playing.is_some()
    }

    /// A key-frame of the view as it is: the camera, the cuts, the exploded gap, the
    /// staircase, the hidden layers, the time slider (its position in the mode it is in; the
    /// whole scene in the other) and the state of the selected event (a fault's slip, a fold's
    /// amplitude as drawn, a sea's level), at `at_s` seconds into its shot.
    pub fn key_of_view(&self, at_s: f64) -> Key {
        use super::TimeMode;
        use geosketch_core::EventKind;
        use geosketch_core::story::{EventKey, EventValue};
        let scene = self.doc.scene();
        let events = self
            .selected()
            .and_then(|uid| scene.events.iter().find(|e| e.uid == uid))
            .and_then(|e| {
                let value = match &e.kind {
                    EventKind::Fault(f) => EventValue::Slip(f.slip_m),
                    EventKind::Fold(_) => EventValue::Amplitude(1.0),
                    EventKind::Sea(s) => EventValue::SeaLevel(s.level_m),
                    _ => return None,
                };
                Some(vec![EventKey {
                    event: e.uid,
                    value,
                }])
            })
            .unwrap_or_default();
        let n = scene.events.len();
        let slider = |mode: TimeMode| match (self.view.time_mode == mode, self.view.time) {
            (true, Some(t)) => t.min(n),
            _ => n,
        };
        Key {
            at_s,
            camera: Some(self.camera_key()),
            exploded_gap_m: Some(self.view.exploded_gap_m),
            cut_x_m: self.view.cut_x,
            cut_y_m: self.view.cut_y,
            history: Some(slider(TimeMode::State) as f64),
            layers_shown: Some(slider(TimeMode::Final) as u32),
            staircase: Some(self.view.staircase),
            hidden: Some(self.doc.layer_view().hidden.clone()),
            events,
            ..Key::default()
        }
    }

    /// The camera as a story's key-frame holds it.
    pub fn camera_key(&self) -> CameraKey {
        let c = &self.camera;
        CameraKey {
            azimuth_deg: c.azimuth_deg,
            elevation_deg: c.elevation_deg,
            distance_m: c.distance_m,
            target: c.target,
            exaggeration: c.exaggeration,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::document::Document;
    use geosketch_core::story::{Shot, Story};
    use geosketch_input::{Phase, PointerKind, Sample};

    /// A pen put down on the view while a story shows closes the story and keeps its camera.
    #[test]
    fn the_pen_takes_the_view_back_from_a_story() {
        let mut scene = crate::shell::example_scene();
        let key = |azimuth_deg| CameraKey {
            azimuth_deg,
            elevation_deg: 35.0,
            distance_m: 2400.0,
            target: [500.0, 500.0, 100.0],
            exaggeration: 1.0,
        };
        scene.stories.push(Story {
            name: "turn".into(),
            shots: vec![Shot {
                name: String::new(),
                duration_s: 2.0,
                keys: vec![
                    Key {
                        at_s: 0.0,
                        camera: Some(key(100.0)),
                        ..Key::default()
                    },
                    Key {
                        at_s: 2.0,
                        camera: Some(key(200.0)),
                        ..Key::default()
                    },
                ],
            }],
        });
        let mut editor = Editor::new(Document::new(scene, None));
        editor.show_story(0, 2.0);
        assert!(editor.story_frame().is_some());
        editor.pointer(&Sample {
            pos: [10.0, 10.0],
            hit: None,
            pressure: Some(0.5),
            tilt: None,
            t_ms: 0.0,
            pointer: 1,
            kind: PointerKind::Pen,
            phase: Phase::Down,
        });
        assert!(editor.story.is_none());
        assert_eq!(editor.camera_key(), key(200.0));
    }
}
