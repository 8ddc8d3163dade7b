//! The scene: grid, materials and the ordered list of events, with validation and the table
//! of layers the events make.

use serde::{Deserialize, Serialize};

use crate::annotation::Annotation;
use crate::backdrop::Backdrop;
use crate::column::LayerId;
use crate::compaction::Compaction;
use crate::error::Error;
use crate::event::{AreaParams, Event, EventKind, EventUid, Fault, RiverParams, SequenceTemplate};
use crate::grid::{Grid, MAX_COLUMNS};
use crate::guide::PatternGuide;
use crate::material::{Material, MaterialId, Rgb};
use crate::story::Story;
use crate::stroke::Stroke;

/// The most steps a single sequence may make.
pub const MAX_SEQUENCE_STEPS: usize = 4096;

/// A scene: everything a `.gsk` or scene JSON file holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// The box and its columns.
    pub grid: Grid,
    /// The materials layers are made of.
    pub materials: Vec<Material>,
    /// The events, oldest first.
    pub events: Vec<Event>,
    /// Compaction of the sediments by burial (`None`: off).
    pub compaction: Option<Compaction>,
    /// Photos behind sections, to trace over. Files hold them (scene JSON by name, `.gsk`
    /// embedded); serde leaves them out, so that an undo history does not copy a photo per
    /// step.
    #[serde(skip)]
    pub backdrops: Vec<Backdrop>,
    /// Arrows, curves and labels drawn on the model, oldest first.
    pub annotations: Vec<Annotation>,
    /// Guides of events' rock patterns, at most one per event ([`crate::guide`]). A guide
    /// whose event the scene does not have (as in a scene cut short in time) is ignored.
    pub guides: Vec<PatternGuide>,
    /// Stories told with key-frames ([`crate::story::Story`]), each named.
    pub stories: Vec<Story>,
}

/// The most annotations a scene holds.
pub const MAX_ANNOTATIONS: usize = 1000;

/// What a layer is to the event that made it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LayerRole {
    /// Material the event deposited (a constant layer, a delta, a mountain).
    Deposit,
    /// Material that fills what the event eroded (a river's or a lake's fill).
    Fill,
}

impl LayerRole {
    /// `deposit` or `fill`, as `inspect` and the exports write it.
    pub fn name(self) -> &'static str {
        match self {
            LayerRole::Deposit => "deposit",
            LayerRole::Fill => "fill",
        }
    }
}

/// One layer the scene makes: an event's deposit or fill, per step of a sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerInfo {
    /// The identity the evaluated columns use.
    pub id: LayerId,
    /// Index of the event in [`Scene::events`].
    pub event: usize,
    /// The step of a sequence (0 for other events).
    pub step: u32,
    /// Deposit or fill.
    pub role: LayerRole,
    /// The material.
    pub material: MaterialId,
    /// Display colour: the material's, or the sequence's ramp colour for this step.
    pub color: Rgb,
}

impl Scene {
    /// An empty scene on `grid`.
    pub fn new(grid: Grid, materials: Vec<Material>) -> Self {
        Self {
            grid,
            materials,
            events: Vec::new(),
            compaction: None,
            backdrops: Vec::new(),
            annotations: Vec::new(),
            guides: Vec::new(),
            stories: Vec::new(),
        }
    }

    /// The scene a new sketch starts from: an empty box of 1 x 1 x 0.3 km on 512 x 512
    /// columns with the [`palette`](crate::material::palette)'s sediments and water.
    pub fn blank() -> Scene {
        Scene::new(
            Grid {
                columns: [512, 512],
                size_m: [1000.0, 1000.0, 300.0],
            },
            crate::material::palette(),
        )
    }

    /// A uid no event of the scene has.
    pub fn fresh_uid(&self) -> EventUid {
        // Nor a guide left by an event cut away: a new event does not take up its guide.
        let taken = self
            .events
            .iter()
            .map(|e| e.uid)
            .chain(self.guides.iter().map(|g| g.event));
        EventUid(taken.map(|uid| uid.0 + 1).max().unwrap_or(0))
    }

