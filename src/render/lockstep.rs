//! The 8 order groups' collector searches in lockstep, struct of arrays:
//! the body of [`super::kernel::collector_search_groups`].
//!
//! Lane `g` is group `g` (table group `g + 1`). Its state — the collector
//! `c_i` (three `[f32; 8]`), `σ_i`, and everything derived per iteration
//! (tangent slab, slab frame, view angles, d, t, the next collector) — lives
//! in `[f32; 8]` arrays, and every stage is a straight-line loop over the 8
//! lanes with selects instead of branches, which LLVM compiles to packed
//! SSE2 (`mulps`, `divps`, `sqrtps`, `maxps`, `cmpps`, …) on the baseline
//! x86-64 target. (An AVX2 build of the same body behind run-time detection
//! gave the same bits and no measurable gain, so there is one build:
//! docs/performance.md, "Session 4: the lockstep search in lanes".)
//!
//! **Bit-identical to [`super::kernel::collector_search`] per group.** Each
//! lane performs exactly the f32 operations of the scalar functions
//! (`slab_frame`, `view_angles`, `atan2_f32`, `slab_inputs`, `advance`,
//! `LightMaps::tangent_slab`), in the same order, with glam's evaluation
//! order written out (`dot = (x·x′ + y·y′) + z·z′`, `length = sqrt(dot)`,
//! `normalize = v · (1 / length)`, `cross` as glam's); no FMA is ever formed
//! (Rust never contracts `a * b + c`). Only the
//! order between lanes differs, which cannot change a bit.
//! `tests/render_lanes.rs` checks it field by field.
//!
//! Inactive lanes (converged, or no cloud on their light ray) keep their
//! last state and result; their arithmetic is computed and discarded.

// Lane loops index several `[f32; 8]` arrays in step (`for l in 0..8`): the
// form LLVM vectorises, and the clearest one here.
#![allow(clippy::needless_range_loop)]

use glam::Vec3;

use super::kernel::{slab_inputs, CollectorResult, KernelParams, ATAN_COEFFS, MS_GROUPS};
use crate::lightmaps::lanes::{Lanes, TangentSlabLanes, Vec3Lanes, LANES};
use crate::lightmaps::LightMaps;
use crate::transport::table::LookupArgs;
use crate::transport::{Canonical, CanonicalModel, TransportTable, N_GROUPS};

const _: () = assert!(LANES == MS_GROUPS, "one lane per order group");

/// How the lockstep search reads the canonical function: all groups at one
/// input (the shared first iteration), and one lookup per active lane.
pub(crate) trait LaneModel {
    fn all(&self, mu_v: f32, psi_v: f32, mu_l: f32, d: f32, t: f32) -> [Canonical; N_GROUPS];
    fn lanes(&self, args: &[LookupArgs; MS_GROUPS], active: u32) -> [Canonical; MS_GROUPS];
}

impl LaneModel for TransportTable {
    #[inline(always)]
    fn all(&self, mu_v: f32, psi_v: f32, mu_l: f32, d: f32, t: f32) -> [Canonical; N_GROUPS] {
        TransportTable::lookup_all(self, mu_v, psi_v, mu_l, d, t)
    }
    #[inline(always)]
    fn lanes(&self, args: &[LookupArgs; MS_GROUPS], active: u32) -> [Canonical; MS_GROUPS] {
        self.lookup_lanes(args, active)
    }
}

impl LaneModel for dyn CanonicalModel + '_ {
    #[inline(always)]
    fn all(&self, mu_v: f32, psi_v: f32, mu_l: f32, d: f32, t: f32) -> [Canonical; N_GROUPS] {
        self.lookup_all(mu_v, psi_v, mu_l, d, t)
    }
    #[inline(always)]
    fn lanes(&self, args: &[LookupArgs; MS_GROUPS], active: u32) -> [Canonical; MS_GROUPS] {
        std::array::from_fn(|l| {
            let a = &args[l];
            if active & (1 << l) == 0 {
                return Canonical::default();
            }
            self.lookup(a.group, a.mu_v, a.psi_v, a.mu_l, a.d_tau, a.t_tau)
        })
    }
}

