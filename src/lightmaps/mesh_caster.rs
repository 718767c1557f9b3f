//! [`LightCaster`] over the geometry module's mesh BVH.
//!
//! Crossings come from [`Bvh::crossings`] (watertight triangle test, sorted,
//! repaired so entries and exits alternate). The normal reported with each
//! crossing is, by [`NormalMode`]:
//! - `Smooth` (default): the barycentric interpolation at the hit point of
//!   area-weighted corner normals with a 60° crease angle
//!   ([`corner_normals`]), as a GPU rasterising the mesh with vertex normals
//!   into the normal map would give; where the interpolated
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
    /// Interpolated area-weighted corner normals (60° crease angle).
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
    corner_normals: Vec<[Vec3; 3]>,
}

thread_local! {
    /// Per-thread buffer for the BVH's crossings (no allocation per texel).
    static SCRATCH: RefCell<Vec<crate::geometry::Crossing>> = const { RefCell::new(Vec::new()) };
}

impl<'a> MeshCaster<'a> {
    /// Wraps `bvh`, which must have been built from `mesh` (triangle indices
    /// of its crossings refer to `mesh`). Corner normals are accumulated in
    /// triangle order (deterministic) when `mode` is `Smooth`.
    pub fn new(bvh: &'a Bvh, mesh: &'a Mesh, mode: NormalMode) -> Self {
        let corner_normals = match mode {
            NormalMode::Smooth => corner_normals(mesh),
            NormalMode::Flat => Vec::new(),
        };
        MeshCaster {
            bvh,
            mesh,
            mode,
            corner_normals,
        }
    }

    /// The mesh vertices: the tightest points to fit the light frame to.
    pub fn enclosing_points(&self) -> &[Vec3] {
        &self.mesh.positions
    }

    /// Normal at point `p` on triangle `tri` for a crossing that enters
    /// (`entering`) or leaves, along `dir`.
    fn normal_at(&self, tri: usize, p: Vec3, dir: Vec3, entering: bool) -> Vec3 {
        if self.mode == NormalMode::Flat {
            let [a, b, c] = self.mesh.corners(tri);
            return (b - a).cross(c - a).normalize_or_zero();
        }
        // Barycentric coordinates of p (Ericson, Real-Time Collision Detection §3.4).
        let [a, b, c] = self.mesh.corners(tri);
        let (v0, v1, v2) = (b - a, c - a, p - a);
        let (d00, d01, d11) = (v0.dot(v0), v0.dot(v1), v1.dot(v1));
        let (d20, d21) = (v2.dot(v0), v2.dot(v1));
        let den = d00 * d11 - d01 * d01;
        if den.is_nan() || den <= 0.0 {
            return (b - a).cross(c - a).normalize_or_zero();
        }
        let v = ((d11 * d20 - d01 * d21) / den).clamp(0.0, 1.0);
        let w = ((d00 * d21 - d01 * d20) / den).clamp(0.0, 1.0 - v);
        let u = 1.0 - v - w;
        smooth_normal(
            self.mesh,
            &self.corner_normals,
            tri,
            [u, v, w],
            dir,
            entering,
        )
    }
}

/// Cosine of the crease angle (60°) of [`corner_normals`].
pub const CREASE_COS: f32 = 0.5;

/// Per-corner smooth normals of `mesh`, `[triangle][corner]`: at each corner,
/// the normalised sum of the area-weighted normals `(v1 − v0) × (v2 − v0)` of
/// the triangles sharing that vertex whose unit normal is within the crease
/// angle (60°, `CREASE_COS`) of this triangle's. Smooth surfaces (icosphere,
/// cumulus) get smooth normals; sharp edges (a box, the cumulus's flat base)
/// keep exact face normals on each side. Accumulated in triangle order
/// (deterministic).
pub fn corner_normals(mesh: &Mesh) -> Vec<[Vec3; 3]> {
    let nv = mesh.positions.len();
    let raw: Vec<Vec3> = (0..mesh.triangle_count())
        .map(|t| {
            let [a, b, c] = mesh.corners(t);
            (b - a).cross(c - a)
        })
        .collect();
    let unit: Vec<Vec3> = raw.iter().map(|n| n.normalize_or_zero()).collect();
    // Incident triangles per vertex, compressed rows, in triangle order.
    let mut start = vec![0usize; nv + 1];
    for tri in &mesh.triangles {
        for &v in tri {
            start[v as usize + 1] += 1;
        }
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut inc = vec![0u32; start[nv]];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for &v in tri {
            inc[fill[v as usize]] = t as u32;
            fill[v as usize] += 1;
        }
    }
    mesh.triangles
        .iter()
        .enumerate()
        .map(|(t, tri)| {
            tri.map(|v| {
                let mut sum = Vec3::ZERO;
                for &s in &inc[start[v as usize]..start[v as usize + 1]] {
                    if unit[s as usize].dot(unit[t]) >= CREASE_COS {
                        sum += raw[s as usize];
                    }
                }
                sum.normalize_or(unit[t])
            })
        })
        .collect()
}

/// The smooth normal of triangle `tri` at barycentric coordinates `bary`
/// (weights of its three corners) from [`corner_normals`], or its geometric
/// normal where the interpolated one faces the wrong way for a crossing that
/// enters (`entering`: must satisfy `n·dir < 0`) or leaves (`n·dir > 0`).
pub fn smooth_normal(
    mesh: &Mesh,
    corner_normals: &[[Vec3; 3]],
    tri: usize,
    bary: [f32; 3],
    dir: Vec3,
    entering: bool,
) -> Vec3 {
    let cn = &corner_normals[tri];
    let n = (cn[0] * bary[0] + cn[1] * bary[1] + cn[2] * bary[2]).normalize_or_zero();
    let d = dot3(n, dir);
    if (entering && d < 0.0) || (!entering && d > 0.0) {
        n
    } else {
        let [a, b, c] = mesh.corners(tri);
        (b - a).cross(c - a).normalize_or_zero()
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
