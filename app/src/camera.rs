//! The camera: orbiting a target on the box, perspective or orthographic, with the presets
//! geologists expect (map view, a textbook oblique view, views from the south and the east).
//! The renderer, picking and navigation all project through it: [`Camera::box_clip_to_world`]
//! frames a box, [`frame_position`] maps a world point into a frame.

use glam::{DMat4, DVec3};

/// How the camera projects.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Perspective with a vertical field of view.
    Perspective {
        /// Vertical field of view in degrees.
        fov_y_deg: f64,
    },
    /// Orthographic, showing `height_m` metres vertically.
    Orthographic {
        /// Height of the view in metres.
        height_m: f64,
    },
}

/// A camera orbiting `target`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Compass direction the camera looks from: 0 north, 90 east, 180 south.
    pub azimuth_deg: f64,
    /// Angle above the horizon, -89..=90 degrees (90 looks straight down).
    pub elevation_deg: f64,
    /// Distance from the target in metres.
    pub distance_m: f64,
    /// The point looked at (map coordinates and height, metres).
    pub target: [f64; 3],
    /// Perspective or orthographic.
    pub projection: Projection,
    /// Vertical exaggeration (1: true scale; the view offers 1 to 10): heights are drawn this
    /// many times taller. The camera orbits the exaggerated box; its matrices take model
    /// coordinates, so that the renderer, picking and navigation agree.
    pub exaggeration: f64,
}

/// The vertical exaggerations the block view offers.
pub const EXAGGERATION_RANGE: std::ops::RangeInclusive<f64> = 1.0..=10.0;

/// The named camera presets of the command line and the app.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// A textbook block diagram seen from the south-east and above.
    Oblique,
    /// Straight down, orthographic, north up.
    Map,
    /// From the south, nearly level.
    South,
    /// From the east, nearly level.
    East,
}

impl Preset {
    /// The preset with this name (`oblique`, `map`, `south`, `east`).
    pub fn from_name(name: &str) -> Option<Preset> {
        match name {
            "oblique" => Some(Preset::Oblique),
            "map" => Some(Preset::Map),
            "south" => Some(Preset::South),
            "east" => Some(Preset::East),
            _ => None,
        }
    }
}

/// The default field of view, narrow enough for little distortion of the block.
pub const FOV_Y_DEG: f64 = 30.0;

impl Camera {
    /// Puts the camera where a story's key-frame has it (its projection and frame kept).
    pub fn take_key(&mut self, c: &geosketch_core::story::CameraKey) {
        self.azimuth_deg = c.azimuth_deg;
        self.elevation_deg = c.elevation_deg;
        self.distance_m = c.distance_m;
        self.target = c.target;
        self.exaggeration = c.exaggeration;
    }

    /// A preset framing a box of `size_m` (`[Lx, Ly, Lz]`; pass the height the model
    /// actually reaches as Lz) in an image of `aspect` (width / height).
    pub fn preset(preset: Preset, size_m: [f64; 3], aspect: f64) -> Camera {
        Camera::preset_exaggerated(preset, size_m, aspect, 1.0)
    }

    /// [`Camera::preset`] with a vertical exaggeration (clamped to [`EXAGGERATION_RANGE`]).
    pub fn preset_exaggerated(
        preset: Preset,
        size_m: [f64; 3],
        aspect: f64,
        exaggeration: f64,
    ) -> Camera {
        let exaggeration = if exaggeration.is_finite() {
            exaggeration.clamp(*EXAGGERATION_RANGE.start(), *EXAGGERATION_RANGE.end())
        } else {
            1.0
        };
        let [lx, ly, lz] = size_m;
        let target = [lx / 2.0, ly / 2.0, lz * 0.5];
        let (azimuth_deg, elevation_deg) = match preset {
            Preset::Oblique => (145.0, 30.0),
            Preset::Map => (180.0, 90.0),
            Preset::South => (180.0, 8.0),
            Preset::East => (90.0, 8.0),
        };
        if preset == Preset::Map {
            let height_m = (ly.max(lx / aspect.max(1e-6))) * 1.06;
            return Camera {
                azimuth_deg,
                elevation_deg,
                distance_m: 2.0 * (lx + ly + lz * exaggeration),
                target: [lx / 2.0, ly / 2.0, 0.0],
                projection: Projection::Orthographic { height_m },
                exaggeration,
            };
        }
        let mut camera = Camera {
            azimuth_deg,
            elevation_deg,
            distance_m: 1.0,
            target,
            projection: Projection::Perspective {
                fov_y_deg: FOV_Y_DEG,
            },
            exaggeration,
        };
        camera.distance_m = camera.fit_distance(size_m, aspect);
        camera
    }

