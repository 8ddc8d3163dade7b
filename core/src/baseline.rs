//! The thesis's method, literally: for each event a relative heightmap over the full grid,
//! filled through the square neighbourhoods of Paper B section B.3.3, then accumulated into
//! every column, on one thread.
//!
//! It exists as the baseline the benchmarks compare [`crate::Model`] with, and as a second,
//! independent route to the same columns that tests hold the tiled evaluation to.

use crate::column::{Burials, Column, Interval, SlabMemo};
use crate::compaction::CompactionMode;
use crate::error::Error;
use crate::geometry::point_segment_sq;
use crate::grid::Grid;
use crate::imprint::{NearestSegment, Prepared, Shape, area_profile};
use crate::scene::Scene;

/// Evaluates a scene the thesis's way and returns every column, row-major from the
/// south-west corner.
pub fn evaluate(scene: &Scene) -> Result<Vec<Vec<Interval>>, Error> {
    scene.validate()?;
    let grid = scene.grid;
    let n = grid.column_count();
    let mut columns = vec![Column::new(); n];
    let mut relative = vec![0.0f64; n];
    let mut visited = vec![false; n];
    let mut nearest = vec![NearestSegment::NONE; n];
    let mut touched: Vec<usize> = Vec::new();
    let compaction = scene.compaction.filter(|c| c.strength > 0.0);
    let layers: crate::compaction::LayerLaws = scene
        .layers()
        .into_iter()
        .filter_map(|l| scene.material(l.material).compaction().map(|a| (l.id, a)))
        .collect();
    let athy = |id| layers.get(&id).copied();
    let track = compaction.filter(|c| c.mode == CompactionMode::Irreversible);
    for event in &scene.events {
        let prepared = Prepared::new(event, &scene.materials, &grid);
        if let Some(fault) = &prepared.fault {
            // The whole grid at once: stored as the model stores stages, then displaced.
            let stored: Vec<Vec<Interval>> = columns
                .iter()
                .map(|c| {
                    let mut out = Vec::new();
                    c.write_to(&mut out);
                    out
                })
                .collect();
            let [nx, ny] = grid.columns;
            for j in 0..ny {
                for i in 0..nx {
                    let column = &mut columns[(j * nx + i) as usize];
                    let (dest, src, f_p, f_q) = crate::fault::displace_inputs(
                        &grid,
                        &fault.surface,
                        &fault.field,
                        i,
                        j,
                        |a, b| stored[(b * nx + a) as usize].as_slice(),
                    );
                    crate::fault::displace(dest, src, f_p, f_q, column);
                }
            }
            continue;
        }
        for imprint in &prepared.imprints {
            relative.fill(0.0);
            match &imprint.shape {
                Shape::Constant(v) => relative.fill(*v),
                // A surface's height or a fold's displacement at every column centre (what
                // the column makes of it is the imprint's to say).
                Shape::Surface(_) | Shape::Shift(_) => {
                    let [nx, ny] = grid.columns;
                    for j in 0..ny {
                        for i in 0..nx {
                            relative[(j * nx + i) as usize] =
                                imprint.value_at(grid.column_center(i, j));
                        }
                    }
                }
                Shape::River(river) => {
                    // Path by path: the nearest segment of the path per cell, then the profile.
                    let r = river.half_width;
                    let segments = &river.segments;
                    let mut start = 0;
                    while start < segments.len() {
                        let path = segments[start].path;
                        let end = start
                            + segments[start..]
                                .iter()
                                .take_while(|s| s.path == path)
                                .count();
                        touched.clear();
                        for (k, s) in segments.iter().enumerate().take(end).skip(start) {
                            // Squares centred at both ends with half side sqrt(2) T, T half the
                            // segment's length; grown by the half width so that they reach
                            // every point the channel touches (for segments shorter than the
                            // width the paper's squares alone would miss the channel's edges).
                            let t = (s.b[0] - s.a[0]).hypot(s.b[1] - s.a[1]) / 2.0;
                            let half = std::f64::consts::SQRT_2 * t + r;
                            for centre in [s.a, s.b] {
                                for (cell, p) in square(&grid, centre, half) {
                                    let (d2, t) = point_segment_sq(p, s.a, s.b);
                                    let best = &mut nearest[cell];
                                    if d2 < best.d2 {
                                        if best.d2 == f64::INFINITY {
                                            touched.push(cell);
                                        }
                                        *best = NearestSegment {
                                            path,
                                            d2,
                                            segment: k,
                                            t,
                                        };
                                    }
                                }
                            }
                        }
                        for &cell in &touched {
                            relative[cell] = river.deepest(relative[cell], &nearest[cell]);
                            nearest[cell] = NearestSegment::NONE;
                        }
                        start = end;
                    }
                }
                Shape::Area(area) => {
                    visited.fill(false);
                    let contour: Vec<[f64; 2]> = area.edges.iter().map(|e| e.0).collect();
                    for v in &contour {
                        // Half side: the farthest contour point from this vertex.
                        let half = contour
                            .iter()
                            .map(|w| (w[0] - v[0]).hypot(w[1] - v[1]))
                            .fold(0.0, f64::max);
                        for (cell, p) in square(&grid, *v, half) {
                            if std::mem::replace(&mut visited[cell], true) {
                                continue;
                            }
                            if area.contains(p) {
                                let mut d2 = f64::INFINITY;
                                for &(a, b) in &area.edges {
                                    d2 = d2.min(point_segment_sq(p, a, b).0);
                                }
                                relative[cell] = area_profile(area.alpha, d2.sqrt(), area.d_max);
                            }
                        }
                    }
                }
            }
            for (column, &v) in columns.iter_mut().zip(&relative) {
                imprint.apply_to(v, column, |c| {
                    if let Some(setting) = &track {
                        // Nothing is shared between columns here: the memo starts empty.
                        let mut memo = SlabMemo::default();
                        c.record_burial(&athy, setting, &mut memo);
                    }
                });
            }
        }
    }
    if let Some(setting) = &compaction {
        for c in &mut columns {
            c.compact(&athy, setting, Burials::Recorded, &mut SlabMemo::default());
        }
    }
    Ok(columns
        .iter()
        .map(|c| {
            let mut out = Vec::new();
            c.write_to(&mut out);
            out
        })
        .collect())
}

/// The cells whose centres lie in the square of half side `half` around `centre`, with their
/// row-major index and centre.
fn square(
    grid: &Grid,
    centre: [f64; 2],
    half: f64,
) -> impl Iterator<Item = (usize, [f64; 2])> + '_ {
    let [dx, dy] = grid.cell_size_m();
    let [nx, ny] = grid.columns;
    let range = |c: f64, d: f64, n: u32| {
        let lo = ((c - half) / d - 0.5).ceil().max(0.0);
        let hi = ((c + half) / d - 0.5).floor().min(f64::from(n) - 1.0);
        if lo <= hi {
            lo as u32..hi as u32 + 1
        } else {
            0..0
        }
    };
    let xs = range(centre[0], dx, nx);
    let ys = range(centre[1], dy, ny);
    ys.flat_map(move |j| {
        xs.clone()
            .map(move |i| ((j * nx + i) as usize, grid.column_center(i, j)))
    })
}
