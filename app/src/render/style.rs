//! How each layer looks in a view: colour, stacking rank, separator group, and the view's
//! effects (hidden by the time slider, raised in the exploded view, cut back in the staircase).

use std::collections::HashMap;

use geosketch_core::gpu::layout::NO_LAYER;

use super::layout::{LayerStyle, STYLE_VISIBLE, STYLE_WATER};
use geosketch_core::guide::PatternGuide;
use geosketch_core::{EventKind, EventUid, Rgb, Scene};

/// The sea's look where the scene has no water material to take it from.
const SEA_COLOR: Rgb = Rgb([0x3d, 0x7f, 0xd9]);
const SEA_OPACITY: f64 = 0.35;

/// The fraction of the box's width the top layer keeps in the staircase view; the bottom
/// layer keeps all of it, and the layers between step evenly.
pub const STAIRCASE_TOP_FRACTION: f64 = 0.3;

/// The view effects that change layer styles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StyleOptions {
    /// Show only the layers of the first `t` events, in their final geometry.
    pub visible_events: Option<usize>,
    /// Exploded view: the gap between consecutive layers, metres.
    pub exploded_gap_m: f64,
    /// Staircase view.
    pub staircase: bool,
    /// Events whose layers the user hid.
    pub hidden_events: Vec<EventUid>,
    /// Opacity the user gave an event's layers, instead of their material's.
    pub opacity: Vec<(EventUid, f64)>,
    /// Rock patterns over the colours, on faces and sections.
    pub patterns: bool,
    /// With `patterns`, on the top surface too.
    pub patterns_on_top: bool,
    /// Patterns turn their cross-bedding marks (a brick's joints) square to the bedding on
    /// dipping layers, instead of keeping them vertical.
    pub patterns_turn: bool,
    /// The top surface coloured by its height (hypsometric tints), not by its layer.
    pub height_colours: bool,
}

/// The style table of a scene: one [`LayerStyle`] per layer (the sea last), and per event uid
/// the index of its first layer (layer keys are `uid * 4096 + step`).
#[derive(Clone, Debug, PartialEq)]
pub struct Styles {
    /// Per event uid, the style index of its step 0, or [`NO_LAYER`].
    pub uid_first: Vec<u32>,
    /// The styles; the last is the sea.
    pub styles: Vec<LayerStyle>,
    /// The sea level shown, if any.
    pub sea_level_m: Option<f64>,
    /// The pattern guides of the events that have one, one record after another
    /// (`guide_record`); a style's `guide` is 1 + where its record starts, 0 for none, until
    /// the renderer places the records in its buffer.
    pub guides: Vec<f32>,
}

