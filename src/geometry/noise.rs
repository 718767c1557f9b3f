//! 3D improved Perlin noise and its fBm sum, in f32 (the shader's noise).
//!
//! The paper evaluates `noise()` on the fly in the shader (§8), and §9 says it
//! is where most of the cumulus frame time goes, so this is a hand-written f32
//! implementation rather than the `noise` crate's f64 one. It reproduces the
//! `noise` crate's `perlin_3d` exactly in structure — same hash
//! `P[P[P[x] ^ y] ^ z]` on a 256-entry permutation, same 12-edge gradient set
//! selected by `hash & 15`, same quintic fade `6t⁵ − 15t⁴ + 10t³`, same
//! `2/√3` scale and clamp to [−1, 1] — and the tests check it against the
//! crate's `perlin_3d` run with the same permutation table (difference below
//! 1e-5, the f32 rounding).
//!
//! The permutation is a Fisher–Yates shuffle driven by
//! `cloudref::rng::Rng::for_item(seed, &[0x5045_524d])`, so a seed gives the
//! same noise on every machine and thread count.
//!
//! fBm (fractional Brownian motion), the hypertexture's and the stratocumulus
//! generator's noise:
//!
//! ```text
//! fbm(p) = Σ_{k=0}^{octaves−1} gain^k · perlin(p · lacunarity^k + o_k) / Σ_k gain^k
//! ```
//!
//! with `gain = 0.5`, `lacunarity = 2`, and fixed octave offsets `o_k = k · (19.19, 33.07, 47.13)`
//! that keep the lattices of different octaves from lining up at the origin.
//! The normalisation keeps fbm in [−1, 1]; its standard deviation for 4 octaves
//! is about 0.2 (measured in the tests).

use glam::Vec3;

use crate::rng::Rng;

/// Octave gain (amplitude ratio between successive octaves).
pub const FBM_GAIN: f32 = 0.5;
/// Octave lacunarity (frequency ratio between successive octaves).
pub const FBM_LACUNARITY: f32 = 2.0;
/// Offset added to the position of octave k (times k), lattice units.
pub const FBM_OCTAVE_OFFSET: Vec3 = Vec3::new(19.19, 33.07, 47.13);

/// Improved Perlin noise with a seeded permutation table.
#[derive(Clone, Debug)]
pub struct Perlin {
    perm: [u8; 256],
}

impl Perlin {
    /// The noise for `seed` (a Fisher–Yates shuffle of 0..=255 from cloudref's RNG).
    pub fn new(seed: u64) -> Self {
        let mut perm = [0u8; 256];
        for (i, p) in perm.iter_mut().enumerate() {
            *p = i as u8;
        }
        let mut rng = Rng::for_item(seed, &[0x5045_524d]);
        for i in (1..256usize).rev() {
            let j = rng.below(i as u64 + 1) as usize;
            perm.swap(i, j);
        }
        Perlin { perm }
    }

    /// The permutation table (for reference implementations and shader ports).
    pub fn permutation(&self) -> &[u8; 256] {
        &self.perm
    }

    /// Noise at `p` (lattice units), in [−1, 1]; 0 at every lattice point.
    #[inline]
    pub fn eval(&self, p: Vec3) -> f32 {
        /// The 12 cube-edge gradients, indexed by `hash & 15` (12..15 repeat four of them),
        /// the same table as the noise crate's `perlin_3d`.
        const GRAD: [[f32; 3]; 16] = [
            [1.0, 1.0, 0.0],
            [-1.0, 1.0, 0.0],
            [1.0, -1.0, 0.0],
            [-1.0, -1.0, 0.0],
            [1.0, 0.0, 1.0],
            [-1.0, 0.0, 1.0],
            [1.0, 0.0, -1.0],
            [-1.0, 0.0, -1.0],
            [0.0, 1.0, 1.0],
            [0.0, -1.0, 1.0],
            [0.0, 1.0, -1.0],
            [0.0, -1.0, -1.0],
            [1.0, 1.0, 0.0],
            [-1.0, 1.0, 0.0],
            [0.0, -1.0, 1.0],
            [0.0, -1.0, -1.0],
        ];
        // floor without a libm call (x86-64 baseline has no SSE4.1 round):
        // truncate, then step down for negative non-integers.
        #[inline(always)]
        fn floor_i(x: f32) -> (i32, f32) {
            let t = x as i32;
            let i = t - ((t as f32) > x) as i32;
            (i, x - i as f32)
        }
        let (ix, dx) = floor_i(p.x);
        let (iy, dy) = floor_i(p.y);
        let (iz, dz) = floor_i(p.z);
        let perm = &self.perm;
        let (x0, x1) = ((ix & 255) as usize, (ix.wrapping_add(1) & 255) as usize);
        let (y0, y1) = ((iy & 255) as u8, (iy.wrapping_add(1) & 255) as u8);
        let (z0, z1) = ((iz & 255) as u8, (iz.wrapping_add(1) & 255) as u8);
        // hash(x, y, z) = P[P[P[x] ^ y] ^ z], shared between corners.
        let (hx0, hx1) = (perm[x0], perm[x1]);
        let h00 = perm[(hx0 ^ y0) as usize];
        let h01 = perm[(hx0 ^ y1) as usize];
        let h10 = perm[(hx1 ^ y0) as usize];
        let h11 = perm[(hx1 ^ y1) as usize];
        let g = |h: u8, x: f32, y: f32, z: f32| -> f32 {
            let v = &GRAD[(perm[h as usize] & 15) as usize];
            v[0] * x + v[1] * y + v[2] * z
        };
        let (ex, ey, ez) = (dx - 1.0, dy - 1.0, dz - 1.0);
        let g000 = g(h00 ^ z0, dx, dy, dz);
        let g001 = g(h00 ^ z1, dx, dy, ez);
        let g010 = g(h01 ^ z0, dx, ey, dz);
        let g011 = g(h01 ^ z1, dx, ey, ez);
        let g100 = g(h10 ^ z0, ex, dy, dz);
        let g101 = g(h10 ^ z1, ex, dy, ez);
        let g110 = g(h11 ^ z0, ex, ey, dz);
        let g111 = g(h11 ^ z1, ex, ey, ez);
        let fade = |t: f32| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
        let (u, v, w) = (fade(dx), fade(dy), fade(dz));
        let lerp = |a: f32, b: f32, t: f32| b * t + a * (1.0 - t);
        let r = lerp(
            lerp(lerp(g000, g001, w), lerp(g010, g011, w), v),
            lerp(lerp(g100, g101, w), lerp(g110, g111, w), v),
            u,
        ) * 1.154_700_5;
        r.clamp(-1.0, 1.0)
    }

