//! The kernel's single-precision shader functions (`acos_f32` and `ln_f32`
//! of the table lookup, `atan2_f32` of the view angles; the transcendentals
//! `exp_f32`, `exp_m1_f32`, `log_f32`, `ln_1p_f32`, `sin_cos_f32` of the
//! march, the density, aerial perspective and the fitted model) against f64
//! libm: the error budgets their docs state, over dense sweeps and the
//! special points (±1, 0, the axes, the octant boundaries, ±∞, NaN), and the
//! monotonicity the march's cut-off test relies on.

use cloudref::render::kernel::atan2_f32;
use cloudref::render::kernel::march::cutoff_safe_depth;
use cloudref::render::kernel::MIN_TRANSMITTANCE;
use cloudref::shader::math::{exp_f32, exp_m1_f32, ln_1p_f32, log_f32, sin_cos_f32};
use cloudref::transport::table::{acos_f32, ln_f32};
use std::f64::consts::PI;

/// Every f32 in [lo, hi] with a stride of `step` representable values.
fn f32_sweep(lo: f32, hi: f32, step: u32) -> impl Iterator<Item = f32> {
    let mut x = lo;
    std::iter::from_fn(move || {
        if x > hi {
            return None;
        }
        let out = x;
        let b = x.to_bits();
        x = if x >= 0.0 {
            f32::from_bits(b + step)
        } else if b - step >= 0x8000_0000 && f32::from_bits(b - step) < 0.0 {
            f32::from_bits(b - step)
        } else {
            0.0
        };
        Some(out)
    })
}

#[test]
fn acos_f32_is_within_5e_7_rad_on_minus_1_to_1() {
    let mut worst = (0.0f64, 0.0f32);
    for x in f32_sweep(-1.0, 1.0, 97) {
        let e = (acos_f32(x) as f64 - (x as f64).acos()).abs();
        if e > worst.0 {
            worst = (e, x);
        }
    }
    assert!(
        worst.0 <= 5e-7,
        "max error {:.3e} at x = {}",
        worst.0,
        worst.1
    );
    assert_eq!(acos_f32(1.0), 0.0);
    assert!((acos_f32(-1.0) as f64 - PI).abs() < 4e-7);
    // Exactly the f32 π/2: μ_L = 0 must read the table's grazing row (T = 0).
    assert_eq!(acos_f32(0.0), std::f32::consts::FRAC_PI_2);
    assert_eq!(acos_f32(-0.0), std::f32::consts::FRAC_PI_2);
    assert_eq!(acos_f32(-1.0), std::f32::consts::PI);
    assert!(acos_f32(f32::NAN).is_nan());
    // Monotone decreasing (the table's φ axes rely on the ordering).
    let mut prev = f32::INFINITY;
    for x in f32_sweep(-1.0, 1.0, 4099) {
        let a = acos_f32(x);
        assert!(a <= prev, "acos_f32 not monotone at {x}");
        prev = a;
    }
}

#[test]
fn ln_f32_is_within_its_budget_from_1e_minus_30_to_1e30() {
    let mut worst = (0.0f64, 0.0f32);
    for x in f32_sweep(1e-30, 1e30, 9973) {
        let exact = (x as f64).ln();
        let e = (ln_f32(x) as f64 - exact).abs();
        let budget = 2e-7 + 2.4e-7 * exact.abs();
        if e / budget > worst.0 {
            worst = (e / budget, x);
        }
    }
    assert!(
        worst.0 <= 1.0,
        "error {:.2}× the budget at x = {}",
        worst.0,
        worst.1
    );
    assert_eq!(ln_f32(1.0), 0.0);
    for k in -20..=20 {
        let x = 2f32.powi(k);
        assert!((ln_f32(x) as f64 - (x as f64).ln()).abs() < 1e-6, "2^{k}");
    }
    assert!(ln_f32(f32::INFINITY).is_finite());
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(2.0 * PI);
    d.min(2.0 * PI - d)
}

