//! §6.2–6.3 The eye-ray march of one segment through the cloud: the
//! exponentially spaced samples, the opacity (eq. 2) and single scattering
//! (eq. 1) integrated step by step, then the shading point p (§6.1) and the
//! collector searches of every light.

use glam::Vec3;

use super::collector::collector_search_groups_masked;
use super::shading_point::{ShadingPoint, StepDepth};
use super::{
    CollectorResult, Kernel, KernelParams, PixelOut, MAX_LIGHTS, MIN_TRANSMITTANCE, MS_GROUPS,
};
use crate::lightmaps::{LightMaps, OpticalDepthMap};
use crate::shader::math::{exp_f32, exp_lanes, exp_m1_f32, exp_m1_lanes, ln_1p_f32, ln_f32};
use crate::shader::{Lane, Lanes};

/// Exponentially spaced march abscissa: `x(u) = δ (e^{u ln(1 + L/δ)} − 1)`,
/// u = k/N, δ = 1/κ (one mean free path): x(0) = 0, x(1) = L, steps grow
/// geometrically from ≈ δ ln(1 + L/δ)/N at the entry.
#[inline]
pub fn march_abscissa(u: f32, len: f32, kappa: f32) -> f32 {
    MarchScale::new(len, kappa).at(u)
}

/// The u-independent part of [`march_abscissa`] (δ and ln(1 + L/δ)), computed
/// once per segment; `at(u)` is `march_abscissa(u, len, kappa)` bit for bit.
#[derive(Clone, Copy, Debug)]
struct MarchScale {
    delta: f32,
    a: f32,
    len: f32,
}

impl MarchScale {
    #[inline]
    fn new(len: f32, kappa: f32) -> MarchScale {
        let delta = 1.0 / kappa.max(1e-12);
        MarchScale {
            delta,
            a: ln_1p_f32(len / delta),
            len,
        }
    }

    #[inline]
    fn at(&self, u: f32) -> f32 {
        (self.delta * exp_m1_f32(u * self.a)).min(self.len)
    }
}

/// Eq. 1, single scattering of one march step:
/// ∫₀^Δ κρ e^{−(E0 + (E1 − E0) s/Δ)} ds for a segment whose attenuation
/// exponent E goes linearly from `e0` to `e1`: κρΔ (e^{−E0} − e^{−E1})/(E1 − E0),
/// κρΔ e^{−(E0+E1)/2} when |E1 − E0| < 10⁻⁴ (the heterogeneous
/// generalisation of eq. 1). Evaluated in the symmetric form
/// κρΔ e^{−min(E0,E1)} (1 − e^{−|ΔE|})/|ΔE|, which never forms 0·∞: a
/// falling exponent (a thick cloud seen from its dark side, E0 ≫ E1) stays
/// finite and within [0, κρΔ e^{−min(E0,E1)}].
#[inline]
pub fn segment_inscatter(kappa_rho: f32, len: f32, e0: f32, e1: f32) -> f32 {
    let ade = (e1 - e0).abs();
    if ade < 1e-4 {
        kappa_rho * len * exp_f32(-0.5 * (e0 + e1))
    } else if ade.is_finite() {
        kappa_rho * len * exp_f32(-e0.min(e1)) * (-exp_m1_f32(-ade)) / ade
    } else {
        // One exponent infinite (no light) or both (NaN difference): the
        // integral is at most κρΔ e^{−min}/|ΔE| → 0.
        0.0
    }
}

/// [`segment_inscatter`] per lane (one attenuation exponent pair per lane,
/// the same κρ and Δ): the same operations in the same order, the branches
/// as selects, so every lane is `segment_inscatter` of its inputs bit for
/// bit (tests/kernel_math.rs). The truncated order 1 integrates its three
/// channels and the physical medium as the 4 lanes of one step.
#[inline(always)]
pub fn segment_inscatter_lanes<L: Lane>(kappa_rho: f32, len: f32, e0: L, e1: L) -> L {
    let ade = (e1 - e0).abs();
    let small = ade.lt(L::splat(1e-4));
    let arg = L::select(small, -((e0 + e1) * 0.5), -e0.min(e1));
    let kl = L::splat(kappa_rho * len);
    let near = kl * exp_lanes(arg);
    let far = near * (-exp_m1_lanes(-ade)) / ade;
    L::select(small, near, L::select(ade.is_finite(), far, L::splat(0.0)))
}

