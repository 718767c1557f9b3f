//! The optical-depth map of a light (`render.order1_attenuation =
//! "density"`): per level-0 texel, the depths along the light ray at which
//! the optical depth through the cloud's density reaches 0, ½, 1, … 6, so
//! that single scattering attenuates the light through the Hypertexture's
//! partial densities instead of by κ × the distance below its ρ0 surface.
//!
//! # Rule (written for a port)
//! Per texel ray (the rasteriser's crossings, sorted and repaired like the
//! depth maps'; fewer than 2: empty, every channel 0):
//! - channel 0 is the coverage 1, channel 1 the first entry `z₀`;
//! - each mesh interval `[entry, exit]` (crossings paired in order) is
//!   integrated from its entry: over the band `[entry, entry + min(reach,
//!   exit − entry)]` (the Zmin march's `reach`, [`super::cloud_march`]) in
//!   steps of the march's `step` (the last one shorter), each step
//!   contributing `dτ = κ ρ(midpoint) Δz` (ρ = [`Density::density`]); below
//!   the band to the exit ρ = 1 (the homogeneous core), `dτ = κ Δz`; gaps
//!   between intervals add nothing;
//! - level k (τ_k = k/2, k = 1 … 12, channel k + 1) is the depth where the
//!   running τ first reaches τ_k, linear within the step that crosses it:
//!   `z = z_a + (τ_k − τ_a)/dτ · Δz`;
//! - levels not reached by the last exit continue at full density:
//!   `z = exit + (τ_k − τ_end)/κ`.
//!
//! The query ([`OpticalDepthMap::optical_depth`]) filters the 14 channels
//! bilinearly at the point's light-space position (the texture rules of
//! [`super::sampler`], level 0), returns 0 where the filtered coverage is
//! below [`MIN_COVERAGE`] (or NaN), and otherwise, with `z_k =
//! filtered(k + 1) / coverage` and `z` the point's depth along the light:
//! 0 for `z ≤ z₀`; `(k − 1 + (z − z_{k−1})/(z_k − z_{k−1}))/2` for the first
//! k with `z < z_k`; `6 + κ (z − z₁₂)` beyond the last level.

use super::caster::{Crossing, Hypertexture};
use super::frame::LightFrame;
use super::mesh_caster::NormalMode;
use super::pyramid::Level;
use super::sampler;
use crate::geometry::noise::FbmCache;
use crate::geometry::Mesh;
use crate::shader::lightmap::MIN_COVERAGE;
use glam::Vec3;

/// Optical-depth levels stored per texel (τ = 0, ½, … 6).
pub const TAU_LEVELS: usize = 13;
/// Optical depth between two stored levels.
pub const TAU_STEP: f32 = 0.5;
/// Channels of a texel: coverage, then the depths of the levels.
pub const TAU_CHANNELS: usize = TAU_LEVELS + 1;

/// One texel: `[coverage, z(τ = 0), z(τ = ½), …, z(τ = 6)]`.
pub type TauTexel = [f32; TAU_CHANNELS];

/// The optical-depth map of one light (module docs).
#[derive(Clone, Debug)]
pub struct OpticalDepthMap {
    frame: LightFrame,
    kappa: f32,
    level: Level<TAU_CHANNELS>,
}

