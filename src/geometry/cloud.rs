//! [`CloudGeometry`]: everything the light maps and the renderer need to
//! know about the cloud's shape at one animation time — the validated mesh,
//! its BVH, and (only when the scene turns it on) the hypertexture. A
//! scene's cloud is built by `CloudGeometry::build` (in `crate::scene`,
//! which knows the scene; geometry does not depend on it).

use glam::Vec3;

use super::bvh::Bvh;
use super::hypertexture::Hypertexture;
use super::mesh::Mesh;

/// The cloud of a scene at one time: mesh, BVH, optional hypertexture.
#[derive(Clone, Debug)]
pub struct CloudGeometry {
    /// The closed, outward-wound mesh (world space, metres).
    pub mesh: Mesh,
    /// Ray queries on `mesh`.
    pub bvh: Bvh,
    /// The density layer; `None` when `cloud.hypertexture.enabled = false`
    /// (then no distance field is built and no noise is evaluated).
    pub hypertexture: Option<Hypertexture>,
    /// Iso-level ρ0 of the surface (§6.1).
    pub iso_level: f32,
    /// Extinction of the homogeneous core κ = N0 π r_e² (eq. 4), m⁻¹.
    pub extinction: f32,
    /// Named mesh warnings (e.g. degenerate triangles), for the user.
    pub warnings: Vec<String>,
}

impl CloudGeometry {
    /// Mesh bounds (min, max), m.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bvh.bounds()
    }

    /// ρ(p) ∈ [0, 1] anywhere: with the hypertexture, its density (0
    /// outside); without, 1 inside the mesh and 0 outside (a containment ray
    /// test — in a march, prefer [`CloudGeometry::density_inside`] between
    /// the crossings of [`Bvh::crossings`]).
    pub fn density(&self, p: Vec3) -> f32 {
        match &self.hypertexture {
            Some(h) => h.density(p),
            None => {
                if self.bvh.contains(p) {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }

    /// ρ(p) for a point known to be inside the mesh (between an entry and an
    /// exit crossing): 1 without the hypertexture (free), its density with it.
    #[inline]
    pub fn density_inside(&self, p: Vec3) -> f32 {
        match &self.hypertexture {
            Some(h) => h.density(p),
            None => 1.0,
        }
    }
}
