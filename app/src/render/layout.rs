//! The renderer's GPU-facing structs: `#[repr(C)]`, `bytemuck::Pod`, padded to WGSL's
//! alignment, with a test that their sizes match the structs the shaders declare.

use bytemuck::{Pod, Zeroable};

/// The renderer's per-view uniform (`View` in `scene.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ViewUniform {
    /// Clip space to world, column-major.
    pub clip_to_world: [[f32; 4]; 4],
    /// Box size `[Lx, Ly, Lz, 0]`.
    pub box_size: [f32; 4],
    /// Columns along x and y.
    pub columns: [u32; 2],
    /// Layer styles (the sea is the last).
    pub layer_count: u32,
    /// Levels of the max-mip pyramid.
    pub mip_levels: u32,
    /// `[dx, dy, 1/dx, 1/dy]`.
    pub cell: [f32; 4],
    /// `[cut x, cut y, has x, has y]`.
    pub cut: [f32; 4],
    /// `[nx, ny, k, on]`: the section view removes the block where `nx x + ny y > k`.
    pub section: [f32; 4],
    /// `[sea level, visible, 0, 0]`.
    pub sea: [f32; 4],
    /// `[width, height, 1/width, 1/height]` of the render target.
    pub image: [f32; 4],
    /// Background, linear RGB.
    pub background: [f32; 4],
    /// Unit vector towards the light.
    pub light: [f32; 4],
    /// `[ambient, diffuse, separator line brightness, 0]`.
    pub shading: [f32; 4],
    /// `[footprint, orthographic, line width px, max steps]`.
    pub pixel: [f32; 4],
    /// `[metres per pattern pixel, pattern ink strength, patterns on the top (0/1), top
    /// coloured by height (0/1)]`.
    pub look: [f32; 4],
    /// Per pyramid level: offset, width, height, 0.
    pub mips: [[u32; 4]; 16],
}

/// The uniform of one bounds pass (`Pass` in `bounds.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct BoundsPass {
    /// The pyramid level written (mip_down).
    pub level: u32,
    /// Padding.
    pub _pad: [u32; 3],
    /// `[x0, y0, x1, y1]`, x1 and y1 exclusive.
    pub region: [u32; 4],
}

/// How one layer looks in a view (`LayerStyle` in `scene.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct LayerStyle {
    /// Linear RGB and opacity.
    pub color: [f32; 4],
    /// Stacking rank.
    pub slot: u32,
    /// Separator group (0: none).
    pub group: u32,
    /// [`STYLE_WATER`] and [`STYLE_VISIBLE`].
    pub flags: u32,
    /// Staircase: the layer exists where x <= this.
    pub stair_x: f32,
    /// Exploded view: raised by this much.
    pub offset: f32,
    /// FGDC rock pattern number, 0 for none.
    pub pattern: u32,
    /// Times the pattern's nominal size.
    pub pattern_scale: f32,
    /// Where its event's pattern guide is in the mips buffer ([`super::style::Styles::guides`]),
    /// 0 for none.
    pub guide: u32,
}

/// [`LayerStyle::flags`]: water, drawn translucent.
pub const STYLE_WATER: u32 = 1;
/// [`LayerStyle::flags`]: shown in this view.
pub const STYLE_VISIBLE: u32 = 2;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_match_the_shaders() {
        let size = |source: &str, name: &str| {
            geosketch_shaders::struct_size(source, name).unwrap_or_else(|e| panic!("{e}"))
        };
        assert_eq!(
            size(geosketch_shaders::RAYCAST, "View"),
            size_of::<ViewUniform>()
        );
        assert_eq!(
            size(geosketch_shaders::RAYCAST, "LayerStyle"),
            size_of::<LayerStyle>()
        );
        assert_eq!(
            size(geosketch_shaders::BOUNDS, "Pass"),
            size_of::<BoundsPass>()
        );
    }
}
