//! Events: the geological happenings a user sketches, oldest first.

use serde::{Deserialize, Serialize};

use crate::fault::{FaultKind, FaultSurface};
use crate::material::MaterialId;
use crate::scene::LayerRole;
use crate::section::SectionCurve;
use crate::stroke::Stroke;

/// A stable identity of an event within a scene. It survives reordering and editing, so
/// evaluated columns can name their layers without being renumbered when events move.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct EventUid(pub u32);

/// One event of the scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Stable identity, assigned by the scene.
    pub uid: EventUid,
    /// An optional name shown in the layers panel.
    pub name: Option<String>,
    /// What happens.
    pub kind: EventKind,
}

/// What an event does. See the table in `docs/design.md`, "Scene and events", and Paper B, section B.3.3.
// wire: append only, do not reorder (the binary format stores the variant index).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum EventKind {
    /// A layer of constant thickness everywhere.
    Layer(Layer),
    /// A river: an eroded channel along one or more centrelines, optionally filled.
    River(River),
    /// A closed area that deposits (positive height) or erodes (negative height).
    Area(Area),
    /// Key curves and interpolated steps, each step its own river or area.
    Sequence(Sequence),
    /// The sea level from this point in time on.
    Sea(Sea),
    /// A fault: the hanging wall slides along a sketched surface (Paper C, section C.4.2).
    Fault(Fault),
    /// A layer boundary drawn on one or more sections (Paper A): deposits up to its surface,
    /// erodes down to it, or both.
    Horizon(Horizon),
    /// A fold (Paper A's deformation stroke): every column moves up by a displacement drawn
    /// on sections.
    Fold(Fold),
    /// The ground of a digital elevation model: filled up to its elevation, cut down to it.
    Terrain(Terrain),
}

impl EventKind {
    /// The name of the kind in scene files: `layer`, `river`, `area`, `sequence`, `sea` or
    /// `fault`.
    pub fn name(&self) -> &'static str {
        match self {
            EventKind::Layer(_) => "layer",
            EventKind::River(_) => "river",
            EventKind::Area(_) => "area",
            EventKind::Sequence(_) => "sequence",
            EventKind::Sea(_) => "sea",
            EventKind::Fault(_) => "fault",
            EventKind::Horizon(_) => "horizon",
            EventKind::Fold(_) => "fold",
            EventKind::Terrain(_) => "terrain",
        }
    }

    /// What the event is, in a geologist's words: "layer", "river", "deposit" or "erosion"
    /// (an area by the sign of its height), "river sequence", "sea level", "normal fault"...
    pub fn description(&self) -> &'static str {
        match self {
            EventKind::Layer(_) => "layer",
            EventKind::River(_) => "river",
            EventKind::Area(a) if a.params.height_m >= 0.0 => "deposit",
            EventKind::Area(_) => "erosion",
            EventKind::Sequence(s) => match s.template {
                SequenceTemplate::River(_) => "river sequence",
                SequenceTemplate::Area(_) => "area sequence",
            },
            EventKind::Sea(_) => "sea level",
            EventKind::Fault(f) => match FaultSurface::new(f).summary().kind {
                FaultKind::Normal => "normal fault",
                FaultKind::Reverse => "reverse fault",
                FaultKind::Thrust => "thrust",
                FaultKind::StrikeSlip => "strike-slip fault",
                FaultKind::Inactive => "fault (no slip)",
            },
            EventKind::Horizon(h) => match h.rule {
                HorizonRule::Deposit | HorizonRule::Both => "horizon",
                HorizonRule::Erode => "erosion surface",
            },
            EventKind::Fold(_) => "fold",
            EventKind::Terrain(_) => "terrain",
        }
    }

    /// The material the event's layer shows (in the layer list, its colour swatch, the
    /// parameters it takes): what it deposits, or what fills what it erodes; `None` for an
    /// event that makes no layer of its own (a river without fill, a sea, a fault). The one
    /// copy of that rule: the layers a scene makes ([`crate::Scene::layers`]) and the
    /// evaluation use it too.
    pub fn material_shown(&self) -> Option<MaterialId> {
        self.layer().map(|(_, m)| m)
    }

    /// Every material the event refers to, to renumber them (as a merge does when the two
    /// scenes list their materials in different orders).
    pub fn materials_mut(&mut self) -> Vec<&mut MaterialId> {
        fn river(p: &mut RiverParams) -> Vec<&mut MaterialId> {
            p.fill.iter_mut().collect()
        }
        fn area(p: &mut AreaParams) -> Vec<&mut MaterialId> {
            p.material.iter_mut().chain(p.fill.iter_mut()).collect()
        }
        match self {
            EventKind::Layer(l) => vec![&mut l.material],
            EventKind::River(r) => river(&mut r.params),
            EventKind::Area(a) => area(&mut a.params),
            EventKind::Sequence(s) => match &mut s.template {
                SequenceTemplate::River(p) => river(p),
                SequenceTemplate::Area(p) => area(p),
            },
            EventKind::Horizon(h) => h.material.iter_mut().collect(),
            EventKind::Terrain(t) => vec![&mut t.material],
            EventKind::Sea(_) | EventKind::Fault(_) | EventKind::Fold(_) => Vec::new(),
        }
    }

    /// The layer the event (each step of a sequence) makes, if any, and what it is to it.
    pub fn layer(&self) -> Option<(LayerRole, MaterialId)> {
        match self {
            EventKind::Layer(l) => Some((LayerRole::Deposit, l.material)),
            EventKind::River(r) => r.params.layer(),
            EventKind::Area(a) => a.params.layer(),
            EventKind::Sequence(s) => match &s.template {
                SequenceTemplate::River(p) => p.layer(),
                SequenceTemplate::Area(p) => p.layer(),
            },
            EventKind::Horizon(h) => h.layer(),
            EventKind::Terrain(t) => Some((LayerRole::Deposit, t.material)),
            EventKind::Sea(_) | EventKind::Fault(_) | EventKind::Fold(_) => None,
        }
    }
}

