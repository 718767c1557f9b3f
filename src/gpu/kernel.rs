//! The host side of the GPU kernel: the inputs the CPU builds (light maps,
//! canonical table, phase texture, the eye-ray segments of every pixel),
//! the compute pipeline, and the readback into the render's [`Film`].
//!
//! Buffers (bindings of `wgsl/bindings.wgsl`):
//!
//! | binding | contents |
//! |---|---|
//! | 0 `prm` | the uniforms: camera, [`KernelParams`], table addressing, per light its view, MIP levels and search-iteration cap |
//! | 1 `chunk` | first pixel and pixel count of one dispatch |
//! | 2 `segs` | per pixel [`SEG_WORDS`] words: `count \| ground << 8` (bits), `t_ground`, then `MAX_SEGMENTS` (t_in, t_out) |
//! | 3 `maps` | every light's MIP levels, two `vec4` per texel ([`channel`] order) |
//! | 4 `quads` | the table's values as quads (T, c_x, c_z, σ), or the fit's words (`fit.rs`) |
//! | 5 `phase` | the RGB phase texture, one `vec4` (R, G, B, 0) per texel |
//! | 6 `out` | per pixel [`OUT_WORDS`] words: the AOVs in layer order |
//! | 7 `ht_words` | the Hypertexture's noise permutation (256 words), then its distance field's brick table |
//! | 8 `ht_data` | the distance field's bricks (8³ texels each) |
//! | 9 `tau_maps` | the optical-depth maps of the lights that have one (`render.order1_attenuation = "density"`), [`TAU_CHANNELS`] words per texel, in light order; then the coverage summed-area tables of the lights that have one (`render.model = "finite"`), one word per node, in light order |
//! | 10 `nodes` | `render.ms_stride > 1`: per lattice pixel [`NODE_WORDS`] words, written by the lattice pass and read by the others (`wgsl/kernel/ms.wgsl`) |

use rayon::prelude::*;
use wgpu::util::DeviceExt;

use super::device::Gpu;
use crate::film::Film;
use crate::lightmaps::tau::TAU_CHANNELS;
use crate::render::kernel::{
    camera_ray, eye_segments, ground_distance, Kernel, MAX_SEGMENTS, MS_GROUPS,
};
use crate::render::{FilmLayers, SearchCounts};
use crate::shader::lightmap::channel;
use crate::transport::{CanonicalModel, FitModel, TransportTable};

