//! The light maps built on the GPU (paper §7–8, as the paper ran them): the
//! mesh rasterised from the light by a render pipeline, the Hypertexture's
//! Zmin march and the premultiplied MIP pyramid in compute passes.
//!
//! | step | where | rule |
//! |---|---|---|
//! | projection | CPU | `lightmaps/raster.rs`: vertices on the light frame in f64, x and y snapped to 1/256 texel; a triangle *enters* when its light-space area is negative; edge-on ones are dropped |
//! | Zmin, N | render pass 1 | the sun-facing triangles, depth test `Less`: the nearest entry's depth and its smooth normal (`mesh_caster.rs` `smooth_normal`) |
//! | Zmax | render pass 2 | the other triangles, depth test `GreaterEqual`: the farthest exit |
//! | crossings | render pass 3 | every triangle, additive `R16Float`: the fragment count |
//! | level 0 | compute (`maps/resolve.wgsl`) | `lightmaps/texel.rs` `resolve_texel`; with a Hypertexture Zmin is marched from the entry through [Zmin, Zmax] |
//! | levels 1… | compute (`maps/mip.wgsl`) | `lightmaps/pyramid.rs` `reduce`, bit for bit |
//!
//! The pyramid is read back into a [`LightMaps`], so the GPU kernel, the
//! CPU kernel and `cloudref lightmaps` read the same maps. What the GPU's
//! rasteriser may give differently from the CPU's (docs/gpu.md, "Light maps
//! on the GPU"): texel centres exactly on an edge (the tie rule), depths and
//! normals interpolated in f32 instead of f64, and at texels whose ray
//! crosses the surface more than twice the count of raw fragments (the
//! CPU's is after its alternation repair) and the march through the gaps
//! (the CPU marches each interval from its own entry).

use glam::Vec3;
use wgpu::util::DeviceExt;

use super::device::Gpu;
use super::kernel::{bind_buffers, compute_pipeline, output_buffers, read_back, v4, WORKGROUP};
use crate::geometry::{CloudGeometry, Mesh};
use crate::lightmaps::mesh_caster::corner_normals;
use crate::lightmaps::raster::SUBTEXEL;
use crate::lightmaps::{
    cloud_march, Hypertexture, Level, LightFrame, LightMapSettings, LightMaps, NormalMode, Pyramid,
};
use crate::shader::lightmap::channel;

/// Floats per vertex: clip position (4), light depth z, corner normal (3),
/// face normal (3).
const VERTEX_FLOATS: usize = 11;

/// The sentinels of `maps/resolve.wgsl` the depth passes clear to.
const NO_ENTRY: f64 = 3.0e38;
const NO_EXIT: f64 = -3.0e38;

/// One raster pass: its target, pipeline, clear value, depth clear (none:
/// no depth test) and vertex range.
type Pass<'a> = (
    &'a wgpu::Texture,
    &'a wgpu::RenderPipeline,
    f64,
    Option<f32>,
    std::ops::Range<u32>,
);

/// The pipelines of a build, compiled once per adapter.
pub(crate) struct Pipelines {
    entry: wgpu::RenderPipeline,
    exit: wgpu::RenderPipeline,
    count: wgpu::RenderPipeline,
    raster_layout: wgpu::BindGroupLayout,
    resolve: (wgpu::ComputePipeline, wgpu::BindGroupLayout),
    mip: (wgpu::ComputePipeline, wgpu::BindGroupLayout),
}

/// `maps/resolve.wgsl` with what it calls.
fn resolve_source() -> String {
    let mut s = super::kernel::constants();
    for part in [
        include_str!("wgsl/maps/resolve.wgsl"),
        include_str!("wgsl/shader/math.wgsl"),
        include_str!("wgsl/shader/vec3.wgsl"),
        include_str!("wgsl/geometry/noise.wgsl"),
        include_str!("wgsl/geometry/distance.wgsl"),
        include_str!("wgsl/geometry/hypertexture.wgsl"),
    ] {
        s.push_str(part);
        s.push('\n');
    }
    s
}

fn storage(read_only: bool) -> wgpu::BufferBindingType {
    wgpu::BufferBindingType::Storage { read_only }
}

/// The three raster pipelines over one vertex layout.
fn raster_pipelines(
    gpu: &Gpu,
) -> Result<
    (
        wgpu::RenderPipeline,
        wgpu::RenderPipeline,
        wgpu::RenderPipeline,
        wgpu::BindGroupLayout,
    ),
    String,