/// A constant layer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Layer {
    /// Thickness deposited in every column, metres (positive).
    pub thickness_m: f64,
    /// What is deposited.
    pub material: MaterialId,
}

/// The parameters of a river, shared by a river event and a sequence of rivers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RiverParams {
    /// Full width of the channel in metres (twice Paper B's half width `r`).
    pub width_m: f64,
    /// Depth at the centreline, Paper B's amplitude `alpha`, in metres (non-negative). A
    /// path point's pressure scales it there; see [`pressure_scale`].
    pub depth_m: f64,
    /// The layer that fills what the channel removed, if any (water or sediment).
    pub fill: Option<MaterialId>,
}

impl RiverParams {
    /// The layer a river makes: its fill, if it has one.
    pub fn layer(&self) -> Option<(LayerRole, MaterialId)> {
        self.fill.map(|m| (LayerRole::Fill, m))
    }
}

/// A river event.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct River {
    /// The centrelines: the first is the river's path, the others its branches. All of them
    /// erode and fill as one event; where they overlap the deeper channel wins.
    pub paths: Vec<Stroke>,
    /// Width, depth and fill.
    pub params: RiverParams,
}

/// The parameters of an area, shared by an area event and a sequence of areas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AreaParams {
    /// Amplitude at the innermost point, metres: positive deposits (delta, mountain),
    /// negative erodes (lake, basin, valley).
    pub height_m: f64,
    /// What a deposit is made of (required when `height_m > 0`).
    pub material: Option<MaterialId>,
    /// What fills an eroded area (only when `height_m < 0`), e.g. a lake's water.
    pub fill: Option<MaterialId>,
}

impl AreaParams {
    /// The layer an area makes: its material where it deposits (positive height), its fill
    /// where it erodes.
    pub fn layer(&self) -> Option<(LayerRole, MaterialId)> {
        if self.height_m > 0.0 {
            self.material.map(|m| (LayerRole::Deposit, m))
        } else {
            self.fill.map(|m| (LayerRole::Fill, m))
        }
    }
}