    /// Removes the event at `index` and its pattern guide.
    pub fn remove_event(&mut self, index: usize) -> Event {
        let event = self.events.remove(index);
        self.guides.retain(|g| g.event != event.uid);
        event
    }

    /// Appends an event as the youngest and returns its uid.
    pub fn push(&mut self, name: Option<String>, kind: EventKind) -> EventUid {
        let index = self.events.len();
        self.insert(index, name, kind)
    }

    /// Inserts an event at `index` in time order (0 is the oldest) and returns its uid.
    pub fn insert(&mut self, index: usize, name: Option<String>, kind: EventKind) -> EventUid {
        let uid = self.fresh_uid();
        self.events
            .insert(index.min(self.events.len()), Event { uid, name, kind });
        uid
    }

    /// The pattern guide of the event with `uid`, if it has one.
    pub fn guide_of(&self, uid: EventUid) -> Option<&PatternGuide> {
        self.guides.iter().find(|g| g.event == uid)
    }

    /// The index of the event with `uid`.
    pub fn index_of(&self, uid: EventUid) -> Option<usize> {
        self.events.iter().position(|e| e.uid == uid)
    }

    /// The material with `name`.
    pub fn material_named(&self, name: &str) -> Option<MaterialId> {
        self.materials
            .iter()
            .position(|m| m.name == name)
            .map(|i| MaterialId(i as u32))
    }

    /// The material of `id`. Panics only if the scene failed validation.
    pub fn material(&self, id: MaterialId) -> &Material {
        &self.materials[id.0 as usize]
    }

    /// The scene with only its first `t` events: the model's history at event `t`.
    pub fn truncated(&self, t: usize) -> Scene {
        Scene {
            grid: self.grid,
            materials: self.materials.clone(),
            events: self.events[..t.min(self.events.len())].to_vec(),
            compaction: self.compaction,
            backdrops: self.backdrops.clone(),
            annotations: self.annotations.clone(),
            guides: self.guides.clone(),
            stories: self.stories.clone(),
        }
    }

    /// The sea level after all events, if any sea event happened.
    pub fn sea_level_m(&self) -> Option<f64> {
        self.events.iter().rev().find_map(|e| match &e.kind {
            EventKind::Sea(s) => Some(s.level_m),
            _ => None,
        })
    }

    /// Every layer the scene makes, in time order.
    pub fn layers(&self) -> Vec<LayerInfo> {
        let mut out = Vec::new();
        for (index, event) in self.events.iter().enumerate() {
            let mut add = |step: u32, role, material: MaterialId, color: Option<Rgb>| {
                out.push(LayerInfo {
                    id: LayerId {
                        event: event.uid,
                        step: step as u16,
                    },
                    event: index,
                    step,
                    role,
                    material,
                    color: color.unwrap_or(self.material(material).color),
                });
            };
            let Some((role, m)) = event.kind.layer() else {
                continue;
            };
            match &event.kind {
                EventKind::Sequence(s) => {
                    let n = s.step_count();
                    for step in 0..n {
                        add(step as u32, role, m, ramp_color(&s.ramp, step, n));
                    }
                }
                _ => add(0, role, m, None),
            }
        }
        out
    }

    /// True when `other` evaluates to the same columns: the same grid, events and compaction,
    /// and materials that are water and compact alike. The rest (colours, names, photos,
    /// annotations, guides, stories) is only drawn.
    pub fn evaluates_like(&self, other: &Scene) -> bool {
        self.grid == other.grid
            && self.compaction == other.compaction
            && self.materials.len() == other.materials.len()
            && self
                .materials
                .iter()
                .zip(&other.materials)
                .all(|(a, b)| a.is_water() == b.is_water() && a.compaction() == b.compaction())
            && self.events == other.events
    }