/// The canonical transport function the kernel reads: the raw table (its
/// quads and addressing) or the compact fit (`fit.rs`'s words).
#[derive(Clone, Copy)]
pub(crate) enum Model<'a> {
    Table(&'a TransportTable),
    Fit(&'a FitModel),
}

impl<'a> Model<'a> {
    /// The model behind `m`, when the GPU kernel evaluates it.
    pub(crate) fn of(m: &'a dyn CanonicalModel) -> Option<Model<'a>> {
        m.as_table()
            .map(Model::Table)
            .or_else(|| m.as_fit().map(Model::Fit))
    }

    /// The words bound as `quads` (binding 4).
    fn words(self) -> std::borrow::Cow<'a, [f32]> {
        match self {
            Model::Table(t) => std::borrow::Cow::Borrowed(t.values()),
            Model::Fit(f) => std::borrow::Cow::Owned(super::fit::fit_words(f)),
        }
    }
}

/// Words per pixel of the segment buffer.
pub(crate) const SEG_WORDS: usize = 2 + 2 * MAX_SEGMENTS;

/// Words per pixel of the output: RGBA, single, 8 groups (RGB), iters,
/// step, converged (8 each), collector (6), interpolated (8).
pub(crate) const OUT_WORDS: usize = 4 + 3 + 3 * MS_GROUPS + 3 * MS_GROUPS + 6 + MS_GROUPS;

/// Words per lattice node of `render.ms_stride` (binding 10): per light and
/// group E·T (RGB), the distance to the shading point, the one-segment flag.
pub(crate) const NODE_WORDS: usize = 3 * MAX_LIGHTS * MS_GROUPS + 2;

/// The passes of one frame (`chunk.z`, `wgsl/kernel/ms.wgsl`).
const PASS_ALL: u32 = 0;
const PASS_LATTICE: u32 = 1;
const PASS_REST: u32 = 2;

/// Pixels per dispatch (bounds one command's run time on a real GPU's watchdog).
const CHUNK: usize = 1 << 15;

/// Threads per workgroup (`@workgroup_size` of `pixel.wgsl`).
pub(crate) const WORKGROUP: usize = 64;

/// MIP levels per light the uniforms hold (16384² maps have 15).
const MAX_LEVELS: usize = 16;

/// The word of the uniforms that holds +∞ (`prm.albedo.w`, which the
/// shader's functions read for their infinite and NaN results).
pub(crate) const INF_WORD: usize = 39;

/// Lights the uniforms hold (sun, sky, ground).
const MAX_LIGHTS: usize = 3;

/// The shader: the generated constants, then the files in dependency order.
pub(crate) fn shader_source() -> String {
    let mut s = constants();
    for part in [
        include_str!("wgsl/bindings.wgsl"),
        include_str!("wgsl/shader/math.wgsl"),
        include_str!("wgsl/shader/vec3.wgsl"),
        include_str!("wgsl/shader/texture.wgsl"),
        include_str!("wgsl/shader/lightmap.wgsl"),
        include_str!("wgsl/shader/slab.wgsl"),
        include_str!("wgsl/shader/lookup.wgsl"),
        include_str!("wgsl/shader/fit.wgsl"),
        include_str!("wgsl/shader/collector.wgsl"),
        include_str!("wgsl/geometry/noise.wgsl"),
        include_str!("wgsl/geometry/distance.wgsl"),
        include_str!("wgsl/geometry/hypertexture.wgsl"),
        include_str!("wgsl/lut.wgsl"),
        include_str!("wgsl/post.wgsl"),
        include_str!("wgsl/kernel/lights.wgsl"),
        include_str!("wgsl/kernel/shading_point.wgsl"),
        include_str!("wgsl/kernel/collector.wgsl"),
        include_str!("wgsl/kernel/march.wgsl"),
        include_str!("wgsl/kernel/ms.wgsl"),
        include_str!("wgsl/kernel/pixel.wgsl"),
    ] {
        s.push_str(part);
        s.push('\n');
    }
    s
}

/// The f32 constants of the kernel, written from the CPU's own constants as
/// exact decimals, and
/// the f32 products the CPU folds at compile time, folded here in f32.
pub(crate) fn constants() -> String {
    use crate::shader::math::{
        ACOS_COEFFS, ATAN_COEFFS, EXP_ARG_MAX, EXP_ARG_MIN, EXP_COEFFS, EXP_LN2_HI, EXP_LN2_LO,
        LN_COEFFS, LOG2_COEFFS, LOG_COEFFS, LOG_LN2_HI, LOG_LN2_LO, TAN_PI_8,
    };
    use std::f32::consts::{FRAC_1_PI, FRAC_PI_2, FRAC_PI_4, LN_2, LOG2_E, PI, SQRT_2};
    let mut c: Vec<(String, f32)> = vec![
        ("PI".into(), PI),
        ("FRAC_PI_2".into(), FRAC_PI_2),
        ("FRAC_PI_4".into(), FRAC_PI_4),
        ("FRAC_1_PI".into(), FRAC_1_PI),
        ("LN_2".into(), LN_2),
        ("SQRT_2".into(), SQRT_2),
        ("TAN_PI_8".into(), TAN_PI_8),
        ("LOG2_E".into(), LOG2_E),
        ("EXP_LN2_HI".into(), EXP_LN2_HI),
        ("EXP_LN2_LO".into(), EXP_LN2_LO),
        ("EXP_ARG_MIN".into(), EXP_ARG_MIN),
        ("EXP_ARG_MAX".into(), EXP_ARG_MAX),
        ("LOG_LN2_HI".into(), LOG_LN2_HI),
        ("LOG_LN2_LO".into(), LOG_LN2_LO),
        ("MIN_COVERAGE".into(), crate::shader::lightmap::MIN_COVERAGE),
        (
            "MIN_TRANSMITTANCE".into(),
            crate::render::kernel::MIN_TRANSMITTANCE,
        ),
        ("C_1EM4".into(), 1e-4),
        ("C_1EM6".into(), 1e-6),
        ("C_1EM10".into(), 1e-10),
        ("C_1EM12".into(), 1e-12),
        ("C_1EM30".into(), 1e-30),
        ("T_EPS".into(), crate::shader::lookup::T_EPS),
        ("C_0_999".into(), 0.999),
        // post.rs `luminance`'s weights
        ("LUM_R".into(), 0.2126),
        ("LUM_G".into(), 0.7152),
        ("LUM_B".into(), 0.0722),
        // FitModel::depth_profile's floor of ln's argument, 1 + 10⁻³ in f32.
        ("FIT_DEN_MIN".into(), 1.0f32 + 1e-3f32),
        // shade_ground: 0.75·(1 − 0.86), as the CPU evaluates it in f32.
        ("GROUND_K".into(), 0.75f32 * (1.0f32 - 0.86f32)),
        // aerial_perspective: 3/(16π) and 4π in f32.
        ("AP_RAY".into(), 3.0f32 / (16.0f32 * PI)),
        ("FOUR_PI".into(), 4.0f32 * PI),
        ("NOISE_SCALE".into(), crate::geometry::noise::NOISE_SCALE),
        (
            "FBM_OFFSET_X".into(),
            crate::geometry::noise::FBM_OCTAVE_OFFSET.x,
        ),
        (
            "FBM_OFFSET_Y".into(),
            crate::geometry::noise::FBM_OCTAVE_OFFSET.y,
        ),
        (
            "FBM_OFFSET_Z".into(),
            crate::geometry::noise::FBM_OCTAVE_OFFSET.z,
        ),
    ];
    c.push(("MIN_POSITIVE".into(), f32::MIN_POSITIVE));
    c.push(("FOUR_OVER_PI".into(), crate::shader::math::FOUR_OVER_PI));
    for (i, x) in crate::shader::math::SIN_PI4.iter().enumerate() {
        c.push((format!("SIN_PI4_{i}"), *x));
    }
    for (i, x) in crate::shader::math::SIN_COEFFS.iter().enumerate() {
        c.push((format!("SIN_C{i}"), *x));
    }
    for (i, x) in crate::shader::math::COS_COEFFS.iter().enumerate() {
        c.push((format!("COS_C{i}"), *x));
    }
    for (i, x) in ACOS_COEFFS.iter().enumerate() {
        c.push((format!("ACOS_C{i}"), *x));
    }
    for (i, x) in ATAN_COEFFS.iter().enumerate() {
        c.push((format!("ATAN_C{i}"), *x));
    }
    for (i, x) in EXP_COEFFS.iter().enumerate() {
        c.push((format!("EXP_C{i}"), *x));
    }
    for (i, x) in LOG_COEFFS.iter().enumerate() {
        c.push((format!("LOG_C{i}"), *x));
    }
    for (i, x) in LN_COEFFS.iter().enumerate() {
        c.push((format!("LN_C{i}"), *x));
    }
    for (i, x) in LOG2_COEFFS.iter().enumerate() {
        c.push((format!("LOG2_C{i}"), *x));
    }
    // Each f32 is written as the shortest f64 decimal of its exact value:
    // the literal is that f32 exactly, so no compiler rounding applies.
    let mut s = String::from("// Generated from the CPU's constants (src/gpu/kernel.rs).\n");
    for (n, x) in c {
        s.push_str(&format!(
            "const {n}: f32 = {:?}; // bits {:#010x}\n",
            x as f64,
            x.to_bits()
        ));
    }
    s.push_str(&format!(
        "const MAX_SEGMENTS: u32 = {MAX_SEGMENTS}u;\nconst MS_GROUPS: u32 = {MS_GROUPS}u;\n\
         const SEG_WORDS: u32 = {SEG_WORDS}u;\nconst OUT_WORDS: u32 = {OUT_WORDS}u;\n\
         const MAX_LEVELS: u32 = {MAX_LEVELS}u;\n"
    ));
    s
}

/// The eye-ray segments of pixel (x, y) through the mesh, exactly as
/// [`crate::render::kernel::shade_pixel`] finds them, without its
/// transmittance cut-off (the shader applies it): [`SEG_WORDS`] words.
fn pixel_segments(k: &Kernel, x: u32, y: u32, out: &mut [f32]) {
    let o = k.camera.origin;
    let dir = camera_ray(&k.camera, x, y);
    let t_ground = ground_distance(k, o, dir);
    let mut n = 0usize;
    eye_segments(k, o, dir, t_ground, |t_in, t_out| {
        out[2 + 2 * n] = t_in;
        out[3 + 2 * n] = t_out;
        n += 1;
        true
    });
    let ground = t_ground.is_finite() as u32;
    out[0] = f32::from_bits(n as u32 | (ground << 8));
    out[1] = if t_ground.is_finite() { t_ground } else { 0.0 };
}

pub(crate) fn v4(v: glam::Vec3, w: f32) -> [u32; 4] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits(), w.to_bits()]
}

