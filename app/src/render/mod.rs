//! The illustrative renderer: ray casting through the evaluated columns on the GPU (Paper B
//! section B.3.2, Paper C section C.4.3), headless or for a window.
//!
//! A [`Renderer`] holds the pipelines. [`Renderer::prepare`] turns a scene, its evaluated
//! [`GpuColumns`] and the [`RenderSettings`] into a [`Drawing`] (layer styles, the max-mip
//! pyramid, render targets); [`Renderer::draw`] ray casts it; [`Renderer::read`] brings the
//! image back. [`Renderer::render`] does all three.

pub mod canvas;
pub mod layout;
pub mod legend;
pub mod overlay;
pub mod style;

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use self::layout::{BoundsPass, ViewUniform};
use anyhow::{Context as _, bail};
use geosketch_core::gpu::GpuColumns;
use geosketch_core::{Rgb, Scene};
use wgpu::util::DeviceExt as _;

use self::style::{StyleOptions, Styles, styles};
use crate::camera::{Camera, Preset, frame_position};
use crate::section::SectionView;

/// The background behind the block (sRGB).
pub const BACKGROUND: Rgb = Rgb([0xee, 0xf0, 0xf3]);

/// Width of separator lines, in output pixels.
pub const LINE_WIDTH_PX: f64 = 1.3;

/// Towards the light: from the south-south-west and above, so that the faces an oblique view
/// from the south-east shows are lit differently and the block reads as a solid.
pub const LIGHT: [f64; 3] = [-0.249_988, -0.599_970, 0.759_962];
/// Light every surface gets.
pub const AMBIENT: f64 = 0.42;
/// Light a surface facing the light gets on top of the ambient.
pub const DIFFUSE: f64 = 0.62;
/// Brightness of separator lines relative to the surface they are drawn on.
pub const LINE_BRIGHTNESS: f64 = 0.18;
/// How much a rock pattern's symbols darken the layer's colour (1: black).
pub const PATTERN_INK: f64 = 0.55;

/// The sRGB colour the renderer gives an opaque surface of `color` facing `normal`, away
/// from separator lines (for tests and tools that check images).
pub fn shaded(color: Rgb, normal: [f64; 3]) -> [u8; 3] {
    shaded_by(color, normal, LIGHT)
}

/// [`shaded`] under a light from `light` (the section view lights its face from the
/// viewer's side: [`SectionView::light`]).
pub fn shaded_by(color: Rgb, normal: [f64; 3], light: [f64; 3]) -> [u8; 3] {
    let n = glam::DVec3::from(normal).normalize();
    let k = AMBIENT + DIFFUSE * n.dot(glam::DVec3::from(light).normalize()).max(0.0);
    color.linear().map(|c| {
        let l = (f64::from(c) * k).clamp(0.0, 1.0);
        let s = if l <= 0.003_130_8 {
            l * 12.92
        } else {
            1.055 * l.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    })
}

/// The most traversal steps a ray may take (a safety net; rays need a few dozen).
const MAX_STEPS: u32 = 4096;

/// The side of the tiles a large image is drawn in, output pixels: with 4x supersampling a
/// tile's linear colour stays within every GPU's 4096-pixel textures.
pub const TILE_PX: u32 = 1024;

/// What to draw and how.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    /// Output width in pixels.
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
    /// Rays per pixel along each axis (2 gives 4 samples per pixel), averaged in linear light.
    pub supersample: u32,
    /// The camera.
    pub camera: Camera,
    /// A vertical cut at this x: the block east of it is removed (south-east of it when
    /// `cut_y` is set too).
    pub cut_x: Option<f64>,
    /// A vertical cut at this y: the block south of it is removed.
    pub cut_y: Option<f64>,
    /// The section view: when set, it replaces the camera and the cuts (the block on the
    /// viewer's side of the section is removed, the section seen face-on).
    pub section: Option<SectionView>,
    /// Time slider, exploded and staircase views.
    pub style: StyleOptions,
    /// When set, the camera is replaced by this preset, framing what the model contains
    /// (up to its highest point, not the box's nominal height).
    pub frame: Option<Preset>,
    /// Background colour.
    pub background: Rgb,
    /// Output pixels per pixel of the view the image stands for: lines and rock patterns
    /// are drawn this many times larger, so that an export larger than the screen looks
    /// like the screen. 1 for the view itself.
    pub ink_scale: f64,
}

impl RenderSettings {
    /// The camera, cuts, exploded gap, staircase and layers shown a story's frame sets, over
    /// these settings'.
    pub fn apply_story(&mut self, at: &geosketch_core::story::StoryFrame) {
        if let Some(c) = &at.camera {
            self.camera.take_key(c);
            self.frame = None;
        }
        if let Some(g) = at.exploded_gap_m {
            self.style.exploded_gap_m = g;
        }
        if let Some(x) = at.cut_x_m {
            self.cut_x = Some(x);
        }
        if let Some(y) = at.cut_y_m {
            self.cut_y = Some(y);
        }
        if let Some(s) = at.staircase {
            self.style.staircase = s;
        }
        if let Some(h) = &at.hidden {
            self.style.hidden_events = h.clone();
        }
        if let Some(n) = at.layers_shown {
            self.style.visible_events = Some(n);
        }
    }

    /// Settings for an image of `width` x `height` with the given camera and nothing else.
    pub fn new(width: u32, height: u32, camera: Camera) -> Self {
        Self {
            width,
            height,
            supersample: 2,
            camera,
            cut_x: None,
            cut_y: None,
            section: None,
            style: StyleOptions::default(),
            frame: None,
            background: BACKGROUND,
            ink_scale: 1.0,
        }
    }
}

/// How rays find their way to the block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Traversal {
    /// The max-mip pyramid (the renderer's method).
    MaxMip,
    /// Fixed steps of half a cell (the baseline the benchmark compares with).
    FixedStep,
}

/// Steps per ray of a drawn frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RayStats {
    /// Rays cast.
    pub rays: u64,
    /// Mean traversal steps (pyramid cells or fixed steps) per ray.
    pub mean_steps: f64,
    /// The most steps any ray took.
    pub max_steps: u32,
}

