//! The per-pixel kernel of the collector-area renderer (paper §6, §8, §8.1).
//!
//! Every function here is f32, allocation-free, and maps one-to-one onto a
//! shader function of the same name; `docs/algorithm.md` is the
//! specification, section by section of the paper.
//!
//! Conventions (all world space, metres, radians):
//! * `view_dir`: unit propagation direction of the eye ray (eye → scene).
//! * `to_light`: unit vector toward a directional light (sun, sky = +y,
//!   ground = −y). Scattering angle of single scattering:
//!   `cos θ = view_dir · to_light` (cos θ = 1: looking into the sun, forward).
//! * The canonical function receives `u = −view_dir`, the direction in
//!   which the radiance received at p travels (docs/transport.md §1).
//! * Optical depths = metres × κ, κ = N0 π r_e² (eq. 4), the extinction the
//!   shipped transport table's lengths are expressed in.

use glam::Vec3;

use crate::geometry::bvh::Ray;
use crate::geometry::CloudGeometry;
use crate::lightmaps::{LightMaps, TangentSlab};
use crate::optics::lut::RgbPhaseLut;
use crate::render::post::{aerial_perspective, AerialParams};
use crate::transport::{Canonical, CanonicalModel};

/// Number of multiple-scattering order groups (table groups 1..=8:
/// 2, 3-4, 5-6, 7-8, 9-12, 13-18, 19-30, 31+).
pub const MS_GROUPS: usize = 8;

/// Segments of the eye ray through a non-convex mesh (enter/exit pairs)
/// shaded before the ray is treated as leaving the cloud.
pub const MAX_SEGMENTS: usize = 4;

/// The march stops once the eye-ray transmittance falls below this.
pub const MIN_TRANSMITTANCE: f32 = 1e-4;

/// A directional light seen through its light maps.
pub struct Light<'a> {
    /// Depth maps built toward `to_light`.
    pub maps: &'a LightMaps,
    /// Unit vector toward the light.
    pub to_light: Vec3,
    /// Irradiance perpendicular to the beam, linear RGB.
    pub irradiance: Vec3,
    /// Whether single scattering is computed for this light. Only the first
    /// light (the sun) is ever single-scattered: the paper runs only the
    /// multiple-scattering algorithm for the sky and ground lights.
    pub single: bool,
}

