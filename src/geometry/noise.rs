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

use glam::{Mat4, Vec3, Vec4};

use crate::rng::Rng;

/// The improved noise's output scale, 2/√3 in f32, applied before the
/// clamp to [−1, 1].
pub const NOISE_SCALE: f32 = 1.154_700_5;

/// Octave gain (amplitude ratio between successive octaves).
pub const FBM_GAIN: f32 = 0.5;
/// Octave lacunarity (frequency ratio between successive octaves).
pub const FBM_LACUNARITY: f32 = 2.0;
/// Offset added to the position of octave k (times k), lattice units.
pub const FBM_OCTAVE_OFFSET: Vec3 = Vec3::new(19.19, 33.07, 47.13);

/// The 12 cube-edge gradients by component, indexed by `hash & 15` (12..15
/// repeat four of them): the noise crate's `perlin_3d` table
/// `[1,1,0], [−1,1,0], [1,−1,0], [−1,−1,0], [1,0,1], [−1,0,1], [1,0,−1],
/// [−1,0,−1], [0,1,1], [0,−1,1], [0,1,−1], [0,−1,−1], [1,1,0], [−1,1,0],
/// [0,−1,1], [0,−1,−1]`.
const GRAD_X: [f32; 16] = [
    1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0,
];
const GRAD_Y: [f32; 16] = [
    1.0, 1.0, -1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -1.0, 1.0, -1.0, 1.0, 1.0, -1.0, -1.0,
];
const GRAD_Z: [f32; 16] = [
    0.0, 0.0, 0.0, 0.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 0.0, 0.0, 1.0, -1.0,
];

/// The gradients as rows `(GRAD_X[h], GRAD_Y[h], GRAD_Z[h], 0)`.
const GRAD4: [Vec4; 16] = {
    let mut t = [Vec4::ZERO; 16];
    let mut h = 0;
    while h < 16 {
        t[h] = Vec4::new(GRAD_X[h], GRAD_Y[h], GRAD_Z[h], 0.0);
        h += 1;
    }
    t
};

/// floor without a libm call (the x86-64 baseline has no SSE4.1 round):
/// truncate, then step down for negative non-integers. Returns the integer
/// and the fraction `x − floor(x)`.
#[inline(always)]
fn floor_i(x: f32) -> (i32, f32) {
    let t = x as i32;
    let i = t - ((t as f32) > x) as i32;
    (i, x - i as f32)
}

/// [`floor_i`] of the three components at once: the integer parts and the
/// fractions `(x − floor x, y − floor y, z − floor z, 0)`.
///
/// On x86-64 (without the `portable` feature) it runs on SSE2 lanes: `cvttps2dq` truncates like `x as i32`
/// wherever that is in range, `cvtdq2ps` converts back like `t as f32`
/// (round to nearest), the compare and the add step negative non-integers
/// down, the subtract forms the fraction — each lane the scalar
/// operations of [`floor_i`], so the same bits. Where a lane is NaN or
/// `|x| ≥ 2³¹` (`cvttps2dq` gives `i32::MIN` there, while `as` saturates)
/// the scalar code runs instead, so every input gives `floor_i`'s result
/// (tested, edge values included).
#[inline(always)]
pub(crate) fn floor3(p: Vec3) -> ([i32; 3], Vec4) {
    #[cfg(all(target_arch = "x86_64", not(feature = "portable")))]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of the x86-64 baseline (every x86-64 CPU has
        // it, and the target enables it), and these intrinsics only read and
        // write registers (no memory access).
        unsafe {
            let v = _mm_set_ps(0.0, p.z, p.y, p.x);
            let t = _mm_cvttps_epi32(v);
            let bad = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(
                t,
                _mm_set1_epi32(i32::MIN),
            )));
            if bad == 0 {
                // −1 (all bits) where t as f32 > x: i = t − 1 there.
                let down = _mm_castps_si128(_mm_cmpgt_ps(_mm_cvtepi32_ps(t), v));
                let i = _mm_add_epi32(t, down);
                let f = _mm_sub_ps(v, _mm_cvtepi32_ps(i));
                let ix = _mm_cvtsi128_si32(i);
                let iy = _mm_cvtsi128_si32(_mm_shuffle_epi32::<0x55>(i));
                let iz = _mm_cvtsi128_si32(_mm_shuffle_epi32::<0xAA>(i));
                return ([ix, iy, iz], Vec4::from(f));
            }
        }
    }
    let (ix, dx) = floor_i(p.x);
    let (iy, dy) = floor_i(p.y);
    let (iz, dz) = floor_i(p.z);
    ([ix, iy, iz], Vec4::new(dx, dy, dz, 0.0))
}

