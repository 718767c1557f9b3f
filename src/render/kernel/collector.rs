//! §6.1 / figure 9: the collector search, written once over the lane type:
//! [`collector_search`] is its 1-lane instance (one group), and
//! [`collector_search_groups`], the renderer's path, its 8-lane instance
//! (the 8 order groups of one light in lockstep: iteration i of every
//! still-searching group before iteration i + 1 of any). Each lane performs
//! the f32 operations of the 1-lane search in the same order (the groups
//! never mix), so both give the same bits (`tests/render_lanes.rs`).
//!
//! The first iteration starts from the same c₀ = p and σ₀ for every group:
//! its tangent slab and its table addressing are computed once, at one
//! lane (one `lookup_all` for the 8 groups), and broadcast.

use glam::Vec3;

use super::{CollectorResult, KernelParams, MS_GROUPS};
use crate::lightmaps::LightMaps;
use crate::shader::collector::{
    advance, anderson_step, evaluate, trust_region, CanonicalL, Eval, Step,
};
use crate::shader::lightmap::Slab;
use crate::shader::slab::{Frame, SlabInputs};
use crate::shader::{Lane, Lanes, Mask, V3};
use crate::transport::{Canonical, CanonicalModel, Group, LookupArgs};

use crate::shader::slab::slab_inputs;

/// The slab frame `(x, n, z)` of a tangent slab
/// ([`crate::shader::slab::slab_frame`]): `n` the lit face's outward normal
/// (+y), `z` the light's azimuth in the tangent plane (+z), `x = n × z`.
#[inline]
pub fn slab_frame(normal: Vec3, to_light: Vec3) -> (Vec3, Vec3, Vec3) {
    let f = crate::shader::slab::slab_frame(V3::from(normal), V3::from(to_light));
    (f.x.vec3(), f.n.vec3(), f.z.vec3())
}

/// The canonical inputs (μ_V, ψ_V) of a radiance direction `u` in a slab
/// frame `(x, n, z)`: μ_V = u·n, ψ_V = atan2_f32(u·x, u·z)
/// ([`crate::shader::slab::view_angles`]).
#[inline]
pub fn view_angles(u: Vec3, frame: (Vec3, Vec3, Vec3)) -> (f32, f32) {
    let (x, n, z) = frame;
    let f = Frame {
        x: x.into(),
        n: n.into(),
        z: z.into(),
    };
    crate::shader::slab::view_angles(V3::from(u), &f)
}

/// World position of a canonical collector (c_x, c_z) in optical depths,
/// relative to `foot` (the foot of p on the lit face): foot + (c_x x + c_z z)/κ
/// ([`crate::shader::collector::collector_world`]).
#[inline]
pub fn collector_world(
    foot: Vec3,
    cx: f32,
    cz: f32,
    frame: (Vec3, Vec3, Vec3),
    kappa: f32,
) -> Vec3 {
    let (x, _, z) = frame;
    crate::shader::collector::collector_world(foot.into(), cx, cz, x.into(), z.into(), kappa).vec3()
}

/// One iteration of the collector search, as reported to the observer of
/// [`collector_search_traced`] (for convergence studies: `cloudref converge`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SearchStep {
    /// Iteration index, 0-based (the lookup number).
    pub iteration: u32,
    /// Collector centre c_i the iteration started from (world, m).
    pub c_in: Vec3,
    /// Scale σ_i the surface was filtered at (m).
    pub sigma_in: f32,
    /// The result after this iteration (t, step, c_{i+1}, σ_{i+1}, d, t, converged).
    pub result: CollectorResult,
}

/// The fixed-point collector search of §6.1 / figure 9 for one order group
/// (one of [`Group::multiples`] in the renderer) and one light, at the
/// shading point `p` with radiance direction `u = −view_dir`.
#[inline]
pub fn collector_search(
    model: &dyn CanonicalModel,
    maps: &LightMaps,
    to_light: Vec3,
    group: Group,
    p: Vec3,
    u: Vec3,
    prm: &KernelParams,
) -> CollectorResult {
    collector_search_traced(model, maps, to_light, group, p, u, prm, |_| {})
}

