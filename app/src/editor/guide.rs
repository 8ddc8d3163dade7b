//! The *Guide* tool of the section view (Paper A, guided texturing): a stroke drawn on a layer
//! sets the direction its rock pattern follows; a second stroke on the same layer makes the
//! two its top and bottom guides, and the pattern is spread between them. A third starts again
//! with a direction. Every stroke is one undo step; *Remove guide* takes a layer's guide away.

use geosketch_core::guide::{PatternGuide, curve_from_stroke};
use geosketch_core::{EventUid, Model};
use geosketch_input::PenStroke;

use super::{Editor, committed_model};

/// What the Guide tool did last, for the strip to say.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Guiding {
    /// The event the last stroke guided, and whether its guide is a pair now.
    pub last: Option<(EventUid, bool)>,
}

impl Editor {
    /// Turns the Guide tool on (in the section view) or off.
    pub fn set_guiding(&mut self, on: bool) {
        if on && self.section.is_some() {
            if self.guiding.is_none() {
                self.set_tool(geosketch_input::Tool::Auto);
            }
            self.guiding = Some(Guiding { last: None });
            self.alternatives = None;
        } else {
            self.guiding = None;
        }
    }

    /// The Guide tool, when it is on.
    pub fn guiding(&self) -> Option<&Guiding> {
        self.guiding.as_ref()
    }

    /// Removes the pattern guide of `uid`'s layers (one undo step).
    pub fn remove_guide(&mut self, uid: EventUid) {
        let mut scene = self.doc.scene().clone();
        let before = scene.guides.len();
        scene.guides.retain(|g| g.event != uid);
        if scene.guides.len() != before
            && self.change("remove pattern guide", scene)
            && let Some(g) = &mut self.guiding
        {
            g.last = None;
        }
    }

    /// A finished stroke with the Guide tool: it guides the layer under most of its points.
    pub(super) fn guide_stroke(&mut self, stroke: &PenStroke) {
        let Some(view) = self.section else {
            return;
        };
        let height = self.doc.scene().grid.size_m[2];
        let viewport = self.viewport_pt;
        let points: Vec<[f64; 2]> = stroke
            .points
            .iter()
            .map(|p| view.to_section(p.pos, viewport, height))
            .collect();
        let tolerance = 0.5 * self.metres_per_point();
        let Some(curve) = curve_from_stroke(&points, tolerance.max(1e-3)) else {
            self.info("Draw the guide along the layer, across the section.");
            return;
        };
        let target = committed_model(&mut self.picking, &self.doc)
            .and_then(|model| layer_under(model, &view.section, &points));
        let Some(uid) = target else {
            self.info("Draw the guide inside the layer whose pattern it guides.");
            return;
        };
        let mut scene = self.doc.scene().clone();
        let paired = self.guiding.and_then(|g| g.last) == Some((uid, false));
        let guide = match scene.guide_of(uid) {
            // The second stroke on a layer the last stroke gave a direction: top and bottom.
            Some(g) if paired && g.section == view.section && g.curves.len() == 1 => {
                PatternGuide::new(uid, view.section, vec![g.curves[0].clone(), curve])
            }
            _ => PatternGuide::new(uid, view.section, vec![curve]),
        };
        let pair = guide.is_pair();
        scene.guides.retain(|g| g.event != uid);
        scene.guides.push(guide);
        let label = if pair {
            "pattern top and bottom guides"
        } else {
            "pattern direction"
        };
        if self.change(label, scene)
            && let Some(g) = &mut self.guiding
        {
            g.last = Some((uid, pair));
        }
    }
}

/// The event of the layer (not water) that holds most of the `[s, z]` points of a section.
fn layer_under(
    model: &Model,
    section: &geosketch_core::section::Section,
    points: &[[f64; 2]],
) -> Option<EventUid> {
    let [lx, ly, _] = model.grid().size_m;
    let mut votes: Vec<(u32, usize)> = Vec::new();
    for &[s, z] in points {
        let p = section.point(s);
        if !(0.0..=lx).contains(&p[0]) || !(0.0..=ly).contains(&p[1]) {
            continue;
        }
        let column = model
            .column_at(p[0].min(lx * (1.0 - 1e-9)), p[1].min(ly * (1.0 - 1e-9)))
            .unwrap_or(&[]);
        let mut below = 0.0;
        for iv in column {
            let top = f64::from(iv.top);
            if z >= below && z < top {
                if !iv.is_water() {
                    match votes.iter_mut().find(|v| v.0 == iv.event) {
                        Some(v) => v.1 += 1,
                        None => votes.push((iv.event, 1)),
                    }
                }
                break;
            }
            below = top;
        }
    }
    votes
        .into_iter()
        .max_by_key(|v| v.1)
        .map(|(event, _)| EventUid(event))
}