/// `std`'s `f32::clamp(x, lo, hi)` for `lo ≤ hi` known: `x < lo → lo`, then
/// `x > hi → hi` (NaN stays NaN), without the `lo ≤ hi` assertion, whose
/// branch would stop the loop from vectorising.
#[inline(always)]
fn clamp_ordered(x: f32, lo: f32, hi: f32) -> f32 {
    let x = if x < lo { lo } else { x };
    if x > hi {
        hi
    } else {
        x
    }
}

/// [`super::kernel::atan2_f32`] per lane, the same operations (its branches
/// as selects; the division is computed in every lane and discarded where
/// `den = 0`).
#[inline(always)]
pub fn atan2_lanes(y: &Lanes, x: &Lanes) -> Lanes {
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    const TAN_PI_8: f32 = 0.414_213_57;
    let c = &ATAN_COEFFS;
    let mut out = [0.0f32; LANES];
    for l in 0..LANES {
        let (ax, ay) = (x[l].abs(), y[l].abs());
        let (mx, mn) = (ax.max(ay), ax.min(ay));
        let big = mn > TAN_PI_8 * mx;
        let num = if big { mn - mx } else { mn };
        let den = if big { mn + mx } else { mx };
        let q = num / den;
        let t = if den > 0.0 { q } else { 0.0 };
        let z = t * t;
        let p = ((c[3] * z + c[2]) * z + c[1]) * z + c[0];
        let r = if big { FRAC_PI_4 } else { 0.0 } + ((p * z) * t + t);
        let r = if ay > ax { FRAC_PI_2 - r } else { r };
        let r = if x[l] < 0.0 { PI - r } else { r };
        out[l] = if y[l] < 0.0 { -r } else { r };
    }
    out
}

/// `slab_inputs` (with `slab_frame` and `view_angles`) per lane.
#[derive(Clone, Copy, Debug, Default)]
struct SlabInputsLanes {
    /// Slab frame x = n × z.
    x: Vec3Lanes,
    /// Slab frame z (sun azimuth in the tangent plane).
    z: Vec3Lanes,
    /// d_N = (c′ − p)·N, m (unclamped).
    depth: Lanes,
    mu_v: Lanes,
    psi_v: Lanes,
    d_tau: Lanes,
    t_tau: Lanes,
}

/// `slab_inputs(slab, to_light, p, u, kappa, extend)` per lane.
#[inline(always)]
fn slab_inputs_lanes(
    s: &TangentSlabLanes,
    to_light: Vec3,
    p: Vec3,
    u: Vec3,
    kappa: f32,
    extend: bool,
) -> SlabInputsLanes {
    let tl = to_light;
    let mut o = SlabInputsLanes::default();
    let mut ux = [0.0f32; LANES];
    let mut uz = [0.0f32; LANES];
    for l in 0..LANES {
        let (nx, ny, nz) = (s.normal[0][l], s.normal[1][l], s.normal[2][l]);
        // slab_frame: zt = to_light − n (to_light·n); z = normalize(zt), or
        // the first vector of orthonormal_basis(n) when |zt|² ≤ 1e−10.
        let d = tl.x * nx + tl.y * ny + tl.z * nz;
        let (ztx, zty, ztz) = (tl.x - nx * d, tl.y - ny * d, tl.z - nz * d);
        let l2 = ztx * ztx + zty * zty + ztz * ztz;
        let inv = 1.0 / l2.sqrt();
        let sg = if nz >= 0.0 { 1.0f32 } else { -1.0f32 };
        let a = -1.0 / (sg + nz);
        let b = nx * ny * a;
        let (bx, by, bz) = (1.0 + sg * nx * nx * a, sg * b, -sg * nx);
        let norm = l2 > 1e-10;
        let zx = if norm { ztx * inv } else { bx };
        let zy = if norm { zty * inv } else { by };
        let zz = if norm { ztz * inv } else { bz };
        // x = n × z (glam's cross).
        let xx = ny * zz - zy * nz;
        let xy = nz * zx - zz * nx;
        let xz = nx * zy - zx * ny;
        // depth = dot3(c′ − p, N).
        let depth =
            (s.point[0][l] - p.x) * nx + (s.point[1][l] - p.y) * ny + (s.point[2][l] - p.z) * nz;
        let tk = s.thickness[l].max(0.0);
        let t_m = if extend { tk.max(depth) } else { tk };
        let d_m = clamp_ordered(depth, 0.0, t_m);
        // view_angles: μ_V = clamp(u·n, −1, 1), ψ_V = atan2(u·x, u·z).
        o.mu_v[l] = clamp_ordered(u.x * nx + u.y * ny + u.z * nz, -1.0, 1.0);
        ux[l] = u.x * xx + u.y * xy + u.z * xz;
        uz[l] = u.x * zx + u.y * zy + u.z * zz;
        o.x[0][l] = xx;
        o.x[1][l] = xy;
        o.x[2][l] = xz;
        o.z[0][l] = zx;
        o.z[1][l] = zy;
        o.z[2][l] = zz;
        o.depth[l] = depth;
        o.d_tau[l] = d_m * kappa;
        o.t_tau[l] = t_m * kappa;
    }
    o.psi_v = atan2_lanes(&ux, &uz);
    o
}