/// An area event.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Area {
    /// The contour, closed implicitly (the last point joins the first).
    pub contour: Stroke,
    /// Height, material and fill.
    pub params: AreaParams,
}

/// What each step of a sequence is.
// wire: append only, do not reorder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SequenceTemplate {
    /// Every step is a river through the step's curve.
    River(RiverParams),
    /// Every step is an area inside the step's curve.
    Area(AreaParams),
}

/// A sequence: key curves with interpolated curves between them (Paper B's river evolution
/// and delta progradation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sequence {
    /// Two or more key curves, oldest first.
    pub keys: Vec<Stroke>,
    /// Intermediate curves between each pair of consecutive keys. The keys are steps too, so
    /// `k` keys make `k + (k - 1) * steps` rivers or areas.
    pub steps: u32,
    /// The event each step makes.
    pub template: SequenceTemplate,
    /// Optional colours evenly spread over the steps (oldest first), e.g. for grain size.
    /// Empty for none; each step's layer then takes its material's colour.
    pub ramp: Vec<crate::material::Rgb>,
}

impl Sequence {
    /// Number of steps (rivers or areas) the sequence makes.
    pub fn step_count(&self) -> usize {
        match self.keys.len() {
            0 => 0,
            k => k + (k - 1) * self.steps as usize,
        }
    }
}

/// What a horizon's surface `H` does to a column whose sediment top is `t`.
// wire: append only, do not reorder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum HorizonRule {
    /// The material fills up to `H` where `t < H`; a higher column is left alone (onlap).
    Deposit,
    /// Everything above `H` is removed (an erosion surface, an unconformity).
    Erode,
    /// The column's top becomes `H`: deposit below it, erode above it.
    Both,
}

impl HorizonRule {
    /// The name in scene files: `deposit`, `erode` or `both`.
    pub fn name(self) -> &'static str {
        match self {
            HorizonRule::Deposit => "deposit",
            HorizonRule::Erode => "erode",
            HorizonRule::Both => "both",
        }
    }

    /// The rule of a name in scene files.
    pub fn from_name(name: &str) -> Option<HorizonRule> {
        [HorizonRule::Deposit, HorizonRule::Erode, HorizonRule::Both]
            .into_iter()
            .find(|r| r.name() == name)
    }

    /// The relative value for a column whose sediment top is `sediment_m` and whose top
    /// (water included) is `top_m`, at a surface height `h_m`: a deposit fills the sediment
    /// up to `H` (and sinks beneath water as every deposit does); an erosion removes
    /// everything above `H`.
    pub fn relative_value(self, h_m: f64, sediment_m: f64, top_m: f64) -> f64 {
        let deposit = (h_m - sediment_m).max(0.0);
        let erode = (top_m - h_m).max(0.0);
        match self {
            HorizonRule::Deposit => deposit,
            HorizonRule::Erode => -erode,
            HorizonRule::Both if deposit > 0.0 => deposit,
            HorizonRule::Both => -erode,
        }
    }
}

/// A horizon: a layer boundary drawn on sections, its surface over the map made by
/// [`crate::section::SectionSurface`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Horizon {
    /// The curves drawn on sections (at least one).
    pub sections: Vec<SectionCurve>,
    /// What the surface does to each column.
    pub rule: HorizonRule,
    /// What is deposited (for `deposit` and `both`).
    pub material: Option<MaterialId>,
}

impl Horizon {
    /// The layer a horizon makes: its material where it deposits; an erosion surface makes
    /// none.
    pub fn layer(&self) -> Option<(LayerRole, MaterialId)> {
        match self.rule {
            HorizonRule::Erode => None,
            HorizonRule::Deposit | HorizonRule::Both => {
                self.material.map(|m| (LayerRole::Deposit, m))
            }
        }
    }
}

