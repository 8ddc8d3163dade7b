//! Quick stories, made in one tap and then edited like any other: the history (each event in
//! turn), an orbit (one turn around the block) and a fault opening (its slip from nothing to
//! as drawn).

use super::{CameraKey, Ease, EventKey, EventValue, Key, Shot, Story};
use crate::event::{EventKind, EventUid};
use crate::scene::Scene;

/// A name for a new story, `base` or `base 2`, `base 3`... that no story of `scene` has.
pub fn unused_name(scene: &Scene, base: &str) -> String {
    let taken = |n: &str| scene.stories.iter().any(|s| s.name == n);
    if !taken(base) {
        return base.to_string();
    }
    (2..)
        .map(|k| format!("{base} {k}"))
        .find(|n| !taken(n))
        .unwrap_or_else(|| base.to_string())
}

/// One shot of `seconds` from `first` to `last` (eased by `last`'s easing).
fn one_shot(name: &str, seconds: f64, first: Key, last: Key) -> Story {
    Story {
        name: name.to_string(),
        shots: vec![Shot {
            name: String::new(),
            duration_s: seconds,
            keys: vec![
                Key { at_s: 0.0, ..first },
                Key {
                    at_s: seconds,
                    ..last
                },
            ],
        }],
    }
}

/// The scene's history as a story: from nothing to every event, `per_event_s` seconds each,
/// at a steady pace.
pub fn history(scene: &Scene, per_event_s: f64) -> Story {
    let n = scene.events.len().max(1) as f64;
    let seconds = (n * per_event_s).clamp(0.1, super::MAX_SHOT_S);
    one_shot(
        &unused_name(scene, "history"),
        seconds,
        Key {
            history: Some(0.0),
            ..Key::default()
        },
        Key {
            history: Some(scene.events.len() as f64),
            ease: Ease::Linear,
            ..Key::default()
        },
    )
}

/// One turn around the block from `camera` in `seconds`, at a steady pace.
pub fn orbit(scene: &Scene, camera: CameraKey, seconds: f64) -> Story {
    let end = CameraKey {
        azimuth_deg: camera.azimuth_deg + 360.0,
        ..camera
    };
    one_shot(
        &unused_name(scene, "orbit"),
        seconds,
        Key {
            camera: Some(camera),
            ..Key::default()
        },
        Key {
            camera: Some(end),
            ease: Ease::Linear,
            ..Key::default()
        },
    )
}

/// The fault `uid` of `scene` opening in `seconds`: its slip from nothing to as drawn, with
/// a caption. `None` if `uid` is not a fault of the scene.
pub fn open_fault(scene: &Scene, uid: EventUid, seconds: f64) -> Option<Story> {
    let event = scene.events.iter().find(|e| e.uid == uid)?;
    let EventKind::Fault(fault) = &event.kind else {
        return None;
    };
    let name = event
        .name
        .clone()
        .unwrap_or_else(|| event.kind.description().to_string());
    let slip = |v: [f64; 2]| {
        vec![EventKey {
            event: uid,
            value: EventValue::Slip(v),
        }]
    };
    Some(one_shot(
        &unused_name(scene, &format!("{name} opening")),
        seconds,
        Key {
            events: slip([0.0, 0.0]),
            caption: Some(format!("The {name} slips")),
            ..Key::default()
        },
        Key {
            events: slip(fault.slip_m),
            ..Key::default()
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graben() -> Scene {
        crate::json::scene_from_json(include_str!("../../../assets/scenes/graben.json")).unwrap()
    }

    #[test]
    fn quick_stories_are_valid_and_end_where_the_scene_is() {
        let mut scene = graben();
        scene.stories.clear();
        let camera = CameraKey {
            azimuth_deg: 145.0,
            elevation_deg: 30.0,
            distance_m: 2500.0,
            target: [500.0, 500.0, 90.0],
            exaggeration: 1.0,
        };
        let fault = scene.events[4].uid;
        let stories = vec![
            history(&scene, 1.0),
            orbit(&scene, camera, 8.0),
            open_fault(&scene, fault, 3.0).unwrap(),
        ];
        for s in &stories {
            s.check().unwrap();
            // Each ends on the scene as it is.
            assert_eq!(s.at(&scene, s.duration_s()).scene, scene, "{}", s.name);
        }
        assert_eq!(stories[0].duration_s(), 6.0);
        assert!(stories[0].at(&scene, 0.0).scene.events.is_empty());
        let turned = stories[1].at(&scene, 4.0).camera.unwrap();
        assert!((turned.azimuth_deg - 325.0).abs() < 1e-9);
        assert_eq!(stories[2].name, "west fault opening");
        assert!(open_fault(&scene, scene.events[0].uid, 3.0).is_none());
        scene.stories = stories;
        scene.validate().unwrap();
        assert_eq!(unused_name(&scene, "orbit"), "orbit 2");
    }
}