#[test]
fn atan2_f32_is_within_5e_7_rad_all_around() {
    let mut worst = (0.0f64, 0.0f32, 0.0f32);
    let n = 200_000;
    for i in 0..n {
        let th = -PI + 2.0 * PI * (i as f64 + 0.5) / n as f64;
        for r in [1e-20f64, 1e-3, 0.7, 1.0, 3.0e4] {
            let (y, x) = ((r * th.sin()) as f32, (r * th.cos()) as f32);
            let e = angle_diff(atan2_f32(y, x) as f64, (y as f64).atan2(x as f64));
            if e > worst.0 {
                worst = (e, y, x);
            }
        }
    }
    assert!(
        worst.0 <= 5e-7,
        "max error {:.3e} at y = {}, x = {}",
        worst.0,
        worst.1,
        worst.2
    );
    // Axes, diagonals, the tan(π/8) octant boundary, zero.
    let cases = [
        (0.0f32, 1.0f32),
        (1.0, 0.0),
        (0.0, -1.0),
        (-1.0, 0.0),
        (1.0, 1.0),
        (-1.0, -1.0),
        (0.414_213_57, 1.0),
        (0.414_213_6, 1.0),
        (1.0, 0.414_213_57),
        (-2.0, 5.0),
    ];
    for (y, x) in cases {
        let e = angle_diff(atan2_f32(y, x) as f64, (y as f64).atan2(x as f64));
        assert!(e <= 5e-7, "atan2_f32({y}, {x}): error {e:.3e}");
    }
    assert_eq!(atan2_f32(0.0, 0.0), 0.0);
    assert_eq!(atan2_f32(0.0, 1.0), 0.0);
    let r = atan2_f32(0.3, -0.8);
    assert!(r > 0.0 && r <= std::f32::consts::PI);
    assert!(atan2_f32(-0.3, -0.8) < 0.0);
}

/// The error of `got` against the exact value `exact`, in units in the last
/// place of `exact` rounded to f32 (the spacing of the f32 binade `exact`
/// lies in; 2⁻¹⁴⁹ in the subnormals). Infinite when one is zero and the
/// other not.
fn ulp_error(got: f32, exact: f64) -> f64 {
    if exact == 0.0 {
        return if got == 0.0 { 0.0 } else { f64::INFINITY };
    }
    let e = exact.abs().log2().floor().max(-126.0);
    (got as f64 - exact).abs() / 2f64.powf(e - 23.0)
}

/// The worst ULP error of `f` against `exact` over `f32_sweep(lo, hi, step)`
/// (printed: `cargo test --release --test kernel_math -- --nocapture ulp`).
/// (`hi` must be below `f32::MAX`: the sweep stops at the first value above it.)
fn worst_ulps(
    lo: f32,
    hi: f32,
    step: u32,
    f: impl Fn(f32) -> f32,
    exact: impl Fn(f64) -> f64,
) -> (f64, f32) {
    let mut worst = (0.0f64, 0.0f32);
    for x in f32_sweep(lo, hi, step) {
        let u = ulp_error(f(x), exact(x as f64));
        if u > worst.0 || u.is_nan() {
            worst = (u, x);
        }
    }
    eprintln!(
        "[{lo:e}, {hi:e}] every {step}th f32: {:.3} ULP at {:e}",
        worst.0, worst.1
    );
    worst
}

/// `f` is non-decreasing over 256 consecutive f32 values around each of
/// the sweep's points (a neighbourhood of every point is where a reduction
/// boundary or a rounding of the polynomial could step back).
fn assert_monotone(lo: f32, hi: f32, step: u32, f: impl Fn(f32) -> f32, what: &str) {
    for x in f32_sweep(lo, hi, step) {
        let mut prev = f32::NEG_INFINITY;
        let mut y = x;
        for _ in 0..256 {
            let v = f(y);
            assert!(v >= prev, "{what} decreases at {y:e}: {v:e} < {prev:e}");
            prev = v;
            y = y.next_up();
        }
    }
}

#[test]
fn exp_f32_is_within_1_ulp_wherever_the_result_is_finite() {
    let (u, x) = worst_ulps(-104.0, 88.72, 97, exp_f32, f64::exp);
    assert!(u <= 1.0, "exp_f32: {u:.3} ULP at {x:e}");
    // The march's range (optical depths, e^{−τ}), densely.
    let (u, x) = worst_ulps(-30.0, 0.0, 61, exp_f32, f64::exp);
    assert!(u <= 1.0, "exp_f32: {u:.3} ULP at {x:e}");
    assert_eq!(exp_f32(0.0), 1.0);
    assert_eq!(exp_f32(-0.0), 1.0);
    assert_eq!(exp_f32(f32::NEG_INFINITY), 0.0);
    assert_eq!(exp_f32(-104.0), 0.0);
    assert_eq!(exp_f32(-1e30), 0.0);
    assert_eq!(exp_f32(f32::INFINITY), f32::INFINITY);
    assert_eq!(exp_f32(88.8), f32::INFINITY);
    assert!(exp_f32(88.72).is_finite());
    assert!(exp_f32(f32::NAN).is_nan());
    // The smallest subnormal and the rounding to zero below it.
    assert_eq!(exp_f32(-103.28), f32::from_bits(1));
    assert!(exp_f32(-87.0) > 0.0 && exp_f32(-87.0) < 2e-38);
    assert_monotone(-104.0, 89.0, 1_000_003, exp_f32, "exp_f32");
    assert_monotone(-1.0, 1.0, 100_003, exp_f32, "exp_f32");
}