/// The ground of a digital elevation model (Paper B's future work: real landscapes combined
/// with what the user draws). Its surface is the model's elevations less the datum, sampled
/// bilinearly at each column's centre, the model's lower-left corner at the box's south-west
/// corner; each column is filled with the material up to it and cut down to it (a horizon's
/// rule `both`). As the first event it is the ground every later event deposits on and erodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Terrain {
    /// The elevation model's file name, beside the scene file in scene JSON.
    pub dem: String,
    /// The elevations, gaps filled, in the model's own coordinates and metres (its corner
    /// is where the model lies on the Earth, kept for exports).
    pub elevations: std::sync::Arc<crate::interchange::Raster>,
    /// The elevation of the box's floor, subtracted from every elevation.
    pub datum_m: f64,
    /// What the ground is made of.
    pub material: MaterialId,
}

impl Terrain {
    /// The height of the ground above the box's floor at map point `p`.
    pub fn height_at(&self, p: [f64; 2]) -> f64 {
        self.elevations.sample(p) - self.datum_m
    }

    /// Checks the elevations (a whole grid, every cell with data), the datum and the name.
    pub fn check(&self) -> Result<(), String> {
        self.elevations.check()?;
        if !self.elevations.values.iter().all(|v| v.is_finite()) {
            return Err("every elevation must be a finite number (fill the gaps first)".into());
        }
        if !self.datum_m.is_finite() {
            return Err("the datum must be a finite number".into());
        }
        crate::backdrop::check_name(&self.dem)
    }
}

/// A fold: the curves drawn on sections give a vertical displacement `dz` (metres, up
/// positive), spread over the map as a horizon's surface is. Every interval that exists at the
/// fold's place in the event list moves by `dz`; later events drape over it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fold {
    /// The displacement curves, `[s, dz]` on their sections (at least one).
    pub sections: Vec<SectionCurve>,
}

/// A sea level event.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sea {
    /// The sea surface height above the floor of the box, metres.
    pub level_m: f64,
}

/// A fault event. Its surface is a height field: at a map point at horizontal distance `d`
/// from the trace (perpendicular to it, positive to the right walking from the trace's first
/// point to its last), the fault is at elevation `profile(d)`; the trace's ends and the
/// profile's ends are extended linearly. Material above the surface is the hanging wall; it
/// slides by `slip_m` in map view and stays on the surface (vertical simple shear).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fault {
    /// The trace on the top face, map metres (pressures unused).
    pub trace: Stroke,
    /// `[distance_m, z_m]` points of the profile, distances strictly increasing; `z_m` is the
    /// fault's elevation above the floor of the box.
    pub profile: Vec<[f64; 2]>,
    /// The hanging wall's horizontal displacement in map view, metres.
    pub slip_m: [f64; 2],
    /// Slip tapers to zero at the ends of the trace, `(1 - r^2)^2` with `r` the distance from
    /// the trace's middle (0) to its ends (1), so the fault dies out inside the block.
    pub taper: bool,
}

/// How a path point's pressure scales a river's depth there: `0.25 + 1.5 p`, so the neutral
/// pressure 0.5 (also used for points without pressure) gives the nominal depth, a light
/// touch a quarter of it and full pressure 1.75 times it.
pub fn pressure_scale(pressure: Option<f64>) -> f64 {
    match pressure {
        Some(p) => 0.25 + 1.5 * p,
        None => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stroke::NEUTRAL_PRESSURE;

    #[test]
    fn neutral_pressure_is_nominal() {
        assert_eq!(pressure_scale(None), 1.0);
        assert_eq!(pressure_scale(Some(NEUTRAL_PRESSURE)), 1.0);
        assert_eq!(pressure_scale(Some(0.0)), 0.25);
        assert_eq!(pressure_scale(Some(1.0)), 1.75);
    }

    #[test]
    fn sequence_step_count() {
        let seq = Sequence {
            keys: vec![Stroke::default(); 2],
            steps: 5,
            template: SequenceTemplate::River(RiverParams {
                width_m: 1.0,
                depth_m: 1.0,
                fill: None,
            }),
            ramp: vec![],
        };
        assert_eq!(seq.step_count(), 7);
        let four = Sequence {
            keys: vec![Stroke::default(); 4],
            steps: 3,
            ..seq
        };
        assert_eq!(four.step_count(), 13);
    }
}
