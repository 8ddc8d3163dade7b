use proptest::prelude::*;

use super::*;
use crate::annotation::AnnotationKind;
use crate::compaction::{Compaction, CompactionMode};
use crate::event::{Layer, River, RiverParams};
use crate::grid::Grid;
use crate::material::{Rgb, palette_of};
use crate::stroke::Stroke;

const A: ReplicaId = ReplicaId(0xa);
const B: ReplicaId = ReplicaId(0xb);
const C: ReplicaId = ReplicaId(0xc);

fn base() -> Scene {
    let mut s = Scene::new(
        Grid {
            columns: [8, 8],
            size_m: [1000.0, 1000.0, 300.0],
        },
        palette_of(&["sandstone", "shale", "limestone", "water"]),
    );
    s.push(Some("base".into()), layer(30.0, 1));
    s.push(None, river(80.0, 10.0));
    s
}

fn layer(t: f64, m: u32) -> EventKind {
    EventKind::Layer(Layer {
        thickness_m: t,
        material: MaterialId(m),
    })
}

fn river(width_m: f64, depth_m: f64) -> EventKind {
    EventKind::River(River {
        paths: vec![Stroke::from_xy(&[
            [0.0, 500.0],
            [500.0, 420.0],
            [1000.0, 510.0],
        ])],
        params: RiverParams {
            width_m,
            depth_m,
            fill: Some(MaterialId(3)),
        },
    })
}

fn copy(scene: &Scene, replica: ReplicaId) -> Mergeable {
    Mergeable::from_scene(scene, ReplicaId::of_content(scene), replica)
}

fn edit(m: &mut Mergeable, f: impl FnOnce(&mut Scene)) -> Change {
    let mut s = m.scene().clone();
    f(&mut s);
    s.validate().expect("the edit makes a valid scene");
    m.commit(&s)
}

fn thickness(s: &Scene, name: &str) -> f64 {
    s.events
        .iter()
        .find_map(|e| match (&e.kind, e.name.as_deref()) {
            (EventKind::Layer(l), Some(n)) if n == name => Some(l.thickness_m),
            _ => None,
        })
        .unwrap_or(f64::NAN)
}

fn river_params(s: &Scene) -> RiverParams {
    s.events
        .iter()
        .find_map(|e| match &e.kind {
            EventKind::River(r) => Some(r.params.clone()),
            _ => None,
        })
        .expect("a river")
}

#[test]
fn a_key_between_two_keys_sorts_between_them() {
    let a = key_between(None, None);
    let b = key_between(Some(&a), None);
    let c = key_between(Some(&a), Some(&b));
    let d = key_between(None, Some(&a));
    assert!(d < a && a < c && c < b, "{d:?} {a:?} {c:?} {b:?}");
    // Inserting again and again at the same place keeps finding room.
    let mut hi = b.clone();
    for _ in 0..200 {
        let k = key_between(Some(&a), Some(&hi));
        assert!(a < k && k < hi);
        hi = k;
    }
    assert!(hi.len() < 40, "keys grow slowly: {} bytes", hi.len());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn key_between_is_strictly_between(
        mut x in prop::collection::vec(any::<u8>(), 0..6),
        mut y in prop::collection::vec(any::<u8>(), 0..6),
    ) {
        // Keys never end in a zero byte.
        while x.last() == Some(&0) { x.pop(); }
        while y.last() == Some(&0) { y.pop(); }
        prop_assume!(x != y);
        let (lo, hi) = if x < y { (x, y) } else { (y, x) };
        let lo = (!lo.is_empty()).then_some(lo);
        let k = key_between(lo.as_deref(), Some(&hi));
        prop_assert!(lo.as_ref().is_none_or(|l| *l < k) && k < hi, "{lo:?} < {k:?} < {hi:?}");
        prop_assert_ne!(k.last(), Some(&0));
        let above = key_between(Some(&hi), None);
        prop_assert!(above > hi);
    }
}