/// The uniforms (binding 0, the layout of `Params` in `bindings.wgsl`) and
/// the light maps (binding 3).
fn params_and_maps(
    k: &Kernel,
    model: Model<'_>,
    phase_n: usize,
    ms: MsStride,
) -> (Vec<u32>, Vec<f32>) {
    let prm = &k.params;
    let cam = &k.camera;
    let mut p: Vec<u32> = Vec::new();
    p.extend(v4(cam.origin, cam.tan_half_fov));
    p.extend(v4(cam.forward, 0.0));
    p.extend(v4(cam.right, 0.0));
    p.extend(v4(cam.up, 0.0));
    p.extend([cam.width, cam.height, k.lights.len() as u32, phase_n as u32]);
    p.extend([
        prm.kappa.to_bits(),
        prm.rho0.to_bits(),
        prm.tolerance.to_bits(),
        prm.sigma0.to_bits(),
    ]);
    let flags = prm.extend_slab as u32
        | (prm.single_scattering as u32) << 1
        | (prm.multiple_scattering as u32) << 2
        | (prm.aerial.is_some() as u32) << 3
        | (prm.ground.is_some() as u32) << 4
        | (k.cloud.hypertexture().is_some() as u32) << 5
        | (matches!(model, Model::Fit(_)) as u32) << 6
        | (prm.order1.is_some() as u32) << 7
        | (prm.anderson as u32) << 8
        | (prm.shading_depth.is_finite() as u32) << 9;
    p.extend([prm.march_steps, prm.iterations, flags, prm.aov_group as u32]);
    let ap = prm.aerial.unwrap_or_default();
    let (gh, albedo) = prm.ground.unwrap_or((0.0, glam::Vec3::ZERO));
    p.extend(v4(ap.beta_rayleigh, ap.g_mie));
    p.extend(v4(ap.beta_mie, gh));
    p.extend(v4(albedo, f32::INFINITY));
    debug_assert_eq!(p.len(), INF_WORD + 1);
    let cap = if prm.shading_depth.is_finite() {
        prm.shading_depth
    } else {
        0.0
    };
    p.extend(v4(prm.background, cap));
    p.extend(v4(prm.sky_irradiance, 0.0));
    let mut lo = [0u32; 8];
    let mut span = [0u32; 8];
    let mut n = [0u32; 8];
    let mut st = [0u32; 8];
    let mut dl = [0u32; 32];
    // the table's addressing (zeros for the fit, which carries its own)
    if let Model::Table(table) = model {
        let (axes, stride, delta) = table.addressing();
        for a in 0..5 {
            lo[a] = axes[a].lo.to_bits();
            span[a] = axes[a].span.to_bits();
            n[a] = axes[a].n as u32;
            st[a] = stride[a] as u32;
        }
        for (o, d) in dl.iter_mut().zip(delta.iter()) {
            *o = *d as u32;
        }
    }
    p.extend(lo);
    p.extend(span);
    p.extend(n);
    p.extend(st);
    p.extend(dl);
    let mut maps: Vec<f32> = Vec::new();
    for li in 0..MAX_LIGHTS {
        let Some(light) = k.lights.get(li) else {
            p.extend(std::iter::repeat_n(0u32, 7 * 4 + MAX_LEVELS * 4));
            continue;
        };
        let view = light.maps.frame().view();
        let levels = light.maps.pyramid().levels();
        p.extend(v4(light.to_light, if light.single { 1.0 } else { 0.0 }));
        p.extend(v4(light.irradiance, levels.len() as f32));
        p.extend(v4(view.origin, view.inv_extent_x));
        p.extend(v4(view.x_axis, view.inv_extent_y));
        p.extend(v4(view.y_axis, view.inv_texel));
        p.extend(v4(view.z_axis, light.iterations as f32));
        p.extend(v4(view.to_sun, 0.0));
        for l in 0..MAX_LEVELS {
            match levels.get(l) {
                Some(lv) => {
                    p.extend([
                        (maps.len() / channel::COUNT) as u32,
                        lv.width as u32,
                        lv.height as u32,
                        0,
                    ]);
                    for t in &lv.texels {
                        maps.extend_from_slice(t);
                    }
                }
                None => p.extend([0u32; 4]),
            }
        }
    }
    p.extend(hypertexture_params(k.cloud.hypertexture()));
    // `o1`, `o1s`: the truncated order 1's cone (zeros with eq. 1)
    let o1 = prm.order1.unwrap_or(crate::render::kernel::Order1Split {
        cos_cone: 0.0,
        p_cone: [0.0; 3],
        scale: [0.0; 3],
    });
    p.extend(v4(glam::Vec3::from(o1.p_cone), o1.cos_cone));
    p.extend(v4(glam::Vec3::from(o1.scale), 0.0));
    // `tau`: each light's optical-depth map in `tau_words` (zeros: none)
    for li in 0..MAX_LIGHTS {
        match k.lights.get(li).and_then(|l| l.tau) {
            Some(m) => {
                // in texels: the maps before this light's
                let first: usize = k.lights[..li]
                    .iter()
                    .filter_map(|l| l.tau)
                    .map(|m| m.texels().len())
                    .sum();
                let first = first as u32;
                p.extend([first, m.frame().width as u32, m.frame().height as u32, 1]);
            }
            None => p.extend([0u32; 4]),
        }
    }
    // `cov`: each light's coverage table in `tau_words`, after the
    // optical-depth maps (zeros: none)
    let mut first = tau_map_words(k);
    for li in 0..MAX_LIGHTS {
        match k.lights.get(li).and_then(|l| l.coverage) {
            Some(c) => {
                let n = &c.nodes;
                p.extend([first as u32, n.width as u32, n.height as u32, 1]);
                first += n.texels.len();
            }
            None => p.extend([0u32; 4]),
        }
    }
    // `ms`: render.ms_stride's lattice (stride.rs: the slack is 1/κ)
    p.extend([
        ms.stride,
        ms.cols(k.camera.width),
        ms.tolerance.to_bits(),
        (1.0 / prm.kappa).to_bits(),
    ]);
    (p, maps)
}

