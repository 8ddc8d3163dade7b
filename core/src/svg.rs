//! A vertical section of an evaluated model as an SVG drawing, for reports and lecture
//! figures: each layer a closed path filled with its colour and its rock pattern, boundaries
//! and faults as strokes, a legend beside the section (never over it), an elevation axis and a
//! scale bar in metres. Every material is a group Inkscape shows as a layer.
//!
//! The section is sampled once per grid cell along its line. Between two samples the layers of
//! both columns are merged in stacking order, as the renderer does between column centres: a
//! layer missing on one side keeps zero thickness there, on the boundary below it, so the
//! layers tile the section without gaps and pinch out where they end.

use std::collections::HashMap;
use std::fmt::Write as _;

use crate::annotation::{AnnotationKind, arrow_head, on_section};
use crate::event::EventKind;
use crate::fault::FaultSurface;
use crate::guide::PatternGuide;
use crate::legend;
use crate::material::{MaterialId, Rgb};
use crate::pattern::{self, INK, Mark};
use crate::scene::LayerInfo;
use crate::section::Section;
use crate::stacking::{Place, Ranks};
use crate::{LayerId, Model};

/// How the drawing looks.
#[derive(Clone, Debug, PartialEq)]
pub struct SvgOptions {
    /// The width of the section itself, pixels (the legend and the margins come on top).
    pub width_px: f64,
    /// Vertical exaggeration (1: true scale).
    pub exaggeration: f64,
    /// Rock patterns over the colours.
    pub patterns: bool,
    /// A legend of the materials beside the section.
    pub legend: bool,
    /// The title over the section; `None` names its ends.
    pub title: Option<String>,
    /// How patterns follow the layers.
    pub follow: Follow,
}

/// How a pattern follows a dipping or folded layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Follow {
    /// Turned with the bedding: `u` is the length along the base, `v` the distance from it
    /// along the base's normal. The coordinates are orthogonal, so the symbols keep their
    /// angles (a brick's joints stay square to its courses, on any limb); where the bedding
    /// bends, the spacing along it opens on the outer arc and closes on the inner one, as in
    /// a concentric fold.
    Turn,
    /// Sheared: `u` is the distance across the drawing, `v` the height above the base beneath.
    /// The renderer's way; on a steep limb the symbols lean (a brick's joints stay vertical).
    Shear,
}

impl Default for SvgOptions {
    fn default() -> Self {
        SvgOptions {
            width_px: 1000.0,
            exaggeration: 1.0,
            patterns: true,
            legend: true,
            title: None,
            follow: Follow::Turn,
        }
    }
}

/// The most samples along a section.
const MAX_SAMPLES: usize = 8192;
/// Margins around the section, pixels: left (elevation labels), top (title), right of the
/// legend, bottom (scale bar).
const MARGIN: [f64; 4] = [70.0, 48.0, 24.0, 76.0];
/// The gap between the section and the legend, and the legend's width.
const LEGEND_GAP: f64 = 28.0;
const LEGEND_WIDTH: f64 = 230.0;
/// A legend row's height and its swatch.
const ROW: f64 = 26.0;
const SWATCH: [f64; 2] = [40.0, 20.0];
/// The least distance either side over which a turned pattern's base is smoothed, pixels.
const SMOOTH_PX: f64 = 8.0;
const LINE: &str = "#2b2b2b";
const FONT: &str = "font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\"";

/// One sampled column: its layers as (place, bottom, top), bottom to top, how much
/// compaction thinned each (its thickness over the thickness sketched), and its top.
struct Sample {
    s: f64,
    layers: Vec<(Place, f64, f64)>,
    squeeze: Vec<f64>,
    top: f64,
}

impl Sample {
    /// The layer at `place`'s bottom and top here: where it is missing, both on the top of
    /// what lies below its place.
    fn span(&self, place: Place) -> (f64, f64, bool) {
        let mut below = 0.0;
        for &(p, b, t) in &self.layers {
            if p == place {
                return (b, t, true);
            }
            if p > place {
                break;
            }
            below = t;
        }
        (below, below, false)
    }

    /// How much compaction thinned the layer at `place` here, if it is here.
    fn squeeze_of(&self, place: Place) -> Option<f64> {
        let k = self.layers.iter().position(|l| l.0 == place)?;
        Some(self.squeeze[k])
    }
}

/// The drawing of `model` along `section` as an SVG document.
pub fn section_svg(
    model: &Model,
    section: &Section,
    options: &SvgOptions,
) -> Result<String, String> {
    check(section, options)?;
    let scene = model.scene();
    let drawn = section_layers(model, section);
    let page = Page::new(section, options, &drawn, scene);
    let legend = if options.legend {
        legend::entries(scene)
    } else {
        Vec::new()
    };
    let patterns = used_patterns(scene, options);
    let [ax, ay] = section.from;
    let [bx, by] = section.to;
    let title = options.title.clone().unwrap_or_else(|| {
        format!(
            "Section A\u{2013}A\u{2032}: ({}, {}) to ({}, {}) m",
            num(ax),
            num(ay),
            num(bx),
            num(by)
        )
    });

    let mut out = String::new();
    write_head(&mut out, &page, &legend, &title, &patterns);
    let layers = LayerDrawing::new(scene, section, &drawn, &page, &patterns, options.follow);
    let _ = writeln!(out, "<defs>\n{}</defs>", layers.clips);
    out.push_str("<g id=\"section\" clip-path=\"url(#section-clip)\">\n");
    layers.write_groups(&mut out, scene);
    write_sea(&mut out, scene, &drawn, &page);
    let _ = writeln!(
        out,
        "<g id=\"boundaries\" inkscape:groupmode=\"layer\" inkscape:label=\"boundaries\" fill=\"none\" stroke=\"{LINE}\" stroke-width=\"0.8\" stroke-linejoin=\"round\">"
    );
    for l in &layers.lines {
        let _ = writeln!(out, "<path d=\"{l}\"/>");
    }
    out.push_str("</g>\n");
    write_faults(&mut out, model, section, &drawn, &page);
    out.push_str("</g>\n");
    let _ = writeln!(
        out,
        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"{LINE}\" stroke-width=\"1\"/>",
        num(page.x0),
        num(page.y0),
        num(options.width_px),
        num(page.height)
    );
    write_annotations(&mut out, scene, section, &page);
    write_axes(&mut out, options, &page);
    if !legend.is_empty() {
        write_legend(
            &mut out,
            &legend,
            &patterns,
            page.x0 + options.width_px + LEGEND_GAP,
            page.y0,
        );
    }
    out.push_str("</svg>\n");
    Ok(out)
}

/// Checks the section and the options.
fn check(section: &Section, options: &SvgOptions) -> Result<(), String> {
    section.check()?;
    if !(options.width_px.is_finite() && (100.0..=20000.0).contains(&options.width_px)) {
        return Err(format!(
            "the width must be 100 to 20000 pixels, not {}",
            options.width_px
        ));
    }
    if !(options.exaggeration.is_finite() && (0.1..=20.0).contains(&options.exaggeration)) {
        return Err(format!(
            "the vertical exaggeration must be 0.1 to 20, not {}",
            options.exaggeration
        ));
    }
    Ok(())
}

/// Where the section lies on the page: metres to pixels.
struct Page {
    /// The section's top left corner.
    x0: f64,
    y0: f64,
    /// Pixels per metre along and up (the exaggeration included).
    sx: f64,
    sz: f64,
    /// The section's width and height in pixels, its length and its height in metres.
    width: f64,
    height: f64,
    length_m: f64,
    z_max: f64,
}

impl Page {
    fn new(
        section: &Section,
        options: &SvgOptions,
        drawn: &SectionLayers,
        scene: &crate::Scene,
    ) -> Page {
        let length_m = section.length_m();
        // From the floor to a little above the highest ground (or the sea), at a round height.
        let highest = drawn
            .tops
            .iter()
            .copied()
            .chain(scene.sea_level_m())
            .fold(0.0, f64::max);
        let z_max = round_up(1.1 * highest, nice_step(highest / 5.0)).max(1.0);
        let sx = options.width_px / length_m;
        let sz = sx * options.exaggeration;
        Page {
            x0: MARGIN[0],
            y0: MARGIN[1],
            sx,
            sz,
            width: options.width_px,
            height: z_max * sz,
            length_m,
            z_max,
        }
    }

    fn px(&self, s: f64) -> f64 {
        self.x0 + s * self.sx
    }

    fn py(&self, z: f64) -> f64 {
        self.y0 + self.height - z * self.sz
    }
}

/// The patterns the layers use, one per (number, scale).
fn used_patterns(scene: &crate::Scene, options: &SvgOptions) -> Vec<(u16, f64)> {
    let mut patterns: Vec<(u16, f64)> = Vec::new();
    if options.patterns {
        for l in &scene.layers() {
            let m = scene.material(l.material);
            let p = (m.pattern_code(), m.pattern_scale);
            if p.0 != 0 && !m.is_water() && !patterns.contains(&p) {
                patterns.push(p);
            }
        }
    }
    patterns
}

/// The document's head: its size (the section, the legend beside it, the margins), title,
/// pattern tiles, the section's clip, a white page and the title written over the section.
fn write_head(
    out: &mut String,
    page: &Page,
    legend: &[legend::Entry],
    title: &str,
    patterns: &[(u16, f64)],
) {
    let legend_height = 30.0 + ROW * legend.len() as f64;
    // Wide enough for the longest entry, at about 0.6 em a character of the 12 px text.
    let widest = legend
        .iter()
        .map(|e| {
            SWATCH[0] + 10.0 + 7.2 * (e.name.chars().count() + e.lithology.name().len() + 3) as f64
        })
        .fold(LEGEND_WIDTH, f64::max);
    let legend_width = if legend.is_empty() {
        0.0
    } else {
        LEGEND_GAP + widest
    };
    let right = page.x0 + page.width + legend_width + MARGIN[2];
    let bottom = page.y0 + page.height.max(legend_height) + MARGIN[3];
    let _ = writeln!(
        out,
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" \
         xmlns:xlink=\"http://www.w3.org/1999/xlink\" \
         xmlns:inkscape=\"http://www.inkscape.org/namespaces/inkscape\" version=\"1.1\" \
         width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\">",
        num(right),
        num(bottom),
        num(right),
        num(bottom)
    );
    let _ = writeln!(out, "<title>{}</title>\n<defs>", escape(title));
    for &(code, scale) in patterns {
        write_pattern(out, code, scale);
    }
    let _ = writeln!(
        out,
        "<clipPath id=\"section-clip\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath>\n</defs>",
        num(page.x0),
        num(page.y0),
        num(page.width),
        num(page.height)
    );
    let _ = writeln!(
        out,
        "<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n<text x=\"{}\" y=\"{}\" font-size=\"16\" {FONT} fill=\"{LINE}\">{}</text>",
        num(page.x0),
        num(page.y0 - 22.0),
        escape(title)
    );
}