#[test]
fn a_copy_makes_the_scene_it_was_made_from() {
    let mut s = base();
    s.annotations.push(Annotation::new(
        AnnotationKind::Label,
        vec![[500.0, 500.0, 30.0]],
    ));
    s.compaction = Some(Compaction {
        strength: 1.0,
        mode: CompactionMode::Irreversible,
    });
    let m = copy(&s, A);
    assert_eq!(m.scene(), &s);
    assert!(m.hidden().is_empty());
    // Two devices opening the same file agree on its history.
    let other = copy(&s, B);
    assert!(m.shares_history(&other));
    let mut merged = m.clone();
    assert!(!merged.merge(&other), "the same history merges to itself");
}

#[test]
fn edits_apart_on_two_copies_all_arrive() {
    let s = base();
    let (mut a, mut b) = (copy(&s, A), copy(&s, B));
    // The tablet thickens the base and widens the river; the laptop deepens the river, adds
    // a layer on top and renames the base.
    edit(&mut a, |s| {
        if let EventKind::Layer(l) = &mut s.events[0].kind {
            l.thickness_m = 45.0;
        }
        if let EventKind::River(r) = &mut s.events[1].kind {
            r.params.width_m = 120.0;
        }
    });
    edit(&mut b, |s| {
        if let EventKind::River(r) = &mut s.events[1].kind {
            r.params.depth_m = 25.0;
        }
        s.push(Some("cap".into()), layer(12.0, 2));
        s.events[0].name = Some("basement".into());
    });
    let mut ab = a.clone();
    ab.merge(&b);
    let mut ba = b.clone();
    ba.merge(&a);
    assert_eq!(ab.scene(), ba.scene());
    assert_eq!(ab.to_section(), ba.to_section());
    let m = ab.scene();
    assert_eq!(thickness(m, "basement"), 45.0);
    assert_eq!(thickness(m, "cap"), 12.0);
    let p = river_params(m);
    assert_eq!((p.width_m, p.depth_m), (120.0, 25.0));
    assert_eq!(m.events.len(), 3);
    m.validate().expect("valid");
}

#[test]
fn two_devices_inserting_at_one_place_both_keep_their_events() {
    let s = base();
    let (mut a, mut b) = (copy(&s, A), copy(&s, B));
    edit(&mut a, |s| {
        s.insert(1, Some("from a".into()), layer(5.0, 0));
    });
    edit(&mut b, |s| {
        s.insert(1, Some("from b".into()), layer(7.0, 2));
    });
    a.merge(&b);
    b.merge(&a);
    assert_eq!(a.scene(), b.scene());
    let names: Vec<_> = a.scene().events.iter().map(|e| e.name.clone()).collect();
    assert_eq!(names.len(), 4);
    assert_eq!(names[0].as_deref(), Some("base"));
    assert!(names[1..3].contains(&Some("from a".into())));
    assert!(names[1..3].contains(&Some("from b".into())));
    // Both minted the same uid; the merge gives one of them another.
    let uids: BTreeSet<_> = a.scene().events.iter().map(|e| e.uid).collect();
    assert_eq!(uids.len(), 4);
}

#[test]
fn a_deletion_wins_only_over_what_it_saw() {
    let s = base();
    let (mut a, mut b) = (copy(&s, A), copy(&s, B));
    // The laptop deletes the river while the tablet, not knowing, deepens it.
    edit(&mut a, |s| {
        s.remove_event(1);
    });
    edit(&mut b, |s| {
        if let EventKind::River(r) = &mut s.events[1].kind {
            r.params.depth_m = 30.0;
        }
    });
    let mut ab = a.clone();
    ab.merge(&b);
    assert_eq!(
        ab.scene().events.len(),
        2,
        "the unseen edit keeps the river"
    );
    assert_eq!(river_params(ab.scene()).depth_m, 30.0);
    // Once the laptop has seen the edit, deleting again deletes.
    edit(&mut ab, |s| {
        s.remove_event(1);
    });
    let mut again = b.clone();
    again.merge(&ab);
    assert_eq!(again.scene().events.len(), 1);
}

