//! Reading and writing scene files by extension, and atomic saves.

use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::Error;
use crate::gsk::{Section, scene_from_gsk_with, scene_to_gsk, scene_to_gsk_with};
use crate::interchange::dem::{dem_bytes, same_elevations};
use crate::json::{scene_from_json_with_files, scene_to_json};
use crate::merge::{Mergeable, ReplicaId};
use crate::scene::Scene;

/// The two scene file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneFormat {
    /// Scene JSON (`.json`).
    Json,
    /// The binary container (`.gsk`).
    Gsk,
}

impl SceneFormat {
    /// The format a path's extension names.
    pub fn of_path(path: &Path) -> Result<SceneFormat, Error> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("json") => Ok(SceneFormat::Json),
            Some("gsk") => Ok(SceneFormat::Gsk),
            _ => Err(in_file(
                path,
                Error::NotAScene("scene files end in .json or .gsk".into()),
            )),
        }
    }
}

fn in_file(path: &Path, error: Error) -> Error {
    Error::InFile {
        path: path.to_path_buf(),
        error: Box::new(error),
    }
}

/// Reads a scene file (`.json` or `.gsk`). Every error names the file.
pub fn load_scene(path: &Path) -> Result<Scene, Error> {
    read_scene(path).map(|(scene, _)| scene)
}

/// A scene file and, for a `.gsk`, its other sections (the merge registers among them).
fn read_scene(path: &Path) -> Result<(Scene, Vec<Section>), Error> {
    let format = SceneFormat::of_path(path)?;
    let bytes = fs::read(path).map_err(|e| in_file(path, e.into()))?;
    let scene = match format {
        SceneFormat::Json => {
            let text = std::str::from_utf8(&bytes).map_err(|e| {
                in_file(
                    path,
                    Error::NotAScene(format!("the file is not UTF-8 text ({e})")),
                )
            })?;
            let dir = path.parent().unwrap_or(Path::new("."));
            scene_from_json_with_files(text, &mut |name| {
                fs::read(dir.join(name))
                    .map_err(|e| format!("the file {name:?} beside the scene cannot be read: {e}"))
            })
            .map(|scene| (scene, Vec::new()))
        }
        SceneFormat::Gsk => scene_from_gsk_with(&bytes).map(|(g, sections)| (g.scene, sections)),
    };
    scene.map_err(|e| in_file(path, e))
}

/// Reads a scene file as a copy that merges: a `.gsk` with its merge registers and
/// alternatives, or, for scene JSON and a `.gsk` without them, the scene as the edits of the
/// replica its content names ([`ReplicaId::of_content`]). `replica` writes the edits to come.
pub fn load_mergeable(path: &Path, replica: ReplicaId) -> Result<Mergeable, Error> {
    let (scene, sections) = read_scene(path)?;
    Mergeable::from_sections(&scene, &sections, replica).map_err(|e| in_file(path, e))
}

/// Writes a copy that merges in the format its extension names, atomically: a `.gsk` keeps
/// the merge registers and the alternatives beside the scene; scene JSON holds the open
/// alternative's scene alone.
pub fn save_mergeable(path: &Path, copy: &Mergeable) -> Result<(), Error> {
    match SceneFormat::of_path(path)? {
        SceneFormat::Json => save_scene(path, copy.scene()),
        SceneFormat::Gsk => {
            let bytes = mergeable_to_bytes(copy, SceneFormat::Gsk).map_err(|e| in_file(path, e))?;
            write_atomic(path, &bytes)
        }
    }
}

/// The bytes of a scene file in `format` for a copy that merges, as [`save_mergeable`]
/// writes them, for a file that is not written here (a browser's download). Scene JSON
/// names its photos and holds none of them (a `.gsk` holds them).
pub fn mergeable_to_bytes(copy: &Mergeable, format: SceneFormat) -> Result<Vec<u8>, Error> {
    match format {
        SceneFormat::Json => Ok(scene_to_json(copy.scene()).into_bytes()),
        SceneFormat::Gsk => {
            let sections = copy.sections();
            let extra: Vec<([u8; 4], &[u8])> =
                sections.iter().map(|(t, p)| (*t, p.as_slice())).collect();
            scene_to_gsk_with(copy.scene(), &extra)
        }
    }
}