/// A pinhole camera: pixel (x, y) (origin top left) maps to a ray.
#[derive(Clone, Copy, Debug)]
pub struct CameraRig {
    /// Eye position.
    pub origin: Vec3,
    /// Unit forward axis.
    pub forward: Vec3,
    /// Unit right axis.
    pub right: Vec3,
    /// Unit up axis (orthogonal to forward and right).
    pub up: Vec3,
    /// tan(fov_y / 2).
    pub tan_half_fov: f32,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl CameraRig {
    /// The rig of a camera at `position` looking at `look_at`; `None` when the
    /// axes are degenerate (look_at = position, or up parallel to the view).
    pub fn new(
        position: Vec3,
        look_at: Vec3,
        up: Vec3,
        fov_deg: f32,
        width: u32,
        height: u32,
    ) -> Option<CameraRig> {
        let forward = (look_at - position).normalize_or_zero();
        let right = forward.cross(up).normalize_or_zero();
        if forward == Vec3::ZERO || right == Vec3::ZERO || width == 0 || height == 0 {
            return None;
        }
        let up = right.cross(forward);
        Some(CameraRig {
            origin: position,
            forward,
            right,
            up,
            tan_half_fov: (fov_deg.to_radians() * 0.5).tan(),
            width,
            height,
        })
    }
}

/// Unit eye-ray direction through the centre of pixel (x, y): NDC
/// `sx = (2(x + ½)/W − 1)·aspect·tan(fov/2)`, `sy = (1 − 2(y + ½)/H)·tan(fov/2)`.
#[inline]
pub fn camera_ray(cam: &CameraRig, x: u32, y: u32) -> Vec3 {
    let aspect = cam.width as f32 / cam.height as f32;
    let sx = (2.0 * (x as f32 + 0.5) / cam.width as f32 - 1.0) * aspect * cam.tan_half_fov;
    let sy = (1.0 - 2.0 * (y as f32 + 0.5) / cam.height as f32) * cam.tan_half_fov;
    (cam.forward + cam.right * sx + cam.up * sy).normalize()
}

/// Constant inputs of the kernel (the shader's uniforms).
#[derive(Clone, Copy, Debug)]
pub struct KernelParams {
    /// κ of the homogeneous core (eq. 4), m⁻¹.
    pub kappa: f32,
    /// Surface iso-level ρ0.
    pub rho0: f32,
    /// Samples of the eye-ray march per segment.
    pub march_steps: u32,
    /// Cap on collector-search iterations.
    pub iterations: u32,
    /// Convergence tolerance (relative to σ).
    pub tolerance: f32,
    /// Initial collector size σ0, m.
    pub sigma0: f32,
    /// `render.slab_depth = "extend"`: a shading point deeper than the
    /// tangent slab is thick extends the slab (t = max(t_N, d_N)) instead of
    /// being clamped to its far face (d = t_N).
    pub extend_slab: bool,
    /// Single scattering on.
    pub single_scattering: bool,
    /// Multiple scattering (8 groups) on.
    pub multiple_scattering: bool,
    /// Aerial perspective, when on.
    pub aerial: Option<AerialParams>,
    /// Ground plane y = height with this albedo, when on.
    pub ground: Option<(f32, Vec3)>,
    /// Background (sky) radiance where the eye ray escapes.
    pub background: Vec3,
    /// The sky light's irradiance on the ground (for the ground's shading).
    pub sky_irradiance: Vec3,
    /// True when the eye lies inside the cloud mesh.
    pub camera_inside: bool,
    /// The group whose collector is written to the AOVs (0..8).
    pub aov_group: usize,
}

/// Result of one collector search (paper §6.1, figure 9).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CollectorResult {
    /// Canonical T of the final configuration (sr⁻¹ per unit irradiance).
    pub t: f32,
    /// Iterations performed (lookups).
    pub iterations: u32,
    /// True when ‖c_{i+1} − c′_i‖ < tolerance·σ_{i+1} before the cap.
    pub converged: bool,
    /// Last step ‖c_{i+1} − c′_i‖, m.
    pub step: f32,
    /// Final collector centre (world, on the last tangent slab's lit face).
    pub c: Vec3,
    /// Final collector size σ, m.
    pub sigma: f32,
    /// d of the final lookup, optical depths.
    pub d_tau: f32,
    /// t of the final lookup, optical depths.
    pub t_tau: f32,
}

/// Everything the kernel writes for one pixel (the AOVs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelOut {
    /// Final radiance (after aerial perspective and compositing).
    pub rgb: Vec3,
    /// Opacity of the cloud along the eye ray.
    pub alpha: f32,
    /// Single scattering (sun), before aerial perspective.
    pub single: Vec3,
    /// Each group's contribution (all lights), before aerial perspective.
    pub groups: [Vec3; MS_GROUPS],
    /// Sun's collector search per group.
    pub search: [CollectorResult; MS_GROUPS],
    /// True when multiple scattering was evaluated at this pixel.
    pub has_ms: bool,
    /// The multiple-scattering shading point p whose sun searches are in
    /// `search` (world, m; the last shaded segment's), when `has_ms`.
    pub ms_point: Vec3,
}

/// The kernel: scene resources plus uniforms.
pub struct Kernel<'a> {
    /// Mesh, BVH, hypertexture.
    pub cloud: &'a CloudGeometry,
    /// Canonical transport function (table or fit).
    pub model: &'a dyn CanonicalModel,
    /// RGB Mie phase function (full Mie) for single scattering.
    pub phase: &'a RgbPhaseLut,
    /// Sun first, then sky and ground when on.
    pub lights: &'a [Light<'a>],
    /// Camera.
    pub camera: CameraRig,
    /// Uniforms.
    pub params: KernelParams,
}