/// Eq. 2, the opacity integral of one march step for a heterogeneous
/// density: the step's optical depth `dτ = κρΔx` (ρ at the step's
/// midpoint), accumulated along the segment into τ; the eye transmittance
/// is `e^{−τ}` and the segment's opacity [`segment_opacity`].
#[inline(always)]
pub fn step_optical_depth(kappa: f32, rho: f32, dx: f32) -> f32 {
    kappa * rho * dx
}

/// The opacity of a segment of optical depth τ, `α_s = 1 − e^{−τ}`
/// (evaluated as `−exp_m1_f32(−τ)`).
#[inline(always)]
pub fn segment_opacity(tau: f32) -> f32 {
    -exp_m1_f32(-tau)
}

/// The optical depth below which the march's cut-off test
/// `trans · exp_f32(−τ) < MIN_TRANSMITTANCE` cannot fire, so that its exp
/// is skipped: `τ_safe = ln_f32(trans / MIN) − 10⁻³` for `trans / MIN ≥ 1`,
/// −∞ otherwise (NaN included: then every step is tested).
///
/// Why the skip never changes the result: for τ ≤ τ_safe the exact
/// `trans·e^{−τ}` (`trans ≤ 1`, so `trans / MIN ≤ 10⁴`) is at least
/// `MIN · e^{10⁻³ − ε}`, where ε ≤ 3·10⁻⁶ covers the rounding of the
/// quotient (½ ULP), `ln_f32`'s error (2·10⁻⁷ + 2 ULP of a value ≤ 9.22)
/// and that of the subtraction; the computed product is within
/// 2 ULP (`exp_f32` ≤ 1 ULP, the product ½ ULP, relative ≤ 2.4·10⁻⁷) of
/// it, far inside the factor `e^{10⁻³}` ≈ 1 + 10⁻³. `exp_f32` is monotone,
/// so every τ ≤ τ_safe then passes the test (tests/kernel_math.rs sweeps it).
#[inline]
pub fn cutoff_safe_depth(trans: f32) -> f32 {
    let ratio = trans / MIN_TRANSMITTANCE;
    if ratio >= 1.0 {
        ln_f32(ratio) - 1e-3
    } else {
        f32::NEG_INFINITY
    }
}

/// One single-scattered light's state along a segment's march.
#[derive(Clone, Copy)]
struct SingleLight<'a> {
    maps: &'a LightMaps,
    tau: Option<&'a OpticalDepthMap>,
    irradiance: Vec3,
    /// p(θ) per channel for this light and the view direction.
    phase: [f32; 3],
    /// The view lies inside the light's forward cone (truncated order 1).
    in_cone: bool,
    /// Optical depth toward the light at the previous march sample
    /// (κ l, or the optical-depth map's τ).
    l_prev: f32,
    /// ∫ of the physical medium (eq. 1; with the truncated rule only inside
    /// the cone).
    single: f32,
    /// ∫ of the truncated medium per channel (truncated rule).
    single_t: [f32; 3],
}

impl SingleLight<'_> {
    /// The optical depth from the light to `p`: κ · l(p) from the depth
    /// maps, or the optical-depth map's τ(p).
    #[inline]
    fn light_depth(&self, p: Vec3, kappa: f32) -> f32 {
        match self.tau {
            Some(m) => m.optical_depth(p),
            None => kappa * self.maps.sun_distance(p),
        }
    }
}

