//! [`LightCaster`] over the geometry module's mesh BVH.
//!
//! Crossings come from [`Bvh::crossings`] (watertight triangle test, sorted,
//! repaired so entries and exits alternate). The normal reported with each
//! crossing is, by [`NormalMode`]:
//! - `Smooth` (default): the barycentric interpolation of area-weighted
//!   vertex normals at the hit point, as a GPU rasterising the mesh with
//!   vertex normals into the normal map would give; where the interpolated
//!   normal would face the wrong way for the crossing (entries must face
//!   against the light, exits along it — possible on grazing triangles) the
//!   triangle's own normal is used instead;
//! - `Flat`: the triangle's geometric normal `(v1 − v0) × (v2 − v0)`, unit.

use super::caster::{CastResult, Crossing, LightCaster};
use super::frame::dot3;
use crate::geometry::{Bvh, Mesh, Ray};
use glam::Vec3;
use std::cell::RefCell;

/// Which surface normal the mesh caster reports (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NormalMode {
    /// Interpolated area-weighted vertex normals.
    #[default]
    Smooth,
    /// Per-triangle geometric normals.
    Flat,
}

/// A closed mesh and its BVH as a light caster.
#[derive(Debug)]
pub struct MeshCaster<'a> {
    bvh: &'a Bvh,
    mesh: &'a Mesh,
    mode: NormalMode,
    vertex_normals: Vec<Vec3>,
}

thread_local! {
    /// Per-thread buffer for the BVH's crossings (no allocation per texel).
    static SCRATCH: RefCell<Vec<crate::geometry::Crossing>> = const { RefCell::new(Vec::new()) };
}

impl<'a> MeshCaster<'a> {
    /// Wraps `bvh`, which must have been built from `mesh` (triangle indices
    /// of its crossings refer to `mesh`). Vertex normals are accumulated in
    /// triangle order (deterministic) when `mode` is `Smooth`.
    pub fn new(bvh: &'a Bvh, mesh: &'a Mesh, mode: NormalMode) -> Self {
        let mut vertex_normals = Vec::new();
        if mode == NormalMode::Smooth {
            vertex_normals = vec![Vec3::ZERO; mesh.positions.len()];
            for (t, tri) in mesh.triangles.iter().enumerate() {
                let [a, b, c] = mesh.corners(t);
                // |cross| = 2·area: the sum is area-weighted.
                let n = (b - a).cross(c - a);
                for &v in tri {
                    vertex_normals[v as usize] += n;
                }
            }
            for n in &mut vertex_normals {
                *n = n.normalize_or_zero();
            }
        }
        MeshCaster {
            bvh,
            mesh,
            mode,
            vertex_normals,
        }
    }

    /// The mesh vertices: the tightest points to fit the light frame to.
    pub fn enclosing_points(&self) -> &[Vec3] {
        &self.mesh.positions
    }

    /// Normal at point `p` on triangle `tri` for a crossing that enters
    /// (`entering`) or leaves, along `dir`.
    fn normal_at(&self, tri: usize, p: Vec3, dir: Vec3, entering: bool) -> Vec3 {
        let [a, b, c] = self.mesh.corners(tri);
        let face = (b - a).cross(c - a).normalize_or_zero();
        if self.mode == NormalMode::Flat {
            return face;
        }
        // Barycentric coordinates of p (Ericson, Real-Time Collision Detection §3.4).
        let (v0, v1, v2) = (b - a, c - a, p - a);
        let (d00, d01, d11) = (v0.dot(v0), v0.dot(v1), v1.dot(v1));
        let (d20, d21) = (v2.dot(v0), v2.dot(v1));
        let den = d00 * d11 - d01 * d01;
        if den.is_nan() || den <= 0.0 {
            return face;
        }
        let v = ((d11 * d20 - d01 * d21) / den).clamp(0.0, 1.0);
        let w = ((d00 * d21 - d01 * d20) / den).clamp(0.0, 1.0 - v);
        let u = 1.0 - v - w;
        let ix = self.mesh.triangles[tri];
        let n = (self.vertex_normals[ix[0] as usize] * u
            + self.vertex_normals[ix[1] as usize] * v
            + self.vertex_normals[ix[2] as usize] * w)
            .normalize_or_zero();
        let d = dot3(n, dir);
        if (entering && d < 0.0) || (!entering && d > 0.0) {
            n
        } else {
            face
        }
    }
}

impl LightCaster for MeshCaster<'_> {
    fn cast(&self, origin: Vec3, dir: Vec3, out: &mut CastResult) {
        SCRATCH.with(|s| {
            let mut s = s.borrow_mut();
            self.bvh.crossings(&Ray::new(origin, dir), &mut s);
            for c in s.iter() {
                let p = origin + dir * c.t;
                let normal = self.normal_at(c.triangle as usize, p, dir, c.entering);
                out.crossings.push(Crossing { t: c.t, normal });
            }
        });
    }
}
