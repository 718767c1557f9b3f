//! The shader module's f32 functions evaluated on the adapter, for the
//! conformance test of the exactness contract (`tests/gpu.rs`): each of
//! [`PROBE_FUNCTIONS`] at each input, as the kernel's SPIR-V (or WGSL)
//! evaluates it, to be compared bit for bit with `shader::math`.

use wgpu::util::DeviceExt;

use super::device::Gpu;
use super::kernel::{bind_buffers, compute_pipeline, output_buffers, read_back, INF_WORD};

/// The number of functions [`math_probe`] evaluates per input.
pub const PROBE_N: usize = 11;

/// The functions [`math_probe`] evaluates, in the order of its output, with
/// the argument each receives from an input pair `(x, y)`.
pub const PROBE_FUNCTIONS: [&str; PROBE_N] = [
    "exp_f32(x)",
    "exp_m1_f32(x)",
    "ln_1p_f32(x)",
    "ln_f32(max(|x|, 1e-30))",
    "log_f32(x)",
    "acos_f32(clamp(x, -1, 1))",
    "atan2_f32(x, y)",
    "sin_cos_f32(x).0",
    "sin_cos_f32(x).1",
    "log2_ge1(max(|x|, 1))",
    "mean_received_depth(|x|)",
];

// The kernel's uniforms up to `albedo`, whose w is +∞ (the word
// `INF_WORD`): all that math.wgsl reads.
const PROBE: &str = r#"
struct Params {
    head: array<vec4<u32>, 9>,
    albedo: vec4<f32>,
}
@group(0) @binding(0) var<storage, read> prm: Params;
@group(0) @binding(1) var<storage, read> probe_in: array<vec2<f32>>;
@group(0) @binding(2) var<storage, read_write> probe_out: array<f32>;

@compute @workgroup_size(64)
fn probe(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&probe_in)) {
        return;
    }
    let x = probe_in[i].x;
    let y = probe_in[i].y;
    let b = i * 11u;
    // Rust's f32::max: the non-NaN operand
    let xa = abs(x);
    let x_ln = select(1e-30, xa, xa >= 1e-30);
    let x_lg = select(1.0, xa, xa >= 1.0);
    probe_out[b] = exp_f32(x);
    probe_out[b + 1u] = exp_m1_f32(x);
    probe_out[b + 2u] = ln_1p_f32(x);
    probe_out[b + 3u] = ln_f32(x_ln);
    probe_out[b + 4u] = log_f32(x);
    probe_out[b + 5u] = acos_f32(clamp_f32(x, -1.0, 1.0));
    probe_out[b + 6u] = atan2_f32(x, y);
    let sc = sin_cos_f32(x);
    probe_out[b + 7u] = sc.x;
    probe_out[b + 8u] = sc.y;
    probe_out[b + 9u] = log2_ge1(x_lg);
    probe_out[b + 10u] = mean_received_depth(xa);
}
"#;

/// [`PROBE_FUNCTIONS`] at every `(x, y)` of `inputs` (at most 4 194 240), on
/// the adapter `--backend gpu` would use.
pub fn math_probe(inputs: &[[f32; 2]]) -> Result<Vec<[f32; PROBE_N]>, String> {
    let n = inputs.len();
    if n == 0 || n > 65_535 * 64 {
        return Err(format!("{n} inputs: give 1 to {}", 65_535 * 64));
    }
    let gpu: std::sync::Arc<Gpu> = super::device::shared(0, true)?;
    let src = format!(
        "{}{PROBE}\n{}",
        super::kernel::constants(),
        include_str!("wgsl/shader/math.wgsl"),
    );
    use wgpu::BufferBindingType::Storage;
    let (pipeline, layout) = compute_pipeline(
        &gpu,
        &src,
        "probe",
        &[
            (0, Storage { read_only: true }),
            (1, Storage { read_only: true }),
            (2, Storage { read_only: false }),
        ],
    )?;
    let dev = &gpu.device;
    // the uniforms: zeros but +∞ (larger than `Params`, which is fine)
    let mut prm = vec![0u32; 4096];
    prm[INF_WORD] = f32::INFINITY.to_bits();
    let init = |label: &str, bytes: &[u8]| {
        dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytes,
            usage: wgpu::BufferUsages::STORAGE,
        })
    };
    let b_prm = init("probe params", bytemuck::cast_slice(&prm));
    let b_in = init("probe in", bytemuck::cast_slice(inputs));
    let bytes = (n * PROBE_N * 4) as u64;
    let (b_out, b_read) = output_buffers(&gpu, "probe out", bytes);
    let scope = dev.push_error_scope(wgpu::ErrorFilter::Validation);
    let bind = bind_buffers(&gpu, "probe", &layout, &[&b_prm, &b_in, &b_out]);
    let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
    {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(n.div_ceil(64) as u32, 1, 1);
    }
    enc.copy_buffer_to_buffer(&b_out, 0, &b_read, 0, bytes);
    gpu.queue.submit([enc.finish()]);
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(format!("the probe did not run: {e}"));
    }
    read_back(&gpu, &b_read, bytes, |words| {
        words
            .chunks_exact(PROBE_N)
            .map(|c| {
                let mut a = [0f32; PROBE_N];
                a.copy_from_slice(c);
                a
            })
            .collect()
    })
}