/// One enter/exit segment [t0, t1] of the eye ray through the mesh: eqs. 1, 2
/// marched with exponentially spaced samples, then the multiple-scattering
/// point p. Accumulates single scattering into `out` weighted by the
/// incoming eye transmittance `*trans`, updates it, and returns the
/// segment's multiple-scattering request (its 8 collector searches per
/// light: [`shade_ms`]) when multiple scattering is on and the segment's
/// weight is positive.
pub fn shade_segment(
    k: &Kernel,
    o: Vec3,
    dir: Vec3,
    t0: f32,
    t1: f32,
    trans: &mut f32,
    out: &mut PixelOut,
) -> Option<MsRequest> {
    let prm = &k.params;
    let kappa = prm.kappa;
    let len = (t1 - t0).max(0.0);
    let n = prm.march_steps.max(1);
    // The single-scattered lights (the sun first, then the sky and ground
    // lights with `render.order1_lights = "all"`), each with its own phase,
    // forward cone and light-map distance.
    let split = prm.order1;
    let mut ss: [Option<SingleLight>; MAX_LIGHTS] = [None; MAX_LIGHTS];
    for (slot, light) in ss.iter_mut().zip(k.lights.iter().filter(|l| l.single)) {
        let c = dir.dot(light.to_light);
        *slot = Some(SingleLight {
            maps: light.maps,
            tau: light.tau,
            irradiance: light.irradiance,
            phase: k.phase.eval_cos(c),
            // `render.order1 = "truncated"`: the per-channel scaled
            // integrals, and the physical one only where the view lies
            // inside the forward cone.
            in_cone: split.is_some_and(|o| c > o.cos_cone),
            l_prev: 0.0,
            single: 0.0,
            single_t: [0.0; 3],
        });
    }
    for s in ss.iter_mut().flatten() {
        s.l_prev = if prm.single_scattering {
            s.light_depth(o + dir * t0, kappa)
        } else {
            0.0
        };
    }
    let mut tau = 0.0f32; // eye optical depth from the segment entry
    let mut x_prev = 0.0f32;
    // ρ along the march with one noise-cell cache per segment: consecutive
    // samples (steps of a few metres, lattice cells of 12.5–100 m) re-read
    // their cells' gradients. Same bits as `Hypertexture::density` (the
    // cache only skips the hash chain: `Hypertexture::density_cached`).
    let mut cells = crate::geometry::noise::FbmCache::default();
    let mut dens = |p: Vec3| -> f32 {
        match k.cloud.hypertexture() {
            Some(h) => h.density_cached(p, &mut cells).clamp(0.0, 1.0),
            None => 1.0,
        }
    };
    // §6.1: the shading point, searched along the march.
    let mut sp = ShadingPoint::start(
        o + dir * t0,
        dens(o + dir * t0),
        prm.rho0,
        prm.shading_depth,
    );
    let scale = MarchScale::new(len, kappa);
    let tau_safe = cutoff_safe_depth(*trans);
    for i in 1..=n {
        let x = scale.at(i as f32 / n as f32);
        let dx = x - x_prev;
        let pm = o + dir * (t0 + 0.5 * (x + x_prev));
        let pe = o + dir * (t0 + x);
        let rho = dens(pm);
        let dtau = step_optical_depth(kappa, rho, dx);
        let depth = StepDepth { tau, dtau };
        if sp.searching(tau) {
            sp.step(dens(pe), pe, x_prev, dx, depth, |xs| o + dir * (t0 + xs));
        }
        sp.record_depth(x_prev, dx, depth);
        if prm.single_scattering {
            for s in ss.iter_mut().flatten() {
                let l = s.light_depth(pe, kappa);
                let e0 = tau + s.l_prev;
                let e1 = tau + dtau + l;
                match split {
                    None => s.single += segment_inscatter(kappa * rho, dx, e0, e1),
                    Some(o) => {
                        // the three channels' truncated integrals and the
                        // physical one as 4 lanes (the last used in the cone)
                        let [a0, a1, a2] = o.scale;
                        let v = segment_inscatter_lanes(
                            kappa * rho,
                            dx,
                            Lanes([a0 * e0, a1 * e0, a2 * e0, e0]),
                            Lanes([a0 * e1, a1 * e1, a2 * e1, e1]),
                        );
                        for (c, st) in s.single_t.iter_mut().enumerate() {
                            *st += v.0[c];
                        }
                        if s.in_cone {
                            s.single += v.0[3];
                        }
                    }
                }
                s.l_prev = l;
            }
        }
        tau += dtau;
        x_prev = x;
        if (tau > tau_safe || tau.is_nan()) && *trans * exp_f32(-tau) < MIN_TRANSMITTANCE {
            break;
        }
    }
    let w_in = *trans;
    for s in ss.iter().flatten() {
        let e = s.irradiance;
        let ph = Vec3::from(s.phase);
        out.single += match split {
            None => ph * e * (s.single * w_in),
            Some(o) => {
                // outside the cone p(θ)·S_c; inside p_cone·S_c + (p(θ) − p_cone)·S
                let (pt, pf) = if s.in_cone {
                    let pc = Vec3::from(o.p_cone);
                    (pc, ph - pc)
                } else {
                    (ph, Vec3::ZERO)
                };
                (pt * Vec3::from(s.single_t) + pf * s.single) * e * w_in
            }
        };
    }
    *trans *= exp_f32(-tau);
    // p: the first point with ρ ≥ ρ0, else the densest sample; the group
    // radiance is weighted by the segment's opacity (the shader's output
    // blended over what lies behind, as the paper's deferred pass).
    let w = w_in * segment_opacity(tau);
    (prm.multiple_scattering && w > 0.0).then(|| MsRequest {
        p: sp.point(tau, x_prev, |xs| o + dir * (t0 + xs)),
        w,
    })
}