/// `render.ms_stride` and `render.ms_tolerance` of a frame (stride 1: every
/// pixel searched, one pass).
#[derive(Clone, Copy, Debug)]
pub(crate) struct MsStride {
    pub stride: u32,
    pub tolerance: f32,
}

impl MsStride {
    /// The lattice's columns (or rows, of `height`): pixels 0, S, 2S, … below `width`.
    fn cols(self, width: u32) -> u32 {
        (width.max(1) - 1) / self.stride.max(1) + 1
    }

    /// The lattice's nodes for a `width × height` image (0 with stride 1).
    fn nodes(self, width: u32, height: u32) -> usize {
        if self.stride > 1 {
            self.cols(width) as usize * self.cols(height) as usize
        } else {
            0
        }
    }
}

/// Words of the optical-depth maps at the head of binding 9.
fn tau_map_words(k: &Kernel) -> usize {
    k.lights
        .iter()
        .filter_map(|l| l.tau)
        .map(|m| m.texels().len() * TAU_CHANNELS)
        .sum()
}

/// The optical-depth maps of the lights that have one, in light order
/// ([`TAU_CHANNELS`] words per texel), then their coverage tables, in
/// light order (binding 9).
fn tau_words(k: &Kernel) -> Vec<f32> {
    k.lights
        .iter()
        .filter_map(|l| l.tau)
        .flat_map(|m| m.texels().iter().flatten().copied())
        .chain(
            k.lights
                .iter()
                .filter_map(|l| l.coverage)
                .flat_map(|c| c.nodes.texels.iter().map(|t| t[0])),
        )
        .collect()
}

