//! What the light-map build needs from the geometry: a ray caster that
//! reports every crossing of a ray with the cloud's closed surface, and,
//! for the Hypertexture, the density ρ(p).
//!
//! The build owns these two small traits so that it can be tested against
//! analytic shapes (spheres, slabs) and run over any BVH.

use crate::geometry::noise::FbmCache;
use glam::Vec3;

/// One crossing of a light ray with the cloud surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// Distance along the (unit) ray direction from its origin, metres.
    pub t: f32,
    /// Surface normal at the crossing, world space. Either orientation and
    /// any non-zero length are accepted: the build orients the normal of the
    /// first entry toward the sun and normalises it.
    pub normal: Vec3,
}

/// Reusable output buffer of [`LightCaster::cast`] (one per worker thread,
/// so the per-texel loop does not allocate).
#[derive(Clone, Debug, Default)]
pub struct CastResult {
    /// Every crossing with `t > 0`. The caster may append them in any order;
    /// the build sorts them by `t` (ties keep the caster's order).
    pub crossings: Vec<Crossing>,
}

/// A ray caster over the cloud's closed surface (a mesh BVH, an analytic
/// shape). Must be deterministic: the same ray gives the same crossings.
pub trait LightCaster: Sync {
    /// Appends to `out.crossings` (already cleared by the caller) every
    /// crossing of the ray `origin + t·dir`, `t > 0`, with the surface.
    /// `dir` is unit length. For a watertight surface the crossings
    /// alternate entry, exit, entry, exit, …
    fn cast(&self, origin: Vec3, dir: Vec3, out: &mut CastResult);
}

/// The Hypertexture density ρ(p) (dimensionless; the cloud surface is the
/// iso-surface ρ = ρ0). Any `Fn(Vec3) -> f32 + Sync` is one.
pub trait Density: Sync {
    /// ρ at world point `p`.
    fn density(&self, p: Vec3) -> f32;

    /// A key for [`Density::density_if_above`] at iso-value `rho0`,
    /// computed once per march (opaque to the march). The default (−∞)
    /// means "no cheap test".
    #[inline]
    fn iso_bound(&self, rho0: f32) -> f32 {
        let _ = rho0;
        f32::NEG_INFINITY
    }

    /// `ρ(p)` unless it is cheaply known to be `≤ ρ0` (then `None`), where
    /// `key = self.iso_bound(ρ0)`. A `Some` value must equal
    /// `self.density(p)` bit for bit, and `None` must imply
    /// `self.density(p) ≤ ρ0`: the march then gives exactly the depths of
    /// the plain march. `cache` is scratch the implementation may keep
    /// between calls (the Hypertexture's noise cells); the builds keep one
    /// per worker across texels, so its contents must never change a
    /// result, only the cost. With `key = −∞` the result is always
    /// `Some(density(p))` for the Hypertexture (the march's secant uses
    /// that). The default always evaluates `density`.
    #[inline]
    fn density_if_above(&self, p: Vec3, key: f32, cache: &mut FbmCache) -> Option<f32> {
        let _ = (key, cache);
        Some(self.density(p))
    }

    /// The sample loop of [`Hypertexture::march_interval_keyed`]: the
    /// samples `entry_p + dir·(k·step)`, `k = 0, 1, …` while `k·step ≤
    /// reach`, each through [`Density::density_if_above`] (one fresh
    /// `cache` for the loop). Returns the first `k` with `ρ > rho0`, that
    /// `ρ`, and the previous sample's `ρ` when it was evaluated (`None`:
    /// known ≤ ρ0, or `k = 0`); `None` when no sample exceeds `rho0`.
    ///
    /// A provided method so that the loop is compiled once per density
    /// type: the march makes one dynamic call per interval instead of one
    /// per sample, and the density's code is inlined into the loop. Do not
    /// override it with a different rule (the march's result depends on it).
    #[inline]
    fn first_above(
        &self,
        entry_p: Vec3,
        dir: Vec3,
        step: f32,
        reach: f32,
        rho0: f32,
        key: f32,
    ) -> Option<(u32, f32, Option<f32>)> {
        self.first_above_cached(
            entry_p,
            dir,
            step,
            reach,
            rho0,
            key,
            &mut FbmCache::default(),
        )
    }

