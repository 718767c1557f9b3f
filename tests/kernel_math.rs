//! The kernel's single-precision shader functions (`acos_f32` and `ln_f32`
//! of the table lookup, `atan2_f32` of the view angles) against f64 libm:
//! the error budgets their docs state, over dense sweeps and the special
//! points (±1, 0, the axes, the octant boundaries).

use cloudref::render::kernel::atan2_f32;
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