/// The Hypertexture's uniforms (`ht0`…`ht6` of `bindings.wgsl`); zeros
/// without one.
pub(crate) fn hypertexture_params(h: Option<&crate::geometry::Hypertexture>) -> Vec<u32> {
    let Some(h) = h else {
        return vec![0u32; 7 * 4];
    };
    let prm = h.params();
    let ([inv_depth, s_lo, inv_range], _) = h.gpu_constants();
    let f = h.field();
    let (bdims, clamp_hi, _, _) = f.gpu_layout();
    let mut p = Vec::with_capacity(7 * 4);
    p.extend(v4f([
        inv_depth,
        prm.amplitude,
        prm.frequency,
        prm.sharpness,
    ]));
    p.extend(v4(prm.offset, s_lo));
    p.extend(v4f([inv_range, 0.0, 0.0, f.voxel()]));
    p.extend(v4(f.origin(), 0.0));
    p.extend(v4(clamp_hi, 0.0));
    let d = f.dims();
    p.extend([d.x, d.y, d.z, prm.octaves]);
    p.extend([bdims.x, bdims.y, 256, 0]);
    p
}

fn v4f(v: [f32; 4]) -> [u32; 4] {
    v.map(f32::to_bits)
}

/// The Hypertexture's buffers: the noise permutation (256 words) then the
/// distance field's brick table (binding 7), and its bricks (binding 8).
pub(crate) fn hypertexture_words(h: Option<&crate::geometry::Hypertexture>) -> (Vec<u32>, &[f32]) {
    let Some(h) = h else {
        return (Vec::new(), &[]);
    };
    let (_, noise) = h.gpu_constants();
    let (_, _, table, data) = h.field().gpu_layout();
    let mut w: Vec<u32> = noise.permutation().iter().map(|&b| b as u32).collect();
    w.extend_from_slice(table);
    (w, data)
}

