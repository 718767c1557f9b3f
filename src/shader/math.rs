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

// ---------------------------------------------------------------------------
// The f32 transcendentals of the kernel's scalar stages: the march, the
// hypertexture's logistic, aerial perspective and the fitted model. Each is
// range reduction plus a polynomial in f32 add, subtract, multiply, divide,
// compare, select and exact bit operations, evaluated in the order written
// (Rust never contracts `a * b + c`), with the constants as f32 literals
// whose bit patterns `docs/algorithm.md` lists. Error bounds, in units in the
// last place (ULP) of the correctly rounded result: `tests/kernel_math.rs`.

/// `2^k` for an integer-valued `k` in [−126, 127], by building the bits:
/// `bits((k + 127) << 23)`. The power-of-two factor of [`exp_f32`] and
/// [`exp_m1_f32`]; the only float-to-integer conversion they make.
#[inline(always)]
pub fn pow2i(k: f32) -> f32 {
    f32::from_bits(((k as i32 + 127) as u32) << 23)
}

/// `ln 2` split for the Cody–Waite reduction of [`exp_f32`] (Cephes
/// `expf`): `EXP_LN2_HI` = 0.693359375 has 9 significant bits, so
/// `n · EXP_LN2_HI` is exact for |n| ≤ 2¹⁵, and `EXP_LN2_HI + EXP_LN2_LO`
/// is ln 2 to 2·10⁻¹¹.
pub const EXP_LN2_HI: f32 = 0.693_359_4;
/// The low part of ln 2 (see [`EXP_LN2_HI`]).
pub const EXP_LN2_LO: f32 = -0.000_212_194_44;

/// `EXP_COEFFS[0…5]` = p0…p5 of [`exp_f32`]'s polynomial
/// `e^r ≈ 1 + r + r²(((((p0 r + p1) r + p2) r + p3) r + p4) r + p5)` on
/// |r| ≤ ln 2 / 2 (Cephes `expf`, S. Moshier), as f32 literals.
pub const EXP_COEFFS: [f32; 6] = [
    0.000_198_756_91,
    0.001_398_199_9,
    0.008_333_452,
    0.041_665_796,
    0.166_666_66,
    0.5,
];

/// The argument range of [`exp_f32`] and [`exp_m1_f32`] outside which the
/// result is 0 / −1 / +∞ after rounding: e⁻¹⁰⁴ < 2⁻¹⁵⁰ and e⁸⁹ > f32::MAX.
pub const EXP_ARG_MIN: f32 = -104.0;
/// See [`EXP_ARG_MIN`].
pub const EXP_ARG_MAX: f32 = 89.0;

/// The shared reduction of [`exp_f32`] and [`exp_m1_f32`]: `x = n ln 2 + r`,
/// `|r| ≲ ln 2 / 2`, and `q = e^r − 1 − r` over `r²`'s polynomial:
///
/// ```text
/// x = clamp(x, -104, 89);
/// n = floor_small(x * LOG2E + 0.5);                // LOG2E = 1.44269502
/// r = (x - n * LN2_HI) - n * LN2_LO;
/// q = (((((p0 * r + p1) * r + p2) * r + p3) * r + p4) * r + p5) * (r * r);
/// ```
///
/// Returns `(n, r, q)`; `e^r − 1 ≈ r + q`.
#[inline(always)]
fn exp_reduce(x: f32) -> (f32, f32, f32) {
    let c = &EXP_COEFFS;
    let x = clamp(x, EXP_ARG_MIN, EXP_ARG_MAX);
    let n = floor_small(x * std::f32::consts::LOG2_E + 0.5);
    let r = (x - n * EXP_LN2_HI) - n * EXP_LN2_LO;
    let p = ((((c[0] * r + c[1]) * r + c[2]) * r + c[3]) * r + c[4]) * r + c[5];
    (n, r, p * (r * r))
}

/// `e^x`, the kernel's exponential:
///
/// ```text
/// (n, r, q) = exp_reduce(x);
/// p  = (q + r) + 1;                                 // e^r, in [0.70, 1.42]
/// n1 = floor_small(n * 0.5);  n2 = n - n1;          // n1, n2 in [-75, 65]
/// exp = (p * pow2i(n1)) * pow2i(n2);
/// ```
///
/// The first scaling is exact (it stays normal); the second rounds once,
/// into the subnormals below 2⁻¹²⁶ (a correctly rounded subnormal tail) and
/// to +∞ above f32::MAX. Error ≤ 1 ULP for every finite x whose result is
/// normal (tests/kernel_math.rs); `exp(−∞) = 0`, `exp(+∞) = +∞`,
/// `exp(±0) = 1`, NaN gives NaN; monotone non-decreasing.
#[inline]
pub fn exp_f32(x: f32) -> f32 {
    let (n, r, q) = exp_reduce(x);
    let p = (q + r) + 1.0;
    let n1 = floor_small(n * 0.5);
    let n2 = n - n1;
    (p * pow2i(n1)) * pow2i(n2)
}