/// The layers' paths grouped by material (oldest first), the clips of their patterns, and
/// their tops as boundary lines.
struct LayerDrawing {
    groups: Vec<(MaterialId, Vec<String>)>,
    clips: String,
    lines: Vec<String>,
}

impl LayerDrawing {
    fn new(
        scene: &crate::Scene,
        section: &Section,
        drawn: &SectionLayers,
        page: &Page,
        patterns: &[(u16, f64)],
        follow: Follow,
    ) -> LayerDrawing {
        let layers = scene.layers();
        let info: HashMap<LayerId, &LayerInfo> = layers.iter().map(|l| (l.id, l)).collect();
        let px = |s: f64| page.px(s);
        let py = |z: f64| page.py(z);
        let mut out = LayerDrawing {
            groups: Vec::new(),
            clips: String::new(),
            lines: Vec::new(),
        };
        for (index, path) in drawn.paths.iter().enumerate() {
            let layer = info[&path.layer];
            let material = scene.material(layer.material);
            let pattern = (material.pattern_code(), material.pattern_scale);
            let at = |k: usize| drawn.s[path.first + k];
            let mut d = String::new();
            for (k, [_, t]) in path.spans.iter().enumerate() {
                let _ = write!(
                    d,
                    "{}{},{} ",
                    if k == 0 { 'M' } else { 'L' },
                    num(px(at(k))),
                    num(py(*t))
                );
            }
            for (k, [b, _]) in path.spans.iter().enumerate().rev() {
                let _ = write!(d, "L{},{} ", num(px(at(k))), num(py(*b)));
            }
            d.push('Z');
            let mut paths = format!(
                "<path d=\"{d}\" fill=\"{}\"{}/>\n",
                layer.color,
                if material.opacity < 1.0 {
                    format!(" fill-opacity=\"{}\"", num(material.opacity))
                } else {
                    String::new()
                }
            );
            if patterns.contains(&pattern) {
                let guide = scene.guide_of(scene.events[layer.event].uid);
                let base = match guide {
                    Some(g) => Base::Guide(g, &|k| section.point(at(k))),
                    None => Base::Layer,
                };
                follow_the_base(
                    &mut paths,
                    &mut out.clips,
                    path,
                    index,
                    &d,
                    pattern,
                    (follow, base),
                    &at,
                    &px,
                    &py,
                );
            }
            match out.groups.iter_mut().find(|(m, _)| *m == layer.material) {
                Some((_, v)) => v.push(paths),
                None => out.groups.push((layer.material, vec![paths])),
            }
            if !material.is_water() {
                out.lines.push(polyline(
                    path.spans
                        .iter()
                        .enumerate()
                        .map(|(k, [_, t])| [px(at(k)), py(*t)]),
                ));
            }
        }
        out
    }

    /// One group per material, named for Inkscape's layers.
    fn write_groups(&self, out: &mut String, scene: &crate::Scene) {
        for (id, paths) in &self.groups {
            let m = scene.material(*id);
            let label = format!("{} ({})", m.name, m.lithology.name());
            let _ = writeln!(
                out,
                "<g id=\"material-{}-{}\" inkscape:groupmode=\"layer\" inkscape:label=\"{}\">",
                id.0,
                xml_id(&m.name),
                escape(&label)
            );
            for p in paths {
                out.push_str(p);
            }
            out.push_str("</g>\n");
        }
    }
}

/// The sea over the columns below its level, if the scene has a sea.
fn write_sea(out: &mut String, scene: &crate::Scene, drawn: &SectionLayers, page: &Page) {
    let Some(level) = scene.sea_level_m() else {
        return;
    };
    let sea = sea_paths(drawn, level, &|s| page.px(s), &|z| page.py(z));
    if sea.is_empty() {
        return;
    }
    let water = scene.materials.iter().find(|m| m.is_water());
    let color = water.map_or(Rgb([0x3d, 0x7f, 0xd9]), |m| m.color);
    let _ = writeln!(
        out,
        "<g id=\"sea\" inkscape:groupmode=\"layer\" inkscape:label=\"sea ({} m)\" fill=\"{color}\" fill-opacity=\"0.35\">",
        num(level)
    );
    for d in sea {
        let _ = writeln!(out, "<path d=\"{d}\"/>");
    }
    out.push_str("</g>\n");
}

/// The annotations drawn on the section's plane (on a side face for a face's section): the
/// stretches of their lines whose points lie within a cell and a half of it, arrow heads,
/// label dots and texts. Annotations elsewhere on the model are not in this figure.
fn write_annotations(out: &mut String, scene: &crate::Scene, section: &Section, page: &Page) {
    // A point's place on the page, when it lies on the section.
    let on_page = |p: &[f64; 3]| -> Option<[f64; 2]> {
        on_section(section, &scene.grid, *p).map(|[s, z]| [page.px(s), page.py(z)])
    };
    let mut body = String::new();
    for (k, a) in scene.annotations.iter().enumerate() {
        let placed: Vec<Option<[f64; 2]>> = a.points.iter().map(on_page).collect();
        if placed.iter().all(Option::is_none) {
            continue;
        }
        // The lines stay inside the section's frame; the text may stand beside it.
        let _ = writeln!(
            body,
            "<g id=\"annotation-{k}\">\n<g clip-path=\"url(#section-clip)\" stroke=\"{}\" fill=\"{}\">",
            a.color, a.color
        );
        for run in placed.split(|p| p.is_none()).filter(|r| r.len() >= 2) {
            let d: Vec<String> = run
                .iter()
                .flatten()
                .map(|[x, y]| format!("{},{}", num(*x), num(*y)))
                .collect();
            let _ = writeln!(
                body,
                "<polyline points=\"{}\" fill=\"none\" stroke-width=\"2\" stroke-linejoin=\"round\" stroke-linecap=\"round\"/>",
                d.join(" ")
            );
        }
        let n = placed.len();
        if a.kind == AnnotationKind::Arrow
            && let (Some(Some(tip)), Some(Some(from))) = (placed.last(), placed.get(n - 2))
        {
            let head = arrow_head(*from, *tip, 12.0);
            let d: Vec<String> = head
                .iter()
                .map(|[x, y]| format!("{},{}", num(*x), num(*y)))
                .collect();
            let _ = writeln!(
                body,
                "<polygon points=\"{}\" stroke=\"none\"/>",
                d.join(" ")
            );
        }
        if a.kind == AnnotationKind::Label
            && n > 1
            && let Some(Some([x, y])) = placed.first()
        {
            let _ = writeln!(
                body,
                "<circle cx=\"{}\" cy=\"{}\" r=\"3.5\" stroke=\"none\"/>",
                num(*x),
                num(*y)
            );
        }
        body.push_str("</g>\n");
        let inside = |[x, y]: &[f64; 2]| {
            (page.x0..=page.x0 + page.width).contains(x)
                && (page.y0..=page.y0 + page.height).contains(y)
        };
        if !a.text.trim().is_empty()
            && let Some(at) = a.text_anchor().as_ref().and_then(on_page).filter(inside)
        {
            // A label's only point is the middle of its text; otherwise the text stands
            // beside the point, as on screen.
            let (x, y, anchor) = if a.kind == AnnotationKind::Label && a.points.len() == 1 {
                (at[0], at[1] + 5.0, "middle")
            } else {
                (at[0] + 6.0, at[1] - 6.0, "start")
            };
            let _ = writeln!(
                body,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"{anchor}\" font-family=\"sans-serif\" font-size=\"14\" fill=\"#101010\" stroke=\"#ffffff\" stroke-width=\"3\" paint-order=\"stroke\" stroke-linejoin=\"round\">{}</text>",
                num(x),
                num(y),
                escape(a.text.trim())
            );
        }
        body.push_str("</g>\n");
    }
    if body.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "<g id=\"annotations\" inkscape:groupmode=\"layer\" inkscape:label=\"annotations\">"
    );
    out.push_str(&body);
    out.push_str("</g>\n");
}

/// The faults, heavier strokes, each with its name for a tooltip.
fn write_faults(
    out: &mut String,
    model: &Model,
    section: &Section,
    drawn: &SectionLayers,
    page: &Page,
) {
    let faults = fault_lines(model, section, drawn, &|s| page.px(s), &|z| page.py(z));
    if faults.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "<g id=\"faults\" inkscape:groupmode=\"layer\" inkscape:label=\"faults\" fill=\"none\" stroke=\"#b01010\" stroke-width=\"2.4\" stroke-linecap=\"round\">"
    );
    for (name, d) in faults {
        let _ = writeln!(
            out,
            "<path d=\"{d}\"><title>{}</title></path>",
            escape(&name)
        );
    }
    out.push_str("</g>\n");
}

/// The layers of a model along a section, in metres: one sample per grid cell, and one path
/// per stretch of a layer. At every sample the spans of the paths there tile the column from
/// the floor of the box to its top.
#[derive(Clone, Debug, PartialEq)]
pub struct SectionLayers {
    /// Each sample's distance along the section, increasing.
    pub s: Vec<f64>,
    /// The column's top at each sample.
    pub tops: Vec<f64>,
    /// The paths, in stacking order (those of a layer repeated by a reverse fault after the
    /// layers below the repetition).
    pub paths: Vec<LayerPath>,
}

