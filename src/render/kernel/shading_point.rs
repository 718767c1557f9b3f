//! §6.1 The shading point p: the first point of the eye ray's segment where
//! ρ ≥ ρ0 (ρ linearly interpolated between the march samples), else the
//! densest sample. p lies on the iso-surface the light maps see (Zmin is the
//! first point with ρ > ρ0, §8).

use glam::Vec3;

/// The eye optical depth over one march step, for the cap of
/// [`ShadingPoint::step`]: `tau` from the segment entry to the step's start,
/// `dtau` over the step, `cap` = `render.shading_depth` (∞: no cap).
#[derive(Clone, Copy, Debug)]
pub struct StepDepth {
    /// Optical depth from the segment entry to the step's start.
    pub tau: f32,
    /// Optical depth of the step.
    pub dtau: f32,
    /// The cap (∞: none).
    pub cap: f32,
}

/// The search for p along one segment, fed the march samples in order.
#[derive(Clone, Copy, Debug)]
pub struct ShadingPoint {
    rho0: f32,
    found: Option<Vec3>,
    best: (Vec3, f32),
    rho_prev: f32,
}

impl ShadingPoint {
    /// The search at the segment entry `p0` of density `rho` (p = p0 when
    /// `rho ≥ rho0`).
    #[inline]
    pub fn start(p0: Vec3, rho: f32, rho0: f32) -> ShadingPoint {
        ShadingPoint {
            rho0,
            found: (rho >= rho0).then_some(p0),
            best: (p0, rho),
            rho_prev: rho,
        }
    }

    /// Whether p is still being searched (ρ at the step ends is needed only then).
    #[inline]
    pub fn searching(&self) -> bool {
        self.found.is_none()
    }

    /// The step `[x_prev, x_prev + dx]` (abscissae along the segment) whose
    /// end `pe` has density `rho_end`; `at(x)` is the ray point of abscissa x.
    /// Crossing ρ0: `x_s = x_prev + f·dx`, `f = clamp((ρ0 − ρ_prev)/(ρ_end − ρ_prev), 0, 1)`
    /// (1 when ρ does not rise).
    ///
    /// With a finite `depth.cap` (`render.shading_depth`), the eye optical
    /// depth from the segment entry, `depth.tau` at the step's start plus
    /// `depth.dtau` over it, reaching the cap inside the step also ends the
    /// search (where dτ > 0): `f_τ = clamp((cap − τ)/dτ, 0, 1)`, and p is at
    /// the smaller of the two fractions that fire (the ρ0 one when equal).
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
        let f_rho = (rho_end >= self.rho0).then(|| {
            if rho_end > self.rho_prev {
                ((self.rho0 - self.rho_prev) / (rho_end - self.rho_prev)).clamp(0.0, 1.0)
            } else {
                1.0
            }
        });
        let f_tau =
            (depth.cap.is_finite() && depth.dtau > 0.0 && depth.tau + depth.dtau >= depth.cap)
                .then(|| ((depth.cap - depth.tau) / depth.dtau).clamp(0.0, 1.0));
        let f = match (f_rho, f_tau) {
            (Some(a), Some(b)) => Some(if b < a { b } else { a }),
            (a, b) => a.or(b),
        };
        if let Some(f) = f {
            self.found = Some(at(x_prev + f * dx));
        } else if rho_end > self.best.1 {
            self.best = (pe, rho_end);
        }
        self.rho_prev = rho_end;
    }

    /// p: the first point with ρ ≥ ρ0, else the densest sample.
    #[inline]
    pub fn point(&self) -> Vec3 {
        self.found.unwrap_or(self.best.0)
    }
}
