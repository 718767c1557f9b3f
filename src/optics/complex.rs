//! A minimal f64 complex number for the Mie solver.
//!
//! cloudref writes refractive indices as m = n − ik (absorption as a
//! negative imaginary part, Wiscombe's MIEV0 convention); see
//! `docs/conventions.md`. This type itself has no convention: it is plain
//! complex arithmetic. It is kept local (instead of a dependency) because
//! the solver needs only + − × ÷, conjugate and modulus.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A complex number `re + i·im` in f64.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Complex {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
}

impl Complex {
    /// `re + i·im`.
    pub const fn new(re: f64, im: f64) -> Self {
        Complex { re, im }
    }
    /// Complex conjugate.
    pub fn conj(self) -> Self {
        Complex::new(self.re, -self.im)
    }
    /// Squared modulus |z|².
    pub fn norm_sqr(self) -> f64 {
        self.re * self.re + self.im * self.im
    }
    /// Modulus |z|, computed without intermediate overflow.
    pub fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
    /// Multiplicative inverse 1/z (Smith's algorithm: no overflow for large |z|).
    pub fn inv(self) -> Self {
        Complex::new(1.0, 0.0) / self
    }
    /// `z · s` for a real `s`.
    pub fn scale(self, s: f64) -> Self {
        Complex::new(self.re * s, self.im * s)
    }
    /// Both parts finite.
    pub fn is_finite(self) -> bool {
        self.re.is_finite() && self.im.is_finite()
    }
}

impl Add for Complex {
    type Output = Complex;
    fn add(self, o: Complex) -> Complex {
        Complex::new(self.re + o.re, self.im + o.im)
    }
}

impl Sub for Complex {
    type Output = Complex;
    fn sub(self, o: Complex) -> Complex {
        Complex::new(self.re - o.re, self.im - o.im)
    }
}

impl Neg for Complex {
    type Output = Complex;
    fn neg(self) -> Complex {
        Complex::new(-self.re, -self.im)
    }
}

impl Mul for Complex {
    type Output = Complex;
    fn mul(self, o: Complex) -> Complex {
        Complex::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
}

impl Div for Complex {
    type Output = Complex;
    /// Smith's (1962) division: scales by the larger component of the
    /// divisor so |o|² is never formed (it would overflow for |o| > 1e154).
    fn div(self, o: Complex) -> Complex {
        if o.re.abs() >= o.im.abs() {
            let r = o.im / o.re;
            let d = o.re + o.im * r;
            Complex::new((self.re + self.im * r) / d, (self.im - self.re * r) / d)
        } else {
            let r = o.re / o.im;
            let d = o.re * r + o.im;
            Complex::new((self.re * r + self.im) / d, (self.im * r - self.re) / d)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic() {
        let a = Complex::new(1.0, 2.0);
        let b = Complex::new(-3.0, 0.5);
        let p = a * b;
        assert_eq!(p, Complex::new(-4.0, -5.5));
        let q = p / b;
        assert!((q - a).abs() < 1e-15);
        let big = Complex::new(1e300, 1e300);
        let r = big / big;
        assert!((r - Complex::new(1.0, 0.0)).abs() < 1e-15);
        assert_eq!(a.conj(), Complex::new(1.0, -2.0));
        assert_eq!(a.norm_sqr(), 5.0);
        assert!((Complex::new(0.0, 2.0).inv() - Complex::new(0.0, -0.5)).abs() < 1e-16);
    }
}