    /// Checks everything a scene must satisfy before it is evaluated; the error names the
    /// part of the scene and what is wrong with it.
    pub fn validate(&self) -> Result<(), Error> {
        validate_grid(&self.grid)?;
        for (i, m) in self.materials.iter().enumerate() {
            let at = || format!("materials[{i}] ({:?})", m.name);
            if m.name.trim().is_empty() {
                return Err(invalid(format!("materials[{i}]"), "the name is empty"));
            }
            if self.materials[..i].iter().any(|o| o.name == m.name) {
                return Err(invalid(at(), "another material has the same name"));
            }
            m.check_pattern()
                .map_err(|problem| invalid(at(), problem))?;
            if !(m.opacity.is_finite() && (0.0..=1.0).contains(&m.opacity)) {
                return Err(invalid(
                    at(),
                    format!("opacity must be between 0 and 1, got {}", m.opacity),
                ));
            }
        }
        for (i, m) in self.materials.iter().enumerate() {
            if let Some([phi0, c]) = m.athy
                && !(phi0.is_finite()
                    && (0.0..0.95).contains(&phi0)
                    && c.is_finite()
                    && (0.0..=10.0).contains(&c))
            {
                return Err(invalid(
                    format!("materials[{i}] ({:?})", m.name),
                    format!("athy must be [phi0 in 0..0.95, c in 0..10 per km], got [{phi0}, {c}]"),
                ));
            }
        }
        if let Some(c) = &self.compaction
            && !(c.strength.is_finite() && (0.0..=10.0).contains(&c.strength))
        {
            return Err(invalid(
                "compaction",
                format!("strength must be between 0 and 10, got {}", c.strength),
            ));
        }
        for (i, b) in self.backdrops.iter().enumerate() {
            b.check()
                .map_err(|problem| invalid(format!("backdrops[{i}] ({:?})", b.name), problem))?;
        }
        if self.annotations.len() > MAX_ANNOTATIONS {
            return Err(invalid(
                "annotations",
                format!(
                    "{} annotations; a scene holds at most {MAX_ANNOTATIONS}",
                    self.annotations.len()
                ),
            ));
        }
        for (i, a) in self.annotations.iter().enumerate() {
            a.check(&self.grid).map_err(|problem| {
                invalid(format!("annotations[{i}] ({})", a.kind.name()), problem)
            })?;
        }
        for (i, g) in self.guides.iter().enumerate() {
            let at = || format!("guides[{i}] (event {})", g.event.0);
            g.check().map_err(|problem| invalid(at(), problem))?;
            if self.guides[..i].iter().any(|o| o.event == g.event) {
                return Err(invalid(at(), "the event has another pattern guide"));
            }
        }
        crate::story::check_stories(&self.stories).map_err(|(at, problem)| invalid(at, problem))?;
        for (i, e) in self.events.iter().enumerate() {
            if self.events[..i].iter().any(|o| o.uid == e.uid) {
                return Err(invalid(
                    format!("events[{i}]"),
                    "two events share an identity",
                ));
            }
            self.validate_event(e)
                .map_err(|problem| invalid(format!("events[{i}] ({})", e.kind.name()), problem))?;
        }
        Ok(())
    }

    pub(crate) fn validate_event(&self, e: &Event) -> Result<(), String> {
        match &e.kind {
            EventKind::Layer(l) => {
                positive("thickness", l.thickness_m)?;
                self.check_material("material", l.material)
            }
            EventKind::River(r) => {
                if r.paths.is_empty() {
                    return Err("a river needs a path".into());
                }
                for (k, path) in r.paths.iter().enumerate() {
                    let what = if k == 0 {
                        "path".to_string()
                    } else {
                        format!("branches[{}]", k - 1)
                    };
                    check_open_curve(&what, path)?;
                }
                self.check_river(&r.params)
            }
            EventKind::Area(a) => {
                check_closed_curve("path", &a.contour)?;
                self.check_area(&a.params)
            }
            EventKind::Sequence(s) => {
                if s.keys.len() < 2 {
                    return Err(format!(
                        "a sequence needs at least two keys, got {}",
                        s.keys.len()
                    ));
                }
                if s.step_count() > MAX_SEQUENCE_STEPS {
                    return Err(format!(
                        "{} keys with {} steps make {} curves, more than the {MAX_SEQUENCE_STEPS} a sequence may have",
                        s.keys.len(),
                        s.steps,
                        s.step_count()
                    ));
                }
                for (k, key) in s.keys.iter().enumerate() {
                    let what = format!("keys[{k}]");
                    match &s.template {
                        SequenceTemplate::River(_) => check_open_curve(&what, key)?,
                        SequenceTemplate::Area(_) => check_closed_curve(&what, key)?,
                    }
                }
                match &s.template {
                    SequenceTemplate::River(p) => self.check_river(p),
                    SequenceTemplate::Area(p) => self.check_area(p),
                }
            }
            EventKind::Sea(s) => finite("level", s.level_m),
            EventKind::Fault(f) => self.check_fault(f),
            EventKind::Horizon(h) => self.check_horizon(h),
            EventKind::Fold(f) => crate::section::SectionSurface::new(&f.sections).map(|_| ()),
            EventKind::Terrain(t) => {
                t.check()?;
                self.check_material("material", t.material)
            }
        }
    }