/// [`collector_search`] with an observer called once per iteration, in order.
/// The observer sees the same f32 values the kernel computes; with a no-op
/// observer this *is* `collector_search` (same code, same bits).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn collector_search_traced<F: FnMut(&SearchStep)>(
    model: &dyn CanonicalModel,
    maps: &LightMaps,
    to_light: Vec3,
    group: Group,
    p: Vec3,
    u: Vec3,
    prm: &KernelParams,
    mut observe: F,
) -> CollectorResult {
    let mut res = [CollectorResult::default()];
    let groups = [group];
    search::<f32>(
        model,
        &groups,
        maps,
        to_light,
        p,
        u,
        prm,
        u32::MAX,
        &mut res,
        |_, s| observe(s),
    );
    res[0]
}

/// The 8 groups' collector searches of one light at `p` in lockstep (the
/// 8-lane instance of [`collector_search`]; module docs).
#[inline]
pub fn collector_search_groups(
    model: &dyn CanonicalModel,
    maps: &LightMaps,
    to_light: Vec3,
    p: Vec3,
    u: Vec3,
    prm: &KernelParams,
) -> [CollectorResult; MS_GROUPS] {
    collector_search_groups_masked(model, maps, to_light, p, u, prm, u32::MAX)
}

/// [`collector_search_groups`] for the groups whose bit is set in `mask`
/// only (bit g: group g); the others' results are the default (no
/// iteration). Each searched group's lanes are the same operations, so its
/// result is the same bits as in the unmasked search.
#[inline]
pub fn collector_search_groups_masked(
    model: &dyn CanonicalModel,
    maps: &LightMaps,
    to_light: Vec3,
    p: Vec3,
    u: Vec3,
    prm: &KernelParams,
    mask: u32,
) -> [CollectorResult; MS_GROUPS] {
    let mut res = [CollectorResult::default(); MS_GROUPS];
    let groups: [Group; MS_GROUPS] = std::array::from_fn(Group::multiple);
    search::<Lanes<MS_GROUPS>>(
        model,
        &groups,
        maps,
        to_light,
        p,
        u,
        prm,
        mask,
        &mut res,
        |_, _| {},
    );
    res
}

/// The search of lane `l`'s group `groups[l]`, for `L::WIDTH` lanes, into
/// `res` (module docs). `observe(l, step)` is called for every lane and
/// iteration, in iteration order.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn search<L: Lane>(
    model: &dyn CanonicalModel,
    groups: &[Group],
    maps: &LightMaps,
    to_light: Vec3,
    p: Vec3,
    u: Vec3,
    prm: &KernelParams,
    mask: u32,
    res: &mut [CollectorResult],
    mut observe: impl FnMut(usize, &SearchStep),
) {
    const { assert!(L::WIDTH <= MS_GROUPS) };
    if prm.anderson {
        return search_anderson::<L>(model, groups, maps, to_light, p, u, prm, mask, res, observe);
    }
    let (kappa, tol, extend) = (prm.kappa, prm.tolerance, prm.extend_slab);
    let all = ((1u32 << L::WIDTH) - 1) & mask;
    // Iteration 0, shared by every lane (c₀ = p, σ₀): step 2, the tangent
    // slab, and step 3, the canonical inputs, at one lane; no cloud on the
    // light ray at σ₀: T = 0.
    let Some((slab, inp, can)) = start::<L>(model, groups, maps, to_light, p, u, prm) else {
        return;
    };
    let (pv, sigma0) = (V3::<L>::splat(p), L::splat(prm.sigma0));
    // Steps 4–6: the next collector, the step clamp, convergence.
    let a = advance(&slab, &inp, &can, pv, sigma0, kappa, tol);
    store(res, &a, &inp, all, 0, pv, sigma0, &mut observe);
    let mut active = if prm.iterations > 1 {
        !a.converged.bits() & all
    } else {
        0
    };
    let (mut c, mut sigma) = (a.c, a.sigma);
    let (tl, uv) = (V3::<L>::splat(to_light), V3::<L>::splat(u));
    for i in 1..prm.iterations.max(1) {
        if active == 0 {
            break;
        }
        // Step 2 for every active lane: a lane whose light ray holds no
        // cloud at its scale stops with its last result.
        let slab = maps.tangent_slabs(c, sigma, active);
        active = slab.covered;
        if active == 0 {
            break;
        }
        let inp = slab_inputs(&slab, tl, pv, uv, kappa, extend);
        let can = lookup_lanes(model, groups, &inp, slab.mu_l, active);
        let a = advance(&slab, &inp, &can, pv, sigma, kappa, tol);
        store(res, &a, &inp, active, i, c, sigma, &mut observe);
        active &= !a.converged.bits();
        let go = L::M::from_bits(active);
        c = V3::select(go, a.c, c);
        sigma = L::select(go, a.sigma, sigma);
    }
}