> {
    let dev = &gpu.device;
    let scope = dev.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = dev.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("light-map raster"),
        source: wgpu::ShaderSource::Wgsl(include_str!("wgsl/maps/raster.wgsl").into()),
    });
    let layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("light-map raster"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    });
    let pl = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("light-map raster"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let attributes = [
        wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x4,
            offset: 0,
            shader_location: 0,
        },
        wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32,
            offset: 16,
            shader_location: 1,
        },
        wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x3,
            offset: 20,
            shader_location: 2,
        },
        wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x3,
            offset: 32,
            shader_location: 3,
        },
    ];
    let buffers = [Some(wgpu::VertexBufferLayout {
        array_stride: (VERTEX_FLOATS * 4) as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &attributes,
    })];
    let pipeline = |fs: &str,
                    format: wgpu::TextureFormat,
                    blend: Option<wgpu::BlendState>,
                    depth: Option<wgpu::CompareFunction>| {
        dev.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(fs),
            layout: Some(&pl),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &buffers,
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: depth.map(|compare| wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                depth_compare: Some(compare),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(fs),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
    };
    let add = wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    };
    let entry = pipeline(
        "entry",
        wgpu::TextureFormat::Rgba32Float,
        None,
        Some(wgpu::CompareFunction::Less),
    );
    let exit = pipeline(
        "exit",
        wgpu::TextureFormat::Rgba32Float,
        None,
        Some(wgpu::CompareFunction::GreaterEqual),
    );
    let count = pipeline(
        "count",
        wgpu::TextureFormat::R16Float,
        Some(wgpu::BlendState {
            color: add,
            alpha: add,
        }),
        None,
    );
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(format!("the light-map raster shader did not compile: {e}"));
    }
    Ok((entry, exit, count, layout))
}

fn pipelines(gpu: &Gpu) -> Result<&Pipelines, String> {
    if let Some(p) = gpu.maps.get() {
        return Ok(p);
    }
    let (entry, exit, count, raster_layout) = raster_pipelines(gpu)?;
    let resolve = compute_pipeline(
        gpu,
        &resolve_source(),
        "resolve",
        &[
            (0, storage(true)),
            (1, storage(true)),
            (2, storage(true)),
            (3, storage(true)),
            (4, storage(true)),
            (5, storage(true)),
            (6, storage(false)),
            (7, storage(false)),
        ],
    )?;
    let mip = compute_pipeline(
        gpu,
        include_str!("wgsl/maps/mip.wgsl"),
        "mip",
        &[(0, storage(true)), (1, storage(false))],
    )?;
    Ok(gpu.maps.get_or_init(|| Pipelines {
        entry,
        exit,
        count,
        raster_layout,
        resolve,
        mip,
    }))
}

/// The triangles projected on `frame` as the raster passes draw them: the
/// entering ones first, then the leaving ones, three vertices each
/// ([`VERTEX_FLOATS`] floats), and how many of each.
fn vertices(mesh: &Mesh, frame: &LightFrame, mode: NormalMode) -> (Vec<f32>, u32, u32) {
    // raster.rs: x, y snapped to the sub-texel grid, z in f64.
    let proj = crate::lightmaps::raster::project(mesh, frame);
    let (mut zlo, mut zhi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in &proj {
        zlo = zlo.min(v.2);
        zhi = zhi.max(v.2);
    }
    // The depth test's range, with a margin so no depth reaches 0 or 1.
    let pad = (zhi - zlo).max(1.0) * 0.01;
    let (zlo, span) = (zlo - pad, (zhi - zlo) + 2.0 * pad);
    let vn = match mode {
        NormalMode::Smooth => corner_normals(mesh),
        NormalMode::Flat => Vec::new(),
    };
    let (sx, sy) = (
        (SUBTEXEL as f64) * frame.width as f64,
        (SUBTEXEL as f64) * frame.height as f64,
    );
    let (mut enter, mut leave) = (Vec::new(), Vec::new());
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|k| proj[k as usize]);
        let area = (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0);
        if area == 0 {
            continue;
        }
        let [pa, pb, pc] = mesh.corners(t);
        let face = (pb - pa).cross(pc - pa).normalize_or_zero();
        let out = if area < 0 { &mut enter } else { &mut leave };
        for (k, v) in [a, b, c].into_iter().enumerate() {
            let corner = vn.get(t).map_or(face, |n| n[k]);
            out.extend_from_slice(&[
                (2.0 * v.0 as f64 / sx - 1.0) as f32,
                (1.0 - 2.0 * v.1 as f64 / sy) as f32,
                ((v.2 - zlo) / span) as f32,
                1.0,
                v.2 as f32,
                corner.x,
                corner.y,
                corner.z,
                face.x,
                face.y,
                face.z,
            ]);
        }
    }
    let (ne, nl) = (
        (enter.len() / (3 * VERTEX_FLOATS)) as u32,
        (leave.len() / (3 * VERTEX_FLOATS)) as u32,
    );
    enter.extend_from_slice(&leave);
    (enter, ne, nl)
}