/// A segment's multiple-scattering evaluation, as [`shade_segment`] leaves
/// it to its caller: the shading point `p` and the weight `w` (the eye
/// transmittance into the segment times its opacity) of the group radiance.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MsRequest {
    /// The shading point p (world, m).
    pub p: Vec3,
    /// The weight of the segment's group radiance, > 0.
    pub w: f32,
}

/// The 8 collector searches per light at a segment's shading point (§6.1):
/// adds `E · (T · w)` per light and group to `out.groups` (lights in
/// order), writes the sun's searches to `out.search`; with `unweighted`,
/// also adds `E · T` per light there (the group radiance per unit weight).
pub fn shade_ms(
    k: &Kernel,
    req: &MsRequest,
    dir: Vec3,
    out: &mut PixelOut,
    unweighted: Option<&mut [[Vec3; MS_GROUPS]; MAX_LIGHTS]>,
) {
    shade_ms_blend(k, req, dir, out, unweighted, |_| {
        (u32::MAX, [Vec3::ZERO; MS_GROUPS])
    });
}

/// [`shade_ms`] with some transports given instead of searched
/// (`render.ms_stride`): `given(l)` returns light l's mask of the groups to
/// search and, for the others, their radiance per unit weight, added as
/// `unit · w` (and counted in `out.interpolated`). A light with no group to
/// search runs no search; the searched groups' lanes are those of the full
/// search, bit for bit.
pub fn shade_ms_blend(
    k: &Kernel,
    req: &MsRequest,
    dir: Vec3,
    out: &mut PixelOut,
    mut unweighted: Option<&mut [[Vec3; MS_GROUPS]; MAX_LIGHTS]>,
    mut given: impl FnMut(usize) -> (u32, [Vec3; MS_GROUPS]),
) {
    let prm = &k.params;
    let (p, w) = (req.p, req.w);
    let u = -dir;
    out.has_ms = true;
    out.ms_point = p;
    for (li, light) in k.lights.iter().enumerate() {
        let (search, unit) = given(li);
        // each light's own cap (`render.diffuse_iterations` for the sky
        // and ground lights)
        let lprm = KernelParams {
            iterations: light.iterations,
            ..*prm
        };
        let rs = if search & ((1 << MS_GROUPS) - 1) != 0 {
            collector_search_groups_masked(k.model, light.maps, light.to_light, p, u, &lprm, search)
        } else {
            [CollectorResult::default(); MS_GROUPS]
        };
        for (g, r) in rs.iter().enumerate() {
            if search & (1 << g) == 0 {
                out.groups[g] += unit[g] * w;
                out.interpolated[g] += 1;
                continue;
            }
            // `render.model = "finite"`: T times the share of the
            // collector on the cloud (the paper's bits otherwise).
            let t = match light.coverage {
                Some(sat) if r.t > 0.0 => r.t * sat.lateral_coverage(r.c, r.sigma),
                _ => r.t,
            };
            out.groups[g] += light.irradiance * (t * w);
            if let Some(acc) = unweighted.as_deref_mut() {
                acc[li][g] += light.irradiance * t;
            }
            if li == 0 {
                out.search[g] = *r;
            }
        }
    }
}
