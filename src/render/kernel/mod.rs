//! The per-pixel kernel of the collector-area renderer (paper §6, §8, §8.1),
//! one file per section of the specification, `docs/algorithm.md`:
//!
//! | section | file | functions |
//! |---|---|---|
//! | §8.1 Pixel | [`pixel`] | `camera_ray`, `ground_distance`, `eye_segments`, `shade_pixel`, `shade_pixel_with` |
//! | §6.2–6.3 Eye-ray march | [`march`] | `shade_segment`, `shade_ms`, `march_abscissa`, `segment_inscatter` (eq. 1), `step_optical_depth` (eq. 2), `segment_opacity` |
//! | §6.1 The shading point p | [`shading_point`] | `ShadingPoint` |
//! | §6.1 / figure 9 Collector search | [`collector`] | `collector_search`, `collector_search_groups`, `slab_frame`, `view_angles`, `collector_world` |
//! | Sky and ground lights, ground | [`lights`] | `Light`, `shade_ground` |
//!
//! (aerial perspective and tone mapping: [`super::post`]; the f32 shader
//! math every section uses: [`crate::shader`].) Every function is f32 and
//! allocation-free, and maps one-to-one onto a shader function of the same
//! name.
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

use crate::geometry::CloudGeometry;
use crate::optics::lut::RgbPhaseLut;
use crate::render::post::AerialParams;
use crate::transport::CanonicalModel;

pub mod collector;
pub mod lights;
pub mod march;
pub mod pixel;
pub mod shading_point;

pub use crate::shader::math::{atan2_f32, ATAN_COEFFS};
pub use collector::{
    collector_search, collector_search_groups, collector_search_groups_masked,
    collector_search_traced, collector_world, slab_frame, view_angles, SearchStep,
};
pub use lights::{shade_ground, Light};
pub use march::{
    cutoff_safe_depth, march_abscissa, segment_inscatter, segment_opacity, shade_ms,
    shade_ms_blend, shade_segment, step_optical_depth, MsRequest,
};
pub use pixel::{
    camera_ray, eye_segments, ground_distance, shade_pixel, shade_pixel_with, CameraRig, MsRequests,
};
pub use shading_point::ShadingPoint;

/// Number of multiple-scattering order groups (table groups 1..=8:
/// 2, 3-4, 5-6, 7-8, 9-12, 13-18, 19-30, 31+).
pub const MS_GROUPS: usize = 8;

/// The most lights a kernel has (sun, sky, ground).
pub const MAX_LIGHTS: usize = 3;

/// Segments of the eye ray through a non-convex mesh (enter/exit pairs)
/// shaded before the ray is treated as leaving the cloud.
pub const MAX_SEGMENTS: usize = 4;

/// The march stops once the eye-ray transmittance falls below this.
pub const MIN_TRANSMITTANCE: f32 = 1e-4;

/// Constant inputs of the kernel (the shader's uniforms).
#[derive(Clone, Copy, Debug)]
pub struct KernelParams {
    /// κ of the homogeneous core (eq. 4), m⁻¹.
    pub kappa: f32,
    /// Surface iso-level ρ0.
    pub rho0: f32,
    /// `render.shading_depth` C: p is the first of the ρ0 crossing and the
    /// point at the eye optical depth `C·m(τ_s/C)` of the segment (∞: no
    /// cap, the first point with ρ ≥ ρ0, else the densest sample).
    pub shading_depth: f32,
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
    /// `render.search = "anderson"`: the collector search's Anderson
    /// scheme instead of the paper's plain iteration.
    pub anderson: bool,
    /// Single scattering on.
    pub single_scattering: bool,
    /// `render.order1 = "truncated"`: order 1 in the tables' truncated
    /// medium outside the forward cone (`None`: the paper's eq. 1).
    pub order1: Option<Order1Split>,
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

/// The forward cone of the tables' truncated medium, as order 1 sees it
/// (`render.order1 = "truncated"`, `docs/algorithm.md` §6.3):
/// outside the cone (cos θ ≤ `cos_cone`) order 1 is `p(θ) S_c`, with
/// `S_c` eq. 1's integral whose attenuation exponent is scaled by
/// `scale[c]` = 1 − f_c; inside, `p_cone S_c + (p(θ) − p_cone) S`, S the
/// unscaled (physical) integral.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Order1Split {
    /// cos θ_c of the cone's half-angle (f32).
    pub cos_cone: f32,
    /// The phase texture at the cone's edge, `eval_cos(cos_cone)`, per channel.
    pub p_cone: [f32; 3],
    /// 1 − f per channel, f the texture's truncated fraction
    /// (`RgbPhaseLut::cone_truncation`), rounded to f32.
    pub scale: [f32; 3],
}

impl Order1Split {
    /// The split of a phase texture at the transport tables' cone
    /// (`transport::medium::MIE_TRUNCATION_DEG`).
    pub fn for_phase(phase: &RgbPhaseLut) -> Order1Split {
        let theta_c = crate::transport::medium::MIE_TRUNCATION_DEG.to_radians();
        let cos_cone = theta_c.cos() as f32;
        let f = phase.cone_truncation(theta_c);
        Order1Split {
            cos_cone,
            p_cone: phase.eval_cos(cos_cone),
            scale: f.map(|f| (1.0 - f) as f32),
        }
    }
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
    /// Per group, how many lights' transports were interpolated from the
    /// `render.ms_stride` lattice instead of searched (0 with stride 1).
    pub interpolated: [u8; MS_GROUPS],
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
