//! The evaluated model as triangle meshes, one closed solid per layer, for the mesh formats
//! ([`super::gltf`], [`super::obj`], [`super::tsurf`]).
//!
//! Surfaces are sampled at the column centres, as the renderer samples them: between
//! neighbouring columns the layers are merged in stacking order ([`crate::stacking`]), and a
//! layer missing from a column keeps zero thickness there, on the boundary below it. So every
//! layer's top is, node for node, the bottom of the layer above it, and the layers tile the box
//! without gaps. A ring of nodes on the box's sides holds the values of the columns inside it
//! (as the renderer holds them to the box's edges).
//!
//! The nodes are joined by one quadtree for the whole model: a block of quads is one leaf where
//! every layer's top is a plane over it (within [`FLAT_M`]), every layer is either present at
//! all of its nodes or at none, and the cut keeps all of it or none. A plane stays two
//! triangles. Every surface uses the same leaves and, on a leaf's sides, every node that is a
//! corner of a leaf beside it, so no surface has a T-junction and the layers meet exactly.
//!
//! A layer's solid is its top (facing up), its bottom (facing down) and walls on the box's
//! sides and on the cut. Where the layer has no thickness, its top and bottom share the node's
//! vertex, and triangles with no thickness at any corner are left out: each solid is closed,
//! every edge of it joined to one running the other way.

use rayon::prelude::*;

use crate::material::{MaterialId, Rgb};
use crate::stacking::{Place, Ranks};
use crate::{EventUid, LayerId, Model};

/// How far a surface may be from a plane and still be drawn as one, metres.
pub const FLAT_M: f64 = 1e-3;

/// What of the model the meshes show, as a view shows it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshOptions {
    /// A vertical cut at this x: the block east of it is removed (south-east of it when
    /// `cut_y` is set too), as in the view.
    pub cut_x: Option<f64>,
    /// A vertical cut at this y: the block south of it is removed.
    pub cut_y: Option<f64>,
    /// Exploded view: each layer raised this much above the one below it, metres.
    pub exploded_gap_m: f64,
    /// Events whose layers are left out.
    pub hidden_events: Vec<EventUid>,
    /// Only the layers of the first this many events (the time slider).
    pub visible_events: Option<usize>,
}

/// One layer's closed solid (or one repetition of it, where a reverse fault repeats it).
#[derive(Clone, Debug, PartialEq)]
pub struct LayerMesh {
    /// The layer.
    pub layer: LayerId,
    /// 0, or how many times a fault repeated the layers below this copy.
    pub repeat: u32,
    /// The layer's name: its material and its event.
    pub name: String,
    /// Its material.
    pub material: MaterialId,
    /// The material's name.
    pub material_name: String,
    /// Its colour and opacity.
    pub color: Rgb,
    /// 1 for opaque.
    pub opacity: f64,
    /// Its rock pattern's number and scale, if it has one (water has none).
    pub pattern: Option<(u16, f64)>,
    /// Vertices: metres east and north of the box's south-west corner, and up from its floor
    /// (with the exploded view's raise).
    pub positions: Vec<[f64; 3]>,
    /// Triangles, counter-clockwise seen from outside: the top surface's first.
    pub triangles: Vec<[u32; 3]>,
    /// How many of `triangles` are the top surface.
    pub top_triangles: usize,
}

/// The model's meshes, with where the box lies.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelMesh {
    /// The layers with any triangles, in stacking order.
    pub layers: Vec<LayerMesh>,
    /// The box, metres.
    pub size_m: [f64; 3],
    /// On a terrain, the map coordinates of the box's south-west corner (else the origin).
    pub corner: [f64; 2],
    /// The elevation of the box's floor (0 without a terrain).
    pub datum_m: f64,
}