#[test]
fn exp_m1_f32_is_within_2_ulp_and_exact_at_zero() {
    let (u, x) = worst_ulps(-20.0, 88.72, 97, exp_m1_f32, f64::exp_m1);
    assert!(u <= 2.0, "exp_m1_f32: {u:.3} ULP at {x:e}");
    // Small arguments (thin steps, thin air), densely.
    let (u, x) = worst_ulps(-1.0, 1.0, 97, exp_m1_f32, f64::exp_m1);
    assert!(u <= 2.0, "exp_m1_f32: {u:.3} ULP at {x:e}");
    let (u, x) = worst_ulps(1e-30, 1e-3, 97, exp_m1_f32, f64::exp_m1);
    assert!(u <= 1.0, "exp_m1_f32: {u:.3} ULP at {x:e}");
    assert_eq!(exp_m1_f32(0.0).to_bits(), 0.0f32.to_bits());
    assert_eq!(exp_m1_f32(-0.0).to_bits(), (-0.0f32).to_bits());
    assert_eq!(exp_m1_f32(1e-30), 1e-30);
    assert_eq!(exp_m1_f32(f32::from_bits(1)), f32::from_bits(1));
    assert_eq!(exp_m1_f32(-17.5), -1.0);
    assert_eq!(exp_m1_f32(f32::NEG_INFINITY), -1.0);
    assert_eq!(exp_m1_f32(f32::INFINITY), f32::INFINITY);
    assert_eq!(exp_m1_f32(88.8), f32::INFINITY);
    assert!(exp_m1_f32(f32::NAN).is_nan());
    assert_monotone(-20.0, 89.0, 1_000_003, exp_m1_f32, "exp_m1_f32");
    assert_monotone(-1.0, 1.0, 100_003, exp_m1_f32, "exp_m1_f32");
}

#[test]
fn log_f32_is_within_1_ulp_for_every_positive_float() {
    let (u, x) = worst_ulps(f32::from_bits(1), 3.4e38, 197, log_f32, f64::ln);
    assert!(u <= 1.0, "log_f32: {u:.3} ULP at {x:e}");
    let (u, x) = worst_ulps(0.5, 2.0, 7, log_f32, f64::ln);
    assert!(u <= 1.0, "log_f32: {u:.3} ULP at {x:e}");
    assert_eq!(log_f32(1.0).to_bits(), 0.0f32.to_bits());
    for k in -149..=127 {
        let x = 2f64.powi(k);
        assert_eq!(log_f32(x as f32), (x.ln()) as f32, "2^{k}");
    }
    assert_eq!(log_f32(0.0), f32::NEG_INFINITY);
    assert_eq!(log_f32(-0.0), f32::NEG_INFINITY);
    assert_eq!(log_f32(f32::INFINITY), f32::INFINITY);
    assert!(log_f32(-1.0).is_nan());
    assert!(log_f32(f32::NAN).is_nan());
    assert_monotone(1e-40, 3e38, 1_000_003, log_f32, "log_f32");
}

#[test]
fn ln_1p_f32_is_within_1_ulp_above_minus_1() {
    let (u, x) = worst_ulps(-0.999_999_9, 3.4e38, 197, ln_1p_f32, f64::ln_1p);
    assert!(u <= 1.0, "ln_1p_f32: {u:.3} ULP at {x:e}");
    // Around the reduction boundaries 1 + x = √½, √2, 2, densely.
    for (lo, hi) in [(-0.35, -0.25), (0.35, 0.45), (0.9, 1.1)] {
        let (u, x) = worst_ulps(lo, hi, 3, ln_1p_f32, f64::ln_1p);
        assert!(u <= 1.0, "ln_1p_f32: {u:.3} ULP at {x:e}");
    }
    let (u, x) = worst_ulps(1e-30, 1e-3, 97, ln_1p_f32, f64::ln_1p);
    assert!(u <= 1.0, "ln_1p_f32: {u:.3} ULP at {x:e}");
    assert_eq!(ln_1p_f32(0.0).to_bits(), 0.0f32.to_bits());
    assert_eq!(ln_1p_f32(-0.0).to_bits(), (-0.0f32).to_bits());
    assert_eq!(ln_1p_f32(1e-30), 1e-30);
    assert_eq!(ln_1p_f32(1.0), std::f32::consts::LN_2);
    assert_eq!(ln_1p_f32(-1.0), f32::NEG_INFINITY);
    assert_eq!(ln_1p_f32(f32::INFINITY), f32::INFINITY);
    assert!(ln_1p_f32(f32::MAX).is_finite());
    assert!(ln_1p_f32(-2.0).is_nan());
    assert!(ln_1p_f32(f32::NAN).is_nan());
    assert_monotone(-0.999, 3e38, 1_000_003, ln_1p_f32, "ln_1p_f32");
}