/// Cloud density ρ(p): the Hypertexture's when on, else 1 (homogeneous core).
#[inline]
pub fn density(cloud: &CloudGeometry, p: Vec3) -> f32 {
    match &cloud.hypertexture {
        Some(h) => h.density(p).clamp(0.0, 1.0),
        None => 1.0,
    }
}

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
            a: (len / delta).ln_1p(),
            len,
        }
    }

    #[inline]
    fn at(&self, u: f32) -> f32 {
        (self.delta * (u * self.a).exp_m1()).min(self.len)
    }
}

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
        kappa_rho * len * (-0.5 * (e0 + e1)).exp()
    } else if ade.is_finite() {
        kappa_rho * len * (-e0.min(e1)).exp() * (-(-ade).exp_m1()) / ade
    } else {
        // One exponent infinite (no light) or both (NaN difference): the
        // integral is at most κρΔ e^{−min}/|ΔE| → 0.
        0.0
    }
}

/// The slab frame of a tangent slab (docs/transport.md §1): `n` the lit
/// face's outward normal (+y), `z` the sun's azimuth in the tangent plane
/// (+z, toward the sun), `x = n × z`. When the light is along the normal
/// (no azimuth), `z` is any unit tangent (then T, c are azimuth-free).
#[inline]
pub fn slab_frame(normal: Vec3, to_light: Vec3) -> (Vec3, Vec3, Vec3) {
    let n = normal;
    let zt = to_light - n * to_light.dot(n);
    let z = if zt.length_squared() > 1e-10 {
        zt.normalize()
    } else {
        crate::lightmaps::frame::orthonormal_basis(n).0
    };
    let x = n.cross(z);
    (x, n, z)
}

/// The canonical inputs (μ_V, ψ_V) of a radiance direction `u` in a slab
/// frame: μ_V = u·n, ψ_V = atan2(u·x, u·z).
#[inline]
pub fn view_angles(u: Vec3, frame: (Vec3, Vec3, Vec3)) -> (f32, f32) {
    let (x, n, z) = frame;
    let mu_v = u.dot(n).clamp(-1.0, 1.0);
    let psi_v = atan2_f32(u.dot(x), u.dot(z));
    (mu_v, psi_v)
}

pub use super::lockstep::atan2_lanes;

/// Coefficients c0…c3 of [`atan2_f32`]'s odd polynomial on
/// |t| ≤ tan(π/8) (Cephes `atanf`, S. Moshier), as f32 literals.
pub const ATAN_COEFFS: [f32; 4] = [-0.333_329_5, 0.199_777_11, -0.138_776_85, 0.080_537_446];

/// `tan(π/8)` in f32, the reduction threshold of [`atan2_f32`].
const TAN_PI_8: f32 = 0.414_213_57;

/// `atan2(y, x)` in [−π, π], the kernel's (and a shader's) single-precision
/// two-argument arc tangent, with f32 add/multiply/divide/compare only, in
/// this order:
///
/// ```text
/// ax = abs(x); ay = abs(y); mx = max(ax, ay); mn = min(ax, ay);
/// big = mn > TAN_PI_8 * mx;                       // TAN_PI_8 = 0.414213568
/// num = big ? mn - mx : mn;  den = big ? mn + mx : mx;
/// t = (den > 0) ? num / den : 0;                  // |t| ≤ tan(π/8); x = y = 0: 0
/// z = t * t;
/// p = ((c3 * z + c2) * z + c1) * z + c0;
/// r = (big ? PI_4 : 0) + ((p * z) * t + t);       // atan(mn / mx)
/// if (ay > ax) r = PI_2 - r;
/// if (x < 0)   r = PI - r;
/// return (y < 0) ? -r : r;
/// ```
///
/// with `c` = [`ATAN_COEFFS`] and PI_4, PI_2, PI the f32 constants
/// (0.785398185, 1.57079637, 3.14159274). Error against the exact atan2 ≤
/// 5·10⁻⁷ rad (tests/kernel_math.rs). Signed zeros are not distinguished
/// (`atan2(−0, −1) = +π`, libm's −π): ψ_V = ±π are the same table column
/// and c_x is 0 there. Why not libm: `atan2f` differs between libm builds and
/// GPUs and was the largest libm cost of the search (one call per group and
/// iteration).
#[inline(always)]
pub fn atan2_f32(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let c = &ATAN_COEFFS;
    let (ax, ay) = (x.abs(), y.abs());
    let (mx, mn) = (ax.max(ay), ax.min(ay));
    let big = mn > TAN_PI_8 * mx;
    let (num, den) = if big { (mn - mx, mn + mx) } else { (mn, mx) };
    let t = if den > 0.0 { num / den } else { 0.0 };
    let z = t * t;
    let p = ((c[3] * z + c[2]) * z + c[1]) * z + c[0];
    let mut r = if big { FRAC_PI_4 } else { 0.0 } + ((p * z) * t + t);
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 {
        -r
    } else {
        r
    }
}

