//! `floor` and `round` of an f64 without a libm call.
//!
//! The x86-64 baseline (SSE2) has no rounding instruction (`roundsd` is
//! SSE4.1), so `f64::floor` and `f64::round` compile to calls into the C
//! library. The reference tracer takes several per walk (the crossing
//! grid's cell of a point, the safe grid's nearest node). These are the
//! same functions, bit for bit, on every f64 — signed zeros, halves,
//! infinities and NaN included (tested against the standard library's):
//! truncation by an integer conversion is exact below 2⁵², and every f64
//! at or above it is already an integer.

/// 2⁵²: every f64 of at least this magnitude is an integer.
const INTEGRAL: f64 = 4_503_599_627_370_496.0;

/// [`f64::floor`], bit for bit.
#[inline(always)]
pub fn floor(x: f64) -> f64 {
    // integral already, ±∞ or NaN
    if x.is_nan() || x.abs() >= INTEGRAL {
        return x;
    }
    let t = x as i64 as f64; // trunc(x), exact
    if t > x {
        t - 1.0
    } else {
        // t = 0 keeps x's sign (floor(−0) = −0)
        t.copysign(x)
    }
}

/// [`f64::round`] (halves away from zero), bit for bit.
#[inline(always)]
pub fn round(x: f64) -> f64 {
    if x.is_nan() || x.abs() >= INTEGRAL {
        return x;
    }
    // trunc(x), exact; then the fraction, exact too: |x − t| < 1 with x
    // and t of the same sign
    let t = x as i64 as f64;
    let d = x - t;
    if d >= 0.5 {
        t + 1.0
    } else if d <= -0.5 {
        t - 1.0
    } else {
        t.copysign(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    fn check(x: f64) {
        assert!(
            same(floor(x), x.floor()),
            "floor({x:e}): {} vs {}",
            floor(x),
            x.floor()
        );
        assert!(
            same(round(x), x.round()),
            "round({x:e}): {} vs {}",
            round(x),
            x.round()
        );
    }

    #[test]
    fn edge_values_match_the_standard_library() {
        let half_below = 0.5f64.next_down();
        let big = INTEGRAL;
        let specials = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            half_below,
            -half_below,
            1.5,
            -1.5,
            2.5,
            -2.5,
            1.0f64.next_down(),
            -(1.0f64.next_down()),
            1.0f64.next_up(),
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            big,
            -big,
            big.next_down(),
            -big.next_down(),
            big.next_down() - 0.5,
            big / 2.0 + 0.5,
            -(big / 2.0 + 0.5),
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            2f64.powi(63),
            -(2f64.powi(63)),
        ];
        for x in specials {
            check(x);
        }
        // every integer and half-integer in a range, and their neighbours
        for k in -2000..=2000 {
            let x = k as f64 * 0.5;
            for y in [x, x.next_up(), x.next_down()] {
                check(y);
            }
        }
    }

    #[test]
    fn random_values_match_the_standard_library() {
        let mut rng = crate::rng::Rng::for_item(7, &[0x464c_4f52]);
        for i in 0..200_000 {
            // spread over many magnitudes, both signs
            let u = rng.f64();
            let e = (i % 120) - 60;
            let x = (u - 0.5) * 2f64.powi(e);
            check(x);
            check(f64::from_bits(rng.next_u64()));
        }
    }
}