/// Bytes per row of a texture copy: `row` rounded up to 256.
fn pitch(row: usize) -> usize {
    row.div_ceil(256) * 256
}

/// The uniforms of `maps/resolve.wgsl`.
fn resolve_params(
    frame: &LightFrame,
    march: Option<&Hypertexture<'_>>,
    hyper: Option<&crate::geometry::Hypertexture>,
    pitches: [u32; 3],
) -> Vec<u32> {
    let mut p = vec![0u32; 40];
    p[super::kernel::INF_WORD] = f32::INFINITY.to_bits();
    // k1.z: the flags (32 = the Hypertexture)
    p[26] = if march.is_some() { 32 } else { 0 };
    p.extend(super::kernel::hypertexture_params(hyper));
    let (rho0, step, reach) = march.map_or((0.0, 1.0, 0.0), |m| (m.rho0, m.step, m.max_distance));
    p.extend(v4(frame.origin, frame.texel));
    p.extend(v4(frame.x_axis, rho0));
    p.extend(v4(frame.y_axis, step));
    p.extend(v4(frame.z_axis, reach));
    p.extend(v4(frame.to_sun, 0.0));
    p.extend([
        frame.width as u32,
        frame.height as u32,
        pitches[0],
        pitches[1],
    ]);
    p.extend([pitches[2], 0, 0, 0]);
    p
}

/// The sizes of a pyramid over a `w × h` base and each level's first texel.
fn level_layout(w: usize, h: usize) -> Vec<(usize, usize, usize)> {
    let n = crate::lightmaps::pyramid::level_count(w, h);
    let mut out = Vec::with_capacity(n);
    let (mut lw, mut lh, mut first) = (w, h, 0usize);
    for _ in 0..n {
        out.push((first, lw, lh));
        first += lw * lh;
        lw = crate::lightmaps::pyramid::next_size(lw);
        lh = crate::lightmaps::pyramid::next_size(lh);
    }
    out
}

/// Records the MIP passes over `pyramid` (level 0 already in place).
fn encode_mips(
    gpu: &Gpu,
    p: &Pipelines,
    enc: &mut wgpu::CommandEncoder,
    pyramid: &wgpu::Buffer,
    layout: &[(usize, usize, usize)],
) -> Vec<wgpu::Buffer> {
    let mut keep = Vec::new();
    for l in 1..layout.len() {
        let (f0, fw, fh) = layout[l - 1];
        let (c0, cw, ch) = layout[l];
        let words = [
            f0 as u32, fw as u32, fh as u32, 0, c0 as u32, cw as u32, ch as u32, 0,
        ];
        let b = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("mip level"),
                contents: bytemuck::cast_slice(&words),
                usage: wgpu::BufferUsages::STORAGE,
            });
        let bind = bind_buffers(gpu, "mip", &p.mip.1, &[&b, pyramid]);
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
        pass.set_pipeline(&p.mip.0);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups((cw * ch).div_ceil(WORKGROUP) as u32, 1, 1);
        drop(pass);
        keep.push(b);
    }
    keep
}

/// Reads the pyramid buffer back into levels.
fn read_levels(
    gpu: &Gpu,
    read: &wgpu::Buffer,
    layout: &[(usize, usize, usize)],
) -> Result<Vec<Level<{ channel::COUNT }>>, String> {
    let texels: usize = layout.iter().map(|l| l.1 * l.2).sum();
    let bytes = (texels * channel::COUNT * 4) as u64;
    read_back(gpu, read, bytes, |words| {
        layout
            .iter()
            .map(|&(first, w, h)| Level {
                width: w,
                height: h,
                texels: words[first * channel::COUNT..(first + w * h) * channel::COUNT]
                    .chunks_exact(channel::COUNT)
                    .map(|c| {
                        let mut t = [0f32; channel::COUNT];
                        t.copy_from_slice(c);
                        t
                    })
                    .collect(),
            })
            .collect()
    })
}