#[test]
fn materials_added_apart_keep_their_names_in_the_merged_events() {
    let s = base();
    let (mut a, mut b) = (copy(&s, A), copy(&s, B));
    edit(&mut a, |s| {
        s.materials.push(Material::new(
            "coal",
            [20, 20, 20],
            crate::Lithology::Shale,
            1.0,
        ));
        s.push(Some("seam".into()), layer(2.0, 4));
    });
    edit(&mut b, |s| {
        s.materials.push(Material::new(
            "tuff",
            [200, 190, 170],
            crate::Lithology::Sandstone,
            1.0,
        ));
        s.push(Some("ash".into()), layer(3.0, 4));
    });
    a.merge(&b);
    let m = a.scene();
    m.validate().expect("valid");
    let material_of = |name: &str| {
        let e = m.events.iter().find(|e| e.name.as_deref() == Some(name));
        e.and_then(|e| e.kind.material_shown())
            .map(|id| m.material(id).name.clone())
    };
    assert_eq!(material_of("seam").as_deref(), Some("coal"));
    assert_eq!(material_of("ash").as_deref(), Some("tuff"));
}

#[test]
fn undo_sets_back_only_what_nobody_wrote_since() {
    let s = base();
    let (mut a, mut b) = (copy(&s, A), copy(&s, B));
    let widen = edit(&mut a, |s| {
        if let EventKind::River(r) = &mut s.events[1].kind {
            r.params.width_m = 150.0;
            r.params.depth_m = 12.0;
        }
    });
    b.merge(&a);
    // The colleague then changes the depth; the tablet undoes its own change.
    edit(&mut b, |s| {
        if let EventKind::River(r) = &mut s.events[1].kind {
            r.params.depth_m = 40.0;
        }
    });
    a.merge(&b);
    let redo = a.revert(&widen);
    let p = river_params(a.scene());
    assert_eq!(
        (p.width_m, p.depth_m),
        (80.0, 40.0),
        "the width goes back, the colleague's depth stays"
    );
    // Redo gives the width again.
    a.revert(&redo);
    assert_eq!(river_params(a.scene()).width_m, 150.0);
}

/// One random edit of a scene.
#[derive(Clone, Debug)]
enum Op {
    Add {
        at: usize,
        thickness: f64,
        material: u32,
    },
    Thickness {
        event: usize,
        value: f64,
    },
    Rename {
        event: usize,
        name: u8,
    },
    RiverWidth(f64),
    RiverDepth(f64),
    Delete {
        event: usize,
    },
    Move {
        from: usize,
        to: usize,
    },
    Color {
        material: usize,
        color: [u8; 3],
    },
    Compaction(f64),
    Label {
        x: f64,
        text: u8,
    },
    Unlabel {
        at: usize,
    },
    Undo,
    /// Alternatives: fork the open one, open another, rename or delete one.
    Fork(u8),
    Switch(usize),
    RenameAlternative {
        at: usize,
        name: u8,
    },
    DeleteAlternative(usize),
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        (0..6usize, 1.0..50.0f64, 0..3u32).prop_map(|(at, thickness, material)| Op::Add {
            at,
            thickness,
            material
        }),
        (0..6usize, 1.0..50.0f64).prop_map(|(event, value)| Op::Thickness { event, value }),
        (0..6usize, any::<u8>()).prop_map(|(event, name)| Op::Rename { event, name }),
        (10.0..200.0f64).prop_map(Op::RiverWidth),
        (0.0..40.0f64).prop_map(Op::RiverDepth),
        (0..6usize).prop_map(|event| Op::Delete { event }),
        (0..6usize, 0..6usize).prop_map(|(from, to)| Op::Move { from, to }),
        (0..4usize, any::<[u8; 3]>()).prop_map(|(material, color)| Op::Color { material, color }),
        (0.0..2.0f64).prop_map(Op::Compaction),
        (0.0..1000.0f64, any::<u8>()).prop_map(|(x, text)| Op::Label { x, text }),
        (0..4usize).prop_map(|at| Op::Unlabel { at }),
        Just(Op::Undo),
        (0..3u8).prop_map(Op::Fork),
        (0..4usize).prop_map(Op::Switch),
        (0..4usize, 0..3u8).prop_map(|(at, name)| Op::RenameAlternative { at, name }),
        (0..4usize).prop_map(Op::DeleteAlternative),
    ]
}

