//! Eight light-map queries at once, struct-of-arrays: the tangent-slab query
//! of the renderer's lockstep collector search ([`LightMaps::tangent_slab`]
//! for 8 collectors), written as straight-line loops over `[f32; 8]` lanes so
//! that LLVM compiles them to packed SSE2 instructions on the baseline
//! x86-64 target.
//!
//! **Bit-identical to the scalar query, lane by lane.** Every lane performs
//! exactly the f32 operations of [`LightMaps::tangent_slab`] in the same
//! order (the scalar sampler and resolve are the specification:
//! `docs/lightmaps.md`); branches become selects that compute both sides and
//! keep the scalar one. Only the order *between* lanes changes, which cannot
//! change a bit. The texel gathers stay scalar (one lane at a time, the
//! 8-channel blends as two 4-wide lerps exactly as [`super::sampler::bilinear`]).
//! `tests/render_lanes.rs` checks every output field bit for bit against the
//! scalar query, including uncovered texels, clamped texture coordinates and
//! the LOD at 0 and at the top level.
//!
//! Lanes whose bit is clear in `active` are not fetched (their coverage reads
//! 0, so they come back uncovered); all their arithmetic stays finite or
//! harmlessly NaN and is discarded.

// Lane loops index several `[f32; 8]` arrays in step (`for l in 0..8`): the
// form LLVM vectorises, and the clearest one here.
#![allow(clippy::needless_range_loop)]

use super::frame::LightFrame;
use super::maps::{channel, LightMaps, MIN_COVERAGE};
use super::pyramid::Level;

/// Number of lanes (the renderer's 8 order groups).
pub const LANES: usize = 8;

/// One f32 per lane.
pub type Lanes = [f32; LANES];

/// A 3-vector per lane, struct of arrays: `[x, y, z]`, each `[f32; 8]`.
pub type Vec3Lanes = [Lanes; 3];

/// [`super::TangentSlab`] for 8 lanes (the fields the collector search
/// reads; the filtered sample itself is not kept).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TangentSlabLanes {
    /// c′ per lane (world).
    pub point: Vec3Lanes,
    /// Unit outward normal of the lit face per lane.
    pub normal: Vec3Lanes,
    /// `μ_L = N·to_sun` clamped to `[0, 1]`.
    pub mu_l: Lanes,
    /// `t_N = (Zmax − Zmin)·μ_L`.
    pub thickness: Lanes,
    /// Bit `l` set when lane `l` was active and its sample covered (the
    /// scalar query's `Some`); the other lanes' fields are meaningless.
    pub covered: u32,
}

/// `floor(x)` as an integer for `x ∈ [−1, 2²⁴]` (never NaN): the value of
/// [`super::sampler::floor_to_int`], with a plain (non-saturating) truncation that
/// LLVM vectorises (`cvttps2dq`). For such `x` the saturating `as i32` of
/// the scalar function never saturates, so both truncations give the same
/// integer, and the correction step is the same expression.
///
/// # Safety
/// `x` must be finite and its truncation must fit an `i32`; every caller
/// here first clamps `x` with `max`/`min` (which also map NaN to the lower
/// bound) to `[−1, n]` with `n ≤ MAX_RESOLUTION`, or to `[0, levels − 1]`.
#[inline(always)]
unsafe fn floor_to_int_in_range(x: f32) -> i32 {
    // SAFETY: the caller guarantees a finite x whose truncation fits i32.
    let t: i32 = unsafe { x.to_int_unchecked() };
    t - ((t as f32) > x) as i32
}

/// [`super::sampler::log2_ge1`] per lane (`r ≥ 1` or `+∞`), same operations: the
/// exponent and mantissa split by integer bit operations, the `m > √2`
/// branch and the `r = ∞` early return as selects.
#[inline(always)]
pub fn log2_ge1_lanes(r: &Lanes) -> Lanes {
    // The scalar function's constants, so the two cannot drift apart.
    use super::sampler::{L1, L3, L5, L7, L9, SQRT2};
    let mut out = [0.0f32; LANES];
    for l in 0..LANES {
        let bits = r[l].to_bits();
        let e0 = ((bits >> 23) & 0xff) as i32 - 127;
        let m0 = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
        let big = m0 > SQRT2;
        let m = if big { m0 * 0.5 } else { m0 };
        let e = if big { e0 + 1 } else { e0 };
        let s = (m - 1.0) / (m + 1.0);
        let s2 = s * s;
        let v = e as f32 + s * (L1 + s2 * (L3 + s2 * (L5 + s2 * (L7 + s2 * L9))));
        out[l] = if r[l] >= f32::INFINITY {
            f32::INFINITY
        } else {
            v
        };
    }
    out
}