/// One stretch of a layer in a section: its bottom and top at consecutive samples. Its ends
/// have zero thickness where the layer pinches out between two samples.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerPath {
    /// The layer.
    pub layer: LayerId,
    /// The sample its first span is at.
    pub first: usize,
    /// `[bottom, top]` at samples `first`, `first + 1`, ...
    pub spans: Vec<[f64; 2]>,
    /// How much compaction thinned the layer at those samples: its thickness over the
    /// thickness the events sketched (1 without compaction; where the layer pinches out, as
    /// at its nearest sample).
    pub squeeze: Vec<f64>,
}

/// The layers `model` shows along `section` (water included, the sea left out).
pub fn section_layers(model: &Model, section: &Section) -> SectionLayers {
    let scene = model.scene();
    let rank = Ranks::new(scene, &scene.layers());
    // The same scene without compaction: the thicknesses as sketched.
    let sketched = scene
        .compaction
        .filter(|c| c.strength != 0.0)
        .and_then(|_| {
            Model::new(crate::Scene {
                compaction: None,
                ..scene.clone()
            })
            .ok()
        });
    let samples = sample(model, sketched.as_ref(), section, &rank);
    let mut places: Vec<Place> = samples
        .iter()
        .flat_map(|s| s.layers.iter().map(|l| l.0))
        .collect();
    places.sort();
    places.dedup();
    let mut paths = Vec::new();
    for &place in &places {
        for run in runs(&samples, place) {
            let here: Vec<Option<f64>> =
                run.iter().map(|&i| samples[i].squeeze_of(place)).collect();
            let nearest = |k: usize| {
                (0..run.len())
                    .filter_map(|j| here[j].map(|q| (j.abs_diff(k), q)))
                    .min_by_key(|(d, _)| *d)
                    .map_or(1.0, |(_, q)| q)
            };
            paths.push(LayerPath {
                layer: rank.layer[place.rank as usize],
                first: run[0],
                spans: run
                    .iter()
                    .map(|&i| {
                        let (b, t, _) = samples[i].span(place);
                        [b, t]
                    })
                    .collect(),
                squeeze: (0..run.len())
                    .map(|k| here[k].unwrap_or_else(|| nearest(k)))
                    .collect(),
            });
        }
    }
    SectionLayers {
        s: samples.iter().map(|s| s.s).collect(),
        tops: samples.iter().map(|s| s.top).collect(),
        paths,
    }
}

/// What a layer's pattern is laid out from.
enum Base<'a> {
    /// The layer's base (its top for a layer on the floor of the box).
    Layer,
    /// The event's pattern guide; the map point of each of the path's samples.
    Guide(&'a PatternGuide, &'a dyn Fn(usize) -> [f64; 2]),
}

/// Draws a layer's pattern over its path so that the pattern follows the layer's base (its top
/// for a layer on the floor of the box) or its event's guide, as the renderer's does: each
/// mark of the pattern's tile is laid out in coordinates `(u, v)` of the base ([`Frame`]) and
/// mapped, vertex by vertex, into the drawing; the marks are clipped to the path. The clip
/// goes to `defs`, the marks to `out`.
#[allow(
    clippy::too_many_arguments,
    reason = "the drawing's context, passed once"
)]
fn follow_the_base(
    out: &mut String,
    defs: &mut String,
    path: &LayerPath,
    index: usize,
    d: &str,
    pattern: (u16, f64),
    (follow, from): (Follow, Base<'_>),
    at: &dyn Fn(usize) -> f64,
    px: &dyn Fn(f64) -> f64,
    py: &dyn Fn(f64) -> f64,
) {
    let Some(tile) = pattern::tile(pattern.0, pattern.1) else {
        return;
    };
    let n = path.spans.len();
    let on_floor = path.spans.iter().all(|[b, _]| *b <= 1e-3);
    let xs: Vec<f64> = (0..n).map(|k| px(at(k))).collect();
    // The layer's top and bottom in the drawing (y down: the top is the smaller y).
    let tops: Vec<f64> = path.spans.iter().map(|[_, t]| py(*t)).collect();
    let bottoms: Vec<f64> = path.spans.iter().map(|[b, _]| py(*b)).collect();
    // The base in the drawing, the squeeze along it, and which way the layer lies from it.
    let (base, squeeze, up): (Vec<[f64; 2]>, Vec<f64>, bool) = match from {
        Base::Layer => (
            xs.iter()
                .zip(if on_floor { &tops } else { &bottoms })
                .map(|(x, y)| [*x, *y])
                .collect(),
            path.squeeze.clone(),
            !on_floor,
        ),
        Base::Guide(guide, point) => {
            let gap = guide.widest_gap();
            let frames: Vec<_> = (0..n).map(|k| guide.frame_at(point(k), gap)).collect();
            (
                xs.iter()
                    .zip(&frames)
                    .map(|(x, f)| [*x, py(f.base)])
                    .collect(),
                // A pair of guides sets the squeeze; a direction guide leaves compaction's.
                if guide.is_pair() {
                    frames.iter().map(|f| f.squeeze).collect()
                } else {
                    path.squeeze.clone()
                },
                true,
            )
        }
    };
    // How far the layer reaches from the base, in the drawing and in the pattern's `v`.
    let side = if up { 1.0 } else { -1.0 };
    let (mut reach, mut v_lo, mut v_hi) = (0.0f64, f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..n {
        for y in [tops[k], bottoms[k]] {
            let d = side * (base[k][1] - y);
            reach = reach.max(d.abs());
            let v = d / squeeze[k].max(0.01);
            v_lo = v_lo.min(v);
            v_hi = v_hi.max(v);
        }
    }
    let frame = Frame::new(&base, &squeeze, up, follow, reach);

    // Whether a drawing point lies within `margin` of the layer.
    let near = |p: [f64; 2], margin: f64| {
        let k = xs.partition_point(|x| *x < p[0]);
        if k == 0 || k >= n {
            return false;
        }
        let f = (p[0] - xs[k - 1]) / (xs[k] - xs[k - 1]).max(1e-9);
        let top = tops[k - 1] + (tops[k] - tops[k - 1]) * f;
        let bottom = bottoms[k - 1] + (bottoms[k] - bottoms[k - 1]) * f;
        p[1] >= top - margin && p[1] <= bottom + margin
    };
    let [w, h] = tile.size;
    let (mut filled, mut stroked) = (String::new(), String::new());
    let margin = 0.5 * w.max(h);
    // Beyond the base's ends the frame goes on straight, and a turned pattern reaches past
    // them by as much as the layer lies from the base.
    let beyond = ((reach + margin) / w).ceil() as i64 + 1;
    let columns = (frame.length() / w).ceil() as i64 + beyond;
    let rows = ((v_lo - margin) / h).floor() as i64 - 1..((v_hi + margin) / h).ceil() as i64 + 1;
    for j in rows {
        for i in -beyond..columns {
            let (u0, v0) = (i as f64 * w, j as f64 * h);
            let map = |p: [f64; 2]| frame.map(u0 + p[0], v0 + p[1]);
            for mark in &tile.marks {
                match mark {
                    Mark::Dot { centre, radius } => {
                        let c = map(*centre);
                        if near(c, *radius + 1.0) {
                            let _ = write!(filled, "{}", circle(c, *radius));
                        }
                    }
                    Mark::Ring { centre, radius } => {
                        let c = map(*centre);
                        if near(c, *radius + 1.0) {
                            let _ = write!(stroked, "{}", circle(c, *radius));
                        }
                    }
                    Mark::Square { centre, half } => {
                        let [x, y] = *centre;
                        let corners = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
                            .map(|[a, b]| map([x + a * half, y + b * half]));
                        if corners.iter().any(|c| near(*c, 1.0)) {
                            let _ = write!(stroked, "{} Z ", polyline(corners.into_iter()));
                        }
                    }
                    Mark::Line(points) => {
                        let mapped: Vec<[f64; 2]> =
                            subdivide(points, 3.0).into_iter().map(map).collect();
                        if mapped.iter().any(|c| near(*c, 1.0)) {
                            let _ = write!(stroked, "{} ", polyline(mapped.into_iter()));
                        }
                    }
                    Mark::Wash(_) => {}
                }
            }
        }
    }
    let _ = writeln!(
        defs,
        "<clipPath id=\"clip-{index}\"><path d=\"{d}\"/></clipPath>"
    );
    let _ = write!(
        out,
        "<g clip-path=\"url(#clip-{index})\" opacity=\"{INK}\">"
    );
    for mark in &tile.marks {
        if let Mark::Wash(share) = mark {
            let _ = write!(
                out,
                "<path d=\"{d}\" fill=\"#000000\" opacity=\"{}\"/>",
                num(*share)
            );
        }
    }
    if !filled.is_empty() {
        let _ = write!(out, "<path d=\"{}\" fill=\"#000000\"/>", filled.trim_end());
    }
    if !stroked.is_empty() {
        let _ = write!(
            out,
            "<path d=\"{}\" fill=\"none\" stroke=\"#000000\" stroke-width=\"{}\" stroke-linecap=\"round\"/>",
            stroked.trim_end(),
            num(tile.line_width)
        );
    }
    out.push_str("</g>\n");
}

/// A circle as path data.
fn circle([x, y]: [f64; 2], r: f64) -> String {
    format!(
        "M{},{} a{},{} 0 1,0 {},0 a{},{} 0 1,0 {},0 ",
        num(x - r),
        num(y),
        num(r),
        num(r),
        num(2.0 * r),
        num(r),
        num(r),
        num(-2.0 * r)
    )
}

/// A polyline with no piece longer than `step`.
fn subdivide(points: &[[f64; 2]], step: f64) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let pieces = ((b[0] - a[0]).hypot(b[1] - a[1]) / step).ceil().max(1.0) as usize;
        for k in 0..pieces {
            let t = k as f64 / pieces as f64;
            out.push([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]);
        }
    }
    out.extend(points.last());
    out
}

/// Coordinates `(u, v)` that follow a layer's base, in drawing pixels: `u` along the base, `v`
/// away from it into the layer ([`Follow`] says how).
struct Frame {
    points: Vec<[f64; 2]>,
    /// `u` at each point.
    along: Vec<f64>,
    /// The unit direction `v` grows in at each point.
    normals: Vec<[f64; 2]>,
    /// How much compaction thinned the layer at each point: `v` shrinks by as much, so that
    /// the pattern is squeezed with the layer.
    squeeze: Vec<f64>,
}