/// Applies `op` to the replica's scene and commits it (an edit that would make an invalid
/// scene, or that has nothing to act on, is skipped).
fn apply(m: &mut Mergeable, undo: &mut Vec<Change>, op: &Op) {
    let mut s = m.scene().clone();
    let n = s.events.len();
    match op {
        Op::Add {
            at,
            thickness,
            material,
        } => {
            s.insert(*at % (n + 1), None, layer(*thickness, *material));
        }
        Op::Thickness { event, value } if n > 0 => {
            if let EventKind::Layer(l) = &mut s.events[event % n].kind {
                l.thickness_m = *value;
            }
        }
        Op::Rename { event, name } if n > 0 => s.events[event % n].name = Some(format!("n{name}")),
        Op::RiverWidth(w) | Op::RiverDepth(w) => {
            for e in &mut s.events {
                if let EventKind::River(r) = &mut e.kind {
                    match op {
                        Op::RiverWidth(_) => r.params.width_m = *w,
                        _ => r.params.depth_m = *w,
                    }
                }
            }
        }
        Op::Delete { event } if n > 0 => {
            s.remove_event(event % n);
        }
        Op::Move { from, to } if n > 0 => {
            let e = s.events.remove(from % n);
            s.events.insert(to % n, e);
        }
        Op::Color { material, color } => {
            let k = material % s.materials.len();
            s.materials[k].color = Rgb(*color);
        }
        Op::Compaction(c) => {
            s.compaction = (*c > 0.5).then_some(Compaction {
                strength: *c,
                mode: CompactionMode::Irreversible,
            });
        }
        Op::Label { x, text } => {
            let mut a = Annotation::new(AnnotationKind::Label, vec![[*x, 500.0, 10.0]]);
            a.text = format!("t{text}");
            s.annotations.push(a);
        }
        Op::Unlabel { at } if !s.annotations.is_empty() => {
            let k = at % s.annotations.len();
            s.annotations.remove(k);
        }
        Op::Undo => {
            if let Some(c) = undo.pop() {
                m.revert(&c);
            }
            return;
        }
        Op::Fork(name) => {
            let before = m.scene().clone();
            let list = m.alternatives();
            // A name already taken is refused, and changes nothing.
            match m.fork(&format!("alt {name}")) {
                Ok(id) => assert_eq!(m.open_alternative(), id),
                Err(_) => assert_eq!(m.alternatives(), list),
            }
            assert_eq!(m.scene(), &before, "a fork shows what it was forked from");
            return;
        }
        Op::Switch(at) | Op::DeleteAlternative(at) | Op::RenameAlternative { at, .. } => {
            let list = m.alternatives();
            let id = list[at % list.len()].id;
            match op {
                Op::Switch(_) => m.switch_to(id).expect("a listed alternative opens"),
                Op::DeleteAlternative(_) => {
                    let deleted = m.delete_alternative(id);
                    assert_eq!(deleted.is_err(), id == m.open_alternative());
                }
                _ => {
                    let Op::RenameAlternative { name, .. } = op else {
                        unreachable!()
                    };
                    let _ = m.rename_alternative(id, &format!("alt {name}"));
                }
            }
            return;
        }
        _ => return,
    }
    if s.validate().is_ok() {
        let c = m.commit(&s);
        // As it was made, but for the uid of an event that another device's event had taken
        // and that a deletion gave back.
        let uidless = |s: &Scene| {
            let mut s = s.clone();
            s.events.iter_mut().for_each(|e| e.uid = EventUid(0));
            s
        };
        assert_eq!(
            uidless(m.scene()),
            uidless(&s),
            "a replica's own edit shows as it made it"
        );
        undo.push(c);
    }
}

