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
    // The target, σ and T of `evaluate`, then the paper's clamp.
    let e = evaluate(slab, inp, can, p, kappa, tolerance);
    let c = trust_region(e.x, e.f, sigma);
    let step = (c - e.x).length();
    Step {
        c,
        sigma: e.sigma,
        step,
        t: e.t,
        converged: step.lt(e.sigma * tolerance),
    }
}

/// The collector map at one iterate, for `render.search = "anderson"`:
/// the same quantities as [`advance`] before its step clamp.
#[derive(Clone, Copy, Debug, Default)]
pub struct Eval<L: Lane> {
    /// The iterate x_i = c′_i (the tangent slab's lit-face point), world (m).
    pub x: V3<L>,
    /// Its image F(x_i): the canonical collector, world (m).
    pub f: V3<L>,
    /// σ_{i+1}, m.
    pub sigma: L,
    /// The fixed-point residual ‖F(x_i) − x_i‖, m.
    pub residual: L,
    /// T (0 when not finite, else ≥ 0).
    pub t: L,
    /// `residual < tolerance·σ_{i+1}`.
    pub converged: L::M,
}

/// The collector map F at the slab (`render.search = "anderson"`):
///
/// ```text
/// foot = p + N * d_N;  f = foot + (x*c_x + z*c_z) * (1/kappa);
/// residual = length(f - c');  sigma_next = max(sigma_c / kappa, 1 / kappa);
/// T = isfinite(T_c) ? max(T_c, 0) : 0;  converged = residual < tolerance * sigma_next;
/// ```
///
/// (the same operations as [`advance`]'s target, σ, T; its step equals the
/// residual whenever it is not clamped).
#[inline(always)]
pub fn evaluate<L: Lane>(
    slab: &Slab<L>,
    inp: &SlabInputs<L>,
    can: &CanonicalL<L>,
    p: V3<L>,
    kappa: f32,
    tolerance: f32,
) -> Eval<L> {
    let zero = L::splat(0.0);
    let foot = p + slab.normal * inp.depth;
    let f = collector_world(foot, can.cx, can.cz, inp.frame.x, inp.frame.z, kappa);
    let residual = (f - slab.point).length();
    let sigma = (can.sigma / kappa).max(L::splat(1.0 / kappa));
    Eval {
        x: slab.point,
        f,
        sigma,
        residual,
        t: L::select(can.t.is_finite(), can.t.max(zero), zero),
        converged: residual.lt(sigma * tolerance),
    }
}

/// `q` moved toward `x` so that `‖q − x‖ ≤ r` (the paper's step clamp):
///
/// ```text
/// delta = q - x;  len = length(delta);
/// (len > r && len > 0) ? x + delta * (r / len) : q
/// ```
#[inline(always)]
pub fn trust_region<L: Lane>(x: V3<L>, q: V3<L>, r: L) -> V3<L> {
    let delta = q - x;
    let len = delta.length();
    let clip = len.gt(r) & len.gt(L::splat(0.0));
    V3::select(clip, x + delta * (r / len), q)
}

/// The Anderson(1) step from the accepted iterate `(x_a, f_a)` and the new
/// one `e`, inside the trust region of radius `sigma` around `e.x`:
///
/// ```text
/// g = f - x;  g_a = f_a - x_a;  dg = g - g_a;  den = dot(dg, dg);
/// theta = dot(g, dg) / den;  theta = (den > 0 && isfinite(theta)) ? theta : 0;
/// q = f - (f - f_a) * theta;  return trust_region(x, q, sigma);
/// ```
///
/// θ minimises ‖g − θ·dg‖: a 2-cycle (g_a = −g) gives θ = ½, the
/// midpoint; a linear contraction g = ρ·g_a gives θ = ρ/(ρ − 1), the
/// extrapolated fixed point; θ = 0 is the paper's step.
#[inline(always)]
pub fn anderson_step<L: Lane>(e: &Eval<L>, xa: V3<L>, fa: V3<L>, sigma: L) -> V3<L> {
    let zero = L::splat(0.0);
    let g = e.f - e.x;
    let ga = fa - xa;
    let dg = g - ga;
    let den = dg.dot(dg);
    let theta = g.dot(dg) / den;
    let theta = L::select(den.gt(zero) & theta.is_finite(), theta, zero);
    let q = e.f - (e.f - fa) * theta;
    trust_region(e.x, q, sigma)
}
