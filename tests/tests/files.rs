//! Scene files: round trips, and decoders that never panic and never return a different
//! scene silently.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use std::path::Path;

use geosketch_core::file::{SceneFormat, mergeable_from_bytes, mergeable_to_bytes, save_mergeable};
use geosketch_core::gsk::{scene_from_gsk, scene_to_gsk};
use geosketch_core::json::{scene_from_json, scene_from_json_with_files, scene_to_json};
use geosketch_core::merge::{Mergeable, ReplicaId};
use geosketch_tests::{arb_scene_with_sections, files_beside, has_terrain, stored_as};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, ..ProptestConfig::default() })]

    #[test]
    fn json_round_trip(scene in arb_scene_with_sections()) {
        let text = scene_to_json(&scene);
        prop_assert_eq!(scene_from_json_with_files(&text, &mut files_beside(&scene)).unwrap(), scene);
    }

    #[test]
    fn gsk_round_trip(scene in arb_scene_with_sections()) {
        // Everything comes back, the drawn points within their quanta, and writes back to
        // the same bytes.
        let bytes = scene_to_gsk(&scene).unwrap();
        let back = scene_from_gsk(&bytes).unwrap();
        prop_assert!(!back.read_only);
        if let Err(e) = stored_as(&scene, &back.scene) {
            prop_assert!(false, "{}", e);
        }
        prop_assert_eq!(scene_to_gsk(&back.scene).unwrap(), bytes);
    }

    /// Random bytes, with or without a valid signature, never panic and never decode.
    #[test]
    fn gsk_garbage_is_refused(mut bytes in prop::collection::vec(any::<u8>(), 0..400), sign in any::<bool>()) {
        if sign && bytes.len() >= 8 {
            bytes[..8].copy_from_slice(&geosketch_core::gsk::SIGNATURE);
        }
        prop_assert!(scene_from_gsk(&bytes).is_err());
    }

    /// A damaged file is either refused or, if the damage happens to leave every checksum
    /// intact (it cannot here), decodes to exactly the scene the undamaged file holds.
    #[test]
    fn gsk_damage_never_changes_the_scene(
        scene in arb_scene_with_sections(),
        flips in prop::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 1..5),
        cut in prop::option::of(any::<prop::sample::Index>()),
    ) {
        let mut bytes = scene_to_gsk(&scene).unwrap();
        for (at, xor) in &flips {
            let k = at.index(bytes.len());
            bytes[k] ^= xor;
        }
        if let Some(cut) = cut {
            bytes.truncate(cut.index(bytes.len()));
        }
        let stored = scene_from_gsk(&scene_to_gsk(&scene).unwrap()).unwrap().scene;
        match scene_from_gsk(&bytes) {
            Err(e) => prop_assert!(!e.to_string().is_empty()),
            Ok(decoded) => prop_assert_eq!(decoded.scene, stored),
        }
    }

    /// Garbage text never panics the JSON reader.
    #[test]
    fn json_garbage_is_refused(text in "\\PC{0,200}") {
        let _ = scene_from_json(&text);
    }

    /// Damaged scene JSON is refused or still a valid scene; never a panic.
    #[test]
    fn json_damage_is_handled(scene in arb_scene_with_sections(), at in any::<prop::sample::Index>(), byte in any::<u8>()) {
        let mut text = scene_to_json(&scene).into_bytes();
        let k = at.index(text.len());
        text[k] = byte;
        if let Ok(text) = String::from_utf8(text)
            && let Ok(s) = scene_from_json(&text)
        {
            prop_assert!(s.validate().is_ok());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// A file made as bytes (a browser's download) is the file a save writes, and opens again
    /// (a browser's upload) as the copy it was: a .gsk with its registers, JSON with its scene,
    /// or, for JSON that names photos or an elevation model it does not hold, a sentence that
    /// says to open the .gsk.
    #[test]
    fn file_bytes_open_as_the_copy_they_were(scene in arb_scene_with_sections()) {
        let copy = Mergeable::from_scene(&scene, ReplicaId::of_content(&scene), ReplicaId(7));
        let gsk = mergeable_to_bytes(&copy, SceneFormat::Gsk).unwrap();
        let dir = std::env::temp_dir().join(format!("geosketch-bytes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        save_mergeable(&dir.join("a.gsk"), &copy).unwrap();
        prop_assert_eq!(&std::fs::read(dir.join("a.gsk")).unwrap(), &gsk);

        let back = mergeable_from_bytes(Path::new("a.gsk"), &gsk, ReplicaId(8)).unwrap();
        prop_assert_eq!(&mergeable_to_bytes(&back, SceneFormat::Gsk).unwrap(), &gsk);
        if let Err(e) = stored_as(copy.scene(), back.scene()) {
            prop_assert!(false, "{}", e);
        }

        let json = mergeable_to_bytes(&copy, SceneFormat::Json).unwrap();
        match mergeable_from_bytes(Path::new("a.json"), &json, ReplicaId(8)) {
            Ok(back) => {
                prop_assert!(scene.backdrops.is_empty() && !has_terrain(&scene));
                prop_assert_eq!(back.scene(), copy.scene());
            }
            Err(e) => {
                prop_assert!(!scene.backdrops.is_empty() || has_terrain(&scene), "{}", e);
                prop_assert!(e.to_string().contains(".gsk"), "{}", e);
            }
        }
        prop_assert!(mergeable_from_bytes(Path::new("a.txt"), &gsk, ReplicaId(8)).is_err());
        prop_assert!(mergeable_from_bytes(Path::new("a.gsk"), &json, ReplicaId(8)).is_err());
    }
}
