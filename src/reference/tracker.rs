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
//! **Three channels on one walk** ([`Tracker::free_flight_rgb`],
//! [`Tracker::transmittance_rgb`]): with per-channel extinctions κ_c the
//! majorant is κ̄ = max_c κ_c, and spectral tracking (Kutz et al. 2017,
//! "Spectral and decomposition tracking", history-aware probabilities)
//! carries a weight w_c per channel. At a tentative collision at p, with
//! σ_c = κ_c ρ(p), the collision is real with probability
//! P = Σ w_c σ_c / (κ̄ Σ w_c), and then w_c ← w_c σ_c / (κ̄ P), else null
//! and w_c ← w_c (κ̄ − σ_c) / (κ̄ (1 − P)). Unbiased for each channel, and
//! Σ_c w_c is unchanged by either update, so no weight exceeds the sum it
//! started with. Where every σ_c = κ̄ (homogeneous, one κ) every collision is
//! real and no weight changes: the one-channel walk. Ratio tracking against
//! κ̄ gives the three transmittances at once, Π (1 − σ_c/κ̄).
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

/// The estimate below which the three-channel ratio tracking plays
/// Russian roulette ([`Tracker::transmittance_rgb`]).
pub const RR_TRANSMITTANCE: f64 = 0.1;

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

    /// Spectral tracking (module docs) along the ray from `o` (unit `dir`)
    /// up to `t_max` for channels of extinction `kappa[c]`·ρ, updating the
    /// channels' weights `w`: the distance of the first real collision, or
    /// `None` when the ray passes `t_max` (or leaves the cloud). For each
    /// channel, E[w_c · f(outcome)] is the expectation of f under channel
    /// c's own free-flight law.
    ///
    /// `kbar` is the majorant (raised to max κ_c when below it). A majorant
    /// above every κ_c keeps every channel's null-collision weight positive:
    /// the truncated media's κ(1 − f_c) under the physical κ make the weight
    /// factors f_c / f̄ (near 1) where max κ_c would zero the largest
    /// channel's weight at its first null collision in the core.
    #[allow(clippy::too_many_arguments)]
    pub fn free_flight_rgb(
        &self,
        o: DVec3,
        dir: DVec3,
        t_max: f64,
        kappa: [f64; 3],
        kbar: f64,
        w: &mut [f64; 3],
        rng: &mut Rng,
        s: &mut Scratch,
    ) -> Option<f64> {
        let kmax = kappa[0].max(kappa[1]).max(kappa[2]).max(kbar);
        let uniform = kappa[0] == kmax && kappa[1] == kmax && kappa[2] == kmax;
        self.intervals(o, dir, t_max, s);
        for &(a, b) in &s.intervals {
            let mut t = a;
            loop {
                t += -rng.f64_open0().ln() / kmax;
                if t >= b {
                    break;
                }
                if uniform && self.homogeneous {
                    return Some(t);
                }
                let wsum = w[0] + w[1] + w[2];
                if wsum.is_nan() || wsum <= 0.0 {
                    // every weight is zero: nothing left to carry
                    return None;
                }
                let rho = self.rho(o + dir * t);
                let sigma = kappa.map(|k| k * rho);
                let real = (w[0] * sigma[0] + w[1] * sigma[1] + w[2] * sigma[2]) / (kmax * wsum);
                if rng.f64() < real {
                    for c in 0..3 {
                        w[c] *= sigma[c] / (kmax * real);
                    }
                    return Some(t);
                }
                for c in 0..3 {
                    w[c] *= (kmax - sigma[c]) / (kmax * (1.0 - real));
                }
            }
        }
        None
    }

    /// Unbiased estimates of the three transmittances exp(−∫₀^t_max κ_c ρ)
    /// from `o` along unit `dir`, from one ray: exact without the
    /// hypertexture, ratio tracking against max κ_c with it, with Russian
    /// roulette once the largest estimate falls below
    /// [`RR_TRANSMITTANCE`] (survival probability max_c T_c / 0.1, survivors
    /// divided by it: unbiased, and the ray ends in the cloud's core).
    pub fn transmittance_rgb(
        &self,
        o: DVec3,
        dir: DVec3,
        t_max: f64,
        kappa: [f64; 3],
        rng: &mut Rng,
        s: &mut Scratch,
    ) -> [f64; 3] {
        self.intervals(o, dir, t_max, s);
        if self.homogeneous {
            let len: f64 = s.intervals.iter().map(|(a, b)| b - a).sum();
            return kappa.map(|k| (-k * len).exp());
        }
        let kmax = kappa[0].max(kappa[1]).max(kappa[2]);
        let mut tr = [1.0f64; 3];
        for &(a, b) in &s.intervals {
            let mut t = a;
            loop {
                t += -rng.f64_open0().ln() / kmax;
                if t >= b {
                    break;
                }
                let rho = self.rho(o + dir * t);
                for c in 0..3 {
                    tr[c] *= 1.0 - kappa[c] * rho / kmax;
                }
                // Russian roulette once every estimate is below 0.1: the
                // channels below max κ_c never reach 0 at a collision
                let m = tr[0].max(tr[1]).max(tr[2]);
                if m < RR_TRANSMITTANCE {
                    let q = m / RR_TRANSMITTANCE;
                    if rng.f64() >= q {
                        return [0.0; 3];
                    }
                    tr = tr.map(|x| x / q);
                }
            }
        }
        tr.map(|x| x.max(0.0))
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
