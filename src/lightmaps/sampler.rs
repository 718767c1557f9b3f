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
use glam::{Vec2, Vec4};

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
    // Level sizes are ≤ MAX_RESOLUTION, far below 2³¹: the u32/i32 casts are exact.
    let nf = n as u32 as f32;
    let x = (u * nf - 0.5).max(-1.0).min(nf);
    let i = floor_to_int(x);
    let f = x - i as f32;
    let last = n as i32 - 1;
    let i0 = i.max(0).min(last) as usize;
    let i1 = (i + 1).max(0).min(last) as usize;
    (i0, i1, f)
}

/// Per-channel lerp of two texels (`a + f·(b − a)` on every channel). The
/// 8-channel light-map texel runs as two 4-lane SSE lerps, which round
/// exactly like the scalar code (IEEE single add/sub/mul per lane).
#[inline(always)]
pub fn lerp_texel<const C: usize>(a: &[f32; C], b: &[f32; C], f: f32) -> [f32; C] {
    let mut out = [0.0f32; C];
    if C == 8 {
        let fv = Vec4::splat(f);
        for h in [0usize, 4] {
            let av = Vec4::from_slice(&a[h..h + 4]);
            let bv = Vec4::from_slice(&b[h..h + 4]);
            (av + fv * (bv - av)).write_to_slice(&mut out[h..h + 4]);
        }
    } else {
        for c in 0..C {
            out[c] = lerp(a[c], b[c], f);
        }
    }
    out
}

/// Bilinear sample of one level at `uv`, clamp-to-edge (module docs).
#[inline]
pub fn bilinear<const C: usize>(level: &Level<C>, uv: Vec2) -> [f32; C] {
    let (i0, i1, fx) = axis_taps(uv.x, level.width);
    let (j0, j1, fy) = axis_taps(uv.y, level.height);
    let w = level.width;
    let r0 = &level.texels[j0 * w..j0 * w + w];
    let r1 = &level.texels[j1 * w..j1 * w + w];
    let top = lerp_texel(&r0[i0], &r0[i1], fx);
    let bot = lerp_texel(&r1[i0], &r1[i1], fx);
    lerp_texel(&top, &bot, fy)
}

/// Level of detail for a filter footprint `sigma` (metres) on a pyramid of
/// `levels` levels whose level-0 texels are `1 / inv_texel` metres wide:
/// `min(log2(max(sigma · inv_texel, 1)), levels − 1)`, in `[0, levels − 1]`.
#[inline]
pub fn lod(sigma: f32, inv_texel: f32, levels: usize) -> f32 {
    let r = (sigma * inv_texel).max(1.0);
    log2_ge1(r).min((levels - 1) as f32)
}

/// `floor(x)` for `|x| < 2³¹` (every use here: `x ∈ [−1, n]`), by
/// truncation toward zero and one step down for negative non-integers. Same
/// value as `floor` (a shader uses `floor`); written out because x86-64
/// without SSE4.1 has no floor instruction and calls libm.
#[inline(always)]
pub fn floor_small(x: f32) -> f32 {
    floor_to_int(x) as f32
}

/// `int(floor(x))` for `|x| < 2³¹` (see [`floor_small`]).
#[inline(always)]
pub fn floor_to_int(x: f32) -> i32 {
    let t = x as i32;
    t - ((t as f32) > x) as i32
}

/// `√2` in f32 (`0x3FB504F3`), the mantissa split point of [`log2_ge1`].
pub(crate) const SQRT2: f32 = std::f32::consts::SQRT_2;
/// `2/(ln 2 · (2k+1))` rounded to f32 (shortest round-trip decimals), the
/// series coefficients of [`log2_ge1`].
pub(crate) const L1: f32 = 2.885_39;
pub(crate) const L3: f32 = 0.961_796_7;
pub(crate) const L5: f32 = 0.577_078_04;
pub(crate) const L7: f32 = 0.412_198_57;
pub(crate) const L9: f32 = 0.320_598_9;

/// `log2(r)` for `r ≥ 1` (and `+∞`), with add/multiply/divide only, so a
/// shader can reproduce it exactly (the platform `log2` differs between
/// libm builds and GPUs):
///
/// ```text
/// e = (bits(r) >> 23) - 127;  m = r with exponent 0, m ∈ [1, 2);
/// if (m > SQRT2) { m = m * 0.5; e = e + 1; }      // m ∈ [√½, √2]
/// s = (m - 1) / (m + 1);  s2 = s * s;             // |s| ≤ 0.1716
/// log2 = e + s * (L1 + s2 * (L3 + s2 * (L5 + s2 * (L7 + s2 * L9))));
/// ```
///
/// (`L(2k+1) = 2/(ln 2 · (2k+1))`, the atanh series of ln m.) Series error
/// < 2·10⁻⁹; f32 rounding keeps the result within 2·10⁻⁷ + 1 ULP of
/// `log2(r)`; exact (`e`) at powers of two.
#[inline]
pub fn log2_ge1(r: f32) -> f32 {
    if r >= f32::INFINITY {
        return f32::INFINITY;
    }
    let bits = r.to_bits();
    let mut e = ((bits >> 23) & 0xff) as i32 - 127;
    let mut m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    if m > SQRT2 {
        m *= 0.5;
        e += 1;
    }
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    e as f32 + s * (L1 + s2 * (L3 + s2 * (L5 + s2 * (L7 + s2 * L9))))
}

/// Trilinear sample at `uv` and level of detail `lambda` (clamped to
/// `[0, len − 1]`; NaN reads level 0), module docs.
#[inline]
pub fn trilinear<const C: usize>(pyramid: &Pyramid<C>, uv: Vec2, lambda: f32) -> [f32; C] {
    let last = pyramid.len() - 1;
    let lambda = lambda.max(0.0).min(last as f32);
    let l0i = floor_to_int(lambda);
    let l0 = l0i as usize;
    let l1 = (l0 + 1).min(last);
    let f = lambda - l0i as f32;
    let a = bilinear(pyramid.level(l0), uv);
    if f == 0.0 {
        return a;
    }
    let b = bilinear(pyramid.level(l1), uv);
    lerp_texel(&a, &b, f)
}