/// Whether the kernel's inputs fit the shader's fixed sizes.
pub(crate) fn check_fits(k: &Kernel) -> Result<(), String> {
    if k.lights.len() > MAX_LIGHTS {
        return Err(format!(
            "{} lights, the GPU kernel holds {MAX_LIGHTS}",
            k.lights.len()
        ));
    }
    for l in k.lights {
        if l.maps.pyramid().len() > MAX_LEVELS {
            return Err(format!(
                "{} MIP levels, the GPU kernel holds {MAX_LEVELS}",
                l.maps.pyramid().len()
            ));
        }
    }
    Ok(())
}

/// Bytes of the largest storage buffer a frame binds (for the adapter check).
pub(crate) fn largest_buffer(k: &Kernel, model: Model<'_>, ms: MsStride) -> u64 {
    let maps: usize = k
        .lights
        .iter()
        .map(|l| {
            l.maps
                .pyramid()
                .levels()
                .iter()
                .map(|v| v.texels.len() * channel::COUNT * 4)
                .sum::<usize>()
        })
        .sum();
    let px = k.camera.width as usize * k.camera.height as usize;
    [
        maps,
        model.words().len() * 4,
        px * SEG_WORDS * 4,
        CHUNK * OUT_WORDS * 4,
        k.cloud.hypertexture().map_or(0, |h| {
            let (_, _, table, data) = h.field().gpu_layout();
            (256 + table.len()).max(data.len()) * 4
        }),
        (tau_map_words(k)
            + k.lights
                .iter()
                .filter_map(|l| l.coverage)
                .map(|c| c.nodes.texels.len())
                .sum::<usize>())
            * 4,
        ms.nodes(k.camera.width, k.camera.height) * NODE_WORDS * 4,
    ]
    .into_iter()
    .max()
    .unwrap_or(0) as u64
}

/// The bindings of `bindings.wgsl`: storage buffers read-only except the
/// output (6) and the lattice's nodes (10), the chunk (1) a uniform.
const BINDINGS: [(u32, wgpu::BufferBindingType); 11] = {
    use wgpu::BufferBindingType::{Storage, Uniform};
    [
        (0, Storage { read_only: true }),
        (1, Uniform),
        (2, Storage { read_only: true }),
        (3, Storage { read_only: true }),
        (4, Storage { read_only: true }),
        (5, Storage { read_only: true }),
        (6, Storage { read_only: false }),
        (7, Storage { read_only: true }),
        (8, Storage { read_only: true }),
        (9, Storage { read_only: true }),
        (10, Storage { read_only: false }),
    ]
};

/// A shader module of `src` (entry point `entry`): on Vulkan SPIR-V whose
/// float operations are all exact (`spirv.rs`), handed to the driver as it
/// is; elsewhere WGSL.
pub(crate) fn shader_module(
    gpu: &Gpu,
    src: &str,
    entry: &str,
    label: &str,
) -> Result<wgpu::ShaderModule, String> {
    let dev = &gpu.device;
    if gpu.exact_spirv {
        let words = super::spirv::compile(src, entry)?;
        let entries = [wgpu::PassthroughShaderEntryPoint {
            name: entry.to_string().into(),
            workgroup_size: (WORKGROUP as u32, 1, 1),
        }];
        // SAFETY: the words are naga's translation of the validated WGSL
        // (`spirv::compile` validates it first), changed only by
        // decorations; the caller's bind group layout matches its bindings.
        return Ok(unsafe {
            dev.create_shader_module_passthrough(wgpu::ShaderModuleDescriptorPassthrough {
                label: Some(label),
                entry_points: std::borrow::Cow::Borrowed(&entries),
                spirv: Some(std::borrow::Cow::Owned(words)),
                ..Default::default()
            })
        });
    }
    let module = dev.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    let info = pollster::block_on(module.get_compilation_info());
    if let Some(m) = info
        .messages
        .iter()
        .find(|m| m.message_type == wgpu::CompilationMessageType::Error)
    {
        let at = m
            .location
            .map(|l| format!(" at line {}:{}", l.line_number, l.line_position))
            .unwrap_or_default();
        return Err(format!("the shader did not compile{at}: {}", m.message));
    }
    Ok(module)
}