/// All a copy holds, whichever alternative it shows: its alternatives, their scenes, and the
/// file sections of the copy with the main line open.
fn everything(m: &Mergeable) -> (Vec<(String, Scene)>, Vec<crate::gsk::Section>) {
    let mut main = m.clone();
    main.switch_to(MAIN).expect("every copy has the main line");
    let scenes = main
        .alternatives()
        .into_iter()
        .map(|a| {
            let scene = main
                .alternative_scene(a.id)
                .expect("a listed alternative has a scene");
            (a.name, scene)
        })
        .collect();
    (scenes, main.sections())
}

/// A step of the simulation: a replica edits, or one replica's state reaches another.
#[derive(Clone, Debug)]
enum Step {
    Edit(usize, Op),
    Send { from: usize, to: usize },
}

fn step(replicas: usize) -> impl Strategy<Value = Step> {
    prop_oneof![
        3 => (0..replicas, op()).prop_map(|(r, o)| Step::Edit(r, o)),
        1 => (0..replicas, 0..replicas).prop_map(|(from, to)| Step::Send { from, to }),
    ]
}

fn simulation() -> impl Strategy<Value = (usize, Vec<Step>)> {
    (3..=5usize).prop_flat_map(|n| (Just(n), prop::collection::vec(step(n), 1..40)))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(if cfg!(debug_assertions) { 24 } else { 96 }))]

    /// Three to five replicas edit at random and exchange states in random order (a state
    /// may arrive late, twice, or not at all until the end). Once every replica has every
    /// other's state, all make the same scene and the same registers, and the scene is valid;
    /// each merge on the way is commutative and idempotent.
    #[test]
    fn replicas_that_have_seen_the_same_edits_agree((n, steps) in simulation()) {
        let s = base();
        let mut reps: Vec<Mergeable> = (0..n)
            .map(|i| copy(&s, ReplicaId(100 + i as u64)))
            .collect();
        let mut undo: Vec<Vec<Change>> = vec![Vec::new(); n];
        // States as they were sent: a later step may deliver an old one again.
        let mut sent: Vec<Mergeable> = Vec::new();
        for st in &steps {
            match st {
                Step::Edit(r, o) => {
                    apply(&mut reps[*r], &mut undo[*r], o);
                    // What a save writes of the other alternatives, kept from an earlier
                    // save, is what encoding them now writes.
                    let m = &reps[*r];
                    if let Some(kept) = m.alternatives_section() {
                        prop_assert_eq!(kept, m.encode_others());
                    }
                }
                Step::Send { from, to } => {
                    let state = reps[*from].clone();
                    let mut there = reps[*to].clone();
                    there.merge(&state);
                    let mut other_way = state.clone();
                    other_way.merge(&reps[*to]);
                    prop_assert_eq!(everything(&there), everything(&other_way));
                    let mut twice = there.clone();
                    prop_assert!(!twice.merge(&state), "merging the same state again changes nothing");
                    there.scene().validate().map_err(|e| TestCaseError::fail(e.to_string()))?;
                    if let Some(kept) = there.alternatives_section() {
                        prop_assert_eq!(kept, there.encode_others());
                    }
                    reps[*to] = there;
                    sent.push(state);
                    if sent.len() > 2 {
                        // An old state arrives again, late.
                        let old = sent[sent.len() / 2].clone();
                        reps[*to].merge(&old);
                    }
                }
            }
        }
        // Everyone hears from everyone, in a different order for each.
        let finals: Vec<Mergeable> = reps.clone();
        for (i, r) in reps.iter_mut().enumerate() {
            for k in 0..n {
                r.merge(&finals[(i + k) % n]);
            }
        }
        for r in &reps[1..] {
            prop_assert_eq!(everything(r), everything(&reps[0]));
        }
        for a in reps[0].alternatives() {
            let scene = reps[0].alternative_scene(a.id).expect("a listed alternative has a scene");
            scene.validate().map_err(|e| TestCaseError::fail(e.to_string()))?;
        }
        // The edits one copy lacks, sent alone, do what the whole copy does.
        for (i, j) in [(0, n - 1), (n - 1, 0)] {
            let mut by_delta = finals[i].clone();
            let delta = finals[j].delta_since(&by_delta.versions());
            by_delta.apply_delta(&delta).map_err(|e| TestCaseError::fail(e.to_string()))?;
            let mut by_state = finals[i].clone();
            by_state.merge(&finals[j]);
            prop_assert_eq!(by_delta.scene().events.len(), by_state.scene().events.len());
            prop_assert_eq!(by_delta.scene(), by_state.scene());
            prop_assert_eq!(everything(&by_delta), everything(&by_state));
            prop_assert_eq!(by_delta.versions(), by_state.versions());
            // Nothing is news to a copy that has it all.
            let mut again = by_state.clone();
            let nothing = by_state.delta_since(&again.versions());
            prop_assert!(!again.apply_delta(&nothing).map_err(|e| TestCaseError::fail(e.to_string()))?);
        }
        // And the registers survive a file, alternatives and all.
        let back = Mergeable::from_sections(reps[0].scene(), &reps[0].sections(), C)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(back.scene(), reps[0].scene());
        prop_assert_eq!(back.sections(), reps[0].sections());
        prop_assert_eq!(back.alternatives(), reps[0].alternatives());
        // A device joining with nothing takes it all from one delta (numbering the materials
        // in the order they arrive, its own) and stores the same registers.
        let mut joined = Mergeable::blank(C);
        joined
            .apply_delta(&reps[0].delta_since(&Versions::default()))
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(joined.scene(), reps[0].scene());
        prop_assert_eq!(joined.sections(), reps[0].sections());
        let back = Mergeable::from_sections(joined.scene(), &joined.sections(), C)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(back.sections(), reps[0].sections());
    }

    /// On one replica, undo gives back the scene before the edit, and redo the scene after.
    #[test]
    fn undo_and_redo_on_one_replica_walk_back_and_forth(ops in prop::collection::vec(op(), 1..12)) {
        let mut m = copy(&base(), A);
        let mut undo = Vec::new();
        let mut scenes = vec![m.scene().clone()];
        let one_alternative = |o: &&Op| {
            !matches!(
                o,
                Op::Undo
                    | Op::Fork(_)
                    | Op::Switch(_)
                    | Op::DeleteAlternative(_)
                    | Op::RenameAlternative { .. }
            )
        };
        for o in ops.iter().filter(one_alternative) {
            let before = undo.len();
            apply(&mut m, &mut undo, o);
            if undo.len() > before {
                scenes.push(m.scene().clone());
            }
        }
        let mut redo = Vec::new();
        while let Some(c) = undo.pop() {
            redo.push(m.revert(&c));
            scenes.pop();
            prop_assert_eq!(m.scene(), scenes.last().expect("the first scene stays"));
        }
        prop_assert_eq!(m.scene(), &base());
    }

    /// Damaged registers are an error, never a panic or another scene.
    #[test]
    fn damaged_registers_are_refused(flip in any::<prop::sample::Index>(), bits in 1..=255u8, cut in any::<prop::sample::Index>()) {
        let s = base();
        let mut m = copy(&s, A);
        edit(&mut m, |s| {
            s.push(Some("x".into()), layer(3.0, 2));
        });
        let bytes = m.to_section();
        let mut bad = bytes.clone();
        let i = flip.index(bad.len());
        bad[i] ^= bits;
        if let Ok(back) = Mergeable::from_section(m.scene(), &bad, B) {
            // Registers that still decode make the file's scene all the same.
            prop_assert_eq!(back.scene(), m.scene());
        }
        let short = &bytes[..cut.index(bytes.len())];
        prop_assert!(Mergeable::from_section(m.scene(), short, B).is_err() || short.len() == bytes.len());
    }
}