/// The mean optical depth (`render.shading_depth`, `docs/algorithm.md` §6.1)
/// `m(y) = ∫₀^y τ e^{−τ} dτ / ∫₀^y e^{−τ} dτ
/// = 1 − y/(e^y − 1)` of the light a segment of optical depth y sends along
/// the ray (each depth weighted by its transmittance): y/2 for a thin
/// segment, → 1 for a thick one, increasing, below `min(y/2, 1)`.
/// Evaluated as `y·(1/2 − y·(1/12 − y²·(1/720 − y²/30240)))` below y = 1/4,
/// `1 − y / exp_m1_f32(y)` up to 64, 1 above (and for NaN).
#[inline]
pub fn mean_received_depth(y: f32) -> f32 {
    if y < 0.25 {
        let y2 = y * y;
        y * (0.5 - y * (1.0 / 12.0 - y2 * (1.0 / 720.0 - y2 * (1.0 / 30240.0))))
    } else if y < 64.0 {
        1.0 - y / exp_m1_f32(y)
    } else {
        1.0
    }
}

/// [`exp_reduce`] per lane: `(n, r, q)` of every lane bit for bit (the
/// products by the coefficients commute, which IEEE multiplication does
/// exactly).
#[inline(always)]
fn exp_reduce_lanes<L: Lane>(x: L) -> (L, L, L) {
    let c = &EXP_COEFFS;
    let x = clamp(x, L::splat(EXP_ARG_MIN), L::splat(EXP_ARG_MAX));
    let n = floor_small(x * std::f32::consts::LOG2_E + 0.5);
    let r = (x - n * EXP_LN2_HI) - n * EXP_LN2_LO;
    let p = ((((r * c[0] + c[1]) * r + c[2]) * r + c[3]) * r + c[4]) * r + c[5];
    (n, r, p * (r * r))
}

/// [`exp_f32`] per lane: the same operations in the same order (the
/// reduction, `p = (q + r) + 1`, the two power-of-two scalings), so every
/// lane is `exp_f32` of its input bit for bit (tests/kernel_math.rs).
#[inline(always)]
pub fn exp_lanes<L: Lane>(x: L) -> L {
    let (n, r, q) = exp_reduce_lanes(x);
    let e_r = (q + r) + 1.0;
    let n1 = floor_small(n * 0.5);
    let n2 = n - n1;
    let pow2 = |k: L| L::from_fn(|l| pow2i(k.lane(l)));
    (e_r * pow2(n1)) * pow2(n2)
}

/// `e^x − 1` without the cancellation of `exp(x) − 1`:
///
/// ```text
/// (n, r, q) = exp_reduce(x);
/// p = r + q;                                        // e^r - 1, |p| ≤ 0.42
/// h = pow2i(max(n, -125) - 1);  s = h * 2;          // 2^n (2^-125 below: -1 anyway)
/// em1 = (n < 25) ? s * p + (s - 1)                  // 2^n p + (2^n - 1)
///                : (h * p + h) * 2;                 // no 2^128; +∞ past f32::MAX
/// em1 = (x == 0) ? x : em1;                         // keeps ±0
/// ```
///
/// For n ≤ 24 the products by 2ⁿ and `2ⁿ − 1` are exact and the sum rounds
/// once; above, `−1` is below half an ULP. Error ≤ 2 ULP for every finite x
/// (tests/kernel_math.rs); −1 for x ≤ −17.4 and −∞, +∞ above 88.72, ±0 for
/// ±0, NaN for NaN; monotone non-decreasing.
#[inline]
pub fn exp_m1_f32(x: f32) -> f32 {
    let (n, r, q) = exp_reduce(x);
    let p = r + q;
    let nc = n.max(-125.0);
    let h = pow2i(nc - 1.0);
    let s = h * 2.0;
    let v = if n < 25.0 {
        s * p + (s - 1.0)
    } else {
        (h * p + h) * 2.0
    };
    if x == 0.0 {
        x
    } else {
        v
    }
}

/// [`exp_m1_f32`] per lane: the same operations in the same order (the
/// reduction of [`exp_lanes`], `p = r + q`, the scalings by 2ⁿ and the
/// ±0 rule, the branches as selects), so every lane is `exp_m1_f32` of its
/// input bit for bit (tests/kernel_math.rs).
#[inline(always)]
pub fn exp_m1_lanes<L: Lane>(x: L) -> L {
    let (n, r, q) = exp_reduce_lanes(x);
    let p = r + q;
    let nc = n.max(L::splat(-125.0));
    let h = L::from_fn(|l| pow2i(nc.lane(l) - 1.0));
    let s = h * 2.0;
    let low = s * p + (s - 1.0);
    let high = (h * p + h) * 2.0;
    let v = L::select(n.lt(L::splat(25.0)), low, high);
    L::select(x.eq(L::splat(0.0)), x, v)
}