/// The quintic fade `6t⁵ − 15t⁴ + 10t³` in Horner form (the scalar
/// reference of [`fade4`]).
#[cfg(test)]
#[inline(always)]
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// [`fade`] on four lanes at once: each lane does the scalar expression's
/// operations in the same order (IEEE single mul/sub/add per lane), so
/// every lane is `fade` of it bit for bit.
#[inline(always)]
fn fade4(t: Vec4) -> Vec4 {
    t * t * t * (t * (t * Vec4::splat(6.0) - Vec4::splat(15.0)) + Vec4::splat(10.0))
}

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
    ///
    /// The eight corner gradients are evaluated four at a time: the lanes of
    /// a `Vec4` are the (x, y) corners 00, 01, 10, 11, one vector for the
    /// z0 face and one for z1. Every lane does the scalar operations of the
    /// reference formula in the same order (`(gx·x + gy·y) + gz·z`, then
    /// `lerp(a, b, t) = b·t + a·(1 − t)` along z, y, x), so the result is the
    /// same bits as the one-corner-at-a-time code (tested).
    #[inline]
    pub fn eval(&self, p: Vec3) -> f32 {
        let ([ix, iy, iz], d) = floor3(p);
        self.blend(&self.cell_gradients(ix, iy, iz), d)
    }

    /// [`Perlin::eval`] with the lattice cell's gradients remembered in
    /// `cache`: consecutive points in the same cell (a march whose step is
    /// shorter than the lattice spacing) skip the 22 table lookups of the
    /// hash chain. Same bits as `eval(p)`: the gradients are a function of
    /// the cell alone.
    #[inline]
    pub fn eval_cached(&self, p: Vec3, cache: &mut CellCache) -> f32 {
        let ([ix, iy, iz], d) = floor3(p);
        if cache.cell != Some([ix, iy, iz]) {
            cache.grads = self.cell_gradients(ix, iy, iz);
            cache.cell = Some([ix, iy, iz]);
        }
        self.blend(&cache.grads, d)
    }

    /// The corner gradients of lattice cell `(ix, iy, iz)`.
    #[inline(always)]
    fn cell_gradients(&self, ix: i32, iy: i32, iz: i32) -> CellGradients {
        let perm = &self.perm;
        let (x0, x1) = ((ix & 255) as usize, (ix.wrapping_add(1) & 255) as usize);
        let (y0, y1) = ((iy & 255) as u8, (iy.wrapping_add(1) & 255) as u8);
        let (z0, z1) = ((iz & 255) as u8, (iz.wrapping_add(1) & 255) as u8);
        // hash(x, y, z) = P[P[P[x] ^ y] ^ z], shared between corners.
        let (hx0, hx1) = (perm[x0], perm[x1]);
        let hxy = [
            perm[(hx0 ^ y0) as usize],
            perm[(hx0 ^ y1) as usize],
            perm[(hx1 ^ y0) as usize],
            perm[(hx1 ^ y1) as usize],
        ];
        // The four corners' gradient rows (x, y, z, 0), transposed into the
        // x, y and z lanes (data movement only: the same values as
        // gathering GRAD_X/Y/Z lane by lane).
        let face = |z_hash: u8| -> [Vec4; 3] {
            let g = hxy.map(|h| (perm[(h ^ z_hash) as usize] & 15) as usize);
            let t = Mat4::from_cols(GRAD4[g[0]], GRAD4[g[1]], GRAD4[g[2]], GRAD4[g[3]]).transpose();
            [t.x_axis, t.y_axis, t.z_axis]
        };
        CellGradients {
            z0: face(z0),
            z1: face(z1),
        }
    }

    /// The noise inside a cell from its gradients and the fractional
    /// position `d = (dx, dy, dz, ·)` ∈ [0, 1)³.
    #[inline(always)]
    fn blend(&self, g: &CellGradients, d: Vec4) -> f32 {
        let e = d - Vec4::ONE;
        let (dx, dy, dz) = (d.x, d.y, d.z);
        let (ex, ey, ez) = (e.x, e.y, e.z);
        let x = Vec4::new(dx, dx, ex, ex);
        let y = Vec4::new(dy, ey, dy, ey);
        let dot = |f: &[Vec4; 3], z: f32| f[0] * x + f[1] * y + f[2] * Vec4::splat(z);
        let (a, b) = (dot(&g.z0, dz), dot(&g.z1, ez));
        let f = fade4(d);
        let (u, v, w) = (f.x, f.y, f.z);
        let lz = b * Vec4::splat(w) + a * Vec4::splat(1.0 - w);
        let lerp = |a: f32, b: f32, t: f32| b * t + a * (1.0 - t);
        let r = lerp(lerp(lz.x, lz.y, v), lerp(lz.z, lz.w, v), u) * NOISE_SCALE;
        r.clamp(-1.0, 1.0)
    }

    /// Normalised fBm at `p` (lattice units) with `octaves` octaves, in [−1, 1]
    /// (see the module docs for the formula). `octaves == 0` gives 0.
    #[inline]
    pub fn fbm(&self, p: Vec3, octaves: u32) -> f32 {
        // `stop` never fires: the full sum.
        self.fbm_until(p, octaves, |_, _| false).unwrap_or(0.0)
    }

    /// The fBm of [`Perlin::fbm`], evaluated octave by octave with an early
    /// exit: before each octave `k`, `stop(sum, rest)` sees the partial sum
    /// `sum = Σ_{j<k} gain^j · perlin_j` and the total weight of the octaves
    /// still to come, `rest = Σ_{j≥k} gain^j` (both un-normalised: divide by
    /// [`fbm_norm`] for fbm units). Each octave is in [−1, 1] (clamped), so
    /// the final un-normalised sum lies in `[sum − rest, sum + rest]`; a
    /// caller that can decide from that interval returns `true` and gets
    /// `None`. Otherwise the result is `Some(fbm(p, octaves))`, **bit for
    /// bit**: the same additions in the same order ([`Perlin::fbm`] is this
    /// function with a `stop` that never fires).
    #[inline(always)]
    pub fn fbm_until(
        &self,
        p: Vec3,
        octaves: u32,
        stop: impl FnMut(f32, f32) -> bool,
    ) -> Option<f32> {
        self.fbm_core(p, octaves, fbm_norm(octaves), stop, None)
    }

    /// [`Perlin::fbm_until`] with one [`CellCache`] per octave (octaves
    /// past [`FBM_CACHED_OCTAVES`] are evaluated uncached). Same bits.
    #[inline(always)]
    pub fn fbm_until_cached(
        &self,
        p: Vec3,
        octaves: u32,
        stop: impl FnMut(f32, f32) -> bool,
        cache: &mut FbmCache,
    ) -> Option<f32> {
        self.fbm_core(p, octaves, fbm_norm(octaves), stop, Some(cache))
    }

    /// The fBm loop; `total` must be [`fbm_norm`]`(octaves)` (a caller that
    /// evaluates many points with the same octaves computes it once).
    #[inline(always)]
    pub(crate) fn fbm_core(
        &self,
        p: Vec3,
        octaves: u32,
        total: f32,
        mut stop: impl FnMut(f32, f32) -> bool,
        mut cache: Option<&mut FbmCache>,
    ) -> Option<f32> {
        let mut sum = 0.0f32;
        let mut norm = 0.0f32;
        let mut amp = 1.0f32;
        let mut rest = total;
        let mut q = p;
        for k in 0..octaves {
            if stop(sum, rest) {
                return None;
            }
            let qk = q + FBM_OCTAVE_OFFSET * k as f32;
            let e = match cache
                .as_deref_mut()
                .and_then(|c| c.octaves.get_mut(k as usize))
            {
                Some(c) => self.eval_cached(qk, c),
                None => self.eval(qk),
            };
            sum += amp * e;
            norm += amp;
            rest -= amp;
            amp *= FBM_GAIN;
            q *= FBM_LACUNARITY;
        }
        Some(if norm > 0.0 { sum / norm } else { 0.0 })
    }
}

