//! The shader math: every f32 function the per-pixel kernel evaluates,
//! written **once**, generic over a lane type ([`Lane`]): `f32` is the
//! 1-lane instance (the scalar kernel, which is the specification in
//! `docs/algorithm.md`), [`Lanes<8>`] the 8-lane instance (the 8 order
//! groups of one pixel in lockstep) and [`Lanes<4>`] the table lookup's
//! slots. Scalar and lanes perform the same IEEE-754 binary32 operations in
//! the same order per lane, so they are bit-identical by construction
//! (`tests/render_lanes.rs`, `tests/table_lanes.rs` check it).
//!
//! One file per concern, each a shader source of the same name in a GPU
//! port (same function names, same order of operations):
//!
//! | file | contents |
//! |---|---|
//! | [`lane`] | the lane type: `f32`, `Lanes<N>` |
//! | [`math`] | `floor_small`, `clamp`, `acos_f32`, `atan2_f32`, `ln_f32`, `log2_ge1`; the transcendentals `exp_f32`, `exp_m1_f32`, `log_f32`, `ln_1p_f32`, `sin_cos_f32` |
//! | [`vec3`] | `dot`, `cross`, `length`, `normalize`, `orthonormal_basis` (glam's order) |
//! | [`texture`] | texel taps, clamp-to-edge, bilinear, `lod`, trilinear |
//! | [`lightmap`] | light-view transform, texel layout, `resolve`, `tangent_slab` |
//! | [`slab`] | `slab_frame`, `view_angles`, `slab_inputs` (μ_V, ψ_V, d, t) |
//! | [`lookup`] | table coordinates, `locate`, corner weights, `blend` |
//! | [`collector`] | `advance`: the collector search's step |
//!
//! The module depends on nothing else in the crate (glam's `Vec3` is the
//! 1-lane `V3` at the interfaces).

pub mod collector;
pub mod lane;
pub mod lightmap;
pub mod lookup;
pub mod math;
pub mod slab;
pub mod texture;
pub mod vec3;

pub use lane::{Lane, Lanes, Mask, MaskN};
pub use math::{
    acos_f32, atan2_f32, clamp, exp_f32, exp_m1_f32, floor_small, ln_1p_f32, ln_f32, log2_ge1,
    log_f32, sin_cos_f32,
};
pub use vec3::V3;

#[cfg(test)]
mod tests {
    use super::*;

    /// Every 389th f32 bit pattern (both signs) within [lo, hi], plus the
    /// specials, padded to a multiple of 8.
    fn sweep(lo: f32, hi: f32) -> Vec<f32> {
        let mut v: Vec<f32> = (0..u32::MAX / 389)
            .map(|i| f32::from_bits(i * 389))
            .flat_map(|x| [x, -x])
            .filter(|x| (lo..=hi).contains(x))
            .collect();
        v.extend([0.0, -0.0, 1.0, -1.0, lo, hi, f32::NAN, f32::INFINITY]);
        v.extend([f32::NEG_INFINITY, f32::MIN_POSITIVE, 1e-30, 0.5]);
        while !v.len().is_multiple_of(8) {
            v.push(0.25);
        }
        v
    }

    /// The 8-lane instance of `f` against its 1-lane instance, lane by lane.
    fn same(
        xs: &[f32],
        lanes: impl Fn(Lanes<8>) -> Lanes<8>,
        one: impl Fn(f32) -> f32,
        what: &str,
    ) {
        for c in xs.chunks_exact(8) {
            let x: [f32; 8] = c.try_into().unwrap();
            let got = lanes(Lanes(x)).0;
            for l in 0..8 {
                let want = one(x[l]);
                assert!(
                    got[l].to_bits() == want.to_bits() || (got[l].is_nan() && want.is_nan()),
                    "{what}({:e}): {} vs {want}",
                    x[l],
                    got[l]
                );
            }
        }
    }

    #[test]
    fn lane_instances_equal_the_scalar_instances() {
        same(&sweep(-1.5, 1.5), acos_f32, acos_f32, "acos_f32");
        let pos: Vec<f32> = sweep(1e-30, 1e30)
            .iter()
            .map(|x| x.abs().max(1e-30))
            .collect();
        same(&pos, ln_f32, ln_f32, "ln_f32");
        let ge1: Vec<f32> = sweep(1.0, 3e38).iter().map(|x| x.abs().max(1.0)).collect();
        same(&ge1, log2_ge1, log2_ge1, "log2_ge1");
        // floor_small's domain, |x| < 2³¹, with the integers and their neighbours.
        let mut fl = sweep(-2.0e9, 2.0e9);
        fl.extend((-20..20).flat_map(|k| {
            let k = k as f32;
            [k, k + 1e-6, k - 1e-6, k + 0.5]
        }));
        fl.retain(|x| x.abs() < 2.0e9);
        while !fl.len().is_multiple_of(8) {
            fl.push(0.0);
        }
        same(&fl, floor_small, floor_small, "floor_small");
        // atan2 on a grid: every 61st x of the sweep, against every 100003rd y
        // of it and the specials.
        let all = sweep(-4.0, 4.0);
        let mut xs: Vec<f32> = all.iter().copied().step_by(61).collect();
        xs.extend([0.0, -0.0, f32::NAN]);
        while !xs.len().is_multiple_of(8) {
            xs.push(1.0);
        }
        let ys = all.iter().copied().step_by(100_003);
        for y in ys.chain([0.0, -0.0, 1.0, -1.0, f32::NAN]) {
            let yl = Lanes([y; 8]);
            same(&xs, |x| atan2_f32(yl, x), |x| atan2_f32(y, x), "atan2_f32");
        }
    }

    #[test]
    fn floor_small_is_the_floor_on_its_domain() {
        for x in [
            -1.0f32,
            -0.5,
            -1e-30,
            0.0,
            0.3,
            1.0,
            2.999_999_8,
            1.6e7,
            -3.5,
            2.0e9,
        ] {
            assert_eq!(floor_small(x), x.floor(), "{x}");
            assert_eq!(floor_small(Lanes([x; 8])).0[3], x.floor(), "{x}");
        }
    }
}
