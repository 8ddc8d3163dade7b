//! Picking: where a point of the screen lands on the block, found on the CPU from the
//! evaluated surface heights (the pen needs it for every sample; no GPU round trip).

use geosketch_core::{Grid, Model};
use geosketch_input::{Face, Hit, Surface};

use super::annotate::Cuts;
use crate::camera::Camera;

/// The block's surface as the camera sees it.
#[derive(Clone, Debug)]
pub struct CameraSurface {
    camera: Camera,
    viewport_pt: [f64; 2],
    grid: Grid,
    heights: Vec<f32>,
    clip_to_world: glam::DMat4,
}

impl CameraSurface {
    /// Picking through `camera` in a viewport of `viewport_pt`, on `model`'s surface.
    pub fn new(camera: Camera, viewport_pt: [f64; 2], model: &Model) -> Self {
        let grid = *model.grid();
        let heights = model.surface_heights();
        let aspect = viewport_pt[0] / viewport_pt[1];
        Self {
            clip_to_world: camera.box_clip_to_world(aspect, grid.size_m),
            camera,
            viewport_pt,
            grid,
            heights,
        }
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The viewport, points.
    pub fn viewport_pt(&self) -> [f64; 2] {
        self.viewport_pt
    }

    /// Height of the surface at a map point (bilinear between column centres).
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        self.grid.bilinear_clamped(&self.heights, [x, y])
    }

    fn ray(&self, screen: [f64; 2]) -> (glam::DVec3, glam::DVec3) {
        let ndc = glam::DVec2::new(
            screen[0] / self.viewport_pt[0] * 2.0 - 1.0,
            1.0 - screen[1] / self.viewport_pt[1] * 2.0,
        );
        let a = self.clip_to_world.project_point3(ndc.extend(0.0));
        let b = self.clip_to_world.project_point3(ndc.extend(1.0));
        (a, (b - a).normalize())
    }
}

impl CameraSurface {
    /// Where the ray from `o` along `d` enters and leaves the box (up to the surface's
    /// highest point), and the entry distances of the three slabs (which side it enters by).
    fn through_box(&self, o: glam::DVec3, d: glam::DVec3) -> Option<(f64, f64, glam::DVec3)> {
        let [lx, ly, lz] = self.grid.size_m;
        let top = self.heights.iter().copied().fold(0.0f32, f32::max) as f64;
        let hi = glam::DVec3::new(lx, ly, lz.max(top) + 1.0);
        let inv = d.recip();
        let ta = (glam::DVec3::ZERO - o) * inv;
        let tb = (hi - o) * inv;
        let (lo3, hi3) = (ta.min(tb), ta.max(tb));
        let t0 = lo3.x.max(lo3.y).max(lo3.z).max(0.0);
        let t1 = hi3.x.min(hi3.y).min(hi3.z);
        (!t0.is_nan() && !t1.is_nan() && t0 < t1).then_some((t0, t1, lo3))
    }

    /// Whether a point is inside the solid the camera sees: in the box, under the surface,
    /// not removed by the cuts.
    fn solid(&self, p: glam::DVec3, cuts: &Cuts) -> bool {
        let [lx, ly, _] = self.grid.size_m;
        (0.0..=lx).contains(&p.x)
            && (0.0..=ly).contains(&p.y)
            && p.z >= 0.0
            && p.z <= self.height_at(p.x, p.y)
            && !cuts.removes([p.x, p.y])
    }

    /// Where the ray from `o` along the unit `d` first enters the solid, as a distance from
    /// `o` (half-cell steps, then bisection), if it does before `limit`.
    fn first_contact(
        &self,
        o: glam::DVec3,
        d: glam::DVec3,
        cuts: &Cuts,
        limit: f64,
    ) -> Option<f64> {
        let (t0, t1, _) = self.through_box(o, d)?;
        let t1 = t1.min(limit);
        if t0 >= t1 {
            return None;
        }
        if self.solid(o + d * t0, cuts) {
            return Some(t0);
        }
        let [dx, dy] = self.grid.cell_size_m();
        let step = 0.5 * dx.min(dy);
        let mut t = t0;
        while t < t1 {
            let next = (t + step).min(t1);
            if self.solid(o + d * next, cuts) {
                let (mut a, mut b) = (t, next);
                for _ in 0..30 {
                    let m = 0.5 * (a + b);
                    if self.solid(o + d * m, cuts) {
                        b = m
                    } else {
                        a = m
                    }
                }
                return Some(b);
            }
            t = next;
        }
        None
    }

    /// The point of the model under a point of the screen: where its ray first meets the
    /// solid the camera sees (the top, a side face or a cut face), world metres.
    pub fn model_point(&self, screen: [f64; 2], cuts: &Cuts) -> Option<[f64; 3]> {
        let (o, d) = self.ray(screen);
        let t = self.first_contact(o, d, cuts, f64::INFINITY)?;
        Some((o + d * t).to_array())
    }

