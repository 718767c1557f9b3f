//! The scalar functions of the kernel, written once over [`Lane`]: the
//! floor, the clamp, and the polynomial `acos_f32`, `atan2_f32`, `ln_f32`
//! and `log2_ge1` (f32 add, multiply, divide, square root, compare, select
//! and bit operations only, each evaluated exactly in the order written, so
//! a shader reproduces them bit for bit; the platform `acosf`/`logf`/
//! `atan2f`/`log2f` differ between libm builds and GPUs and cannot be
//! vectorised across the 8 groups). Error budgets: `tests/kernel_math.rs`.

use super::lane::Lane;
use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, LN_2, PI, SQRT_2};

/// `floor(x)` for `|x| < 2³¹` (every use: texel and level positions after a
/// clamp), by truncation toward zero and one step down where the truncation
/// rose: `t = trunc(x); t − (t > x ? 1 : 0)`. The only floor of the kernel
/// (x86-64 without SSE4.1 has no floor instruction, and `f32::floor` calls libm).
#[inline(always)]
pub fn floor_small<L: Lane>(x: L) -> L {
    let t = x.trunc_small();
    t - L::select(t.gt(x), L::splat(1.0), L::splat(0.0))
}

/// [`f32::clamp`] for `lo ≤ hi`: `x < lo → lo`, then `x > hi → hi`; NaN
/// stays NaN (no `lo ≤ hi` assertion, whose branch would stop the lanes
/// from vectorising).
#[inline(always)]
pub fn clamp<L: Lane>(x: L, lo: L, hi: L) -> L {
    let x = L::select(x.lt(lo), lo, x);
    L::select(x.gt(hi), hi, x)
}

/// Coefficients a0…a7 of [`acos_f32`] (Abramowitz & Stegun 4.4.46, |ε| ≤ 2·10⁻⁸
/// on [0, 1] in exact arithmetic), as f32 literals; a0 is π/2 rounded to f32
/// (A&S: 1.5707963050, which rounds 1 ULP lower) so that `acos_f32(0)` is
/// exactly the f32 π/2 and a sun in the tangent plane (μ_L = 0) reads the
/// grazing row T = 0 exactly.
pub const ACOS_COEFFS: [f32; 8] = [
    FRAC_PI_2,
    -0.214_598_8,
    0.088_978_99,
    -0.050_174_303,
    0.030_891_88,
    -0.017_088_126,
    0.006_670_09,
    -0.001_262_491_1,
];

/// `acos(x)` for `x ∈ [−1, 1]`, the table lookup's (and a shader's) single
/// precision arc cosine, with f32 add/multiply/sqrt only, in this order:
///
/// ```text
/// a = abs(x);
/// p = a7; p = p*a + a6; p = p*a + a5; … ; p = p*a + a0;   // Horner, 7 steps
/// r = sqrt(1 - a) * p;
/// acos = (x < 0) ? PI - r : r;                           // PI = 3.14159274 (f32)
/// ```
///
/// with `a0…a7` = [`ACOS_COEFFS`]. Error against the exact arc cosine
/// ≤ 5·10⁻⁷ rad over [−1, 1] (tests/kernel_math.rs); exactly 0 at x = 1;
/// NaN for NaN (the caller clamps x).
#[inline(always)]
pub fn acos_f32<L: Lane>(x: L) -> L {
    let c = &ACOS_COEFFS;
    let a = x.abs();
    let mut p = L::splat(c[7]);
    p = p * a + c[6];
    p = p * a + c[5];
    p = p * a + c[4];
    p = p * a + c[3];
    p = p * a + c[2];
    p = p * a + c[1];
    p = p * a + c[0];
    let r = (L::splat(1.0) - a).sqrt() * p;
    L::select(x.lt(L::splat(0.0)), L::splat(PI) - r, r)
}

/// Coefficients c0…c3 of [`atan2_f32`]'s odd polynomial on
/// |t| ≤ tan(π/8) (Cephes `atanf`, S. Moshier), as f32 literals.
pub const ATAN_COEFFS: [f32; 4] = [-0.333_329_5, 0.199_777_11, -0.138_776_85, 0.080_537_446];

/// `tan(π/8)` in f32, the reduction threshold of [`atan2_f32`].
pub const TAN_PI_8: f32 = 0.414_213_57;

