//! The table's lookups: [`TransportTable::lookup`] (the 1-lane instance of
//! the shader's lookup, `crate::shader::lookup`), the packed
//! [`TransportTable::lookup_lanes`] (several lookups at once, 4 lanes of
//! addressing at a time, the blends interleaved) and
//! [`TransportTable::lookup_all`] (the 9 groups at one input), on the
//! memory layout `[t][d][phi_l][psi][phi_v][group][field]`.

#![allow(clippy::needless_range_loop)] // slot loops index several arrays in step

use super::{Canonical, Grid, Group, TransportTable};
use crate::shader::lookup;
use crate::shader::{Lane, Lanes};
use crate::transport::N_GROUPS;

/// The arguments of one [`TransportTable::lookup`] (for
/// [`TransportTable::lookup_lanes`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LookupArgs {
    /// The order group (an invalid one gives zeros).
    pub group: Group,
    /// μ_V = cos φ_V.
    pub mu_v: f32,
    /// ψ_V, radians (any sign).
    pub psi_v: f32,
    /// μ_L = cos φ_L.
    pub mu_l: f32,
    /// d, physical optical depths.
    pub d_tau: f32,
    /// t, physical optical depths.
    pub t_tau: f32,
}

impl TransportTable {
    /// Looks up group `group` at μ_V = cos φ_V, ψ_V (radians, any sign),
    /// μ_L, and d, t in physical optical depths. Out-of-range inputs clamp
    /// to the axis ends; an invalid group returns zeros.
    /// The 1-lane instance of the shader's lookup ([`crate::shader::lookup`]).
    #[inline]
    pub fn lookup(
        &self,
        group: Group,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> Canonical {
        if !group.is_valid() {
            return Canonical::default();
        }
        let (base, flip, wt) = self.address_one(mu_v, psi_v, mu_l, d_tau, t_tau);
        let base = group.index() + base;
        let acc = lookup::blend::<1>(
            self.quads(),
            &[base],
            &self.delta,
            |_, k| wt.corner16[k],
            |_| wt.w_t,
        );
        canonical(acc[0], flip)
    }

    /// The 1-lane addressing of one input (ψ wrapped first): the quad index
    /// of its lower corner for group 0, the sign applied to c_x and the
    /// weights (16 four-axis corner weights, the t weight).
    #[inline(always)]
    fn address_one(
        &self,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> (usize, f32, lookup::Weights<f32>) {
        let mut wt = lookup::Weights::default();
        let (i0, flip) = lookup::address(
            &self.texel,
            mu_v,
            wrap_psi(psi_v),
            mu_l,
            d_tau,
            t_tau,
            &mut wt,
        );
        (self.base_of(|ax| i0[ax] as i32), flip, wt)
    }

    /// The values as quads (one group's T, c_x, c_z, σ).
    #[inline(always)]
    fn quads(&self) -> &[[f32; 4]] {
        self.values.as_chunks::<4>().0
    }

    /// The quad index of a lookup's lower corner for group 0, from its lower
    /// samples per axis.
    #[inline(always)]
    fn base_of(&self, i0: impl Fn(usize) -> i32) -> usize {
        let mut b = 0usize;
        for ax in 0..5 {
            // i0 ∈ [0, n − 2]: non-negative.
            b += i0(ax) as usize * self.stride[ax];
        }
        b
    }

    /// `L` lookups at once, one per lane (e.g. the 8 order groups of one
    /// collector-search iteration): lane `l` is bit for bit
    /// [`TransportTable::lookup`] of `args[l]` where bit `l` of `active` is
    /// set, `Canonical::default()` elsewhere. Each lane's addressing is the
    /// shader's ([`crate::shader::lookup::address`], 4 lanes at a time) and
    /// its corners are blended in the same order; the blends of the lanes are
    /// interleaved (corner k of every lane before corner k + 1), so the
    /// lanes' accumulations, each a chain of 32 dependent adds, overlap.
    #[inline]
    pub fn lookup_lanes<const L: usize>(
        &self,
        args: &[LookupArgs; L],
        active: u32,
    ) -> [Canonical; L] {
        let mut out = [Canonical::default(); L];
        // Blocks of 8 lanes (the renderer's 8 groups are one block). In each,
        // the live lanes (active, a valid group) are packed into slots
        // 0..n, so that the work, the blend above all, runs only for them;
        // every step is per slot, so the packing changes no bits.
        for b in (0..L).step_by(SLOTS) {
            let mut lane_of = [0usize; SLOTS];
            let mut n = 0usize;
            for l in b..L.min(b + SLOTS) {
                if l < 32 && active & (1 << l) != 0 && args[l].group.is_valid() {
                    lane_of[n] = l;
                    n += 1;
                }
            }
            if n == 0 {
                continue;
            }
            let (acc, flip) = self.lookup_slots(args, &lane_of, n);
            for s in 0..n {
                out[lane_of[s]] = canonical(acc[s], flip[s]);
            }
        }
        out
    }

    /// The lookups of `args[lane_of[s]]` for the slots s < n (1 ≤ n ≤ 8,
    /// each lane's group valid): per slot the blended quad (T, c_x,
    /// c_z, σ) before the c_x sign, and that sign. Slots n..8 are unused.
    #[inline(always)]
    fn lookup_slots(
        &self,
        args: &[LookupArgs],
        lane_of: &[usize; SLOTS],
        n: usize,
    ) -> ([[f32; 4]; SLOTS], [f32; SLOTS]) {
        // The addressing, 4 slots at a time (slots past n repeat slot 0's
        // lookup: valid, dropped).
        let mut wt = [lookup::Weights::<Lanes<4>>::default(); SLOTS / 4];
        let mut base = [0usize; SLOTS];
        let mut flip = [1.0f32; SLOTS];
        for c in 0..n.div_ceil(4) {
            let arg = |j: usize| {
                let s = 4 * c + j;
                &args[lane_of[if s < n { s } else { 0 }]]
            };
            let get = |f: fn(&LookupArgs) -> f32| Lanes::<4>::from_fn(|j| f(arg(j)));
            // ψ wrapped first: out-of-range ψ, which the kernel never passes,
            // take the scalar libm path.
            let (i0, fl) = lookup::address(
                &self.texel,
                get(|a| a.mu_v),
                get(|a| wrap_psi(a.psi_v)),
                get(|a| a.mu_l),
                get(|a| a.d_tau),
                get(|a| a.t_tau),
                &mut wt[c],
            );
            let ii = i0.map(|x| x.to_i32());
            for j in 0..4 {
                base[4 * c + j] = arg(j).group.index() + self.base_of(|ax| ii[ax][j]);
                flip[4 * c + j] = fl.0[j];
            }
        }
        let w16 = |s: usize, k: usize| wt[s / 4].corner16[k].0[s % 4];
        let wt_t = |s: usize| wt[s / 4].w_t.0[s % 4];
        let q = self.quads();
        let d = &self.delta;
        let mut acc = [[0.0f32; 4]; SLOTS];
        macro_rules! run {
            ($n:literal) => {{
                let b: [usize; $n] = std::array::from_fn(|s| base[s]);
                acc[..$n].copy_from_slice(&lookup::blend::<$n>(q, &b, d, w16, wt_t));
            }};
        }
        match n {
            1 => run!(1),
            2 => run!(2),
            3 => run!(3),
            4 => run!(4),
            5 => run!(5),
            6 => run!(6),
            7 => run!(7),
            _ => run!(8),
        }
        (acc, flip)
    }

    /// All 9 groups at once: one addressing (the 1-lane instance), then the
    /// 9 groups' quads of each corner, adjacent in memory, blended side by
    /// side in the corner order; each group bit-identical to
    /// [`TransportTable::lookup`].
    pub fn lookup_all(
        &self,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> [Canonical; N_GROUPS] {
        let (base, flip, wt) = self.address_one(mu_v, psi_v, mu_l, d_tau, t_tau);
        let mut bases = [0usize; N_GROUPS];
        for (g, b) in bases.iter_mut().enumerate() {
            *b = base + g;
        }
        let acc = lookup::blend::<N_GROUPS>(
            self.quads(),
            &bases,
            &self.delta,
            |_, k| wt.corner16[k],
            |_| wt.w_t,
        );
        acc.map(|q| canonical(q, flip))
    }
}

/// Lanes per block of [`TransportTable::lookup_lanes`].
const SLOTS: usize = 8;

/// A blended quad (T, c_x, c_z, σ) with the c_x sign applied.
#[inline(always)]
fn canonical(q: [f32; 4], flip: f32) -> Canonical {
    Canonical {
        t: q[0],
        cx: q[1] * flip,
        cz: q[2],
        sigma: q[3],
    }
}

/// Strides of the 5 axes in quads (φ_V fastest; one quad per group), and
/// the quad offset Δ_k of each corner from the lower one: the upper sample
/// min(i0 + 1, n − 1) of an axis is i0 + 1 (i0 ≤ n − 2), or i0 = 0 itself on
/// a one-sample axis. Corner k adds the strides of the axes whose bit is set
/// in k (the corner order of the module docs).
pub(super) fn addressing(grid: &Grid) -> ([usize; 5], [usize; 32]) {
    let n_ax = [grid.n_phi_v, grid.n_psi, grid.n_phi_l, grid.n_d, grid.n_t];
    let mut stride = [0usize; 5];
    let mut delta = [0usize; 32];
    let mut s_ax = N_GROUPS;
    let mut len = 1usize;
    for ax in 0..5 {
        stride[ax] = s_ax;
        let d = if n_ax[ax] >= 2 { s_ax } else { 0 };
        for k in 0..len {
            delta[k + len] = delta[k] + d;
        }
        len *= 2;
        s_ax *= n_ax[ax];
    }
    (stride, delta)
}

/// ψ_V wrapped to [−π, π]: as given when it already is (an atan2 result
/// always is: no sin/cos/atan2 round trip), else
/// `atan2_f32(sin_cos_f32(ψ))`.
#[inline(always)]
fn wrap_psi(psi_v: f32) -> f32 {
    if psi_v.abs() <= std::f32::consts::PI {
        psi_v
    } else {
        let (s, c) = crate::shader::math::sin_cos_f32(psi_v);
        crate::shader::math::atan2_f32(s, c)
    }
}
