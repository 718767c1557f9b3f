//! The canonical-table lookup of the per-pixel kernel, written once over
//! [`Lane`]: the five texel coordinates of (μ_V, ψ_V, μ_L, d, t), their
//! texel positions (GPU clamp-to-edge rule), the 2⁵ corner weights and the
//! blend. `transport::table` documents the axes and the rule; it owns the
//! memory layout and the addressing.
//!
//! ```text
//! coords: phi_v = acos_f32(clamp(mu_v, -1, 1));  flip = (psi < 0) ? -1 : 1;
//!         phi_l = acos_f32(clamp(mu_l, 0, 1));   t' = max(t, 1e-30);
//!         q = acos_f32(clamp(1 - 2 * (d / t'), -1, 1)) * (1/PI);
//!         x = (phi_v, abs(psi), phi_l, q, ln_f32(t'))
//! locate (axis of n ≥ 2 samples over [lo, lo + span]):
//!         f = clamp((x - lo) / span * (n - 1), 0, n - 1);  f = isnan(f) ? 0 : f;
//!         i0 = min(floor(f), n - 2);  w = f - i0          (n = 1: i0 = 0, w = 0)
//! weights: corner k (bit a set = upper sample of axis a): the product
//!         1 * w_0' * w_1' * … * w_4', left to right, w_a' = (bit a) ? w_a : 1 - w_a
//! blend:  acc = 0; for k in 0..32: acc = acc + weight_k * value_k   (per field)
//! ```

// Lane loops index several arrays in step (`for l in 0..N`): the form LLVM
// vectorises, and the clearest one here.
#![allow(clippy::needless_range_loop)]

use super::lane::Lane;
use super::math::{acos_f32, clamp, floor_small, ln_f32};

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

/// The 2⁵ corner weights of the texel positions `w`, into `c` (module docs:
/// the tensor-product expansion, axis by axis, keeps every product left to
/// right).
#[inline(always)]
pub fn corner_weights<L: Lane>(w: &[L; 5], c: &mut [L; 32]) {
    c[0] = L::splat(1.0);
    let mut len = 1usize;
    for a in 0..5 {
        let lo = L::splat(1.0) - w[a];
        for k in 0..len {
            let x = c[k];
            c[k + len] = x * w[a];
            c[k] = x * lo;
        }
        len *= 2;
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
    weight: &mut [L; 32],
) -> ([L; 5], L) {
    let (x, flip) = coords(mu_v, psi, mu_l, d_tau, t_tau);
    let mut i0 = [L::splat(0.0); 5];
    let mut w = [L::splat(0.0); 5];
    for a in 0..5 {
        (i0[a], w[a]) = locate(&axes[a], x[a]);
    }
    corner_weights(&w, weight);
    (i0, flip)
}

/// The blends of `N` lookups at once: slot `s` is `Σ_k weight(s, k) ·
/// quads[base[s] + delta[k]]` over the corners k = 0…31 in order, per field
/// the product rounded, then added to the running sum (which starts at 0).
/// The slots interleave (corner k of every slot before corner k + 1), so
/// their chains of 32 dependent adds overlap; each slot's sum is the
/// 1-slot blend's bit for bit.
#[inline(always)]
pub fn blend<const N: usize>(
    quads: &[[f32; 4]],
    base: &[usize; N],
    delta: &[usize; 32],
    weight: impl Fn(usize, usize) -> f32,
) -> [[f32; 4]; N] {
    use super::lane::Lanes;
    let mut a = [Lanes::<4>::default(); N];
    // Every corner's quad lies in the slot's window base..=base + Δ₃₁ (the
    // deltas are sums of a subset of the non-negative strides, Δ₃₁ of all
    // of them): one range check per slot for the whole blend.
    if (0..N).all(|s| base[s] + delta[31] < quads.len()) {
        for k in 0..32 {
            for s in 0..N {
                // SAFETY: base[s] + delta[k] ≤ base[s] + delta[31] < quads.len().
                let v = unsafe { quads.get_unchecked(base[s] + delta[k]) };
                a[s] = a[s] + Lanes(*v) * weight(s, k);
            }
        }
    } else {
        // Unreachable for a consistent table (its values sized by its grid);
        // kept checked so a hand-edited table panics, not reads out of bounds.
        for k in 0..32 {
            for s in 0..N {
                a[s] = a[s] + Lanes(quads[base[s] + delta[k]]) * weight(s, k);
            }
        }
    }
    let mut out = [[0.0f32; 4]; N];
    for s in 0..N {
        out[s] = a[s].0;
    }
    out
}
