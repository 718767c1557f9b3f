//! The lights: the sun, and the sky and ground lights of §8.1 (directional
//! lights toward ±y with their own light maps; §8.1 runs the
//! multiple-scattering algorithm only for them, `render.order1_lights =
//! "all"` single-scatters them too), and the ground plane's shading.

use glam::Vec3;

use super::Kernel;
use crate::lightmaps::{CoverageSat, LightMaps, OpticalDepthMap};

/// A directional light seen through its light maps.
pub struct Light<'a> {
    /// Depth maps built toward `to_light`.
    pub maps: &'a LightMaps,
    /// Unit vector toward the light.
    pub to_light: Vec3,
    /// Irradiance perpendicular to the beam, linear RGB.
    pub irradiance: Vec3,
    /// Whether single scattering is computed for this light: always for the
    /// sun, for the sky and ground lights with `render.order1_lights =
    /// "all"` (the paper runs only the multiple-scattering algorithm for
    /// them: `"sun"`).
    pub single: bool,
    /// The light's optical-depth map (`render.order1_attenuation =
    /// "density"` with a Hypertexture): single scattering attenuates by
    /// its τ instead of κ × `maps.sun_distance`.
    pub tau: Option<&'a OpticalDepthMap>,
    /// The summed-area table of the light's coverage (`render.model =
    /// "finite"`): each group's T is scaled by the share of its collector
    /// on the cloud.
    pub coverage: Option<&'a CoverageSat>,
    /// The cap on this light's collector-search iterations: `render.iterations`
    /// for the sun, `render.diffuse_iterations` (default the same) for the
    /// sky and ground lights.
    pub iterations: u32,
}

/// Ground plane shading: Lambert `albedo/π · (E_sun max(0, s_y) T_cloud + E_sky)`,
/// with the cloud's shadow as the conservative two-stream diffuse
/// transmission `1/(1 + ¾(1 − g)τ)` of the thickness the sun's maps give
/// (g = 0.86, the default cloud's asymmetry) — an approximation outside the paper.
pub fn shade_ground(k: &Kernel, p: Vec3, albedo: Vec3) -> Vec3 {
    let mut e = k.params.sky_irradiance;
    if let Some(sun) = k.lights.first() {
        let cos = sun.to_light.y.max(0.0);
        let s = sun.maps.surface(p, 0.0);
        let tr = if s.covered() && sun.maps.frame().to_light(p).z > s.z_min {
            let tau = k.params.kappa * s.thickness() * cos;
            1.0 / (1.0 + 0.75 * (1.0 - 0.86) * tau)
        } else {
            1.0
        };
        e += sun.irradiance * cos * tr;
    }
    albedo * e * std::f32::consts::FRAC_1_PI
}
