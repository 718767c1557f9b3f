//! The texture sampler, written once with the GPU's rules so a shader can
//! copy it line for line (each function here is one shader function with the
//! same name).
//!
//! # Rules
//! Texture coordinates `uv ∈ [0, 1]²` are normalised light-space coordinates
//! (`u` along columns, `v` along rows). On a level of `n` texels along an
//! axis, texel `i` has its centre at `(i + 0.5) / n`.
//!
//! ```text
//! // axis_taps(u, n): the two texels and the weight of the second
//! x  = u * n - 0.5;                 // f32 multiply, then f32 subtract
//! x  = min(max(x, -1.0), n);        // keeps floor() finite for any u; same
//!                                   // result as clamp-to-edge for finite u
//! xf = floor(x);
//! f  = x - xf;                      // exact in f32, f ∈ [0, 1)
//! i0 = clamp(int(xf),     0, n - 1);// clamp-to-edge
//! i1 = clamp(int(xf) + 1, 0, n - 1);
//!
//! lerp(a, b, f) = a + f * (b - a);  // this form, not a*(1-f) + b*f:
//!                                   // lerp(a, a, f) == a exactly
//! // bilinear(level, uv): per channel
//! top = lerp(T[j0][i0], T[j0][i1], fx);
//! bot = lerp(T[j1][i0], T[j1][i1], fx);
//! out = lerp(top, bot, fy);
//!
//! // lod(sigma, inv_texel, levels): σ is the filter footprint in metres,
//! // inv_texel = 1 / (level-0 texel size in metres)
//! lambda = min(log2(max(sigma * inv_texel, 1.0)), levels - 1);
//!
//! // trilinear(pyramid, uv, lambda)
//! l0 = int(floor(lambda)); l1 = min(l0 + 1, levels - 1); f = lambda - l0;
//! out = (f == 0) ? bilinear(l0, uv)
//!                : lerp(bilinear(l0, uv), bilinear(l1, uv), f);
//! ```
//!
//! At level `λ` a texel is `2^λ` level-0 texels wide, so the level whose
//! texel width equals the footprint σ is read (the box filter of width σ
//! has standard deviation σ/√12). `σ → 0` (and σ ≤ 0 or NaN, which are
//! caller errors) reads level 0; `σ → ∞` reads the last level; the result is
//! always finite for finite texels. The `f == 0` shortcut does not change a
//! bit (`a + 0·(b − a) == a` for finite values); it only saves the fetch.
//!
//! # Matching a GPU port (ULP budget)
//! Every step above except `log2` is an IEEE-754 binary32 add, subtract,
//! multiply, floor, min/max or conversion, which Vulkan, Direct3D and Metal
//! perform correctly rounded. A shader that does the filtering in code with
//! `texelFetch` (and `precise`, so `a + f*(b - a)` is not contracted into an
//! FMA) therefore reproduces `axis_taps`, `bilinear` and `trilinear` bit for
//! bit for the same `lambda`. `log2` is allowed an absolute error of 2⁻²¹ on
//! Vulkan, which moves the trilinear weight by as much and the result by at
//! most `2⁻²¹ · |bilinear(l1) − bilinear(l0)|`. With FMA contraction each
//! lerp may differ by 1 ULP of its result (3 ULP over a trilinear fetch).
//! Hardware filtering (`texture()`/`textureLod()` with a linear sampler)
//! quantises the weights (8 fractional bits on current GPUs) and does not
//! meet this budget: its results differ by up to `2⁻⁹` of the difference
//! between neighbouring texels.

use super::pyramid::{Level, Pyramid};
use glam::Vec2;

/// `a + f·(b − a)`, the lerp of the module docs (exact when `a == b`).
#[inline(always)]
pub fn lerp(a: f32, b: f32, f: f32) -> f32 {
    a + f * (b - a)
}

/// The two texel indices and the weight of the second along one axis of `n`
/// texels for the normalised coordinate `u` (module docs). For any `u`
/// (including ±∞; NaN behaves like −∞ here and is a caller error) the indices
/// are in `[0, n)` and the weight in `[0, 1)`.
#[inline(always)]
pub fn axis_taps(u: f32, n: usize) -> (usize, usize, f32) {
    let nf = n as f32;
    let x = (u * nf - 0.5).max(-1.0).min(nf);
    let xf = x.floor();
    let f = x - xf;
    let i = xf as i64;
    let last = n as i64 - 1;
    let i0 = i.clamp(0, last) as usize;
    let i1 = (i + 1).clamp(0, last) as usize;
    (i0, i1, f)
}

/// Bilinear sample of one level at `uv`, clamp-to-edge (module docs).
#[inline]
pub fn bilinear<const C: usize>(level: &Level<C>, uv: Vec2) -> [f32; C] {
    let (i0, i1, fx) = axis_taps(uv.x, level.width);
    let (j0, j1, fy) = axis_taps(uv.y, level.height);
    let t00 = level.at(i0, j0);
    let t10 = level.at(i1, j0);
    let t01 = level.at(i0, j1);
    let t11 = level.at(i1, j1);
    let mut out = [0.0f32; C];
    for c in 0..C {
        let top = lerp(t00[c], t10[c], fx);
        let bot = lerp(t01[c], t11[c], fx);
        out[c] = lerp(top, bot, fy);
    }
    out
}

/// Level of detail for a filter footprint `sigma` (metres) on a pyramid of
/// `levels` levels whose level-0 texels are `1 / inv_texel` metres wide:
/// `min(log2(max(sigma · inv_texel, 1)), levels − 1)`, in `[0, levels − 1]`.
#[inline]
pub fn lod(sigma: f32, inv_texel: f32, levels: usize) -> f32 {
    let r = (sigma * inv_texel).max(1.0);
    r.log2().min((levels - 1) as f32)
}

/// Trilinear sample at `uv` and level of detail `lambda` (clamped to
/// `[0, len − 1]`; NaN reads level 0), module docs.
#[inline]
pub fn trilinear<const C: usize>(pyramid: &Pyramid<C>, uv: Vec2, lambda: f32) -> [f32; C] {
    let last = pyramid.len() - 1;
    let lambda = lambda.max(0.0).min(last as f32);
    let lf = lambda.floor();
    let l0 = lf as usize;
    let l1 = (l0 + 1).min(last);
    let f = lambda - lf;
    let a = bilinear(pyramid.level(l0), uv);
    if f == 0.0 {
        return a;
    }
    let b = bilinear(pyramid.level(l1), uv);
    let mut out = [0.0f32; C];
    for c in 0..C {
        out[c] = lerp(a[c], b[c], f);
    }
    out
}