impl RayStats {
    /// The statistics of `rays` rays that took `steps` steps in all, `max_steps` at most.
    fn of_sums(steps: f64, max_steps: u32, rays: u64) -> RayStats {
        RayStats {
            rays,
            mean_steps: if rays > 0 { steps / rays as f64 } else { 0.0 },
            max_steps,
        }
    }
}

/// A rendered image, sRGB RGBA 8-bit, rows from the top.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The pixels.
    pub rgba: Vec<u8>,
    /// Traversal statistics.
    pub stats: RayStats,
}

impl Frame {
    /// The pixel at `(x, y)` (from the top left).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let k = ((y * self.width + x) * 4) as usize;
        [
            self.rgba[k],
            self.rgba[k + 1],
            self.rgba[k + 2],
            self.rgba[k + 3],
        ]
    }

    /// Writes the image as PNG (atomically).
    pub fn save_png(&self, path: &std::path::Path) -> anyhow::Result<()> {
        geosketch_core::file::write_atomic(path, &self.png()?)?;
        Ok(())
    }

    /// The image encoded as PNG.
    pub fn png(&self) -> anyhow::Result<Vec<u8>> {
        let mut bytes = Vec::new();
        image::write_buffer_with_format(
            &mut std::io::Cursor::new(&mut bytes),
            &self.rgba,
            self.width,
            self.height,
            image::ExtendedColorType::Rgba8,
            image::ImageFormat::Png,
        )
        .context("encoding the PNG")?;
        Ok(bytes)
    }
}

/// An image drawn tile by tile ([`Renderer::prepare_in_tiles`]), joined as the tiles come
/// back: by [`Renderer::render_in_tiles`] in one go, or by the browser one tile per frame.
#[derive(Debug)]
pub struct Tiles {
    width: u32,
    height: u32,
    rgba: Vec<u8>,
    tiles: Vec<[u32; 4]>,
    done: usize,
    rays: u64,
    steps: f64,
    max_steps: u32,
}

impl Tiles {
    /// The tiles of `drawing`, none drawn yet.
    pub fn of(drawing: &Drawing) -> Self {
        Self {
            width: drawing.settings.width,
            height: drawing.settings.height,
            rgba: Vec::new(),
            tiles: drawing.tiles(),
            done: 0,
            rays: 0,
            steps: 0.0,
            max_steps: 0,
        }
    }

    /// The next tile to draw, `[x, y, width, height]` in output pixels, if any is left.
    pub fn next(&self) -> Option<[u32; 4]> {
        self.tiles.get(self.done).copied()
    }

    /// Tiles drawn, and in all.
    pub fn progress(&self) -> (usize, usize) {
        (self.done, self.tiles.len())
    }

    /// Puts the image of the next tile in its place.
    pub fn place(&mut self, part: Frame) {
        let Some([x, y, w, h]) = self.next() else {
            return;
        };
        self.done += 1;
        self.rays += part.stats.rays;
        self.steps += part.stats.mean_steps * part.stats.rays as f64;
        self.max_steps = self.max_steps.max(part.stats.max_steps);
        if self.tiles.len() == 1 && [part.width, part.height] == [self.width, self.height] {
            self.rgba = part.rgba;
            return;
        }
        if self.rgba.is_empty() {
            self.rgba = vec![0u8; self.width as usize * self.height as usize * 4];
        }
        for row in 0..h as usize {
            let from = row * part.width as usize * 4;
            let to = ((y as usize + row) * self.width as usize + x as usize) * 4;
            self.rgba[to..to + w as usize * 4]
                .copy_from_slice(&part.rgba[from..from + w as usize * 4]);
        }
    }

    /// The whole image, once every tile is placed.
    pub fn finish(self) -> anyhow::Result<Frame> {
        anyhow::ensure!(
            self.done == self.tiles.len(),
            "{} of the image's {} tiles were drawn",
            self.done,
            self.tiles.len()
        );
        Ok(Frame {
            width: self.width,
            height: self.height,
            rgba: self.rgba,
            stats: RayStats::of_sums(self.steps, self.max_steps, self.rays),
        })
    }
}

/// The pipelines of the renderer.
#[derive(Debug)]
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    bounds_layout: wgpu::BindGroupLayout,
    pass_layout: wgpu::BindGroupLayout,
    ray_layout: wgpu::BindGroupLayout,
    resolve_layout: wgpu::BindGroupLayout,
    column_bounds: wgpu::ComputePipeline,
    quad_max: wgpu::ComputePipeline,
    mip_down: wgpu::ComputePipeline,
    raycast: wgpu::ComputePipeline,
    march: wgpu::ComputePipeline,
    resolve: wgpu::ComputePipeline,
    squeeze_layout: wgpu::BindGroupLayout,
    squeeze_pipeline: wgpu::ComputePipeline,
}

/// A scene prepared for drawing with particular settings.
#[derive(Debug)]
pub struct Drawing {
    uniform: ViewUniform,
    levels: Vec<[u32; 4]>,
    bounds_group: wgpu::BindGroup,
    ray_group: wgpu::BindGroup,
    resolve_group: wgpu::BindGroup,
    output: wgpu::Texture,
    stats: wgpu::Buffer,
    view_buffer: wgpu::Buffer,
    mip_buffer: wgpu::Buffer,
    grid: geosketch_core::Grid,
    settings: RenderSettings,
    sea_level_m: Option<f64>,
    /// The output pixels drawn at once (the whole image unless it is drawn in tiles).
    tile: [u32; 2],
}

impl Drawing {
    /// The settings the view was prepared with.
    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// The sea level shown, if any.
    pub fn sea_level_m(&self) -> Option<f64> {
        self.sea_level_m
    }

    /// The image's tiles, each `[x, y, width, height]` in output pixels, row by row; one
    /// tile covering the whole image unless it was prepared in tiles.
    pub fn tiles(&self) -> Vec<[u32; 4]> {
        let (w, h) = (self.settings.width, self.settings.height);
        let [tw, th] = self.tile;
        let mut tiles = Vec::new();
        for y in (0..h).step_by(th as usize) {
            for x in (0..w).step_by(tw as usize) {
                tiles.push([x, y, tw.min(w - x), th.min(h - y)]);
            }
        }
        tiles
    }