/// [`super::sampler::lod`] per lane: `min(log2_ge1(max(σ · inv_texel, 1)), levels − 1)`.
#[inline(always)]
pub fn lod_lanes(sigma: &Lanes, inv_texel: f32, levels: usize) -> Lanes {
    let mut r = [0.0f32; LANES];
    for l in 0..LANES {
        r[l] = (sigma[l] * inv_texel).max(1.0);
    }
    let lg = log2_ge1_lanes(&r);
    let top = (levels - 1) as f32;
    let mut out = [0.0f32; LANES];
    for l in 0..LANES {
        out[l] = lg[l].min(top);
    }
    out
}

/// The taps of [`super::sampler::axis_taps`] per lane: texel indices `i0`, `i1`
/// and the weight of `i1`, on an axis of `n[l]` texels (`n_f = n as f32`,
/// `last = n − 1`, per lane).
#[derive(Clone, Copy, Debug, Default)]
struct TapsLanes {
    i0: [i32; LANES],
    i1: [i32; LANES],
    f: Lanes,
}

/// [`super::sampler::axis_taps`] per lane, same operations.
#[inline(always)]
fn axis_taps_lanes(u: &Lanes, n_f: &Lanes, last: &[i32; LANES]) -> TapsLanes {
    let mut t = TapsLanes::default();
    for l in 0..LANES {
        let x = (u[l] * n_f[l] - 0.5).max(-1.0).min(n_f[l]);
        // SAFETY: x ∈ [−1, n] (max/min map NaN to −1), n ≤ MAX_RESOLUTION.
        let i = unsafe { floor_to_int_in_range(x) };
        t.f[l] = x - i as f32;
        t.i0[l] = i.max(0).min(last[l]);
        t.i1[l] = (i + 1).max(0).min(last[l]);
    }
    t
}

/// [`super::sampler::lerp_texel`] on the 8-channel texel, `a + f·(b − a)` per
/// channel, as one 8-wide loop (two SSE2 operations each; the same
/// IEEE operations per channel as the scalar lerp).
#[inline(always)]
fn lerp8(a: &[f32; channel::COUNT], b: &[f32; channel::COUNT], f: f32) -> [f32; channel::COUNT] {
    let mut o = [0.0f32; channel::COUNT];
    for c in 0..channel::COUNT {
        o[c] = a[c] + f * (b[c] - a[c]);
    }
    o
}

/// One lane's bilinear fetch from `level` with precomputed taps: exactly
/// [`super::sampler::bilinear`]'s three lerps (top row, bottom row, then rows).
#[inline(always)]
fn bilinear_at(
    level: &Level<{ channel::COUNT }>,
    tx: &TapsLanes,
    ty: &TapsLanes,
    l: usize,
) -> [f32; channel::COUNT] {
    let w = level.width;
    let t = &level.texels;
    // The taps are clamped to [0, n − 1]: the indices are in the level.
    let (i0, i1) = (tx.i0[l] as usize, tx.i1[l] as usize);
    let (r0, r1) = (ty.i0[l] as usize * w, ty.i1[l] as usize * w);
    let top = lerp8(&t[r0 + i0], &t[r0 + i1], tx.f[l]);
    let bot = lerp8(&t[r1 + i0], &t[r1 + i1], tx.f[l]);
    lerp8(&top, &bot, ty.f[l])
}

/// Light-space transform and texture coordinates per lane
/// ([`LightFrame::to_light`], [`LightFrame::uv`]): `(x, y, u, v)` (the
/// depth is not needed by the slab query).
#[inline(always)]
fn to_light_uv(f: &LightFrame, c: &Vec3Lanes) -> [Lanes; 4] {
    let mut o = [[0.0f32; LANES]; 4];
    let (ox, oy, oz) = (f.origin.x, f.origin.y, f.origin.z);
    let (a, b) = (f.x_axis, f.y_axis);
    for l in 0..LANES {
        let (qx, qy, qz) = (c[0][l] - ox, c[1][l] - oy, c[2][l] - oz);
        let lx = qx * a.x + qy * a.y + qz * a.z;
        let ly = qx * b.x + qy * b.y + qz * b.z;
        o[0][l] = lx;
        o[1][l] = ly;
        o[2][l] = lx * f.inv_extent_x;
        o[3][l] = ly * f.inv_extent_y;
    }
    o
}