/// A compute pipeline of `src`'s `entry` (workgroups of [`WORKGROUP`]) over
/// one bind group of storage or uniform buffers `bindings`, numbered 0, 1,
/// 2, … in order: wgpu's Vulkan backend numbers a layout's descriptors
/// consecutively and renumbers only the shaders it translates itself, so a
/// passthrough shader's bindings must already be those numbers.
pub(crate) fn compute_pipeline(
    gpu: &Gpu,
    src: &str,
    entry: &str,
    bindings: &[(u32, wgpu::BufferBindingType)],
) -> Result<(wgpu::ComputePipeline, wgpu::BindGroupLayout), String> {
    if bindings.iter().enumerate().any(|(i, b)| b.0 != i as u32) {
        return Err(format!(
            "the bindings of {entry} are not 0, 1, 2, … in order"
        ));
    }
    let dev = &gpu.device;
    let scope = dev.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = shader_module(gpu, src, entry, entry)?;
    let entries: Vec<wgpu::BindGroupLayoutEntry> = bindings
        .iter()
        .map(|&(binding, ty)| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect();
    let layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(entry),
        entries: &entries,
    });
    let pipeline_layout = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(entry),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let pipeline = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: Some(&pipeline_layout),
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    });
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(format!("the shader did not compile: {e}"));
    }
    Ok((pipeline, layout))
}

/// A bind group of `layout` whose bindings 0, 1, 2, … are `buffers`, whole.
pub(crate) fn bind_buffers(
    gpu: &Gpu,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    buffers: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry<'_>> = buffers
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// A storage buffer of `bytes` a shader writes and the mappable buffer it
/// is copied to for [`read_back`].
pub(crate) fn output_buffers(gpu: &Gpu, label: &str, bytes: u64) -> (wgpu::Buffer, wgpu::Buffer) {
    let out = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let read = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    (out, read)
}

/// Waits for the submitted work, maps the first `bytes` of `read` and
/// hands its words to `f`, then unmaps it.
pub(crate) fn read_back<T>(
    gpu: &Gpu,
    read: &wgpu::Buffer,
    bytes: u64,
    f: impl FnOnce(&[f32]) -> T,
) -> Result<T, String> {
    let slice = read.slice(0..bytes);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| format!("the GPU did not finish: {e}"))?;
    match rx.recv() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(format!("the readback failed: {e}")),
        Err(e) => return Err(format!("the readback failed: {e}")),
    }
    let out = {
        let data = slice
            .get_mapped_range()
            .map_err(|e| format!("the readback failed: {e}"))?;
        f(bytemuck::cast_slice(&data))
    };
    read.unmap();
    Ok(out)
}

