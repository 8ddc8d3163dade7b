//! Scene JSON, version 1: the human-readable scene file for scripting, diffs and tests.
//!
//! The shape is documented in `docs/formats.md`. Map coordinates are metres from the south-west
//! floor corner of the box; materials are referred to by name; a path point is `[x, y]` or
//! `[x, y, pressure]`. Unknown fields are errors, so a misspelt parameter is never silently
//! dropped.

use serde::{Deserialize, Serialize};

use crate::annotation::{Annotation, AnnotationKind};
use crate::compaction::{Compaction, CompactionMode};
use crate::error::Error;
use crate::event::{
    Area, AreaParams, Event, EventKind, EventUid, Fault, Fold, Horizon, HorizonRule, Layer, River,
    RiverParams, Sea, Sequence, SequenceTemplate, Terrain,
};
use crate::grid::Grid;
use crate::guide::PatternGuide;
use crate::material::{Lithology, Material, MaterialId, Rgb};
use crate::scene::Scene;
use crate::section::{Section, SectionCurve};
use crate::stroke::{Stroke, StrokePoint};

/// The scene JSON version this build reads and writes.
pub const JSON_VERSION: u64 = 1;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    geosketch: u64,
    grid: GridFile,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    compaction: Option<CompactionFile>,
    #[serde(default)]
    materials: Vec<MaterialFile>,
    /// The ground of an elevation model, as a shorthand for a terrain first among the events
    /// (indices into `events` elsewhere count it first).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    terrain: Option<TerrainFile>,
    #[serde(default)]
    events: Vec<EventFile>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    backdrops: Vec<BackdropFile>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    annotations: Vec<AnnotationFile>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    guides: Vec<GuideFile>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    stories: Vec<crate::story::json::StoryFile>,
}

/// A terrain, `{"dem": "area.asc", "material": "bedrock", "datum": 0}`: among the events (with
/// `"kind": "terrain"`) or beside them.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TerrainFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    name: Option<String>,
    dem: String,
    material: String,
    #[serde(default)]
    datum: f64,
}

/// A pattern guide: the event by its index in `events`, the section's ends, one curve (the
/// direction) or two (the top and the bottom guide).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GuideFile {
    event: usize,
    from: [f64; 2],
    to: [f64; 2],
    curves: Vec<Vec<[f64; 2]>>,
}

/// An arrow, curve or label drawn on the model: world points `[x, y, z]`, metres.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct AnnotationFile {
    kind: String,
    points: Vec<[f64; 3]>,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    text: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    color: Option<String>,
}

impl AnnotationFile {
    fn into_annotation(self, i: usize) -> Result<Annotation, Error> {
        let at = || format!("annotations[{i}]");
        let kind = AnnotationKind::from_name(&self.kind).ok_or_else(|| Error::Invalid {
            at: at(),
            problem: format!(
                "kind must be \"arrow\", \"curve\" or \"label\", got {:?}",
                self.kind
            ),
        })?;
        let color = match &self.color {
            None => crate::annotation::DEFAULT_COLOR,
            Some(c) => Rgb::parse_hex(c).ok_or_else(|| Error::Invalid {
                at: at(),
                problem: format!("color must be \"#rrggbb\", got {c:?}"),
            })?,
        };
        Ok(Annotation {
            kind,
            points: self.points,
            text: self.text,
            color,
        })
    }

    fn from_annotation(a: &Annotation) -> AnnotationFile {
        AnnotationFile {
            kind: a.kind.name().to_string(),
            points: a.points.clone(),
            text: a.text.clone(),
            color: (a.color != crate::annotation::DEFAULT_COLOR).then(|| a.color.to_string()),
        }
    }
}

/// A backdrop in scene JSON: the image by its file name beside the scene file.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BackdropFile {
    section: crate::section::Section,
    image: String,
    rect: [f64; 4],
    #[serde(default = "opaque")]
    opacity: f64,
}

