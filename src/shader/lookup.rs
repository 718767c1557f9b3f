//! The canonical-table lookup of the per-pixel kernel, written once over
//! [`Lane`]: the five texel coordinates of (μ_V, ψ_V, μ_L, d, t), their
//! texel positions (GPU clamp-to-edge rule), the 2⁴ corner weights of the
//! four axes other than t and the blend (linear, and ln T along t).
//! `transport::table` documents the axes and the rule; it owns the memory
//! layout and the addressing.
//!
//! ```text
//! coords: phi_v = acos_f32(clamp(mu_v, -1, 1));  flip = (psi < 0) ? -1 : 1;
//!         phi_l = acos_f32(clamp(mu_l, 0, 1));   t' = max(t, 1e-30);
//!         q = acos_f32(clamp(1 - 2 * (d / t'), -1, 1)) * (1/PI);
//!         x = (phi_v, abs(psi), phi_l, q, ln_f32(t'))
//! locate (axis of n ≥ 2 samples over [lo, lo + span]):
//!         f = clamp((x - lo) / span * (n - 1), 0, n - 1);  f = isnan(f) ? 0 : f;
//!         i0 = min(floor(f), n - 2);  w = f - i0          (n = 1: i0 = 0, w = 0)
//! weights: corner j of the first four axes (bit a set = upper sample of axis
//!         a): the product 1 * w_0' * w_1' * w_2' * w_3', left to right,
//!         w_a' = (bit a) ? w_a : 1 - w_a                       (16 weights)
//! blend:  A_0 = A_1 = 0 (quads); for k in 0..32 (corner k = j + 16 * (t bit)):
//!             A_(k >> 4) = A_(k >> 4) + weight_(k mod 16) * value_k   (per field)
//!         c_x, c_z, σ = (1 - w_4) * A_0 + w_4 * A_1;   T = t_log(A_0.T, A_1.T, w_4)
//! t_log(a0, a1, w): a0 = max(a0, 0); a1 = max(a1, 0);
//!         if (a0 == 0 && a1 == 0) return 0;
//!         b0 = a0 + T_EPS;  b1 = a1 + T_EPS;                  (T_EPS = 1e-12)
//!         return max(b0 * exp_f32(w * ln_f32(b1 / b0)) - T_EPS, 0)
//! ```
//!
//! Along t the lookup interpolates ln(T + T_EPS) linearly in ln t between
//! the 4-D blends A_0, A_1 of the two t nodes (b0 (b1/b0)^w) (T falls exponentially in
//! transmission, and rises as a power of t for the high orders of thin
//! slabs: both far from linear between nodes a factor 1.74 apart); the
//! other four axes and the other fields blend linearly. T_EPS (sr⁻¹, far
//! below any visible radiance) keeps a zero node finite and the rule
//! continuous.

// Lane loops index several arrays in step (`for l in 0..N`): the form LLVM
// vectorises, and the clearest one here.
#![allow(clippy::needless_range_loop)]

use super::lane::Lane;
use super::math::{acos_f32, clamp, exp_lanes, floor_small, ln_f32};

/// The floor added to T before its logarithm along t (sr⁻¹; module docs).
pub const T_EPS: f32 = 1e-12;

/// T between the two t nodes: `ln(T + T_EPS)` linear in the t axis's
/// coordinate (ln t) from `a0` (lower node) to `a1` at weight `w` (module
/// docs), per lane.
#[inline(always)]
pub fn t_log<L: Lane>(a0: L, a1: L, w: L) -> L {
    let z = L::splat(0.0);
    let (a0, a1) = (a0.max(z), a1.max(z));
    let (b0, b1) = (a0 + T_EPS, a1 + T_EPS);
    let t = (b0 * exp_lanes(w * ln_f32(b1 / b0)) - T_EPS).max(z);
    L::select(a0.eq(z) & a1.eq(z), z, t)
}

/// One table axis as the lookup reads it (f32).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexelAxis {
    /// Coordinate of the first sample.
    pub lo: f32,
    /// Coordinate span of the samples, `hi − lo`.
    pub span: f32,
    /// Number of samples.
    pub n: usize,
}

/// The five axis coordinates (φ_V, |ψ_V|, φ_L, q, ln t) and the sign applied
/// to c_x, for ψ in [−π, π] (or NaN).
#[inline(always)]
pub fn coords<L: Lane>(mu_v: L, psi: L, mu_l: L, d_tau: L, t_tau: L) -> ([L; 5], L) {
    let one = L::splat(1.0);
    let phi_v = acos_f32(clamp(mu_v, -one, one));
    // the table holds |ψ|, c_x is odd in ψ
    let flip = L::select(psi.lt(L::splat(0.0)), -one, one);
    let phi_l = acos_f32(clamp(mu_l, L::splat(0.0), one));
    let t = t_tau.max(L::splat(1e-30));
    let q = acos_f32(clamp(one - (d_tau / t) * 2.0, -one, one)) * std::f32::consts::FRAC_1_PI;
    ([phi_v, psi.abs(), phi_l, q, ln_f32(t)], flip)
}

/// The lower sample (an exact f32 integer) and the weight of the upper one.
#[inline(always)]
pub fn locate<L: Lane>(axis: &TexelAxis, x: L) -> (L, L) {
    let zero = L::splat(0.0);
    if axis.n < 2 {
        return (zero, zero);
    }
    let nm1 = L::splat((axis.n - 1) as f32);
    let f = clamp((x - axis.lo) / axis.span * nm1, zero, nm1);
    let f = L::select(f.is_nan(), zero, f);
    let i0 = floor_small(f).min(L::splat((axis.n - 2) as f32));
    (i0, f - i0)
}