    /// The view uniform of a tile `[x, y, width, height]` (output pixels): the whole
    /// image's camera narrowed to the tile, pixel for pixel. Rays are cast for the tile's
    /// pixels only (an edge tile is smaller than the images drawn into).
    fn tile_uniform(&self, tile: [u32; 4]) -> ViewUniform {
        let mut uniform = self.uniform;
        let [w, h] = [self.settings.width, self.settings.height].map(f64::from);
        let [ox, oy, tw, th] = tile.map(f64::from);
        // The tile's normalised device coordinates to the image's.
        let narrow = glam::DMat4::from_cols(
            glam::DVec4::new(tw / w, 0.0, 0.0, 0.0),
            glam::DVec4::new(0.0, th / h, 0.0, 0.0),
            glam::DVec4::Z,
            glam::DVec4::new(
                (2.0 * ox + tw) / w - 1.0,
                1.0 - (2.0 * oy + th) / h,
                0.0,
                1.0,
            ),
        );
        let whole =
            glam::DMat4::from_cols_array_2d(&self.uniform.clip_to_world.map(|c| c.map(f64::from)));
        uniform.clip_to_world = (whole * narrow).as_mat4().to_cols_array_2d();
        let factor = self.uniform.image[0] / self.settings.width as f32;
        let [sw, sh] = [tile[2], tile[3]].map(|t| t as f32 * factor);
        uniform.image = [sw, sh, 1.0 / sw, 1.0 / sh];
        uniform
    }

    /// The matrix from world coordinates to clip space of this view.
    pub fn world_to_clip(&self) -> glam::DMat4 {
        glam::DMat4::from_cols_array_2d(&self.uniform.clip_to_world.map(|c| c.map(f64::from)))
            .inverse()
    }

    /// Where a world point appears in the image, in pixels from the top left (`None` behind
    /// the camera or outside the image).
    pub fn project(&self, world: [f64; 3]) -> Option<[f64; 2]> {
        let (w, h) = (
            f64::from(self.settings.width),
            f64::from(self.settings.height),
        );
        let ([u, v], depth) = frame_position(&self.world_to_clip(), world)?;
        let p = [u * w, v * h];
        (p[0] >= 0.0 && p[0] < w && p[1] >= 0.0 && p[1] < h && (0.0..=1.0).contains(&depth))
            .then_some(p)
    }
}

/// The buffers a [`Drawing`] binds.
struct SceneBuffers {
    view: wgpu::Buffer,
    starts: wgpu::Buffer,
    counts: wgpu::Buffer,
    intervals: wgpu::Buffer,
    uid_first: wgpu::Buffer,
    styles: wgpu::Buffer,
    bounds: wgpu::Buffer,
    mips: wgpu::Buffer,
}

/// The images a [`Drawing`] writes.
struct Targets {
    hdr: wgpu::Texture,
    output: wgpu::Texture,
    stats: wgpu::Buffer,
}

/// The bind groups of a [`Drawing`]'s passes.
struct BindGroups {
    bounds: wgpu::BindGroup,
    ray: wgpu::BindGroup,
    resolve: wgpu::BindGroup,
}

/// Metres per pattern pixel: patterns keep their size on the screen, a pattern pixel being
/// an output pixel where the camera looks (at its target in perspective). Metres across the
/// view: heights take the vertical exaggeration on top. Times the ink scale.
fn pattern_unit_m(settings: &RenderSettings, camera: &Camera, size_m: [f64; 3]) -> f64 {
    let h = f64::from(settings.height.max(1));
    let aspect = f64::from(settings.width) / h;
    ink_scale(settings)
        * match (&settings.section, camera.projection) {
            (Some(view), _) => {
                view.metres_per_pixel(aspect, size_m, settings.height) * view.exaggeration
            }
            (None, crate::camera::Projection::Perspective { fov_y_deg }) => {
                2.0 * camera.distance_m * (fov_y_deg.to_radians() / 2.0).tan() / h
            }
            (None, crate::camera::Projection::Orthographic { height_m }) => height_m / h,
        }
}

/// [`RenderSettings::ink_scale`], 1 unless it is a positive number (at most 64).
fn ink_scale(settings: &RenderSettings) -> f64 {
    if settings.ink_scale.is_finite() && settings.ink_scale > 0.0 {
        settings.ink_scale.min(64.0)
    } else {
        1.0
    }
}

