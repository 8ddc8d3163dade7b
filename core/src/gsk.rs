//! `.gsk`, the compact binary scene file: a checked container around a postcard payload.
//!
//! Postcard alone carries no integrity: a third of randomly damaged postcard scenes still
//! decode, into a different scene. So every byte of a `.gsk` file is covered by a CRC-32.
//! Layout (integers little-endian):
//!
//! ```text
//! 0   8  signature     89 'G' 'S' 'K' 0D 0A 1A 0A  (PNG-style: catches 7-bit and line-ending damage)
//! 8   2  read version  a reader refuses a file whose read version is newer than it knows
//! 10  2  write version a file whose write version is newer opens read-only
//! 12  4  flags         reserved, 0
//! 16  4  CRC-32 of bytes 0..16
//! 20     sections until "ENDS":
//!        tag [4]  ASCII; an upper-case first letter marks a section a reader must understand,
//!                 a lower-case one a section it may skip
//!        len u32  payload length
//!        payload
//!        crc u32  CRC-32 of tag, len and payload
//! ```
//!
//! Sections: `SCEN` (the postcard-encoded grid, materials and events; without their drawn
//! points when `PNTS` holds them), `PNTS` (every drawn point, in [`crate::compact`]'s
//! encoding, deflated when that pays; version 8), `PHYS` (compaction
//! and per-material compaction parameters, only when the scene has any), `back` (the photos
//! behind sections, their image bytes embedded; only when the scene has any) and `ENDS`
//! (empty; a file without it was cut short), and `patt` (each material's rock pattern and
//! its scale, only when one differs from its lithology's), `note` (the arrows, curves and
//! labels drawn on the model, only when there are any) and `guid` (the events' pattern
//! guides, only when there are any), and `stry` (the stories told with key-frames, only when
//! there are any; version 10; version 9 wrote them, with fewer parts to a key-frame, in
//! `stor`, which this build still reads). A file with a terrain (its elevations inside `SCEN`)
//! has read version 11; one with `PNTS` read version 8 (older builds
//! cannot rebuild its strokes); one with horizons written without it read version 3; one with
//! faults or a `PHYS` section read version 2, so that older readers refuse it clearly; any
//! other file stays readable by version-1 readers. `back` is optional: a reader that does not
//! know it still reads the geology right, and so are `patt`, `note` and `guid`. The write
//! version is the oldest that keeps all of the file when it saves it: 10 with stories, 7 with
//! pattern guides,
//! 6 with annotations, 5 with
//! patterns of the materials' own, 4 with backdrops (older builds open such a file read-only
//! rather than drop them), 3 otherwise.

use crate::error::Error;
use crate::scene::Scene;

/// The signature at the start of every `.gsk` file.
pub const SIGNATURE: [u8; 8] = [0x89, b'G', b'S', b'K', 0x0D, 0x0A, 0x1A, 0x0A];

/// The newest container version this build reads and writes.
pub const FORMAT_VERSION: u16 = 11;

const HEADER_LEN: usize = 20;
const TAG_SCENE: [u8; 4] = *b"SCEN";
const TAG_END: [u8; 4] = *b"ENDS";
const TAG_PHYSICS: [u8; 4] = *b"PHYS";
const TAG_BACKDROPS: [u8; 4] = *b"back";
const TAG_PATTERNS: [u8; 4] = *b"patt";
const TAG_ANNOTATIONS: [u8; 4] = *b"note";
const TAG_GUIDES: [u8; 4] = *b"guid";
const TAG_POINTS: [u8; 4] = *b"PNTS";
const TAG_STORIES: [u8; 4] = *b"stry";
/// Stories as version 9 wrote them.
const TAG_STORIES_V9: [u8; 4] = *b"stor";

/// A material as `SCEN` holds it (version 1's fields).
#[derive(serde::Serialize, serde::Deserialize)]
struct MaterialWire {
    name: String,
    color: crate::material::Rgb,
    opacity: f64,
    lithology: crate::material::Lithology,
    group: Option<String>,
}

/// What `SCEN` holds.
#[derive(serde::Serialize, serde::Deserialize)]
struct SceneWire {
    grid: crate::grid::Grid,
    materials: Vec<MaterialWire>,
    events: Vec<crate::event::Event>,
}

/// What `PHYS` holds.
#[derive(serde::Serialize, serde::Deserialize)]
struct PhysicsWire {
    compaction: Option<crate::compaction::Compaction>,
    athy: Vec<Option<[f64; 2]>>,
}

fn split(scene: &Scene) -> (SceneWire, Option<PhysicsWire>) {
    let wire = SceneWire {
        grid: scene.grid,
        materials: scene
            .materials
            .iter()
            .map(|m| MaterialWire {
                name: m.name.clone(),
                color: m.color,
                opacity: m.opacity,
                lithology: m.lithology,
                group: m.group.clone(),
            })
            .collect(),
        events: scene.events.clone(),
    };
    let physics = (scene.compaction.is_some() || scene.materials.iter().any(|m| m.athy.is_some()))
        .then(|| PhysicsWire {
            compaction: scene.compaction,
            athy: scene.materials.iter().map(|m| m.athy).collect(),
        });
    (wire, physics)
}