    /// [`Density::first_above`] with the caller's `cache` instead of a
    /// fresh one: the light-map builds keep one per worker for all the
    /// texels of a band, so neighbouring rays (one texel apart, a few metres)
    /// start in the noise cells the previous ray visited, and no cache is
    /// cleared per interval. Same result for any cache contents (a cache
    /// changes only the cost, [`Density::density_if_above`]). Do not
    /// override it either.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn first_above_cached(
        &self,
        entry_p: Vec3,
        dir: Vec3,
        step: f32,
        reach: f32,
        rho0: f32,
        key: f32,
        cache: &mut FbmCache,
    ) -> Option<(u32, f32, Option<f32>)> {
        let mut k: u32 = 0;
        // ρ of the previous sample; `None`: known ≤ ρ0, not evaluated.
        let mut prev: Option<f32> = None;
        loop {
            let s = k as f32 * step;
            if s > reach {
                return None;
            }
            match self.density_if_above(entry_p + dir * s, key, cache) {
                Some(rho) if rho > rho0 => return Some((k, rho, prev)),
                other => prev = other,
            }
            k += 1;
        }
    }
}

impl<F: Fn(Vec3) -> f32 + Sync> Density for F {
    #[inline]
    fn density(&self, p: Vec3) -> f32 {
        self(p)
    }
}

/// Hypertexture narrow-band march for Zmin (paper section 8: Zmin stores the
/// depth of the first point where ρ > ρ0).
///
/// Along a texel's ray, each mesh interval `[entry, exit]` (crossings paired
/// in order: (0, 1), (2, 3), …; an odd last crossing closes no interval) is
/// marched from its entry with samples `t_k = entry + k·step`,
/// `k = 0, 1, …` while `k·step ≤ min(max_distance, exit − entry)`:
/// - the first sample with `ρ(t_k) > ρ0` ends the march; for `k > 0` the
///   depth is refined by the secant through the previous sample,
///   `z = entry + ((k−1)·step + step · f)`, `f = clamp((ρ0 − ρ_{k−1}) /
///   (ρ_k − ρ_{k−1}), 0, 1)`, with samples at `entry_point + dir·(k·step)`; for `k = 0` it
///   is the entry depth;
/// - if the band is exhausted (`exit − entry > max_distance`) without such a
///   sample, the core is reached: `z = entry + max_distance` (below the band
///   the cloud is homogeneous, paper figure 6);
/// - if the interval ends first (a thin part), the next interval is marched.
///
/// If no interval gives a depth, the texel is empty (coverage 0): the light
/// ray crosses only tenuous matter. The normal stored with Zmin is the mesh
/// normal at the entry of the interval where the depth was found (the paper
/// modulates Zmin only); Zmax stays the last mesh exit.
#[derive(Clone, Copy)]
pub struct Hypertexture<'a> {
    /// ρ(p).
    pub density: &'a dyn Density,
    /// Iso-value defining the surface.
    pub rho0: f32,
    /// March step along the light, metres (> 0).
    pub step: f32,
    /// Depth of the band below each mesh entry, measured along the light,
    /// metres (≥ 0). Set it to the band thickness h divided by the smallest
    /// cosine between light and surface normal you care about (e.g. 2h).
    pub max_distance: f32,
}

/// Largest accepted `max_distance / step` (samples per interval).
pub const MAX_MARCH_SAMPLES: f32 = 65536.0;

impl std::fmt::Debug for Hypertexture<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hypertexture")
            .field("rho0", &self.rho0)
            .field("step", &self.step)
            .field("max_distance", &self.max_distance)
            .finish_non_exhaustive()
    }
}

