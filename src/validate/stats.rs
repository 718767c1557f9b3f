//! Small numerical building blocks of the comparison: f32 ULP distance,
//! nearest-rank percentiles, the normal tail probability and the Šidák
//! correction. Each is a pure function, tested against known values.

/// The position of `x` on the ordered line of f32 values: consecutive
/// floats get consecutive integers, `+0` and `−0` both map to 0, negative
/// floats to negative integers. Undefined (meaningless) for NaN.
#[inline]
pub fn f32_ordinal(x: f32) -> i64 {
    let bits = x.to_bits();
    let mag = (bits & 0x7fff_ffff) as i64;
    if bits >> 31 == 1 {
        -mag
    } else {
        mag
    }
}

/// The ULP distance between two f32 values: the number of representable
/// f32 steps from `a` to `b`, counted across zero (`+0` and `−0` are the
/// same point, so the distance from the smallest positive subnormal to the
/// smallest negative one is 2). `±∞` are the steps after `±f32::MAX`. `None`
/// when exactly one of them is NaN; `Some(0)` when both are NaN (a NaN where
/// the reference has a NaN is a match, not an error).
#[inline]
pub fn ulp_distance(a: f32, b: f32) -> Option<u64> {
    match (a.is_nan(), b.is_nan()) {
        (true, true) => Some(0),
        (false, false) => Some(f32_ordinal(a).abs_diff(f32_ordinal(b))),
        _ => None,
    }
}

/// Nearest-rank percentile of `sorted` (ascending): the value at index
/// `ceil(p/100 · n) − 1`, clamped to `[0, n − 1]`; `p = 0` gives the minimum,
/// `p = 100` the maximum. `None` for an empty slice.
pub fn percentile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let n = sorted.len();
    let rank = (p / 100.0 * n as f64).ceil() as usize;
    Some(sorted[rank.clamp(1, n) - 1])
}

/// Two-sided p-value of a standard-normal statistic: `P(|Z| ≥ |z|) =
/// erfc(|z| / √2)`, accurate to double precision in the far tail (libm's
/// erfc), `0` for infinite `z`.
pub fn two_sided_p(z: f64) -> f64 {
    libm::erfc(z.abs() / std::f64::consts::SQRT_2)
}

/// The per-test level that keeps the family-wise error rate at `alpha`
/// over `n` independent tests (Šidák 1967): `1 − (1 − α)^(1/n)`, computed
/// as `−expm1(ln(1 − α) / n)` so it stays accurate for large `n`.
pub fn sidak_level(alpha: f64, n: u64) -> f64 {
    if n <= 1 {
        return alpha;
    }
    -((-alpha).ln_1p() / n as f64).exp_m1()
}

/// The |z| at which [`two_sided_p`] equals `level` (bisection to 1e-12):
/// a pixel-channel passes the z-test when its p-value is above `level`,
/// i.e. when `|z|` is below this.
pub fn z_critical(level: f64) -> f64 {
    if level >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0f64, 40.0f64);
    if level <= two_sided_p(hi) {
        return hi;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if two_sided_p(mid) > level {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ulp_distance_known_values() {
        assert_eq!(ulp_distance(1.0, 1.0), Some(0));
        assert_eq!(ulp_distance(0.0, -0.0), Some(0));
        assert_eq!(
            ulp_distance(1.0, f32::from_bits(1.0f32.to_bits() + 1)),
            Some(1)
        );
        // 1.0 → 2.0 spans one binade: 2^23 steps.
        assert_eq!(ulp_distance(1.0, 2.0), Some(1 << 23));
        let tiny = f32::from_bits(1);
        assert_eq!(ulp_distance(tiny, -tiny), Some(2));
        assert_eq!(ulp_distance(f32::MAX, f32::INFINITY), Some(1));
        assert_eq!(ulp_distance(f32::NAN, 1.0), None);
        assert_eq!(ulp_distance(f32::NAN, f32::NAN), Some(0));
        assert_eq!(ulp_distance(-1.0, 1.0), Some(2 * 0x3f80_0000));
    }

    #[test]
    fn percentile_nearest_rank() {
        let v: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(percentile_sorted(&v, 50.0), Some(5.0));
        assert_eq!(percentile_sorted(&v, 95.0), Some(10.0));
        assert_eq!(percentile_sorted(&v, 91.0), Some(10.0));
        assert_eq!(percentile_sorted(&v, 90.0), Some(9.0));
        assert_eq!(percentile_sorted(&v, 0.0), Some(1.0));
        assert_eq!(percentile_sorted(&v, 100.0), Some(10.0));
        assert_eq!(percentile_sorted(&[], 50.0), None);
    }

    #[test]
    fn normal_tail_and_sidak() {
        // P(|Z| > 1.959963984540054) = 0.05; P(|Z| > 3) = 0.0026997960632601913
        // (values from Python math.erfc)
        assert!((two_sided_p(1.959_963_984_540_054) - 0.05).abs() < 1e-15);
        assert!((two_sided_p(-3.0) - 0.002_699_796_063_260_191_3).abs() < 1e-17);
        assert!((z_critical(0.05) - 1.959_963_984_540_054).abs() < 1e-9);
        // FWER of n tests at the Šidák level is alpha again.
        let (a, n) = (0.01, 1_000_000u64);
        let l = sidak_level(a, n);
        let fwer = 1.0 - (1.0 - l).powf(n as f64);
        assert!((fwer - a).abs() < 1e-9, "{fwer}");
        assert!((l - 1.005_033_580_299_681_6e-8).abs() < 1e-20, "{l}");
        assert_eq!(sidak_level(a, 1), a);
    }
}
