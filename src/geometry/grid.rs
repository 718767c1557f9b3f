//! A uniform grid over a [`Bvh`]'s triangles that gives a ray's inside
//! intervals lazily, cell by cell ([`GridWalk`]): a query that needs only
//! the first few metres of a ray (a free flight that collides there, a
//! shadow ray that Russian roulette ends) pays only for the cells it
//! reaches, where [`Bvh::crossings`] finds every crossing of the whole ray.
//!
//! **Build.** The grid's box is the mesh's bounds grown by a fraction of
//! a cell; the cell is 1.5 times the median triangle's largest extent
//! (within caps on the cell count). Every cell lists the (leaf-order)
//! triangles whose bounding box, grown by a margin of 10⁻³ cell, overlaps
//! it. Every node (cell
//! corner) holds whether it is inside the mesh, from one crossing ray per
//! row of nodes along +x (the repaired crossings, as the distance field's
//! build).
//!
//! **Walk.** The ray is walked cell by cell (Amanatides & Woo 1987, in
//! f64), each cell covering the parameter range `[t_k, t_{k+1})` between
//! the walk's face crossings. A cell without triangles keeps the state
//! (inside or outside) it was entered with. In a cell with triangles each
//! listed triangle whose plane the ray crosses within the cell's range
//! (with a slack of 10⁻² cell / |n · dir|; every triangle where
//! |n · dir| ≤ 10⁻³) is tested with the BVH's watertight test, and its hit
//! counts there when its `t` lies in the cell's range (so exactly once:
//! the ranges tile the ray, and the margin lists a triangle in every cell
//! its hit can fall in). The hits are sorted by `t` (then triangle id) and
//! each sets the state to its kind: an entry (`dir · n < 0`) to inside, an
//! exit to outside. The state at the origin is the state of the nearest
//! lower corner node of its cell, set again by the hits of that cell's
//! triangles on the segment from the node to the origin. A ray that starts
//! outside the grid starts outside.
//!
//! **Against the crossings.** On a closed mesh, away from rays through an
//! edge or a vertex, both give the same intervals (`tests/geometry_bvh.rs`).
//! Where they differ the mesh is degenerate there: two exits farther apart
//! than the merge distance (an open mesh) are repaired by
//! [`Bvh::crossings`] into one interval that ends at the later; the walk
//! ends it at the first.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::bvh::{Bvh, Ray, WoopRay};

/// The cell's edge in units of the median triangle's largest bounding-box
/// extent.
pub const CELL_PER_TRIANGLE: f64 = 1.5;
/// At most this many cells along any axis.
pub const MAX_CELLS_PER_AXIS: usize = 512;
/// At most this many cells in all.
pub const MAX_CELLS: usize = 1 << 22;
/// The box's margin around the mesh's bounds, in cells: an irrational
/// fraction (the plastic number's), so that the node planes miss the
/// bounds' faces, where an axis-aligned mesh has its faces.
const OFFSET: f64 = 0.754_877_666_246_692_7;

/// The grid (module docs).
#[derive(Clone, Debug)]
pub struct CrossingGrid {
    origin: DVec3,
    cell: f64,
    inv_cell: f64,
    dims: [usize; 3],
    /// `start[c]..start[c + 1]`: cell c's range of `slots`.
    start: Vec<u32>,
    /// Leaf-order triangle slots, cell by cell.
    slots: Vec<u32>,
    /// Bit n: node n (`(dims[0] + 1) × (dims[1] + 1) × (dims[2] + 1)`,
    /// x fastest) is inside the mesh.
    inside: Vec<u64>,
    /// Per leaf-order slot, its triangle's plane: the unit normal n and
    /// n·v0 (f64).
    planes: Vec<[f64; 4]>,
}