#[test]
fn an_edit_travels_as_a_small_delta_and_garbage_is_refused() {
    let s = base();
    let (mut a, mut b) = (copy(&s, A), copy(&s, B));
    edit(&mut a, |s| {
        if let EventKind::Layer(l) = &mut s.events[0].kind {
            l.thickness_m = 44.0;
        }
    });
    let delta = a.delta_since(&b.versions());
    let whole = a.to_section();
    assert!(delta.len() < 200, "{} bytes", delta.len());
    assert!(b.apply_delta(&delta).expect("decodes"));
    assert_eq!(b.scene(), a.scene());
    for bad in [&b"nonsense"[..], &[], &delta[..delta.len() / 2], &whole] {
        let before = b.scene().clone();
        assert!(b.apply_delta(bad).is_err());
        assert_eq!(b.scene(), &before);
    }
}

#[test]
fn registers_beside_a_scene_changed_by_another_program_take_the_scene_as_it_is() {
    let s = base();
    let m = copy(&s, A);
    let registers = m.to_section();
    // A program added a layer and changed the base's thickness but kept the section.
    let mut changed = s.clone();
    changed.push(Some("added".into()), layer(4.0, 2));
    if let EventKind::Layer(l) = &mut changed.events[0].kind {
        l.thickness_m = 33.0;
    }
    let back = Mergeable::from_section(&changed, &registers, B).expect("opens");
    assert_eq!(back.scene(), &changed);
    // And what it shows merges with the copy it came from as that copy's edit.
    let mut merged = m.clone();
    merged.merge(&back);
    assert_eq!(merged.scene(), &changed);
}

