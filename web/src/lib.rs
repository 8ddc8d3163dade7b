//! # geosketch-web
//!
//! The WebAssembly module of the browser app. Everything it runs is the `geosketch` crate's
//! (its `web` module is the entry point); this crate only makes the module the page loads.
//! Built by `web/build`; on other targets it is empty.

#[cfg(target_arch = "wasm32")]
pub use geosketch::web::start;
