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
///
/// The fields are private: the BVH and the hypertexture's distance field
/// are derived from the mesh, so they are built together
/// ([`CloudGeometry::new`], then [`CloudGeometry::with_hypertexture`]) and
/// read through accessors, never replaced one without the other.
#[derive(Clone, Debug)]
pub struct CloudGeometry {
    mesh: Mesh,
    bvh: Bvh,
    hypertexture: Option<Hypertexture>,
    iso_level: f32,
    extinction: f32,
    warnings: Vec<String>,
}

impl CloudGeometry {
    /// The geometry of a closed, outward-wound mesh (world space, metres):
    /// its BVH is built here. No hypertexture (ρ = 1 inside the mesh) until
    /// [`CloudGeometry::with_hypertexture`]. `iso_level` is the surface's
    /// ρ0 (§6.1), `extinction` the core's κ (m⁻¹), `warnings` the mesh's
    /// named warnings.
    pub fn new(mesh: Mesh, iso_level: f32, extinction: f32, warnings: Vec<String>) -> Self {
        let bvh = Bvh::build(&mesh);
        CloudGeometry {
            mesh,
            bvh,
            hypertexture: None,
            iso_level,
            extinction,
            warnings,
        }
    }

    /// Adds the density layer, built by `build` from this geometry's mesh
    /// and BVH (its distance field must be theirs).
    pub fn with_hypertexture<E>(
        mut self,
        build: impl FnOnce(&Mesh, &Bvh) -> Result<Hypertexture, E>,
    ) -> Result<Self, E> {
        self.hypertexture = Some(build(&self.mesh, &self.bvh)?);
        Ok(self)
    }

    /// The closed, outward-wound mesh (world space, metres).
    #[inline]
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Ray queries on [`CloudGeometry::mesh`].
    #[inline]
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// The density layer; `None` when `cloud.hypertexture.enabled = false`
    /// (then no distance field is built and no noise is evaluated).
    #[inline]
    pub fn hypertexture(&self) -> Option<&Hypertexture> {
        self.hypertexture.as_ref()
    }

    /// Moves the hypertexture's noise to `offset` (m; the wind's
    /// displacement at an animation time). Nothing else depends on it; a
    /// no-op without a hypertexture.
    pub fn set_noise_offset(&mut self, offset: Vec3) {
        if let Some(h) = &mut self.hypertexture {
            h.set_offset(offset);
        }
    }

    /// Iso-level ρ0 of the surface (§6.1).
    #[inline]
    pub fn iso_level(&self) -> f32 {
        self.iso_level
    }

    /// Extinction of the homogeneous core κ = N0 π r_e² (eq. 4), m⁻¹.
    #[inline]
    pub fn extinction(&self) -> f32 {
        self.extinction
    }

    /// Named mesh warnings (e.g. degenerate triangles), for the user.
    #[inline]
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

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