/// The view uniform for `settings`: the camera's matrix, the box and its grid, the cuts, the
/// sea, the image, the lighting and the pyramid's levels.
fn view_uniform(
    scene: &Scene,
    table: &Styles,
    levels: &[[u32; 4]],
    settings: &RenderSettings,
    factor: u32,
) -> ViewUniform {
    let grid = scene.grid;
    let (w, h) = (settings.width * factor, settings.height * factor);
    let mut mips = [[0u32; 4]; 16];
    for (k, l) in levels.iter().enumerate() {
        mips[k] = *l;
    }
    let aspect = f64::from(settings.width) / f64::from(settings.height);
    let [lx, ly, lz] = grid.size_m;
    let [dx, dy] = grid.cell_size_m();
    let bg = settings.background.linear();
    let flag = |on: bool| f32::from(u8::from(on));
    let pattern_unit_m = pattern_unit_m(settings, &settings.camera, grid.size_m);
    // The pixel footprint is in metres across the view, as the exaggerated world is seen.
    let (clip_to_world, footprint, light, section, exaggeration) = match &settings.section {
        None => (
            settings.camera.box_clip_to_world(aspect, grid.size_m),
            settings.camera.pixel_footprint(h),
            glam::DVec3::from(LIGHT).normalize(),
            [0.0; 4],
            settings.camera.exaggeration(),
        ),
        Some(view) => {
            let [nx, ny] = view.viewer_side();
            let [fx, fy] = view.section.from;
            (
                view.clip_to_world(aspect, grid.size_m),
                view.metres_per_pixel(aspect, grid.size_m, h) * view.exaggeration,
                glam::DVec3::from(view.light()).normalize(),
                [nx as f32, ny as f32, (nx * fx + ny * fy) as f32, 1.0],
                view.exaggeration,
            )
        }
    };
    ViewUniform {
        clip_to_world: clip_to_world.as_mat4().to_cols_array_2d(),
        box_size: [lx as f32, ly as f32, lz as f32, exaggeration as f32],
        columns: grid.columns,
        layer_count: table.styles.len() as u32,
        mip_levels: levels.len() as u32,
        cell: [dx as f32, dy as f32, (1.0 / dx) as f32, (1.0 / dy) as f32],
        cut: [
            settings.cut_x.unwrap_or(0.0) as f32,
            settings.cut_y.unwrap_or(0.0) as f32,
            flag(settings.cut_x.is_some()),
            flag(settings.cut_y.is_some()),
        ],
        section,
        sea: [
            table.sea_level_m.unwrap_or(0.0) as f32,
            flag(table.sea_level_m.is_some()),
            0.0,
            0.0,
        ],
        image: [w as f32, h as f32, 1.0 / w as f32, 1.0 / h as f32],
        background: [bg[0], bg[1], bg[2], 1.0],
        light: [light.x as f32, light.y as f32, light.z as f32, 0.0],
        shading: [
            AMBIENT as f32,
            DIFFUSE as f32,
            LINE_BRIGHTNESS as f32,
            flag(settings.style.patterns_turn),
        ],
        pixel: [
            footprint as f32,
            flag(settings.camera.is_orthographic() || settings.section.is_some()),
            (LINE_WIDTH_PX * ink_scale(settings) * f64::from(factor)) as f32,
            MAX_STEPS as f32,
        ],
        look: [
            pattern_unit_m as f32,
            PATTERN_INK as f32,
            flag(settings.style.patterns_on_top),
            flag(settings.style.height_colours),
        ],
        mips,
    }
}