    /// The smallest distance at which every corner of the box `size_m` falls inside the
    /// central 90 % of the image (found by bisection; the fit only improves with distance).
    pub fn fit_distance(&self, size_m: [f64; 3], aspect: f64) -> f64 {
        let [lx, ly, lz] = size_m;
        let radius = 0.5
            * DVec3::new(lx, ly, lz * self.exaggeration())
                .length()
                .max(1e-9);
        let fits = |distance_m: f64| {
            let camera = Camera {
                distance_m,
                ..*self
            };
            let to_clip = camera.clip_to_world(aspect, radius).inverse();
            (0..8).all(|k| {
                let corner = DVec3::new(
                    if k & 1 == 0 { 0.0 } else { size_m[0] },
                    if k & 2 == 0 { 0.0 } else { size_m[1] },
                    if k & 4 == 0 { 0.0 } else { size_m[2] },
                );
                let ndc = to_clip.project_point3(corner);
                ndc.x.abs() <= 0.9 && ndc.y.abs() <= 0.9 && (0.0..=1.0).contains(&ndc.z)
            })
        };
        let (mut near, mut far) = (radius * 0.1, radius * 100.0);
        for _ in 0..60 {
            let mid = 0.5 * (near + far);
            if fits(mid) { far = mid } else { near = mid }
        }
        far
    }

    /// Unit vector from the target towards the camera.
    pub fn direction(&self) -> DVec3 {
        let (az, el) = (
            self.azimuth_deg.to_radians(),
            self.elevation_deg.to_radians(),
        );
        DVec3::new(az.sin() * el.cos(), az.cos() * el.cos(), el.sin())
    }

    /// The exaggeration in force (1 for a value that is not a positive number).
    pub fn exaggeration(&self) -> f64 {
        if self.exaggeration.is_finite() && self.exaggeration > 0.0 {
            self.exaggeration
        } else {
            1.0
        }
    }

    /// The target in the exaggerated space the camera moves in.
    fn shown_target(&self) -> DVec3 {
        let [x, y, z] = self.target;
        DVec3::new(x, y, z * self.exaggeration())
    }

    /// Where the camera is, in model coordinates.
    pub fn eye(&self) -> DVec3 {
        let e = self.shown_target() + self.direction() * self.distance_m;
        DVec3::new(e.x, e.y, e.z / self.exaggeration())
    }

    /// The matrix from clip space (wgpu: depth 0..1) to world (model) coordinates, for an
    /// image of `aspect`, framing things up to `scene_radius_m` from the target: the camera
    /// looks at the exaggerated world, and the last step shrinks heights back.
    pub fn clip_to_world(&self, aspect: f64, scene_radius_m: f64) -> DMat4 {
        let target = self.shown_target();
        let eye = target + self.direction() * self.distance_m;
        // Looking straight down, "up" on screen is north.
        let up = if self.elevation_deg.abs() > 89.0 {
            let az = self.azimuth_deg.to_radians();
            DVec3::new(-az.sin(), -az.cos(), 0.0) * self.elevation_deg.signum()
        } else {
            DVec3::Z
        };
        let view = DMat4::look_at_rh(eye, target, up);
        let near = (self.distance_m - 2.0 * scene_radius_m).max(self.distance_m * 1e-3);
        let far = self.distance_m + 2.0 * scene_radius_m;
        let projection = match self.projection {
            Projection::Perspective { fov_y_deg } => {
                DMat4::perspective_rh(fov_y_deg.to_radians(), aspect, near, far)
            }
            Projection::Orthographic { height_m } => {
                let (h, w) = (height_m / 2.0, height_m * aspect / 2.0);
                DMat4::orthographic_rh(-w, w, -h, h, near, far)
            }
        };
        let unexaggerate = DMat4::from_scale(DVec3::new(1.0, 1.0, 1.0 / self.exaggeration()));
        unexaggerate * (projection * view).inverse()
    }

    /// [`Camera::clip_to_world`] for a box of `size_m`: the near and far planes keep the whole
    /// box in view, its height counted three times over for exaggerated and exploded views.
    pub fn box_clip_to_world(&self, aspect: f64, size_m: [f64; 3]) -> DMat4 {
        let [lx, ly, lz] = size_m;
        let radius = 0.5 * (lx * lx + ly * ly + (lz * 3.0 * self.exaggeration()).powi(2)).sqrt();
        self.clip_to_world(aspect, radius.max(self.distance_m * 0.5))
    }

    /// The size of one pixel: radians for perspective, metres for orthographic.
    pub fn pixel_footprint(&self, height_px: u32) -> f64 {
        match self.projection {
            Projection::Perspective { fov_y_deg } => fov_y_deg.to_radians() / f64::from(height_px),
            Projection::Orthographic { height_m } => height_m / f64::from(height_px),
        }
    }

    /// True for orthographic projection.
    pub fn is_orthographic(&self) -> bool {
        matches!(self.projection, Projection::Orthographic { .. })
    }
}

