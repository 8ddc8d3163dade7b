//! What navigation gestures do to the camera: orbit, pan, zoom and twist.

use geosketch_input::RouterEvent;

use crate::camera::{Camera, Projection};

/// Degrees of orbit per point of drag.
pub const ORBIT_DEG_PER_PT: f64 = 0.3;
/// The camera never goes below this elevation (the block's underside is not geology).
pub const MIN_ELEVATION_DEG: f64 = -10.0;
/// Zoom limits relative to the distance that frames the box.
pub const ZOOM_RANGE: (f64, f64) = (0.1, 8.0);

/// Applies a navigation event to the camera; returns false for events that do not move it.
/// `frame_distance_m` is the distance that frames the whole box (for the zoom limits).
pub fn navigate(
    camera: &mut Camera,
    event: &RouterEvent,
    viewport_pt: [f64; 2],
    frame_distance_m: f64,
) -> bool {
    match *event {
        RouterEvent::Orbit { delta_pt } => {
            camera.azimuth_deg =
                (camera.azimuth_deg - delta_pt[0] * ORBIT_DEG_PER_PT).rem_euclid(360.0);
            camera.elevation_deg = (camera.elevation_deg + delta_pt[1] * ORBIT_DEG_PER_PT)
                .clamp(MIN_ELEVATION_DEG, 90.0);
            true
        }
        RouterEvent::Pan { delta_pt } => {
            // Metres per point at the target's distance.
            let per_pt = match camera.projection {
                Projection::Perspective { fov_y_deg } => {
                    2.0 * camera.distance_m * (fov_y_deg.to_radians() / 2.0).tan() / viewport_pt[1]
                }
                Projection::Orthographic { height_m } => height_m / viewport_pt[1],
            };
            let az = camera.azimuth_deg.to_radians();
            // Screen right and up, on the ground: right is perpendicular to the view direction.
            let right = [-az.cos(), az.sin()];
            let up = [-az.sin(), -az.cos()];
            let dx = -delta_pt[0] * per_pt;
            let dy = delta_pt[1] * per_pt;
            camera.target[0] += right[0] * dx + up[0] * dy;
            camera.target[1] += right[1] * dx + up[1] * dy;
            true
        }
        RouterEvent::Zoom { factor, .. } => {
            if !(factor.is_finite() && factor > 0.0) {
                return false;
            }
            match &mut camera.projection {
                Projection::Perspective { .. } => {
                    let (lo, hi) = ZOOM_RANGE;
                    camera.distance_m = (camera.distance_m / factor)
                        .clamp(frame_distance_m * lo, frame_distance_m * hi);
                }
                Projection::Orthographic { height_m } => *height_m /= factor,
            }
            true
        }
        RouterEvent::Rotate { angle_rad, .. } => {
            camera.azimuth_deg = (camera.azimuth_deg + angle_rad.to_degrees()).rem_euclid(360.0);
            true
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Preset;

    #[test]
    fn gestures_move_the_camera_within_limits() {
        let mut c = Camera::preset(Preset::Oblique, [1000.0, 1000.0, 200.0], 1.5);
        let d = c.distance_m;
        assert!(navigate(
            &mut c,
            &RouterEvent::Orbit {
                delta_pt: [100.0, 0.0]
            },
            [900.0, 600.0],
            d
        ));
        assert!((c.azimuth_deg - 115.0).abs() < 1e-9, "{}", c.azimuth_deg);
        navigate(
            &mut c,
            &RouterEvent::Orbit {
                delta_pt: [0.0, 10_000.0],
            },
            [900.0, 600.0],
            d,
        );
        assert_eq!(c.elevation_deg, 90.0);
        navigate(
            &mut c,
            &RouterEvent::Zoom {
                factor: 100.0,
                center_pt: [0.0, 0.0],
            },
            [900.0, 600.0],
            d,
        );
        assert!((c.distance_m - 0.1 * d).abs() < 1e-6);
        let before = c.target;
        navigate(
            &mut c,
            &RouterEvent::Pan {
                delta_pt: [50.0, 0.0],
            },
            [900.0, 600.0],
            d,
        );
        assert_ne!(before, c.target);
        assert!(!navigate(&mut c, &RouterEvent::Undo, [900.0, 600.0], d));
    }
}
