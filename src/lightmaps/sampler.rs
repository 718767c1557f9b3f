//! The texture sampler, with the GPU's rules so a shader can copy it line
//! for line: the scalar entry points of [`crate::shader::texture`], where
//! the rules are written once for the scalar and the lane-parallel kernel.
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
//! lambda = min(log2_ge1(max(sigma * inv_texel, 1.0)), levels - 1);
//! // log2_ge1: log2 written with add/mul/div only (see its doc)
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
//! Every step above is an IEEE-754 binary32 add, subtract, multiply, floor,
//! min/max, bit manipulation or conversion, which Vulkan, Direct3D and
//! Metal perform correctly rounded, plus one division inside `log2_ge1`. A
//! shader that does the filtering in code with `texelFetch` (and `precise`,
//! so `a + f*(b - a)` is not contracted into an FMA) therefore reproduces
//! `axis_taps`, `bilinear` and `trilinear` bit for bit, and `lod` up to the
//! division (Vulkan allows 2.5 ULP for `x / y`), which moves `lambda` by at
//! most ~3·10⁻⁸ and the result by as much times `|bilinear(l1) −
//! bilinear(l0)|`. A port that uses the built-in `log2` instead (absolute
//! error 2⁻²¹ on Vulkan) moves the trilinear weight by up to 5·10⁻⁷. With
//! FMA contraction each lerp may differ by 1 ULP of its result (3 ULP over
//! a trilinear fetch).
//! Hardware filtering (`texture()`/`textureLod()` with a linear sampler)
//! quantises the weights (8 fractional bits on current GPUs) and does not
//! meet this budget: its results differ by up to `2⁻⁹` of the difference
//! between neighbouring texels.

use super::pyramid::{Level, Pyramid};
use crate::shader::texture as tex;
use crate::shader::Lane;
use glam::Vec2;

pub use crate::shader::math::{floor_small, log2_ge1};
pub use crate::shader::texture::{lerp, lerp_texel};

/// The two texel indices and the weight of the second along one axis of `n`
/// texels for the normalised coordinate `u` (module docs). For any `u`
/// (including ±∞; NaN behaves like −∞ here and is a caller error) the indices
/// are in `[0, n)` and the weight in `[0, 1)`.
#[inline(always)]
pub fn axis_taps(u: f32, n: usize) -> (usize, usize, f32) {
    // Level sizes are ≤ MAX_RESOLUTION, far below 2²⁴: the conversions are exact.
    let t = tex::axis_taps(u, n as u32 as f32);
    (t.i0.to_i32()[0] as usize, t.i1.to_i32()[0] as usize, t.f)
}

/// Bilinear sample of one level at `uv`, clamp-to-edge (module docs).
#[inline]
pub fn bilinear<const C: usize>(level: &Level<C>, uv: Vec2) -> [f32; C] {
    let (i0, i1, fx) = axis_taps(uv.x, level.width);
    let (j0, j1, fy) = axis_taps(uv.y, level.height);
    tex::bilinear_at(
        level,
        (i0 as i32, i1 as i32, fx),
        (j0 as i32, j1 as i32, fy),
    )
}

/// Level of detail for a filter footprint `sigma` (metres) on a pyramid of
/// `levels` levels whose level-0 texels are `1 / inv_texel` metres wide:
/// `min(log2(max(sigma · inv_texel, 1)), levels − 1)`, in `[0, levels − 1]`.
#[inline]
pub fn lod(sigma: f32, inv_texel: f32, levels: usize) -> f32 {
    tex::lod(sigma, inv_texel, levels)
}

/// `int(floor(x))` for `|x| < 2³¹` ([`floor_small`]).
#[inline(always)]
pub fn floor_to_int(x: f32) -> i32 {
    floor_small(x) as i32
}

/// Trilinear sample at `uv` and level of detail `lambda` (clamped to
/// `[0, len − 1]`; NaN reads level 0), module docs.
#[inline]
pub fn trilinear<const C: usize>(pyramid: &Pyramid<C>, uv: Vec2, lambda: f32) -> [f32; C] {
    tex::trilinear(pyramid.levels(), uv.x, uv.y, lambda, 1)
}