/// `atan2(y, x)` in [−π, π], the kernel's (and a shader's) single-precision
/// two-argument arc tangent, with f32 add/multiply/divide/compare only, in
/// this order:
///
/// ```text
/// ax = abs(x); ay = abs(y); mx = max(ax, ay); mn = min(ax, ay);
/// big = mn > TAN_PI_8 * mx;                       // TAN_PI_8 = 0.414213568
/// num = big ? mn - mx : mn;  den = big ? mn + mx : mx;
/// t = (den > 0) ? num / den : 0;                  // |t| ≤ tan(π/8); x = y = 0: 0
/// z = t * t;
/// p = ((c3 * z + c2) * z + c1) * z + c0;
/// r = (big ? PI_4 : 0) + ((p * z) * t + t);       // atan(mn / mx)
/// if (ay > ax) r = PI_2 - r;
/// if (x < 0)   r = PI - r;
/// return (y < 0) ? -r : r;
/// ```
///
/// with `c` = [`ATAN_COEFFS`] and PI_4, PI_2, PI the f32 constants
/// (0.785398185, 1.57079637, 3.14159274). Error against the exact atan2 ≤
/// 5·10⁻⁷ rad (tests/kernel_math.rs). Signed zeros are not distinguished
/// (`atan2(−0, −1) = +π`, libm's −π): ψ_V = ±π are the same table column
/// and c_x is 0 there. The division is computed in every lane and discarded
/// where `den = 0`.
#[inline(always)]
pub fn atan2_f32<L: Lane>(y: L, x: L) -> L {
    let c = &ATAN_COEFFS;
    let zero = L::splat(0.0);
    let (ax, ay) = (x.abs(), y.abs());
    let (mx, mn) = (ax.max(ay), ax.min(ay));
    let big = mn.gt(mx * TAN_PI_8);
    let num = L::select(big, mn - mx, mn);
    let den = L::select(big, mn + mx, mx);
    let t = L::select(den.gt(zero), num / den, zero);
    let z = t * t;
    let p = ((z * c[3] + c[2]) * z + c[1]) * z + c[0];
    let r = L::select(big, L::splat(FRAC_PI_4), zero) + ((p * z) * t + t);
    let r = L::select(ay.gt(ax), L::splat(FRAC_PI_2) - r, r);
    let r = L::select(x.lt(zero), L::splat(PI) - r, r);
    L::select(y.lt(zero), -r, r)
}

/// `2/(2k + 1)`, k = 0…4, as f32: the atanh series of ln m in [`ln_f32`].
pub const LN_COEFFS: [f32; 5] = [2.0, 0.666_666_7, 0.4, 0.285_714_3, 0.222_222_22];

/// `2/(ln 2 · (2k+1))`, k = 0…4, rounded to f32 (shortest round-trip
/// decimals): the series coefficients of [`log2_ge1`].
pub const LOG2_COEFFS: [f32; 5] = [
    2.885_39,
    0.961_796_7,
    0.577_078_04,
    0.412_198_57,
    0.320_598_9,
];

/// The exponent split shared by [`ln_f32`] and [`log2_ge1`]: `(e, m)` with
/// `x = 2^e · m`, `m ∈ [√½, √2]`:
///
/// ```text
/// e = (bits(x) >> 23) - 127;  m = x with exponent 0, m ∈ [1, 2);
/// if (m > SQRT2) { m = m * 0.5; e = e + 1; }     // SQRT2 = 1.41421354
/// ```
#[inline(always)]
pub fn split_exponent<L: Lane>(x: L) -> (L, L) {
    let e = x.exponent();
    let m = x.mantissa();
    let big = m.gt(L::splat(SQRT_2));
    (L::select(big, e + 1.0, e), L::select(big, m * 0.5, m))
}

/// `ln(x)` for positive normal f32 `x` (and +∞, which gives ≈ 88.7), the
/// table lookup's natural logarithm of t:
///
/// ```text
/// (e, m) = split_exponent(x);
/// s = (m - 1) / (m + 1);  s2 = s * s;            // |s| ≤ 0.1716
/// ln = e * LN2 + s * (c0 + s2 * (c1 + s2 * (c2 + s2 * (c3 + s2 * c4))));
/// ```
///
/// with `c` = [`LN_COEFFS`] and `LN2` = 0.693147182 (f32). Error ≤ 2·10⁻⁷ +
/// 2 ULP of the result for x in [10⁻³⁰, 10³⁰] (tests/kernel_math.rs).
/// Zero, negative, subnormal and NaN inputs are caller errors (the lookup
/// passes `max(t, 10⁻³⁰)`).
#[inline(always)]
pub fn ln_f32<L: Lane>(x: L) -> L {
    let c = &LN_COEFFS;
    let (e, m) = split_exponent(x);
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    e * LN_2 + s * (L::splat(c[0]) + s2 * (s2 * (s2 * (s2 * c[4] + c[3]) + c[2]) + c[1]))
}

/// `log2(r)` for `r ≥ 1` (and `+∞`), the level of detail's logarithm:
///
/// ```text
/// if (r == INF) return INF;
/// (e, m) = split_exponent(r);
/// s = (m - 1) / (m + 1);  s2 = s * s;             // |s| ≤ 0.1716
/// log2 = e + s * (L1 + s2 * (L3 + s2 * (L5 + s2 * (L7 + s2 * L9))));
/// ```
///
/// with `L1…L9` = [`LOG2_COEFFS`]. Series error < 2·10⁻⁹; f32 rounding
/// keeps the result within 2·10⁻⁷ + 1 ULP of `log2(r)`; exact (`e`) at
/// powers of two.
#[inline(always)]
pub fn log2_ge1<L: Lane>(r: L) -> L {
    let c = &LOG2_COEFFS;
    let (e, m) = split_exponent(r);
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let v = e + s * (L::splat(c[0]) + s2 * (s2 * (s2 * (s2 * c[4] + c[3]) + c[2]) + c[1]));
    let inf = L::splat(f32::INFINITY);
    L::select(r.ge(inf), inf, v)
}