/// World position of a canonical collector (c_x, c_z) in optical depths,
/// relative to `foot` (the foot of p on the lit face): foot + (c_x x + c_z z)/κ.
#[inline]
pub fn collector_world(
    foot: Vec3,
    cx: f32,
    cz: f32,
    frame: (Vec3, Vec3, Vec3),
    kappa: f32,
) -> Vec3 {
    let (x, _, z) = frame;
    foot + (x * cx + z * cz) * (1.0 / kappa)
}

/// The fixed-point collector search of §6.1 / figure 9 for one group and one
/// light, at the shading point `p` with radiance direction `u = −view_dir`.
#[inline]
pub fn collector_search(
    model: &dyn CanonicalModel,
    maps: &LightMaps,
    to_light: Vec3,
    group: usize,
    p: Vec3,
    u: Vec3,
    prm: &KernelParams,
) -> CollectorResult {
    collector_search_traced(model, maps, to_light, group, p, u, prm, |_| {})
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

/// [`collector_search`] with an observer called once per iteration, in order.
/// The observer sees the same f32 values the kernel computes; with a no-op
/// observer this *is* `collector_search` (same code, same bits).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn collector_search_traced<F: FnMut(&SearchStep)>(
    model: &dyn CanonicalModel,
    maps: &LightMaps,
    to_light: Vec3,
    group: usize,
    p: Vec3,
    u: Vec3,
    prm: &KernelParams,
    observe: F,
) -> CollectorResult {
    let start = SearchStart {
        iteration: 0,
        c: p,
        sigma: prm.sigma0,
        out: CollectorResult::default(),
    };
    continue_search(model, maps, to_light, group, p, u, prm, start, observe)
}

/// Where a collector search (re)starts: iteration index, c_i, σ_i and the
/// result so far (returned unchanged when the first slab query finds no cloud).
#[derive(Clone, Copy, Debug)]
struct SearchStart {
    iteration: u32,
    c: Vec3,
    sigma: f32,
    out: CollectorResult,
}

/// The canonical inputs of one tangent slab (steps 2–3 of the search).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct SlabInputs {
    pub(super) frame: (Vec3, Vec3, Vec3),
    /// d_N = (c′ − p)·N, m (unclamped: the foot of p on the lit face uses it).
    pub(super) depth: f32,
    pub(super) mu_v: f32,
    pub(super) psi_v: f32,
    pub(super) d_tau: f32,
    pub(super) t_tau: f32,
}

#[inline]
pub(super) fn slab_inputs(
    slab: &TangentSlab,
    to_light: Vec3,
    p: Vec3,
    u: Vec3,
    kappa: f32,
    extend: bool,
) -> SlabInputs {
    let frame = slab_frame(slab.normal, to_light);
    let depth = slab.depth(p);
    let t_m = if extend {
        slab.thickness.max(0.0).max(depth)
    } else {
        slab.thickness.max(0.0)
    };
    let d_m = depth.clamp(0.0, t_m);
    let (mu_v, psi_v) = view_angles(u, frame);
    SlabInputs {
        frame,
        depth,
        mu_v,
        psi_v,
        d_tau: d_m * kappa,
        t_tau: t_m * kappa,
    }
}

/// Steps 4–6 of the search: the next collector from the canonical output
/// `can` at the slab, the step clamp, and the convergence test.
#[inline]
fn advance(
    slab: &TangentSlab,
    inp: &SlabInputs,
    can: &Canonical,
    p: Vec3,
    sigma: f32,
    prm: &KernelParams,
    i: u32,
) -> CollectorResult {
    let kappa = prm.kappa;
    let foot = p + slab.normal * inp.depth;
    let target = collector_world(foot, can.cx, can.cz, inp.frame, kappa);
    // Step clamp ‖c_{i+1} − c′_i‖ < σ_i.
    let delta = target - slab.point;
    let len = delta.length();
    let c_next = if len > sigma && len > 0.0 {
        slab.point + delta * (sigma / len)
    } else {
        target
    };
    let sigma_next = (can.sigma / kappa).max(1.0 / kappa);
    let step = (c_next - slab.point).length();
    CollectorResult {
        t: if can.t.is_finite() {
            can.t.max(0.0)
        } else {
            0.0
        },
        iterations: i + 1,
        converged: step < prm.tolerance * sigma_next,
        step,
        c: c_next,
        sigma: sigma_next,
        d_tau: inp.d_tau,
        t_tau: inp.t_tau,
    }
}

