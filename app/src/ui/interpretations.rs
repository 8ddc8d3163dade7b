//! The interpretations of the scene (its alternatives: the thesis's "alternative
//! interpretations of a studied case"): fork the open one, open another, show one beside the
//! open one, rename and delete them.

use egui::{RichText, Ui, Vec2};
use geosketch_core::merge::ItemId;

use crate::shell::App;

use super::panels::{TARGET_PT, big_button_ui};

/// What the list is asking for: a name for a fork or a new name, or a confirmed delete.
#[derive(Clone, Debug, PartialEq)]
enum Asking {
    Fork(String),
    Rename(ItemId, String),
    Delete(ItemId),
}

/// The interpretations, at the top of the layers panel.
pub fn interpretations_ui(ui: &mut Ui, app: &mut App) {
    let list = app.editor.doc().alternatives();
    let open = list
        .iter()
        .find(|a| a.open)
        .map(|a| a.name.clone())
        .unwrap_or_default();
    let asking_id = egui::Id::unique("interpretations-asking");
    let mut asking: Option<Asking> = ui.data(|d| d.get_temp(asking_id));
    let mut switch = None;
    let title = if list.len() > 1 {
        format!("Interpretation: {open} (of {})", list.len())
    } else {
        format!("Interpretation: {open}")
    };
    egui::CollapsingHeader::new(RichText::new(title).strong())
        .id_salt("interpretations")
        .default_open(list.len() > 1)
        .show(ui, |ui| {
            for a in &list {
                ui.horizontal(|ui| {
                    let width = (ui.available_width() - if a.open { 0.0 } else { 150.0 }).max(80.0);
                    let name = ui
                        .add(
                            egui::Button::selectable(a.open, &a.name)
                                .min_size(Vec2::new(width, TARGET_PT)),
                        )
                        .on_hover_text(if a.open {
                            "Open: your edits go to this interpretation"
                        } else {
                            "Open this interpretation"
                        });
                    if name.clicked() && !a.open {
                        switch = Some(a.id);
                    }
                    if a.open {
                        return;
                    }
                    let beside = app.editor.beside == Some(a.id);
                    if big_button_ui(ui, "Beside", beside)
                        .on_hover_text("Show it beside the open one, with the same camera")
                        .clicked()
                    {
                        app.editor.set_beside(if beside { None } else { Some(a.id) });
                    }
                    if big_button_ui(ui, "Delete", false).clicked() {
                        asking = Some(Asking::Delete(a.id));
                    }
                });
            }
            ui.horizontal(|ui| {
                if big_button_ui(ui, "Fork...", false)
                    .on_hover_text(
                        "Keep the scene as it is as a new interpretation and go on in it; the open one stays as it is",
                    )
                    .clicked()
                {
                    asking = Some(Asking::Fork(fresh_name(&list)));
                }
                if big_button_ui(ui, "Rename...", false).clicked()
                    && let Some(a) = list.iter().find(|a| a.open)
                {
                    asking = Some(Asking::Rename(a.id, a.name.clone()));
                }
            });
            asking = asking.take().and_then(|a| ask_ui(ui, app, a, &list));
        });
    ui.data_mut(|d| match &asking {
        Some(a) => {
            d.insert_temp(asking_id, a.clone());
        }
        None => d.remove::<Asking>(asking_id),
    });
    if let Some(id) = switch {
        app.editor.switch_alternative(id);
    }
}

/// "Alternative 2", or the next number not taken.
fn fresh_name(list: &[geosketch_core::merge::Alternative]) -> String {
    (list.len() + 1..)
        .map(|n| format!("Alternative {n}"))
        .find(|n| !list.iter().any(|a| a.name == *n))
        .unwrap_or_default()
}

/// The question being asked; `None` once answered or cancelled.
fn ask_ui(
    ui: &mut Ui,
    app: &mut App,
    asking: Asking,
    list: &[geosketch_core::merge::Alternative],
) -> Option<Asking> {
    ui.separator();
    let (rename, mut name) = match asking {
        Asking::Fork(name) => (None, name),
        Asking::Rename(id, name) => (Some(id), name),
        Asking::Delete(id) => return delete_ui(ui, app, id, list),
    };
    ui.label(if rename.is_none() {
        "Name of the new interpretation:"
    } else {
        "New name:"
    });
    let edit = ui.add(egui::TextEdit::singleline(&mut name).desired_width(f32::INFINITY));
    let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
    let mut done = false;
    ui.horizontal(|ui| {
        let label = if rename.is_none() { "Fork" } else { "Rename" };
        if big_button_ui(ui, label, false).clicked() || enter {
            match rename {
                Some(id) => app.editor.rename_alternative(id, &name),
                None => app.editor.fork(&name),
            }
            done = true;
        }
        if big_button_ui(ui, "Cancel", false).clicked() {
            done = true;
        }
    });
    let asking = match rename {
        Some(id) => Asking::Rename(id, name),
        None => Asking::Fork(name),
    };
    (!done).then_some(asking)
}

/// Asks before deleting an interpretation.
fn delete_ui(
    ui: &mut Ui,
    app: &mut App,
    id: ItemId,
    list: &[geosketch_core::merge::Alternative],
) -> Option<Asking> {
    let name = list.iter().find(|a| a.id == id)?.name.clone();
    ui.label(format!(
        "Delete \"{name}\"? Every device the scene is shared with loses it too."
    ));
    let mut done = false;
    ui.horizontal(|ui| {
        if big_button_ui(ui, "Delete", false).clicked() {
            app.editor.delete_alternative(id);
            done = true;
        }
        if big_button_ui(ui, "Keep it", false).clicked() {
            done = true;
        }
    });
    (!done).then_some(Asking::Delete(id))
}