    fn check_fault(&self, f: &Fault) -> Result<(), String> {
        check_open_curve("trace", &f.trace)?;
        if f.profile.len() < 2 {
            return Err(format!(
                "a fault profile needs at least two points, got {}",
                f.profile.len()
            ));
        }
        for (k, p) in f.profile.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(format!("profile[{k}] must be finite, got {p:?}"));
            }
            if k > 0 && p[0] <= f.profile[k - 1][0] {
                return Err(format!(
                    "profile distances must increase (the fault is a height field): profile[{k}] is at {} after {}",
                    p[0],
                    f.profile[k - 1][0]
                ));
            }
        }
        let [lx, ly, _] = self.grid.size_m;
        for (k, v) in f.slip_m.iter().enumerate() {
            finite(if k == 0 { "slip x" } else { "slip y" }, *v)?;
        }
        if f.slip_m[0].hypot(f.slip_m[1]) > lx.max(ly) {
            return Err(format!(
                "slip {:?} is longer than the box is wide",
                f.slip_m
            ));
        }
        Ok(())
    }

    fn check_material(&self, what: &str, id: MaterialId) -> Result<(), String> {
        if (id.0 as usize) < self.materials.len() {
            Ok(())
        } else {
            Err(format!(
                "{what} refers to material #{} which does not exist",
                id.0
            ))
        }
    }

    fn check_river(&self, p: &RiverParams) -> Result<(), String> {
        positive("width", p.width_m)?;
        finite("depth", p.depth_m)?;
        if p.depth_m < 0.0 {
            return Err(format!("depth must not be negative, got {}", p.depth_m));
        }
        if let Some(fill) = p.fill {
            self.check_material("fill", fill)?;
        }
        Ok(())
    }

    fn check_horizon(&self, h: &crate::event::Horizon) -> Result<(), String> {
        crate::section::SectionSurface::new(&h.sections)?;
        match (h.rule, h.material) {
            (crate::event::HorizonRule::Erode, Some(_)) => Err(
                "an erosion surface (rule erode) removes and deposits nothing: it takes no material"
                    .into(),
            ),
            (crate::event::HorizonRule::Erode, None) => Ok(()),
            (_, Some(m)) => self.check_material("material", m),
            (rule, None) => Err(format!(
                "a horizon with rule {} deposits: it needs a material",
                rule.name()
            )),
        }
    }

    fn check_area(&self, p: &AreaParams) -> Result<(), String> {
        finite("height", p.height_m)?;
        if p.height_m == 0.0 {
            return Err(
                "height is 0: a positive height deposits, a negative one erodes".to_string(),
            );
        }
        if p.height_m > 0.0 {
            match p.material {
                Some(m) => self.check_material("material", m)?,
                None => {
                    return Err("a depositing area (positive height) needs a material".to_string());
                }
            }
            if p.fill.is_some() {
                return Err(
                    "fill is for eroding areas (negative height); a deposit takes a material"
                        .to_string(),
                );
            }
        } else {
            if p.material.is_some() {
                return Err(
                    "material is for depositing areas (positive height); an eroding area takes a fill"
                        .to_string(),
                );
            }
            if let Some(fill) = p.fill {
                self.check_material("fill", fill)?;
            }
        }
        Ok(())
    }
}