/// A copy that merges from the bytes of a scene file named `name` (its extension gives the
/// format), for a file that came without its folder (a browser's upload): scene JSON that
/// names photos beside it is refused with a sentence, since they are not there. Every error
/// names the file.
pub fn mergeable_from_bytes(
    name: &Path,
    bytes: &[u8],
    replica: ReplicaId,
) -> Result<Mergeable, Error> {
    let (scene, sections) = match SceneFormat::of_path(name)? {
        SceneFormat::Json => {
            let text = std::str::from_utf8(bytes).map_err(|e| {
                in_file(
                    name,
                    Error::NotAScene(format!("the file is not UTF-8 text ({e})")),
                )
            })?;
            let scene = scene_from_json_with_files(text, &mut |file| {
                Err(format!(
                    "the file {file:?} beside the scene did not come with it; open the scene's .gsk, which holds its photos and terrain"
                ))
            })
            .map_err(|e| in_file(name, e))?;
            (scene, Vec::new())
        }
        SceneFormat::Gsk => scene_from_gsk_with(bytes)
            .map(|(g, sections)| (g.scene, sections))
            .map_err(|e| in_file(name, e))?,
    };
    Mergeable::from_sections(&scene, &sections, replica).map_err(|e| in_file(name, e))
}

/// Writes a scene file in the format its extension names, atomically: the old file stays
/// intact until the new one is complete on disk.
///
/// Scene JSON refers to its backdrops' images and its terrain's elevation model by name: each
/// is written beside the file unless the same one is there already; a different file of that
/// name is an error (nothing is overwritten). An elevation model is written as the terrain
/// holds it (gaps filled, averaged down if it was large), in the format its name's extension
/// gives.
pub fn save_scene(path: &Path, scene: &Scene) -> Result<(), Error> {
    let bytes = match SceneFormat::of_path(path)? {
        SceneFormat::Json => {
            let dir = path.parent().unwrap_or(Path::new("."));
            let taken = |file: &Path, at: String| {
                in_file(
                    file,
                    Error::Invalid {
                        at,
                        problem: "another file of that name is there already; save the scene elsewhere or as .gsk".into(),
                    },
                )
            };
            for b in &scene.backdrops {
                let image = dir.join(&b.name);
                match fs::read(&image) {
                    Ok(there) if there[..] == b.bytes[..] => {}
                    Ok(_) => return Err(taken(&image, format!("backdrop {:?}", b.name))),
                    Err(_) => write_atomic(&image, &b.bytes)?,
                }
            }
            for t in scene.events.iter().filter_map(|e| match &e.kind {
                crate::event::EventKind::Terrain(t) => Some(t),
                _ => None,
            }) {
                let file = dir.join(&t.dem);
                match fs::read(&file) {
                    Ok(there) => match crate::interchange::dem::read_dem(&t.dem, &there) {
                        Ok(d) if same_elevations(&d.elevations, &t.elevations) => {}
                        _ => return Err(taken(&file, format!("terrain {:?}", t.dem))),
                    },
                    Err(_) => {
                        let bytes = dem_bytes(&t.dem, &t.elevations).map_err(|problem| {
                            in_file(
                                &file,
                                Error::Invalid {
                                    at: format!("terrain {:?}", t.dem),
                                    problem,
                                },
                            )
                        })?;
                        write_atomic(&file, &bytes)?;
                    }
                }
            }
            scene_to_json(scene).into_bytes()
        }
        SceneFormat::Gsk => scene_to_gsk(scene).map_err(|e| in_file(path, e))?,
    };
    write_atomic(path, &bytes)
}

/// Writes `bytes` to `path` atomically: into a temporary file in the same folder, flushed to
/// disk, then renamed over the target (and the folder flushed where the system allows). On
/// any failure, a full disk included, the target is untouched and the temporary file removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    write_atomic_with(path, |file| file.write_all(bytes))
}

fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut fs::File) -> std::io::Result<()>,
) -> Result<(), Error> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .ok_or_else(|| in_file(path, Error::NotAScene("the path names no file".into())))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let temp = dir.join(format!(
        ".{}.tmp-{}-{}",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        {
            // Closed before the rename (Windows renames no open file).
            let mut file = fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&temp)?;
            write(&mut file)?;
            file.sync_all()?;
        }
        fs::rename(&temp, path)?;
        sync_dir(&dir)
    })();
    if result.is_err() {
        // Best effort: the temporary file may not exist if creating it failed.
        let _ = fs::remove_file(&temp);
    }
    result.map_err(|e| in_file(path, e.into()))
}

#[cfg(unix)]
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    fs::File::open(dir)?.sync_all()
}