impl Frame {
    /// The frame of a base polyline (left to right), the layer above it (`up`) or below and
    /// at most `reach` pixels from it, thinned by `squeeze` at each point.
    fn new(points: &[[f64; 2]], squeeze: &[f64], up: bool, follow: Follow, reach: f64) -> Frame {
        let side = if up { 1.0 } else { -1.0 };
        let n = points.len();
        let (mut along, mut normals) = (Vec::with_capacity(n), Vec::with_capacity(n));
        match follow {
            Follow::Shear => {
                for p in points {
                    along.push(p[0] - points[0][0]);
                    normals.push([0.0, -side]);
                }
            }
            Follow::Turn => {
                let mut u = 0.0;
                for k in 0..n {
                    if k > 0 {
                        u += (points[k][0] - points[k - 1][0])
                            .hypot(points[k][1] - points[k - 1][1]);
                    }
                    along.push(u);
                }
                // At each point, the normal of the chord over `window` either side: the sampled
                // base wobbles from column to column, the pattern should not; and normals
                // smoothed over the layer's thickness do not cross inside it (an offset of a
                // curve folds over itself beyond its radius of curvature, as under an
                // anticline's crest for a thick layer on the floor).
                let window = reach.max(SMOOTH_PX);
                let mut lo = 0;
                let mut hi = 0;
                for k in 0..n {
                    while along[k] - along[lo] > window {
                        lo += 1;
                    }
                    while hi + 1 < n && along[hi + 1] - along[k] <= window {
                        hi += 1;
                    }
                    let (a, b) = (points[lo], points[hi.max(k)]);
                    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                    let len = dx.hypot(dy);
                    normals.push(if len > 1e-9 {
                        [side * dy / len, -side * dx / len]
                    } else {
                        [0.0, -side]
                    });
                }
            }
        }
        Frame {
            points: points.to_vec(),
            along,
            normals,
            squeeze: squeeze.to_vec(),
        }
    }

    /// The base's length in `u`.
    fn length(&self) -> f64 {
        self.along.last().copied().unwrap_or(0.0)
    }

    /// The drawing point at `(u, v)`; beyond the base's ends it goes on straight.
    fn map(&self, u: f64, v: f64) -> [f64; 2] {
        let n = self.points.len();
        let k = self.along.partition_point(|a| *a < u).clamp(1, n - 1);
        let (a0, a1) = (self.along[k - 1], self.along[k]);
        let t = (u - a0) / (a1 - a0).max(1e-12);
        let lerp = |p: [f64; 2], q: [f64; 2]| [p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t];
        let p = lerp(self.points[k - 1], self.points[k]);
        let tc = t.clamp(0.0, 1.0);
        let (m0, m1) = (self.normals[k - 1], self.normals[k]);
        let m = [m0[0] + (m1[0] - m0[0]) * tc, m0[1] + (m1[1] - m0[1]) * tc];
        let len = m[0].hypot(m[1]).max(1e-12);
        let v = v * (self.squeeze[k - 1] + (self.squeeze[k] - self.squeeze[k - 1]) * tc);
        [p[0] + m[0] / len * v, p[1] + m[1] / len * v]
    }
}

/// The model's columns along the section, one sample per grid cell, and one at each end.
fn sample(model: &Model, sketched: Option<&Model>, section: &Section, rank: &Ranks) -> Vec<Sample> {
    let grid = &model.scene().grid;
    let [lx, ly, _] = grid.size_m;
    let [dx, dy] = grid.cell_size_m();
    let len = section.length_m();
    // The middles of cell-long pieces of the line (near the column centres it crosses), and
    // its ends.
    let n = ((len / dx.min(dy)).ceil() as usize).clamp(1, MAX_SAMPLES);
    let along = std::iter::once(0.0)
        .chain((0..n).map(|k| len * (k as f64 + 0.5) / n as f64))
        .chain(std::iter::once(len));
    along
        .map(|s| {
            let p = section.point(s);
            let q = [
                p[0].clamp(0.0, lx * (1.0 - 1e-9)),
                p[1].clamp(0.0, ly * (1.0 - 1e-9)),
            ];
            let column = model.column_at(q[0], q[1]).unwrap_or(&[]);
            // The column as sketched, when it has the same intervals (compaction changes
            // only their thicknesses).
            let plain = sketched.and_then(|m| m.column_at(q[0], q[1])).filter(|c| {
                c.len() == column.len() && c.iter().zip(column).all(|(a, b)| a.layer() == b.layer())
            });
            let mut layers: Vec<(Place, f64, f64)> = Vec::with_capacity(column.len());
            let mut squeeze = Vec::with_capacity(column.len());
            for (k, place, bottom, top) in rank.places(column) {
                let (bottom, top) = (f64::from(bottom), f64::from(top));
                layers.push((place, bottom, top));
                let plain_bottom = match (plain, k) {
                    (Some(c), k) if k > 0 => f64::from(c[k - 1].top),
                    (Some(_), _) => 0.0,
                    (None, _) => bottom,
                };
                let plain_top = plain.map_or(top, |c| f64::from(c[k].top));
                let sketched = plain_top - plain_bottom;
                squeeze.push(if sketched > 1e-6 {
                    ((top - bottom) / sketched).max(0.01)
                } else {
                    1.0
                });
            }
            Sample {
                s,
                layers,
                squeeze,
                top: column.last().map_or(0.0, |iv| f64::from(iv.top)),
            }
        })
        .collect()
}