/// The ramp colour of `step` out of `n`, the stops spread evenly from the first to the last step.
fn ramp_color(ramp: &[Rgb], step: usize, n: usize) -> Option<Rgb> {
    match ramp {
        [] => None,
        [only] => Some(*only),
        _ => {
            let t = if n > 1 {
                step as f64 / (n - 1) as f64
            } else {
                0.0
            };
            let pos = t * (ramp.len() - 1) as f64;
            let k = (pos.floor() as usize).min(ramp.len() - 2);
            Some(ramp[k].lerp(ramp[k + 1], pos - k as f64))
        }
    }
}

fn invalid(at: impl Into<String>, problem: impl Into<String>) -> Error {
    Error::Invalid {
        at: at.into(),
        problem: problem.into(),
    }
}

fn finite(what: &str, v: f64) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{what} must be a finite number, got {v}"))
    }
}

fn positive(what: &str, v: f64) -> Result<(), String> {
    finite(what, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(format!("{what} must be positive, got {v}"))
    }
}

fn check_points(what: &str, s: &Stroke) -> Result<(), String> {
    for (k, p) in s.points.iter().enumerate() {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return Err(format!("{what}[{k}] is not a finite point"));
        }
        if let Some(pr) = p.pressure
            && !(pr.is_finite() && (0.0..=1.0).contains(&pr))
        {
            return Err(format!(
                "{what}[{k}] has pressure {pr}; pressure is between 0 and 1"
            ));
        }
    }
    Ok(())
}

fn check_open_curve(what: &str, s: &Stroke) -> Result<(), String> {
    if s.len() < 2 {
        return Err(format!("{what} needs at least two points, got {}", s.len()));
    }
    check_points(what, s)?;
    if s.length_m(false) <= 0.0 {
        return Err(format!("{what} has zero length (all its points coincide)"));
    }
    Ok(())
}

fn check_closed_curve(what: &str, s: &Stroke) -> Result<(), String> {
    if s.len() < 3 {
        return Err(format!(
            "{what} needs at least three points to enclose an area, got {}",
            s.len()
        ));
    }
    check_points(what, s)?;
    let p0 = s.points[0].pos();
    let Some(p1) = s.points.iter().map(|p| p.pos()).find(|&p| p != p0) else {
        return Err(format!("{what} encloses no area (all its points coincide)"));
    };
    let spans_area = s
        .points
        .iter()
        .any(|p| (p1[0] - p0[0]) * (p.y - p0[1]) - (p1[1] - p0[1]) * (p.x - p0[0]) != 0.0);
    if !spans_area {
        return Err(format!(
            "{what} encloses no area (its points lie on one line)"
        ));
    }
    Ok(())
}

