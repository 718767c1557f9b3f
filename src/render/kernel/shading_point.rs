//! §6.1 The shading point p: the first point of the eye ray's segment where
//! ρ ≥ ρ0 (ρ linearly interpolated between the march samples), else the
//! densest sample. p lies on the iso-surface the light maps see (Zmin is the
//! first point with ρ > ρ0, §8). With `render.shading_depth` = C, p is
//! instead the first of the ρ0 crossing and the point at the eye optical
//! depth [`shading_depth_target`]`(τ_s, C)` of the segment's total τ_s.

pub use crate::shader::math::mean_received_depth;
use glam::Vec3;

/// The eye optical depth over one march step: `tau` from the segment entry
/// to the step's start, `dtau` over the step.
#[derive(Clone, Copy, Debug)]
pub struct StepDepth {
    /// Optical depth from the segment entry to the step's start.
    pub tau: f32,
    /// Optical depth of the step.
    pub dtau: f32,
}

/// The number of depth levels `τ_k = C·k/K` (k = 1 … K) whose abscissae the
/// march records for the capped shading point.
pub const SHADING_LEVELS: usize = 8;

/// The capped shading depth of a segment of total eye optical depth
/// `tau_s`: `τ* = C·m(τ_s/C)` ([`mean_received_depth`]), the mean depth of
/// the light received along the segment when its attenuation is measured
/// in units of C. It is C where the segment is thick, half the segment's
/// depth where it is thin, and continuous in between.
#[inline]
pub fn shading_depth_target(tau_s: f32, cap: f32) -> f32 {
    cap * mean_received_depth(tau_s / cap)
}

/// The search for p along one segment, fed the march samples in order.
#[derive(Clone, Copy, Debug)]
pub struct ShadingPoint {
    rho0: f32,
    cap: f32,
    found: Option<(Vec3, f32)>,
    best: (Vec3, f32),
    rho_prev: f32,
    levels: [f32; SHADING_LEVELS],
    n_levels: usize,
}

impl ShadingPoint {
    /// The search at the segment entry `p0` of density `rho` (p = p0 when
    /// `rho ≥ rho0`), with the cap `cap` = `render.shading_depth` (∞: none).
    #[inline]
    pub fn start(p0: Vec3, rho: f32, rho0: f32, cap: f32) -> ShadingPoint {
        ShadingPoint {
            rho0,
            cap,
            found: (rho >= rho0).then_some((p0, 0.0)),
            best: (p0, rho),
            rho_prev: rho,
            levels: [0.0; SHADING_LEVELS],
            n_levels: 0,
        }
    }

    /// The level `τ_k = C·(k/K)` (k = 1 … K; k/K is exact in binary).
    #[inline]
    fn level(&self, k: usize) -> f32 {
        self.cap * (k as f32 / SHADING_LEVELS as f32)
    }

    /// Whether the step starting at eye depth `tau` still needs ρ at its
    /// end: ρ0 not yet crossed and, with a cap, `tau < C` (a crossing deeper
    /// than C cannot come before the target depth, which is below C).
    #[inline]
    pub fn searching(&self, tau: f32) -> bool {
        self.found.is_none() && !(self.cap.is_finite() && tau >= self.cap)
    }

    /// The step `[x_prev, x_prev + dx]` (abscissae along the segment) whose
    /// end `pe` has density `rho_end`; `at(x)` is the ray point of abscissa x.
    /// Crossing ρ0: `x_s = x_prev + f·dx`, `f = clamp((ρ0 − ρ_prev)/(ρ_end − ρ_prev), 0, 1)`
    /// (1 when ρ does not rise), at the eye depth `τ + f·dτ`.
    #[inline]
    pub fn step(
        &mut self,
        rho_end: f32,
        pe: Vec3,
        x_prev: f32,
        dx: f32,
        depth: StepDepth,
        at: impl Fn(f32) -> Vec3,
    ) {
        if rho_end >= self.rho0 {
            let f = if rho_end > self.rho_prev {
                ((self.rho0 - self.rho_prev) / (rho_end - self.rho_prev)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            self.found = Some((at(x_prev + f * dx), depth.tau + f * depth.dtau));
        } else if rho_end > self.best.1 {
            self.best = (pe, rho_end);
        }
        self.rho_prev = rho_end;
    }

    /// With a cap, records the abscissa at which the eye depth reaches each
    /// level `τ_k` inside the step (where dτ > 0):
    /// `x_k = x_prev + clamp((τ_k − τ)/dτ, 0, 1)·dx`. Every step of the march
    /// is fed until the last level is reached.
    #[inline]
    pub fn record_depth(&mut self, x_prev: f32, dx: f32, depth: StepDepth) {
        if !self.cap.is_finite() || depth.dtau.is_nan() || depth.dtau <= 0.0 {
            return;
        }
        let end = depth.tau + depth.dtau;
        while self.n_levels < SHADING_LEVELS {
            let lk = self.level(self.n_levels + 1);
            // (a NaN depth records nothing)
            if end.is_nan() || end < lk {
                break;
            }
            let f = ((lk - depth.tau) / depth.dtau).clamp(0.0, 1.0);
            self.levels[self.n_levels] = x_prev + f * dx;
            self.n_levels += 1;
        }
    }

    /// p for the segment of total eye depth `tau_s` whose march ended at
    /// abscissa `x_end`. No cap: the first point with ρ ≥ ρ0, else the
    /// densest sample. With a cap: the ρ0 crossing where its depth is at
    /// most `τ* = shading_depth_target(τ_s, C)`, else `at(x*)`, x* linear in
    /// τ between the two nearest of the points (0, 0), (τ_k, x_k) of the
    /// levels reached and (τ_s, x_end).
    #[inline]
    pub fn point(&self, tau_s: f32, x_end: f32, at: impl Fn(f32) -> Vec3) -> Vec3 {
        if !self.cap.is_finite() {
            return self.found.map_or(self.best.0, |f| f.0);
        }
        let target = shading_depth_target(tau_s, self.cap);
        if let Some((p, t)) = self.found {
            if t <= target {
                return p;
            }
        }
        let (mut ta, mut xa) = (0.0f32, 0.0f32);
        let (mut tb, mut xb) = (tau_s, x_end);
        for k in 0..self.n_levels {
            let lk = self.level(k + 1);
            if lk >= target {
                (tb, xb) = (lk, self.levels[k]);
                break;
            }
            (ta, xa) = (lk, self.levels[k]);
        }
        let x = if tb > ta {
            xa + (xb - xa) * ((target - ta) / (tb - ta)).clamp(0.0, 1.0)
        } else {
            xa
        };
        at(x)
    }
}