/// The runs of samples a layer's path covers: where it is present, and one sample beyond
/// each end, where it pinches out.
fn runs(samples: &[Sample], place: Place) -> Vec<Vec<usize>> {
    let present: Vec<bool> = samples.iter().map(|s| s.span(place).2).collect();
    let n = samples.len();
    let covered =
        |i: usize| present[i] || (i > 0 && present[i - 1]) || (i + 1 < n && present[i + 1]);
    let mut out = Vec::new();
    let mut run = Vec::new();
    for i in 0..n {
        if covered(i) {
            run.push(i);
        } else if !run.is_empty() {
            out.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        out.push(run);
    }
    out.retain(|r| r.len() >= 2);
    out
}

/// The sea's paths: from the columns' tops up to the level, where they lie below it.
fn sea_paths(
    drawn: &SectionLayers,
    level: f64,
    px: &dyn Fn(f64) -> f64,
    py: &dyn Fn(f64) -> f64,
) -> Vec<String> {
    let mut out = Vec::new();
    let mut run: Vec<[f64; 2]> = Vec::new();
    let flush = |run: &mut Vec<[f64; 2]>, out: &mut Vec<String>| {
        if run.len() >= 2 {
            let mut d = String::new();
            for (k, [s, top]) in run.iter().enumerate() {
                let _ = write!(
                    d,
                    "{}{},{} ",
                    if k == 0 { 'M' } else { 'L' },
                    num(px(*s)),
                    num(py(*top))
                );
            }
            let _ = write!(
                d,
                "L{},{} L{},{} Z",
                num(px(run[run.len() - 1][0])),
                num(py(level)),
                num(px(run[0][0])),
                num(py(level))
            );
            out.push(d);
        }
        run.clear();
    };
    for (&s, &top) in drawn.s.iter().zip(&drawn.tops) {
        if top < level {
            run.push([s, top]);
        } else {
            flush(&mut run, &mut out);
        }
    }
    flush(&mut run, &mut out);
    out
}

/// Each fault's trace in the section: its surface where it cuts the layers older than it,
/// with the fault's name (or description) for a tooltip.
fn fault_lines(
    model: &Model,
    section: &Section,
    drawn: &SectionLayers,
    px: &dyn Fn(f64) -> f64,
    py: &dyn Fn(f64) -> f64,
) -> Vec<(String, String)> {
    let scene = model.scene();
    let mut out = Vec::new();
    for (index, event) in scene.events.iter().enumerate() {
        let EventKind::Fault(fault) = &event.kind else {
            continue;
        };
        let surface = FaultSurface::new(fault);
        if surface.is_inactive() {
            continue;
        }
        // The highest top of the layers older than the fault, at each sample.
        let mut older = vec![0.0f64; drawn.s.len()];
        for path in &drawn.paths {
            if scene.index_of(path.layer.event).is_some_and(|i| i < index) {
                for (k, [_, t]) in path.spans.iter().enumerate() {
                    older[path.first + k] = older[path.first + k].max(*t);
                }
            }
        }
        // Where the fault reaches the surface, the surface is the fault's scarp, and the
        // nearest column's top may lie below the fault by its slope over a cell: the cap is
        // the highest top of a sample and its neighbours, and within a tolerance of it the
        // line goes on.
        let cap: Vec<f64> = (0..older.len())
            .map(|k| {
                older[k.saturating_sub(1)..(k + 2).min(older.len())]
                    .iter()
                    .fold(0.0, |a, b| b.max(a))
            })
            .collect();
        let [dx, dy] = scene.grid.cell_size_m();
        let tolerance = (surface.max_slope() * dx.max(dy)).min(0.05 * scene.grid.size_m[2]);
        let points: Vec<(f64, f64, f64, f64)> = drawn
            .s
            .iter()
            .zip(&cap)
            .map(|(&s, &cap)| {
                let p = section.point(s);
                let (_, along) = surface.coordinates(p);
                let z = if surface.taper_at(along) > 0.0 {
                    surface.elevation(p)
                } else {
                    f64::NAN
                };
                (s, z, cap, 0.0)
            })
            .collect();
        // Pieces of the line within the tolerance, then trimmed where they rise above the
        // older layers.
        let mut pieces: Vec<Vec<[f64; 3]>> = Vec::new();
        let mut current: Vec<[f64; 3]> = Vec::new();
        for w in points.windows(2) {
            match clip_segment(w[0], w[1], tolerance) {
                Some((p, q)) => {
                    if current.last().is_none_or(|l| (l[0] - p[0]).abs() > 1e-9) {
                        pieces.push(std::mem::take(&mut current));
                        current.push(p);
                    }
                    current.push(q);
                }
                None => pieces.push(std::mem::take(&mut current)),
            }
        }
        pieces.push(current);
        let name = event
            .name
            .clone()
            .unwrap_or_else(|| event.kind.description().to_string());
        for mut piece in pieces {
            trim_above(&mut piece);
            piece.reverse();
            trim_above(&mut piece);
            if piece.len() >= 2 {
                out.push((
                    name.clone(),
                    polyline(piece.iter().map(|p| [px(p[0]), py(p[1])])),
                ));
            }
        }
    }
    out
}

/// Removes the end of a piece of fault line `[s, z, cap]` that lies above its cap, cutting
/// the last segment where it crosses the cap.
fn trim_above(piece: &mut Vec<[f64; 3]>) {
    while let [.., a, b] = piece[..] {
        if b[1] <= b[2] {
            return;
        }
        piece.pop();
        let (fa, fb) = (a[1] - a[2], b[1] - b[2]);
        if fa <= 0.0 {
            let t = fa / (fa - fb);
            piece.push([
                a[0] + (b[0] - a[0]) * t,
                a[1] + (b[1] - a[1]) * t,
                a[2] + (b[2] - a[2]) * t,
            ]);
            return;
        }
    }
}

/// The part of the segment from `a` to `b` (each `(s, z, cap, floor)`) where the fault lies
/// between the floor and the cap (plus `tolerance`), both linear along it, as `[s, z, cap]`.
fn clip_segment(
    a: (f64, f64, f64, f64),
    b: (f64, f64, f64, f64),
    tolerance: f64,
) -> Option<([f64; 3], [f64; 3])> {
    if !(a.1.is_finite() && b.1.is_finite()) {
        return None;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    // f(t) = f0 + (f1 - f0) t >= 0 for both z - floor and cap - z.
    for (f0, f1) in [
        (a.1 - a.3, b.1 - b.3),
        (a.2 + tolerance - a.1, b.2 + tolerance - b.1),
    ] {
        if f0 < 0.0 && f1 < 0.0 {
            return None;
        }
        if f0 < 0.0 {
            lo = lo.max(f0 / (f0 - f1));
        } else if f1 < 0.0 {
            hi = hi.min(f0 / (f0 - f1));
        }
    }
    if hi - lo <= 1e-9 {
        return None;
    }
    let at = |t: f64| {
        [
            a.0 + (b.0 - a.0) * t,
            a.1 + (b.1 - a.1) * t,
            a.2 + (b.2 - a.2) * t,
        ]
    };
    Some((at(lo), at(hi)))
}
fn polyline(points: impl Iterator<Item = [f64; 2]>) -> String {
    let mut d = String::new();
    for (k, [x, y]) in points.enumerate() {
        let _ = write!(
            d,
            "{}{},{} ",
            if k == 0 { 'M' } else { 'L' },
            num(x),
            num(y)
        );
    }
    d.trim_end().to_string()
}

fn pattern_id((code, scale): (u16, f64)) -> String {
    if scale == 1.0 {
        format!("fgdc-{code}")
    } else {
        format!("fgdc-{code}-x{}", num(scale).replace('.', "_"))
    }
}

/// A pattern tile as an SVG `<pattern>`, its ink at the renderer's strength.
fn write_pattern(out: &mut String, code: u16, scale: f64) {
    let Some(tile) = pattern::tile(code, scale) else {
        return;
    };
    let name = crate::material::PATTERNS
        .iter()
        .find(|(c, _)| *c == code)
        .map_or("", |(_, n)| n);
    let [w, h] = tile.size;
    let _ = writeln!(
        out,
        "<pattern id=\"{}\" patternUnits=\"userSpaceOnUse\" width=\"{}\" height=\"{}\"><title>FGDC {code} {name}</title><g opacity=\"{INK}\" fill=\"#000000\" stroke=\"#000000\" stroke-width=\"{}\">",
        pattern_id((code, scale)),
        num(w),
        num(h),
        num(tile.line_width)
    );
    for m in &tile.marks {
        let _ = match m {
            Mark::Dot { centre, radius } => writeln!(
                out,
                "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" stroke=\"none\"/>",
                num(centre[0]),
                num(centre[1]),
                num(*radius)
            ),
            Mark::Ring { centre, radius } => writeln!(
                out,
                "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"none\"/>",
                num(centre[0]),
                num(centre[1]),
                num(*radius)
            ),
            Mark::Square { centre, half } => writeln!(
                out,
                "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\"/>",
                num(centre[0] - half),
                num(centre[1] - half),
                num(2.0 * half),
                num(2.0 * half)
            ),
            Mark::Line(points) => writeln!(
                out,
                "<path d=\"{}\" fill=\"none\"/>",
                polyline(points.iter().copied())
            ),
            Mark::Wash(share) => writeln!(
                out,
                "<rect width=\"{}\" height=\"{}\" stroke=\"none\" opacity=\"{}\"/>",
                num(w),
                num(h),
                num(*share)
            ),
        };
    }
    out.push_str("</g></pattern>\n");
}

/// The elevation axis on the left, the distance along the section and the scale bar below.
fn write_axes(out: &mut String, options: &SvgOptions, page: &Page) {
    let (len, z_max, height, x0, y0, sz) = (
        page.length_m,
        page.z_max,
        page.height,
        page.x0,
        page.y0,
        page.sz,
    );
    let _ = writeln!(
        out,
        "<g id=\"axes\" inkscape:groupmode=\"layer\" inkscape:label=\"axes and scale\" {FONT} font-size=\"11\" fill=\"{LINE}\" stroke=\"{LINE}\" stroke-width=\"1\">"
    );
    let step = nice_step(z_max / 5.0);
    let mut z = 0.0;
    while z <= z_max + 1e-9 {
        let y = y0 + height - z * sz;
        let _ = writeln!(
            out,
            "<path d=\"M{},{} L{},{}\"/><text x=\"{}\" y=\"{}\" text-anchor=\"end\" stroke=\"none\">{} m</text>",
            num(x0 - 6.0),
            num(y),
            num(x0),
            num(y),
            num(x0 - 9.0),
            num(y + 4.0),
            num(z)
        );
        z += step;
    }
    let _ = writeln!(
        out,
        "<text x=\"{}\" y=\"{}\" stroke=\"none\" font-size=\"14\" font-weight=\"bold\">A</text><text x=\"{}\" y=\"{}\" stroke=\"none\" font-size=\"14\" font-weight=\"bold\" text-anchor=\"end\">A\u{2032}</text>",
        num(x0),
        num(y0 - 6.0),
        num(x0 + options.width_px),
        num(y0 - 6.0)
    );
    // The scale bar: a round length near a fifth of the section, in four alternating parts.
    let bar = nice_step(len / 5.0);
    let bar_px = bar * options.width_px / len;
    let by = y0 + height + 30.0;
    for k in 0..4 {
        let fill = if k % 2 == 0 { LINE } else { "#ffffff" };
        let _ = writeln!(
            out,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"6\" fill=\"{fill}\"/>",
            num(x0 + bar_px * f64::from(k) / 4.0),
            num(by),
            num(bar_px / 4.0)
        );
    }
    let _ = writeln!(
        out,
        "<text x=\"{}\" y=\"{}\" stroke=\"none\" text-anchor=\"middle\">0</text><text x=\"{}\" y=\"{}\" stroke=\"none\" text-anchor=\"middle\">{} m</text>",
        num(x0),
        num(by + 20.0),
        num(x0 + bar_px),
        num(by + 20.0),
        num(bar)
    );
    let note = if options.exaggeration == 1.0 {
        "no vertical exaggeration".to_string()
    } else {
        format!("vertical exaggeration \u{d7}{}", num(options.exaggeration))
    };
    let _ = writeln!(
        out,
        "<text x=\"{}\" y=\"{}\" stroke=\"none\" text-anchor=\"end\">{note}</text>\n</g>",
        num(x0 + options.width_px),
        num(by + 20.0)
    );
}

fn write_legend(
    out: &mut String,
    legend: &[legend::Entry],
    patterns: &[(u16, f64)],
    x: f64,
    y: f64,
) {
    let _ = writeln!(
        out,
        "<g id=\"legend\" inkscape:groupmode=\"layer\" inkscape:label=\"legend\" {FONT} font-size=\"12\" fill=\"{LINE}\">\n<text x=\"{}\" y=\"{}\" font-size=\"14\" font-weight=\"bold\">Legend</text>",
        num(x),
        num(y + 14.0)
    );
    for (k, e) in legend.iter().enumerate() {
        let top = y + 30.0 + ROW * k as f64;
        let rect = format!(
            "x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"",
            num(x),
            num(top),
            num(SWATCH[0]),
            num(SWATCH[1])
        );
        let _ = write!(out, "<rect {rect} fill=\"{}\"", e.color);
        if e.opacity < 1.0 {
            let _ = write!(out, " fill-opacity=\"{}\"", num(e.opacity));
        }
        out.push_str("/>");
        if patterns.contains(&e.pattern) {
            let _ = write!(
                out,
                "<rect {rect} fill=\"url(#{})\"/>",
                pattern_id(e.pattern)
            );
        }
        let _ = writeln!(
            out,
            "<rect {rect} fill=\"none\" stroke=\"{LINE}\" stroke-width=\"0.8\"/><text x=\"{}\" y=\"{}\">{} <tspan fill-opacity=\"0.65\">({})</tspan></text>",
            num(x + SWATCH[0] + 10.0),
            num(top + 14.5),
            escape(&e.name),
            e.lithology.name()
        );
    }
    out.push_str("</g>\n");
}

/// A round step (1, 2 or 5 times a power of ten) near `v`.
fn nice_step(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(v.log10().floor());
    let m = v / p;
    let k = if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    };
    k * p
}

/// `v` rounded up to a multiple of `step`.
fn round_up(v: f64, step: f64) -> f64 {
    (v / step).ceil() * step
}

/// A number with at most two decimals, without trailing zeros.
fn num(v: f64) -> String {
    let r = (v * 100.0).round() / 100.0;
    let r = if r == 0.0 { 0.0 } else { r };
    let mut s = format!("{r:.2}");
    while s.ends_with('0') {
        s.pop();
    }
    if s.ends_with('.') {
        s.pop();
    }
    s
}

/// Text for an XML attribute or element.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\t' && c != '\n' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// A name as the tail of an XML id: letters, digits, `-` and `_`.
fn xml_id(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::json::scene_from_json;

    const SCENE: &str = r##"{"geosketch": 1,
      "grid": {"columns": [40, 40], "size": [400.0, 400.0, 120.0]},
      "materials": [
        {"name": "lime", "color": "#9db8c8", "lithology": "limestone"},
        {"name": "shale", "color": "#6f7d62", "lithology": "shale"},
        {"name": "sand & grit", "color": "#d9b45e", "lithology": "sandstone"},
        {"name": "unused", "color": "#000000", "lithology": "coal"},
        {"name": "water", "color": "#3d7fd9", "opacity": 0.5, "lithology": "water"}],
      "events": [
        {"kind": "layer", "thickness": 30.0, "material": "lime"},
        {"kind": "layer", "thickness": 20.0, "material": "shale"},
        {"kind": "layer", "thickness": 20.0, "material": "sand & grit"},
        {"kind": "fault", "name": "Main <fault>", "trace": [[0, 200], [400, 200]],
         "profile": [[-400, 400], [400, -400]], "slip": [0.0, -30.0]},
        {"kind": "river", "path": [[105, 0], [105, 400]], "width": 60.0, "depth": 25.0,
         "fill": "water"}]}"##;

    fn model() -> Model {
        Model::new(scene_from_json(SCENE).unwrap()).unwrap()
    }

    fn across() -> Section {
        // West to east, across the river and the fault.
        Section {
            from: [0.0, 120.0],
            to: [400.0, 280.0],
        }
    }

    #[test]
    fn the_svg_parses_with_a_group_per_material_and_a_pattern_per_lithology() {
        let svg = section_svg(&model(), &across(), &SvgOptions::default()).unwrap();
        let doc = roxmltree::Document::parse(&svg).expect("well-formed XML");
        let ink = "http://www.inkscape.org/namespaces/inkscape";
        let layers: Vec<&str> = doc
            .descendants()
            .filter(|n| n.attribute((ink, "groupmode")) == Some("layer"))
            .filter_map(|n| n.attribute("id"))
            .filter(|id| id.starts_with("material-"))
            .collect();
        // lime, shale, sand, water; not the unused coal.
        assert_eq!(layers.len(), 4, "{layers:?}");
        // One tile per pattern, for the legend's swatches.
        let patterns: Vec<&str> = doc
            .descendants()
            .filter(|n| n.has_tag_name("pattern"))
            .filter_map(|n| n.attribute("id"))
            .collect();
        assert_eq!(patterns, ["fgdc-627", "fgdc-620", "fgdc-607"]);
        // Every reference names something defined.
        let ids: Vec<&str> = doc
            .descendants()
            .filter_map(|n| n.attribute("id"))
            .collect();
        for n in doc.descendants() {
            for a in n.attributes() {
                if let Some(rest) = a.value().strip_prefix("url(#") {
                    let id = rest.trim_end_matches(')');
                    assert!(ids.contains(&id), "{id} is not defined");
                }
            }
        }
        // The names came through escaped and back.
        let texts: String = doc.descendants().filter_map(|n| n.text()).collect();
        assert!(texts.contains("sand & grit") && texts.contains("Main <fault>"));
        // Without patterns, no pattern at all.
        let plain = SvgOptions {
            patterns: false,
            ..SvgOptions::default()
        };
        let svg = section_svg(&model(), &across(), &plain).unwrap();
        assert!(!svg.contains("<pattern"));
    }

    #[test]
    fn annotations_on_the_section_are_drawn_and_others_left_out() {
        use crate::annotation::{Annotation, AnnotationKind};
        let mut scene = scene_from_json(SCENE).unwrap();
        let section = across();
        let on = |s: f64, z: f64| {
            let [ux, uy] = section.direction();
            [section.from[0] + s * ux, section.from[1] + s * uy, z]
        };
        let mut arrow = Annotation::new(
            AnnotationKind::Arrow,
            vec![on(50.0, 60.0), on(120.0, 40.0), on(200.0, 30.0)],
        );
        arrow.text = "uplift <north>".into();
        // A label on the top far from the section is not in this figure.
        let mut away = Annotation::new(AnnotationKind::Label, vec![[50.0, 380.0, 40.0]]);
        away.text = "elsewhere".into();
        scene.annotations = vec![arrow, away];
        let svg = section_svg(
            &Model::new(scene).unwrap(),
            &section,
            &SvgOptions::default(),
        )
        .unwrap();
        let doc = roxmltree::Document::parse(&svg).expect("well-formed XML");
        let group = doc
            .descendants()
            .find(|n| n.attribute("id") == Some("annotations"))
            .expect("an annotations layer");
        let drawn: Vec<&str> = group.children().filter_map(|n| n.attribute("id")).collect();
        assert_eq!(drawn, ["annotation-0"]);
        let line = group
            .descendants()
            .find(|n| n.has_tag_name("polyline"))
            .and_then(|n| n.attribute("points"))
            .unwrap();
        assert_eq!(line.split(' ').count(), 3, "{line}");
        assert!(
            group.descendants().any(|n| n.has_tag_name("polygon")),
            "a head"
        );
        let text: Vec<&str> = group
            .descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text())
            .collect();
        assert_eq!(text, ["uplift <north>"]);
        assert!(!svg.contains("elsewhere"));
    }

    #[test]
    fn the_layers_tile_every_column_of_the_section() {
        let m = model();
        let drawn = section_layers(&m, &across());
        for (k, &top) in drawn.tops.iter().enumerate() {
            let mut spans: Vec<[f64; 2]> = drawn
                .paths
                .iter()
                .filter(|p| (p.first..p.first + p.spans.len()).contains(&k))
                .map(|p| p.spans[k - p.first])
                .filter(|[b, t]| t > b)
                .collect();
            spans.sort_by(|a, b| a[0].total_cmp(&b[0]));
            let mut z = 0.0;
            for [b, t] in spans {
                assert!(
                    (b - z).abs() < 1e-4,
                    "sample {k}: a gap or overlap at {z} m"
                );
                z = t;
            }
            assert!(
                (z - top).abs() < 1e-4,
                "sample {k}: the layers reach {z}, the top is {top}"
            );
        }
    }

    #[test]
    fn the_fault_is_drawn_where_it_cuts_the_older_layers() {
        let m = model();
        let svg = section_svg(&m, &across(), &SvgOptions::default()).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let faults = doc
            .descendants()
            .find(|n| n.attribute("id") == Some("faults"))
            .expect("a faults group");
        let paths: Vec<&str> = faults
            .descendants()
            .filter(|n| n.has_tag_name("path"))
            .filter_map(|n| n.attribute("d"))
            .collect();
        assert_eq!(paths.len(), 1, "one unbroken line: {paths:?}");
        let d = paths[0];
        // Back from pixels to metres: 1000 px for the section's length, and the section from
        // the floor to 80 m (above the highest ground, 70 m).
        let sx = 1000.0 / across().length_m();
        let height = 80.0 * sx;
        let points: Vec<[f64; 2]> = d
            .split_whitespace()
            .map(|p| {
                let (x, y) = p[1..].split_once(',').unwrap();
                let x: f64 = x.parse().unwrap();
                let y: f64 = y.parse().unwrap();
                [(x - MARGIN[0]) / sx, (MARGIN[1] + height - y) / sx]
            })
            .collect();
        let fault = match &m.scene().events[3].kind {
            EventKind::Fault(f) => FaultSurface::new(f),
            _ => unreachable!(),
        };
        let (lo, hi) = points
            .iter()
            .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[1]), a.1.max(p[1])));
        // From the floor up to the top of the faulted layers (70 m), and no higher.
        assert!(lo < 1.0 && (hi - 70.0).abs() < 2.5, "{lo}..{hi}");
        for [s, z] in points {
            let on = fault.elevation(across().point(s));
            assert!((on - z).abs() < 0.5, "({s}, {z}) is off the fault ({on})");
        }
    }

    /// The pieces of the stroked marks of a material's pattern in the middle 60 % of the
    /// section: (direction in degrees, with y up, -90 to 90; length), pixels.
    fn strokes(doc: &roxmltree::Document<'_>, group: &str) -> Vec<(f64, f64)> {
        let g = doc
            .descendants()
            .find(|n| n.attribute("id").is_some_and(|id| id.starts_with(group)))
            .expect("the material's group");
        let mut out = Vec::new();
        for path in g
            .descendants()
            .filter(|n| n.attribute("stroke") == Some("#000000"))
        {
            for sub in path
                .attribute("d")
                .unwrap()
                .split('M')
                .filter(|p| !p.trim().is_empty())
            {
                let points: Vec<[f64; 2]> = sub
                    .split_whitespace()
                    .filter(|t| t.contains(','))
                    .map(|t| {
                        let (x, y) = t.trim_start_matches('L').split_once(',').unwrap();
                        [x.parse().unwrap(), y.parse().unwrap()]
                    })
                    .collect();
                let (a, b) = (points[0], points[points.len() - 1]);
                let (dx, dy) = (b[0] - a[0], a[1] - b[1]);
                let mut angle = dy.atan2(dx).to_degrees();
                if angle > 90.0 {
                    angle -= 180.0;
                } else if angle <= -90.0 {
                    angle += 180.0;
                }
                let middle = 0.5 * (a[0] + b[0]) - MARGIN[0];
                if (200.0..800.0).contains(&middle) {
                    out.push((angle, dx.hypot(dy)));
                }
            }
        }
        out
    }

    /// How far each way of following a fold is from a conformal (angle-preserving) map, over
    /// a layer 40 px thick on a sine-folded base whose limbs dip up to 45 degrees: at a grid of
    /// points, the angle between the map's directions along and across the bedding (90
    /// degrees for a conformal map) and the ratio of its two stretches (1 for a conformal
    /// map; a turned frame stretches along the bedding by 1 / (1 - curvature * v), and the
    /// distance across it not at all).
    #[test]
    fn a_turned_frame_is_nearly_conformal_on_a_fold_and_a_sheared_one_is_not() {
        let wavelength = 400.0;
        // y grows down the page: the slope dy/dx = a k cos(kx) peaks at 1 (45 degrees).
        let k = std::f64::consts::TAU / wavelength;
        let a = 1.0 / k;
        let base: Vec<[f64; 2]> = (0..=800)
            .map(|i| {
                let x = f64::from(i);
                [x, 300.0 + a * (k * x).sin()]
            })
            .collect();
        let squeeze = vec![1.0; base.len()];
        let reach = 40.0;
        let measure = |follow: Follow| {
            let frame = Frame::new(&base, &squeeze, true, follow, reach);
            let (mut angles, mut stretches) = (Vec::new(), Vec::new());
            let h = 0.5;
            let mut u = 100.0;
            while u < frame.length() - 100.0 {
                for v in [5.0, 20.0, 35.0] {
                    let d = |du: f64, dv: f64| {
                        let p = frame.map(u + du, v + dv);
                        let q = frame.map(u - du, v - dv);
                        [(p[0] - q[0]) / (2.0 * h), (p[1] - q[1]) / (2.0 * h)]
                    };
                    let (eu, ev) = (d(h, 0.0), d(0.0, h));
                    let (lu, lv) = (eu[0].hypot(eu[1]), ev[0].hypot(ev[1]));
                    let cos = (eu[0] * ev[0] + eu[1] * ev[1]) / (lu * lv);
                    angles.push((cos.clamp(-1.0, 1.0).acos().to_degrees() - 90.0).abs());
                    // The singular values' ratio of the Jacobian [eu ev].
                    let det = (eu[0] * ev[1] - eu[1] * ev[0]).abs();
                    let sum = lu * lu + lv * lv;
                    let root = (sum * sum - 4.0 * det * det).max(0.0).sqrt();
                    stretches.push(((sum + root) / (sum - root).max(1e-12)).sqrt());
                }
                u += 7.0;
            }
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
            let most = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
            (
                mean(&angles),
                most(&angles),
                mean(&stretches),
                most(&stretches),
            )
        };
        let turn = measure(Follow::Turn);
        let shear = measure(Follow::Shear);
        eprintln!(
            "turned: angle off 90 degrees mean {:.2} most {:.2}, stretch ratio mean {:.3} most {:.3}",
            turn.0, turn.1, turn.2, turn.3
        );
        eprintln!(
            "sheared: angle off 90 degrees mean {:.2} most {:.2}, stretch ratio mean {:.3} most {:.3}",
            shear.0, shear.1, shear.2, shear.3
        );
        // Seen: turned 1.9 degrees off on average (5.4 at most), stretch ratio 1.17 on
        // average but 2.07 at the inner arc of the hinges (radius 64 px, the layer 40 px
        // thick: the turned frame's one distortion); sheared 31 degrees off on average (45
        // on the limbs), stretch ratio 1.93.
        assert!(turn.0 < 2.5 && turn.1 < 8.0, "{turn:?}");
        assert!(turn.2 < 1.25, "{turn:?}");
        assert!(
            shear.0 > 20.0 && shear.1 > 40.0 && shear.2 > 1.5,
            "{shear:?}"
        );
    }

    #[test]
    fn patterns_follow_a_dipping_layer_turned_or_sheared() {
        // Sand up to a horizon rising 40 m over 400 m, limestone 10 m thick on it: seen at an
        // exaggeration of 5, the limestone's base rises at 0.5 (26.6 degrees). Its bricks'
        // courses follow that dip; their joints stand square to the courses when the
        // pattern turns, and vertical when it shears. (Near the box's edges the columns
        // hold their values, and the base bends.)
        let scene = scene_from_json(
            r##"{"geosketch": 1,
              "grid": {"columns": [40, 40], "size": [400.0, 400.0, 120.0]},
              "materials": [
                {"name": "lime", "color": "#9db8c8", "lithology": "limestone"},
                {"name": "sand", "color": "#d9b45e", "lithology": "sandstone"},
                {"name": "upper", "color": "#9db8c8", "lithology": "limestone"}],
              "events": [
                {"kind": "layer", "thickness": 20.0, "material": "lime"},
                {"kind": "horizon", "rule": "deposit", "material": "sand",
                 "sections": [{"from": [0, 200], "to": [400, 200], "curve": [[0, 30], [400, 70]]}]},
                {"kind": "layer", "thickness": 10.0, "material": "upper"}]}"##,
        )
        .unwrap();
        let model = Model::new(scene).unwrap();
        let section = Section {
            from: [0.0, 200.0],
            to: [400.0, 200.0],
        };
        // The lowest limestone lies on the floor: its pattern follows its flat top.
        bricks_follow(
            &model,
            &section,
            5.0,
            "material-2-",
            0.5f64.atan(),
            "material-0-",
        );
    }

    /// On `section` at `exaggeration`, the bricks of group `leaning` run at `dip` (radians
    /// in the drawing), their joints square to them when the pattern turns and vertical when
    /// it shears, within a degree and two; those of group `flat` lie flat.
    fn bricks_follow(
        model: &Model,
        section: &Section,
        exaggeration: f64,
        leaning: &str,
        dip: f64,
        flat: &str,
    ) {
        let dip = dip.to_degrees();
        for (follow, joint) in [(Follow::Turn, dip - 90.0), (Follow::Shear, 90.0)] {
            let options = SvgOptions {
                exaggeration,
                follow,
                ..SvgOptions::default()
            };
            let svg = section_svg(model, section, &options).unwrap();
            let doc = roxmltree::Document::parse(&svg).unwrap();
            let marks = strokes(&doc, leaning);
            // Courses are long pieces, joints short ones (a brick is 18 by 8 pixels).
            let mean = |pieces: Vec<f64>| {
                assert!(pieces.len() > 20, "{follow:?}: {} pieces", pieces.len());
                pieces.iter().sum::<f64>() / pieces.len() as f64
            };
            let courses = mean(marks.iter().filter(|m| m.1 > 15.0).map(|m| m.0).collect());
            let joints = mean(
                marks
                    .iter()
                    .filter(|m| m.1 > 6.0 && m.1 < 12.0)
                    .map(|m| if m.0 < joint - 90.0 { m.0 + 180.0 } else { m.0 })
                    .collect(),
            );
            assert!(
                (courses - dip).abs() < 1.0,
                "{follow:?}: courses at {courses}, the dip is {dip}"
            );
            assert!(
                (joints - joint).abs() < 2.0,
                "{follow:?}: joints at {joints}, not {joint}"
            );
            let tilt = strokes(&doc, flat)
                .iter()
                .filter(|m| m.1 > 15.0)
                .map(|m| m.0.abs())
                .fold(0.0, f64::max);
            assert!(tilt < 0.5, "{follow:?}: {tilt}");
        }
    }

    /// The centres of the dots of a material's pattern, pixels.
    fn dots(doc: &roxmltree::Document<'_>, group: &str) -> Vec<[f64; 2]> {
        let g = doc
            .descendants()
            .find(|n| n.attribute("id").is_some_and(|id| id.starts_with(group)))
            .expect("the material's group");
        let mut out = Vec::new();
        for path in g
            .descendants()
            .filter(|n| n.attribute("fill") == Some("#000000") && n.attribute("stroke").is_none())
        {
            let d = path.attribute("d").unwrap();
            // Each dot is "M{x - r},{y} a{r},{r} ...".
            let tokens: Vec<&str> = d.split_whitespace().collect();
            for w in tokens.windows(2) {
                if let (Some(m), Some(a)) = (w[0].strip_prefix('M'), w[1].strip_prefix('a')) {
                    let (x, y) = m.split_once(',').unwrap();
                    let r: f64 = a.split_once(',').unwrap().0.parse().unwrap();
                    out.push([x.parse::<f64>().unwrap() + r, y.parse().unwrap()]);
                }
            }
        }
        out
    }

    /// The section's height in the drawing, from its clip.
    fn section_height(doc: &roxmltree::Document<'_>) -> f64 {
        doc.descendants()
            .find(|n| n.attribute("id") == Some("section-clip"))
            .and_then(|n| n.first_element_child())
            .and_then(|r| r.attribute("height"))
            .unwrap()
            .parse()
            .unwrap()
    }

    /// The distance of `v` from the nearest multiple of `period`.
    fn off_lattice(v: f64, period: f64) -> f64 {
        let r = v.rem_euclid(period);
        r.min(period - r)
    }

    #[test]
    fn a_channel_cuts_the_pattern_and_a_fault_offsets_it() {
        // Limestone 30 m, sand 20 m, shale 20 m; a river cuts 30 m deep at x = 100 (10 m into
        // the sand); a fault at x = 300 lifts the east side 4 m. At 2.5 px per metre the
        // sand's dots lie in rows 7 px apart, a row every 14 px the same.
        let scene = scene_from_json(
            r##"{"geosketch": 1,
              "grid": {"columns": [80, 80], "size": [400.0, 400.0, 100.0]},
              "materials": [
                {"name": "lime", "color": "#9db8c8", "lithology": "limestone"},
                {"name": "sand", "color": "#d9b45e", "lithology": "sandstone"},
                {"name": "shale", "color": "#6f7d62", "lithology": "shale"},
                {"name": "water", "color": "#3d7fd9", "opacity": 0.5, "lithology": "water"}],
              "events": [
                {"kind": "layer", "thickness": 30.0, "material": "lime"},
                {"kind": "layer", "thickness": 20.0, "material": "sand"},
                {"kind": "layer", "thickness": 20.0, "material": "shale"},
                {"kind": "river", "path": [[100, 0], [100, 400]], "width": 60.0, "depth": 30.0,
                 "fill": "water"},
                {"kind": "fault", "trace": [[300, 0], [300, 400]],
                 "profile": [[-400, 400], [400, -400]], "slip": [-4.0, 0.0]}]}"##,
        )
        .unwrap();
        let model = Model::new(scene).unwrap();
        let section = Section {
            from: [0.0, 200.0],
            to: [400.0, 200.0],
        };
        let scale = 1000.0 / 400.0;
        let y_of = |z: f64, height: f64| MARGIN[1] + height - z * scale;
        for follow in [Follow::Turn, Follow::Shear] {
            let options = SvgOptions {
                follow,
                ..SvgOptions::default()
            };
            let svg = section_svg(&model, &section, &options).unwrap();
            let doc = roxmltree::Document::parse(&svg).unwrap();
            let height = section_height(&doc);
            let x_of = |m: f64| MARGIN[0] + m * scale;
            let sand = dots(&doc, "material-1-");
            // Beside the channel and under it (40 to 160 m), west of the fault: the rows stand
            // at the same heights above the sand's base (30 m) as anywhere else. The channel
            // took the upper rows away; it did not squeeze the rest.
            let base_west = y_of(30.0, height);
            let near_channel: Vec<&[f64; 2]> = sand
                .iter()
                .filter(|p| (x_of(40.0)..x_of(160.0)).contains(&p[0]))
                .collect();
            let under: Vec<&&[f64; 2]> = near_channel
                .iter()
                .filter(|p| (x_of(95.0)..x_of(105.0)).contains(&p[0]))
                .collect();
            let beside: Vec<&&[f64; 2]> = near_channel
                .iter()
                .filter(|p| (x_of(40.0)..x_of(60.0)).contains(&p[0]))
                .collect();
            assert!(
                !under.is_empty() && under.len() < beside.len(),
                "{follow:?}: the channel removes dots"
            );
            for p in &near_channel {
                // Rows at 3.5 + 7 k px from the base.
                let off = off_lattice(base_west - p[1] - 3.5, 7.0);
                assert!(
                    off < 0.01,
                    "{follow:?}: a dot at {p:?} is {off} px off its row"
                );
            }
            // East of the fault the sand and its base rose 4 m (10 px): the rows rose with
            // them, a whole 10 px (not a multiple of the rows' 7 or 14 px). (The fault, at
            // 45 degrees, crosses the sand between 250 and 270 m.)
            let base_east = y_of(34.0, height);
            let west: Vec<&[f64; 2]> = sand
                .iter()
                .filter(|p| (x_of(150.0)..x_of(230.0)).contains(&p[0]))
                .collect();
            let east: Vec<&[f64; 2]> = sand
                .iter()
                .filter(|p| (x_of(340.0)..x_of(395.0)).contains(&p[0]))
                .collect();
            assert!(west.len() > 20 && east.len() > 20);
            for p in &west {
                let off = off_lattice(base_west - p[1] - 3.5, 7.0);
                assert!(
                    off < 0.01,
                    "{follow:?}: a dot at {p:?} west of the fault is {off} px off"
                );
            }
            for p in &east {
                let off = off_lattice(base_east - p[1] - 3.5, 7.0);
                assert!(
                    off < 0.01,
                    "{follow:?}: a dot at {p:?} east of the fault is {off} px off"
                );
            }
        }
    }

    #[test]
    fn compaction_squeezes_the_pattern_with_the_layer() {
        // Sand 40 m thick under 300 m of shale, compacted: its dots' rows, 7 px apart as
        // sketched (2.5 px per metre), come closer by the sand's compaction ratio, and still
        // stand on its base.
        let scene = scene_from_json(
            r##"{"geosketch": 1,
              "grid": {"columns": [40, 40], "size": [400.0, 400.0, 400.0]},
              "compaction": {"strength": 1.0, "mode": "irreversible"},
              "materials": [
                {"name": "mud", "color": "#a3927a", "lithology": "shale"},
                {"name": "sand", "color": "#d9b45e", "lithology": "sandstone"},
                {"name": "shale", "color": "#6f7d62", "lithology": "shale"}],
              "events": [
                {"kind": "layer", "thickness": 20.0, "material": "mud"},
                {"kind": "layer", "thickness": 40.0, "material": "sand"},
                {"kind": "layer", "thickness": 300.0, "material": "shale"}]}"##,
        )
        .unwrap();
        let model = Model::new(scene).unwrap();
        let column = model.column_at(200.0, 200.0).unwrap();
        let (base, top) = (f64::from(column[0].top), f64::from(column[1].top));
        let ratio = (top - base) / 40.0;
        assert!(ratio < 0.95, "the sand compacted: {ratio}");
        let section = Section {
            from: [0.0, 200.0],
            to: [400.0, 200.0],
        };
        for follow in [Follow::Turn, Follow::Shear] {
            let options = SvgOptions {
                follow,
                ..SvgOptions::default()
            };
            let svg = section_svg(&model, &section, &options).unwrap();
            let doc = roxmltree::Document::parse(&svg).unwrap();
            let height = section_height(&doc);
            let base_y = MARGIN[1] + height - base * 2.5;
            let middle = |p: &&[f64; 2]| (MARGIN[0] + 300.0..MARGIN[0] + 700.0).contains(&p[0]);
            let sand = dots(&doc, "material-1-");
            let rows: Vec<f64> = sand.iter().filter(middle).map(|p| base_y - p[1]).collect();
            assert!(rows.len() > 30, "{follow:?}: {} dots", rows.len());
            let (pitch, first) = (7.0 * ratio, 3.5 * ratio);
            for r in &rows {
                let off = off_lattice(r - first, pitch);
                assert!(
                    off < 0.02,
                    "{follow:?}: a dot {r} px over the base is {off} px off its row"
                );
            }
            // Rows at every pitch from the base to the top: as many as the squeezed spacing
            // fits into the compacted layer (the drawing keeps dots a little past the top for
            // the clip to cut).
            let thick = (top - base) * 2.5;
            let inside = rows.iter().filter(|r| **r < thick);
            let highest = inside.fold(0.0f64, |a, r| a.max(*r));
            let count = ((highest - first) / pitch).round() as usize + 1;
            assert_eq!(
                count,
                ((thick - first) / pitch).floor() as usize + 1,
                "{follow:?}"
            );
        }
    }

    /// A flat scene: limestone 20 m on the floor, then 60 m of `upper` (pattern given).
    fn flat_under_a_guide(lithology: &str, guide: &str) -> Model {
        let json = format!(
            r##"{{"geosketch": 1,
              "grid": {{"columns": [40, 40], "size": [400.0, 400.0, 120.0]}},
              "materials": [
                {{"name": "lime", "color": "#9db8c8", "lithology": "limestone"}},
                {{"name": "upper", "color": "#d9b45e", "lithology": "{lithology}"}}],
              "events": [
                {{"kind": "layer", "thickness": 20.0, "material": "lime"}},
                {{"kind": "layer", "thickness": 60.0, "material": "upper"}}],
              "guides": [{{"event": 1, "from": [0, 200], "to": [400, 200], "curves": {guide}}}]}}"##
        );
        Model::new(scene_from_json(&json).unwrap()).unwrap()
    }

    #[test]
    fn a_direction_guide_leans_the_bedding_of_a_flat_layer() {
        // A stroke rising 0.5 from s = 150 to 250 (26.6 degrees) on a flat limestone: its
        // bricks' courses lean with the stroke across the whole section, the joints square to
        // them when the pattern turns and vertical when it shears.
        let model = flat_under_a_guide("limestone", "[[[150, 40], [250, 90]]]");
        let section = Section {
            from: [0.0, 200.0],
            to: [400.0, 200.0],
        };
        // The limestone below has no guide: its courses stay flat.
        bricks_follow(
            &model,
            &section,
            1.0,
            "material-1-",
            0.5f64.atan(),
            "material-0-",
        );
    }

    #[test]
    fn two_guides_close_up_the_rows_where_they_converge() {
        // Sandstone between a flat bottom guide at 25 m and a top guide falling from 75 m to
        // 45 m: 50 m apart at s = 0, 20 m at s = 400. Each dot lies on its row (7 px apart as
        // drawn at s = 0) once its height over the bottom guide is divided by the guides' gap
        // there over 50 m.
        let model = flat_under_a_guide("sandstone", "[[[0, 75], [400, 45]], [[0, 25], [400, 25]]]");
        let section = Section {
            from: [0.0, 200.0],
            to: [400.0, 200.0],
        };
        for follow in [Follow::Turn, Follow::Shear] {
            let options = SvgOptions {
                follow,
                ..SvgOptions::default()
            };
            let svg = section_svg(&model, &section, &options).unwrap();
            let doc = roxmltree::Document::parse(&svg).unwrap();
            let base_y = MARGIN[1] + section_height(&doc) - 25.0 * 2.5;
            let sand = dots(&doc, "material-1-");
            let mut pitches = Vec::new();
            for p in sand.iter().filter(|p| p[0] > MARGIN[0] + 50.0) {
                let s = (p[0] - MARGIN[0]) / 2.5;
                let squeeze = (50.0 - 30.0 * s / 400.0) / 50.0;
                let v = (base_y - p[1]) / squeeze;
                let off = off_lattice(v - 3.5, 7.0);
                assert!(
                    off < 0.05,
                    "{follow:?}: a dot at s = {s} is {off} px off its row"
                );
                pitches.push(7.0 * squeeze);
            }
            assert!(sand.len() > 100, "{follow:?}: {} dots", sand.len());
            // Near the narrow end the rows are 0.4 of their spacing at the wide end apart.
            let tightest = pitches.iter().copied().fold(f64::INFINITY, f64::min);
            assert!(tightest < 0.45 * 7.0, "{tightest}");
        }
    }

    #[test]
    fn bad_sections_and_options_are_refused() {
        let m = model();
        let point = Section {
            from: [10.0, 10.0],
            to: [10.0, 10.0],
        };
        assert!(section_svg(&m, &point, &SvgOptions::default()).is_err());
        for bad in [f64::NAN, 0.0, 50.0] {
            let o = SvgOptions {
                exaggeration: bad,
                ..SvgOptions::default()
            };
            assert!(section_svg(&m, &across(), &o).is_err(), "{bad}");
        }
        let o = SvgOptions {
            width_px: f64::INFINITY,
            ..SvgOptions::default()
        };
        assert!(section_svg(&m, &across(), &o).is_err());
    }

    #[test]
    fn round_numbers() {
        assert_eq!(num(1.0), "1");
        assert_eq!(num(-0.001), "0");
        assert_eq!(num(2.345), "2.35");
        assert_eq!(num(10.5), "10.5");
        assert_eq!(nice_step(180.0), 200.0);
        assert_eq!(nice_step(0.07), 0.05);
        assert_eq!(nice_step(f64::NAN), 1.0);
    }
}