/// One texel ray's levels from its sorted crossings (module docs).
pub fn tau_texel(
    origin: Vec3,
    dir: Vec3,
    crossings: &[Crossing],
    march: &Hypertexture<'_>,
    kappa: f32,
    cache: &mut FbmCache,
) -> TauTexel {
    let mut out = [0.0f32; TAU_CHANNELS];
    if crossings.len() < 2 {
        return out;
    }
    out[0] = 1.0;
    out[1] = crossings[0].t;
    let mut k = 1usize; // next level
    let mut tau = 0.0f32;
    // records every level the step [z_a, z_a + dz] of optical depth dt > 0 crosses
    fn advance(z_a: f32, dz: f32, dt: f32, tau: &mut f32, k: &mut usize, out: &mut TauTexel) {
        let end = *tau + dt;
        while *k < TAU_LEVELS && end >= *k as f32 * TAU_STEP {
            let f = (*k as f32 * TAU_STEP - *tau) / dt;
            out[*k + 1] = z_a + f.clamp(0.0, 1.0) * dz;
            *k += 1;
        }
        *tau = end;
    }
    let mut last_exit = crossings[0].t;
    for pair in crossings.chunks_exact(2) {
        if k >= TAU_LEVELS {
            break;
        }
        let (entry, exit) = (pair[0].t, pair[1].t);
        let len = (exit - entry).max(0.0);
        let band = march.max_distance.min(len);
        let mut s = 0.0f32;
        while s < band && k < TAU_LEVELS {
            let ds = march.step.min(band - s);
            let mid = origin + dir * (entry + s + 0.5 * ds);
            let rho = march
                .density
                .density_if_above(mid, f32::NEG_INFINITY, cache)
                .unwrap_or_else(|| march.density.density(mid));
            let dt = kappa * rho.clamp(0.0, 1.0) * ds;
            if dt > 0.0 {
                advance(entry + s, ds, dt, &mut tau, &mut k, &mut out);
            }
            s += ds;
        }
        if len > band && k < TAU_LEVELS && kappa * (len - band) > 0.0 {
            let dz = len - band;
            advance(entry + band, dz, kappa * dz, &mut tau, &mut k, &mut out);
        }
        last_exit = exit;
    }
    while k < TAU_LEVELS {
        out[k + 1] = last_exit + (k as f32 * TAU_STEP - tau) / kappa;
        k += 1;
    }
    out
}

impl OpticalDepthMap {
    /// The map of `mesh` and `march` (the scene's Hypertexture and its Zmin
    /// march parameters) on `frame` (the light's depth-map frame), with
    /// the core's extinction `kappa` (m⁻¹, > 0).
    pub fn build(
        mesh: &Mesh,
        frame: &LightFrame,
        march: &Hypertexture<'_>,
        kappa: f32,
    ) -> crate::Result<Self> {
        march.validate()?;
        if !(kappa.is_finite() && kappa > 0.0) {
            return Err(crate::Error::arg(
                "optical-depth map",
                format!("extinction {kappa} m⁻¹"),
                "give the cloud's positive finite extinction",
            ));
        }
        let dir = frame.z_axis;
        let (texels, _) = super::raster::raster_texels(
            mesh,
            frame,
            NormalMode::Flat,
            [0.0f32; TAU_CHANNELS],
            &|origin, cross, cells| tau_texel(origin, dir, cross, march, kappa, cells),
        );
        Ok(OpticalDepthMap {
            frame: *frame,
            kappa,
            level: Level {
                width: frame.width,
                height: frame.height,
                texels,
            },
        })
    }

    /// The level-0 texels, row-major (`frame().width` per row).
    pub fn texels(&self) -> &[TauTexel] {
        &self.level.texels
    }

    /// The light frame the map was built on.
    pub fn frame(&self) -> &LightFrame {
        &self.frame
    }

    /// The core extinction the map continues with past its last level.
    pub fn kappa(&self) -> f32 {
        self.kappa
    }

    /// The optical depth from the light to world point `p` through the
    /// cloud (module docs): what `κ · sun_distance(p)` is for a homogeneous
    /// cloud.
    #[inline]
    pub fn optical_depth(&self, p: Vec3) -> f32 {
        let l = self.frame.to_light(p);
        let f = sampler::bilinear(&self.level, self.frame.uv(l));
        let a = f[0];
        if a.is_nan() || a < MIN_COVERAGE {
            return 0.0;
        }
        let z = l.z;
        let mut z_prev = f[1] / a;
        // at or above the entry (or a NaN depth): no cloud yet
        if z <= z_prev || z.is_nan() || z_prev.is_nan() {
            return 0.0;
        }
        for k in 1..TAU_LEVELS {
            let z_k = f[k + 1] / a;
            if z < z_k {
                let span = z_k - z_prev;
                let f = if span > 0.0 { (z - z_prev) / span } else { 0.0 };
                return ((k - 1) as f32 + f) * TAU_STEP;
            }
            z_prev = z_k;
        }
        (TAU_LEVELS - 1) as f32 * TAU_STEP + self.kappa * (z - z_prev)
    }
}
