// The kernel's resources (src/gpu/kernel.rs writes them; its module docs
// give the layout). Vectors are vec4 (xyz used; w carries a scalar).

// One directional light and its light maps (lightmap.rs: LightView).
struct Light {
    to_light: vec4<f32>,    // w: 1 when single-scattered (the sun)
    irradiance: vec4<f32>,  // w: MIP levels
    origin: vec4<f32>,      // w: inv_extent_x
    x_axis: vec4<f32>,      // w: inv_extent_y
    y_axis: vec4<f32>,      // w: inv_texel
    z_axis: vec4<f32>,      // w: the light's search-iteration cap (an integer)
    to_sun: vec4<f32>,
    level: array<vec4<u32>, 16>, // first texel in `maps`, width, height
}

struct Params {
    cam_origin: vec4<f32>,  // w: tan(fov_y / 2)
    cam_forward: vec4<f32>,
    cam_right: vec4<f32>,
    cam_up: vec4<f32>,
    size: vec4<u32>,        // width, height, lights, phase texels
    k0: vec4<f32>,          // kappa, rho0, tolerance, sigma0
    k1: vec4<u32>,          // march_steps, iterations, flags, aov_group
    beta_r: vec4<f32>,      // w: g_mie
    beta_m: vec4<f32>,      // w: ground height
    albedo: vec4<f32>,      // w: +inf
    background: vec4<f32>,  // w: render.shading_depth (FLAG_SHADING_DEPTH)
    sky_irradiance: vec4<f32>,
    ax_lo: array<f32, 8>,
    ax_span: array<f32, 8>,
    ax_n: array<u32, 8>,
    stride: array<u32, 8>,
    delta: array<u32, 32>,
    lights: array<Light, 3>,
    // the Hypertexture (geometry/hypertexture.wgsl, distance.wgsl)
    ht0: vec4<f32>,         // 1/h, amplitude, frequency, sharpness
    ht1: vec4<f32>,         // offset, s_lo
    ht2: vec4<f32>,         // 1/(s_hi - s_lo), 0, 0, voxel
    ht3: vec4<f32>,         // field origin
    ht4: vec4<f32>,         // field clamp_hi (dims + 1)
    ht5: vec4<u32>,         // field dims, octaves
    ht6: vec4<u32>,         // bricks x, bricks y, first table word in ht_words
    // render.order1 = "truncated" (FLAG_ORDER1): the forward cone
    o1: vec4<f32>,          // p_cone (RGB), cos_cone
    o1s: vec4<f32>,         // 1 - f (RGB), 0
    // render.order1_attenuation = "density": per light its optical-depth
    // map in `tau_maps` (lightmaps/tau.rs): first word, width, height,
    // 1 when present
    tau: array<vec4<u32>, 3>,
    // render.model = "finite": per light its coverage summed-area table in
    // `tau_maps` (lightmaps/coverage.rs): first word, nodes per row, rows
    // of nodes, 1 when present
    cov: array<vec4<u32>, 3>,
    // render.ms_stride (kernel/ms.wgsl): the stride S, the lattice's
    // columns, render.ms_tolerance and the distance slack 1/κ (f32 bits)
    ms: vec4<u32>,
}

const FLAG_EXTEND: u32 = 1u;
const FLAG_SINGLE: u32 = 2u;
const FLAG_MS: u32 = 4u;
const FLAG_AERIAL: u32 = 8u;
const FLAG_GROUND: u32 = 16u;
const FLAG_HYPER: u32 = 32u;
const FLAG_FIT: u32 = 64u;
const FLAG_ORDER1: u32 = 128u;
const FLAG_ANDERSON: u32 = 256u;
const FLAG_SHADING_DEPTH: u32 = 512u;

@group(0) @binding(0) var<storage, read> prm: Params;
@group(0) @binding(1) var<uniform> chunk: vec4<u32>; // first pixel, count, pass (MS_PASS_*)
@group(0) @binding(2) var<storage, read> segs: array<f32>;
@group(0) @binding(3) var<storage, read> maps: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> quads: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> phase_lut: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> out_px: array<f32>;
@group(0) @binding(7) var<storage, read> ht_words: array<u32>; // permutation, brick table
@group(0) @binding(8) var<storage, read> ht_data: array<f32>;  // distance bricks
@group(0) @binding(9) var<storage, read> tau_maps: array<f32>; // optical-depth maps (14 words per texel), then coverage tables
@group(0) @binding(10) var<storage, read_write> nodes: array<f32>; // render.ms_stride: the lattice's nodes (NODE_WORDS each)

fn has_flag(f: u32) -> bool {
    return (prm.k1.z & f) != 0u;
}
