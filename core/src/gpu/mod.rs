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

/// Runs `create` (pipelines, shader modules) inside a validation error scope and returns the
/// first validation error the device reported as [`crate::Error::Gpu`], naming `what`. The GPU
/// engine and the renderer create every pipeline through it, so that a device that cannot run
/// them is an error at creation rather than a lost device later.
///
/// In a browser the scope answers only once the page's thread has returned to the browser, so
/// it cannot be waited for there: `create` runs unchecked, and what the device refuses shows
/// as its uncaptured error (in the page's console) instead.
pub fn validated<T>(
    device: &wgpu::Device,
    what: &str,
    create: impl FnOnce() -> T,
) -> Result<T, crate::Error> {
    if cfg!(target_arch = "wasm32") {
        return Ok(create());
    }
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let made = create();
    match pollster::block_on(scope.pop()) {
        Some(e) => Err(crate::Error::Gpu(format!("{what} are invalid: {e}"))),
        None => Ok(made),
    }
}

/// The entries of a bind group whose bindings `0..` are one whole buffer each, in order.
pub fn buffer_entries<'a>(buffers: &[&'a wgpu::Buffer]) -> Vec<wgpu::BindGroupEntry<'a>> {
    buffers
        .iter()
        .enumerate()
        .map(|(k, b)| wgpu::BindGroupEntry {
            binding: k as u32,
            resource: b.as_entire_binding(),
        })
        .collect()
}
