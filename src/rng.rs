//! Deterministic, per-item seeded random numbers.
//!
//! Every Monte-Carlo consumer (slab simulator, reference path tracer,
//! procedural generators) derives one independent generator per work item
//! (a path, a pixel sample, a table configuration) from a user seed and the
//! item's indices: `Rng::for_item(seed, &[config, path])`. The numbers an item
//! sees therefore depend only on (seed, indices), never on which thread ran it
//! or in what order, so results are bit-identical for any thread count.
//!
//! The generator is xoshiro256++ (Blackman & Vigna 2018; period 2^256 − 1),
//! whose 256-bit state is filled by SplitMix64 from a hash of the seed and the
//! indices. With 2^256 states, streams of different items do not overlap in
//! practice (unlike 64-bit-state generators seeded per item).

/// SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective 64-bit mixer.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;

/// xoshiro256++ generator, seeded per work item.
#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
}

impl Rng {
    /// A generator for the item identified by `indices` under `seed`.
    /// Different index lists (including different lengths) give unrelated streams.
    pub fn for_item(seed: u64, indices: &[u64]) -> Self {
        let mut h = mix64(seed ^ 0x636c_6f75_6472_6566); // "cloudref"
        for (k, &i) in indices.iter().enumerate() {
            h = mix64(h ^ mix64(i.wrapping_add((k as u64 + 1).wrapping_mul(GOLDEN))));
        }
        h = mix64(h ^ indices.len() as u64);
        let mut sm = h;
        let mut s = [0u64; 4];
        for x in &mut s {
            sm = sm.wrapping_add(GOLDEN);
            *x = mix64(sm);
        }
        if s == [0; 4] {
            s[0] = 1; // the all-zero state is the one fixed point of xoshiro
        }
        Rng { s }
    }

    /// A generator from a single seed.
    pub fn new(seed: u64) -> Self {
        Self::for_item(seed, &[])
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform f64 in [0, 1) with 53 random bits.
    #[inline]
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform f64 in (0, 1]: safe as the argument of `ln` (never 0).
    #[inline]
    pub fn f64_open0(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform f32 in [0, 1) with 24 random bits.
    #[inline]
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// Uniform integer in [0, n) (n > 0), by Lemire's multiply-shift (bias < 2^-32 for n < 2^32).
    #[inline]
    pub fn below(&mut self, n: u64) -> u64 {
        ((self.next_u64() as u128 * n as u128) >> 64) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_item_same_stream_different_items_differ() {
        let a: Vec<u64> = (0..8)
            .map({
                let mut r = Rng::for_item(7, &[1, 2]);
                move |_| r.next_u64()
            })
            .collect();
        let b: Vec<u64> = (0..8)
            .map({
                let mut r = Rng::for_item(7, &[1, 2]);
                move |_| r.next_u64()
            })
            .collect();
        let c: Vec<u64> = (0..8)
            .map({
                let mut r = Rng::for_item(7, &[2, 1]);
                move |_| r.next_u64()
            })
            .collect();
        let d: Vec<u64> = (0..8)
            .map({
                let mut r = Rng::for_item(7, &[1, 2, 0]);
                move |_| r.next_u64()
            })
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
    }

    #[test]
    fn uniform_moments_and_bounds() {
        let mut r = Rng::new(42);
        let n = 200_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let u = r.f64();
            assert!((0.0..1.0).contains(&u));
            let v = r.f64_open0();
            assert!(v > 0.0 && v <= 1.0);
            s1 += u;
            s2 += u * u;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // mean 1/2 (sd 0.29/sqrt(n) = 6.5e-4), variance 1/12
        assert!((mean - 0.5).abs() < 4e-3, "{mean}");
        assert!((var - 1.0 / 12.0).abs() < 2e-3, "{var}");
    }

    #[test]
    fn below_is_uniform_chi2() {
        let mut r = Rng::new(3);
        let k = 10u64;
        let n = 100_000;
        let mut counts = vec![0u64; k as usize];
        for _ in 0..n {
            counts[r.below(k) as usize] += 1;
        }
        let e = n as f64 / k as f64;
        let chi2: f64 = counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum();
        // 9 degrees of freedom: P(chi2 > 27.9) = 0.001
        assert!(chi2 < 27.9, "chi2 = {chi2}");
    }
}
