//! A scene's cloud geometry: the mesh its `[cloud]` table describes at an
//! animation time, and [`CloudGeometry::build`] (mesh, BVH and, when the
//! scene turns it on, the hypertexture with its distance field).

use glam::Vec3;

use super::{available_memory_bytes, Scene, Shape};
use crate::geometry::field_cache::{self, CacheUse};
use crate::geometry::generate;
use crate::geometry::hypertexture::{Hypertexture, HypertextureParams};
use crate::geometry::{CloudGeometry, Mesh};
use crate::Result;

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
                turrets: s.turrets,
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
        Ok(Self::build_at_cached(scene, time, None)?.0)
    }

    /// [`CloudGeometry::build_at`] with the distance field read from, or
    /// stored in, the cache in `cache_dir` ([`crate::geometry::field_cache`];
    /// the same bits as a build) when the mesh is static; also says what the
    /// cache did.
    pub fn build_at_cached(
        scene: &Scene,
        time: f32,
        cache_dir: Option<&std::path::Path>,
    ) -> Result<(CloudGeometry, CacheUse)> {
        let (mesh, warnings) = scene_mesh(scene, time)?;
        let geometry = CloudGeometry::new(
            mesh,
            scene.cloud.iso_level,
            scene.cloud.droplets().extinction(),
            warnings,
        );
        let ht = &scene.cloud.hypertexture;
        if !ht.enabled {
            return Ok((geometry, CacheUse::Off));
        }
        // an animated mesh is new every frame: nothing to reuse
        let dir = cache_dir.filter(|_| !Self::mesh_is_animated(scene));
        let mut used = CacheUse::Off;
        let geometry = geometry.with_hypertexture(|mesh, bvh| {
            let limit = available_memory_bytes().map_or(u64::MAX, |a| a / 10 * 9);
            let (field, u) = field_cache::build_cached(
                mesh,
                bvh,
                ht.depth_m,
                scene.render.distance_field_resolution,
                limit,
                dir,
            )?;
            used = u;
            Ok::<_, crate::Error>(Hypertexture::new(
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
        })?;
        Ok((geometry, used))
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
        } else {
            self.set_noise_offset(scene.cloud.hypertexture.wind * time);
        }
        Ok(())
    }
}
