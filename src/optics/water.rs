//! Complex refractive index of liquid water in the visible.
//!
//! Source: G. M. Hale and M. R. Querry, "Optical constants of water in the
//! 200-nm to 200-µm wavelength region", Applied Optics 12(3), 555–563 (1973),
//! Table I, the entries from 0.445 to 0.700 µm (`docs/references.md` §5).
//!
//! Returned in cloudref's convention m = n − ik. Between table wavelengths n
//! is interpolated linearly in λ and k log-linearly in λ (k varies by
//! decades across the visible). Outside 445–700 nm the table is not
//! extrapolated: an error asks for an explicit index.

use super::complex::Complex;
use crate::{Error, Result};

/// (λ in nm, n, k) from Hale & Querry (1973).
pub const HALE_QUERRY: [(f64, f64, f64); 6] = [
    (445.0, 1.337, 1.02e-9),
    (475.0, 1.336, 9.35e-10),
    (550.0, 1.333, 1.96e-9),
    (650.0, 1.331, 1.64e-8),
    (675.0, 1.331, 2.23e-8),
    (700.0, 1.331, 3.35e-8),
];

/// m = n − ik of water at `wavelength_nm` (445 ≤ λ ≤ 700 nm).
pub fn water_index(wavelength_nm: f64) -> Result<Complex> {
    let t = &HALE_QUERRY;
    let (lo, hi) = (t[0].0, t[t.len() - 1].0);
    if !(wavelength_nm.is_finite() && wavelength_nm >= lo && wavelength_nm <= hi) {
        return Err(Error::arg(
            "wavelength",
            format!(
                "{wavelength_nm} nm is outside the water-index table ({lo}–{hi} nm, Hale & Querry 1973)"
            ),
            "use wavelengths in 445..700 nm, or call optics::polydisperse with an explicit index",
        ));
    }
    let i = t
        .windows(2)
        .position(|w| wavelength_nm <= w[1].0)
        .unwrap_or(t.len() - 2);
    let (a, b) = (t[i], t[i + 1]);
    let f = (wavelength_nm - a.0) / (b.0 - a.0);
    let n = a.1 + f * (b.1 - a.1);
    let k = (a.2.ln() + f * (b.2.ln() - a.2.ln())).exp();
    Ok(Complex::new(n, -k))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_nodes_and_interpolation() {
        let m = water_index(550.0).unwrap();
        assert_eq!(m.re, 1.333);
        assert!((m.im + 1.96e-9).abs() < 1e-20);
        let m = water_index(450.0).unwrap();
        assert!(m.re < 1.337 && m.re > 1.336 && m.im < 0.0);
        let m = water_index(700.0).unwrap();
        assert!((m.im + 3.35e-8).abs() < 1e-20);
        assert!(water_index(400.0).is_err());
        assert!(water_index(f64::NAN).is_err());
    }
}