impl CrossingGrid {
    /// The grid over `bvh`'s triangles; `None` without triangles or for a
    /// mesh whose bounds are not finite.
    pub fn build(bvh: &Bvh) -> Option<CrossingGrid> {
        let tris = &bvh.tris;
        if tris.is_empty() {
            return None;
        }
        let (lo, hi) = bvh.bounds();
        let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
        let ext = hi - lo;
        if !ext.is_finite() {
            return None;
        }
        let mut sizes: Vec<f64> = tris
            .iter()
            .map(|t| {
                let a = t[0].min(t[1]).min(t[2]);
                let b = t[0].max(t[1]).max(t[2]);
                (b - a).max_element() as f64
            })
            .collect();
        let mid = sizes.len() / 2;
        let median = *sizes.select_nth_unstable_by(mid, f64::total_cmp).1;
        let longest = ext.max_element().max(1e-3);
        let mut cell = (CELL_PER_TRIANGLE * median).max(longest / MAX_CELLS_PER_AXIS as f64);
        if cell.is_nan() || cell <= 0.0 {
            cell = longest;
        }
        // a margin of OFFSET cells on every side: the box is larger than
        // the mesh's bounds, and no node plane lies on the bounds' faces
        // (an axis-aligned mesh's faces)
        let dims_of = |cell: f64| {
            [0, 1, 2].map(|a| (((ext[a] + 2.0 * OFFSET * cell) / cell).ceil() as usize).max(1))
        };
        let mut dims = dims_of(cell);
        while dims[0] * dims[1] * dims[2] > MAX_CELLS {
            cell *= 1.25;
            dims = dims_of(cell);
        }
        let origin = lo - DVec3::splat(OFFSET * cell);
        let inv_cell = 1.0 / cell;
        let margin = 1e-3 * cell;
        let cell_range = |t: &[Vec3; 3]| {
            let a = t[0].min(t[1]).min(t[2]).as_dvec3() - DVec3::splat(margin);
            let b = t[0].max(t[1]).max(t[2]).as_dvec3() + DVec3::splat(margin);
            let i = |v: f64, n: usize| ((v * inv_cell).floor().max(0.0) as usize).min(n - 1);
            let ia = [0, 1, 2].map(|k| i(a[k] - origin[k], dims[k]));
            let ib = [0, 1, 2].map(|k| i(b[k] - origin[k], dims[k]));
            (ia, ib)
        };
        let index = |x: usize, y: usize, z: usize| x + dims[0] * (y + dims[1] * z);
        let n_cells = dims[0] * dims[1] * dims[2];
        let mut count = vec![0u32; n_cells];
        for t in tris {
            let (a, b) = cell_range(t);
            for z in a[2]..=b[2] {
                for y in a[1]..=b[1] {
                    for x in a[0]..=b[0] {
                        count[index(x, y, z)] += 1;
                    }
                }
            }
        }
        let mut start = vec![0u32; n_cells + 1];
        let mut acc = 0u32;
        for c in 0..n_cells {
            start[c] = acc;
            acc += count[c];
        }
        start[n_cells] = acc;
        let mut fill = start.clone();
        let mut slots = vec![0u32; acc as usize];
        for (s, t) in tris.iter().enumerate() {
            let (a, b) = cell_range(t);
            for z in a[2]..=b[2] {
                for y in a[1]..=b[1] {
                    for x in a[0]..=b[0] {
                        let c = index(x, y, z);
                        slots[fill[c] as usize] = s as u32;
                        fill[c] += 1;
                    }
                }
            }
        }
        // the nodes' inside bits, one crossing ray per row along +x
        let nd = dims.map(|n| n + 1);
        let rows: Vec<Vec<bool>> = (0..nd[1] * nd[2])
            .into_par_iter()
            .map(|r| {
                let (j, k) = (r % nd[1], r / nd[1]);
                let y = origin.y + j as f64 * cell;
                let z = origin.z + k as f64 * cell;
                bvh.inside_on_row(origin.x, y, z, cell, nd[0])
            })
            .collect();
        let mut inside = vec![0u64; (nd[0] * nd[1] * nd[2]).div_ceil(64)];
        for (r, row) in rows.iter().enumerate() {
            for (i, &b) in row.iter().enumerate() {
                if b {
                    let n = i + nd[0] * r;
                    inside[n / 64] |= 1 << (n % 64);
                }
            }
        }
        let planes = (tris.iter().zip(&bvh.normals))
            .map(|(t, n)| {
                let n = n.as_dvec3();
                [n.x, n.y, n.z, n.dot(t[0].as_dvec3())]
            })
            .collect();
        Some(CrossingGrid {
            origin,
            cell,
            inv_cell,
            dims,
            start,
            slots,
            inside,
            planes,
        })
    }

    /// The cells along each axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The cell's edge, metres.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// The listed triangles, summed over the cells.
    pub fn listed(&self) -> usize {
        self.slots.len()
    }

    #[inline]
    fn cell_slots(&self, c: usize) -> &[u32] {
        &self.slots[self.start[c] as usize..self.start[c + 1] as usize]
    }

    #[inline]
    fn node_inside(&self, i: [usize; 3]) -> bool {
        let n = i[0] + (self.dims[0] + 1) * (i[1] + (self.dims[1] + 1) * i[2]);
        self.inside[n / 64] & (1 << (n % 64)) != 0
    }

