//! The f32 RGB phase-function lookup of the renderer's single scattering —
//! the exact rule a GPU shader implements with a 1D texture.
//!
//! Texture: `N` texels (default [`LUT_SIZE`] = 2048) of RGB f32, texel `i`
//! holding p(θ_i) (sr⁻¹) for the three wavelengths at its centre
//!
//! θ_i = π · ((i + 0.5)/N)²,
//!
//! i.e. the texture coordinate is **u = sqrt(θ/π)**. The square-root map puts
//! texels densely near the forward peak (spacing ≈ 0.013° at θ = 1°) and keeps
//! 0.18° spacing at the glory (θ = 180°), in 24 KiB.
//!
//! Lookup (GPU rules: texel centres at (i + 0.5)/N, linear filtering,
//! clamp-to-edge), all in f32, in this order:
//!
//! ```text
//! u  = sqrt(theta / PI)            // theta in radians, [0, π]
//! s  = u * N - 0.5
//! i0 = floor(s);  f = s - i0
//! a  = T[clamp(i0, 0, N-1)];  b = T[clamp(i0 + 1, 0, N-1)]
//! p  = a + f * (b - a)
//! ```
//!
//! A shader port should filter in the shader (as above) rather than rely on
//! the hardware linear filter, whose weights have only 8 fractional bits on
//! most GPUs. From cos θ (as the renderer has it), θ = acos_f32(clamp(c, −1, 1))
//! (the kernel's arc cosine, `crate::shader::math::acos_f32`): f32 cannot represent cos θ closer to 1 than 6·10⁻⁸, so angles below
//! ~0.02° all read texel 0 — the same on CPU and GPU.

use super::phase_fn::PhaseFunction;
use super::poly::PolyOptics;
use super::tabulated::TabulatedPhase;
use crate::{Error, Result};

/// Default number of texels.
pub const LUT_SIZE: usize = 2048;

/// RGB phase-function texture in f32 (see the module docs for the lookup rule).
#[derive(Clone, Debug, PartialEq)]
pub struct RgbPhaseLut {
    /// Texels, RGB, sr⁻¹.
    pub texels: Vec<[f32; 3]>,
    /// Wavelengths of the three channels in nm (R, G, B order as given).
    pub wavelengths_nm: [f64; 3],
}

impl RgbPhaseLut {
    /// Samples three phase functions (R, G, B) at the texel centres.
    pub fn new(phases: [&TabulatedPhase; 3], wavelengths_nm: [f64; 3], n: usize) -> Result<Self> {
        if !(2..=1 << 20).contains(&n) {
            return Err(Error::arg(
                "phase LUT size",
                format!("must be in 2..=1048576, got {n}"),
                "use 2048",
            ));
        }
        let texels = (0..n)
            .map(|i| {
                let th = texel_theta(i, n);
                let mut t = [0f32; 3];
                for (c, p) in t.iter_mut().zip(phases) {
                    *c = p.eval(th.cos()) as f32;
                }
                t
            })
            .collect();
        Ok(RgbPhaseLut {
            texels,
            wavelengths_nm,
        })
    }

    /// The texture of three [`PolyOptics`] (R, G, B order): their full Mie
    /// phase functions when `full` (single scattering, as in the paper), else
    /// their `phase` (truncated when they were computed with a cone).
    pub fn from_optics(optics: &[PolyOptics], full: bool, n: usize) -> Result<Self> {
        if optics.len() != 3 {
            return Err(Error::arg(
                "phase LUT",
                format!(
                    "needs exactly 3 wavelengths (R, G, B), got {}",
                    optics.len()
                ),
                "compute optics at e.g. 650, 550, 450 nm",
            ));
        }
        fn pick(o: &PolyOptics, full: bool) -> &TabulatedPhase {
            if full {
                &o.phase_full
            } else {
                &o.phase
            }
        }
        let p = [
            pick(&optics[0], full),
            pick(&optics[1], full),
            pick(&optics[2], full),
        ];
        let w = [
            optics[0].wavelength_nm,
            optics[1].wavelength_nm,
            optics[2].wavelength_nm,
        ];
        Self::new(p, w, n)
    }

    /// Number of texels N.
    pub fn len(&self) -> usize {
        self.texels.len()
    }

    /// Always false: a LUT has at least 2 texels.
    pub fn is_empty(&self) -> bool {
        self.texels.is_empty()
    }