fn opaque() -> f64 {
    1.0
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CompactionFile {
    strength: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mode: Option<String>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridFile {
    columns: [u32; 2],
    size: [f64; 3],
}

fn one() -> f64 {
    1.0
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MaterialFile {
    name: String,
    color: String,
    #[serde(default = "one")]
    opacity: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    lithology: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    group: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    athy: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pattern: Option<PatternFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pattern_scale: Option<f64>,
}

/// A material's pattern: an FGDC number, or `"none"`.
#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum PatternFile {
    Number(u16),
    Name(String),
}

type PointsFile = Vec<Vec<f64>>;

#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
enum EventFile {
    Layer {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        thickness: f64,
        material: String,
    },
    River {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        path: PointsFile,
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        branches: Vec<PointsFile>,
        width: f64,
        depth: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        fill: Option<String>,
    },
    Area {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        path: PointsFile,
        height: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        material: Option<String>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        fill: Option<String>,
    },
    Sequence {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        keys: Vec<PointsFile>,
        steps: u32,
        event: TemplateFile,
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        ramp: Vec<String>,
    },
    Sea {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        level: f64,
    },
    Fault {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        trace: PointsFile,
        profile: Vec<[f64; 2]>,
        slip: [f64; 2],
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        taper: bool,
    },
    Horizon {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        sections: Vec<SectionCurveFile>,
        rule: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        material: Option<String>,
    },
    Fold {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        sections: Vec<SectionCurveFile>,
    },
    Terrain(TerrainFile),
}

/// A curve drawn on a section: `{"from": [x, y], "to": [x, y], "curve": [[s, z], ...]}`.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SectionCurveFile {
    from: [f64; 2],
    to: [f64; 2],
    curve: Vec<[f64; 2]>,
}

#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
enum TemplateFile {
    River {
        width: f64,
        depth: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        fill: Option<String>,
    },
    Area {
        height: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        material: Option<String>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        fill: Option<String>,
    },
}

#[derive(Deserialize)]
struct VersionProbe {
    geosketch: Option<serde_json::Value>,
}

fn json_error(e: &serde_json::Error) -> Error {
    let text = e.to_string();
    // serde_json appends " at line L column C"; the error carries them apart.
    let message = match text.rfind(" at line ") {
        Some(k) => text[..k].to_string(),
        None => text,
    };
    Error::Json {
        line: e.line(),
        column: e.column(),
        message,
    }
}

/// Reads scene JSON and validates the scene. A scene with backdrops or a terrain needs the
/// files they name (images, elevation models): read it with [`scene_from_json_with_files`]
/// (or from its file, [`crate::file::load_scene`]).
pub fn scene_from_json(text: &str) -> Result<Scene, Error> {
    scene_from_json_with_files(text, &mut |name| {
        Err(format!(
            "the file {name:?} is read from the scene file's folder: open the scene from its file"
        ))
    })
}

/// Reads scene JSON, each file it names (a backdrop's image, a terrain's elevation model)
/// through `beside`, and validates the scene.
pub fn scene_from_json_with_files(
    text: &str,
    beside: &mut dyn FnMut(&str) -> Result<Vec<u8>, String>,
) -> Result<Scene, Error> {
    let probe: VersionProbe = serde_json::from_str(text).map_err(|e| json_error(&e))?;
    match probe.geosketch {
        None => {
            return Err(Error::NotAScene(
                "the JSON has no \"geosketch\" version field".into(),
            ));
        }
        Some(v) => match v.as_u64() {
            Some(JSON_VERSION) => {}
            Some(found) if found > JSON_VERSION => {
                return Err(Error::Newer(format!(
                    "scene version {found}; this build reads version {JSON_VERSION}"
                )));
            }
            _ => {
                return Err(Error::Invalid {
                    at: "geosketch".into(),
                    problem: format!("the version must be {JSON_VERSION}, got {v}"),
                });
            }
        },
    }
    let file: SceneFile = serde_json::from_str(text).map_err(|e| json_error(&e))?;
    let scene = file.into_scene(beside)?;
    scene.validate()?;
    Ok(scene)
}

/// Writes a scene as JSON, indented, with each point on the line of its path.
pub fn scene_to_json(scene: &Scene) -> String {
    let file = SceneFile::from_scene(scene);
    // Serialising plain data to a string cannot fail: every key is a string and every number
    // of a validated scene is finite (a NaN would be written as null).
    let compact = serde_json::to_string(&file).unwrap_or_default();
    let mut out = pretty(&compact);
    out.push('\n');
    out
}

impl SceneFile {
    fn into_scene(
        mut self,
        beside: &mut dyn FnMut(&str) -> Result<Vec<u8>, String>,
    ) -> Result<Scene, Error> {
        let annotations = self
            .annotations
            .into_iter()
            .enumerate()
            .map(|(i, a)| a.into_annotation(i))
            .collect::<Result<Vec<_>, _>>()?;
        let mut backdrops = Vec::with_capacity(self.backdrops.len());
        for (i, b) in self.backdrops.into_iter().enumerate() {
            let at = || format!("backdrops[{i}] ({:?})", b.image);
            crate::backdrop::check_name(&b.image)
                .map_err(|problem| Error::Invalid { at: at(), problem })?;
            let bytes = beside(&b.image).map_err(|problem| Error::Invalid { at: at(), problem })?;
            backdrops.push(crate::backdrop::Backdrop {
                section: b.section,
                name: b.image,
                bytes: bytes.into(),
                rect: b.rect,
                opacity: b.opacity,
            });
        }
        let materials = self
            .materials
            .into_iter()
            .enumerate()
            .map(|(i, m)| {
                let at = || format!("materials[{i}] ({:?})", m.name);
                let color = Rgb::parse_hex(&m.color).ok_or_else(|| Error::Invalid {
                    at: at(),
                    problem: format!("color must be \"#rrggbb\", got {:?}", m.color),
                })?;
                let lithology = match &m.lithology {
                    None => Lithology::Other,
                    Some(name) => Lithology::from_name(name).ok_or_else(|| Error::Invalid {
                        at: at(),
                        problem: format!(
                            "unknown lithology {name:?}; known: {}",
                            Lithology::ALL.map(Lithology::name).join(", ")
                        ),
                    })?,
                };
                let pattern = match m.pattern {
                    None => None,
                    Some(PatternFile::Number(n)) => Some(n),
                    Some(PatternFile::Name(name)) if name == "none" => Some(0),
                    Some(PatternFile::Name(name)) => {
                        return Err(Error::Invalid {
                            at: at(),
                            problem: format!(
                                "pattern must be an FGDC pattern number or \"none\", got {name:?}"
                            ),
                        });
                    }
                };
                Ok(Material {
                    name: m.name,
                    color,
                    opacity: m.opacity,
                    lithology,
                    group: m.group,
                    athy: m.athy,
                    pattern,
                    pattern_scale: m.pattern_scale.unwrap_or(1.0),
                })
            })
            .collect::<Result<Vec<_>, Error>>()?;
        let lookup = MaterialLookup(&materials);
        if let Some(t) = self.terrain {
            if self
                .events
                .iter()
                .any(|e| matches!(e, EventFile::Terrain(_)))
            {
                return Err(Error::Invalid {
                    at: "terrain".into(),
                    problem: "the events have a terrain too: give the ground once".into(),
                });
            }
            self.events.insert(0, EventFile::Terrain(t));
        }
        let mut events = Vec::with_capacity(self.events.len());
        for (i, e) in self.events.into_iter().enumerate() {
            let kind_name = e.kind_name();
            let (name, kind) = e
                .into_kind(&lookup, beside)
                .map_err(|problem| Error::Invalid {
                    at: format!("events[{i}] ({kind_name})"),
                    problem,
                })?;
            events.push(Event {
                uid: EventUid(i as u32),
                name,
                kind,
            });
        }
        let mut guides = Vec::with_capacity(self.guides.len());
        for (i, g) in self.guides.into_iter().enumerate() {
            let event = events.get(g.event).ok_or_else(|| Error::Invalid {
                at: format!("guides[{i}]"),
                problem: format!(
                    "event {} is not in the scene, which has {} events",
                    g.event,
                    events.len()
                ),
            })?;
            guides.push(PatternGuide::new(
                event.uid,
                Section {
                    from: g.from,
                    to: g.to,
                },
                g.curves,
            ));
        }
        let uids: Vec<EventUid> = events.iter().map(|e| e.uid).collect();
        let stories = self
            .stories
            .into_iter()
            .enumerate()
            .map(|(i, s)| s.into_story(i, &uids))
            .collect::<Result<Vec<_>, _>>()?;
        let compaction = match self.compaction {
            None => None,
            Some(c) => Some(Compaction {
                strength: c.strength,
                mode: match c.mode.as_deref() {
                    None => CompactionMode::Irreversible,
                    Some(name) => {
                        CompactionMode::from_name(name).ok_or_else(|| Error::Invalid {
                            at: "compaction".into(),
                            problem: format!(
                                "mode must be \"irreversible\" or \"elastic\", got {name:?}"
                            ),
                        })?
                    }
                },
            }),
        };
        Ok(Scene {
            grid: Grid {
                columns: self.grid.columns,
                size_m: self.grid.size,
            },
            materials,
            events,
            compaction,
            backdrops,
            annotations,
            guides,
            stories,
        })
    }

    fn from_scene(scene: &Scene) -> SceneFile {
        let name = |id: MaterialId| scene.material(id).name.clone();
        let events = scene
            .events
            .iter()
            .map(|e| {
                let n = e.name.clone();
                match &e.kind {
                    EventKind::Terrain(t) => EventFile::Terrain(TerrainFile {
                        name: n,
                        dem: t.dem.clone(),
                        material: name(t.material),
                        datum: t.datum_m,
                    }),
                    EventKind::Layer(l) => EventFile::Layer {
                        name: n,
                        thickness: l.thickness_m,
                        material: name(l.material),
                    },
                    EventKind::River(r) => EventFile::River {
                        name: n,
                        path: r.paths.first().map(points_file).unwrap_or_default(),
                        branches: r.paths.iter().skip(1).map(points_file).collect(),
                        width: r.params.width_m,
                        depth: r.params.depth_m,
                        fill: r.params.fill.map(name),
                    },
                    EventKind::Area(a) => EventFile::Area {
                        name: n,
                        path: points_file(&a.contour),
                        height: a.params.height_m,
                        material: a.params.material.map(name),
                        fill: a.params.fill.map(name),
                    },
                    EventKind::Sequence(s) => EventFile::Sequence {
                        name: n,
                        keys: s.keys.iter().map(points_file).collect(),
                        steps: s.steps,
                        event: match &s.template {
                            SequenceTemplate::River(p) => TemplateFile::River {
                                width: p.width_m,
                                depth: p.depth_m,
                                fill: p.fill.map(name),
                            },
                            SequenceTemplate::Area(p) => TemplateFile::Area {
                                height: p.height_m,
                                material: p.material.map(name),
                                fill: p.fill.map(name),
                            },
                        },
                        ramp: s.ramp.iter().map(Rgb::to_string).collect(),
                    },
                    EventKind::Sea(s) => EventFile::Sea {
                        name: n,
                        level: s.level_m,
                    },
                    EventKind::Fault(f) => EventFile::Fault {
                        name: n,
                        trace: points_file(&f.trace),
                        profile: f.profile.clone(),
                        slip: f.slip_m,
                        taper: f.taper,
                    },
                    EventKind::Horizon(h) => EventFile::Horizon {
                        name: n,
                        sections: sections_file(&h.sections),
                        rule: h.rule.name().to_string(),
                        material: h.material.map(name),
                    },
                    EventKind::Fold(f) => EventFile::Fold {
                        name: n,
                        sections: sections_file(&f.sections),
                    },
                }
            })
            .collect();
        SceneFile {
            geosketch: JSON_VERSION,
            terrain: None,
            grid: GridFile {
                columns: scene.grid.columns,
                size: scene.grid.size_m,
            },
            compaction: scene.compaction.map(|c| CompactionFile {
                strength: c.strength,
                mode: Some(c.mode.name().to_string()),
            }),
            materials: scene
                .materials
                .iter()
                .map(|m| MaterialFile {
                    name: m.name.clone(),
                    color: m.color.to_string(),
                    opacity: m.opacity,
                    lithology: Some(m.lithology.name().to_string()),
                    group: m.group.clone(),
                    athy: m.athy,
                    pattern: m.pattern.map(|p| match p {
                        0 => PatternFile::Name("none".into()),
                        n => PatternFile::Number(n),
                    }),
                    pattern_scale: (m.pattern_scale != 1.0).then_some(m.pattern_scale),
                })
                .collect(),
            events,
            backdrops: scene
                .backdrops
                .iter()
                .map(|b| BackdropFile {
                    section: b.section,
                    image: b.name.clone(),
                    rect: b.rect,
                    opacity: b.opacity,
                })
                .collect(),
            annotations: scene
                .annotations
                .iter()
                .map(AnnotationFile::from_annotation)
                .collect(),
            guides: scene
                .guides
                .iter()
                .filter_map(|g| {
                    Some(GuideFile {
                        event: scene.index_of(g.event)?,
                        from: g.section.from,
                        to: g.section.to,
                        curves: g.curves.clone(),
                    })
                })
                .collect(),
            stories: scene
                .stories
                .iter()
                .map(|s| crate::story::json::StoryFile::from_story(s, scene))
                .collect(),
        }
    }
}

struct MaterialLookup<'a>(&'a [Material]);

