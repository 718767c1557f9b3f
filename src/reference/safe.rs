//! Safe distances inside the mesh: a coarse grid whose nodes inside the
//! closed mesh hold a lower bound of their distance to the surface, so that
//! a ball around a point deep in the cloud is known to be inside without a
//! BVH query ([`super::Tracker`]: free flights and shadow rays start with
//! the ball, and query the mesh's crossings only past it).
//!
//! Node n at `origin + (i, j, k)·cell` holds D(n) = the exact Euclidean
//! distance to the triangles (closest-point query, capped at
//! [`CAP_CELLS`] cells, so a capped value is still a lower bound) minus a
//! margin for the f32 rounding of the crossings, when n is inside, and 0
//! outside. Inside/outside of a node comes from one crossing ray per row of
//! nodes along +x (the repaired crossings, as the distance field's build),
//! exact for the closed meshes the scene loader accepts. For a point p with
//! nearest node n, `safe(p) = D(n) − |p − n|`: when positive, the ball of
//! that radius around p lies in the surface-free ball of n, on n's side:
//! inside (for any node n, so the rounding of "nearest" cannot break it).

use glam::DVec3;
use rayon::prelude::*;

use crate::geometry::CloudGeometry;

/// Nodes along the longest axis of the mesh bounds.
pub const RESOLUTION: usize = 32;
/// Closest-point queries stop at this many cells (the bound is then the cap).
pub const CAP_CELLS: f64 = 6.0;

/// The grid (module docs).
#[derive(Clone, Debug)]
pub struct SafeGrid {
    origin: DVec3,
    cell: f64,
    inv_cell: f64,
    dims: [usize; 3],
    d: Vec<f32>,
}

impl SafeGrid {
    /// The grid of `geo`'s mesh, or `None` for an empty or flat mesh.
    pub fn build(geo: &CloudGeometry) -> Option<SafeGrid> {
        let (lo, hi) = geo.bounds();
        let ext = (hi - lo).as_dvec3();
        if !ext.is_finite() || ext.max_element() <= 0.0 {
            return None;
        }
        let cell = ext.max_element() / (RESOLUTION - 1) as f64;
        let origin = lo.as_dvec3() - DVec3::splat(cell);
        let dims = [0, 1, 2].map(|a| (ext[a] / cell).ceil() as usize + 3);
        // the crossings' f32 positions and the f32 distances
        let margin = 1e-4 * ext.max_element() + 1e-3;
        let cap = CAP_CELLS * cell;
        let bvh = geo.bvh();
        let rows: Vec<Vec<f32>> = (0..dims[1] * dims[2])
            .into_par_iter()
            .map(|r| {
                let (j, k) = (r % dims[1], r / dims[1]);
                let y = origin.y + j as f64 * cell;
                let z = origin.z + k as f64 * cell;
                let inside = bvh.inside_on_row(origin.x, y, z, cell, dims[0]);
                let mut row = vec![0f32; dims[0]];
                for (i, v) in row.iter_mut().enumerate() {
                    let inside = inside[i];
                    if inside {
                        let p = DVec3::new(origin.x + i as f64 * cell, y, z);
                        let dist = bvh
                            .closest_point(p.as_vec3(), cap as f32)
                            .map_or(cap, |(d, _)| d as f64);
                        *v = (dist - margin).max(0.0) as f32;
                    }
                }
                row
            })
            .collect();
        let mut d = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
        for row in rows {
            d.extend(row);
        }
        Some(SafeGrid {
            origin,
            cell,
            inv_cell: 1.0 / cell,
            dims,
            d,
        })
    }

    /// A radius r ≥ 0 such that the ball of radius r around `p` is inside
    /// the mesh (0 when unknown: near the surface or outside).
    #[inline]
    pub fn safe(&self, p: DVec3) -> f64 {
        // the node nearest p (any node gives a valid ball: the rule holds
        // for every node), ⌊g + ½⌋ by truncation of a non-negative value;
        // NaN and points beyond the nodes fail the range test
        let g = (p - self.origin) * self.inv_cell + DVec3::splat(0.5);
        let n = self.dims.map(|n| n as f64);
        if !(g.x >= 0.0 && g.y >= 0.0 && g.z >= 0.0 && g.x < n[0] && g.y < n[1] && g.z < n[2]) {
            return 0.0;
        }
        let (x, y, z) = (g.x as usize, g.y as usize, g.z as usize);
        let dn = self.d[x + self.dims[0] * (y + self.dims[1] * z)] as f64;
        if dn <= 0.0 {
            return 0.0;
        }
        let node = self.origin + DVec3::new(x as f64, y as f64, z as f64) * self.cell;
        (dn - (p - node).length()).max(0.0)
    }
}