    /// Whether `p` is inside the mesh by the walk's rule (module docs): the
    /// state of its cell's lower corner node, set again by the crossings of
    /// the cell's triangles between the node and `p`. False outside the
    /// grid.
    pub fn contains(&self, bvh: &Bvh, p: DVec3) -> bool {
        let g = (p - self.origin) * self.inv_cell;
        let mut i = [0usize; 3];
        for a in 0..3 {
            let v = crate::util::exact::floor(g[a]);
            if !(v >= 0.0 && v < self.dims[a] as f64) {
                return false;
            }
            i[a] = v as usize;
        }
        let mut state = self.node_inside(i);
        let c = i[0] + self.dims[0] * (i[1] + self.dims[1] * i[2]);
        let list = self.cell_slots(c);
        if list.is_empty() {
            return state;
        }
        let node = self.origin + DVec3::new(i[0] as f64, i[1] as f64, i[2] as f64) * self.cell;
        let seg = p - node;
        if seg == DVec3::ZERO {
            return state;
        }
        // the segment node → p as a ray of length 1 in its own units
        let ray = Ray::new(node.as_vec3(), seg.as_vec3());
        let w = WoopRay::new(&ray);
        let mut last = (f32::NEG_INFINITY, u32::MAX);
        for &slot in list {
            let s = slot as usize;
            let t = w.intersect(&bvh.tris[s]);
            if t < 1.0 && (t, bvh.ids[s]) > last {
                let dn = ray.dir.dot(bvh.normals[s]);
                if dn != 0.0 {
                    last = (t, bvh.ids[s]);
                    state = dn < 0.0;
                }
            }
        }
        state
    }

    /// A lazy walk along the ray from `o` (direction `dir`, any length: the
    /// parameter is in units of it) over `[0, t_max]` (module docs).
    pub fn walk<'a>(&'a self, bvh: &'a Bvh, o: DVec3, dir: DVec3, t_max: f64) -> GridWalk<'a> {
        self.walk_from(bvh, o, dir, 0.0, t_max, None)
    }

    /// [`CrossingGrid::walk`] over `[t_min, t_max]` (`0 ≤ t_min ≤ t_max`),
    /// with the state at `o + dir·t_min` given when it is known
    /// (`Some(true)`: the point is inside the mesh, e.g. on a ball known to
    /// be inside, or a collision point), instead of
    /// [`CrossingGrid::contains`] there. The walk starts in the cell of
    /// that point: a ray from a ball of known interior does not walk the
    /// ball's cells.
    pub fn walk_from<'a>(
        &'a self,
        bvh: &'a Bvh,
        o: DVec3,
        dir: DVec3,
        t_min: f64,
        t_max: f64,
        inside: Option<bool>,
    ) -> GridWalk<'a> {
        let ray = Ray::new(o.as_vec3(), dir.as_vec3());
        let mut wk = GridWalk {
            grid: self,
            bvh,
            ray,
            woop: WoopRay::new(&ray),
            o,
            d: dir,
            idx: [0; 3],
            step: [0; 3],
            t_next: [f64::INFINITY; 3],
            t_delta: [f64::INFINITY; 3],
            t_cell: 0.0,
            t_end: -1.0,
            inside: false,
        };
        if !dir.is_finite()
            || dir == DVec3::ZERO
            || t_max.is_nan()
            || !(t_min >= 0.0 && t_min <= t_max)
        {
            return wk;
        }
        // the ray's range in the grid's box (one division per axis: the
        // parameters below are products with 1/dir)
        let inv = DVec3::ONE / dir;
        let (mut t0, mut t1) = (t_min, t_max);
        for a in 0..3 {
            let lo = self.origin[a];
            let hi = lo + self.dims[a] as f64 * self.cell;
            if dir[a] == 0.0 {
                if !(o[a] >= lo && o[a] < hi) {
                    return wk;
                }
            } else {
                let (ta, tb) = ((lo - o[a]) * inv[a], (hi - o[a]) * inv[a]);
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
            }
        }
        if t0.is_nan() || t1.is_nan() || t0 > t1 {
            return wk;
        }
        let p = o + dir * t0;
        for a in 0..3 {
            let n = self.dims[a] as i64;
            let i = (crate::util::exact::floor((p[a] - self.origin[a]) * self.inv_cell) as i64)
                .clamp(0, n - 1);
            wk.idx[a] = i;
            if dir[a] > 0.0 {
                wk.step[a] = 1;
                wk.t_delta[a] = self.cell * inv[a];
                wk.t_next[a] = (self.origin[a] + (i + 1) as f64 * self.cell - o[a]) * inv[a];
            } else if dir[a] < 0.0 {
                wk.step[a] = -1;
                wk.t_delta[a] = -self.cell * inv[a];
                wk.t_next[a] = (self.origin[a] + i as f64 * self.cell - o[a]) * inv[a];
            }
        }
        wk.t_cell = t0;
        wk.t_end = t1;
        // a ray that starts in the box takes the state at its start; one
        // that enters it from outside enters it beyond the mesh's bounds:
        // outside
        wk.inside = t0 == t_min
            && inside.unwrap_or_else(|| {
                self.contains(bvh, if t_min == 0.0 { o } else { o + dir * t_min })
            });
        wk
    }
}

