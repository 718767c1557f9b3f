//! The tone map on the GPU (`wgsl/tonemap.wgsl`): the PNG of a render whose
//! kernel ran on the GPU is tone-mapped there too, pixel by pixel, with the
//! log-average luminance L̄ of the read-back image computed on the CPU (the
//! specification's sequential f64 sum, which a GPU reduction would reorder).

use glam::Vec3;
use wgpu::util::DeviceExt;

use super::device::Gpu;
use super::kernel::{
    bind_buffers, compute_pipeline, output_buffers, read_back, INF_WORD, WORKGROUP,
};

// The kernel's uniforms up to `albedo` (w: +∞, read by math.wgsl), then the
// operator's: (L̄, key, white, exposure) and the mode (1: Reinhard).
const ENTRY: &str = r#"
struct Params {
    head: array<vec4<u32>, 9>,
    albedo: vec4<f32>,
    tm: vec4<f32>,
    mode: vec4<u32>,
}
@group(0) @binding(0) var<storage, read> prm: Params;
@group(0) @binding(1) var<storage, read> tm_in: array<f32>;
@group(0) @binding(2) var<storage, read_write> tm_out: array<f32>;

@compute @workgroup_size(64)
fn tonemap(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (3u * i + 2u >= arrayLength(&tm_in)) {
        return;
    }
    let rgb = vec3<f32>(tm_in[3u * i], tm_in[3u * i + 1u], tm_in[3u * i + 2u]);
    var c = clamp01(rgb * prm.tm.w);
    if (prm.mode.x == 1u) {
        c = tonemap_reinhard(rgb, prm.tm.x, prm.tm.y, prm.tm.z, prm.tm.w);
    }
    tm_out[3u * i] = c.x;
    tm_out[3u * i + 1u] = c.y;
    tm_out[3u * i + 2u] = c.z;
}
"#;

/// `pixels` tone-mapped on `gpu`: Reinhard with `l_avg`, `key`, `white` and
/// `exposure` when `reinhard`, else exposure and clamp; interleaved RGB.
pub(crate) fn tonemap(
    gpu: &Gpu,
    pixels: &[Vec3],
    l_avg: f32,
    key: f32,
    white: f32,
    exposure: f32,
    reinhard: bool,
) -> Result<Vec<f32>, String> {
    let (pipeline, layout) = match gpu.tonemap.get() {
        Some(p) => p,
        None => {
            let src = format!(
                "{}{ENTRY}\n{}\n{}",
                super::kernel::constants(),
                include_str!("wgsl/shader/math.wgsl"),
                include_str!("wgsl/tonemap.wgsl"),
            );
            use wgpu::BufferBindingType::Storage;
            let built = compute_pipeline(
                gpu,
                &src,
                "tonemap",
                &[
                    (0, Storage { read_only: true }),
                    (1, Storage { read_only: true }),
                    (2, Storage { read_only: false }),
                ],
            )?;
            gpu.tonemap.get_or_init(|| built)
        }
    };
    let mut out = Vec::with_capacity(pixels.len() * 3);
    for chunk in pixels.chunks(CHUNK) {
        out.extend(run(
            gpu,
            pipeline,
            layout,
            chunk,
            [l_avg, key, white, exposure],
            reinhard,
        )?);
    }
    Ok(out)
}

/// Pixels per dispatch (its buffers stay far below any binding limit).
const CHUNK: usize = 1 << 20;

fn run(
    gpu: &Gpu,
    pipeline: &wgpu::ComputePipeline,
    layout: &wgpu::BindGroupLayout,
    pixels: &[Vec3],
    op: [f32; 4],
    reinhard: bool,
) -> Result<Vec<f32>, String> {
    let dev = &gpu.device;
    let mut prm = vec![0u32; 48];
    prm[INF_WORD] = f32::INFINITY.to_bits();
    prm[40..44].copy_from_slice(&op.map(f32::to_bits));
    prm[44] = reinhard as u32;
    let input: Vec<f32> = pixels.iter().flat_map(|p| p.to_array()).collect();
    let init = |label: &str, bytes: &[u8]| {
        dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytes,
            usage: wgpu::BufferUsages::STORAGE,
        })
    };
    let b_prm = init("tonemap params", bytemuck::cast_slice(&prm));
    let b_in = init("tonemap in", bytemuck::cast_slice(&input));
    let bytes = (input.len() * 4) as u64;
    let (b_out, b_read) = output_buffers(gpu, "tonemap out", bytes);
    let scope = dev.push_error_scope(wgpu::ErrorFilter::Validation);
    let bind = bind_buffers(gpu, "tonemap", layout, &[&b_prm, &b_in, &b_out]);
    let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
    {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(pixels.len().div_ceil(WORKGROUP) as u32, 1, 1);
    }
    enc.copy_buffer_to_buffer(&b_out, 0, &b_read, 0, bytes);
    gpu.queue.submit([enc.finish()]);
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(format!("the tone map did not run: {e}"));
    }
    read_back(gpu, &b_read, bytes, |w| w.to_vec())
}
