//! The scene's materials and its compaction, edited with the pen (under the legend): each
//! material's name, colour (swatches a fingertip wide, and a picker), opacity, lithology,
//! group and Athy compaction parameters (the Sclater and Christie defaults shown until set);
//! a new material; compaction on or off, its strength and its mode. Each change goes through
//! the document like every edit: one undo step (a slider dragged makes one), autosaved, and
//! refused with a message when the scene would be invalid (a name taken, say).

use egui::{Color32, RichText, Ui, vec2};
use geosketch_core::compaction::{Compaction, CompactionMode, default_athy};
use geosketch_core::material::{Lithology, Material, Rgb};
use geosketch_core::{MaterialId, Scene};

use crate::shell::App;
use crate::ui::panels::big_button_ui;

/// Colours a geologist reaches for first: sands, muds, carbonates, coal, salt, water, basement.
const SWATCHES: [[u8; 3]; 12] = [
    [0xe8, 0xd0, 0x8a],
    [0xc8, 0x9a, 0x4a],
    [0x9a, 0x6a, 0x3a],
    [0x8a, 0x7a, 0x62],
    [0x6a, 0x7a, 0x52],
    [0x7a, 0x82, 0x8a],
    [0x9a, 0xb8, 0xd0],
    [0x5a, 0x8a, 0xb0],
    [0xf2, 0xf0, 0xe6],
    [0x2a, 0x26, 0x22],
    [0xe0, 0xa8, 0xb8],
    [0xb0, 0x50, 0x40],
];

/// A swatch's size, points: large enough for a pen or a fingertip.
const SWATCH_PT: [f32; 2] = [36.0, 30.0];

/// Changes the scene through `f` as a step merged with the last one of the same label (a
/// slider being dragged).
fn edit_merged(app: &mut App, label: &str, f: impl FnOnce(&mut Scene)) {
    let mut scene = app.editor.scene().clone();
    f(&mut scene);
    app.editor.change_merged(label, scene);
}

/// The materials and the compaction.
pub fn materials_ui(ui: &mut Ui, app: &mut App) {
    // Sliders that leave room for their words in the side panel.
    ui.spacing_mut().slider_width = 140.0;
    ui.heading("Materials");
    let scene = app.editor.shared_scene();
    for (k, material) in scene.materials.iter().enumerate() {
        let id = MaterialId(k as u32);
        egui::CollapsingHeader::new(RichText::new(&material.name).strong())
            .id_salt(("material", k))
            .show(ui, |ui| material_ui(ui, app, id, material));
    }
    if big_button_ui(ui, "Add material", false)
        .on_hover_text("A new sandstone, in a colour no material has yet")
        .clicked()
    {
        let name = (scene.materials.len() + 1..)
            .map(|n| format!("material {n}"))
            .find(|n| !scene.materials.iter().any(|m| &m.name == n))
            .unwrap_or_default();
        let color = SWATCHES
            .into_iter()
            .find(|c| !scene.materials.iter().any(|m| m.color.0 == *c))
            .unwrap_or(SWATCHES[0]);
        app.editor.edit_scene("add material", |s| {
            s.materials
                .push(Material::new(&name, color, Lithology::Sandstone, 1.0));
        });
    }
    ui.separator();
    compaction_ui(ui, app, &scene);
}

/// A labelled line of text, `current` until edited; the draft is kept while it is typed, and
/// given back, trimmed, when the field is left (a tap elsewhere, Enter).
fn text_ui(
    ui: &mut Ui,
    salt: impl std::hash::Hash + std::fmt::Debug,
    label: &str,
    current: &str,
    hint: &str,
) -> Option<String> {
    let id = egui::Id::unique(salt);
    ui.horizontal(|ui| {
        let label = ui.label(label);
        let mut text: String = ui
            .data(|d| d.get_temp(id))
            .unwrap_or_else(|| current.to_string());
        let edit = ui
            .add(
                egui::TextEdit::singleline(&mut text)
                    .hint_text(hint)
                    .desired_width(170.0),
            )
            .labelled_by(label.id);
        if edit.changed() {
            ui.data_mut(|d| d.insert_temp(id, text.clone()));
        }
        edit.lost_focus().then(|| {
            ui.data_mut(|d| d.remove::<String>(id));
            text.trim().to_string()
        })
    })
    .inner
}