/// Runs the kernel of `k` on `gpu` into the layers `ids` of `film`; returns
/// the searches' convergence counts. With `ms.stride > 1` the lattice
/// pixels are shaded first (one pass over them, their nodes kept on the
/// device), then every other pixel (`render/stride.rs`, the same rule).
pub(crate) fn shade(
    gpu: &Gpu,
    k: &Kernel,
    model: Model<'_>,
    film: &mut Film,
    ids: &FilmLayers,
    ms: MsStride,
) -> Result<SearchCounts, String> {
    let (w, h) = (k.camera.width as usize, k.camera.height as usize);
    let npx = w * h;
    // The eye-ray segments: the BVH part of shade_pixel, row-parallel
    // (each pixel's words depend on that pixel only).
    let mut segs = vec![0f32; npx * SEG_WORDS];
    segs.par_chunks_mut(w * SEG_WORDS)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, px) in row.chunks_mut(SEG_WORDS).enumerate() {
                pixel_segments(k, x as u32, y as u32, px);
            }
        });
    let phase: Vec<f32> = k
        .phase
        .texels
        .iter()
        .flat_map(|t| [t[0], t[1], t[2], 0.0])
        .collect();
    let (params, maps) = params_and_maps(k, model, k.phase.texels.len(), ms);
    let dev = &gpu.device;
    let storage = |label: &str, bytes: &[u8]| {
        // wgpu refuses empty bindings: at least one word.
        let pad = [0u8; 16];
        let contents = if bytes.is_empty() { &pad[..] } else { bytes };
        dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents,
            usage: wgpu::BufferUsages::STORAGE,
        })
    };
    let b_params = storage("params", bytemuck::cast_slice(&params));
    let b_segs = storage("segs", bytemuck::cast_slice(&segs));
    let b_maps = storage("maps", bytemuck::cast_slice(&maps));
    let b_quads = storage("quads", bytemuck::cast_slice(&model.words()));
    let b_phase = storage("phase", bytemuck::cast_slice(&phase));
    let (ht_words, ht_data) = hypertexture_words(k.cloud.hypertexture());
    let b_tau = storage("optical-depth maps", bytemuck::cast_slice(&tau_words(k)));
    let b_ht_words = storage("hypertexture words", bytemuck::cast_slice(&ht_words));
    let b_ht_data = storage("distance bricks", bytemuck::cast_slice(ht_data));
    let n_nodes = ms.nodes(w as u32, h as u32);
    let b_nodes = dev.create_buffer(&wgpu::BufferDescriptor {
        label: Some("lattice nodes"),
        size: (n_nodes * NODE_WORDS * 4).max(16) as u64,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let (b_out, b_read) = output_buffers(gpu, "out", (CHUNK.min(npx) * OUT_WORDS * 4) as u64);
    let b_chunk = dev.create_buffer(&wgpu::BufferDescriptor {
        label: Some("chunk"),
        size: 16,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let (pipeline, layout) = match gpu.kernel.get() {
        Some(k) => k,
        None => {
            let built = compute_pipeline(gpu, &shader_source(), "main", &BINDINGS)?;
            gpu.kernel.get_or_init(|| built)
        }
    };
    let bind = bind_buffers(
        gpu,
        "kernel",
        layout,
        &[
            &b_params,
            &b_chunk,
            &b_segs,
            &b_maps,
            &b_quads,
            &b_phase,
            &b_out,
            &b_ht_words,
            &b_ht_data,
            &b_tau,
            &b_nodes,
        ],
    );
    let mut counts = SearchCounts::default();
    // (pass, dispatched items, the image pixel of item i)
    let cols = ms.cols(w as u32) as usize;
    let s = ms.stride.max(1) as usize;
    let lattice_pixel = |i: usize| ((i % cols) * s, (i / cols) * s);
    let on_lattice = |p: usize| (p % w).is_multiple_of(s) && (p / w).is_multiple_of(s);
    let passes: &[(u32, usize)] = if n_nodes > 0 {
        &[(PASS_LATTICE, n_nodes), (PASS_REST, npx)]
    } else {
        &[(PASS_ALL, npx)]
    };
    for &(pass, items) in passes {
        let mut first = 0usize;
        while first < items {
            let count = CHUNK.min(items - first);
            gpu.queue.write_buffer(
                &b_chunk,
                0,
                bytemuck::cast_slice(&[first as u32, count as u32, pass, 0]),
            );
            let mut enc =
                dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
            {
                let mut cp = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
                cp.set_pipeline(pipeline);
                cp.set_bind_group(0, &bind, &[]);
                cp.dispatch_workgroups(count.div_ceil(WORKGROUP) as u32, 1, 1);
            }
            let bytes = (count * OUT_WORDS * 4) as u64;
            enc.copy_buffer_to_buffer(&b_out, 0, &b_read, 0, bytes);
            gpu.queue.submit([enc.finish()]);
            read_back(gpu, &b_read, bytes, |words| {
                for (i, px) in words.chunks_exact(OUT_WORDS).enumerate() {
                    let (x, y) = match pass {
                        PASS_LATTICE => lattice_pixel(first + i),
                        PASS_REST if on_lattice(first + i) => continue,
                        _ => ((first + i) % w, (first + i) / w),
                    };
                    ids.write(film, x, y, px);
                    let (it, cv) = (7 + 3 * MS_GROUPS, 7 + 5 * MS_GROUPS);
                    let ip = 7 + 6 * MS_GROUPS + 6;
                    let mut per_group = [0u8; MS_GROUPS];
                    for (g, v) in per_group.iter_mut().enumerate() {
                        *v = px[ip + g] as u8;
                    }
                    counts.add_interpolated(&per_group);
                    counts.add(|g| px[it + g] as u32, |g| px[cv + g] > 0.5);
                }
            })?;
            first += count;
        }
    }
    Ok(counts)
}