/// The search loop from `start` to convergence or the cap.
#[allow(clippy::too_many_arguments)]
#[inline]
fn continue_search<F: FnMut(&SearchStep)>(
    model: &dyn CanonicalModel,
    maps: &LightMaps,
    to_light: Vec3,
    group: usize,
    p: Vec3,
    u: Vec3,
    prm: &KernelParams,
    start: SearchStart,
    mut observe: F,
) -> CollectorResult {
    let mut c = start.c;
    let mut sigma = start.sigma;
    let mut out = start.out;
    for i in start.iteration..prm.iterations.max(1) {
        // Step 2: project c along the light onto the surface filtered at σ.
        let Some(slab) = maps.tangent_slab(c, sigma) else {
            // No cloud on the light ray at this scale: keep the last result.
            break;
        };
        let inp = slab_inputs(&slab, to_light, p, u, prm.kappa, prm.extend_slab);
        // Step 3: the canonical function.
        let can = model.lookup(
            group + 1,
            inp.mu_v,
            inp.psi_v,
            slab.mu_l,
            inp.d_tau,
            inp.t_tau,
        );
        out = advance(&slab, &inp, &can, p, sigma, prm, i);
        observe(&SearchStep {
            iteration: i,
            c_in: c,
            sigma_in: sigma,
            result: out,
        });
        if out.converged {
            break;
        }
        c = out.c;
        sigma = out.sigma;
    }
    out
}

/// The 8 groups' collector searches of one light at `p`, bit-identical to
/// calling [`collector_search`] for each group: the first iteration starts
/// from the same c₀ = p and σ₀ for every group, so its tangent slab and its
/// table addressing are computed once (one `lookup_all`), and each group
/// continues from its own c₁, σ₁.
///
/// The groups then run in lockstep (iteration i of every still-active group
/// before iteration i + 1 of any): first the 8 tangent-slab queries, then the
/// 8 table lookups. Each group performs exactly the f32 operations of its
/// own [`collector_search`], in the same order (the groups never mix), so the
/// bits are those of the scalar search; the interleaving lets the processor
/// overlap the independent texture and table reads of different groups
/// instead of waiting on one group's dependent chain. The iteration body
/// is struct of arrays (`src/render/lockstep.rs`, `src/lightmaps/lanes.rs`):
/// each stage one loop over the 8 lanes, vectorised, same bits per lane.
#[inline]
pub fn collector_search_groups(
    model: &dyn CanonicalModel,
    maps: &LightMaps,
    to_light: Vec3,
    p: Vec3,
    u: Vec3,
    prm: &KernelParams,
) -> [CollectorResult; MS_GROUPS] {
    // The raw table gets a monomorphised search (its lookups inlined and
    // blended lane-interleaved); any other model goes through the trait
    // object one lane at a time. Same operations per lane, same bits.
    match model.as_table() {
        Some(t) => super::lockstep::search_groups_lockstep(t, maps, to_light, p, u, prm),
        None => super::lockstep::search_groups_lockstep(model, maps, to_light, p, u, prm),
    }
}

/// Ground plane shading: Lambert `albedo/π · (E_sun max(0, s_y) T_cloud + E_sky)`,
/// with the cloud's shadow as the conservative two-stream diffuse
/// transmission `1/(1 + ¾(1 − g)τ)` of the thickness the sun's maps give
/// (g = 0.86, the default cloud's asymmetry) — an approximation outside the paper.
pub fn shade_ground(k: &Kernel, p: Vec3, albedo: Vec3) -> Vec3 {
    let mut e = k.params.sky_irradiance;
    if let Some(sun) = k.lights.first() {
        let cos = sun.to_light.y.max(0.0);
        let s = sun.maps.surface(p, 0.0);
        let tr = if s.covered() && sun.maps.frame().to_light(p).z > s.z_min {
            let tau = k.params.kappa * s.thickness() * cos;
            1.0 / (1.0 + 0.75 * (1.0 - 0.86) * tau)
        } else {
            1.0
        };
        e += sun.irradiance * cos * tr;
    }
    albedo * e * std::f32::consts::FRAC_1_PI
}

