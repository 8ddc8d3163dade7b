//! # geosketch
//!
//! The app and its command line. This library holds what the binary and the benchmarks share:
//!
//! - [`render`]: the illustrative ray-casting renderer and its camera.
//! - [`engine`]: evaluation on the GPU engine, or on the CPU where the GPU engine cannot run.
//! - [`cli`]: the subcommands (`inspect`, `convert`, `render`).

pub mod cli;
pub mod engine;
pub mod render;