/// `render.search = "anderson"` (`docs/algorithm.md`, *Collector search*):
/// the fixed point of the same collector map F, iterated as
/// `x_{i+1} = trust_region(c′_i, Anderson(1) step, σ_i)` from the last
/// accepted iterate of iteration ≥ 1 (the paper's step until there is one),
/// with a halved step back toward it where the new
/// collector's light ray holds no cloud or is unlit (T = 0 after T > 0).
/// Iteration 0 is the paper's (same c₀, σ₀, first step). Converged when
/// the residual ‖F(c′_i) − c′_i‖ < tolerance·σ_{i+1}; `step` reports that
/// residual.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn search_anderson<L: Lane>(
    model: &dyn CanonicalModel,
    groups: &[Group],
    maps: &LightMaps,
    to_light: Vec3,
    p: Vec3,
    u: Vec3,
    prm: &KernelParams,
    mask: u32,
    res: &mut [CollectorResult],
    mut observe: impl FnMut(usize, &SearchStep),
) {
    let (kappa, tol, extend) = (prm.kappa, prm.tolerance, prm.extend_slab);
    let all = ((1u32 << L::WIDTH) - 1) & mask;
    let zero = L::splat(0.0);
    let Some((slab, inp, can)) = start::<L>(model, groups, maps, to_light, p, u, prm) else {
        return;
    };
    let (pv, sigma0) = (V3::<L>::splat(p), L::splat(prm.sigma0));
    let e = evaluate(&slab, &inp, &can, pv, kappa, tol);
    let mut q = trust_region(e.x, e.f, sigma0);
    store_eval(res, &e, q, &inp, all, 0, pv, sigma0, &mut observe);
    let mut active = if prm.iterations > 1 {
        !e.converged.bits() & all
    } else {
        0
    };
    // The accepted iterate (x_a, F(x_a), T_a) and the next query's scale.
    let (mut xa, mut fa, mut ta, mut sigma) = (e.x, e.f, e.t, e.sigma);
    let mut mem = 0u32;
    let (tl, uv) = (V3::<L>::splat(to_light), V3::<L>::splat(u));
    for i in 1..prm.iterations.max(1) {
        if active == 0 {
            break;
        }
        let slab = maps.tangent_slabs(q, sigma, active);
        let covered = slab.covered;
        let inp = slab_inputs(&slab, tl, pv, uv, kappa, extend);
        let can = if covered != 0 {
            lookup_lanes(model, groups, &inp, slab.mu_l, covered)
        } else {
            CanonicalL {
                t: zero,
                cx: zero,
                cz: zero,
                sigma: zero,
            }
        };
        let e = evaluate(&slab, &inp, &can, pv, kappa, tol);
        let lit = (e.t.gt(zero) | !ta.gt(zero)).bits();
        let accept = covered & lit;
        // The memory is an accepted iterate of iteration ≥ 1: iteration 0
        // filtered the surface at σ₀, a different map.
        let plain = trust_region(e.x, e.f, sigma);
        let next = V3::select(
            L::M::from_bits(mem),
            anderson_step(&e, xa, fa, sigma),
            plain,
        );
        store_eval(res, &e, next, &inp, accept, i, q, sigma, &mut observe);
        // Rejected: the iteration counts, the result stays the accepted one.
        for (l, r) in res.iter_mut().enumerate() {
            if active & !accept & (1 << l) != 0 {
                r.iterations = i + 1;
                observe(
                    l,
                    &SearchStep {
                        iteration: i,
                        c_in: q.lane(l),
                        sigma_in: sigma.lane(l),
                        result: *r,
                    },
                );
            }
        }
        let m = L::M::from_bits(accept);
        let back = xa + (q - xa) * L::splat(0.5);
        q = V3::select(m, next, back);
        xa = V3::select(m, e.x, xa);
        fa = V3::select(m, e.f, fa);
        ta = L::select(m, e.t, ta);
        sigma = L::select(m, e.sigma, sigma);
        mem |= accept;
        active &= !(accept & e.converged.bits());
    }
}