#[test]
fn sin_cos_f32_is_within_2_ulp_over_the_fitted_models_arguments() {
    // The fit evaluates sin ψ_V, cos ψ_V (|ψ_V| ≤ π) and sin(G φ_L),
    // sin(K φ_L) with |G|, |K| < 160 and φ_L ≤ π/2: |x| < 256.
    let sin = |x: f32| sin_cos_f32(x).0;
    let cos = |x: f32| sin_cos_f32(x).1;
    let (u, x) = worst_ulps(-256.0, 256.0, 211, sin, f64::sin);
    assert!(u <= 2.0, "sin: {u:.3} ULP at {x:e}");
    let (u, x) = worst_ulps(-256.0, 256.0, 211, cos, f64::cos);
    assert!(u <= 2.0, "cos: {u:.3} ULP at {x:e}");
    let (u, x) = worst_ulps(-4.0, 4.0, 97, sin, f64::sin);
    assert!(u <= 2.0, "sin: {u:.3} ULP at {x:e}");
    let (u, x) = worst_ulps(-4.0, 4.0, 97, cos, f64::cos);
    assert!(u <= 2.0, "cos: {u:.3} ULP at {x:e}");
    // The f32 multiples of π/2 (zero crossings: the reduction's accuracy).
    for k in -160i32..=160 {
        let x = (k as f64 * std::f64::consts::FRAC_PI_2) as f32;
        let (s, c) = sin_cos_f32(x);
        let (us, uc) = (
            ulp_error(s, (x as f64).sin()),
            ulp_error(c, (x as f64).cos()),
        );
        assert!(us <= 2.0 && uc <= 2.0, "x = {x:e}: {us:.2}, {uc:.2} ULP");
    }
    assert_eq!(sin_cos_f32(0.0), (0.0, 1.0));
    assert_eq!(sin_cos_f32(-0.0).0.to_bits(), (-0.0f32).to_bits());
    assert_eq!(sin_cos_f32(1e-30), (1e-30, 1.0));
    for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let (s, c) = sin_cos_f32(x);
        assert!(s.is_nan() && c.is_nan());
    }
    // Far beyond the kernel's range: finite and bounded.
    for x in [1e5f32, -3.3e7, 1e20, f32::MAX] {
        let (s, c) = sin_cos_f32(x);
        assert!(s.abs() <= 1.001 && c.abs() <= 1.001, "{x:e}: {s}, {c}");
    }
}

#[test]
fn march_cutoff_skip_never_skips_a_step_that_would_stop() {
    // For every incoming transmittance a segment can start with
    // (MIN ≤ trans ≤ 1), the largest τ the skip lets through untested,
    // τ_safe, leaves the computed trans·e^{−τ} at or above MIN; exp_f32 is
    // monotone, so every smaller τ does too: skipping the test changes no
    // break.
    for trans in f32_sweep(MIN_TRANSMITTANCE, 1.0, 977) {
        let ts = cutoff_safe_depth(trans);
        assert!(
            trans * exp_f32(-ts) >= MIN_TRANSMITTANCE,
            "trans = {trans:e}: τ_safe = {ts} stops the march"
        );
        // ...and the skip is not vacuous: τ_safe is within 2·10⁻³ of the
        // exact depth at which the march stops.
        let exact = (trans as f64 / MIN_TRANSMITTANCE as f64).ln();
        assert!((ts as f64) > exact - 2e-3, "trans = {trans:e}");
    }
    assert_eq!(
        cutoff_safe_depth(MIN_TRANSMITTANCE * 0.5),
        f32::NEG_INFINITY
    );
    assert_eq!(cutoff_safe_depth(f32::NAN), f32::NEG_INFINITY);
}