/// Builds the style table of `scene` for a view.
pub fn styles(scene: &Scene, options: &StyleOptions) -> Styles {
    let layers = scene.layers();
    let visible_event = |index: usize| {
        options.visible_events.is_none_or(|t| index < t)
            && !options.hidden_events.contains(&scene.events[index].uid)
    };
    // Stacking order: the sediments in time order, then water in time order (deposits sink
    // beneath water, so this is the order in every column).
    let is_water = |k: usize| scene.material(layers[k].material).is_water();
    let mut order: Vec<usize> = (0..layers.len()).filter(|&k| !is_water(k)).collect();
    order.extend((0..layers.len()).filter(|&k| is_water(k)));
    let mut slot = vec![0u32; layers.len()];
    for (rank, &k) in order.iter().enumerate() {
        slot[k] = rank as u32;
    }
    // Ranks among the visible layers, for the exploded and staircase offsets.
    let visible: Vec<usize> = order
        .iter()
        .copied()
        .filter(|&k| visible_event(layers[k].event))
        .collect();
    let mut visible_rank = vec![None; layers.len()];
    for (rank, &k) in visible.iter().enumerate() {
        visible_rank[k] = Some(rank);
    }
    let n_visible = visible.len();
    let lx = scene.grid.size_m[0];
    let stair_x = |rank: Option<usize>| -> f32 {
        match (options.staircase, rank) {
            (true, Some(r)) if n_visible > 1 => {
                (lx * (1.0 - (1.0 - STAIRCASE_TOP_FRACTION) * r as f64 / (n_visible - 1) as f64))
                    as f32
            }
            _ => f32::MAX,
        }
    };
    // Each guided event's guide, written once; its layers' styles point at it.
    let mut guides = Vec::new();
    let mut guide_at: HashMap<EventUid, u32> = HashMap::new();
    let mut guide_of = |uid: EventUid| -> u32 {
        let Some(g) = scene.guide_of(uid) else {
            return 0;
        };
        *guide_at.entry(uid).or_insert_with(|| {
            let at = guides.len() as u32 + 1;
            guides.extend(guide_record(g));
            at
        })
    };
    let mut groups: HashMap<&str, u32> = HashMap::new();
    let mut styles = Vec::with_capacity(layers.len() + 1);
    for (k, layer) in layers.iter().enumerate() {
        let material = scene.material(layer.material);
        let group = match &material.group {
            Some(g) => {
                let next = groups.len() as u32 + 1;
                *groups.entry(g.as_str()).or_insert(next)
            }
            None => 0,
        };
        let [r, g, b] = layer.color.linear();
        let uid = scene.events[layer.event].uid;
        let opacity = options
            .opacity
            .iter()
            .find(|(u, _)| *u == uid)
            .map_or(material.opacity, |(_, o)| o.clamp(0.0, 1.0));
        let mut flags = 0;
        // Water, and anything the user made see-through, is drawn translucent.
        if material.is_water() || opacity < 1.0 {
            flags |= STYLE_WATER;
        }
        if visible_rank[k].is_some() {
            flags |= STYLE_VISIBLE;
        }
        styles.push(LayerStyle {
            color: [r, g, b, opacity as f32],
            slot: slot[k],
            group,
            flags,
            stair_x: stair_x(visible_rank[k]),
            offset: (visible_rank[k].unwrap_or(0) as f64 * options.exploded_gap_m) as f32,
            pattern: if options.patterns && !material.is_water() {
                u32::from(material.pattern_code())
            } else {
                0
            },
            pattern_scale: material.pattern_scale as f32,
            guide: guide_of(uid),
        });
    }
    // The sea, above everything.
    let mut sea_events = scene
        .events
        .iter()
        .enumerate()
        .filter(|(i, _)| visible_event(*i))
        .filter_map(|(_, e)| match &e.kind {
            EventKind::Sea(s) => Some(s.level_m),
            _ => None,
        });
    let sea_level_m = sea_events.next_back();
    let water = scene.materials.iter().find(|m| m.is_water());
    let [r, g, b] = water.map_or(SEA_COLOR, |m| m.color).linear();
    styles.push(LayerStyle {
        color: [r, g, b, water.map_or(SEA_OPACITY, |m| m.opacity) as f32],
        slot: layers.len() as u32,
        group: 0,
        flags: STYLE_WATER
            | if sea_level_m.is_some() {
                STYLE_VISIBLE
            } else {
                0
            },
        stair_x: f32::MAX,
        offset: (n_visible as f64 * options.exploded_gap_m) as f32,
        pattern: 0,
        pattern_scale: 1.0,
        guide: 0,
    });
    let max_uid = scene
        .events
        .iter()
        .map(|e| e.uid.0 as usize + 1)
        .max()
        .unwrap_or(0);
    let mut uid_first = vec![NO_LAYER; max_uid.max(1)];
    for (k, layer) in layers.iter().enumerate() {
        let first = &mut uid_first[layer.id.event.0 as usize];
        if *first == NO_LAYER {
            *first = k as u32;
        }
    }
    Styles {
        uid_first,
        styles,
        sea_level_m,
        guides,
    }
}

