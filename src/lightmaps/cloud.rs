//! The renderer's per-frame entry point: the light maps of a scene's cloud
//! ([`CloudGeometry`]: mesh, BVH, optional Hypertexture).
//!
//! ```toml
//! [render]
//! lightmap_resolution = 512      # W = H (any value ≥ 4; docs/lightmaps.md)
//! [cloud]
//! iso_level = 0.5                # ρ0: Zmin is the first point where ρ > ρ0
//! [cloud.hypertexture]
//! enabled = true                 # Zmin marched through the narrow band
//! depth_m = 100.0                # h: the band; the march reaches 4h along the light
//! ```

use super::caster::{Density, Hypertexture};
use super::maps::{LightMapSettings, LightMaps};
use super::mesh_caster::NormalMode;
use crate::geometry::CloudGeometry;
use crate::scene::Scene;
use glam::Vec3;

impl Density for crate::geometry::Hypertexture {
    #[inline]
    fn density(&self, p: Vec3) -> f32 {
        crate::geometry::Hypertexture::density(self, p)
    }

    #[inline]
    fn iso_bound(&self, rho0: f32) -> f32 {
        crate::geometry::Hypertexture::iso_bound(self, rho0)
    }

    /// The lazy-octave test with the noise-cell cache
    /// ([`crate::geometry::Hypertexture::density_if_above_cached`]).
    #[inline]
    fn density_if_above(
        &self,
        p: Vec3,
        key: f32,
        cache: &mut crate::geometry::noise::FbmCache,
    ) -> Option<f32> {
        crate::geometry::Hypertexture::density_if_above_cached(self, p, key, cache)
    }
}

/// How far below each mesh entry the Zmin march reaches, in layer depths h.
/// ρ = 1 below depth h (the core), so every ray that meets the core within
/// this distance finds ρ > ρ0 there; 4h covers light up to 75.5° from the
/// surface normal.
pub const MARCH_DEPTHS: f32 = 4.0;

impl LightMapSettings {
    /// `W = H = render.lightmap_resolution`, checked against the light-map
    /// range with an error that names the scene file and field.
    pub fn from_scene(scene: &Scene) -> crate::Result<Self> {
        Self::checked(
            scene,
            scene.render.lightmap_resolution,
            "render.lightmap_resolution",
        )
    }

    /// The sky and ground lights' maps: `W = H =
    /// render.diffuse_lightmap_resolution`, left out
    /// `render.lightmap_resolution` (then the same as [`Self::from_scene`]).
    pub fn diffuse_from_scene(scene: &Scene) -> crate::Result<Self> {
        match scene.render.diffuse_lightmap_resolution {
            Some(n) => Self::checked(scene, n, "render.diffuse_lightmap_resolution"),
            None => Self::from_scene(scene),
        }
    }

    fn checked(scene: &Scene, n: u32, field: &str) -> crate::Result<Self> {
        let n = n as usize;
        if !(super::frame::MIN_RESOLUTION..=super::frame::MAX_RESOLUTION).contains(&n) {
            return Err(crate::Error::input(
                &scene.source,
                field,
                format!(
                    "{n} texels is outside [{}, {}]",
                    super::frame::MIN_RESOLUTION,
                    super::frame::MAX_RESOLUTION
                ),
                "use e.g. 512 (the paper's size; any value in range)",
            ));
        }
        Ok(LightMapSettings {
            width: n,
            height: n,
        })
    }
}

/// The Hypertexture march [`LightMaps::build_cloud`] uses for `cloud`:
/// ρ0 = `cloud.iso_level`, step = the distance field's voxel (the paper's
/// "first voxel with ρ > ρ0"), reach = `MARCH_DEPTHS`·h. `None` without a
/// Hypertexture.
pub fn cloud_march(cloud: &CloudGeometry) -> Option<Hypertexture<'_>> {
    cloud.hypertexture().map(|h| Hypertexture {
        density: h,
        rho0: cloud.iso_level(),
        step: h.field().voxel(),
        max_distance: MARCH_DEPTHS * h.params().depth,
    })
}

impl LightMaps {
    /// The light maps of a scene's cloud for a sun toward `to_sun`: the mesh
    /// rasterised from the light ([`LightMaps::build_mesh`], smooth corner
    /// normals), Zmin marched through the Hypertexture when the scene has one
    /// ([`cloud_march`]). The paper rebuilds these every frame.
    pub fn build_cloud(
        cloud: &CloudGeometry,
        to_sun: Vec3,
        settings: &LightMapSettings,
    ) -> crate::Result<Self> {
        let march = cloud_march(cloud);
        LightMaps::build_mesh(
            cloud.mesh(),
            to_sun,
            settings,
            NormalMode::Smooth,
            march.as_ref(),
        )
    }

    /// The two light sets of one axis, `(build_cloud(axis), build_cloud(−axis))`:
    /// for the sky (`axis = +y`, light from above) and the ground
    /// (`−y`, from below) of paper §8.1. Bit-identical to the two calls
    /// (tested); the two builds run side by side ([`rayon::join`]), which
    /// fills the cores where one build's parallel bands leave them idle.
    ///
    /// Why it does not share more: the two Zmin marches start at opposite
    /// mesh entries and reach `MARCH_DEPTHS·h` each, so along a vertical ray
    /// they sample disjoint stretches (and even where a thin part lets them
    /// overlap, their samples sit at different offsets): no density
    /// evaluation is common to both. Only the mesh rasterisation could be
    /// shared (the two frames are mirror images), and it is a small part of
    /// the build (docs/performance.md, "Light maps").
    pub fn build_cloud_pair(
        cloud: &CloudGeometry,
        axis: Vec3,
        settings: &LightMapSettings,
    ) -> crate::Result<(Self, Self)> {
        let (a, b) = rayon::join(
            || LightMaps::build_cloud(cloud, axis, settings),
            || LightMaps::build_cloud(cloud, -axis, settings),
        );
        Ok((a?, b?))
    }
}