/// The light maps of `cloud` for a sun toward `to_sun`, built on `gpu`
/// (the module docs); the CPU's counterpart is [`LightMaps::build_cloud`].
pub(crate) fn build_cloud(
    gpu: &Gpu,
    cloud: &CloudGeometry,
    to_sun: Vec3,
    settings: &LightMapSettings,
) -> Result<LightMaps, String> {
    let march = cloud_march(cloud);
    if let Some(m) = &march {
        m.validate().map_err(|e| e.to_string())?;
    }
    let mesh = cloud.mesh();
    let frame = LightFrame::fit(&mesh.positions, to_sun, settings.width, settings.height)
        .map_err(|e| e.to_string())?;
    build(
        gpu,
        mesh,
        &frame,
        NormalMode::Smooth,
        march.as_ref(),
        cloud.hypertexture(),
    )
}

/// [`build_cloud`] for any closed mesh and fitted frame.
pub(crate) fn build(
    gpu: &Gpu,
    mesh: &Mesh,
    frame: &LightFrame,
    mode: NormalMode,
    march: Option<&Hypertexture<'_>>,
    hyper: Option<&crate::geometry::Hypertexture>,
) -> Result<LightMaps, String> {
    let (w, h) = (frame.width, frame.height);
    let max = gpu.device.limits().max_texture_dimension_2d as usize;
    if w > max || h > max {
        return Err(format!(
            "{w}×{h} light maps exceed the adapter's {max}-texel textures"
        ));
    }
    let p = pipelines(gpu)?;
    let dev = &gpu.device;
    let scope = dev.push_error_scope(wgpu::ErrorFilter::Validation);
    let (verts, n_enter, n_leave) = vertices(mesh, frame, mode);
    // wgpu refuses empty buffers: at least one vertex's worth.
    let mut vdata = verts;
    if vdata.is_empty() {
        vdata.resize(VERTEX_FLOATS, 0.0);
    }
    let vbuf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("light-map vertices"),
        contents: bytemuck::cast_slice(&vdata),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let smooth = matches!(mode, NormalMode::Smooth) as u32 as f32;
    let ubuf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("light-map raster"),
        contents: bytemuck::cast_slice(&v4(frame.z_axis, smooth)),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let raster_bind = bind_buffers(gpu, "light-map raster", &p.raster_layout, &[&ubuf]);
    let size = wgpu::Extent3d {
        width: w as u32,
        height: h as u32,
        depth_or_array_layers: 1,
    };
    let texture = |label: &str, format: wgpu::TextureFormat| {
        dev.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
            texture_binding_view_dimension: None,
        })
    };
    let t_entry = texture("entries", wgpu::TextureFormat::Rgba32Float);
    let t_exit = texture("exits", wgpu::TextureFormat::Rgba32Float);
    let t_count = texture("counts", wgpu::TextureFormat::R16Float);
    let t_depth = texture("depth", wgpu::TextureFormat::Depth32Float);
    let depth_view = t_depth.create_view(&Default::default());
    let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("light maps"),
    });
    let passes: [Pass<'_>; 3] = [
        (&t_entry, &p.entry, NO_ENTRY, Some(1.0), 0..3 * n_enter),
        (
            &t_exit,
            &p.exit,
            NO_EXIT,
            Some(0.0),
            3 * n_enter..3 * (n_enter + n_leave),
        ),
        (&t_count, &p.count, 0.0, None, 0..3 * (n_enter + n_leave)),
    ];
    for (target, pipeline, clear, depth_clear, range) in passes {
        let view = target.create_view(&Default::default());
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("light-map raster"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: clear,
                        g: 0.0,
                        b: 0.0,
                        a: 0.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: depth_clear.map(|d| wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(d),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &raster_bind, &[]);
        pass.set_vertex_buffer(0, vbuf.slice(..));
        if !range.is_empty() {
            pass.draw(range, 0..1);
        }
    }
    // The targets into storage buffers, rows padded to 256 bytes.
    let copy = |enc: &mut wgpu::CommandEncoder, t: &wgpu::Texture, texel_bytes: usize| {
        let row = pitch(w * texel_bytes);
        let b = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("light-map target"),
            size: (row * h) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: t,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &b,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row as u32),
                    rows_per_image: Some(h as u32),
                },
            },
            size,
        );
        (b, row)
    };
    let (b_entry, r_entry) = copy(&mut enc, &t_entry, 16);
    let (b_exit, r_exit) = copy(&mut enc, &t_exit, 16);
    let (b_count, r_count) = copy(&mut enc, &t_count, 2);
    let params = resolve_params(
        frame,
        march,
        hyper,
        [
            (r_entry / 16) as u32,
            (r_exit / 16) as u32,
            (r_count / 4) as u32,
        ],
    );
    let (ht_words, ht_data) = super::kernel::hypertexture_words(hyper);
    let init = |label: &str, words: &[u8]| {
        let pad = [0u8; 16];
        dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: if words.is_empty() { &pad[..] } else { words },
            usage: wgpu::BufferUsages::STORAGE,
        })
    };
    let b_params = init("light-map params", bytemuck::cast_slice(&params));
    let b_ht_words = init("hypertexture words", bytemuck::cast_slice(&ht_words));
    let b_ht_data = init("distance bricks", bytemuck::cast_slice(ht_data));
    let layout = level_layout(w, h);
    let texels: usize = layout.iter().map(|l| l.1 * l.2).sum();
    let pyr_bytes = (texels * channel::COUNT * 4) as u64;
    let (b_pyr, r_pyr) = output_buffers(gpu, "pyramid", pyr_bytes);
    let cross_bytes = (w * h * 4) as u64;
    let (b_cross, r_cross) = output_buffers(gpu, "crossings", cross_bytes);
    let bind = bind_buffers(
        gpu,
        "light-map resolve",
        &p.resolve.1,
        &[
            &b_params,
            &b_ht_words,
            &b_ht_data,
            &b_entry,
            &b_exit,
            &b_count,
            &b_pyr,
            &b_cross,
        ],
    );
    {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
        pass.set_pipeline(&p.resolve.0);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups((w * h).div_ceil(WORKGROUP) as u32, 1, 1);
    }
    let _keep = encode_mips(gpu, p, &mut enc, &b_pyr, &layout);
    enc.copy_buffer_to_buffer(&b_pyr, 0, &r_pyr, 0, pyr_bytes);
    enc.copy_buffer_to_buffer(&b_cross, 0, &r_cross, 0, cross_bytes);
    gpu.queue.submit([enc.finish()]);
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(format!("the light-map passes did not run: {e}"));
    }
    let levels = read_levels(gpu, &r_pyr, &layout)?;
    let crossings = read_back(gpu, &r_cross, cross_bytes, |words| {
        words.iter().map(|x| x.to_bits()).collect::<Vec<u32>>()
    })?;
    let pyramid = Pyramid::from_levels(levels).map_err(|e| e.to_string())?;
    LightMaps::from_pyramid(*frame, pyramid, crossings).map_err(|e| e.to_string())
}