impl MaterialLookup<'_> {
    fn get(&self, what: &str, name: &str) -> Result<MaterialId, String> {
        self.0
            .iter()
            .position(|m| m.name == name)
            .map(|i| MaterialId(i as u32))
            .ok_or_else(|| {
                let known: Vec<&str> = self.0.iter().map(|m| m.name.as_str()).collect();
                if known.is_empty() {
                    format!(
                        "{what} refers to unknown material {name:?}; the scene has no materials"
                    )
                } else {
                    format!(
                        "{what} refers to unknown material {name:?}; the materials are: {}",
                        known.join(", ")
                    )
                }
            })
    }

    fn opt(&self, what: &str, name: Option<String>) -> Result<Option<MaterialId>, String> {
        name.map(|n| self.get(what, &n)).transpose()
    }
}

impl EventFile {
    fn kind_name(&self) -> &'static str {
        match self {
            EventFile::Layer { .. } => "layer",
            EventFile::River { .. } => "river",
            EventFile::Area { .. } => "area",
            EventFile::Sequence { .. } => "sequence",
            EventFile::Sea { .. } => "sea",
            EventFile::Fault { .. } => "fault",
            EventFile::Horizon { .. } => "horizon",
            EventFile::Fold { .. } => "fold",
            EventFile::Terrain(_) => "terrain",
        }
    }

    /// The event; `beside` reads a file beside the scene (a terrain's elevation model).
    fn into_kind(
        self,
        m: &MaterialLookup<'_>,
        beside: &mut dyn FnMut(&str) -> Result<Vec<u8>, String>,
    ) -> Result<(Option<String>, EventKind), String> {
        Ok(match self {
            EventFile::Layer {
                name,
                thickness,
                material,
            } => (
                name,
                EventKind::Layer(Layer {
                    thickness_m: thickness,
                    material: m.get("material", &material)?,
                }),
            ),
            EventFile::River {
                name,
                path,
                branches,
                width,
                depth,
                fill,
            } => {
                let mut paths = vec![stroke("path", &path)?];
                for (k, b) in branches.iter().enumerate() {
                    paths.push(stroke(&format!("branches[{k}]"), b)?);
                }
                (
                    name,
                    EventKind::River(River {
                        paths,
                        params: RiverParams {
                            width_m: width,
                            depth_m: depth,
                            fill: m.opt("fill", fill)?,
                        },
                    }),
                )
            }
            EventFile::Area {
                name,
                path,
                height,
                material,
                fill,
            } => (
                name,
                EventKind::Area(Area {
                    contour: stroke("path", &path)?,
                    params: AreaParams {
                        height_m: height,
                        material: m.opt("material", material)?,
                        fill: m.opt("fill", fill)?,
                    },
                }),
            ),
            EventFile::Sequence {
                name,
                keys,
                steps,
                event,
                ramp,
            } => {
                let keys = keys
                    .iter()
                    .enumerate()
                    .map(|(k, key)| stroke(&format!("keys[{k}]"), key))
                    .collect::<Result<Vec<_>, _>>()?;
                let template = match event {
                    TemplateFile::River { width, depth, fill } => {
                        SequenceTemplate::River(RiverParams {
                            width_m: width,
                            depth_m: depth,
                            fill: m.opt("event.fill", fill)?,
                        })
                    }
                    TemplateFile::Area {
                        height,
                        material,
                        fill,
                    } => SequenceTemplate::Area(AreaParams {
                        height_m: height,
                        material: m.opt("event.material", material)?,
                        fill: m.opt("event.fill", fill)?,
                    }),
                };
                let ramp = ramp
                    .iter()
                    .enumerate()
                    .map(|(k, c)| {
                        Rgb::parse_hex(c)
                            .ok_or_else(|| format!("ramp[{k}] must be \"#rrggbb\", got {c:?}"))
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                (
                    name,
                    EventKind::Sequence(Sequence {
                        keys,
                        steps,
                        template,
                        ramp,
                    }),
                )
            }
            EventFile::Sea { name, level } => (name, EventKind::Sea(Sea { level_m: level })),
            EventFile::Fault {
                name,
                trace,
                profile,
                slip,
                taper,
            } => (
                name,
                EventKind::Fault(Fault {
                    trace: stroke("trace", &trace)?,
                    profile,
                    slip_m: slip,
                    taper,
                }),
            ),
            EventFile::Horizon {
                name,
                sections,
                rule,
                material,
            } => (
                name,
                EventKind::Horizon(Horizon {
                    sections: section_curves(sections),
                    rule: HorizonRule::from_name(&rule).ok_or_else(|| {
                        format!("rule must be deposit, erode or both, got {rule:?}")
                    })?,
                    material: material.map(|x| m.get("material", &x)).transpose()?,
                }),
            ),
            EventFile::Fold { name, sections } => (
                name,
                EventKind::Fold(Fold {
                    sections: section_curves(sections),
                }),
            ),
            EventFile::Terrain(TerrainFile {
                name,
                dem,
                material,
                datum,
            }) => {
                crate::backdrop::check_name(&dem)?;
                let bytes = beside(&dem)?;
                let read = crate::interchange::dem::read_dem(&dem, &bytes)?;
                (
                    name,
                    EventKind::Terrain(Terrain {
                        dem,
                        elevations: read.elevations.into(),
                        datum_m: datum,
                        material: m.get("material", &material)?,
                    }),
                )
            }
        })
    }
}

fn sections_file(curves: &[SectionCurve]) -> Vec<SectionCurveFile> {
    curves
        .iter()
        .map(|c| SectionCurveFile {
            from: c.section.from,
            to: c.section.to,
            curve: c.curve.clone(),
        })
        .collect()
}

fn section_curves(files: Vec<SectionCurveFile>) -> Vec<SectionCurve> {
    files
        .into_iter()
        .map(|c| SectionCurve {
            section: Section {
                from: c.from,
                to: c.to,
            },
            curve: c.curve,
        })
        .collect()
}

pub(crate) fn stroke(what: &str, raw: &[Vec<f64>]) -> Result<Stroke, String> {
    raw.iter()
        .enumerate()
        .map(|(k, p)| match p.as_slice() {
            [x, y] => Ok(StrokePoint::new(*x, *y)),
            [x, y, pressure] => Ok(StrokePoint::with_pressure(*x, *y, *pressure)),
            _ => Err(format!(
                "{what}[{k}] must be [x, y] or [x, y, pressure], got {} numbers",
                p.len()
            )),
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Stroke::new)
}

pub(crate) fn points_file(s: &Stroke) -> PointsFile {
    s.points
        .iter()
        .map(|p| match p.pressure {
            Some(pr) => vec![p.x, p.y, pr],
            None => vec![p.x, p.y],
        })
        .collect()
}

/// Re-indents compact JSON: objects one member per line, arrays that hold no object on one
/// line (so a path reads `[[0.0, 500.0], [1000.0, 500.0]]`).
fn pretty(compact: &str) -> String {
    let bytes = compact.as_bytes();
    // For every '[' the index of its matching ']' and whether an object lies inside.
    let mut inline = vec![false; bytes.len()];
    let mut stack: Vec<(usize, bool)> = Vec::new();
    let mut in_string = false;
    let mut escaped = false;
    for (k, &b) in bytes.iter().enumerate() {
        if in_string {
            match (escaped, b) {
                (true, _) => escaped = false,
                (false, b'\\') => escaped = true,
                (false, b'"') => in_string = false,
                _ => {}
            }
            continue;
        }
        match b {
            b'"' => in_string = true,
            b'[' => stack.push((k, false)),
            b'{' => {
                if let Some(top) = stack.last_mut() {
                    top.1 = true;
                }
                stack.push((k, true));
            }
            b']' | b'}' => {
                if let Some((open, has_object)) = stack.pop() {
                    if b == b']' && !has_object {
                        inline[open] = true;
                    }
                    if has_object && let Some(top) = stack.last_mut() {
                        top.1 = true;
                    }
                }
            }
            _ => {}
        }
    }

    let mut out = String::with_capacity(compact.len() * 2);
    let mut depth = 0usize;
    let mut inline_depth = 0usize; // > 0 while inside an inline array
    let mut in_string = false;
    let mut escaped = false;
    let newline = |out: &mut String, depth: usize| {
        out.push('\n');
        for _ in 0..depth {
            out.push_str("  ");
        }
    };
    let mut chars = compact.char_indices().peekable();
    while let Some((k, c)) = chars.next() {
        if in_string {
            out.push(c);
            match (escaped, c) {
                (true, _) => escaped = false,
                (false, '\\') => escaped = true,
                (false, '"') => in_string = false,
                _ => {}
            }
            continue;
        }
        let next_closes = matches!(chars.peek(), Some((_, ']' | '}')));
        match c {
            '"' => {
                in_string = true;
                out.push(c);
            }
            '[' if inline_depth > 0 || inline[k] => {
                inline_depth += 1;
                out.push('[');
            }
            ']' if inline_depth > 0 => {
                inline_depth -= 1;
                out.push(']');
            }
            ',' if inline_depth > 0 => out.push_str(", "),
            '{' | '[' => {
                out.push(c);
                depth += 1;
                if !next_closes {
                    newline(&mut out, depth);
                }
            }
            '}' | ']' => {
                depth = depth.saturating_sub(1);
                if !out.ends_with(['{', '[']) {
                    newline(&mut out, depth);
                }
                out.push(c);
            }
            ',' => {
                out.push(',');
                newline(&mut out, depth);
            }
            ':' => out.push_str(": "),
            _ => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `"terrain"` beside the events is the terrain first among them; given both ways, an
    /// error.
    #[test]
    fn a_terrain_may_stand_beside_the_events() {
        let dem =
            crate::interchange::Raster::from_fn([4, 3], [0.0, 0.0], [250.0, 250.0], |i, r| {
                100.0 + 10.0 * i as f64 + r as f64
            });
        let mut beside = |name: &str| crate::interchange::dem::dem_bytes(name, &dem);
        let head = r##"{"geosketch": 1, "grid": {"columns": [8, 6], "size": [1000.0, 750.0, 300.0]},
            "materials": [{"name": "bedrock", "color": "#8e8684", "opacity": 1.0, "lithology": "crystalline"},
                          {"name": "sand", "color": "#e6c35c", "opacity": 1.0, "lithology": "sandstone"}],"##;
        let terrain = r#"{"dem": "g.asc", "material": "bedrock", "datum": 50}"#;
        let layer = r#"{"kind": "layer", "thickness": 5.0, "material": "sand"}"#;
        let beside_events = format!("{head} \"terrain\": {terrain}, \"events\": [{layer}]}}");
        let among = format!(
            "{head} \"events\": [{}, {layer}]}}",
            terrain.replacen('{', r#"{"kind": "terrain", "#, 1)
        );
        let a = scene_from_json_with_files(&beside_events, &mut beside).unwrap();
        let b = scene_from_json_with_files(&among, &mut beside).unwrap();
        assert_eq!(a, b);
        assert!(matches!(a.events[0].kind, EventKind::Terrain(_)));
        // Written back, it is among the events.
        assert!(!scene_to_json(&a).contains("\"terrain\": {"));
        let both = format!(
            "{head} \"terrain\": {terrain}, \"events\": [{}]}}",
            terrain.replacen('{', r#"{"kind": "terrain", "#, 1)
        );
        let e = scene_from_json_with_files(&both, &mut beside).unwrap_err();
        assert!(e.to_string().contains("give the ground once"), "{e}");
    }

    const EXAMPLE: &str = r##"{"geosketch": 1,
 "grid": {"columns": [64, 64], "size": [1000.0, 1000.0, 300.0]},
 "materials": [{"name": "sand", "color": "#e6c35c", "opacity": 1.0, "lithology": "sandstone"},
               {"name": "water", "color": "#3d7fd9", "opacity": 0.3, "lithology": "water"}],
 "events": [
   {"kind": "layer", "thickness": 40.0, "material": "sand"},
   {"kind": "river", "path": [[0, 500], [1000, 500]], "width": 100.0, "depth": 20.0, "fill": "water"},
   {"kind": "area", "path": [[400, 400], [600, 400], [600, 600], [400, 600]], "height": -30.0, "fill": "water"},
   {"kind": "area", "path": [[100, 100], [300, 100], [200, 300]], "height": 25.0, "material": "sand"},
   {"kind": "sequence", "keys": [[[0, 200], [1000, 250]], [[0, 300], [1000, 400]]], "steps": 5,
    "event": {"kind": "river", "width": 60.0, "depth": 10.0, "fill": "sand"}},
   {"kind": "sea", "level": 55.0}]}"##;

    #[test]
    fn reads_the_readme_example() {
        let scene = scene_from_json(EXAMPLE).unwrap();
        assert_eq!(scene.events.len(), 6);
        assert_eq!(scene.materials[1].lithology, Lithology::Water);
        assert_eq!(scene.sea_level_m(), Some(55.0));
        match &scene.events[4].kind {
            EventKind::Sequence(s) => assert_eq!(s.step_count(), 7),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn round_trips_through_text() {
        let scene = scene_from_json(EXAMPLE).unwrap();
        let text = scene_to_json(&scene);
        assert!(
            text.contains("\"path\": [[0.0, 500.0], [1000.0, 500.0]]"),
            "{text}"
        );
        assert_eq!(scene_from_json(&text).unwrap(), scene);
    }

    fn error(text: &str) -> String {
        scene_from_json(text).unwrap_err().to_string()
    }

    #[test]
    fn errors_say_where_and_what() {
        let e = error("{\"geosketch\": 1,\n \"grid\": {\"columns\": [4, 4] \"size\": [1, 1, 1]}}");
        assert!(e.starts_with("line 2, column"), "{e}");
        let e = error(&EXAMPLE.replace("\"width\": 100.0", "\"widht\": 100.0"));
        assert!(e.contains("unknown field `widht`"), "{e}");
        let e = error(&EXAMPLE.replace("\"fill\": \"water\"}", "\"fill\": \"wter\"}"));
        assert!(
            e.contains("events[1] (river)") && e.contains("\"wter\""),
            "{e}"
        );
        let e = error(&EXAMPLE.replace("[[0, 500], [1000, 500]]", "[[0, 500]]"));
        assert!(
            e.contains("events[1] (river): path needs at least two points"),
            "{e}"
        );
        let e = error(&EXAMPLE.replace("\"geosketch\": 1", "\"geosketch\": 7"));
        assert!(e.contains("newer geosketch"), "{e}");
        let e = error("{\"grid\": {}}");
        assert!(e.contains("no \"geosketch\""), "{e}");
        let e = error(&EXAMPLE.replace("40.0", "1e999"));
        assert!(e.contains("line"), "{e}");
        let e = error(&EXAMPLE.replace("[1000, 500]]", "[1000, 500, 0.5, 1]]"));
        assert!(
            e.contains("path[1] must be [x, y] or [x, y, pressure]"),
            "{e}"
        );
        let e = error(&EXAMPLE.replace("[64, 64]", "[9999, 9999]"));
        assert!(e.contains("too large"), "{e}");
    }

    #[test]
    fn pretty_printing_keeps_strings_intact() {
        let text = pretty(r#"{"a":"x,{[\"]}","b":[[1,2],[3]],"c":[{"d":[]}],"e":{}}"#);
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back["a"], "x,{[\"]}");
        assert!(text.contains("\"b\": [[1, 2], [3]]"), "{text}");
    }
}