#[cfg(not(unix))]
fn sync_dir(_dir: &Path) -> std::io::Result<()> {
    // Windows cannot open a folder as a file; NTFS orders the rename after the data.
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("geosketch-file-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Scene JSON keeps its photos beside it: saved there, read back from there; a missing
    /// photo is a clear error, and another file of the same name is never overwritten.
    #[test]
    fn backdrops_are_files_beside_scene_json() {
        let dir = temp_dir("backdrops");
        let mut scene = Scene::blank();
        scene.backdrops.push(crate::backdrop::tests::backdrop());
        let path = dir.join("outcrop.json");
        save_scene(&path, &scene).unwrap();
        assert_eq!(
            fs::read(dir.join("outcrop.png")).unwrap(),
            crate::backdrop::tests::PNG_1X1
        );
        let text = fs::read_to_string(&path).unwrap();
        assert!(text.contains(r#""image": "outcrop.png""#), "{text}");
        assert_eq!(load_scene(&path).unwrap(), scene);
        // Saving again finds the same image there.
        save_scene(&path, &scene).unwrap();
        fs::remove_file(dir.join("outcrop.png")).unwrap();
        let e = load_scene(&path).unwrap_err().to_string();
        assert!(
            e.contains("outcrop.png") && e.contains("cannot be read"),
            "{e}"
        );
        fs::write(dir.join("outcrop.png"), b"\x89PNG something else").unwrap();
        let e = save_scene(&path, &scene).unwrap_err().to_string();
        assert!(e.contains("there already"), "{e}");
        assert_eq!(
            fs::read(dir.join("outcrop.png")).unwrap(),
            b"\x89PNG something else"
        );
        // Text alone cannot give the image.
        let e = crate::json::scene_from_json(&text).unwrap_err().to_string();
        assert!(e.contains("open the scene from its file"), "{e}");
        fs::remove_dir_all(&dir).unwrap();
    }

    /// A scene that came as bytes alone (a browser's upload) has no folder: its .gsk holds its
    /// photos and opens; its JSON names them and is refused with a sentence saying so.
    #[test]
    fn uploaded_json_cannot_bring_its_photos() {
        let mut scene = Scene::blank();
        scene.backdrops.push(crate::backdrop::tests::backdrop());
        let copy = Mergeable::from_scene(&scene, ReplicaId::of_content(&scene), ReplicaId(3));
        let gsk = mergeable_to_bytes(&copy, SceneFormat::Gsk).unwrap();
        let back = mergeable_from_bytes(Path::new("outcrop.gsk"), &gsk, ReplicaId(4)).unwrap();
        assert_eq!(back.scene().backdrops, scene.backdrops);
        let json = mergeable_to_bytes(&copy, SceneFormat::Json).unwrap();
        let e = mergeable_from_bytes(Path::new("outcrop.json"), &json, ReplicaId(4))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("outcrop.json") && e.contains("outcrop.png") && e.contains(".gsk"),
            "{e}"
        );
        let e = mergeable_from_bytes(Path::new("x.json"), b"\xff\xfe", ReplicaId(4))
            .unwrap_err()
            .to_string();
        assert!(e.contains("UTF-8"), "{e}");
    }

    #[test]
    fn a_failed_write_leaves_the_target_alone() {
        let dir = temp_dir("fail");
        let target = dir.join("scene.json");
        fs::write(&target, b"old").unwrap();
        let err = write_atomic_with(&target, |f| {
            f.write_all(b"half")?;
            Err(std::io::Error::new(
                std::io::ErrorKind::StorageFull,
                "no space left on device",
            ))
        })
        .unwrap_err();
        assert!(err.to_string().contains("no space left"), "{err}");
        assert!(err.to_string().contains("scene.json"), "{err}");
        assert_eq!(fs::read(&target).unwrap(), b"old");
        let leftovers: Vec<_> = fs::read_dir(&dir).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "the temporary file was not removed");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn writes_replace_the_target() {
        let dir = temp_dir("ok");
        let target = dir.join("scene.gsk");
        write_atomic(&target, b"one").unwrap();
        write_atomic(&target, b"two").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"two");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_missing_folder_is_a_clear_error() {
        let e = write_atomic(Path::new("/nonexistent-geosketch-dir/x.json"), b"x").unwrap_err();
        assert!(e.to_string().contains("x.json"), "{e}");
    }

    #[test]
    fn unknown_extensions_are_refused() {
        let e = load_scene(Path::new("scene.txt")).unwrap_err().to_string();
        assert!(e.contains(".json or .gsk"), "{e}");
    }
}