/// [`store`] for the Anderson scheme: `c` is the next query point, `step`
/// the fixed-point residual.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn store_eval<L: Lane>(
    res: &mut [CollectorResult],
    e: &Eval<L>,
    next: V3<L>,
    inp: &SlabInputs<L>,
    mask: u32,
    i: u32,
    c_in: V3<L>,
    sigma_in: L,
    observe: &mut impl FnMut(usize, &SearchStep),
) {
    let a = Step {
        c: next,
        sigma: e.sigma,
        step: e.residual,
        t: e.t,
        converged: e.converged,
    };
    store(res, &a, inp, mask, i, c_in, sigma_in, observe);
}

/// Iteration 0's tangent slab (c₀ = p, σ₀), canonical inputs and lookup,
/// computed at one lane and broadcast; `None` when the light ray at σ₀
/// holds no cloud (T = 0).
#[inline(always)]
fn start<L: Lane>(
    model: &dyn CanonicalModel,
    groups: &[Group],
    maps: &LightMaps,
    to_light: Vec3,
    p: Vec3,
    u: Vec3,
    prm: &KernelParams,
) -> Option<(Slab<L>, SlabInputs<L>, CanonicalL<L>)> {
    let s0 = maps.tangent_slabs(V3::from(p), prm.sigma0, 1);
    if s0.covered == 0 {
        return None;
    }
    let i0 = slab_inputs(
        &s0,
        to_light.into(),
        p.into(),
        u.into(),
        prm.kappa,
        prm.extend_slab,
    );
    let can = first_lookup::<L>(model, groups, &i0, s0.mu_l);
    Some((splat_slab::<L>(&s0), splat_inputs::<L>(&i0), can))
}

/// The canonical function of every lane's group at the shared first input:
/// one lookup (1 lane) or one `lookup_all` (several).
#[inline(always)]
fn first_lookup<L: Lane>(
    model: &dyn CanonicalModel,
    groups: &[Group],
    i: &SlabInputs<f32>,
    mu_l: f32,
) -> CanonicalL<L> {
    if L::WIDTH == 1 {
        let c = model.lookup(groups[0], i.mu_v, i.psi_v, mu_l, i.d_tau, i.t_tau);
        return CanonicalL {
            t: L::splat(c.t),
            cx: L::splat(c.cx),
            cz: L::splat(c.cz),
            sigma: L::splat(c.sigma),
        };
    }
    let all = model.lookup_all(i.mu_v, i.psi_v, mu_l, i.d_tau, i.t_tau);
    transpose::<L>(|l| all[groups[l].index()])
}