/// The state of a lazy walk along a ray through a [`CrossingGrid`]
/// ([`CrossingGrid::walk`]).
pub struct GridWalk<'a> {
    grid: &'a CrossingGrid,
    bvh: &'a Bvh,
    ray: Ray,
    woop: WoopRay,
    o: DVec3,
    d: DVec3,
    idx: [i64; 3],
    step: [i64; 3],
    t_next: [f64; 3],
    t_delta: [f64; 3],
    /// The start of the current cell's range.
    t_cell: f64,
    /// The end of the walk (the box's far side or `t_max`); negative when
    /// the walk is over.
    t_end: f64,
    inside: bool,
}

impl GridWalk<'_> {
    /// Walks one cell: appends its inside pieces `[a, b)` (in order,
    /// within the cell's range) to `out`, using `hits` as scratch. False
    /// when the walk was already over (nothing appended).
    pub fn advance(&mut self, out: &mut Vec<(f64, f64)>, hits: &mut Vec<(f32, u32, bool)>) -> bool {
        if self.t_end < self.t_cell {
            return false;
        }
        let g = self.grid;
        let a = if self.t_next[0] <= self.t_next[1] {
            if self.t_next[0] <= self.t_next[2] {
                0
            } else {
                2
            }
        } else if self.t_next[1] <= self.t_next[2] {
            1
        } else {
            2
        };
        let last = self.t_next[a] >= self.t_end;
        let (ta, tb) = (self.t_cell, if last { self.t_end } else { self.t_next[a] });
        let c = self.idx[0] as usize
            + g.dims[0] * (self.idx[1] as usize + g.dims[1] * self.idx[2] as usize);
        let list = g.cell_slots(c);
        if list.is_empty() {
            if self.inside && tb > ta {
                out.push((ta, tb));
            }
        } else {
            hits.clear();
            let w = &self.woop;
            // the planes' crossings first: a triangle whose plane the ray
            // crosses well outside the cell's range has no hit there
            let slack = 1e-2 * g.cell;
            for &slot in list {
                let s = slot as usize;
                let [nx, ny, nz, nw] = g.planes[s];
                let nd = nx * self.d.x + ny * self.d.y + nz * self.d.z;
                if nd.abs() > 1e-3 {
                    let tp = (nw - (nx * self.o.x + ny * self.o.y + nz * self.o.z)) / nd;
                    let m = slack / nd.abs();
                    if tp < ta - m || tp > tb + m {
                        continue;
                    }
                }
                let t = w.intersect(&self.bvh.tris[s]);
                let tf = t as f64;
                // the last cell's range is closed: a hit at t_max counts
                if tf >= ta && (tf < tb || (last && tf <= tb)) {
                    let dn = self.ray.dir.dot(self.bvh.normals[s]);
                    if dn != 0.0 {
                        hits.push((t, self.bvh.ids[s], dn < 0.0));
                    }
                }
            }
            hits.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            let mut from = ta;
            for &(t, _, entering) in hits.iter() {
                let t = t as f64;
                if entering && !self.inside {
                    self.inside = true;
                    from = t;
                } else if !entering && self.inside {
                    if t > from {
                        out.push((from, t));
                    }
                    self.inside = false;
                }
            }
            if self.inside && tb > from {
                out.push((from, tb));
            }
        }
        if last {
            self.t_end = -1.0;
            self.t_cell = 0.0;
            return true;
        }
        self.t_cell = tb;
        self.idx[a] += self.step[a];
        if self.idx[a] < 0 || self.idx[a] >= g.dims[a] as i64 {
            self.t_end = -1.0;
            self.t_cell = 0.0;
        } else {
            self.t_next[a] += self.t_delta[a];
        }
        true
    }
}
