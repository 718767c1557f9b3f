//! Texel taps and the sampler rules, written once over [`Lane`] with the
//! GPU's conventions (clamp-to-edge, bilinear, trilinear between MIP
//! levels), so a shader that filters in code with `textureLoad` reproduces
//! them bit for bit. The rules, and what a port that uses hardware filtering
//! or fused multiply-adds gives instead, are `docs/lightmaps.md` and the
//! module docs of `lightmaps::sampler`:
//!
//! ```text
//! axis_taps(u, n):  x = min(max(u*n - 0.5, -1), n); i = floor(x); f = x - i;
//!                   i0 = clamp(i, 0, n-1); i1 = clamp(i + 1, 0, n-1)
//! lerp(a, b, f)  = a + f * (b - a)
//! bilinear       = lerp(lerp(T[j0][i0], T[j0][i1], fx), lerp(T[j1][i0], T[j1][i1], fx), fy)
//! lod(σ)         = min(log2_ge1(max(σ * inv_texel, 1)), levels - 1)
//! trilinear(λ)   = λ' = clamp(λ, 0, levels-1); l0 = floor(λ'); l1 = min(l0+1, levels-1); f = λ' - l0;
//!                  f == 0 ? bilinear(l0) : lerp(bilinear(l0), bilinear(l1), f)
//! ```
//!
//! Texel indices are carried as exact f32 integers. The fetches themselves
//! run one lane at a time ([`Lane::gather`]), each lane's exactly the scalar
//! fetch.

use super::lane::Lane;
use super::math::{floor_small, log2_ge1};

/// One MIP level (a texture): `width × height` texels of `C` f32 channels,
/// row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Level<const C: usize> {
    /// Texels along light-space x.
    pub width: usize,
    /// Texels along light-space y.
    pub height: usize,
    /// `width * height` texels, row `j` at `[j * width, (j + 1) * width)`.
    pub texels: Vec<[f32; C]>,
}

impl<const C: usize> Level<C> {
    /// The texel at column `i`, row `j` (both must be in range).
    #[inline]
    pub fn at(&self, i: usize, j: usize) -> &[f32; C] {
        &self.texels[j * self.width + i]
    }
}

/// `a + f·(b − a)` (exact when `a == b`; not `a(1 − f) + b f`).
#[inline(always)]
pub fn lerp<L: Lane>(a: L, b: L, f: L) -> L {
    a + f * (b - a)
}

/// [`lerp`] on every channel of two texels.
#[inline(always)]
pub fn lerp_texel<const C: usize>(a: &[f32; C], b: &[f32; C], f: f32) -> [f32; C] {
    let mut o = [0.0f32; C];
    for c in 0..C {
        o[c] = lerp(a[c], b[c], f);
    }
    o
}

/// The two texels of one axis and the weight of the second.
#[derive(Clone, Copy, Debug, Default)]
pub struct Taps<L> {
    /// Lower texel index (an exact f32 integer in `[0, n − 1]`).
    pub i0: L,
    /// Upper texel index (an exact f32 integer in `[0, n − 1]`).
    pub i1: L,
    /// Weight of `i1`, in `[0, 1)`.
    pub f: L,
}

/// The taps of normalised coordinate `u` on an axis of `n` texels (`n` an
/// exact f32 integer ≤ 2²⁴): for any `u`, ±∞ included (NaN behaves like −∞
/// and is a caller error), the indices are in `[0, n)` and the weight in `[0, 1)`.
#[inline(always)]
pub fn axis_taps<L: Lane>(u: L, n: L) -> Taps<L> {
    let zero = L::splat(0.0);
    let x = (u * n - 0.5).max(L::splat(-1.0)).min(n);
    let i = floor_small(x);
    let last = n - 1.0;
    Taps {
        i0: i.max(zero).min(last),
        i1: (i + 1.0).max(zero).min(last),
        f: x - i,
    }
}

