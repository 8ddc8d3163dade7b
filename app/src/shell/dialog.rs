//! The shell's dialogs: crash recovery, files (a folder listing and a name, for touch screens
//! where a system dialog is not at hand), and unsaved changes.

use std::path::{Path, PathBuf};

use crate::session::Left;

/// A dialog on top of everything.
#[derive(Debug)]
pub enum Dialog {
    /// Sessions that a crash left: recover the newest, or discard them.
    Recover(Vec<Left>),
    /// Choosing a file.
    File(FileDialog),
    /// Closing (or starting anew) with changes not saved to a file.
    Unsaved(AfterUnsaved),
    /// Opening a file that is another copy of the open scene: merge it in, or open it.
    OpenCopy(std::path::PathBuf, Box<crate::document::Document>),
}

/// What to do once unsaved changes are dealt with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AfterUnsaved {
    /// Quit the app.
    Quit,
    /// Start a new sketch.
    New,
}

/// What a file dialog is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilePurpose {
    /// Open a scene.
    Open,
    /// Save the scene as.
    SaveAs,
    /// Export a PNG of the view.
    Export,
    /// Export a film of the scene's history, seen as the view shows it.
    Film,
    /// Export the open section, or a side face of the block, as an SVG figure.
    ExportSvg,
    /// Import a photo of the outcrop behind the open section.
    Photo,
    /// Merge another copy of the scene into the open one.
    Merge,
    /// Import a digital elevation model as the ground.
    Terrain,
    /// Export the model as meshes or cells, for other 3D tools.
    ExportModel,
}

/// The in-app file dialog: a folder listing and a name.
#[derive(Clone, Debug)]
pub struct FileDialog {
    /// What for.
    pub purpose: FilePurpose,
    /// The folder shown.
    pub dir: PathBuf,
    /// The file name typed or picked.
    pub name: String,
    /// The folder's entries: sub-folders (true) and scene or image files.
    pub entries: Vec<(String, bool)>,
    /// Export size, pixels.
    pub size: [u32; 2],
    /// A PNG export or a film has the legend beside the block.
    pub legend: bool,
    /// A film's frames a second.
    pub fps: u32,
    /// A film's seconds for each event.
    pub per_event_s: f64,
    /// The story a film tells, by its place in the scene's stories; `None`: the history.
    pub film_story: Option<usize>,
    /// The side face an SVG export draws when no section is open.
    pub face: geosketch_core::geometry::Face,
    /// A model export shows what the view shows (cuts, exploded gap, hidden layers), not
    /// the whole model.
    pub as_shown: bool,
    /// What went wrong last, if anything.
    pub error: Option<String>,
    /// After a save: quit or start anew.
    pub then: Option<AfterUnsaved>,
}

impl FileDialog {
    /// A dialog in `dir`.
    pub fn new(purpose: FilePurpose, dir: PathBuf, name: String) -> Self {
        let mut d = Self {
            purpose,
            dir,
            name,
            entries: Vec::new(),
            size: [1920, 1080],
            legend: true,
            fps: 12,
            per_event_s: 1.0,
            film_story: None,
            face: geosketch_core::geometry::Face::South,
            as_shown: true,
            error: None,
            then: None,
        };
        d.refresh();
        d
    }

    /// Lists the folder again.
    pub fn refresh(&mut self) {
        let wanted: &[&str] = match self.purpose {
            FilePurpose::Export => &["png"],
            FilePurpose::Film => &["gif", "png", "apng"],
            FilePurpose::ExportSvg => &["svg"],
            FilePurpose::Photo => &["jpg", "jpeg", "png"],
            FilePurpose::Terrain => &["asc", "tif", "tiff"],
            FilePurpose::ExportModel => &["glb", "obj", "ts", "vtu"],
            _ => &["gsk", "json"],
        };
        let mut entries = Vec::new();
        if let Ok(list) = std::fs::read_dir(&self.dir) {
            for e in list.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.starts_with('.') {
                    continue;
                }
                let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
                let ext = Path::new(&name)
                    .extension()
                    .and_then(|x| x.to_str())
                    .map(str::to_ascii_lowercase);
                if is_dir || ext.is_some_and(|x| wanted.contains(&x.as_str())) {
                    entries.push((name, is_dir));
                }
            }
        }
        entries.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
        self.entries = entries;
    }

    /// Enters a sub-folder (or the parent for `..`).
    pub fn enter(&mut self, name: &str) {
        if name == ".." {
            if let Some(parent) = self.dir.parent() {
                self.dir = parent.to_path_buf();
            }
        } else {
            self.dir = self.dir.join(name);
        }
        self.refresh();
    }

    /// The chosen path.
    pub fn path(&self) -> PathBuf {
        let typed = PathBuf::from(self.name.trim());
        if typed.is_absolute() {
            typed
        } else {
            self.dir.join(typed)
        }
    }
}
