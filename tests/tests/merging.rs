//! Merging copies of random scenes of every kind of event: copies edited apart (new events,
//! deletions, moves, and events given the fields of others, which may not fit together) agree
//! once they have seen each other, and the scene they make is valid.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use geosketch_core::Scene;
use geosketch_core::gsk::{scene_from_gsk_with, scene_to_gsk_with};
use geosketch_core::merge::{Mergeable, ReplicaId, SECTION};
use geosketch_tests::{
    EventSpec, arb_event_with_faults, arb_event_with_sections, arb_scene_with_sections,
};
use proptest::prelude::*;

/// One edit on one copy.
#[derive(Clone, Debug)]
enum Edit {
    /// A new event at a place in time.
    Add(usize, EventSpec),
    Delete(usize),
    Move(usize, usize),
    /// Event `.0` takes the kind of event `.1` where both are of one kind: on two copies at
    /// once this mixes the fields of two events, which may make one that is not valid.
    Mix(usize, usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (
            0..10usize,
            prop_oneof![arb_event_with_sections(), arb_event_with_faults()]
        )
            .prop_map(|(at, spec)| Edit::Add(at, spec)),
        (0..10usize).prop_map(Edit::Delete),
        (0..10usize, 0..10usize).prop_map(|(a, b)| Edit::Move(a, b)),
        (0..10usize, 0..10usize).prop_map(|(a, b)| Edit::Mix(a, b)),
    ]
}

fn apply(copy: &mut Mergeable, edit: &Edit) {
    let mut s = copy.scene().clone();
    let n = s.events.len();
    match edit {
        Edit::Add(at, spec) => {
            if let Some(kind) = spec.build(&s.grid) {
                s.insert(at % (n + 1), None, kind);
            }
        }
        Edit::Delete(i) if n > 0 => {
            s.remove_event(i % n);
        }
        Edit::Move(a, b) if n > 0 => {
            let e = s.events.remove(a % n);
            s.events.insert(b % n, e);
        }
        Edit::Mix(a, b) if n > 0 => {
            let (a, b) = (a % n, b % n);
            if std::mem::discriminant(&s.events[a].kind)
                == std::mem::discriminant(&s.events[b].kind)
            {
                s.events[a].kind = s.events[b].kind.clone();
            }
        }
        _ => return,
    }
    if s.validate().is_ok() {
        copy.commit(&s);
    }
}

fn stored(copy: &Mergeable) -> Vec<u8> {
    scene_to_gsk_with(copy.scene(), &[(SECTION, &copy.to_section())]).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(if cfg!(debug_assertions) { 12 } else { 48 }))]

    #[test]
    fn copies_of_any_scene_edited_apart_agree_and_stay_valid(
        scene in arb_scene_with_sections(),
        edits in prop::collection::vec((0..3usize, edit()), 1..16),
    ) {
        let origin = ReplicaId::of_content(&scene);
        let mut copies: Vec<Mergeable> = (0..3)
            .map(|i| Mergeable::from_scene(&scene, origin, ReplicaId(40 + i)))
            .collect();
        // A copy holds the drawn points as a file does.
        geosketch_tests::stored_as(&scene, copies[0].scene()).map_err(TestCaseError::fail)?;
        for (who, e) in &edits {
            apply(&mut copies[*who], e);
        }
        let before: Vec<Mergeable> = copies.clone();
        // What one copy lacks, sent alone, does what the whole other copy does.
        let mut by_delta = before[0].clone();
        let delta = before[1].delta_since(&by_delta.versions());
        by_delta.apply_delta(&delta).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let mut by_state = before[0].clone();
        by_state.merge(&before[1]);
        prop_assert_eq!(by_delta.scene(), by_state.scene());
        prop_assert_eq!(stored(&by_delta), stored(&by_state));
        for (i, c) in copies.iter_mut().enumerate() {
            for k in 1..=3 {
                c.merge(&before[(i + k) % 3]);
            }
        }
        let bytes = stored(&copies[0]);
        for c in &copies[1..] {
            prop_assert_eq!(c.scene(), copies[0].scene());
            prop_assert_eq!(&stored(c), &bytes);
        }
        let merged: &Scene = copies[0].scene();
        merged.validate().map_err(|e| TestCaseError::fail(e.to_string()))?;
        // What no copy touched is there as it was.
        let edited_any = edits.iter().any(|(_, e)| !matches!(e, Edit::Add(..)));
        if !edited_any {
            for e in &scene.events {
                let kept = merged.events.iter().any(|m| {
                    let one = |s: &Scene, e| Scene { events: vec![e], ..s.clone() };
                    geosketch_tests::stored_as(&one(&scene, e.clone()), &one(merged, m.clone())).is_ok()
                });
                prop_assert!(kept, "{:?} was lost", e.kind.name());
            }
        }
        // The merged copy reads back from its file as it is.
        let (read, sections) = scene_from_gsk_with(&bytes).unwrap();
        let section = &sections.iter().find(|(t, _)| *t == SECTION).unwrap().1;
        let back = Mergeable::from_section(&read.scene, section, ReplicaId(99)).unwrap();
        prop_assert_eq!(back.scene(), merged);
        prop_assert_eq!(stored(&back), bytes);
    }
}