/// Bilinear fetch from `level` of the texels at columns `i0`, `i1` and rows
/// `j0`, `j1` (in the level) with the weights `fx`, `fy`: top row, bottom
/// row, then between the rows.
#[inline(always)]
pub fn bilinear_at<const C: usize>(
    level: &Level<C>,
    (i0, i1, fx): (i32, i32, f32),
    (j0, j1, fy): (i32, i32, f32),
) -> [f32; C] {
    let w = level.width;
    let t = &level.texels;
    // Taps clamped to [0, n − 1]: non-negative indices inside the level.
    let (i0, i1) = (i0 as usize, i1 as usize);
    let (r0, r1) = (j0 as usize * w, j1 as usize * w);
    let top = lerp_texel(&t[r0 + i0], &t[r0 + i1], fx);
    let bot = lerp_texel(&t[r1 + i0], &t[r1 + i1], fx);
    lerp_texel(&top, &bot, fy)
}

/// Level of detail of a footprint `sigma` (metres) on `levels` levels whose
/// level-0 texels are `1 / inv_texel` metres wide:
/// `min(log2_ge1(max(σ · inv_texel, 1)), levels − 1)`.
#[inline(always)]
pub fn lod<L: Lane>(sigma: L, inv_texel: f32, levels: usize) -> L {
    let r = (sigma * inv_texel).max(L::splat(1.0));
    log2_ge1(r).min(L::splat((levels - 1) as f32))
}

/// The two levels of a trilinear fetch and the weight of the second.
#[derive(Clone, Copy, Debug, Default)]
pub struct MipTaps<L> {
    /// Lower level (an exact f32 integer).
    pub l0: L,
    /// Upper level, `min(l0 + 1, levels − 1)`.
    pub l1: L,
    /// Weight of `l1`.
    pub f: L,
}

/// The levels of `lambda` clamped to `[0, levels − 1]` (NaN reads level 0).
#[inline(always)]
pub fn mip_taps<L: Lane>(lambda: L, levels: usize) -> MipTaps<L> {
    let last = L::splat((levels - 1) as f32);
    let lm = lambda.max(L::splat(0.0)).min(last);
    let l0 = floor_small(lm);
    MipTaps {
        l0,
        l1: (l0 + 1.0).min(last),
        f: lm - l0,
    }
}

/// Trilinear fetch at `(u, v)` and level of detail `lambda` from the MIP
/// chain `levels`, for the lanes set in `active` (the others read zeros):
/// per lane the module docs' rule, the result transposed into channels.
#[inline(always)]
pub fn trilinear<L: Lane, const C: usize>(
    levels: &[Level<C>],
    u: L,
    v: L,
    lambda: L,
    active: u32,
) -> [L; C] {
    let m = mip_taps(lambda, levels.len());
    let (l0, l1) = (m.l0.to_i32(), m.l1.to_i32());
    // Level sizes ≤ 2²⁴: the conversions are exact.
    let w = |lv: &L::Int| L::from_fn(|l| levels[lv[l] as usize].width as u32 as f32);
    let h = |lv: &L::Int| L::from_fn(|l| levels[lv[l] as usize].height as u32 as f32);
    let tx0 = axis_taps(u, w(&l0));
    let ty0 = axis_taps(v, h(&l0));
    let tx1 = axis_taps(u, w(&l1));
    let ty1 = axis_taps(v, h(&l1));
    let ints = |t: &Taps<L>| (t.i0.to_i32(), t.i1.to_i32());
    let (x0, y0, x1, y1) = (ints(&tx0), ints(&ty0), ints(&tx1), ints(&ty1));
    L::gather(|l| {
        if active & (1 << l) == 0 {
            return [0.0; C];
        }
        let tap = |i: &(L::Int, L::Int), t: &Taps<L>| (i.0[l], i.1[l], t.f.lane(l));
        let a = bilinear_at(&levels[l0[l] as usize], tap(&x0, &tx0), tap(&y0, &ty0));
        let f = m.f.lane(l);
        if f == 0.0 {
            // a + 0·(b − a) == a for finite texels: the fetch is skipped.
            a
        } else {
            let b = bilinear_at(&levels[l1[l] as usize], tap(&x1, &tx1), tap(&y1, &ty1));
            lerp_texel(&a, &b, f)
        }
    })
}
