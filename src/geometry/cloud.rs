//! [`CloudGeometry`]: everything the light maps and the renderer need to
//! know about the cloud's shape at one animation time — the validated mesh,
//! its BVH, and (only when the scene turns it on) the hypertexture.

use glam::Vec3;

use super::bvh::Bvh;
use super::distance::DistanceField;
use super::generate;
use super::hypertexture::{Hypertexture, HypertextureParams};
use super::mesh::Mesh;
use crate::scene::{Scene, Shape};
use crate::Result;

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

/// The scene's cloud mesh at `time` (s): generated or loaded, scaled and
/// offset, validated closed and wound outward.
pub fn scene_mesh(scene: &Scene, time: f32) -> Result<(Mesh, Vec<String>)> {
    let c = &scene.cloud;
    let mut mesh = match c.shape {
        Shape::Mesh => {
            // The loader resolved and checked the path.
            let p = c.mesh.clone().unwrap_or_default();
            Mesh::load_obj(&p)?
        }
        Shape::Sphere => {
            let s = c.sphere.clone().unwrap_or_default();
            generate::icosphere(s.center, s.radius, s.subdivisions)
        }
        Shape::Box => {
            let b = c.box_.clone().unwrap_or_default();
            generate::box_mesh(b.min, b.max)
        }
        Shape::Cumulus => {
            let s = c.cumulus.clone().unwrap_or_default();
            generate::cumulus(&generate::CumulusParams {
                radius: s.radius,
                base: s.base,
                spheres: s.spheres,
                cells: s.cells,
                seed: s.seed,
            })
        }
        Shape::Stratocumulus => {
            let s = c.stratocumulus.clone().unwrap_or_default();
            generate::stratocumulus(
                &generate::StratocumulusParams {
                    size: s.size,
                    base: s.base,
                    thickness: s.thickness,
                    amplitude: s.amplitude,
                    frequency: s.frequency,
                    octaves: s.octaves,
                    cells: s.cells,
                    seed: s.seed,
                    evolution: s.evolution,
                },
                time,
            )
        }
    };
    if c.scale != 1.0 || c.offset != Vec3::ZERO {
        mesh.transform(Vec3::splat(c.scale), c.offset);
    }
    let file = match (&c.shape, &c.mesh) {
        (Shape::Mesh, Some(p)) => p.clone(),
        _ => scene.source.clone(),
    };
    let warnings = mesh.validate_closed(&file)?;
    Ok((mesh, warnings))
}

impl CloudGeometry {
    /// The cloud of `scene` at `scene.time`.
    pub fn build(scene: &Scene) -> Result<CloudGeometry> {
        Self::build_at(scene, scene.time)
    }

    /// The cloud of `scene` at `time` (s): for animations, rebuilt per frame
    /// as the paper does (mesh, BVH and distance field).
    pub fn build_at(scene: &Scene, time: f32) -> Result<CloudGeometry> {
        let (mesh, warnings) = scene_mesh(scene, time)?;
        let bvh = Bvh::build(&mesh);
        let ht = &scene.cloud.hypertexture;
        let hypertexture = if ht.enabled {
            let limit = crate::scene::available_memory_bytes().map_or(u64::MAX, |a| a / 10 * 9);
            let field = DistanceField::build(
                &mesh,
                &bvh,
                ht.depth_m,
                scene.render.distance_field_resolution,
                limit,
            )?;
            Some(Hypertexture::new(
                field,
                HypertextureParams {
                    depth: ht.depth_m,
                    frequency: ht.frequency,
                    octaves: ht.octaves,
                    amplitude: ht.amplitude,
                    sharpness: ht.sharpness,
                    seed: ht.seed,
                    offset: ht.wind * time,
                },
            ))
        } else {
            None
        };
        Ok(CloudGeometry {
            mesh,
            bvh,
            hypertexture,
            iso_level: scene.cloud.iso_level,
            extinction: scene.cloud.droplets().extinction(),
            warnings,
        })
    }

    /// True when the scene's mesh changes with time (the stratocumulus):
    /// then a new frame needs a new mesh, BVH and distance field.
    pub fn mesh_is_animated(scene: &Scene) -> bool {
        scene.cloud.shape == Shape::Stratocumulus
    }

    /// Brings the geometry to animation time `time` (s), rebuilding only
    /// what depends on it: for a static mesh only the hypertexture noise
    /// moves (free); an animated mesh is rebuilt with its BVH and field.
    pub fn update_time(&mut self, scene: &Scene, time: f32) -> Result<()> {
        if Self::mesh_is_animated(scene) {
            *self = Self::build_at(scene, time)?;
        } else if let Some(h) = &mut self.hypertexture {
            h.set_offset(scene.cloud.hypertexture.wind * time);
        }
        Ok(())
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