/// `ln 2` split for [`log_f32`] and [`ln_1p_f32`] (FreeBSD `logf`):
/// `LOG_LN2_HI` = 0.693138123 has 16 significant bits, so `k · LOG_LN2_HI`
/// is exact for every exponent k; `LOG_LN2_HI + LOG_LN2_LO` is ln 2 to 10⁻¹².
pub const LOG_LN2_HI: f32 = 0.693_138_1;
/// The low part of ln 2 (see [`LOG_LN2_HI`]).
pub const LOG_LN2_LO: f32 = 9.058_001e-6;

/// `LOG_COEFFS[0…3]` = Lg1…Lg4 of [`log_f32`]'s polynomial
/// `R(z) = z (Lg1 + z (Lg2 + z (Lg3 + z Lg4)))`, `z = s²`, the minimax fit
/// of `ln((1 + s)/(1 − s)) − 2s − …` on |s| ≤ 0.1716 of FreeBSD `logf`
/// (bit patterns 0x3f2aaaaa, 0x3eccce13, 0x3e91e9ee, 0x3e789e26).
pub const LOG_COEFFS: [f32; 4] = [0.666_666_6, 0.400_009_72, 0.284_987_87, 0.242_790_79];

/// `k ln 2 + ln(1 + f) + c` for `1 + f ∈ [√½, √2]`, the common end of
/// [`log_f32`] and [`ln_1p_f32`] (FreeBSD `logf`'s evaluation):
///
/// ```text
/// s = f / (2 + f);  z = s * s;
/// R = z * (Lg1 + z * (Lg2 + z * (Lg3 + z * Lg4)));
/// hfsq = 0.5 * f * f;                                // (0.5 * f) * f
/// ln = k * LN2_HI - ((hfsq - (s * (hfsq + R) + (k * LN2_LO + c))) - f);
/// ```
///
/// `f` enters exactly; every other term is a small correction to it, so the
/// rounding of `s` and `R` costs a fraction of an ULP.
#[inline(always)]
fn log_core(k: f32, f: f32, c: f32) -> f32 {
    let g = &LOG_COEFFS;
    let s = f / (2.0 + f);
    let z = s * s;
    let r = z * (g[0] + z * (g[1] + z * (g[2] + z * g[3])));
    let hfsq = 0.5 * f * f;
    k * LOG_LN2_HI - ((hfsq - (s * (hfsq + r) + (k * LOG_LN2_LO + c))) - f)
}

/// `ln(x)`, the natural logarithm of the fitted model (the table lookup
/// keeps its cheaper [`ln_f32`], whose bits the stored tables' tests pin):
///
/// ```text
/// sub = (x < MIN_POSITIVE);  xs = sub ? x * 2^25 : x; // 33554432
/// (k, m) = split_exponent(xs);  k = sub ? k - 25 : k;
/// ln = log_core(k, m - 1, 0);                        // m - 1 exact
/// ln = (x == 0) ? -INF : (x == INF) ? INF : (x > 0) ? ln : NaN;
/// ```
///
/// Error ≤ 1 ULP for every positive finite x, subnormals included
/// (tests/kernel_math.rs); `ln(1) = +0`; monotone non-decreasing.
#[inline]
pub fn log_f32(x: f32) -> f32 {
    let sub = x < f32::MIN_POSITIVE;
    let xs = if sub { x * 33_554_432.0 } else { x };
    let (k, m) = split_exponent(xs);
    let k = if sub { k - 25.0 } else { k };
    let v = log_core(k, m - 1.0, 0.0);
    if x == 0.0 {
        f32::NEG_INFINITY
    } else if x == f32::INFINITY {
        f32::INFINITY
    } else if x > 0.0 {
        v
    } else {
        f32::NAN
    }
}