fn buffer_entry(binding: u32, ty: wgpu::BufferBindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn storage(read_only: bool) -> wgpu::BufferBindingType {
    wgpu::BufferBindingType::Storage { read_only }
}

/// The pyramid levels above quads of `columns`: `[offset, width, height, 0]`, down to 1 x 1.
fn pyramid(columns: [u32; 2]) -> Vec<[u32; 4]> {
    let (mut w, mut h) = (columns[0] + 1, columns[1] + 1);
    let mut offset = 0;
    let mut levels = vec![[offset, w, h, 0]];
    while w > 1 || h > 1 {
        offset += w * h;
        w = w.div_ceil(2);
        h = h.div_ceil(2);
        levels.push([offset, w, h, 0]);
    }
    levels
}

impl Renderer {
    /// Creates the pipelines, inside a validation error scope: a device that cannot run them
    /// is an error here.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> anyhow::Result<Renderer> {
        Ok(geosketch_core::gpu::validated(
            device,
            "the render pipelines",
            || {
                let uniform = wgpu::BufferBindingType::Uniform;
                let scene_entries = |bound_read_only: bool| {
                    vec![
                        buffer_entry(0, uniform),
                        buffer_entry(1, storage(true)),
                        buffer_entry(2, storage(true)),
                        buffer_entry(3, storage(true)),
                        buffer_entry(4, storage(true)),
                        buffer_entry(5, storage(true)),
                        buffer_entry(6, storage(bound_read_only)),
                        buffer_entry(7, storage(bound_read_only)),
                    ]
                };
                let bounds_layout =
                    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some("bounds"),
                        entries: &scene_entries(false),
                    });
                let pass_layout =
                    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some("bounds pass"),
                        entries: &[buffer_entry(0, uniform)],
                    });
                let mut ray_entries = scene_entries(true);
                ray_entries.push(wgpu::BindGroupLayoutEntry {
                    binding: 8,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::StorageTexture {
                        access: wgpu::StorageTextureAccess::WriteOnly,
                        format: wgpu::TextureFormat::Rgba16Float,
                        view_dimension: wgpu::TextureViewDimension::D2,
                    },
                    count: None,
                });
                ray_entries.push(buffer_entry(9, storage(false)));
                let ray_layout =
                    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some("raycast"),
                        entries: &ray_entries,
                    });
                let resolve_layout =
                    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some("resolve"),
                        entries: &[
                            buffer_entry(0, uniform),
                            wgpu::BindGroupLayoutEntry {
                                binding: 1,
                                visibility: wgpu::ShaderStages::COMPUTE,
                                ty: wgpu::BindingType::Texture {
                                    sample_type: wgpu::TextureSampleType::Float {
                                        filterable: false,
                                    },
                                    view_dimension: wgpu::TextureViewDimension::D2,
                                    multisampled: false,
                                },
                                count: None,
                            },
                            wgpu::BindGroupLayoutEntry {
                                binding: 2,
                                visibility: wgpu::ShaderStages::COMPUTE,
                                ty: wgpu::BindingType::StorageTexture {
                                    access: wgpu::StorageTextureAccess::WriteOnly,
                                    format: wgpu::TextureFormat::Rgba8Unorm,
                                    view_dimension: wgpu::TextureViewDimension::D2,
                                },
                                count: None,
                            },
                        ],
                    });
                let module = |label: &str, source: &'static str| {
                    device.create_shader_module(wgpu::ShaderModuleDescriptor {
                        label: Some(label),
                        source: wgpu::ShaderSource::Wgsl(source.into()),
                    })
                };
                let bounds_module = module("bounds.wgsl", geosketch_shaders::BOUNDS);
                let ray_module = module("raycast.wgsl", geosketch_shaders::RAYCAST);
                let resolve_module = module("resolve.wgsl", geosketch_shaders::RESOLVE);
                let squeeze_module = module("squeeze.wgsl", geosketch_shaders::SQUEEZE);
                let mut squeeze_entries = vec![buffer_entry(0, uniform)];
                squeeze_entries.extend((1..7).map(|b| buffer_entry(b, storage(true))));
                squeeze_entries.push(buffer_entry(7, storage(false)));
                let squeeze_layout =
                    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some("squeeze"),
                        entries: &squeeze_entries,
                    });
                let pipeline = |label: &str,
                                layouts: &[Option<&wgpu::BindGroupLayout>],
                                m: &wgpu::ShaderModule,
                                entry: &str| {
                    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                        label: Some(label),
                        bind_group_layouts: layouts,
                        immediate_size: 0,
                    });
                    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                        label: Some(label),
                        layout: Some(&layout),
                        module: m,
                        entry_point: Some(entry),
                        compilation_options: Default::default(),
                        cache: None,
                    })
                };
                let bounds_layouts = [Some(&bounds_layout), Some(&pass_layout)];
                Renderer {
                    column_bounds: pipeline(
                        "column bounds",
                        &bounds_layouts,
                        &bounds_module,
                        "column_bounds",
                    ),
                    quad_max: pipeline("quad max", &bounds_layouts, &bounds_module, "quad_max"),
                    mip_down: pipeline("mip down", &bounds_layouts, &bounds_module, "mip_down"),
                    raycast: pipeline("raycast", &[Some(&ray_layout)], &ray_module, "raycast"),
                    march: pipeline("march", &[Some(&ray_layout)], &ray_module, "march"),
                    resolve: pipeline(
                        "resolve",
                        &[Some(&resolve_layout)],
                        &resolve_module,
                        "resolve",
                    ),
                    squeeze_pipeline: pipeline(
                        "squeeze",
                        &[Some(&squeeze_layout)],
                        &squeeze_module,
                        "squeeze",
                    ),
                    squeeze_layout,
                    device: device.clone(),
                    queue: queue.clone(),
                    bounds_layout,
                    pass_layout,
                    ray_layout,
                    resolve_layout,
                }
            },
        )?)
    }

    /// Prepares `scene` (evaluated into `columns`) for drawing with `settings`, building the
    /// whole max-mip pyramid. A preset framing ([`RenderSettings::frame`]) is applied by
    /// [`Renderer::frame_model`], which reads the model's height back from the GPU.
    pub fn prepare(
        &self,
        scene: &Scene,
        columns: &GpuColumns,
        settings: &RenderSettings,
    ) -> anyhow::Result<Drawing> {
        self.prepare_in_tiles(scene, columns, settings, u32::MAX)
    }

    /// [`Renderer::prepare`] for an image drawn `tile` output pixels a side at a time at
    /// most (see [`Renderer::render_in_tiles`]), so that an image far larger than the GPU's
    /// largest texture can be drawn.
    pub fn prepare_in_tiles(
        &self,
        scene: &Scene,
        columns: &GpuColumns,
        settings: &RenderSettings,
        tile: u32,
    ) -> anyhow::Result<Drawing> {
        self.prepare_with(scene, columns, None, settings, tile)
    }

    /// [`Renderer::prepare_in_tiles`] for a compacted scene, with `sketched`, its columns
    /// evaluated without compaction: the rock patterns are drawn in each interval's sketched
    /// thickness, so that compaction compresses them with the layers (thesis figure 3.3).
    pub fn prepare_compacted(
        &self,
        scene: &Scene,
        columns: &GpuColumns,
        sketched: &GpuColumns,
        settings: &RenderSettings,
        tile: u32,
    ) -> anyhow::Result<Drawing> {
        if sketched.grid() != &scene.grid {
            bail!("the sketched columns were evaluated for another grid");
        }
        self.prepare_with(scene, columns, Some(sketched), settings, tile)
    }

    fn prepare_with(
        &self,
        scene: &Scene,
        columns: &GpuColumns,
        sketched: Option<&GpuColumns>,
        settings: &RenderSettings,
        tile: u32,
    ) -> anyhow::Result<Drawing> {
        let tile = [
            settings.width.min(tile.max(1)),
            settings.height.min(tile.max(1)),
        ];
        let factor = self.check_sizes(scene, columns, settings, tile)?;
        let mut table = styles(scene, &settings.style);
        let levels = pyramid(scene.grid.columns);
        let mut uniform = view_uniform(scene, &table, &levels, settings, factor);
        // The squeezes follow the pyramid in its buffer.
        let squeeze_at = sketched.map(|_| levels[levels.len() - 1][0] + 1);
        let slots = (columns.intervals().size() / 8) as u32;
        uniform.mips[0][3] = squeeze_at.unwrap_or(0);
        let squeeze_slots = squeeze_at.map_or(0, |_| slots);
        // The pattern guides follow the squeezes; the styles learn where.
        let guides_at = levels[levels.len() - 1][0] + 1 + squeeze_slots;
        for st in &mut table.styles {
            if st.guide != 0 {
                st.guide += guides_at - 1;
            }
        }
        let buffers = self.scene_buffers(
            scene,
            columns,
            &table,
            &levels,
            &uniform,
            squeeze_slots + table.guides.len() as u32,
        );
        if let (Some(sketched), Some(offset)) = (sketched, squeeze_at) {
            self.squeeze(&scene.grid, columns, sketched, &buffers.mips, offset);
        }
        if !table.guides.is_empty() {
            self.queue.write_buffer(
                &buffers.mips,
                u64::from(guides_at) * 4,
                bytemuck::cast_slice(&table.guides),
            );
        }
        let targets = self.targets(tile, factor);
        let groups = self.bind_groups(&buffers, &targets, factor);
        let drawing = Drawing {
            uniform,
            levels,
            bounds_group: groups.bounds,
            ray_group: groups.ray,
            resolve_group: groups.resolve,
            output: targets.output,
            stats: targets.stats,
            view_buffer: buffers.view,
            mip_buffer: buffers.mips,
            grid: scene.grid,
            settings: settings.clone(),
            sea_level_m: table.sea_level_m,
            tile,
        };
        if drawing.tile != [settings.width, settings.height] {
            self.write_first_tile(&drawing);
        }
        self.rebuild_bounds(
            &drawing,
            [0, 0, scene.grid.columns[0], scene.grid.columns[1]],
        );
        Ok(drawing)
    }

    /// The supersampling factor, once a tile of the image fits this GPU and the columns fit
    /// the scene.
    fn check_sizes(
        &self,
        scene: &Scene,
        columns: &GpuColumns,
        settings: &RenderSettings,
        tile: [u32; 2],
    ) -> anyhow::Result<u32> {
        if settings.width == 0 || settings.height == 0 {
            bail!("the image size must not be 0");
        }
        let limit = self.device.limits().max_texture_dimension_2d;
        let factor = settings.supersample.clamp(1, 4);
        let (w, h) = (tile[0] * factor, tile[1] * factor);
        if w > limit || h > limit {
            bail!(
                "{} x {} with {factor}x supersampling exceeds this GPU's largest image ({limit} pixels a side)",
                tile[0],
                tile[1]
            );
        }
        if columns.grid() != &scene.grid {
            bail!("the columns were evaluated for another grid");
        }
        Ok(factor)
    }

    /// The buffers the passes read: the view uniform, the evaluated columns, the layer
    /// styles, the column bounds and the max-mip pyramid, followed in its buffer by
    /// `extra_slots` values (the squeezes and the pattern guides).
    fn scene_buffers(
        &self,
        scene: &Scene,
        columns: &GpuColumns,
        table: &Styles,
        levels: &[[u32; 4]],
        uniform: &ViewUniform,
        extra_slots: u32,
    ) -> SceneBuffers {
        let device = &self.device;
        let init = |label: &str, contents: &[u8], usage: wgpu::BufferUsages| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        let storage = |label: &str, size: u64, usage: wgpu::BufferUsages| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::STORAGE | usage,
                mapped_at_creation: false,
            })
        };
        let last = levels[levels.len() - 1];
        SceneBuffers {
            view: init(
                "view",
                bytemuck::bytes_of(uniform),
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            ),
            starts: columns.starts().clone(),
            counts: columns.counts().clone(),
            intervals: columns.intervals().clone(),
            uid_first: init(
                "uid first",
                bytemuck::cast_slice(&table.uid_first),
                wgpu::BufferUsages::STORAGE,
            ),
            styles: init(
                "styles",
                bytemuck::cast_slice(&table.styles),
                wgpu::BufferUsages::STORAGE,
            ),
            bounds: storage(
                "column bounds",
                (scene.grid.column_count() * 4) as u64,
                wgpu::BufferUsages::empty(),
            ),
            mips: storage(
                "max mips",
                (u64::from(last[0]) + 1 + u64::from(extra_slots)) * 4,
                wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            ),
        }
    }

    /// The images the passes write: the supersampled linear colour, the output and the ray
    /// statistics.
    fn targets(&self, tile: [u32; 2], factor: u32) -> Targets {
        let device = &self.device;
        let texture = |label: &str, size: [u32; 2], format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: size[0],
                    height: size[1],
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let (w, h) = (tile[0] * factor, tile[1] * factor);
        Targets {
            hdr: texture(
                "linear colour",
                [w, h],
                wgpu::TextureFormat::Rgba16Float,
                wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING,
            ),
            output: texture(
                "image",
                tile,
                wgpu::TextureFormat::Rgba8Unorm,
                wgpu::TextureUsages::STORAGE_BINDING
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::TEXTURE_BINDING,
            ),
            stats: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ray stats"),
                size: 16,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
        }
    }

    /// The bind groups of the three passes (bounds, ray casting, resolve).
    fn bind_groups(&self, buffers: &SceneBuffers, targets: &Targets, factor: u32) -> BindGroups {
        let device = &self.device;
        let scene_buffers = [
            &buffers.view,
            &buffers.starts,
            &buffers.counts,
            &buffers.intervals,
            &buffers.uid_first,
            &buffers.styles,
            &buffers.bounds,
            &buffers.mips,
        ];
        let entries = geosketch_core::gpu::buffer_entries(&scene_buffers);
        let bounds = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("bounds"),
            layout: &self.bounds_layout,
            entries: &entries,
        });
        let hdr_view = targets.hdr.create_view(&Default::default());
        let mut ray_entries = entries.clone();
        ray_entries.push(wgpu::BindGroupEntry {
            binding: 8,
            resource: wgpu::BindingResource::TextureView(&hdr_view),
        });
        ray_entries.push(wgpu::BindGroupEntry {
            binding: 9,
            resource: targets.stats.as_entire_binding(),
        });
        let ray = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("raycast"),
            layout: &self.ray_layout,
            entries: &ray_entries,
        });
        let resolve_uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("resolve"),
            contents: bytemuck::cast_slice(&[factor, 0u32, 0, 0]),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let output_view = targets.output.create_view(&Default::default());
        let resolve = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("resolve"),
            layout: &self.resolve_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: resolve_uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&hdr_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&output_view),
                },
            ],
        });
        BindGroups {
            bounds,
            ray,
            resolve,
        }
    }

    /// Applies the preset framing the drawing's settings ask for ([`RenderSettings::frame`]):
    /// reads the model's highest point back (the pyramid's top cell) and puts the camera at
    /// the preset for the box up to that height. Nothing happens without a preset.
    pub fn frame_model(&self, drawing: &mut Drawing) -> anyhow::Result<()> {
        let Some(preset) = drawing.settings.frame else {
            return Ok(());
        };
        if drawing.settings.section.is_some() {
            return Ok(());
        }
        let grid = drawing.grid;
        let [lx, ly, lz] = grid.size_m;
        let top_offset = u64::from(drawing.levels[drawing.levels.len() - 1][0]) * 4;
        let top = f64::from(self.read_f32(&drawing.mip_buffer, top_offset)?);
        let height = top.clamp(lz * 0.05, lz.max(top));
        let settings = &drawing.settings;
        let aspect = f64::from(settings.width) / f64::from(settings.height);
        let h = settings.height * settings.supersample.clamp(1, 4);
        let camera = Camera::preset_exaggerated(
            preset,
            [lx, ly, height],
            aspect,
            settings.camera.exaggeration(),
        );
        let clip_to_world = camera.box_clip_to_world(aspect, grid.size_m);
        drawing.uniform.clip_to_world = clip_to_world.as_mat4().to_cols_array_2d();
        drawing.uniform.pixel[0] = camera.pixel_footprint(h) as f32;
        drawing.uniform.look[0] = pattern_unit_m(settings, &camera, grid.size_m) as f32;
        drawing.uniform.pixel[1] = f32::from(u8::from(camera.is_orthographic()));
        drawing.settings.camera = camera;
        self.write_first_tile(drawing);
        Ok(())
    }

    /// Writes each interval's compaction squeeze into `out` from `offset` on (squeeze.wgsl).
    fn squeeze(
        &self,
        grid: &geosketch_core::Grid,
        columns: &GpuColumns,
        sketched: &GpuColumns,
        out: &wgpu::Buffer,
        offset: u32,
    ) {
        let n = grid.column_count() as u32;
        let info = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("squeeze"),
                contents: bytemuck::cast_slice(&[n, offset, 0, 0]),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let buffers = [
            &info,
            columns.starts(),
            columns.counts(),
            columns.intervals(),
            sketched.starts(),
            sketched.counts(),
            sketched.intervals(),
            out,
        ];
        let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("squeeze"),
            layout: &self.squeeze_layout,
            entries: &geosketch_core::gpu::buffer_entries(&buffers),
        });
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("squeeze"),
            });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("squeeze"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.squeeze_pipeline);
            pass.set_bind_group(0, &group, &[]);
            pass.dispatch_workgroups(n.div_ceil(256), 1, 1);
        }
        self.queue.submit([encoder.finish()]);
    }

    /// Gives the view buffer the uniform of the drawing's first tile (of the whole image when
    /// it is one tile), the one [`Renderer::draw`] draws.
    fn write_first_tile(&self, drawing: &Drawing) {
        let uniform = drawing.tile_uniform(drawing.tiles()[0]);
        self.queue
            .write_buffer(&drawing.view_buffer, 0, bytemuck::bytes_of(&uniform));
    }

    /// Reads one `f32` from a buffer.
    fn read_f32(&self, buffer: &wgpu::Buffer, offset: u64) -> anyhow::Result<f32> {
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("read-back"),
            size: 4,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = self.device.create_command_encoder(&Default::default());
        encoder.copy_buffer_to_buffer(buffer, offset, &staging, 0, 4);
        self.queue.submit([encoder.finish()]);
        staging.slice(..).map_async(wgpu::MapMode::Read, |_| {});
        self.wait()?;
        let data = staging
            .slice(..)
            .get_mapped_range()
            .context("reading the model's height")?;
        Ok(bytemuck::pod_read_unaligned(&data[..4]))
    }

    /// Rebuilds the max-mip pyramid over a rectangle of columns `[x0, y0, x1, y1)` (after an
    /// edit, the dirty tiles' rectangle), and the levels above it.
    pub fn rebuild_bounds(&self, view: &Drawing, region: [u32; 4]) {
        let [nx, ny] = view.uniform.columns;
        let [x0, y0, x1, y1] = [
            region[0].min(nx),
            region[1].min(ny),
            region[2].min(nx),
            region[3].min(ny),
        ];
        if x0 >= x1 || y0 >= y1 {
            return;
        }
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("bounds"),
            });
        // Quad qi touches columns qi - 1 and qi, so columns x0..x1 reach quads x0..x1 + 1.
        let mut passes: Vec<(u32, [u32; 4], &wgpu::ComputePipeline)> = vec![
            (0, [x0, y0, x1, y1], &self.column_bounds),
            (0, [x0, y0, x1 + 1, y1 + 1], &self.quad_max),
        ];
        let (mut a0, mut b0, mut a1, mut b1) = (x0, y0, x1 + 1, y1 + 1);
        for level in 1..view.levels.len() as u32 {
            a0 /= 2;
            b0 /= 2;
            a1 = a1.div_ceil(2);
            b1 = b1.div_ceil(2);
            passes.push((level, [a0, b0, a1, b1], &self.mip_down));
        }
        let groups: Vec<wgpu::BindGroup> = passes
            .iter()
            .map(|(level, r, _)| {
                let pass = BoundsPass {
                    level: *level,
                    _pad: [0; 3],
                    region: *r,
                };
                let buffer = self
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("bounds pass"),
                        contents: bytemuck::bytes_of(&pass),
                        usage: wgpu::BufferUsages::UNIFORM,
                    });
                self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("bounds pass"),
                    layout: &self.pass_layout,
                    entries: &[wgpu::BindGroupEntry {
                        binding: 0,
                        resource: buffer.as_entire_binding(),
                    }],
                })
            })
            .collect();
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("bounds"),
                timestamp_writes: None,
            });
            pass.set_bind_group(0, &view.bounds_group, &[]);
            for ((_, r, pipeline), group) in passes.iter().zip(&groups) {
                pass.set_pipeline(pipeline);
                pass.set_bind_group(1, group, &[]);
                pass.dispatch_workgroups((r[2] - r[0]).div_ceil(8), (r[3] - r[1]).div_ceil(8), 1);
            }
        }
        self.queue.submit([encoder.finish()]);
    }

    /// Ray casts the view and resolves it into the output image (on the GPU; see
    /// [`Renderer::read`]). A view prepared in tiles draws the tile last chosen by
    /// [`Renderer::render_in_tiles`] (the first tile before that).
    pub fn draw(&self, view: &Drawing, traversal: Traversal) {
        self.queue.write_buffer(&view.stats, 0, &[0u8; 16]);
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("draw"),
            });
        let [w, h] = [view.uniform.image[0] as u32, view.uniform.image[1] as u32];
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("raycast"),
                timestamp_writes: None,
            });
            pass.set_pipeline(match traversal {
                Traversal::MaxMip => &self.raycast,
                Traversal::FixedStep => &self.march,
            });
            pass.set_bind_group(0, &view.ray_group, &[]);
            pass.dispatch_workgroups(w.div_ceil(8), h.div_ceil(8), 1);
            pass.set_pipeline(&self.resolve);
            pass.set_bind_group(0, &view.resolve_group, &[]);
            pass.dispatch_workgroups(view.tile[0].div_ceil(8), view.tile[1].div_ceil(8), 1);
        }
        self.queue.submit([encoder.finish()]);
    }

    /// Waits for the GPU to finish what was submitted.
    pub fn wait(&self) -> anyhow::Result<()> {
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: Some(geosketch_platform::GPU_TIMEOUT),
            })
            .map(|_| ())
            .context("waiting for the GPU")
    }

    /// Reads the drawn image and its ray statistics back.
    /// (A view prepared in tiles reads its current tile.)
    pub fn read(&self, view: &Drawing) -> anyhow::Result<Frame> {
        let reading = self.start_read(view);
        self.wait()?;
        reading.finish()
    }

    /// Starts copying the drawn image and its statistics back: [`Reading::finish`] once
    /// [`Reading::ready`] (the browser cannot wait for the GPU, so it polls).
    pub fn start_read(&self, view: &Drawing) -> Reading {
        let [width, height] = view.tile;
        let row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let pixels = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("image read-back"),
            size: u64::from(row) * u64::from(height),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let stats = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("stats read-back"),
            size: 16,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("read-back"),
            });
        encoder.copy_texture_to_buffer(
            view.output.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &pixels,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: None,
                },
            },
            view.output.size(),
        );
        encoder.copy_buffer_to_buffer(&view.stats, 0, &stats, 0, 16);
        self.queue.submit([encoder.finish()]);
        let mapped = Arc::new(AtomicUsize::new(0));
        for b in [&pixels, &stats] {
            let mapped = Arc::clone(&mapped);
            b.slice(..).map_async(wgpu::MapMode::Read, move |result| {
                // A failed mapping counts too: `finish` then says so.
                let _ = result;
                mapped.fetch_add(1, Ordering::AcqRel);
            });
        }
        Reading {
            pixels,
            stats,
            width,
            height,
            row,
            mapped,
        }
    }

    /// Prepares, draws and reads back in one go (in tiles of [`TILE_PX`] for a large image).
    pub fn render(
        &self,
        scene: &Scene,
        columns: &GpuColumns,
        settings: &RenderSettings,
        traversal: Traversal,
    ) -> anyhow::Result<Frame> {
        let mut drawing = self.prepare_in_tiles(scene, columns, settings, TILE_PX)?;
        self.frame_model(&mut drawing)?;
        self.render_in_tiles(&mut drawing, traversal, &mut |_, _| {})
    }

    /// Draws a view prepared with [`Renderer::prepare_in_tiles`] tile by tile and joins the
    /// tiles into the whole image; `progress(done, total)` is called after each tile. The
    /// image is the one a single pass would draw: each tile's rays are the image's rays.
    pub fn render_in_tiles(
        &self,
        drawing: &mut Drawing,
        traversal: Traversal,
        progress: &mut dyn FnMut(usize, usize),
    ) -> anyhow::Result<Frame> {
        let mut tiles = Tiles::of(drawing);
        while let Some(tile) = tiles.next() {
            self.draw_tile(drawing, tile, traversal);
            tiles.place(self.read(drawing)?);
            let (done, total) = tiles.progress();
            progress(done, total);
        }
        self.write_first_tile(drawing);
        tiles.finish()
    }

    /// Draws one tile of a view prepared with [`Renderer::prepare_in_tiles`] (read it back
    /// with [`Renderer::read`] or [`Renderer::start_read`]); the tile's rays are the whole
    /// image's rays there.
    pub fn draw_tile(&self, drawing: &Drawing, tile: [u32; 4], traversal: Traversal) {
        // A drawing of one tile has its uniform in place since it was prepared.
        if drawing.tile != [drawing.settings.width, drawing.settings.height] {
            let uniform = drawing.tile_uniform(tile);
            self.queue
                .write_buffer(&drawing.view_buffer, 0, bytemuck::bytes_of(&uniform));
        }
        self.draw(drawing, traversal);
    }
}