/// Takes the drawn points out of `wire` into their compact encoding (`PNTS`), or leaves them
/// where they are (written exactly, as before version 8) when quantising them would make the
/// scene invalid (points closer than the quantum along a section, say) or there are none.
fn compact_points(scene: &Scene, wire: &mut SceneWire) -> Result<Option<Vec<u8>>, Error> {
    let mut events = wire.events.clone();
    if crate::compact::point_lists(&mut events).is_empty() {
        return Ok(None);
    }
    let bytes = crate::compact::take_points(&mut events)?;
    let mut back = events.clone();
    crate::compact::restore_points(&mut back, &bytes)?;
    let quantised = Scene {
        events: back,
        ..scene.clone()
    };
    if quantised.validate().is_err() {
        return Ok(None);
    }
    wire.events = events;
    Ok(Some(crate::compact::pack(&bytes)))
}

/// A decoded `.gsk` file.
#[derive(Clone, Debug, PartialEq)]
pub struct GskScene {
    /// The scene.
    pub scene: Scene,
    /// True when a newer geosketch wrote the file with features this build would not keep:
    /// it can be viewed, but saving over it would lose them.
    pub read_only: bool,
}

/// Encodes a scene as `.gsk` bytes.
pub fn scene_to_gsk(scene: &Scene) -> Result<Vec<u8>, Error> {
    scene_to_gsk_with(scene, &[])
}

/// Encodes a scene as `.gsk` bytes with extra optional sections (tags with a lower-case
/// first letter, which readers that do not know them skip), e.g. an app's undo history.
pub fn scene_to_gsk_with(scene: &Scene, extra: &[([u8; 4], &[u8])]) -> Result<Vec<u8>, Error> {
    encode(scene, extra, true)
}

/// The file, its drawn points in `PNTS` when `compact` (as version 8 writes them) or in
/// `SCEN` (as every version before did).
fn encode(scene: &Scene, extra: &[([u8; 4], &[u8])], compact: bool) -> Result<Vec<u8>, Error> {
    if let Some((tag, _)) = extra.iter().find(|(t, _)| !t[0].is_ascii_lowercase()) {
        return Err(Error::Damaged(format!(
            "extra section {:?} must be optional (a lower-case first letter)",
            String::from_utf8_lossy(tag)
        )));
    }
    let (mut wire, physics) = split(scene);
    let points = if compact {
        compact_points(scene, &mut wire)?
    } else {
        None
    };
    let payload = postcard::to_stdvec(&wire)
        .map_err(|e| Error::Damaged(format!("the scene cannot be encoded: {e}")))?;
    let physics = physics
        .map(|p| postcard::to_stdvec(&p))
        .transpose()
        .map_err(|e| Error::Damaged(format!("the scene cannot be encoded: {e}")))?;
    let has =
        |kind: fn(&crate::event::EventKind) -> bool| scene.events.iter().any(|e| kind(&e.kind));
    let faults = has(|k| matches!(k, crate::event::EventKind::Fault(_)));
    let horizons = has(|k| {
        matches!(
            k,
            crate::event::EventKind::Horizon(_) | crate::event::EventKind::Fold(_)
        )
    });
    let terrain = has(|k| matches!(k, crate::event::EventKind::Terrain(_)));
    // The oldest version that reads the file right: readers before 11 do not know terrains,
    // before 3 horizons.
    let read_version: u16 = if terrain {
        11
    } else if points.is_some() {
        8
    } else if horizons {
        3
    } else if faults || physics.is_some() {
        2
    } else {
        1
    };
    let backdrops = (!scene.backdrops.is_empty())
        .then(|| {
            let wire: Vec<crate::backdrop::BackdropWire> = scene
                .backdrops
                .iter()
                .map(crate::backdrop::BackdropWire::from_backdrop)
                .collect();
            postcard::to_stdvec(&wire)
        })
        .transpose()
        .map_err(|e| Error::Damaged(format!("the backdrops cannot be encoded: {e}")))?;
    let own_patterns = scene
        .materials
        .iter()
        .any(|m| m.pattern.is_some() || m.pattern_scale != 1.0);
    let patterns = own_patterns
        .then(|| {
            let wire: Vec<(Option<u16>, f64)> = scene
                .materials
                .iter()
                .map(|m| (m.pattern, m.pattern_scale))
                .collect();
            postcard::to_stdvec(&wire)
        })
        .transpose()
        .map_err(|e| Error::Damaged(format!("the patterns cannot be encoded: {e}")))?;
    let annotations = (!scene.annotations.is_empty())
        .then(|| postcard::to_stdvec(&scene.annotations))
        .transpose()
        .map_err(|e| Error::Damaged(format!("the annotations cannot be encoded: {e}")))?;
    // Guides of events the scene has (one cut short in time keeps those of later events).
    let guides: Vec<&crate::guide::PatternGuide> = scene
        .guides
        .iter()
        .filter(|g| scene.index_of(g.event).is_some())
        .collect();
    let guides = (!guides.is_empty())
        .then(|| postcard::to_stdvec(&guides))
        .transpose()
        .map_err(|e| Error::Damaged(format!("the pattern guides cannot be encoded: {e}")))?;
    let stories = (!scene.stories.is_empty())
        .then(|| postcard::to_stdvec(&scene.stories))
        .transpose()
        .map_err(|e| Error::Damaged(format!("the stories cannot be encoded: {e}")))?;
    let write_version: u16 = if stories.is_some() {
        10
    } else if guides.is_some() {
        7
    } else if annotations.is_some() {
        6
    } else if patterns.is_some() {
        5
    } else if backdrops.is_some() {
        4
    } else {
        3
    };
    // A reader that cannot read the file cannot keep it either.
    let write_version = write_version.max(read_version);
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len() + 24);
    out.extend_from_slice(&SIGNATURE);
    out.extend_from_slice(&read_version.to_le_bytes());
    out.extend_from_slice(&write_version.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    push_section(&mut out, TAG_SCENE, &payload)?;
    if let Some(points) = &points {
        push_section(&mut out, TAG_POINTS, points)?;
    }
    if let Some(physics) = &physics {
        push_section(&mut out, TAG_PHYSICS, physics)?;
    }
    if let Some(backdrops) = &backdrops {
        push_section(&mut out, TAG_BACKDROPS, backdrops)?;
    }
    if let Some(patterns) = &patterns {
        push_section(&mut out, TAG_PATTERNS, patterns)?;
    }
    if let Some(annotations) = &annotations {
        push_section(&mut out, TAG_ANNOTATIONS, annotations)?;
    }
    if let Some(guides) = &guides {
        push_section(&mut out, TAG_GUIDES, guides)?;
    }
    if let Some(stories) = &stories {
        push_section(&mut out, TAG_STORIES, stories)?;
    }
    for (tag, bytes) in extra {
        push_section(&mut out, *tag, bytes)?;
    }
    push_section(&mut out, TAG_END, &[])?;
    Ok(out)
}