/// The pyramid over `base` built by the MIP passes alone (for the test that
/// they reproduce [`Pyramid::from_base`] bit for bit).
pub(crate) fn pyramid(
    gpu: &Gpu,
    base: &Level<{ channel::COUNT }>,
) -> Result<Pyramid<{ channel::COUNT }>, String> {
    let p = pipelines(gpu)?;
    let layout = level_layout(base.width, base.height);
    let texels: usize = layout.iter().map(|l| l.1 * l.2).sum();
    let bytes = (texels * channel::COUNT * 4) as u64;
    let mut words: Vec<f32> = base.texels.iter().flatten().copied().collect();
    words.resize(texels * channel::COUNT, 0.0);
    let dev = &gpu.device;
    let scope = dev.push_error_scope(wgpu::ErrorFilter::Validation);
    let b = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("pyramid"),
        contents: bytemuck::cast_slice(&words),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
    });
    let (_, read) = output_buffers(gpu, "pyramid", bytes);
    let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
    let _keep = encode_mips(gpu, p, &mut enc, &b, &layout);
    enc.copy_buffer_to_buffer(&b, 0, &read, 0, bytes);
    gpu.queue.submit([enc.finish()]);
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(format!("the MIP passes did not run: {e}"));
    }
    let levels = read_levels(gpu, &read, &layout)?;
    Pyramid::from_levels(levels).map_err(|e| e.to_string())
}