    /// p(θ) for θ in radians, RGB, sr⁻¹ — the f32 lookup of the module docs.
    pub fn eval_theta(&self, theta: f32) -> [f32; 3] {
        let n = self.texels.len();
        // NaN (e.g. the angle between a zero vector and the sun) reads the
        // forward texel, as clamp-to-edge reads any out-of-range angle; it
        // must not poison the pixel.
        let theta = if theta.is_nan() { 0.0 } else { theta };
        let u = (theta.clamp(0.0, std::f32::consts::PI) / std::f32::consts::PI).sqrt();
        let s = u * n as f32 - 0.5;
        let i0f = s.floor();
        let f = s - i0f;
        let i0 = i0f as i64;
        let last = n as i64 - 1;
        let a = self.texels[i0.clamp(0, last) as usize];
        let b = self.texels[(i0 + 1).clamp(0, last) as usize];
        [
            a[0] + f * (b[0] - a[0]),
            a[1] + f * (b[1] - a[1]),
            a[2] + f * (b[2] - a[2]),
        ]
    }

    /// p from cos θ (cos θ = 1 forward): θ = `acos_f32(clamp(cos θ, −1, 1))`, then [`eval_theta`](Self::eval_theta).
    pub fn eval_cos(&self, cos_theta: f32) -> [f32; 3] {
        self.eval_theta(crate::shader::math::acos_f32(cos_theta.clamp(-1.0, 1.0)))
    }

    /// The texture's interpolant in f64 at u = √(θ/π) (the rule of
    /// [`RgbPhaseLut::eval_theta`]: linear between texel centres in u,
    /// clamped to the end texels).
    fn interp_u(&self, u: f64, c: usize) -> f64 {
        let n = self.texels.len();
        let s = u * n as f64 - 0.5;
        let i0 = s.floor();
        let f = s - i0;
        let last = n as i64 - 1;
        let a = self.texels[(i0 as i64).clamp(0, last) as usize][c] as f64;
        let b = self.texels[(i0 as i64 + 1).clamp(0, last) as usize][c] as f64;
        a + f * (b - a)
    }

    /// Lenoble's truncation of this texture's phase functions at the cone
    /// half-angle θ_c (`TabulatedPhase::truncate`'s rule on the texture's own
    /// interpolant): per channel the scattered fraction moved out,
    /// f = 2π ∫₀^θc (p(θ) − p(θ_c)) sin θ dθ, in f64 by composite Simpson
    /// over u = √(θ/π) with 64 intervals per texel spacing. Deterministic
    /// (a fixed sum); the render's order 1 uses it (`render.order1`).
    pub fn cone_truncation(&self, theta_c_rad: f64) -> [f64; 3] {
        let pi = std::f64::consts::PI;
        let u_c = (theta_c_rad.clamp(0.0, pi) / pi).sqrt();
        let n = self.texels.len();
        let m = (((u_c * n as f64).ceil() as usize).max(1) * 64).next_multiple_of(2);
        let h = u_c / m as f64;
        let mut out = [0.0f64; 3];
        for (c, o) in out.iter_mut().enumerate() {
            let pc = self.interp_u(u_c, c);
            let g = |u: f64| (self.interp_u(u, c) - pc) * (pi * u * u).sin() * 2.0 * pi * u;
            let mut acc = g(0.0) + g(u_c);
            for k in 1..m {
                acc += g(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
            }
            *o = 2.0 * pi * acc * h / 3.0;
        }
        out
    }
}

/// Centre angle θ_i = π((i + 0.5)/N)² of texel `i` of `n`, radians.
pub fn texel_theta(i: usize, n: usize) -> f64 {
    let u = (i as f64 + 0.5) / n as f64;
    std::f64::consts::PI * u * u
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::HenyeyGreenstein;

    #[test]
    fn lookup_reproduces_texels_and_interpolates() {
        let hg = HenyeyGreenstein::new(0.9).unwrap();
        let th: Vec<f64> = (0..=4000)
            .map(|i| std::f64::consts::PI * (i as f64 / 4000.0).powi(2))
            .collect();
        let p: Vec<f64> = th.iter().map(|&t| hg.eval(t.cos())).collect();
        let t = TabulatedPhase::from_theta(&th, &p).unwrap();
        let lut = RgbPhaseLut::new([&t, &t, &t], [650.0, 550.0, 450.0], 256).unwrap();
        // at a texel centre the lookup returns that texel exactly
        for i in [0usize, 1, 100, 255] {
            let v = lut.eval_theta(texel_theta(i, 256) as f32);
            assert!((v[1] - lut.texels[i][1]).abs() <= 1e-5 * lut.texels[i][1]);
        }
        // clamp to edge below the first centre and above the last
        assert_eq!(lut.eval_theta(0.0), lut.texels[0]);
        assert_eq!(lut.eval_theta(std::f32::consts::PI), lut.texels[255]);
        // between centres: close to the f64 function (smooth HG)
        for deg in [3.0f64, 20.0, 90.0, 170.0] {
            let v = lut.eval_theta(deg.to_radians() as f32)[0] as f64;
            let w = hg.eval(deg.to_radians().cos());
            assert!((v - w).abs() < 2e-3 * w, "{deg}: {v} vs {w}");
        }
        assert!(RgbPhaseLut::new([&t, &t, &t], [0.0; 3], 1).is_err());
    }
}