/// One enter/exit segment [t0, t1] of the eye ray through the mesh: eqs. 1, 2
/// marched with exponentially spaced samples, then the multiple-scattering
/// point p and the 8 collector searches per light. Accumulates radiance into
/// `out` weighted by the incoming eye transmittance `*trans`, updates it.
pub fn shade_segment(
    k: &Kernel,
    o: Vec3,
    dir: Vec3,
    t0: f32,
    t1: f32,
    trans: &mut f32,
    out: &mut PixelOut,
) {
    let prm = &k.params;
    let kappa = prm.kappa;
    let len = (t1 - t0).max(0.0);
    let n = prm.march_steps.max(1);
    let sun = k.lights.first().filter(|s| s.single);
    let phase = sun.map(|s| k.phase.eval_cos(dir.dot(s.to_light)));
    let mut tau = 0.0f32; // eye optical depth from the segment entry
    let mut x_prev = 0.0f32;
    let mut l_prev = match sun {
        Some(s) if prm.single_scattering => s.maps.sun_distance(o + dir * t0),
        _ => 0.0,
    };
    // ρ along the march with one noise-cell cache per segment: consecutive
    // samples (steps of a few metres, lattice cells of 12.5–100 m) re-read
    // their cells' gradients. Same bits as `density` (the cache only skips
    // the hash chain: `Hypertexture::density_cached`).
    let mut cells = crate::geometry::noise::FbmCache::default();
    let mut dens = |p: Vec3| -> f32 {
        match &k.cloud.hypertexture {
            Some(h) => h.density_cached(p, &mut cells).clamp(0.0, 1.0),
            None => 1.0,
        }
    };
    let mut rho_prev = dens(o + dir * t0);
    // Shading point: first point with ρ ≥ ρ0, else the densest point.
    let mut p_found: Option<Vec3> = None;
    let mut best = (o + dir * t0, rho_prev);
    if rho_prev >= prm.rho0 {
        p_found = Some(o + dir * t0);
    }
    let mut single = 0.0f32;
    let scale = MarchScale::new(len, kappa);
    // Below this optical depth the cut-off test `trans·e^{−τ} < MIN` cannot
    // fire, so its exp is skipped: ln(trans/MIN) − 10⁻³ in f64 leaves a
    // factor e^{10⁻³} over MIN, far above the ≤ 1.5 ULP f32 rounding of
    // expf and of the product. NaN (never here) skips nothing.
    let tau_safe = ((*trans as f64 / MIN_TRANSMITTANCE as f64).ln() - 1e-3) as f32;
    let tau_safe = if tau_safe.is_nan() {
        f32::NEG_INFINITY
    } else {
        tau_safe
    };
    for i in 1..=n {
        let x = scale.at(i as f32 / n as f32);
        let dx = x - x_prev;
        let pm = o + dir * (t0 + 0.5 * (x + x_prev));
        let pe = o + dir * (t0 + x);
        let rho = dens(pm);
        let dtau = kappa * rho * dx;
        if p_found.is_none() {
            // ρ at the step's end is needed only while p is being searched.
            let rho_end = dens(pe);
            if rho_end >= prm.rho0 {
                // Linear interpolation of ρ between the two samples.
                let f = if rho_end > rho_prev {
                    ((prm.rho0 - rho_prev) / (rho_end - rho_prev)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                let xs = x_prev + f * dx;
                p_found = Some(o + dir * (t0 + xs));
            } else if rho_end > best.1 {
                best = (pe, rho_end);
            }
            rho_prev = rho_end;
        }
        if prm.single_scattering {
            if let Some(s) = sun {
                let l = s.maps.sun_distance(pe);
                let e0 = tau + kappa * l_prev;
                let e1 = tau + dtau + kappa * l;
                single += segment_inscatter(kappa * rho, dx, e0, e1);
                l_prev = l;
            }
        }
        tau += dtau;
        x_prev = x;
        if (tau > tau_safe || tau.is_nan()) && *trans * (-tau).exp() < MIN_TRANSMITTANCE {
            break;
        }
    }
    let w_in = *trans;
    if let (Some(s), Some(ph)) = (sun, phase) {
        let ss = Vec3::from(ph) * s.irradiance * (single * w_in);
        out.single += ss;
    }
    if prm.multiple_scattering {
        // p: the first point with ρ ≥ ρ0, else the densest sample; the
        // group radiance is weighted by the segment's opacity (the shader's
        // output blended over what lies behind, as the paper's deferred pass).
        let p = p_found.unwrap_or(best.0);
        let u = -dir;
        let w = w_in * (-(-tau).exp_m1());
        if w > 0.0 {
            out.has_ms = true;
            out.ms_point = p;
            for (li, light) in k.lights.iter().enumerate() {
                let rs = collector_search_groups(k.model, light.maps, light.to_light, p, u, prm);
                for (g, r) in rs.iter().enumerate() {
                    out.groups[g] += light.irradiance * (r.t * w);
                    if li == 0 {
                        out.search[g] = *r;
                    }
                }
            }
        }
    }
    *trans *= (-tau).exp();
}

/// The whole pixel: eye ray, ground plane first, cloud segments, aerial
/// perspective, composite over the background.
pub fn shade_pixel(k: &Kernel, x: u32, y: u32) -> PixelOut {
    let prm = &k.params;
    let o = k.camera.origin;
    let dir = camera_ray(&k.camera, x, y);
    let mut out = PixelOut::default();
    let t_ground = match prm.ground {
        Some((h, _)) if dir.y != 0.0 => {
            let t = (h - o.y) / dir.y;
            if t > 0.0 {
                t
            } else {
                f32::INFINITY
            }
        }
        _ => f32::INFINITY,
    };
    let mut trans = 1.0f32;
    let mut t_first = f32::INFINITY;
    let mut t = 0.0f32;
    let mut inside = prm.camera_inside;
    for _ in 0..MAX_SEGMENTS {
        let t_in = if inside {
            t
        } else {
            let ray = Ray::new(o + dir * t, dir);
            match k.cloud.bvh.closest_hit(&ray, f32::INFINITY) {
                Some(h) => t + h.t,
                None => break,
            }
        };
        if t_in >= t_ground {
            break;
        }
        let eps = 1e-2 + 1e-5 * t_in;
        let ray = Ray::new(o + dir * (t_in + eps), dir);
        let t_out = match k.cloud.bvh.closest_hit(&ray, f32::INFINITY) {
            Some(h) => (t_in + eps + h.t).min(t_ground),
            None => (t_in + eps).min(t_ground),
        };
        t_first = t_first.min(t_in);
        shade_segment(k, o, dir, t_in, t_out, &mut trans, &mut out);
        if trans < MIN_TRANSMITTANCE {
            break;
        }
        t = t_out + eps;
        inside = false;
    }
    out.alpha = 1.0 - trans;
    let cloud: Vec3 = out.single + out.groups.iter().copied().sum::<Vec3>();
    let (to_sun, e_sun) = k
        .lights
        .first()
        .map_or((Vec3::Y, Vec3::ZERO), |s| (s.to_light, s.irradiance));
    let aerial = |l: Vec3, dist: f32, a: f32| -> Vec3 {
        match &prm.aerial {
            Some(ap) => {
                let lin = aerial_perspective(Vec3::ZERO, dist, dir, to_sun, e_sun, ap);
                let fex = aerial_perspective(Vec3::ONE, dist, dir, to_sun, e_sun, ap) - lin;
                l * fex + lin * a
            }
            None => l,
        }
    };
    let behind = match prm.ground {
        Some((_, albedo)) if t_ground.is_finite() => {
            aerial(shade_ground(k, o + dir * t_ground, albedo), t_ground, 1.0)
        }
        _ => prm.background,
    };
    let front = if t_first.is_finite() {
        aerial(cloud, t_first, out.alpha)
    } else {
        Vec3::ZERO
    };
    let rgb = front + behind * trans;
    out.rgb = if rgb.is_finite() {
        rgb.max(Vec3::ZERO)
    } else {
        Vec3::ZERO
    };
    out
}