    /// Normalised fBm at `p` (lattice units) with `octaves` octaves, in [−1, 1]
    /// (see the module docs for the formula). `octaves == 0` gives 0.
    #[inline]
    pub fn fbm(&self, p: Vec3, octaves: u32) -> f32 {
        let mut sum = 0.0f32;
        let mut norm = 0.0f32;
        let mut amp = 1.0f32;
        let mut q = p;
        for k in 0..octaves {
            sum += amp * self.eval(q + FBM_OCTAVE_OFFSET * k as f32);
            norm += amp;
            amp *= FBM_GAIN;
            q *= FBM_LACUNARITY;
        }
        if norm > 0.0 {
            sum / norm
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use noise::permutationtable::NoiseHasher;

    /// The noise crate's hasher over our permutation table, so its f64
    /// `perlin_3d` is an independent reference for our f32 code.
    struct Table([u8; 256]);
    impl NoiseHasher for Table {
        fn hash(&self, to_hash: &[isize]) -> usize {
            let index = to_hash
                .iter()
                .map(|&a| (a & 0xff) as usize)
                .reduce(|a, b| self.0[a] as usize ^ b)
                .unwrap();
            self.0[index] as usize
        }
    }

    #[test]
    fn matches_noise_crate_perlin_3d() {
        let n = Perlin::new(7);
        let t = Table(*n.permutation());
        let mut rng = Rng::new(3);
        let mut max_err = 0.0f64;
        for _ in 0..20_000 {
            let p = Vec3::new(
                (rng.f32() - 0.5) * 600.0,
                (rng.f32() - 0.5) * 600.0,
                (rng.f32() - 0.5) * 600.0,
            );
            let r = noise::core::perlin::perlin_3d(
                noise::Vector3::new(p.x as f64, p.y as f64, p.z as f64),
                &t,
            );
            max_err = max_err.max((n.eval(p) as f64 - r).abs());
        }
        assert!(max_err < 2e-5, "max |f32 − crate| = {max_err}");
    }

    #[test]
    fn permutation_is_a_permutation_and_seeded() {
        let a = Perlin::new(1);
        let mut seen = [false; 256];
        for &v in a.permutation() {
            seen[v as usize] = true;
        }
        assert!(seen.iter().all(|&s| s));
        assert_ne!(a.permutation(), Perlin::new(2).permutation());
        assert_eq!(a.permutation(), Perlin::new(1).permutation());
    }

    #[test]
    fn fbm_range_and_statistics() {
        let n = Perlin::new(11);
        let mut rng = Rng::new(5);
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        let m = 20_000;
        for _ in 0..m {
            let p = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 100.0;
            let v = n.fbm(p, 4) as f64;
            assert!((-1.0..=1.0).contains(&v));
            s += v;
            s2 += v * v;
        }
        let mean = s / m as f64;
        let sd = (s2 / m as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!(sd > 0.1 && sd < 0.35, "sd {sd}");
        // Zero at lattice points for one octave, and continuous.
        assert_eq!(n.eval(Vec3::new(3.0, -2.0, 5.0)), 0.0);
        let p = Vec3::new(1.3, 2.7, -0.4);
        let d = (n.fbm(p, 4) - n.fbm(p + Vec3::splat(1e-4), 4)).abs();
        assert!(d < 1e-2);
        assert_eq!(n.fbm(p, 0), 0.0);
    }
}