/// `advance` per lane: the next collector, step and convergence.
#[derive(Clone, Copy, Debug, Default)]
struct AdvanceLanes {
    c: Vec3Lanes,
    sigma: Lanes,
    step: Lanes,
    t: Lanes,
    converged: u32,
}

/// `advance(slab, inp, can, p, sigma, prm, i)` per lane (steps 4–6).
#[inline(always)]
fn advance_lanes(
    point: &Vec3Lanes,
    normal: &Vec3Lanes,
    inp: &SlabInputsLanes,
    can: &[Canonical; LANES],
    p: Vec3,
    sigma: &Lanes,
    prm: &KernelParams,
) -> AdvanceLanes {
    let kappa = prm.kappa;
    let ik = 1.0 / kappa;
    let mut cx = [0.0f32; LANES];
    let mut cz = [0.0f32; LANES];
    let mut cs = [0.0f32; LANES];
    let mut ct = [0.0f32; LANES];
    for l in 0..LANES {
        cx[l] = can[l].cx;
        cz[l] = can[l].cz;
        cs[l] = can[l].sigma;
        ct[l] = can[l].t;
    }
    let mut o = AdvanceLanes::default();
    let mut conv = 0u32;
    for l in 0..LANES {
        let depth = inp.depth[l];
        let (px, py, pz) = (point[0][l], point[1][l], point[2][l]);
        // foot = p + N d_N; target = foot + (x c_x + z c_z)(1/κ).
        let fx = p.x + normal[0][l] * depth;
        let fy = p.y + normal[1][l] * depth;
        let fz = p.z + normal[2][l] * depth;
        let tx = fx + (inp.x[0][l] * cx[l] + inp.z[0][l] * cz[l]) * ik;
        let ty = fy + (inp.x[1][l] * cx[l] + inp.z[1][l] * cz[l]) * ik;
        let tz = fz + (inp.x[2][l] * cx[l] + inp.z[2][l] * cz[l]) * ik;
        // Step clamp ‖c_{i+1} − c′_i‖ < σ_i.
        let (dx, dy, dz) = (tx - px, ty - py, tz - pz);
        let len = (dx * dx + dy * dy + dz * dz).sqrt();
        let clip = len > sigma[l] && len > 0.0;
        let k = sigma[l] / len;
        let nx = if clip { px + dx * k } else { tx };
        let ny = if clip { py + dy * k } else { ty };
        let nz = if clip { pz + dz * k } else { tz };
        let sigma_next = (cs[l] / kappa).max(1.0 / kappa);
        let (ex, ey, ez) = (nx - px, ny - py, nz - pz);
        let step = (ex * ex + ey * ey + ez * ez).sqrt();
        o.c[0][l] = nx;
        o.c[1][l] = ny;
        o.c[2][l] = nz;
        o.sigma[l] = sigma_next;
        o.step[l] = step;
        o.t[l] = if ct[l].is_finite() {
            ct[l].max(0.0)
        } else {
            0.0
        };
        conv |= ((step < prm.tolerance * sigma_next) as u32) << l;
    }
    o.converged = conv;
    o
}

