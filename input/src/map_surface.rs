//! The map view: the box's top face seen from above, orthographic, north up, filling the
//! largest centred rectangle of the viewport with the box's aspect ratio.

use crate::sample::{Face, Hit};
use crate::stroke::Surface;

/// A map view of a box of `box_m` (`[Lx, Ly]`) in a viewport of `viewport_pt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapSurface {
    /// Viewport size, points.
    pub viewport_pt: [f64; 2],
    /// The box's size on the map, metres.
    pub box_m: [f64; 2],
}

impl MapSurface {
    /// Points per metre, and the screen position of the box's north-west corner.
    fn layout(&self) -> (f64, [f64; 2]) {
        let [w, h] = self.viewport_pt;
        let [lx, ly] = self.box_m;
        let scale = (w / lx).min(h / ly);
        (scale, [(w - lx * scale) / 2.0, (h - ly * scale) / 2.0])
    }

    /// The map point under a screen point, or `None` outside the box.
    pub fn to_map(&self, screen: [f64; 2]) -> Option<[f64; 2]> {
        let (scale, origin) = self.layout();
        let x = (screen[0] - origin[0]) / scale;
        let y = self.box_m[1] - (screen[1] - origin[1]) / scale;
        ((0.0..=self.box_m[0]).contains(&x) && (0.0..=self.box_m[1]).contains(&y)).then_some([x, y])
    }

    /// The screen point of a map point.
    pub fn to_screen(&self, map: [f64; 2]) -> [f64; 2] {
        let (scale, origin) = self.layout();
        [
            origin[0] + map[0] * scale,
            origin[1] + (self.box_m[1] - map[1]) * scale,
        ]
    }
}

impl Surface for MapSurface {
    fn hit(&self, pos_in_screen: [f64; 2]) -> Option<Hit> {
        self.to_map(pos_in_screen).map(|pos| Hit {
            face: Face::Top,
            pos,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_box_fills_the_centred_rectangle_north_up() {
        let v = MapSurface {
            viewport_pt: [1200.0, 800.0],
            box_m: [1000.0, 1000.0],
        };
        // 800 x 800 points centred: x from 200 to 1000.
        assert_eq!(v.to_map([200.0, 800.0]), Some([0.0, 0.0]));
        assert_eq!(v.to_map([1000.0, 0.0]), Some([1000.0, 1000.0]));
        assert_eq!(v.to_map([600.0, 400.0]), Some([500.0, 500.0]));
        assert_eq!(v.to_map([100.0, 400.0]), None);
        assert_eq!(v.to_screen([500.0, 750.0]), [600.0, 200.0]);
    }
}