/// The meshes of `model` as `options` show it.
pub fn model_mesh(model: &Model, options: &MeshOptions) -> Result<ModelMesh, String> {
    let scene = model.scene();
    let grid = model.grid();
    let [lx, ly, lz] = grid.size_m;
    for (name, cut) in [("x", options.cut_x), ("y", options.cut_y)] {
        if cut.is_some_and(|c| !c.is_finite()) {
            return Err(format!("the cut at {name} is not a number"));
        }
    }
    if !options.exploded_gap_m.is_finite() || options.exploded_gap_m < 0.0 {
        return Err("the exploded view's gap must be 0 or more metres".into());
    }
    let stack = Stack::new(model);
    let [dx, dy] = grid.cell_size_m();
    let ax = Axis::new(grid.columns[0], dx, lx, options.cut_x);
    let ay = Axis::new(grid.columns[1], dy, ly, options.cut_y);
    let nodes = Nodes {
        stack: &stack,
        ax: &ax,
        ay: &ay,
        cut: [options.cut_x, options.cut_y],
    };
    let plan = nodes.plan();

    let layers = scene.layers();
    let visible_event = |index: usize| {
        options.visible_events.is_none_or(|t| index < t)
            && !options.hidden_events.contains(&scene.events[index].uid)
    };
    let info = |id: LayerId| layers.iter().find(|l| l.id == id);
    // Exploded raises by rank among the layers shown, as the renderer's.
    let shown_ranks: Vec<LayerId> = stack
        .ranks
        .layer
        .iter()
        .copied()
        .filter(|id| info(*id).is_some_and(|l| visible_event(l.event)))
        .collect();
    let shown: Vec<(usize, &crate::scene::LayerInfo)> = stack
        .places
        .iter()
        .enumerate()
        .filter_map(|(p, place)| {
            let id = stack.ranks.layer[place.rank as usize];
            info(id).filter(|l| visible_event(l.event)).map(|l| (p, l))
        })
        .collect();
    let out: Vec<LayerMesh> = shown
        .par_iter()
        .map(|&(p, l)| {
            let place = stack.places[p];
            let raise = shown_ranks.iter().position(|r| *r == l.id).unwrap_or(0) as f64
                * options.exploded_gap_m;
            let material = scene.material(l.material);
            let mut mesh = LayerMesh {
                layer: l.id,
                repeat: place.pass,
                name: layer_name(scene, l, place.pass),
                material: l.material,
                material_name: material.name.clone(),
                color: l.color,
                opacity: material.opacity,
                pattern: Some((material.pattern_code(), material.pattern_scale))
                    .filter(|(code, _)| *code != 0 && !material.is_water()),
                positions: Vec::new(),
                triangles: Vec::new(),
                top_triangles: 0,
            };
            nodes.solid(p, raise, &plan, &mut mesh);
            mesh
        })
        .filter(|m| !m.triangles.is_empty())
        .collect();
    let (corner, datum_m) = super::placement(scene);
    Ok(ModelMesh {
        layers: out,
        size_m: [lx, ly, lz],
        corner,
        datum_m,
    })
}

/// A layer's name for other tools: its material, then its event (by name, else by kind and
/// number), its step in a sequence and its repetition by a fault.
fn layer_name(scene: &crate::Scene, l: &crate::scene::LayerInfo, repeat: u32) -> String {
    let event = &scene.events[l.event];
    let mut label = match &event.name {
        Some(n) if !n.trim().is_empty() => n.trim().to_string(),
        _ => format!("{} {}", event.kind.name(), l.event + 1),
    };
    if matches!(event.kind, crate::EventKind::Sequence(_)) {
        label.push_str(&format!(", step {}", l.step + 1));
    }
    if repeat > 0 {
        label.push_str(&format!(", repeated {repeat}"));
    }
    format!("{} ({label})", scene.material(l.material).name)
}

/// Every place's top in every column: `top[c * places + p]`, where a place missing from a
/// column has the top of what lies below it.
struct Stack {
    ranks: Ranks,
    places: Vec<Place>,
    nx: usize,
    top: Vec<f32>,
}

