//! The *Share* window: share the open scene (its address, pairing code and QR code, who is
//! connected), or join one shared by another device.

use egui::{RichText, Ui};

use crate::shell::App;
use crate::sync::live::{Invitation, Role};

use super::panels::big_button_ui;

/// The window, when open.
pub fn share_window(ctx: &egui::Context, app: &mut App) {
    if !app.share.open {
        return;
    }
    let mut open = true;
    egui::Window::new("Share")
        .open(&mut open)
        .collapsible(false)
        .resizable(false)
        .default_width(380.0)
        // Below the top bar, clear of its buttons, over the view.
        .default_pos(egui::pos2(140.0, 90.0))
        .show(ctx, |ui| share_ui(ui, app));
    if !open {
        app.share.open = false;
    }
}

fn share_ui(ui: &mut Ui, app: &mut App) {
    let ctx = ui.ctx().clone();
    match app.live.as_ref().map(|l| l.role.clone()) {
        None => idle_ui(ui, app, &ctx),
        Some(Role::Host {
            address,
            code,
            page,
        }) => {
            ui.label("Devices on this network join this scene with:");
            ui.add_space(4.0);
            ui.label(RichText::new(&code).size(34.0).strong().monospace());
            ui.label(RichText::new(&address).monospace());
            ui.add_space(6.0);
            let invitation = Invitation {
                url: address.clone(),
                code: code.clone(),
            };
            // With the browser app served beside it, the QR code opens the page that joins;
            // else it holds the invitation's text, to paste into Join.
            let text = match &page {
                Some(page) => {
                    ui.label("A tablet opens this page, which joins at once:");
                    let url = page.joining(&code);
                    ui.label(RichText::new(&url).monospace().small());
                    url
                }
                None => invitation.to_text(),
            };
            if let Some(texture) = qr_texture(ui.ctx(), app, &text) {
                ui.image((texture.id(), egui::vec2(180.0, 180.0)))
                    .on_hover_text(&text);
            }
            match page.as_ref().map(|p| (&p.url, &p.fingerprint)) {
                Some((url, Some(fingerprint))) => {
                    ui.label(
                        RichText::new(format!(
                            "A tablet's browser warns once about this machine's certificate. One that trusts this machine's authority ({url}{}) never does, offline too. Its SHA-256 fingerprint:",
                            crate::sync::live::AUTHORITY_PATH
                        ))
                        .weak(),
                    );
                    ui.label(RichText::new(fingerprint).monospace().small().weak());
                }
                Some((_, None)) => {
                    ui.label(
                        RichText::new(
                            "Browsers draw only on pages over HTTPS or from this machine itself: without its certificate, a tablet's page says so.",
                        )
                        .weak(),
                    );
                }
                None => {}
            }
            ui.add_space(6.0);
            devices_ui(ui, app);
            if big_button_ui(ui, "Stop sharing", false).clicked() {
                app.stop_live();
            }
        }
        Some(Role::Guest { url }) => {
            if app.share.waiting {
                ui.label(format!("Joining the scene shared at {url}…"));
            } else {
                ui.label(format!("Joined the scene shared at {url}."));
            }
            devices_ui(ui, app);
            if big_button_ui(ui, "Leave", false).clicked() {
                app.stop_live();
            }
        }
    }
    if let Some(e) = &app.share.error {
        ui.add_space(4.0);
        ui.colored_label(ui.visuals().error_fg_color, e);
    }
}

fn idle_ui(ui: &mut Ui, app: &mut App, ctx: &egui::Context) {
    #[cfg(not(target_arch = "wasm32"))]
    {
        ui.label(RichText::new("Share the open scene").strong());
        ui.label("Other devices on this network join it with a code; every edit reaches all.");
        if big_button_ui(ui, "Start sharing", false).clicked() {
            app.start_sharing(ctx);
        }
        ui.separator();
    }
    ui.label(RichText::new("Join a shared scene").strong());
    egui::Grid::new("join").num_columns(2).show(ui, |ui| {
        ui.label("Address");
        ui.add(
            egui::TextEdit::singleline(&mut app.share.address)
                .hint_text("192.168.1.20 or the invitation's text")
                .desired_width(230.0),
        );
        ui.end_row();
        ui.label("Code");
        ui.add(
            egui::TextEdit::singleline(&mut app.share.code)
                .hint_text("1234-5678")
                .desired_width(230.0),
        );
        ui.end_row();
    });
    if big_button_ui(ui, "Join", false).clicked() {
        app.join_shared(ctx);
    }
    #[cfg(target_arch = "wasm32")]
    {
        ui.label(
            RichText::new(
                "A page joins a scene a desktop shares: its Share window shows the address to open, or the code to type here.",
            )
            .weak(),
        );
        if crate::web::has_aside()
            && big_button_ui(ui, "Open the sketch from before joining", false).clicked()
        {
            match crate::web::take_aside() {
                Some(Ok(doc)) => app.open_document(doc),
                Some(Err(e)) => app.error(format!("The sketch kept aside could not be read: {e}")),
                None => {}
            }
        }
    }
}

fn devices_ui(ui: &mut Ui, app: &App) {
    let Some(live) = &app.live else {
        return;
    };
    let devices = live.devices();
    if !devices.is_empty() {
        ui.label(RichText::new("Connected").strong());
        for (i, d) in devices.iter().enumerate() {
            ui.label(if i == 0 {
                format!("• {d} (sharing)")
            } else {
                format!("• {d}")
            });
        }
    }
    if let Some(last) = live.log().last() {
        ui.label(RichText::new(last).weak());
    }
    ui.add_space(4.0);
}

/// The QR code of `text` as a texture, made once per text.
fn qr_texture(ctx: &egui::Context, app: &mut App, text: &str) -> Option<egui::TextureHandle> {
    if let Some((t, handle)) = &app.share.qr
        && t == text
    {
        return Some(handle.clone());
    }
    let code = qrcode::QrCode::new(text.as_bytes()).ok()?;
    let width = code.width();
    // A quiet zone of four modules, then each module 4 pixels.
    let (quiet, scale) = (4, 4);
    let side = (width + 2 * quiet) * scale;
    let colors = code.to_colors();
    let mut pixels = vec![egui::Color32::WHITE; side * side];
    for y in 0..width {
        for x in 0..width {
            if colors[y * width + x] == qrcode::Color::Dark {
                for dy in 0..scale {
                    let row = (y + quiet) * scale + dy;
                    let start = row * side + (x + quiet) * scale;
                    pixels[start..start + scale].fill(egui::Color32::BLACK);
                }
            }
        }
    }
    let image = egui::ColorImage::new([side, side], pixels);
    let handle = ctx.load_texture("share-qr", image, egui::TextureOptions::NEAREST);
    app.share.qr = Some((text.to_string(), handle.clone()));
    Some(handle)
}
