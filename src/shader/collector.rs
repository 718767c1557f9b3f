//! The advance step of the collector search (paper §6.1, figure 9, steps
//! 4–6), written once over [`Lane`]: the next collector from the canonical
//! output at the slab, the step clamp and the convergence test.

use super::lane::Lane;
use super::lightmap::Slab;
use super::slab::SlabInputs;
use super::vec3::V3;

/// The canonical function's output per lane (T, c_x, c_z, σ).
#[derive(Clone, Copy, Debug, Default)]
pub struct CanonicalL<L> {
    /// T.
    pub t: L,
    /// c_x, optical depths.
    pub cx: L,
    /// c_z, optical depths.
    pub cz: L,
    /// σ, optical depths.
    pub sigma: L,
}

/// The state after one iteration, per lane.
#[derive(Clone, Copy, Debug, Default)]
pub struct Step<L: Lane> {
    /// c_{i+1}, world (m).
    pub c: V3<L>,
    /// σ_{i+1}, m.
    pub sigma: L,
    /// ‖c_{i+1} − c′_i‖, m.
    pub step: L,
    /// T (0 when not finite, else ≥ 0).
    pub t: L,
    /// `step < tolerance·σ_{i+1}`.
    pub converged: L::M,
}

/// The world position of a canonical collector (c_x, c_z) relative to
/// `foot` (the foot of p on the lit face): `foot + (x·c_x + z·c_z)·(1/κ)`.
#[inline(always)]
pub fn collector_world<L: Lane>(
    foot: V3<L>,
    cx: L,
    cz: L,
    x: V3<L>,
    z: V3<L>,
    kappa: f32,
) -> V3<L> {
    foot + (x * cx + z * cz) * L::splat(1.0 / kappa)
}

/// Steps 4–6:
///
/// ```text
/// foot = p + N * d_N;  target = foot + (x*c_x + z*c_z) * (1/kappa);
/// delta = target - c';  len = length(delta);
/// c_next = (len > sigma && len > 0) ? c' + delta * (sigma / len) : target;   // step clamp
/// sigma_next = max(sigma_c / kappa, 1 / kappa);  step = length(c_next - c');
/// T = isfinite(T_c) ? max(T_c, 0) : 0;  converged = step < tolerance * sigma_next;
/// ```
#[inline(always)]
pub fn advance<L: Lane>(
    slab: &Slab<L>,
    inp: &SlabInputs<L>,
    can: &CanonicalL<L>,
    p: V3<L>,
    sigma: L,
    kappa: f32,
    tolerance: f32,
) -> Step<L> {
    let zero = L::splat(0.0);
    let foot = p + slab.normal * inp.depth;
    let target = collector_world(foot, can.cx, can.cz, inp.frame.x, inp.frame.z, kappa);
    let delta = target - slab.point;
    let len = delta.length();
    let clip = len.gt(sigma) & len.gt(zero);
    let c = V3::select(clip, slab.point + delta * (sigma / len), target);
    let sigma_next = (can.sigma / kappa).max(L::splat(1.0 / kappa));
    let step = (c - slab.point).length();
    Step {
        c,
        sigma: sigma_next,
        step,
        t: L::select(can.t.is_finite(), can.t.max(zero), zero),
        converged: step.lt(sigma_next * tolerance),
    }
}