impl Stack {
    fn new(model: &Model) -> Stack {
        let scene = model.scene();
        let ranks = Ranks::new(scene, &scene.layers());
        let [nx, ny] = model.grid().columns;
        let columns = nx as usize * ny as usize;
        let column = |c: usize| model.column((c % nx as usize) as u32, (c / nx as usize) as u32);
        // The places any column has: each pass's ranks.
        let seen = (0..columns)
            .into_par_iter()
            .fold(Vec::<Vec<bool>>::new, |mut seen, c| {
                for (_, place, _, _) in ranks.places(column(c)) {
                    let pass = place.pass as usize;
                    if seen.len() <= pass {
                        seen.resize(pass + 1, vec![false; ranks.layer.len()]);
                    }
                    seen[pass][place.rank as usize] = true;
                }
                seen
            })
            .reduce(Vec::new, |mut a, b| {
                if a.len() < b.len() {
                    a.resize(b.len(), vec![false; ranks.layer.len()]);
                }
                for (x, y) in a.iter_mut().zip(b) {
                    for (p, q) in x.iter_mut().zip(y) {
                        *p |= q;
                    }
                }
                a
            });
        let places: Vec<Place> = seen
            .iter()
            .enumerate()
            .flat_map(|(pass, ranks)| {
                ranks
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| **s)
                    .map(move |(rank, _)| Place {
                        pass: pass as u32,
                        rank: rank as u32,
                    })
            })
            .collect();
        let count = places.len();
        let mut top = vec![0.0f32; count * columns];
        if count > 0 {
            top.par_chunks_mut(count).enumerate().for_each(|(c, tops)| {
                let mut here = ranks.places(column(c)).peekable();
                let mut below = 0.0f32;
                for (slot, place) in tops.iter_mut().zip(&places) {
                    if let Some(&(_, _, _, t)) = here.peek().filter(|h| h.1 == *place) {
                        below = t;
                        here.next();
                    }
                    *slot = below;
                }
            });
        }
        Stack {
            ranks,
            places,
            nx: nx as usize,
            top,
        }
    }
}

/// The node coordinates along one side of the box: its edge, every column centre, its other
/// edge, and the cut where it falls between them. Each node takes its value from one column,
/// or (on a cut) from two, by weight.
struct Axis {
    at: Vec<f64>,
    from: Vec<(usize, usize, f64)>,
}

impl Axis {
    fn new(n: u32, cell: f64, len: f64, cut: Option<f64>) -> Axis {
        let n = n as usize;
        let mut at = vec![0.0];
        let mut from = vec![(0, 0, 0.0)];
        for k in 0..n {
            at.push((k as f64 + 0.5) * cell);
            from.push((k, k, 0.0));
        }
        at.push(len);
        from.push((n - 1, n - 1, 0.0));
        if let Some(c) = cut.filter(|&c| c > 0.0 && c < len) {
            let k = at.partition_point(|&x| x < c);
            if (at[k] - c).abs() > 1e-9 * len {
                let w = (c - at[k - 1]) / (at[k] - at[k - 1]);
                from.insert(k, (from[k - 1].0, from[k].0, w));
                at.insert(k, c);
            }
        }
        Axis { at, from }
    }

    fn len(&self) -> usize {
        self.at.len()
    }

    /// The number of quads between the nodes.
    fn quads(&self) -> usize {
        self.at.len() - 1
    }
}

/// The triangles and walls every solid is made of, as node numbers: where a layer is present
/// at any corner of a triangle, it has that triangle on top and below; where it is present at
/// either end of a wall's side, it has that wall.
struct Plan {
    triangles: Vec<[u32; 3]>,
    walls: Vec<[u32; 2]>,
}

/// A leaf of the quadtree: its south-west quad, and its width and height in quads.
type Leaf = (usize, usize, usize, usize);

/// A node, by its number along each axis.
type Node = (usize, usize);