/// A pattern guide as `raycast.wgsl`'s `guide_at` reads it: the section's start and unit
/// direction, the top (or only) curve's point count, the bottom's (0 for a direction guide),
/// the widest gap between them, a pad, then the curves' `[s, z]` points.
fn guide_record(g: &PatternGuide) -> Vec<f32> {
    let [dx, dy] = g.section.direction();
    let count = |k: usize| g.curves.get(k).map_or(0, Vec::len) as f32;
    let mut record = vec![
        g.section.from[0] as f32,
        g.section.from[1] as f32,
        dx as f32,
        dy as f32,
        count(0),
        count(1),
        g.widest_gap() as f32,
        0.0,
    ];
    record.extend(g.curves.iter().flatten().flatten().map(|v| *v as f32));
    record
}

#[cfg(test)]
mod tests {
    use super::*;
    use geosketch_core::json::scene_from_json;

    fn scene() -> Scene {
        scene_from_json(
            r##"{"geosketch": 1, "grid": {"columns": [8, 8], "size": [100, 100, 50]},
            "materials": [{"name": "sand", "color": "#ffffff", "group": "soil"},
                          {"name": "mud", "color": "#000000", "group": "soil"},
                          {"name": "water", "color": "#3d7fd9", "opacity": 0.3, "lithology": "water"}],
            "events": [{"kind": "layer", "thickness": 5, "material": "sand"},
                       {"kind": "river", "path": [[0, 50], [100, 50]], "width": 20, "depth": 3, "fill": "water"},
                       {"kind": "layer", "thickness": 2, "material": "mud"},
                       {"kind": "sea", "level": 9}]}"##,
        )
        .unwrap()
    }

    #[test]
    fn water_stacks_above_sediment_and_groups_share_ids() {
        let s = styles(&scene(), &StyleOptions::default());
        assert_eq!(s.styles.len(), 4); // sand, water, mud, sea
        assert_eq!(s.styles[0].slot, 0);
        assert_eq!(s.styles[2].slot, 1);
        assert_eq!(s.styles[1].slot, 2);
        assert_eq!(s.styles[0].group, s.styles[2].group);
        assert_ne!(s.styles[0].group, 0);
        assert_eq!(s.styles[1].flags & STYLE_WATER, STYLE_WATER);
        assert_eq!(s.sea_level_m, Some(9.0));
        assert_eq!(s.uid_first, vec![0, 1, 2, NO_LAYER]);
        assert_eq!(Rgb([255, 255, 255]).linear(), [1.0, 1.0, 1.0]);
    }

    #[test]
    fn the_time_slider_hides_later_layers_and_the_sea() {
        let s = styles(
            &scene(),
            &StyleOptions {
                visible_events: Some(2),
                ..Default::default()
            },
        );
        let visible: Vec<bool> = s
            .styles
            .iter()
            .map(|st| st.flags & STYLE_VISIBLE != 0)
            .collect();
        assert_eq!(visible, vec![true, true, false, false]);
        assert_eq!(s.sea_level_m, None);
    }

    #[test]
    fn exploded_and_staircase_offsets_follow_the_stack() {
        let s = styles(
            &scene(),
            &StyleOptions {
                exploded_gap_m: 10.0,
                staircase: true,
                ..Default::default()
            },
        );
        // Stack: sand (0), mud (1), water (2), sea above.
        assert_eq!(
            [
                s.styles[0].offset,
                s.styles[2].offset,
                s.styles[1].offset,
                s.styles[3].offset
            ],
            [0.0, 10.0, 20.0, 30.0]
        );
        assert_eq!(s.styles[0].stair_x, 100.0);
        assert!(s.styles[2].stair_x < 100.0 && s.styles[1].stair_x < s.styles[2].stair_x);
        assert!((s.styles[1].stair_x - 30.0).abs() < 1e-4);
    }
}