/// The eight corner gradients of one lattice cell, as the two z faces'
/// (x, y)-corner lanes 00, 01, 10, 11, components x, y, z.
#[derive(Clone, Copy, Debug, Default)]
struct CellGradients {
    z0: [Vec4; 3],
    z1: [Vec4; 3],
}

/// The last lattice cell [`Perlin::eval_cached`] visited and its gradients.
#[derive(Clone, Copy, Debug, Default)]
pub struct CellCache {
    cell: Option<[i32; 3]>,
    grads: CellGradients,
}

/// Octaves of an fBm that [`FbmCache`] remembers cells for.
pub const FBM_CACHED_OCTAVES: usize = 8;

/// One [`CellCache`] per fBm octave: reuse it along a march (one per ray or
/// per thread; any reuse gives the same bits, only speed changes).
#[derive(Clone, Debug, Default)]
pub struct FbmCache {
    octaves: [CellCache; FBM_CACHED_OCTAVES],
}

/// `Σ_{k<octaves} gain^k`, the fBm normalisation, accumulated in f32 as
/// [`Perlin::fbm`] does (powers of two: exact for up to 24 octaves).
#[inline]
pub fn fbm_norm(octaves: u32) -> f32 {
    let (mut norm, mut amp) = (0.0f32, 1.0f32);
    for _ in 0..octaves {
        norm += amp;
        amp *= FBM_GAIN;
    }
    norm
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

    /// The one-corner-at-a-time formula (the code before the 4-lane
    /// version), kept as the bit-exact reference.
    fn eval_reference(n: &Perlin, p: Vec3) -> f32 {
        let g3 = |h: usize| [GRAD_X[h], GRAD_Y[h], GRAD_Z[h]];
        let (ix, dx) = floor_i(p.x);
        let (iy, dy) = floor_i(p.y);
        let (iz, dz) = floor_i(p.z);
        let perm = n.permutation();
        let (x0, x1) = ((ix & 255) as usize, (ix.wrapping_add(1) & 255) as usize);
        let (y0, y1) = ((iy & 255) as u8, (iy.wrapping_add(1) & 255) as u8);
        let (z0, z1) = ((iz & 255) as u8, (iz.wrapping_add(1) & 255) as u8);
        let (hx0, hx1) = (perm[x0], perm[x1]);
        let h00 = perm[(hx0 ^ y0) as usize];
        let h01 = perm[(hx0 ^ y1) as usize];
        let h10 = perm[(hx1 ^ y0) as usize];
        let h11 = perm[(hx1 ^ y1) as usize];
        let g = |h: u8, x: f32, y: f32, z: f32| -> f32 {
            let v = g3((perm[h as usize] & 15) as usize);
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
        let (u, v, w) = (fade(dx), fade(dy), fade(dz));
        let lerp = |a: f32, b: f32, t: f32| b * t + a * (1.0 - t);
        let r = lerp(
            lerp(lerp(g000, g001, w), lerp(g010, g011, w), v),
            lerp(lerp(g100, g101, w), lerp(g110, g111, w), v),
            u,
        ) * NOISE_SCALE;
        r.clamp(-1.0, 1.0)
    }

    #[test]
    fn four_lane_eval_is_the_scalar_formula_bit_for_bit() {
        let n = Perlin::new(9);
        let mut rng = Rng::new(17);
        for k in 0..200_000 {
            let scale = [1.0, 40.0, 3000.0, 1e6][k % 4];
            let p = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5) * scale;
            assert_eq!(
                n.eval(p).to_bits(),
                eval_reference(&n, p).to_bits(),
                "at {p}"
            );
        }
        // The cached evaluation along a fine walk (hits) and random jumps (misses).
        let mut cache = CellCache::default();
        let mut p = Vec3::new(-3.3, 7.1, 0.2);
        for k in 0..20_000 {
            p += if k % 97 == 0 {
                Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5) * 50.0
            } else {
                Vec3::new(0.031, -0.017, 0.023)
            };
            assert_eq!(
                n.eval_cached(p, &mut cache).to_bits(),
                n.eval(p).to_bits(),
                "at {p}"
            );
        }
        let mut fc = FbmCache::default();
        for k in 0..5_000 {
            let q = Vec3::new(0.013, 0.007, -0.011) * k as f32;
            let a = n.fbm_until_cached(q, 4, |_, _| false, &mut fc).unwrap();
            assert_eq!(a.to_bits(), n.fbm(q, 4).to_bits());
        }
        // Lattice points, half-integers and negative zero.
        for p in [
            Vec3::ZERO,
            Vec3::splat(-0.0),
            Vec3::new(3.0, -2.0, 5.0),
            Vec3::splat(0.5),
            Vec3::splat(-7.5),
        ] {
            assert_eq!(
                n.eval(p).to_bits(),
                eval_reference(&n, p).to_bits(),
                "at {p}"
            );
        }
    }

    /// The SSE2 floor of three lanes against the scalar `floor_i`, bit for
    /// bit, at random magnitudes and at the edges: ±0, integers, halves,
    /// the smallest subnormal, ±2³¹ and its neighbours (where `cvttps2dq`
    /// and `as` part ways), ±∞ and NaN (the scalar fallback).
    #[test]
    fn floor3_is_floor_i_bit_for_bit() {
        let edges = [
            0.0f32,
            -0.0,
            1.0,
            -1.0,
            0.5,
            -0.5,
            f32::from_bits(1),
            -f32::from_bits(1),
            2147483648.0,
            -2147483648.0,
            2147483520.0,
            -2147483520.0,
            2147483904.0,
            -2147483904.0,
            16777217.0,
            -8388607.5,
            1e30,
            -1e30,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        let mut rng = Rng::new(29);
        let check = |p: Vec3| {
            let ([ix, iy, iz], f) = floor3(p);
            for (k, (i, fr)) in [(ix, f.x), (iy, f.y), (iz, f.z)].into_iter().enumerate() {
                let (ri, rf) = floor_i(p[k]);
                assert_eq!((i, fr.to_bits()), (ri, rf.to_bits()), "axis {k} of {p}");
            }
            assert_eq!(f.w.to_bits(), 0);
        };
        for &a in &edges {
            for &b in &edges {
                check(Vec3::new(a, b, 0.25));
                check(Vec3::new(-3.5, a, b));
            }
        }
        for k in 0..100_000 {
            let scale = [1.0, 300.0, 1e5, 3e9][k % 4];
            check(Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5) * scale);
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