/// `ln(1 + x)` without the rounding of `1 + x` (FreeBSD `log1pf`'s
/// correction term):
///
/// ```text
/// u = 1 + x;  (k, m) = split_exponent(u);
/// f = (k == 0) ? x : m - 1;                          // k = 0: x is exact
/// c = (k == 0 || k >= 25) ? 0 : (x - (u - 1)) / u;  // (1 + x - u) / u
///                                  // u - 1 and x - (u - 1) are exact for k ≤ 23
/// ln1p = log_core(k, f, c);
/// ln1p = (x == 0) ? x : (x == -1) ? -INF : (x == INF) ? INF
///      : (x > -1) ? ln1p : NaN;
/// ```
///
/// Error ≤ 2 ULP for every finite x > −1 (tests/kernel_math.rs); ±0 for
/// ±0; monotone non-decreasing.
#[inline]
pub fn ln_1p_f32(x: f32) -> f32 {
    let u = 1.0 + x;
    let (k, m) = split_exponent(u);
    let f = if k == 0.0 { x } else { m - 1.0 };
    let c = if k == 0.0 || k >= 25.0 {
        0.0
    } else {
        (x - (u - 1.0)) / u
    };
    let v = log_core(k, f, c);
    if x == 0.0 {
        x
    } else if x == -1.0 {
        f32::NEG_INFINITY
    } else if x == f32::INFINITY {
        f32::INFINITY
    } else if x > -1.0 {
        v
    } else {
        f32::NAN
    }
}

/// π/4 in four parts for [`sin_cos_f32`]'s reduction (Cephes `sinf`'s
/// DP1, DP2 and its DP3 split in two): 7, 11 and 12 significant bits, so
/// `y · SIN_PI4[i]` is exact for the quadrant counts y < 2¹²; the sum is
/// π/4 to 4·10⁻²⁰.
pub const SIN_PI4: [f32; 4] = [
    0.785_156_25,
    0.000_241_875_65,
    3.774_766_8e-8,
    1.281_672e-12,
];

/// 4/π in f32 (1.27323949), the quadrant scale of [`sin_cos_f32`].
pub const FOUR_OVER_PI: f32 = 1.273_239_5;

/// `SIN_COEFFS` s0…s2 of `sin r ≈ r + r z ((s0 z + s1) z + s2)` and
/// `COS_COEFFS` c0…c2 of `cos r ≈ 1 − z/2 + z² ((c0 z + c1) z + c2)`,
/// z = r², |r| ≤ π/4 (Cephes `sinf`/`cosf`), as f32 literals.
pub const SIN_COEFFS: [f32; 3] = [-0.000_195_152_96, 0.008_332_161, -0.166_666_55];
/// See [`SIN_COEFFS`].
pub const COS_COEFFS: [f32; 3] = [2.443_315_7e-5, -0.001_388_731_6, 0.041_666_646];

/// `(sin x, cos x)`, the fitted model's sine and cosine:
///
/// ```text
/// a = min(abs(x), 2^24);                             // 16777216
/// j = floor_small(a * FOUR_OVER_PI);
/// y = j + (j - 2 * floor_small(j * 0.5));            // the even one of j, j + 1
/// q = y * 0.5 - 4 * floor_small(y * 0.125);          // quadrant 0..3
/// r = (((a - y * P0) - y * P1) - y * P2) - y * P3;   // P = SIN_PI4, |r| ≤ π/4
/// z = r * r;
/// sp = ((s0 * z + s1) * z + s2) * z * r + r;         // (((…) * z) * r) + r
/// cp = ((c0 * z + c1) * z + c2) * z * z - 0.5 * z + 1;
/// sin_a = [sp, cp, -sp, -cp][q];  cos = [cp, -sp, -cp, sp][q];
/// sin = (x == 0) ? x : (x < 0) ? -sin_a : sin_a;
/// both NaN when x is NaN or ±∞.
/// ```
///
/// Error ≤ 2 ULP of sin and of cos for |x| ≤ 2048 (tests/kernel_math.rs);
/// beyond, finite and within [−1, 1] but losing accuracy as the reduction's
/// products stop being exact.
#[inline]
pub fn sin_cos_f32(x: f32) -> (f32, f32) {
    let (sc, cc) = (&SIN_COEFFS, &COS_COEFFS);
    let a = x.abs().min(16_777_216.0);
    let j = floor_small(a * FOUR_OVER_PI);
    let y = j + (j - 2.0 * floor_small(j * 0.5));
    let q = y * 0.5 - 4.0 * floor_small(y * 0.125);
    let p = &SIN_PI4;
    let r = (((a - y * p[0]) - y * p[1]) - y * p[2]) - y * p[3];
    let z = r * r;
    let sp = ((sc[0] * z + sc[1]) * z + sc[2]) * z * r + r;
    let cp = ((cc[0] * z + cc[1]) * z + cc[2]) * z * z - 0.5 * z + 1.0;
    let (sa, ca) = if q == 0.0 {
        (sp, cp)
    } else if q == 1.0 {
        (cp, -sp)
    } else if q == 2.0 {
        (-sp, -cp)
    } else {
        (-cp, sp)
    };
    if !x.is_finite() {
        return (f32::NAN, f32::NAN);
    }
    let s = if x == 0.0 {
        x
    } else if x < 0.0 {
        -sa
    } else {
        sa
    };
    (s, ca)
}
