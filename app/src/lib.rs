//! # geosketch
//!
//! The app and its command line. This library holds what the binary and the benchmarks share:
//!
//! - [`render`]: the illustrative ray-casting renderer and its camera.
//! - [`engine`]: evaluation on the GPU engine, or on the CPU where the GPU engine cannot run.
//! - [`tools`]: the sketching state machine, pen samples in, scene edits out; [`pick`] finds
//!   where the pen lands on the block and [`navigate`] moves the camera.
//! - [`replay`]: recordings through the same tools.
//! - [`cli`]: the subcommands (`inspect`, `convert`, `render`, `replay`).

pub mod camera;
pub mod cli;
pub mod document;
pub mod engine;
pub mod navigate;
pub mod pick;
pub mod render;
pub mod replay;
pub mod session;
pub mod state;
pub mod tools;
pub mod ui;
pub mod window;
pub mod worker;