/// Triangles, counter-clockwise from above, over a leaf with `ring` around it: two for a
/// rectangle, a fan from a node inside where its sides hold other nodes, or, on a strip one
/// quad wide, the nodes of its two long sides zipped together.
fn triangulate((u, v, w, h): Leaf, ring: &[(Node, Option<Node>)]) -> Vec<[Node; 3]> {
    let corners = [(u, v), (u + w, v), (u + w, v + h), (u, v + h)];
    if ring.len() == 4 {
        return vec![
            [corners[0], corners[1], corners[2]],
            [corners[0], corners[2], corners[3]],
        ];
    }
    if w >= 2 && h >= 2 {
        let centre = (u + w / 2, v + h / 2);
        return (0..ring.len())
            .map(|k| [centre, ring[k].0, ring[(k + 1) % ring.len()].0])
            .collect();
    }
    // A strip: its two long sides, each in increasing order.
    let along = |n: &Node| if w == 1 { n.1 } else { n.0 };
    let mut low: Vec<Node> = ring
        .iter()
        .map(|r| r.0)
        .filter(|n| if w == 1 { n.0 == u } else { n.1 == v })
        .collect();
    let mut high: Vec<Node> = ring
        .iter()
        .map(|r| r.0)
        .filter(|n| if w == 1 { n.0 == u + 1 } else { n.1 == v + 1 })
        .collect();
    low.sort_by_key(along);
    high.sort_by_key(along);
    let (mut i, mut j) = (0, 0);
    let mut out = Vec::new();
    while i + 1 < low.len() || j + 1 < high.len() {
        let step_low =
            j + 1 == high.len() || (i + 1 < low.len() && along(&low[i + 1]) <= along(&high[j + 1]));
        // For a north-south strip `low` is its west side; for an east-west one, its south.
        let tri = match (step_low, w == 1) {
            (true, true) => [low[i], high[j], low[i + 1]],
            (false, true) => [low[i], high[j], high[j + 1]],
            (true, false) => [low[i], low[i + 1], high[j]],
            (false, false) => [low[i], high[j + 1], high[j]],
        };
        out.push(tri);
        if step_low {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

/// The node grid of the model.
struct Nodes<'a> {
    stack: &'a Stack,
    ax: &'a Axis,
    ay: &'a Axis,
    cut: [Option<f64>; 2],
}

impl Nodes<'_> {
    fn index(&self, u: usize, v: usize) -> usize {
        v * self.ax.len() + u
    }

    /// The top of place `p` at node (u, v); the floor below the first place.
    fn height(&self, p: Option<usize>, u: usize, v: usize) -> f64 {
        let Some(p) = p else {
            return 0.0;
        };
        let s = self.stack;
        let count = s.places.len();
        let at = |i: usize, j: usize| f64::from(s.top[(j * s.nx + i) * count + p]);
        let (i0, i1, wx) = self.ax.from[u];
        let (j0, j1, wy) = self.ay.from[v];
        if wx == 0.0 && wy == 0.0 {
            return at(i0, j0);
        }
        let south = at(i0, j0) * (1.0 - wx) + at(i1, j0) * wx;
        let north = at(i0, j1) * (1.0 - wx) + at(i1, j1) * wx;
        south * (1.0 - wy) + north * wy
    }

    /// Place `p`'s bottom and top at node (u, v).
    fn span(&self, p: usize, u: usize, v: usize) -> (f64, f64) {
        (
            self.height(p.checked_sub(1), u, v),
            self.height(Some(p), u, v),
        )
    }

    fn present(&self, p: usize, u: usize, v: usize) -> bool {
        let (b, t) = self.span(p, u, v);
        t > b
    }

    /// True where the cut removes quad (u, v).
    fn removed(&self, u: usize, v: usize) -> bool {
        let x = 0.5 * (self.ax.at[u] + self.ax.at[u + 1]);
        let y = 0.5 * (self.ay.at[v] + self.ay.at[v + 1]);
        match self.cut {
            [Some(cx), Some(cy)] => x > cx && y < cy,
            [Some(cx), None] => x > cx,
            [None, Some(cy)] => y < cy,
            [None, None] => false,
        }
    }

    /// The leaves the cut keeps, as (u, v, width, height) in quads: the kept part is one or
    /// two rectangles of quads, each with a quadtree of its own, so that leaves line up with
    /// the cut.
    fn leaves(&self) -> Vec<Leaf> {
        let (qx, qy) = (self.ax.quads(), self.ay.quads());
        // The first quad east of the x cut, and the first north of the y cut.
        let east = self.cut[0].map_or(qx, |c| self.ax.at.partition_point(|&x| x < c).min(qx));
        let north = self.cut[1].map_or(0, |c| self.ay.at.partition_point(|&y| y < c).min(qy));
        let rects = match self.cut {
            [Some(_), Some(_)] => vec![[0, 0, east, qy], [east, north, qx, qy]],
            [Some(_), None] => vec![[0, 0, east, qy]],
            [None, Some(_)] => vec![[0, north, qx, qy]],
            [None, None] => vec![[0, 0, qx, qy]],
        };
        let mut leaves = Vec::new();
        for rect in rects.into_iter().filter(|r| r[0] < r[2] && r[1] < r[3]) {
            let mut side = 1;
            while side < (rect[2] - rect[0]).max(rect[3] - rect[1]) {
                side *= 2;
            }
            self.build(rect, rect[0], rect[1], side, &mut leaves);
        }
        leaves
    }

    /// The leaves of the square of side `s` at (u, v), cut to `rect` (its first quads and the
    /// ends of its ranges).
    fn build(&self, rect: [usize; 4], u: usize, v: usize, s: usize, leaves: &mut Vec<Leaf>) {
        if u >= rect[2] || v >= rect[3] {
            return;
        }
        let (w, h) = (s.min(rect[2] - u), s.min(rect[3] - v));
        if s == 1 || self.uniform(u, v, w, h) {
            leaves.push((u, v, w, h));
            return;
        }
        let h = s / 2;
        for (a, b) in [(u, v), (u + h, v), (u, v + h), (u + h, v + h)] {
            self.build(rect, a, b, h, leaves);
        }
    }

    /// True where a block of `w` x `h` quads can be one leaf: every place is present at all of
    /// its nodes or at none, with its top a plane over it.
    fn uniform(&self, u: usize, v: usize, w: usize, h: usize) -> bool {
        let (x0, x1) = (self.ax.at[u], self.ax.at[u + w]);
        let (y0, y1) = (self.ay.at[v], self.ay.at[v + h]);
        (0..self.stack.places.len()).all(|p| {
            let here = self.present(p, u, v);
            let h00 = self.height(Some(p), u, v);
            let gx = (self.height(Some(p), u + w, v) - h00) / (x1 - x0);
            let gy = (self.height(Some(p), u, v + h) - h00) / (y1 - y0);
            (v..=v + h).all(|b| {
                (u..=u + w).all(|a| {
                    let plane = h00 + gx * (self.ax.at[a] - x0) + gy * (self.ay.at[b] - y0);
                    (self.height(Some(p), a, b) - plane).abs() <= FLAT_M
                        && self.present(p, a, b) == here
                })
            })
        })
    }

    /// The nodes around a leaf, counter-clockwise from its south-west corner: its corners and
    /// every corner of another leaf on its sides. With each, the quad across the side that
    /// follows it, if any is there.
    fn ring(&self, (u, v, w, h): Leaf, mask: &[bool]) -> Vec<(Node, Option<Node>)> {
        let (qx, qy) = (self.ax.quads(), self.ay.quads());
        let mut ring = Vec::with_capacity(8);
        let mut side =
            |nodes: &mut dyn Iterator<Item = (usize, usize)>,
             across: &dyn Fn((usize, usize)) -> Option<(usize, usize)>| {
                for (k, n) in nodes.enumerate() {
                    if k == 0 || mask[self.index(n.0, n.1)] {
                        ring.push((n, across(n)));
                    }
                }
            };
        side(&mut (u..u + w).map(|a| (a, v)), &|(a, _)| {
            v.checked_sub(1).map(|b| (a, b))
        });
        side(&mut (v..v + h).map(|b| (u + w, b)), &|(_, b)| {
            (u + w < qx).then_some((u + w, b))
        });
        side(&mut (u + 1..=u + w).rev().map(|a| (a, v + h)), &|(a, _)| {
            (v + h < qy).then_some((a - 1, v + h))
        });
        side(&mut (v + 1..=v + h).rev().map(|b| (u, b)), &|(_, b)| {
            u.checked_sub(1).map(|a| (a, b - 1))
        });
        ring
    }

    /// The triangles of every leaf the cut keeps, and the walls on its sides that face the
    /// box's outside or the cut.
    fn plan(&self) -> Plan {
        let leaves = self.leaves();
        let mut mask = vec![false; self.ax.len() * self.ay.len()];
        for &(u, v, w, h) in &leaves {
            for (a, b) in [(u, v), (u + w, v), (u + w, v + h), (u, v + h)] {
                mask[self.index(a, b)] = true;
            }
        }
        let number = |(u, v): Node| self.index(u, v) as u32;
        let mut plan = Plan {
            triangles: Vec::new(),
            walls: Vec::new(),
        };
        for &leaf in &leaves {
            let ring = self.ring(leaf, &mask);
            plan.triangles
                .extend(triangulate(leaf, &ring).into_iter().map(|t| t.map(number)));
            for k in 0..ring.len() {
                let (a, across) = ring[k];
                if across.is_none_or(|(i, j)| self.removed(i, j)) {
                    plan.walls
                        .push([number(a), number(ring[(k + 1) % ring.len()].0)]);
                }
            }
        }
        plan
    }

    /// Place `p`'s solid, raised by `raise`, into `mesh`.
    fn solid(&self, p: usize, raise: f64, plan: &Plan, mesh: &mut LayerMesh) {
        let n = self.ax.len() * self.ay.len();
        let nx = self.ax.len();
        let span: Vec<(f64, f64)> = (0..n).map(|k| self.span(p, k % nx, k / nx)).collect();
        let present = |k: u32| {
            let (b, t) = span[k as usize];
            t > b
        };
        // Vertex numbers of the nodes' tops and bottoms (`u32::MAX` for none yet); where the
        // layer has no thickness, its top is its bottom.
        let mut slots = vec![[u32::MAX; 2]; n];
        let mut vertex = |k: u32, top: bool, mesh: &mut LayerMesh| -> u32 {
            let (b, t) = span[k as usize];
            let (slot, z) = if top && t > b {
                (&mut slots[k as usize][1], t)
            } else {
                (&mut slots[k as usize][0], b)
            };
            if *slot == u32::MAX {
                *slot = mesh.positions.len() as u32;
                let (u, v) = (k as usize % nx, k as usize / nx);
                mesh.positions
                    .push([self.ax.at[u], self.ay.at[v], z + raise]);
            }
            *slot
        };
        let mut tops = Vec::new();
        let mut bottoms = Vec::new();
        for tri in &plan.triangles {
            if !tri.iter().any(|&k| present(k)) {
                continue;
            }
            let t = tri.map(|k| vertex(k, true, mesh));
            let b = tri.map(|k| vertex(k, false, mesh));
            tops.push(t);
            bottoms.push([b[0], b[2], b[1]]);
        }
        let mut walls = Vec::new();
        for &[a, b] in &plan.walls {
            let (ta, tb) = (present(a), present(b));
            if !ta && !tb {
                continue;
            }
            let [bot_a, bot_b, top_a, top_b] = [
                vertex(a, false, mesh),
                vertex(b, false, mesh),
                vertex(a, true, mesh),
                vertex(b, true, mesh),
            ];
            if tb {
                walls.push([bot_a, bot_b, top_b]);
            }
            if ta {
                walls.push([bot_a, top_b, top_a]);
            }
        }
        mesh.top_triangles = tops.len();
        mesh.triangles = tops;
        mesh.triangles.extend(bottoms);
        mesh.triangles.extend(walls);
    }
}

/// The signed volume a closed mesh encloses (positive when its triangles face outward).
pub fn enclosed_volume(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|k| positions[k as usize]);
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0
        })
        .sum()
}