impl LightMaps {
    /// [`LightMaps::tangent_slab`] for the 8 collectors `(c[0][l], c[1][l],
    /// c[2][l])` at the scales `sigma[l]`, for the lanes set in `active`;
    /// bit-identical per lane (module docs).
    #[inline(always)]
    pub fn tangent_slab_lanes(
        &self,
        c: &Vec3Lanes,
        sigma: &Lanes,
        active: u32,
    ) -> TangentSlabLanes {
        let f = self.frame();
        let pyr = self.pyramid();
        let levels = pyr.len();
        let last = levels - 1;
        let lastf = last as f32;
        let [lx, ly, u, v] = to_light_uv(f, c);
        // `lod` uses the stored 1/texel, which is `frame.inv_texel()`.
        let lam = lod_lanes(sigma, f.inv_texel(), levels);
        // trilinear(): the two levels and the weight of the second.
        let mut l0 = [0usize; LANES];
        let mut l1 = [0usize; LANES];
        let mut fr = [0.0f32; LANES];
        {
            let mut l0i = [0i32; LANES];
            for l in 0..LANES {
                let lm = lam[l].max(0.0).min(lastf);
                // SAFETY: lm ∈ [0, levels − 1] (max maps NaN to 0).
                l0i[l] = unsafe { floor_to_int_in_range(lm) };
                fr[l] = lm - l0i[l] as f32;
            }
            for l in 0..LANES {
                l0[l] = l0i[l] as usize;
                l1[l] = (l0[l] + 1).min(last);
            }
        }
        // Level sizes per lane (scalar reads of the level headers).
        let mut nx = [[0.0f32; LANES]; 2];
        let mut ny = [[0.0f32; LANES]; 2];
        let mut lastx = [[0i32; LANES]; 2];
        let mut lasty = [[0i32; LANES]; 2];
        for l in 0..LANES {
            for (k, lev) in [l0[l], l1[l]].into_iter().enumerate() {
                let lv = pyr.level(lev);
                // Level sizes ≤ MAX_RESOLUTION: the casts are exact.
                nx[k][l] = lv.width as u32 as f32;
                ny[k][l] = lv.height as u32 as f32;
                lastx[k][l] = lv.width as i32 - 1;
                lasty[k][l] = lv.height as i32 - 1;
            }
        }
        let tx0 = axis_taps_lanes(&u, &nx[0], &lastx[0]);
        let ty0 = axis_taps_lanes(&v, &ny[0], &lasty[0]);
        let tx1 = axis_taps_lanes(&u, &nx[1], &lastx[1]);
        let ty1 = axis_taps_lanes(&v, &ny[1], &lasty[1]);
        // The gathers, one lane at a time; the channels the slab needs are
        // transposed into lanes. Inactive lanes keep A = 0 (uncovered).
        let mut ch = [[0.0f32; LANES]; 6];
        for l in 0..LANES {
            if active & (1 << l) == 0 {
                continue;
            }
            let a = bilinear_at(pyr.level(l0[l]), &tx0, &ty0, l);
            let t = if fr[l] == 0.0 {
                a
            } else {
                let b = bilinear_at(pyr.level(l1[l]), &tx1, &ty1, l);
                lerp8(&a, &b, fr[l])
            };
            ch[0][l] = t[channel::AZ_MIN];
            ch[1][l] = t[channel::AZ_MAX];
            ch[2][l] = t[channel::A];
            ch[3][l] = t[channel::AN_X];
            ch[4][l] = t[channel::AN_Y];
            ch[5][l] = t[channel::AN_Z];
        }
        // resolve() and the slab (tangent_slab()), per lane.
        let ts = f.to_sun;
        let (o, xa, ya, za) = (f.origin, f.x_axis, f.y_axis, f.z_axis);
        let mut s = TangentSlabLanes::default();
        let mut covered = 0u32;
        for l in 0..LANES {
            let a = ch[2][l];
            // `a.is_nan() || a < MIN_COVERAGE` is empty: covered ⇔ a ≥ MIN_COVERAGE.
            let cov = a >= MIN_COVERAGE;
            let (anx, any, anz) = (ch[3][l], ch[4][l], ch[5][l]);
            let len2 = anx * anx + any * any + anz * anz;
            let floor = 1e-6 * a;
            let keep = len2 > floor * floor;
            let inv = 1.0 / len2.sqrt();
            let n_x = if keep { anx * inv } else { ts.x };
            let n_y = if keep { any * inv } else { ts.y };
            let n_z = if keep { anz * inv } else { ts.z };
            let z_min = ch[0][l] / a;
            let z_max = ch[1][l] / a;
            let mu = (n_x * ts.x + n_y * ts.y + n_z * ts.z).clamp(0.0, 1.0);
            s.mu_l[l] = mu;
            s.thickness[l] = super::maps::along_light_to_normal(z_max - z_min, mu);
            s.normal[0][l] = n_x;
            s.normal[1][l] = n_y;
            s.normal[2][l] = n_z;
            // to_world(l.x, l.y, z_min): ((origin + X·x) + Y·y) + Z·z.
            s.point[0][l] = o.x + xa.x * lx[l] + ya.x * ly[l] + za.x * z_min;
            s.point[1][l] = o.y + xa.y * lx[l] + ya.y * ly[l] + za.y * z_min;
            s.point[2][l] = o.z + xa.z * lx[l] + ya.z * ly[l] + za.z * z_min;
            covered |= (cov as u32) << l;
        }
        s.covered = covered & active;
        s
    }
}
