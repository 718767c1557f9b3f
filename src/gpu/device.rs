//! Adapter selection: wgpu's native backends only (Vulkan, Metal, DX12).
//! Its GL backend is never requested: where Vulkan is missing it would
//! silently pick an OpenGL software adapter.

/// An opened adapter: the device, its queue and what it is.
pub(crate) struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// The kernel goes to the driver as SPIR-V whose float operations are
    /// all `NoContraction` (Vulkan with passthrough shaders: see
    /// `spirv.rs`); otherwise as WGSL, which the driver may rewrite.
    pub exact_spirv: bool,
    /// Whether a software adapter was allowed when this one was opened.
    allow_software: bool,
    /// The kernel's compiled pipeline and its bind group layout, built on
    /// the first frame and kept for the next (an animation, a bench).
    pub kernel: std::sync::OnceLock<(wgpu::ComputePipeline, wgpu::BindGroupLayout)>,
    /// The light-map pipelines (`maps.rs`), built on the first GPU-built maps.
    pub maps: std::sync::OnceLock<super::maps::Pipelines>,
    /// The tone map's pipeline (`tonemap.rs`).
    pub tonemap: std::sync::OnceLock<(wgpu::ComputePipeline, wgpu::BindGroupLayout)>,
}

/// The adapter of the last GPU frame of this process, kept open with its
/// compiled kernel: opening a device and compiling the shader take about
/// 2 s on lavapipe, per frame of an animation otherwise.
static SHARED: std::sync::Mutex<Option<std::sync::Arc<Gpu>>> = std::sync::Mutex::new(None);

/// [`open`], or the adapter a previous frame opened when it serves this one
/// (its storage-buffer limit is large enough, and it is a software adapter
/// only where `allow_software`).
pub(crate) fn shared(
    storage_bytes: u64,
    allow_software: bool,
) -> Result<std::sync::Arc<Gpu>, String> {
    let mut slot = SHARED.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(g) = slot.as_ref() {
        let fits = g.device.limits().max_storage_buffer_binding_size >= storage_bytes;
        let kind_ok =
            allow_software || !g.allow_software || g.info.device_type != wgpu::DeviceType::Cpu;
        if fits && kind_ok {
            return Ok(g.clone());
        }
    }
    let g = std::sync::Arc::new(open(storage_bytes, allow_software)?);
    *slot = Some(g.clone());
    Ok(g)
}

/// The backends ever requested.
pub(crate) fn native_backends() -> wgpu::Backends {
    wgpu::Backends::VULKAN | wgpu::Backends::METAL | wgpu::Backends::DX12
}

/// Opens the first native adapter (a discrete or integrated GPU before a
/// CPU one: wgpu's high-performance preference), with the storage-buffer
/// limits the kernel needs; `Err` says why none is usable. A software
/// adapter (a CPU Vulkan driver such as lavapipe) is taken only with
/// `allow_software` (`--backend gpu`, the tests): for `--backend auto` it
/// is slower than the CPU kernel, so auto renders on the CPU instead.
pub(crate) fn open(storage_bytes: u64, allow_software: bool) -> Result<Gpu, String> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = native_backends();
    let instance = wgpu::Instance::new(desc);
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        force_fallback_adapter: false,
        compatible_surface: None,
        apply_limit_buckets: false,
    }))
    .map_err(|e| format!("no GPU adapter on the Vulkan, Metal or DX12 backends ({e})"))?;
    let info = adapter.get_info();
    if info.device_type == wgpu::DeviceType::Cpu && !allow_software {
        return Err(format!(
            "the only adapter, {} ({}), is a software one, slower than the CPU kernel; \
             --backend gpu uses it",
            info.name, info.driver
        ));
    }
    let have = adapter.limits();
    if have.max_storage_buffer_binding_size < storage_bytes {
        return Err(format!(
            "the adapter {} binds storage buffers of at most {} bytes, the frame needs {storage_bytes}",
            info.name, have.max_storage_buffer_binding_size
        ));
    }
    // The adapter's own limits (the kernel's buffers are checked above).
    let limits = have;
    // `CLOUDREF_GPU_SHADER=wgsl` hands the driver the WGSL instead, to
    // measure what its rewrites cost (docs/gpu.md).
    let wgsl_asked = std::env::var("CLOUDREF_GPU_SHADER").is_ok_and(|v| v == "wgsl");
    let exact_spirv = info.backend == wgpu::Backend::Vulkan
        && !wgsl_asked
        && adapter
            .features()
            .contains(wgpu::Features::PASSTHROUGH_SHADERS);
    let required_features = if exact_spirv {
        wgpu::Features::PASSTHROUGH_SHADERS
    } else {
        wgpu::Features::empty()
    };
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("cloudref"),
        required_features,
        required_limits: limits,
        ..Default::default()
    }))
    .map_err(|e| format!("the adapter {} refused a device ({e})", info.name))?;
    Ok(Gpu {
        device,
        queue,
        info,
        exact_spirv,
        allow_software,
        kernel: std::sync::OnceLock::new(),
        maps: std::sync::OnceLock::new(),
        tonemap: std::sync::OnceLock::new(),
    })
}

/// The [`super::BackendInfo`] of a render on `info`'s adapter.
pub(crate) fn info_of(gpu: &Gpu, requested: super::Backend) -> super::BackendInfo {
    let info = &gpu.info;
    super::BackendInfo {
        requested: requested.name().to_string(),
        backend: "gpu".to_string(),
        adapter: Some(info.name.clone()),
        driver: Some(
            format!("{} {}", info.driver, info.driver_info)
                .trim()
                .to_string(),
        ),
        api: Some(format!("{:?}", info.backend)),
        device_type: Some(format!("{:?}", info.device_type)),
        shader: Some(
            if gpu.exact_spirv {
                "spirv-exact"
            } else {
                "wgsl"
            }
            .to_string(),
        ),
        fallback: None,
        maps: None,
    }
}