/// Writes the lanes in `mask` into their `CollectorResult`s (iteration `i`).
#[inline(always)]
fn store(
    res: &mut [CollectorResult; MS_GROUPS],
    a: &AdvanceLanes,
    inp: &SlabInputsLanes,
    mask: u32,
    i: u32,
) {
    for (l, r) in res.iter_mut().enumerate() {
        if mask & (1 << l) != 0 {
            *r = CollectorResult {
                t: a.t[l],
                iterations: i + 1,
                converged: a.converged & (1 << l) != 0,
                step: a.step[l],
                c: Vec3::new(a.c[0][l], a.c[1][l], a.c[2][l]),
                sigma: a.sigma[l],
                d_tau: inp.d_tau[l],
                t_tau: inp.t_tau[l],
            };
        }
    }
}

/// [`super::kernel::collector_search_groups`] for one concrete model type
/// (the raw table, inlined, or any model through the trait).
#[inline]
pub(crate) fn search_groups_lockstep<M: LaneModel + ?Sized>(
    model: &M,
    maps: &LightMaps,
    to_light: Vec3,
    p: Vec3,
    u: Vec3,
    prm: &KernelParams,
) -> [CollectorResult; MS_GROUPS] {
    let mut res = [CollectorResult::default(); MS_GROUPS];
    let sigma0 = prm.sigma0;
    // The shared first iteration (c₀ = p, σ₀ for every group): one scalar
    // slab query and one `lookup_all`, then each group's `advance`.
    let Some(slab) = maps.tangent_slab(p, sigma0) else {
        return res;
    };
    let inp = slab_inputs(&slab, to_light, p, u, prm.kappa, prm.extend_slab);
    let all = model.all(inp.mu_v, inp.psi_v, slab.mu_l, inp.d_tau, inp.t_tau);
    let can: [Canonical; MS_GROUPS] = std::array::from_fn(|g| all[g + 1]);
    let splat3 = |v: Vec3| [[v.x; LANES], [v.y; LANES], [v.z; LANES]];
    let (fx, _, fz) = inp.frame;
    let inp0 = SlabInputsLanes {
        x: splat3(fx),
        z: splat3(fz),
        depth: [inp.depth; LANES],
        mu_v: [inp.mu_v; LANES],
        psi_v: [inp.psi_v; LANES],
        d_tau: [inp.d_tau; LANES],
        t_tau: [inp.t_tau; LANES],
    };
    let a = advance_lanes(
        &splat3(slab.point),
        &splat3(slab.normal),
        &inp0,
        &can,
        p,
        &[sigma0; LANES],
        prm,
    );
    store(&mut res, &a, &inp0, 0xff, 0);
    let mut active = if prm.iterations > 1 {
        !a.converged & 0xff
    } else {
        0
    };
    let mut c = a.c;
    let mut sigma = a.sigma;
    for i in 1..prm.iterations.max(1) {
        if active == 0 {
            break;
        }
        // Step 2 for every active group: the tangent slabs; a group whose
        // light ray holds no cloud at its scale stops with its last result.
        let slab = maps.tangent_slab_lanes(&c, &sigma, active);
        active = slab.covered;
        if active == 0 {
            break;
        }
        let inp = slab_inputs_lanes(&slab, to_light, p, u, prm.kappa, prm.extend_slab);
        // Step 3: the canonical function, every active group at once.
        let args: [LookupArgs; MS_GROUPS] = std::array::from_fn(|g| {
            if active & (1 << g) == 0 {
                return LookupArgs::default();
            }
            LookupArgs {
                group: g + 1,
                mu_v: inp.mu_v[g],
                psi_v: inp.psi_v[g],
                mu_l: slab.mu_l[g],
                d_tau: inp.d_tau[g],
                t_tau: inp.t_tau[g],
            }
        });
        let can = model.lanes(&args, active);
        // Steps 4–6: the next collector, the step clamp, convergence.
        let a = advance_lanes(&slab.point, &slab.normal, &inp, &can, p, &sigma, prm);
        store(&mut res, &a, &inp, active, i);
        active &= !a.converged;
        for l in 0..LANES {
            let go = active & (1 << l) != 0;
            for k in 0..3 {
                c[k][l] = if go { a.c[k][l] } else { c[k][l] };
            }
            sigma[l] = if go { a.sigma[l] } else { sigma[l] };
        }
    }
    res
}