/// The canonical function per active lane (inactive lanes: zeros).
#[inline(always)]
fn lookup_lanes<L: Lane>(
    model: &dyn CanonicalModel,
    groups: &[Group],
    i: &SlabInputs<L>,
    mu_l: L,
    active: u32,
) -> CanonicalL<L> {
    if L::WIDTH == 1 {
        let c = model.lookup(
            groups[0],
            i.mu_v.lane(0),
            i.psi_v.lane(0),
            mu_l.lane(0),
            i.d_tau.lane(0),
            i.t_tau.lane(0),
        );
        return transpose::<L>(|_| c);
    }
    let mut args = [LookupArgs::default(); MS_GROUPS];
    for (l, a) in args.iter_mut().enumerate().take(L::WIDTH) {
        if active & (1 << l) != 0 {
            *a = LookupArgs {
                group: groups[l],
                mu_v: i.mu_v.lane(l),
                psi_v: i.psi_v.lane(l),
                mu_l: mu_l.lane(l),
                d_tau: i.d_tau.lane(l),
                t_tau: i.t_tau.lane(l),
            };
        }
    }
    let c = model.lookup_lanes(&args, active);
    transpose::<L>(|l| c[l])
}

/// Per-lane canonical outputs as lanes.
#[inline(always)]
fn transpose<L: Lane>(c: impl Fn(usize) -> Canonical) -> CanonicalL<L> {
    CanonicalL {
        t: L::from_fn(|l| c(l).t),
        cx: L::from_fn(|l| c(l).cx),
        cz: L::from_fn(|l| c(l).cz),
        sigma: L::from_fn(|l| c(l).sigma),
    }
}

#[inline(always)]
fn splat3<L: Lane>(v: V3<f32>) -> V3<L> {
    V3::new(L::splat(v.x), L::splat(v.y), L::splat(v.z))
}

#[inline(always)]
fn splat_slab<L: Lane>(s: &Slab<f32>) -> Slab<L> {
    Slab {
        point: splat3(s.point),
        normal: splat3(s.normal),
        mu_l: L::splat(s.mu_l),
        thickness: L::splat(s.thickness),
        covered: s.covered,
    }
}

#[inline(always)]
fn splat_inputs<L: Lane>(i: &SlabInputs<f32>) -> SlabInputs<L> {
    SlabInputs {
        frame: Frame {
            x: splat3(i.frame.x),
            n: splat3(i.frame.n),
            z: splat3(i.frame.z),
        },
        depth: L::splat(i.depth),
        mu_v: L::splat(i.mu_v),
        psi_v: L::splat(i.psi_v),
        d_tau: L::splat(i.d_tau),
        t_tau: L::splat(i.t_tau),
    }
}

/// Writes the lanes in `mask` into their results (iteration `i`, started
/// from `c_in`, `sigma_in`) and reports them to `observe`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn store<L: Lane>(
    res: &mut [CollectorResult],
    a: &Step<L>,
    inp: &SlabInputs<L>,
    mask: u32,
    i: u32,
    c_in: V3<L>,
    sigma_in: L,
    observe: &mut impl FnMut(usize, &SearchStep),
) {
    let conv = a.converged.bits();
    for (l, r) in res.iter_mut().enumerate() {
        if mask & (1 << l) != 0 {
            *r = CollectorResult {
                t: a.t.lane(l),
                iterations: i + 1,
                converged: conv & (1 << l) != 0,
                step: a.step.lane(l),
                c: a.c.lane(l),
                sigma: a.sigma.lane(l),
                d_tau: inp.d_tau.lane(l),
                t_tau: inp.t_tau.lane(l),
            };
            observe(
                l,
                &SearchStep {
                    iteration: i,
                    c_in: c_in.lane(l),
                    sigma_in: sigma_in.lane(l),
                    result: *r,
                },
            );
        }
    }
}