/// The 2⁴ corner weights of the first four axes' texel positions `w`
/// (φ_V, |ψ_V|, φ_L, q), into `c` (module docs: the tensor-product
/// expansion, axis by axis, keeps every product left to right).
#[inline(always)]
pub fn corner_weights<L: Lane>(w: &[L; 4], c: &mut [L; 16]) {
    c[0] = L::splat(1.0);
    let mut len = 1usize;
    for a in 0..4 {
        let lo = L::splat(1.0) - w[a];
        for k in 0..len {
            let x = c[k];
            c[k + len] = x * w[a];
            c[k] = x * lo;
        }
        len *= 2;
    }
}

/// The weights of one lookup: the 16 four-axis corner weights (used at
/// both t nodes) and the t axis's weight w_4 (module docs).
#[derive(Clone, Copy, Debug)]
pub struct Weights<L> {
    /// `1 * w_0' * … * w_3'` of corners j and j + 16.
    pub corner16: [L; 16],
    /// The weight of the upper t node.
    pub w_t: L,
}

impl<L: Lane> Default for Weights<L> {
    fn default() -> Self {
        let z = L::splat(0.0);
        Weights {
            corner16: [z; 16],
            w_t: z,
        }
    }
}

/// [`coords`], then [`locate`] on each axis and [`corner_weights`] (into
/// `weight`): the lower sample per axis (exact f32 integers) and the sign
/// applied to c_x.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn address<L: Lane>(
    axes: &[TexelAxis; 5],
    mu_v: L,
    psi: L,
    mu_l: L,
    d_tau: L,
    t_tau: L,
    weight: &mut Weights<L>,
) -> ([L; 5], L) {
    let (x, flip) = coords(mu_v, psi, mu_l, d_tau, t_tau);
    let mut i0 = [L::splat(0.0); 5];
    let mut w = [L::splat(0.0); 5];
    for a in 0..5 {
        (i0[a], w[a]) = locate(&axes[a], x[a]);
    }
    corner_weights(&[w[0], w[1], w[2], w[3]], &mut weight.corner16);
    weight.w_t = w[4];
    (i0, flip)
}

/// The blends of `N` lookups at once: for slot `s` the two t nodes'
/// four-axis blends `A_j = Σ weight16(s, k mod 16) · quads[base[s] +
/// delta[k]]` over the corners k of node j (k ≥ 16: the upper one) in order,
/// per field the product rounded, then added to the running sum (which
/// starts at 0); then c_x, c_z, σ = (1 − w_t) A_0 + w_t A_1 and T =
/// [`t_log`]`(A_0.T, A_1.T, w_t)`, w_t = `w_t(s)`. The slots interleave
/// (corner k of every slot before corner k + 1), so their chains of
/// dependent adds overlap; each slot's result is the 1-slot blend's bit for
/// bit.
#[inline(always)]
pub fn blend<const N: usize>(
    quads: &[[f32; 4]],
    base: &[usize; N],
    delta: &[usize; 32],
    weight16: impl Fn(usize, usize) -> f32,
    w_t: impl Fn(usize) -> f32,
) -> [[f32; 4]; N] {
    use super::lane::Lanes;
    // Node 0's corners (k < 16) for every slot, then node 1's: N running
    // sums live at a time (the two nodes' sums at once would spill).
    let mut a0 = [Lanes::<4>::default(); N];
    let mut out = [[0.0f32; 4]; N];
    // Every corner's quad lies in the slot's window base..=base + Δ₃₁ (the
    // deltas are sums of a subset of the non-negative strides, Δ₃₁ of all
    // of them): one range check per slot for the whole blend.
    let in_range = (0..N).all(|s| base[s] + delta[31] < quads.len());
    for node in 0..2 {
        let mut a = [Lanes::<4>::default(); N];
        for j in 0..16 {
            let k = 16 * node + j;
            for s in 0..N {
                let v = if in_range {
                    // SAFETY: base[s] + delta[k] ≤ base[s] + delta[31] < quads.len().
                    unsafe { *quads.get_unchecked(base[s] + delta[k]) }
                } else {
                    // Unreachable for a consistent table (its values sized by
                    // its grid); kept checked so a hand-edited table panics,
                    // not reads out of bounds.
                    quads[base[s] + delta[k]]
                };
                a[s] = a[s] + Lanes(v) * weight16(s, j);
            }
        }
        if node == 0 {
            a0 = a;
        } else {
            for s in 0..N {
                let w = w_t(s);
                out[s] = (a0[s] * (1.0 - w) + a[s] * w).0;
            }
            // T: t_log of 4 slots at a time (slots past N: zeros, dropped)
            for c in 0..N.div_ceil(4) {
                let at = |j: usize, f: &dyn Fn(usize) -> f32| {
                    let s = 4 * c + j;
                    if s < N {
                        f(s)
                    } else {
                        0.0
                    }
                };
                let t = t_log(
                    Lanes::<4>::from_fn(|j| at(j, &|s| a0[s].0[0])),
                    Lanes::<4>::from_fn(|j| at(j, &|s| a[s].0[0])),
                    Lanes::<4>::from_fn(|j| at(j, &|s| w_t(s))),
                );
                for j in 0..4 {
                    if 4 * c + j < N {
                        out[4 * c + j][0] = t.0[j];
                    }
                }
            }
        }
    }
    out
}