#[test]
fn a_copy_read_from_its_file_is_the_copy_in_memory() {
    // Pen points are not whole millimetres; the registers hold them as the file does.
    let s = base();
    let mut m = copy(&s, A);
    edit(&mut m, |s| {
        let pen: Vec<[f64; 2]> = (0..50)
            .map(|i| {
                let t = f64::from(i) / 49.0;
                [1000.0 * t + 0.123_456, 300.0 + 80.0 * (5.0 * t).sin()]
            })
            .collect();
        if let EventKind::River(r) = &mut s.events[1].kind {
            r.paths = vec![Stroke::from_xy(&pen)];
        }
    });
    let registers = m.to_section();
    let bytes =
        crate::gsk::scene_to_gsk_with(m.scene(), &[(SECTION, &registers)]).expect("encodes");
    let (read, sections) = crate::gsk::scene_from_gsk_with(&bytes).expect("decodes");
    assert_eq!(
        &read.scene,
        m.scene(),
        "the scene in memory is the scene stored"
    );
    let section = sections.iter().find(|(t, _)| *t == SECTION).expect("kept");
    let back = Mergeable::from_section(&read.scene, &section.1, B).expect("opens");
    assert_eq!(back.scene(), m.scene());
    assert_eq!(
        back.to_section(),
        registers,
        "nothing was taken as a new edit"
    );
}

#[test]
fn parameters_that_only_make_sense_together_merge_whole() {
    use crate::event::{Area, AreaParams};
    let mut s = base();
    s.push(
        Some("delta".into()),
        EventKind::Area(Area {
            contour: Stroke::from_xy(&[[300.0, 300.0], [700.0, 300.0], [500.0, 700.0]]),
            params: AreaParams {
                height_m: 20.0,
                material: Some(MaterialId(0)),
                fill: None,
            },
        }),
    );
    let (mut a, mut b) = (copy(&s, A), copy(&s, B));
    // The tablet turns the deposit into a lake; the laptop, later, gives the deposit another
    // material. Merged field by field, that would be a lake with a material.
    edit(&mut a, |s| {
        if let EventKind::Area(x) = &mut s.events[2].kind {
            x.params = AreaParams {
                height_m: -15.0,
                material: None,
                fill: Some(MaterialId(3)),
            };
        }
    });
    for name in ["one", "two"] {
        edit(&mut b, |s| s.events[0].name = Some(name.into()));
    }
    edit(&mut b, |s| {
        if let EventKind::Area(x) = &mut s.events[2].kind {
            x.params.material = Some(MaterialId(2));
        }
    });
    a.merge(&b);
    assert!(a.hidden().is_empty(), "{:?}", a.hidden());
    a.scene().validate().expect("valid");
    match &a.scene().events[2].kind {
        EventKind::Area(x) => assert_eq!(
            x.params.material,
            Some(MaterialId(2)),
            "the later edit wins whole"
        ),
        other => panic!("{other:?}"),
    }
}