    /// Where a point of the model is on the screen, points, when the camera sees it: in the
    /// view, and nothing of the solid in front of it (a tolerance of a cell and a half lets a
    /// point on a surface see itself).
    pub fn place(&self, point: [f64; 3], cuts: &Cuts) -> Option<[f64; 2]> {
        let p = glam::DVec3::from(point);
        let ndc = self.clip_to_world.inverse().project_point3(p);
        if !(ndc.is_finite()
            && ndc.x.abs() <= 1.0
            && ndc.y.abs() <= 1.0
            && (0.0..=1.0).contains(&ndc.z))
        {
            return None;
        }
        let o = self
            .clip_to_world
            .project_point3(ndc.truncate().extend(0.0));
        let along = p - o;
        let distance = along.length();
        let [dx, dy] = self.grid.cell_size_m();
        let tolerance = 1.5 * dx.max(dy);
        if distance > tolerance {
            let d = along / distance;
            if self
                .first_contact(o, d, cuts, distance - tolerance)
                .is_some()
            {
                return None;
            }
        }
        Some([
            (ndc.x + 1.0) / 2.0 * self.viewport_pt[0],
            (1.0 - ndc.y) / 2.0 * self.viewport_pt[1],
        ])
    }
}

impl Surface for CameraSurface {
    fn hit(&self, screen: [f64; 2]) -> Option<Hit> {
        let (o, d) = self.ray(screen);
        let [lx, ly, _] = self.grid.size_m;
        let (t0, t1, lo3) = self.through_box(o, d)?;
        let p0 = o + d * t0;
        // Entering through a side below the surface: a side face.
        let side = if lo3.x >= lo3.y && lo3.x >= lo3.z {
            Some(if d.x > 0.0 { Face::West } else { Face::East })
        } else if lo3.y >= lo3.z {
            Some(if d.y > 0.0 { Face::South } else { Face::North })
        } else {
            None
        };
        if let Some(face) = side
            && p0.z < self.height_at(p0.x, p0.y)
        {
            return Some(Hit {
                face,
                pos: [face.along([p0.x, p0.y], self.grid.size_m), p0.z],
            });
        }
        // March to the surface in half-cell steps, then refine by bisection.
        let step =
            0.5 * (lx / f64::from(self.grid.columns[0])).min(ly / f64::from(self.grid.columns[1]));
        let below = |t: f64| {
            let p = o + d * t;
            p.z <= self.height_at(p.x, p.y)
        };
        let mut t = t0;
        while t < t1 {
            let next = (t + step).min(t1);
            if below(next) {
                let (mut a, mut b) = (t, next);
                for _ in 0..30 {
                    let m = 0.5 * (a + b);
                    if below(m) { b = m } else { a = m }
                }
                let p = o + d * b;
                return Some(Hit {
                    face: Face::Top,
                    pos: [p.x.clamp(0.0, lx), p.y.clamp(0.0, ly)],
                });
            }
            t = next;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Preset;

    #[test]
    fn picks_the_top_and_the_sides() {
        let mut scene = geosketch_core::Scene::blank();
        scene.push(
            None,
            geosketch_core::EventKind::Layer(geosketch_core::event::Layer {
                thickness_m: 100.0,
                material: geosketch_core::MaterialId(0),
            }),
        );
        let model = Model::new(scene).unwrap();
        // At true scale and exaggerated (the camera's matrices stretch heights; the rays
        // come back in model coordinates).
        for e in [1.0, 4.0] {
            let camera =
                Camera::preset_exaggerated(Preset::Oblique, [1000.0, 1000.0, 100.0], 1.5, e);
            let surface = CameraSurface::new(camera, [900.0, 600.0], &model);
            let world_to_clip = surface.clip_to_world.inverse();
            let screen_of = |p: glam::DVec3| {
                let ndc = world_to_clip.project_point3(p);
                [(ndc.x + 1.0) / 2.0 * 900.0, (1.0 - ndc.y) / 2.0 * 600.0]
            };
            // A point on the top, projected into the screen, picks the top back.
            let hit = surface
                .hit(screen_of(glam::DVec3::new(300.0, 600.0, 100.0)))
                .unwrap();
            assert_eq!(hit.face, Face::Top);
            assert!(
                (hit.pos[0] - 300.0).abs() < 0.5 && (hit.pos[1] - 600.0).abs() < 0.5,
                "{hit:?}"
            );
            // A point on the south face picks the south face: distance along it and height.
            let hit = surface
                .hit(screen_of(glam::DVec3::new(400.0, 0.0, 40.0)))
                .unwrap();
            assert_eq!(hit.face, Face::South);
            assert!(
                (hit.pos[0] - 400.0).abs() < 1.0 && (hit.pos[1] - 40.0).abs() < 1.0,
                "{hit:?}"
            );
            // Far off to the side there is nothing.
            assert_eq!(surface.hit([2.0, 2.0]), None);
        }
    }
}