impl Hypertexture<'_> {
    /// Checks the march parameters; errors name the field and the fix.
    pub fn validate(&self) -> crate::Result<()> {
        use crate::Error;
        if !self.rho0.is_finite() {
            return Err(Error::arg(
                "hypertexture.rho0",
                format!("{} is not finite", self.rho0),
                "use the iso-value of the cloud surface, e.g. 0.5",
            ));
        }
        if !(self.step.is_finite() && self.step > 0.0) {
            return Err(Error::arg(
                "hypertexture.step",
                format!("{} m is not a positive finite step", self.step),
                "use about the hypertexture voxel size",
            ));
        }
        if !(self.max_distance.is_finite() && self.max_distance >= 0.0) {
            return Err(Error::arg(
                "hypertexture.max_distance",
                format!("{} m is not a finite depth ≥ 0", self.max_distance),
                "use about twice the band thickness h",
            ));
        }
        if self.max_distance / self.step > MAX_MARCH_SAMPLES {
            return Err(Error::arg(
                "hypertexture.step",
                format!(
                    "{} samples per ray (max_distance {} m / step {} m) exceed {MAX_MARCH_SAMPLES}",
                    self.max_distance / self.step,
                    self.max_distance,
                    self.step
                ),
                "increase the step or reduce max_distance",
            ));
        }
        Ok(())
    }

    /// The march of the type docs over one interval starting at world point
    /// `entry_p` (depth `entry`), direction `dir`, interval length `len`.
    /// Returns the depth where ρ first exceeds ρ0, or `None`.
    ///
    /// Samples go through [`Density::density_if_above`]: a sample known to
    /// be `≤ ρ0` is not evaluated exactly, and the secant's previous sample
    /// is evaluated with [`Density::density`] only when the crossing is
    /// found. Since only the crossing sample and the one before it enter the
    /// result, the depth is bit-identical to evaluating every sample.
    #[inline]
    pub fn march_interval(&self, entry_p: Vec3, entry: f32, dir: Vec3, len: f32) -> Option<f32> {
        let key = self.density.iso_bound(self.rho0);
        self.march_interval_keyed(entry_p, entry, dir, len, key)
    }

    /// [`Hypertexture::march_interval`] with `key = self.density.iso_bound(self.rho0)`
    /// computed once by the caller (the builds do it once per map).
    #[inline]
    pub fn march_interval_keyed(
        &self,
        entry_p: Vec3,
        entry: f32,
        dir: Vec3,
        len: f32,
        key: f32,
    ) -> Option<f32> {
        self.march_interval_cached(entry_p, entry, dir, len, key, &mut FbmCache::default())
    }

    /// [`Hypertexture::march_interval_keyed`] with the caller's noise-cell
    /// `cache` ([`Density::first_above_cached`]): same depth for any cache
    /// contents; the builds keep one per worker.
    #[inline]
    pub fn march_interval_cached(
        &self,
        entry_p: Vec3,
        entry: f32,
        dir: Vec3,
        len: f32,
        key: f32,
        cache: &mut FbmCache,
    ) -> Option<f32> {
        let reach = self.max_distance.min(len);
        if let Some((k, rho, prev)) = self
            .density
            .first_above_cached(entry_p, dir, self.step, reach, self.rho0, key, cache)
        {
            if k == 0 {
                return Some(entry);
            }
            let s_prev = (k - 1) as f32 * self.step;
            // The previous sample exactly: `density_if_above` with a key of
            // −∞ is `density` bit for bit (its contract) and reuses the
            // cache's cells (the crossing sample's neighbours).
            let p_prev = entry_p + dir * s_prev;
            let prev = prev
                .or_else(|| {
                    self.density
                        .density_if_above(p_prev, f32::NEG_INFINITY, cache)
                })
                .unwrap_or_else(|| self.density.density(p_prev));
            // In [0, 1) for finite ρ; the clamp keeps a NaN density finite.
            let frac = (self.rho0 - prev) / (rho - prev);
            let frac = if frac >= 0.0 { frac.min(1.0) } else { 0.0 };
            return Some(entry + (s_prev + self.step * frac));
        }
        if len > self.max_distance {
            Some(entry + self.max_distance)
        } else {
            None
        }
    }
}