/// An image on its way back from the GPU (see [`Renderer::start_read`]).
#[derive(Debug)]
pub struct Reading {
    pixels: wgpu::Buffer,
    stats: wgpu::Buffer,
    width: u32,
    height: u32,
    row: u32,
    mapped: Arc<AtomicUsize>,
}

impl Reading {
    /// True once both buffers are mapped (or failed to map).
    pub fn ready(&self) -> bool {
        self.mapped.load(Ordering::Acquire) >= 2
    }

    /// The frame, once [`Reading::ready`].
    pub fn finish(self) -> anyhow::Result<Frame> {
        let Reading {
            pixels,
            stats,
            width,
            height,
            row,
            ..
        } = self;
        let mut rgba = Vec::with_capacity((width * height * 4) as usize);
        {
            let data = pixels
                .slice(..)
                .get_mapped_range()
                .context("reading the image")?;
            for y in 0..height as usize {
                let start = y * row as usize;
                rgba.extend_from_slice(&data[start..start + width as usize * 4]);
            }
        }
        let counts: Vec<u32> = {
            let data = stats
                .slice(..)
                .get_mapped_range()
                .context("reading the statistics")?;
            bytemuck::cast_slice(&data).to_vec()
        };
        Ok(Frame {
            width,
            height,
            rgba,
            stats: RayStats::of_sums(f64::from(counts[0]), counts[1], u64::from(counts[2])),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pyramid_ends_in_one_cell() {
        let levels = pyramid([512, 512]);
        assert_eq!(levels[0], [0, 513, 513, 0]);
        assert_eq!(levels[1], [513 * 513, 257, 257, 0]);
        assert_eq!(
            *levels.last().unwrap(),
            [levels.last().unwrap()[0], 1, 1, 0]
        );
        assert_eq!(levels.len(), 11);
        let odd = pyramid([5, 1]);
        assert_eq!(
            odd.iter().map(|l| (l[1], l[2])).collect::<Vec<_>>(),
            vec![(6, 2), (3, 1), (2, 1), (1, 1)]
        );
    }
}