/// Asserts that a lane function gives the scalar's bits in every lane of
/// the 1-, 4- and 8-lane types over `xs` (NaN as one value).
fn assert_lanes(
    xs: &[f32],
    scalar: impl Fn(f32) -> f32,
    f1: impl Fn(f32) -> f32,
    f4: impl Fn(cloudref::shader::Lanes<4>) -> cloudref::shader::Lanes<4>,
    f8: impl Fn(cloudref::shader::Lanes<8>) -> cloudref::shader::Lanes<8>,
) {
    use cloudref::shader::{Lane, Lanes};
    let bits = |v: f32| if v.is_nan() { u32::MAX } else { v.to_bits() };
    for chunk in xs.chunks(8) {
        let at = |l: usize| chunk[l % chunk.len()];
        let want: Vec<u32> = (0..8).map(|l| bits(scalar(at(l)))).collect();
        let v4 = f4(Lanes::<4>::from_fn(at));
        let v8 = f8(Lanes::<8>::from_fn(at));
        for (l, &w) in want.iter().enumerate() {
            assert_eq!(bits(f1(at(l))), w, "f32 lane at {}", at(l));
            if l < 4 {
                assert_eq!(bits(v4.lane(l)), w, "4 lanes at {}", at(l));
            }
            assert_eq!(bits(v8.lane(l)), w, "8 lanes at {}", at(l));
        }
    }
}

#[test]
fn exp_lanes_is_exp_f32_in_every_lane() {
    // The per-lane exponential of the table lookup's ln T blend: the same
    // operations as exp_f32, so the same bits, on the 1-, 4- and 8-lane types.
    use cloudref::shader::math::exp_lanes;
    let mut xs: Vec<f32> = f32_sweep(-110.0, 95.0, 4099).collect();
    xs.extend([
        0.0,
        -0.0,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        -104.0,
        89.0,
        88.72,
        -87.3,
        1e-30,
    ]);
    assert_lanes(&xs, exp_f32, exp_lanes, exp_lanes, exp_lanes);
}

#[test]
fn exp_m1_lanes_is_exp_m1_f32_in_every_lane() {
    // The per-lane e^x − 1 of the truncated order 1's 4-lane step: the same
    // operations as exp_m1_f32, so the same bits, on the 1-, 4- and 8-lane
    // types (the ±0 rule, both scalings and the clamps included).
    use cloudref::shader::math::exp_m1_lanes;
    let mut xs: Vec<f32> = f32_sweep(-110.0, 95.0, 4099).collect();
    xs.extend(f32_sweep(-1e-3, 1e-3, 64));
    xs.extend([
        0.0,
        -0.0,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        -104.0,
        -17.4,
        24.5,
        25.0,
        89.0,
        88.72,
        1e-30,
        -1e-30,
    ]);
    assert_lanes(&xs, exp_m1_f32, exp_m1_lanes, exp_m1_lanes, exp_m1_lanes);
}

#[test]
fn segment_inscatter_lanes_is_segment_inscatter_in_every_lane() {
    // Eq. 1's step integral, 4 lanes at a time (the truncated order 1's
    // three channels and the physical medium): the scalar's bits in every
    // lane, across both branches (|ΔE| below and above 10⁻⁴), falling and
    // rising exponents, an infinite one (no light) and NaN.
    use cloudref::render::kernel::march::{segment_inscatter, segment_inscatter_lanes};
    use cloudref::shader::{Lane, Lanes};
    let es: Vec<f32> = [
        0.0,
        1e-6,
        5e-5,
        1e-4,
        2e-4,
        0.3,
        1.0,
        7.5,
        40.0,
        103.9,
        200.0,
        f32::INFINITY,
        f32::NAN,
    ]
    .to_vec();
    let bits = |v: f32| if v.is_nan() { u32::MAX } else { v.to_bits() };
    let mut pairs = Vec::new();
    for &a in &es {
        for &b in &es {
            pairs.push((a, b));
            pairs.push((a, a + b * 1e-5));
        }
    }
    for (kr, len) in [(0.0452f32, 3.7f32), (0.02, 0.0), (1.5e-3, 250.0)] {
        for chunk in pairs.chunks(4) {
            let at = |l: usize| chunk[l % chunk.len()];
            let v = segment_inscatter_lanes(
                kr,
                len,
                Lanes::<4>::from_fn(|l| at(l).0),
                Lanes::<4>::from_fn(|l| at(l).1),
            );
            for l in 0..4 {
                let (e0, e1) = at(l);
                let w = bits(segment_inscatter(kr, len, e0, e1));
                assert_eq!(bits(v.lane(l)), w, "lane {l}: e0 {e0}, e1 {e1}");
                assert_eq!(bits(segment_inscatter_lanes(kr, len, e0, e1)), w);
            }
        }
    }
}
