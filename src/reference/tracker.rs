//! Free-flight sampling (delta tracking) and transmittance (ratio tracking)
//! over exactly the renderer's density: κ(p) = κ·ρ(p) inside the mesh, 0
//! outside, ρ = [`CloudGeometry::density_inside`] (1 without the
//! hypertexture).
//!
//! **The majorant.** The hypertexture's ρ ≤ 1, so κ̄ = κ bounds κ(p) inside
//! the mesh, and κ̄ = 0 outside. The support of κ̄ is represented exactly by
//! the mesh crossings of the ray ([`crate::geometry::Bvh::crossings`], the
//! same repaired crossings the renderer marches between): the ray is split
//! into its inside intervals, and tracking runs only there. A voxel majorant
//! grid over the mesh bounds would hold κ in every voxel the mesh touches
//! (the bound ρ ≤ 1 cannot be tightened voxel by voxel for amplitudes ≥ ½)
//! and 0 elsewhere, i.e. the same majorant with a voxelised boundary; the
//! crossings skip the empty space exactly and need no DDA.
//!
//! Without the hypertexture the inside intervals are homogeneous: every
//! tentative collision is real (acceptance κ(p)/κ̄ = 1), and the
//! transmittance is exp(−κ L) exactly. With it, delta tracking accepts a
//! tentative collision with probability ρ(p), and ratio tracking multiplies
//! the transmittance estimate by (1 − ρ(p)) at each tentative collision;
//! both are unbiased for any majorant ≥ κ(p).

use glam::DVec3;

use crate::geometry::{CloudGeometry, Crossing, Ray};
use crate::rng::Rng;

/// Scratch buffers of one thread (no allocation per ray once warmed up).
#[derive(Default)]
pub struct Scratch {
    crossings: Vec<Crossing>,
    intervals: Vec<(f64, f64)>,
}

/// The cloud's extinction field over a [`CloudGeometry`].
pub struct Tracker<'a> {
    geo: &'a CloudGeometry,
    homogeneous: bool,
}

impl<'a> Tracker<'a> {
    /// A tracker over `geo`.
    pub fn new(geo: &'a CloudGeometry) -> Self {
        Tracker {
            geo,
            homogeneous: geo.hypertexture().is_none(),
        }
    }

    /// The inside intervals `[a, b]` (ray parameters in metres, `dir` unit)
    /// of the ray clipped to `[0, t_max]`, in order, into `s.intervals`.
    pub fn intervals(&self, o: DVec3, dir: DVec3, t_max: f64, s: &mut Scratch) {
        s.intervals.clear();
        let ray = Ray::new(o.as_vec3(), dir.as_vec3());
        self.geo.bvh().crossings(&ray, &mut s.crossings);
        let mut start: Option<f64> = None;
        for (i, c) in s.crossings.iter().enumerate() {
            let t = c.t as f64;
            if c.entering {
                start = Some(t);
            } else {
                // a leading exit: the ray starts inside
                let a = if i == 0 { 0.0 } else { start.unwrap_or(t) };
                start = None;
                let (a, b) = (a.max(0.0), t.min(t_max));
                if b > a {
                    s.intervals.push((a, b));
                }
                if t >= t_max {
                    break;
                }
            }
        }
    }

    /// ρ at a point known to be inside the mesh.
    #[inline]
    fn rho(&self, p: DVec3) -> f64 {
        if self.homogeneous {
            1.0
        } else {
            self.geo.density_inside(p.as_vec3()) as f64
        }
    }

    /// Delta tracking along the ray from `o` (unit `dir`) up to `t_max`, with
    /// extinction `kappa`·ρ: the distance of the first real collision, or
    /// `None` when the ray passes `t_max` (or leaves the cloud) unscattered.
    /// The density of the returned distance is κ(t)·exp(−∫₀ᵗ κ).
    pub fn free_flight(
        &self,
        o: DVec3,
        dir: DVec3,
        t_max: f64,
        kappa: f64,
        rng: &mut Rng,
        s: &mut Scratch,
    ) -> Option<f64> {
        self.intervals(o, dir, t_max, s);
        for &(a, b) in &s.intervals {
            let mut t = a;
            loop {
                t += -rng.f64_open0().ln() / kappa;
                if t >= b {
                    break;
                }
                if self.homogeneous || rng.f64() < self.rho(o + dir * t) {
                    return Some(t);
                }
            }
        }
        None
    }

    /// An unbiased estimate of the transmittance exp(−∫₀^t_max κρ) from `o`
    /// along unit `dir` (`t_max` may be infinite): exact without the
    /// hypertexture, ratio tracking with it.
    pub fn transmittance(
        &self,
        o: DVec3,
        dir: DVec3,
        t_max: f64,
        kappa: f64,
        rng: &mut Rng,
        s: &mut Scratch,
    ) -> f64 {
        self.intervals(o, dir, t_max, s);
        if self.homogeneous {
            let len: f64 = s.intervals.iter().map(|(a, b)| b - a).sum();
            return (-kappa * len).exp();
        }
        let mut tr = 1.0f64;
        for &(a, b) in &s.intervals {
            let mut t = a;
            loop {
                t += -rng.f64_open0().ln() / kappa;
                if t >= b {
                    break;
                }
                tr *= 1.0 - self.rho(o + dir * t);
                if tr <= 0.0 {
                    return 0.0;
                }
            }
        }
        tr
    }
}
