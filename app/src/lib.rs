//! # geosketch
//!
//! The app and its command line. Its owners, each in a module of its own:
//!
//! - [`editor`]: the scene being edited and everything that edits it, headless: the document
//!   with its undo history, the sketching tools ([`editor::tools`]), picking
//!   ([`editor::pick`]), camera navigation ([`editor::navigate`]), selection, view options and
//!   the playback of recordings ([`editor::replay`] replays them without a window).
//! - [`frames`]: what the view shows: render requests to the [`worker`] thread, the frames it
//!   returns, PNG exports.
//! - [`shell`]: startup and crash recovery ([`session`]), autosave, dialogs, files, messages.
//! - [`ui`]: the egui screens over the shell; [`window`]: winit, the surface and egui-wgpu.
//! - [`render`]: the illustrative ray-casting renderer; [`camera`]: the camera the renderer,
//!   picking and navigation share; [`engine`]: evaluation on the GPU engine, or on the CPU
//!   where the GPU engine cannot run; [`section`]: the section view, face-on and orthographic;
//!   [`backdrop`]: photos of an outcrop behind a section, to trace over.
//! - [`cli`]: the subcommands (`inspect`, `convert`, `render`, `animate`, `replay`, `web`...);
//!   [`film`]: films of a scene's history; [`pages`]: the browser app served to the devices
//!   around.

pub mod backdrop;
pub mod base64;
pub mod camera;
#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
pub mod document;
pub mod editor;
pub mod engine;
pub mod film;
pub mod frames;
#[cfg(not(target_arch = "wasm32"))]
pub mod pages;
pub mod render;
pub mod section;
pub mod session;
pub mod shell;
pub mod sync;
pub mod synthetic;
#[cfg(not(target_arch = "wasm32"))]
pub mod tls;
pub mod ui;
#[cfg(target_arch = "wasm32")]
pub mod web;
#[cfg(not(target_arch = "wasm32"))]
pub mod window;
pub mod worker;