fn push_section(out: &mut Vec<u8>, tag: [u8; 4], payload: &[u8]) -> Result<(), Error> {
    let len = u32::try_from(payload.len())
        .map_err(|_| Error::Damaged("the scene is larger than 4 GiB".into()))?;
    let start = out.len();
    out.extend_from_slice(&tag);
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(payload);
    let crc = crc32fast::hash(&out[start..]);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(())
}

fn u16_at(bytes: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([bytes[at], bytes[at + 1]])
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

/// Decodes `.gsk` bytes. A damaged, truncated or newer file is an error that says which; it
/// never yields a scene that differs from the one written.
pub fn scene_from_gsk(bytes: &[u8]) -> Result<GskScene, Error> {
    scene_from_gsk_with(bytes).map(|(scene, _)| scene)
}

/// An optional section of a `.gsk` file: its tag and payload.
pub type Section = ([u8; 4], Vec<u8>);

/// Decodes `.gsk` bytes and also returns the optional sections it holds (checked like the
/// rest).
pub fn scene_from_gsk_with(bytes: &[u8]) -> Result<(GskScene, Vec<Section>), Error> {
    let write_version = check_header(bytes)?;
    let mut at = HEADER_LEN;
    let mut scene: Option<SceneWire> = None;
    let mut physics: Option<PhysicsWire> = None;
    let mut backdrops: Option<Vec<crate::backdrop::BackdropWire>> = None;
    let mut patterns: Option<Vec<(Option<u16>, f64)>> = None;
    let mut annotations: Option<Vec<crate::annotation::Annotation>> = None;
    let mut guides: Option<Vec<crate::guide::PatternGuide>> = None;
    let mut stories: Option<Vec<crate::story::Story>> = None;
    let mut points: Option<&[u8]> = None;
    let mut optional: Vec<Section> = Vec::new();
    loop {
        let (tag, payload, next) = section_at(bytes, at)?;
        let name = String::from_utf8_lossy(&tag).into_owned();
        at = next;
        match tag {
            TAG_END => {
                if at != bytes.len() {
                    return Err(Error::Damaged(format!(
                        "{} bytes follow the end marker",
                        bytes.len() - at
                    )));
                }
                break;
            }
            TAG_SCENE => {
                if scene.is_some() {
                    return Err(Error::Damaged("the file holds two scenes".into()));
                }
                scene = Some(decode_whole(payload, "the scene", "does")?);
            }
            TAG_POINTS => {
                if points.is_some() {
                    return Err(Error::Damaged("the file holds two PNTS sections".into()));
                }
                points = Some(payload);
            }
            TAG_PHYSICS => {
                if physics.is_some() {
                    return Err(Error::Damaged("the file holds two PHYS sections".into()));
                }
                physics = Some(decode_whole(payload, "the compaction settings", "do")?);
            }
            TAG_BACKDROPS => {
                if backdrops.is_some() {
                    return Err(Error::Damaged(
                        "the file holds two backdrop sections".into(),
                    ));
                }
                backdrops = Some(decode_whole(payload, "the backdrops", "do")?);
            }
            TAG_PATTERNS => {
                if patterns.is_some() {
                    return Err(Error::Damaged("the file holds two pattern sections".into()));
                }
                patterns = Some(decode_whole(payload, "the patterns", "do")?);
            }
            TAG_ANNOTATIONS => {
                if annotations.is_some() {
                    return Err(Error::Damaged(
                        "the file holds two annotation sections".into(),
                    ));
                }
                annotations = Some(decode_whole(payload, "the annotations", "do")?);
            }
            TAG_GUIDES => {
                if guides.is_some() {
                    return Err(Error::Damaged(
                        "the file holds two pattern guide sections".into(),
                    ));
                }
                guides = Some(decode_whole(payload, "the pattern guides", "do")?);
            }
            TAG_STORIES => {
                if stories.is_some() {
                    return Err(Error::Damaged("the file holds two story sections".into()));
                }
                stories = Some(decode_whole(payload, "the stories", "do")?);
            }
            TAG_STORIES_V9 => {
                if stories.is_some() {
                    return Err(Error::Damaged("the file holds two story sections".into()));
                }
                let old: Vec<crate::story::wire::StoryV9> =
                    decode_whole(payload, "the stories", "do")?;
                stories = Some(old.into_iter().map(Into::into).collect());
            }
            // An optional section: an app's own data, or a newer build's.
            _ if tag[0].is_ascii_lowercase() => optional.push((tag, payload.to_vec())),
            _ => {
                return Err(Error::Newer(format!(
                    "it holds a section {name:?} this build does not know"
                )));
            }
        }
    }
    let mut wire = scene.ok_or_else(|| Error::Damaged("the file holds no scene".into()))?;
    if let Some(points) = points {
        crate::compact::restore_points(&mut wire.events, &crate::compact::unpack(points)?)?;
    }
    let mut scene = assemble(wire, physics)?;
    if let Some(p) = patterns {
        if p.len() != scene.materials.len() {
            return Err(Error::Damaged(format!(
                "patt has patterns for {} materials; the scene has {}",
                p.len(),
                scene.materials.len()
            )));
        }
        for (m, (pattern, scale)) in scene.materials.iter_mut().zip(p) {
            m.pattern = pattern;
            m.pattern_scale = scale;
        }
    }
    scene.annotations = annotations.unwrap_or_default();
    scene.guides = guides.unwrap_or_default();
    scene.stories = stories.unwrap_or_default();
    scene.backdrops = backdrops
        .unwrap_or_default()
        .into_iter()
        .map(crate::backdrop::BackdropWire::into_backdrop)
        .collect();
    scene.validate()?;
    Ok((
        GskScene {
            scene,
            read_only: write_version > FORMAT_VERSION,
        },
        optional,
    ))
}

/// Checks the signature, the header's checksum, its read version and its flags; returns the
/// write version.
fn check_header(bytes: &[u8]) -> Result<u16, Error> {
    if bytes.len() < SIGNATURE.len() || bytes[..4] != SIGNATURE[..4] {
        return Err(Error::NotAScene(
            "the file does not start with the .gsk signature".into(),
        ));
    }
    if bytes[..8] != SIGNATURE {
        return Err(Error::Damaged(
            "the signature is altered (was the file transferred as text?)".into(),
        ));
    }
    if bytes.len() < HEADER_LEN {
        return Err(Error::Damaged("truncated inside the header".into()));
    }
    if crc32fast::hash(&bytes[..16]) != u32_at(bytes, 16) {
        return Err(Error::Damaged("the header checksum does not match".into()));
    }
    let read_version = u16_at(bytes, 8);
    if read_version > FORMAT_VERSION {
        return Err(Error::Newer(format!(
            "format version {read_version}; this build reads version {FORMAT_VERSION}"
        )));
    }
    if u32_at(bytes, 12) != 0 {
        return Err(Error::Newer(
            "the file uses header flags this build does not know".into(),
        ));
    }
    Ok(u16_at(bytes, 10))
}

/// The section at byte `at`, checked against its length and checksum: its tag, its payload
/// and where the next section starts.
fn section_at(bytes: &[u8], at: usize) -> Result<([u8; 4], &[u8], usize), Error> {
    if bytes.len() - at < 8 {
        return Err(Error::Damaged(format!(
            "truncated at byte {at}: the file ends before its end marker"
        )));
    }
    let tag: [u8; 4] = [bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]];
    let len = u32_at(bytes, at + 4) as usize;
    let name = String::from_utf8_lossy(&tag);
    let available = bytes.len() - at - 8;
    if available < 4 || len > available - 4 {
        return Err(Error::Damaged(format!(
            "truncated: section {name:?} at byte {at} claims {len} bytes, the file holds {}",
            available.saturating_sub(4)
        )));
    }
    let end = at + 8 + len;
    if crc32fast::hash(&bytes[at..end]) != u32_at(bytes, end) {
        return Err(Error::Damaged(format!(
            "section {name:?} at byte {at} fails its checksum"
        )));
    }
    Ok((tag, &bytes[at + 8..end], end + 4))
}