fn validate_grid(g: &Grid) -> Result<(), Error> {
    let [nx, ny] = g.columns;
    if nx == 0 || ny == 0 {
        return Err(invalid(
            "grid.columns",
            format!("{nx} x {ny} has no columns"),
        ));
    }
    if nx > MAX_COLUMNS || ny > MAX_COLUMNS {
        return Err(invalid(
            "grid.columns",
            format!(
                "{nx} x {ny} is too large for memory: at most {MAX_COLUMNS} x {MAX_COLUMNS} columns"
            ),
        ));
    }
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let v = g.size_m[k];
        if !(v.is_finite() && v > 0.0) {
            return Err(invalid(
                "grid.size",
                format!("the {axis} size must be a positive number of metres, got {v}"),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::event::{Area, Layer, River, Sequence};
    use crate::material::Lithology;

    pub(crate) fn sand() -> Material {
        Material {
            athy: None,
            name: "sand".into(),
            color: Rgb([230, 195, 92]),
            opacity: 1.0,
            lithology: Lithology::Sandstone,
            group: None,
            pattern: None,
            pattern_scale: 1.0,
        }
    }

    fn scene() -> Scene {
        Scene::new(
            Grid {
                columns: [64, 64],
                size_m: [640.0, 640.0, 100.0],
            },
            vec![sand()],
        )
    }

    fn problem(s: &Scene) -> String {
        s.validate().unwrap_err().to_string()
    }

    #[test]
    fn what_is_only_drawn_evaluates_alike() {
        let mut a = scene();
        a.push(
            None,
            EventKind::Layer(Layer {
                thickness_m: 10.0,
                material: MaterialId(0),
            }),
        );
        let alike = |f: &dyn Fn(&mut Scene)| {
            let mut b = a.clone();
            f(&mut b);
            a.evaluates_like(&b)
        };
        assert!(alike(&|_| {}));
        assert!(alike(&|s| s.materials[0].color = Rgb([10, 20, 30])));
        assert!(alike(&|s| s.materials[0].pattern = Some(3)));
        assert!(alike(&|s| s.stories.push(Story::default())));
        // What changes the columns.
        assert!(!alike(&|s| s.materials[0].lithology = Lithology::Shale));
        assert!(!alike(&|s| s.materials[0].athy = Some([0.3, 0.2])));
        assert!(!alike(&|s| {
            if let EventKind::Layer(l) = &mut s.events[0].kind {
                l.thickness_m = 11.0;
            }
        }));
        assert!(!alike(&|s| {
            s.compaction = Some(Compaction {
                strength: 1.0,
                mode: crate::compaction::CompactionMode::Irreversible,
            })
        }));
        assert!(!alike(&|s| s.grid = s.grid.coarser(2)));
    }

    #[test]
    fn uids_are_fresh_and_stable() {
        let mut s = scene();
        let layer = || {
            EventKind::Layer(Layer {
                thickness_m: 1.0,
                material: MaterialId(0),
            })
        };
        let a = s.push(None, layer());
        let b = s.insert(0, None, layer());
        assert_ne!(a, b);
        assert_eq!(s.index_of(a), Some(1));
        assert_eq!(s.index_of(b), Some(0));
        s.validate().unwrap();
    }

    #[test]
    fn bad_values_are_named() {
        let mut s = scene();
        s.push(
            None,
            EventKind::River(River {
                paths: vec![Stroke::from_xy(&[[0.0, 0.0]])],
                params: RiverParams {
                    width_m: 10.0,
                    depth_m: 1.0,
                    fill: None,
                },
            }),
        );
        assert!(problem(&s).contains("events[0] (river)"), "{}", problem(&s));
        assert!(problem(&s).contains("at least two points"));

        let mut s = scene();
        s.push(
            None,
            EventKind::Layer(Layer {
                thickness_m: f64::NAN,
                material: MaterialId(0),
            }),
        );
        assert!(problem(&s).contains("finite"));

        let mut s = scene();
        s.push(
            None,
            EventKind::Area(Area {
                contour: Stroke::from_xy(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]),
                params: AreaParams {
                    height_m: -1.0,
                    material: None,
                    fill: None,
                },
            }),
        );
        assert!(problem(&s).contains("one line"), "{}", problem(&s));

        let mut s = scene();
        s.grid.columns = [100_000, 100_000];
        assert!(problem(&s).contains("too large"));
    }

    #[test]
    fn sequence_layers_take_ramp_colours() {
        let mut s = scene();
        let key = |y: f64| Stroke::from_xy(&[[0.0, y], [640.0, y]]);
        s.push(
            None,
            EventKind::Sequence(Sequence {
                keys: vec![key(100.0), key(500.0)],
                steps: 1,
                template: SequenceTemplate::River(RiverParams {
                    width_m: 50.0,
                    depth_m: 5.0,
                    fill: Some(MaterialId(0)),
                }),
                ramp: vec![Rgb([0, 0, 0]), Rgb([200, 100, 50])],
            }),
        );
        s.validate().unwrap();
        let layers = s.layers();
        assert_eq!(layers.len(), 3);
        assert_eq!(layers[0].color, Rgb([0, 0, 0]));
        assert_eq!(layers[1].color, Rgb([100, 50, 25]));
        assert_eq!(layers[2].color, Rgb([200, 100, 50]));
        assert!(layers.iter().all(|l| l.role == LayerRole::Fill));
    }
}
