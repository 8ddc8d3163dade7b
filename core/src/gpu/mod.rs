//! The GPU side of the model (feature `gpu`): evaluated columns in GPU buffers, filled either
//! by uploading a CPU [`crate::Model`] or by the [`GpuEngine`]'s compute shaders, which
//! evaluate only the dirty tiles with the CPU reference's semantics in `f32`.
//!
//! Both fill the same [`GpuColumns`], which the renderer reads: per column (in tile-major
//! order, see [`layout::column_slot`]) a first interval slot, a count, and the intervals as
//! `(top, layer key)`.

mod columns;
mod engine;
pub mod layout;

pub use columns::GpuColumns;
pub use engine::GpuEngine;