/// Where a world point lands in a frame drawn with `world_to_clip`: fractions of the frame's
/// width and height from its top left, and the depth in clip space (0 near, 1 far). `None`
/// behind the camera.
pub fn frame_position(world_to_clip: &DMat4, world: [f64; 3]) -> Option<([f64; 2], f64)> {
    let clip = *world_to_clip * glam::DVec4::new(world[0], world[1], world[2], 1.0);
    if clip.w <= 0.0 {
        return None;
    }
    let ndc = clip.truncate() / clip.w;
    Some(([(ndc.x + 1.0) / 2.0, (1.0 - ndc.y) / 2.0], ndc.z))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn project(camera: &Camera, p: DVec3, aspect: f64) -> glam::DVec3 {
        let world_to_clip = camera.clip_to_world(aspect, 800.0).inverse();
        world_to_clip.project_point3(p)
    }

    #[test]
    fn the_target_is_in_the_middle_of_the_image() {
        for preset in [Preset::Oblique, Preset::Map, Preset::South, Preset::East] {
            let c = Camera::preset(preset, [1000.0, 1000.0, 200.0], 1.5);
            let ndc = project(&c, DVec3::from(c.target), 1.5);
            assert!(
                ndc.x.abs() < 1e-9 && ndc.y.abs() < 1e-9,
                "{preset:?}: {ndc:?}"
            );
            assert!((0.0..=1.0).contains(&ndc.z), "{preset:?}: depth {}", ndc.z);
        }
    }

    #[test]
    fn map_view_has_north_up_and_east_right() {
        let c = Camera::preset(Preset::Map, [1000.0, 1000.0, 200.0], 1.0);
        let north = project(&c, DVec3::new(500.0, 900.0, 0.0), 1.0);
        let east = project(&c, DVec3::new(900.0, 500.0, 0.0), 1.0);
        assert!(north.y > 0.5 && north.x.abs() < 1e-9, "{north:?}");
        assert!(east.x > 0.5 && east.y.abs() < 1e-9, "{east:?}");
    }

    #[test]
    fn the_box_fits_the_oblique_view() {
        let size = [1000.0, 800.0, 300.0];
        let c = Camera::preset(Preset::Oblique, size, 2.0);
        for x in [0.0, size[0]] {
            for y in [0.0, size[1]] {
                for z in [0.0, size[2]] {
                    let ndc = project(&c, DVec3::new(x, y, z), 2.0);
                    assert!(
                        ndc.x.abs() < 1.0 && ndc.y.abs() < 1.0,
                        "{x} {y} {z}: {ndc:?}"
                    );
                }
            }
        }
        // Seen from the south-east: the south-east corner is nearer than the north-west one.
        let se = project(&c, DVec3::new(size[0], 0.0, 0.0), 2.0);
        let nw = project(&c, DVec3::new(0.0, size[1], 0.0), 2.0);
        assert!(se.z < nw.z);
    }

    #[test]
    fn an_exaggerated_camera_shows_heights_taller() {
        // Exaggerated E times, a point at height z lands where a true-scale camera looking at
        // the target raised E times shows the point at E z; the eye agrees.
        let size = [1000.0, 800.0, 300.0];
        for e in [1.0, 2.5, 10.0] {
            let tall = Camera::preset_exaggerated(Preset::Oblique, size, 1.5, e);
            let plain = Camera {
                exaggeration: 1.0,
                target: [tall.target[0], tall.target[1], tall.target[2] * e],
                ..tall
            };
            for p in [[0.0, 0.0, 0.0], [1000.0, 0.0, 300.0], [500.0, 800.0, 120.0]] {
                let a = project(&tall, DVec3::from(p), 1.5);
                let b = project(&plain, DVec3::new(p[0], p[1], p[2] * e), 1.5);
                assert!((a - b).length() < 1e-9, "{e}: {p:?}: {a:?} != {b:?}");
            }
            let eye = plain.eye();
            assert!((tall.eye() - DVec3::new(eye.x, eye.y, eye.z / e)).length() < 1e-6);
            // The exaggerated box still fits the view.
            for k in 0..8 {
                let corner = DVec3::new(
                    if k & 1 == 0 { 0.0 } else { size[0] },
                    if k & 2 == 0 { 0.0 } else { size[1] },
                    if k & 4 == 0 { 0.0 } else { size[2] },
                );
                let ndc = project(&tall, corner, 1.5);
                assert!(
                    ndc.x.abs() < 1.0 && ndc.y.abs() < 1.0,
                    "{e}: {corner}: {ndc:?}"
                );
            }
        }
        // Bad values count as true scale.
        let c = Camera {
            exaggeration: f64::NAN,
            ..Camera::preset(Preset::South, size, 1.0)
        };
        assert_eq!(c.exaggeration(), 1.0);
    }
}