/// Decodes a section's payload, which must hold `what` and nothing more (`does` is the verb
/// that goes with `what` in the message).
fn decode_whole<T: serde::de::DeserializeOwned>(
    payload: &[u8],
    what: &str,
    does: &str,
) -> Result<T, Error> {
    let (decoded, rest) = postcard::take_from_bytes::<T>(payload)
        .map_err(|e| Error::Damaged(format!("{what} {does} not decode: {e}")))?;
    if !rest.is_empty() {
        return Err(Error::Damaged(format!(
            "{} unexplained bytes after {what}",
            rest.len()
        )));
    }
    Ok(decoded)
}

/// The scene from its sections: the materials take their compaction parameters from `PHYS`.
fn assemble(wire: SceneWire, physics: Option<PhysicsWire>) -> Result<Scene, Error> {
    if let Some(p) = &physics
        && p.athy.len() != wire.materials.len()
    {
        return Err(Error::Damaged(format!(
            "PHYS has compaction parameters for {} materials; the scene has {}",
            p.athy.len(),
            wire.materials.len()
        )));
    }
    let athy = physics.as_ref().map(|p| p.athy.clone());
    Ok(Scene {
        grid: wire.grid,
        materials: wire
            .materials
            .into_iter()
            .enumerate()
            .map(|(k, m)| crate::material::Material {
                name: m.name,
                color: m.color,
                opacity: m.opacity,
                lithology: m.lithology,
                group: m.group,
                athy: athy.as_ref().and_then(|a| a[k]),
                pattern: None,
                pattern_scale: 1.0,
            })
            .collect(),
        events: wire.events,
        compaction: physics.and_then(|p| p.compaction),
        backdrops: Vec::new(),
        annotations: Vec::new(),
        guides: Vec::new(),
        stories: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::json::scene_from_json;

    fn scene() -> Scene {
        scene_from_json(
            r##"{"geosketch": 1, "grid": {"columns": [8, 8], "size": [100, 100, 50]},
            "materials": [{"name": "sand", "color": "#e6c35c"}],
            "events": [{"kind": "layer", "thickness": 5, "material": "sand"},
                       {"kind": "river", "path": [[0, 50], [100, 50, 0.75]], "width": 20, "depth": 3}]}"##,
        )
        .unwrap()
    }

    /// A scene with no drawn points.
    fn layers() -> Scene {
        scene_from_json(
            r##"{"geosketch": 1, "grid": {"columns": [8, 8], "size": [100, 100, 50]},
            "materials": [{"name": "sand", "color": "#e6c35c"}],
            "events": [{"kind": "layer", "thickness": 5, "material": "sand"}]}"##,
        )
        .unwrap()
    }

    #[test]
    fn round_trip() {
        let s = scene();
        let bytes = scene_to_gsk(&s).unwrap();
        let back = scene_from_gsk(&bytes).unwrap();
        assert_eq!(back.scene, s);
        assert!(!back.read_only);
    }

    #[test]
    fn faults_and_compaction_round_trip_and_raise_the_read_version() {
        let plain = scene_to_gsk(&layers()).unwrap();
        assert_eq!(
            u16_at(&plain, 8),
            1,
            "files without new features stay readable by v1"
        );
        let mut s = scene();
        s.compaction = Some(crate::compaction::Compaction {
            strength: 1.5,
            mode: crate::compaction::CompactionMode::Elastic,
        });
        s.materials[0].athy = Some([0.5, 0.3]);
        s.push(
            None,
            crate::event::EventKind::Fault(crate::event::Fault {
                trace: crate::stroke::Stroke::from_xy(&[[10.0, 10.0], [90.0, 80.0]]),
                profile: vec![[-50.0, 60.0], [0.0, 40.0], [80.0, -20.0]],
                slip_m: [3.0, -4.0],
                taper: true,
            }),
        );
        let bytes = scene_to_gsk(&s).unwrap();
        // Drawn points in PNTS: version 8.
        assert_eq!(u16_at(&bytes, 8), 8);
        assert_eq!(scene_from_gsk(&bytes).unwrap().scene, s);
        let mut physics_only = layers();
        physics_only.compaction = s.compaction;
        assert_eq!(u16_at(&scene_to_gsk(&physics_only).unwrap(), 8), 2);
    }

    /// Backdrops travel embedded; they raise the write version (older builds open the file
    /// read-only rather than drop the photo) but not the read version.
    #[test]
    fn backdrops_are_embedded_and_raise_only_the_write_version() {
        let plain = scene_to_gsk(&layers()).unwrap();
        assert_eq!(u16_at(&plain, 10), 3);
        let mut s = layers();
        s.backdrops.push(crate::backdrop::tests::backdrop());
        let bytes = scene_to_gsk(&s).unwrap();
        assert_eq!((u16_at(&bytes, 8), u16_at(&bytes, 10)), (1, 4));
        let back = scene_from_gsk(&bytes).unwrap();
        assert_eq!(back.scene, s);
        assert_eq!(
            &back.scene.backdrops[0].bytes[..],
            &crate::backdrop::tests::PNG_1X1[..]
        );
        // Damage inside the photo is caught by its section's checksum.
        let at = bytes.len() - 40;
        let mut damaged = bytes.clone();
        damaged[at] ^= 0x10;
        assert!(scene_from_gsk(&damaged).is_err());
    }

    /// A material's own pattern travels in `patt` and raises the write version to 5.
    #[test]
    fn patterns_round_trip() {
        let mut s = layers();
        s.materials[0].pattern = Some(608);
        s.materials[0].pattern_scale = 2.0;
        let bytes = scene_to_gsk(&s).unwrap();
        assert_eq!(u16_at(&bytes, 10), 5);
        assert_eq!(scene_from_gsk(&bytes).unwrap().scene, s);
        let json = crate::json::scene_to_json(&s);
        assert!(json.contains(r#""pattern": 608"#), "{json}");
        assert_eq!(crate::json::scene_from_json(&json).unwrap(), s);
        s.materials[0].pattern = Some(0);
        let json = crate::json::scene_to_json(&s);
        assert!(json.contains(r#""pattern": "none""#), "{json}");
        assert_eq!(crate::json::scene_from_json(&json).unwrap(), s);
        s.materials[0].pattern = Some(999);
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("not one geosketch draws")
        );
    }

    /// Annotations travel in `note`, raise the write version to 6 and not the read version,
    /// and come back exactly from `.gsk` and JSON.
    #[test]
    fn annotations_round_trip() {
        use crate::annotation::{Annotation, AnnotationKind};
        let mut s = layers();
        let read_before = u16_at(&scene_to_gsk(&s).unwrap(), 8);
        let mut arrow = Annotation::new(
            AnnotationKind::Arrow,
            vec![[10.0, 20.0, 5.5], [40.25, 60.0, 3.0]],
        );
        arrow.text = "flow \u{2192} north, \"quoted\"".into();
        let mut label = Annotation::new(AnnotationKind::Label, vec![[50.0, 0.0, 12.0]]);
        label.color = crate::material::Rgb([1, 2, 3]);
        s.annotations = vec![arrow, label];
        let bytes = scene_to_gsk(&s).unwrap();
        assert_eq!(u16_at(&bytes, 10), 6);
        assert_eq!(u16_at(&bytes, 8), read_before);
        assert_eq!(scene_from_gsk(&bytes).unwrap().scene, s);
        let json = crate::json::scene_to_json(&s);
        assert!(json.contains(r#""kind": "arrow""#), "{json}");
        assert_eq!(crate::json::scene_from_json(&json).unwrap(), s);
        // A damaged annotation is refused with where and why.
        let bad = json.replace(r#""kind": "label""#, r#""kind": "note""#);
        let e = crate::json::scene_from_json(&bad).unwrap_err().to_string();
        assert!(e.contains("annotations[1]") && e.contains("kind"), "{e}");
        s.annotations[0].points.truncate(1);
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("annotations[0] (arrow)"), "{e}");
    }

    /// Pattern guides travel in `guid` and raise the write version to 7; JSON names the event
    /// by its place in `events`; a guide of an event the scene lacks is not written.
    #[test]
    fn pattern_guides_round_trip() {
        use crate::guide::PatternGuide;
        use crate::section::Section;
        let mut s = layers();
        let section = Section {
            from: [0.0, 50.0],
            to: [100.0, 50.0],
        };
        let top = vec![[0.0, 4.0], [50.5, 4.5], [100.0, 3.0]];
        let bottom = vec![[10.0, 1.0], [90.0, 0.5]];
        s.guides = vec![PatternGuide::new(
            s.events[0].uid,
            section,
            vec![top, bottom],
        )];
        let bytes = scene_to_gsk(&s).unwrap();
        assert_eq!(u16_at(&bytes, 10), 7);
        assert_eq!(scene_from_gsk(&bytes).unwrap().scene, s);
        let json = crate::json::scene_to_json(&s);
        assert!(json.contains(r#""guides""#), "{json}");
        assert_eq!(crate::json::scene_from_json(&json).unwrap(), s);
        // An event that is not there is refused in JSON with where and why.
        let bad = json.replace(r#""event": 0"#, r#""event": 7"#);
        let e = crate::json::scene_from_json(&bad).unwrap_err().to_string();
        assert!(e.contains("guides[0]") && e.contains("event 7"), "{e}");
        // A damaged curve is refused.
        let mut damaged = s.clone();
        damaged.guides[0].curves[1].truncate(1);
        let e = damaged.validate().unwrap_err().to_string();
        assert!(e.contains("guides[0]"), "{e}");
        // Two guides for one event are refused.
        let mut twice = s.clone();
        twice.guides.push(twice.guides[0].clone());
        assert!(
            twice
                .validate()
                .unwrap_err()
                .to_string()
                .contains("another")
        );
        // The guide of an event cut away in time is neither an error nor written.
        let cut = s.truncated(0);
        assert!(cut.validate().is_ok());
        let back = scene_from_gsk(&scene_to_gsk(&cut).unwrap()).unwrap().scene;
        assert!(back.guides.is_empty());
        assert!(!crate::json::scene_to_json(&cut).contains("guides"));
    }

    /// Files as versions before 8 wrote them, the points inside `SCEN` at full precision,
    /// open as they were; the same scene written now comes back within the quanta and writes
    /// back to the same bytes.
    #[test]
    fn files_from_before_the_compact_points_still_open() {
        let mut s = scene();
        if let crate::event::EventKind::River(r) = &mut s.events[1].kind {
            r.paths[0].points[1].pressure = Some(0.8);
            r.paths[0].points[0].x = 0.123_456_789;
        }
        let old = encode(&s, &[], false).unwrap();
        assert_eq!(u16_at(&old, 8), 1);
        assert_eq!(scene_from_gsk(&old).unwrap().scene, s);
        let new = scene_to_gsk(&s).unwrap();
        assert_eq!(u16_at(&new, 8), 8);
        let back = scene_from_gsk(&new).unwrap().scene;
        let crate::event::EventKind::River(r) = &back.events[1].kind else {
            panic!("{:?}", back.events[1]);
        };
        assert_eq!(r.paths[0].points[0].x, 0.123);
        assert_eq!(r.paths[0].points[1].pressure, Some(819.0 / 1024.0));
        assert_eq!(scene_to_gsk(&back).unwrap(), new);
        assert!(new.len() < old.len());
    }

    /// Points that rounding would make invalid (a section curve's points closer than the
    /// quantum along it) are written as before, at full precision.
    #[test]
    fn points_rounding_would_spoil_are_kept_whole() {
        let mut s = layers();
        s.push(
            None,
            crate::event::EventKind::Fold(crate::event::Fold {
                sections: vec![crate::section::SectionCurve {
                    section: crate::section::Section {
                        from: [0.0, 50.0],
                        to: [100.0, 50.0],
                    },
                    curve: vec![[10.0, 1.0], [10.0002, 2.0], [60.0, 0.0]],
                }],
            }),
        );
        assert!(s.validate().is_ok());
        let bytes = scene_to_gsk(&s).unwrap();
        assert!(u16_at(&bytes, 8) < 8);
        assert_eq!(scene_from_gsk(&bytes).unwrap().scene, s);
    }

    /// A file with every kind of section: drawn points, physics, patterns, annotations,
    /// guides.
    fn full() -> Scene {
        let mut s = scene();
        s.compaction = Some(crate::compaction::Compaction {
            strength: 1.0,
            mode: crate::compaction::CompactionMode::Irreversible,
        });
        s.materials[0].pattern = Some(608);
        s.annotations = vec![crate::annotation::Annotation::new(
            crate::annotation::AnnotationKind::Label,
            vec![[10.0, 20.0, 3.0]],
        )];
        s.guides = vec![crate::guide::PatternGuide::new(
            s.events[0].uid,
            crate::section::Section {
                from: [0.0, 50.0],
                to: [100.0, 50.0],
            },
            vec![vec![[0.0, 2.0], [100.0, 4.0]]],
        )];
        s
    }

    /// The sections of a file: (start, payload start, payload end).
    fn sections(bytes: &[u8]) -> Vec<(usize, usize, usize)> {
        let mut out = Vec::new();
        let mut at = HEADER_LEN;
        while at < bytes.len() {
            let len = u32_at(bytes, at + 4) as usize;
            out.push((at, at + 8, at + 8 + len));
            at += 12 + len;
        }
        out
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

        /// Bytes damaged at random are refused: the checksums catch them.
        #[test]
        fn damaged_files_are_refused(
            flips in proptest::collection::vec((proptest::prelude::any::<proptest::sample::Index>(), 1u8..=255), 1..4),
        ) {
            let mut bytes = scene_to_gsk(&full()).unwrap();
            for (at, v) in flips {
                let k = at.index(bytes.len());
                bytes[k] ^= v;
            }
            proptest::prop_assert!(scene_from_gsk(&bytes).is_err());
        }

        /// Damage inside a section whose checksum is made to match (what no random damage
        /// does) reaches the decoders: they refuse it or give a valid scene, never panic.
        #[test]
        fn damage_past_the_checksums_never_panics(
            section in proptest::prelude::any::<proptest::sample::Index>(),
            flips in proptest::collection::vec((proptest::prelude::any::<proptest::sample::Index>(), 1u8..=255), 1..4),
        ) {
            let mut bytes = scene_to_gsk(&full()).unwrap();
            let all = sections(&bytes);
            let (start, from, to) = all[section.index(all.len() - 1)];
            for (at, v) in flips {
                let k = from + at.index(to - from);
                bytes[k] ^= v;
            }
            let crc = crc32fast::hash(&bytes[start..to]);
            bytes[to..to + 4].copy_from_slice(&crc.to_le_bytes());
            if let Ok(back) = scene_from_gsk(&bytes) {
                proptest::prop_assert!(back.scene.validate().is_ok());
            }
        }
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = scene_to_gsk(&scene()).unwrap();
        for n in 0..bytes.len() {
            assert!(scene_from_gsk(&bytes[..n]).is_err(), "prefix of {n} bytes");
        }
    }

    /// A file version 9 wrote, its stories in `stor` (key-frames without the staircase, the
    /// hidden layers and the layers shown), opens with its stories whole; saved again, they
    /// go to `stry` and the file to version 10.
    #[test]
    fn stories_version_9_wrote_still_open() {
        let bytes = include_bytes!("../tests/data/graben-story-v9.gsk");
        assert_eq!(u16_at(bytes, 10), 9);
        let opened = scene_from_gsk(bytes).unwrap();
        let json =
            crate::json::scene_from_json(include_str!("../../assets/scenes/graben.json")).unwrap();
        assert!(!opened.read_only);
        assert!(!opened.scene.stories.is_empty());
        assert_eq!(opened.scene, json);
        let again = scene_to_gsk(&opened.scene).unwrap();
        assert_eq!(u16_at(&again, 10), 10);
        assert_eq!(scene_from_gsk(&again).unwrap().scene, json);
    }

    /// Files that older readers would misread carry the version that reads them right.
    #[test]
    fn read_versions_follow_what_the_file_holds() {
        let read_version = |json: &str| {
            let scene = crate::json::scene_from_json(json).unwrap();
            let bytes = scene_to_gsk(&scene).unwrap();
            assert_eq!(scene_from_gsk(&bytes).unwrap().scene, scene);
            u16::from_le_bytes([bytes[8], bytes[9]])
        };
        let with = |event: &str| {
            format!(
                r##"{{"geosketch": 1, "grid": {{"columns": [8, 8], "size": [100.0, 100.0, 50.0]}},
                  "materials": [{{"name": "sand", "color": "#e6c35c"}}], "events": [{event}]}}"##
            )
        };
        let layer = r#"{"kind": "layer", "thickness": 5.0, "material": "sand"}"#;
        let fault = r#"{"kind": "fault", "trace": [[0, 50], [100, 50]], "profile": [[-10, 40], [10, 0]], "slip": [0, 5]}"#;
        let fold = r#"{"kind": "fold", "sections": [{"from": [0, 50], "to": [100, 50], "curve": [[0, 0], [50, 4], [100, 0]]}]}"#;
        assert_eq!(read_version(&with(layer)), 1);
        // Faults and folds have drawn points, which version 8 keeps compactly.
        assert_eq!(read_version(&with(&format!("{layer}, {fault}"))), 8);
        assert_eq!(read_version(&with(&format!("{layer}, {fold}"))), 8);
    }

    #[test]
    fn newer_versions_are_named() {
        let newer = FORMAT_VERSION + 1;
        let mut bytes = scene_to_gsk(&scene()).unwrap();
        bytes[8..10].copy_from_slice(&newer.to_le_bytes());
        let crc = crc32fast::hash(&bytes[..16]);
        bytes[16..20].copy_from_slice(&crc.to_le_bytes());
        let e = scene_from_gsk(&bytes).unwrap_err().to_string();
        assert!(
            e.contains("newer geosketch") && e.contains(&format!("format version {newer}")),
            "{e}"
        );

        // A newer writer whose files this build can still read: read-only.
        let mut bytes = scene_to_gsk(&scene()).unwrap();
        bytes[10..12].copy_from_slice(&newer.to_le_bytes());
        let crc = crc32fast::hash(&bytes[..16]);
        bytes[16..20].copy_from_slice(&crc.to_le_bytes());
        assert!(scene_from_gsk(&bytes).unwrap().read_only);
    }

    #[test]
    fn optional_sections_are_skipped_and_unknown_critical_ones_refused() {
        let s = scene();
        let bytes = scene_to_gsk(&s).unwrap();
        let end = bytes.len() - 12; // the ENDS section is 12 bytes
        let with = |tag: [u8; 4]| {
            let mut out = bytes[..end].to_vec();
            push_section(&mut out, tag, b"later").unwrap();
            out.extend_from_slice(&bytes[end..]);
            out
        };
        assert_eq!(scene_from_gsk(&with(*b"thmb")).unwrap().scene, s);
        let written = scene_to_gsk_with(&s, &[(*b"hist", b"undo")]).unwrap();
        let (back, sections) = scene_from_gsk_with(&written).unwrap();
        assert_eq!(back.scene, s);
        assert_eq!(sections, vec![(*b"hist", b"undo".to_vec())]);
        assert!(scene_to_gsk_with(&s, &[(*b"HIST", b"x")]).is_err());
        let e = scene_from_gsk(&with(*b"FALT")).unwrap_err().to_string();
        assert!(e.contains("\"FALT\""), "{e}");
    }

    #[test]
    fn text_and_json_are_not_scenes() {
        let e = scene_from_gsk(b"{\"geosketch\": 1}")
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a geosketch scene"), "{e}");
        let mut bytes = scene_to_gsk(&scene()).unwrap();
        bytes.remove(4); // CR stripped by a text transfer
        let e = scene_from_gsk(&bytes).unwrap_err().to_string();
        assert!(e.contains("signature"), "{e}");
    }
}