/// The tablet forks an alternative interpretation and sketches in it; the laptop edits the
/// main line. Merged either way, each alternative keeps its own edits, and both survive a
/// file and the live sync's deltas.
#[test]
fn a_merge_keeps_alternatives_apart() {
    let s = base();
    let (mut tablet, mut laptop) = (copy(&s, A), copy(&s, B));
    assert_eq!(tablet.alternatives().len(), 1);
    assert!(
        tablet.alternatives_section().is_none(),
        "an unforked scene stores as before"
    );
    let channel = tablet.fork("Channel fill").expect("forks");
    assert!(
        tablet.fork("Channel fill").is_err(),
        "names are not taken twice"
    );
    edit(&mut tablet, |s| {
        s.push(Some("channel sand".into()), layer(12.0, 0));
    });
    edit(&mut laptop, |s| s.events[0].name = Some("granite".into()));
    let mut one = tablet.clone();
    one.merge(&laptop);
    let mut other = laptop.clone();
    other.merge(&tablet);
    assert_eq!(everything(&one), everything(&other));
    // The laptop still shows the main line, with its own edit and not the tablet's.
    assert_eq!(other.open_alternative(), MAIN);
    assert_eq!(other.scene().events.len(), 2);
    assert_eq!(other.scene().events[0].name.as_deref(), Some("granite"));
    let names: Vec<String> = other.alternatives().into_iter().map(|a| a.name).collect();
    assert_eq!(names, ["Main", "Channel fill"]);
    let fork = other
        .alternative_scene(channel)
        .expect("the laptop has the fork");
    assert_eq!(fork.events.len(), 3);
    assert_eq!(
        fork.events[0].name.as_deref(),
        Some("base"),
        "forked before the rename"
    );
    // The tablet shows the fork; its main line took the laptop's rename.
    assert_eq!(one.scene(), &fork);
    let main = one.alternative_scene(MAIN).expect("main");
    assert_eq!(&main, other.scene());
    // Through a file: the shown alternative in the scene, the others in their section.
    let back = Mergeable::from_sections(one.scene(), &one.sections(), C).expect("opens");
    assert_eq!(everything(&back), everything(&one));
    assert_eq!(back.open_alternative(), channel);
    // By delta, to a copy that never had the fork.
    let mut by_delta = laptop.clone();
    by_delta
        .apply_delta(&tablet.delta_since(&laptop.versions()))
        .expect("applies");
    assert_eq!(everything(&by_delta), everything(&other));
    // Undo in the fork of an edit made in the main line does nothing.
    let mut laptop2 = other.clone();
    let rename = edit(&mut laptop2, |s| s.events[1].name = Some("river".into()));
    laptop2.switch_to(channel).expect("opens");
    let before = laptop2.scene().clone();
    assert!(laptop2.revert(&rename).is_empty());
    assert_eq!(laptop2.scene(), &before);
    // Deleting: never the open one; a deleted alternative leaves every copy's list.
    assert!(laptop2.delete_alternative(channel).is_err());
    laptop2.delete_alternative(MAIN).expect("deletes");
    assert_eq!(laptop2.alternatives().len(), 1);
    one.merge(&laptop2);
    assert_eq!(one.alternatives().len(), 1);
    laptop2
        .rename_alternative(channel, "  Channel  ")
        .expect("renames");
    assert_eq!(laptop2.alternatives()[0].name, "Channel");
    assert!(laptop2.rename_alternative(channel, " ").is_err());
}