/// One material's properties.
fn material_ui(ui: &mut Ui, app: &mut App, id: MaterialId, m: &Material) {
    let k = id.0 as usize;
    if let Some(name) = text_ui(ui, ("material name", k), "Name", &m.name, "")
        && name != m.name
    {
        app.editor
            .edit_scene("rename material", |s| s.materials[k].name = name);
    }
    ui.label("Colour");
    ui.horizontal_wrapped(|ui| {
        ui.spacing_mut().item_spacing = vec2(4.0, 4.0);
        for c in SWATCHES {
            let fill = Color32::from_rgb(c[0], c[1], c[2]);
            let chosen = m.color.0 == c;
            let swatch = egui::Button::new("")
                .fill(fill)
                .stroke(egui::Stroke::new(
                    if chosen { 3.0 } else { 1.0 },
                    if chosen {
                        Color32::from_rgb(0x20, 0x40, 0x80)
                    } else {
                        Color32::from_gray(0x90)
                    },
                ))
                .min_size(vec2(SWATCH_PT[0], SWATCH_PT[1]));
            let hex = format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
            let r = ui.add(swatch).on_hover_text(&hex);
            r.widget_info(|| {
                egui::WidgetInfo::labeled(egui::Role::Button, true, format!("Colour {hex}"))
            });
            if r.clicked() && !chosen {
                app.editor
                    .edit_scene("colour", |s| s.materials[k].color = Rgb(c));
            }
        }
    });
    egui::CollapsingHeader::new("Any colour")
        .id_salt(("any colour", k))
        .show(ui, |ui| {
            let [r, g, b] = m.color.0;
            let mut c = Color32::from_rgb(r, g, b);
            if egui::color_picker::color_picker_color32(
                ui,
                &mut c,
                egui::color_picker::Alpha::Opaque,
            ) {
                edit_merged(app, "colour", |s| {
                    s.materials[k].color = Rgb([c.r(), c.g(), c.b()]);
                });
            }
        });
    let mut opacity = m.opacity;
    if ui
        .add(
            egui::Slider::new(&mut opacity, 0.0..=1.0)
                .text("opacity")
                .fixed_decimals(2),
        )
        .changed()
    {
        edit_merged(app, "opacity", |s| s.materials[k].opacity = opacity);
    }
    let mut lithology = m.lithology;
    let label = ui.label("Lithology");
    egui::ComboBox::from_id_salt(("lithology", k))
        .selected_text(lithology.name())
        .show_ui(ui, |ui| {
            for l in Lithology::ALL {
                ui.selectable_value(&mut lithology, l, l.name());
            }
        })
        .response
        .labelled_by(label.id);
    if lithology != m.lithology {
        app.editor
            .edit_scene("lithology", |s| s.materials[k].lithology = lithology);
    }
    let group = m.group.clone().unwrap_or_default();
    if let Some(g) = text_ui(
        ui,
        ("material group", k),
        "Group",
        &group,
        "none: lines between layers",
    ) && g != group
    {
        app.editor.edit_scene("group", |s| {
            s.materials[k].group = (!g.is_empty()).then_some(g);
        });
    }
    athy_ui(ui, app, k, m);
}

/// A material's Athy parameters: its lithology's (Sclater and Christie) until it has its own.
fn athy_ui(ui: &mut Ui, app: &mut App, k: usize, m: &Material) {
    let defaults = default_athy(m.lithology);
    let mut own = m.athy.is_some();
    let said = match defaults {
        Some([phi0, c]) => format!(
            "Compacts as {} does (Sclater and Christie): porosity {phi0:.2} at the surface, \
             falling by e^(-{c:.2} per km)",
            m.lithology.name()
        ),
        None => format!(
            "{} does not compact unless given its own",
            m.lithology.name()
        ),
    };
    if ui
        .checkbox(&mut own, "Its own compaction")
        .on_hover_text(said.clone())
        .changed()
    {
        let athy = own.then(|| defaults.unwrap_or([0.5, 0.3]));
        app.editor
            .edit_scene("compaction of material", |s| s.materials[k].athy = athy);
    }
    match m.athy {
        None => {
            ui.label(RichText::new(said).weak());
        }
        Some([mut phi0, mut c]) => {
            let label = ui.label("Porosity at the surface");
            let phi = ui
                .add(egui::Slider::new(&mut phi0, 0.0..=0.9).fixed_decimals(2))
                .labelled_by(label.id);
            let label = ui.label("Its fall, per km of burial");
            let fall = ui
                .add(egui::Slider::new(&mut c, 0.0..=2.0).fixed_decimals(2))
                .labelled_by(label.id);
            if phi.changed() || fall.changed() {
                edit_merged(app, "compaction of material", |s| {
                    s.materials[k].athy = Some([phi0, c]);
                });
            }
            if let Some([d0, dc]) = defaults {
                ui.label(
                    RichText::new(format!(
                        "Sclater and Christie for {}: {d0:.2}, {dc:.2} per km",
                        m.lithology.name()
                    ))
                    .weak(),
                );
            }
        }
    }
}

/// Compaction: on or off, its strength and whether it is permanent.
fn compaction_ui(ui: &mut Ui, app: &mut App, scene: &Scene) {
    ui.heading("Compaction");
    let mut on = scene.compaction.is_some();
    if ui
        .checkbox(&mut on, "Layers compact under burial")
        .on_hover_text("Each layer thins as the layers above it bury it (Athy's porosity law)")
        .changed()
    {
        let compaction = on.then_some(Compaction {
            strength: 1.0,
            mode: CompactionMode::Irreversible,
        });
        app.editor
            .edit_scene("compaction", |s| s.compaction = compaction);
    }
    let Some(c) = scene.compaction else {
        return;
    };
    let mut strength = c.strength;
    if ui
        .add(
            egui::Slider::new(&mut strength, 0.0..=3.0)
                .text("strength")
                .fixed_decimals(2),
        )
        .on_hover_text("1 is physical; above 1 the thinning is exaggerated, for teaching")
        .changed()
    {
        edit_merged(app, "compaction strength", |s| {
            if let Some(c) = &mut s.compaction {
                c.strength = strength;
            }
        });
    }
    ui.horizontal(|ui| {
        for (mode, name, hover) in [
            (
                CompactionMode::Irreversible,
                "Permanent",
                "The deepest burial a layer ever reached sets its thickness",
            ),
            (
                CompactionMode::Elastic,
                "Elastic",
                "The burial now sets it: a layer eroded free swells back",
            ),
        ] {
            if big_button_ui(ui, name, c.mode == mode)
                .on_hover_text(hover)
                .clicked()
                && c.mode != mode
            {
                app.editor.edit_scene("compaction mode", |s| {
                    if let Some(c) = &mut s.compaction {
                        c.mode = mode;
                    }
                });
            }
        }
    });
}
