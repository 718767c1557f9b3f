//! The GPU backend: the per-pixel kernel of [`crate::render::kernel`] as a
//! WGSL compute shader on wgpu, fed the inputs the CPU builds (`docs/gpu.md`).
//!
//! | file | contents |
//! |---|---|
//! | [`mod@self`] | [`Backend`] (the choice), [`BackendInfo`] (what ran, and why) |
//! | `device` | adapter selection (native backends only: Vulkan, Metal, DX12) |
//! | `kernel` | the inputs (light maps, table, phase texture, eye-ray segments), the pipeline, the readback into the [`crate::film::Film`] |
//! | `wgsl/` | the shader: one `.wgsl` per file of [`crate::shader`], `render/kernel` and `render/post.rs`, same function names, same f32 operations in the same order |
//! | `maps` | the light maps built on the GPU: the mesh rasterised from the light, the Hypertexture's Zmin march and the MIP pyramid in compute passes |
//!
//! The CPU finds each pixel's eye-ray segments through the mesh (the BVH
//! part of [`crate::render::kernel::shade_pixel`]) and uploads them with the
//! phase texture, the canonical table and the Hypertexture's distance field;
//! the light maps come from the GPU's own passes ([`MapsOn::Gpu`], the
//! default) or from the CPU ([`MapsOn::Cpu`], the "stage" form, whose every
//! layer equals the CPU render on an exact adapter); the shader does
//! everything else (the march, eq. 1, eq. 2, the shading point, the
//! collector searches, the sky and ground lights, the ground plane, aerial
//! perspective, the composite and every AOV). Scenes the shader does not
//! evaluate (a transport model other than the raw table and the compact
//! fit) are refused with the reason, and [`Backend::Auto`] renders them on
//! the CPU.
//!
//! Without the `gpu` cargo feature the module keeps [`Backend`] and
//! [`BackendInfo`]; [`Backend::Gpu`] is then an error and [`Backend::Auto`]
//! the CPU.

#[cfg(feature = "gpu")]
pub(crate) mod device;
#[cfg(feature = "gpu")]
pub(crate) mod fit;
#[cfg(feature = "gpu")]
pub(crate) mod kernel;
#[cfg(feature = "gpu")]
pub(crate) mod maps;
#[cfg(feature = "gpu")]
pub mod probe;
#[cfg(feature = "gpu")]
pub(crate) mod spirv;
#[cfg(feature = "gpu")]
pub(crate) mod tonemap;

use crate::{Error, Result};

/// How to install a Vulkan driver where none is found (the CPU one).
pub const INSTALL_HINT: &str = "install a Vulkan driver, e.g. the CPU one (lavapipe): \
     apt-get install -y --no-install-recommends mesa-vulkan-drivers; or use --backend cpu";

/// Which processor runs the per-pixel kernel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// The CPU kernel (the library's default: the reference).
    #[default]
    Cpu,
    /// The WGSL kernel on a GPU adapter; an error when none is usable.
    Gpu,
    /// The GPU when a hardware adapter is usable for the scene, else the
    /// CPU (the command line's default). A software adapter (lavapipe) is
    /// not taken: it is slower than the CPU kernel.
    Auto,
}

impl Backend {
    /// Parses `auto`, `cpu` or `gpu` (the `--backend` flag).
    pub fn parse(s: &str) -> Result<Backend> {
        match s {
            "auto" => Ok(Backend::Auto),
            "cpu" => Ok(Backend::Cpu),
            "gpu" => Ok(Backend::Gpu),
            _ => Err(Error::arg(
                "--backend",
                format!("unknown backend {s:?}"),
                "use auto, cpu or gpu",
            )),
        }
    }

    /// The flag's spelling.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Cpu => "cpu",
            Backend::Gpu => "gpu",
            Backend::Auto => "auto",
        }
    }
}

/// Who builds the light maps when the GPU runs the kernel (`--gpu-maps`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MapsOn {
    /// The GPU rasterises, marches and MIP-maps them (the whole pipeline on
    /// the GPU; `docs/gpu.md`, "Light maps on the GPU").
    #[default]
    Gpu,
    /// The CPU builds them and the GPU kernel reads them: the stage form,
    /// byte-identical to the CPU backend on an exact adapter.
    Cpu,
}

impl MapsOn {
    /// Parses `gpu` or `cpu` (the `--gpu-maps` flag).
    pub fn parse(s: &str) -> Result<MapsOn> {
        match s {
            "gpu" => Ok(MapsOn::Gpu),
            "cpu" => Ok(MapsOn::Cpu),
            _ => Err(Error::arg(
                "--gpu-maps",
                format!("unknown choice {s:?}"),
                "use gpu (the maps built on the GPU) or cpu (the CPU's maps fed to the GPU kernel)",
            )),
        }
    }

    /// The flag's spelling.
    pub fn name(self) -> &'static str {
        match self {
            MapsOn::Gpu => "gpu",
            MapsOn::Cpu => "cpu",
        }
    }
}

/// What ran a render's kernel (the `--json` fields `backend`, `adapter`,
/// `driver`, `fallback`).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct BackendInfo {
    /// The backend asked for (`auto`, `cpu`, `gpu`).
    pub requested: String,
    /// The backend that ran the kernel (`cpu` or `gpu`).
    pub backend: String,
    /// The GPU adapter's name, when the GPU ran it.
    pub adapter: Option<String>,
    /// The adapter's driver and its version, when the GPU ran it.
    pub driver: Option<String>,
    /// The graphics API of the adapter (`Vulkan`, `Metal`, `Dx12`).
    pub api: Option<String>,
    /// The adapter's kind (`DiscreteGpu`, `IntegratedGpu`, `VirtualGpu`,
    /// `Cpu` for a software driver such as lavapipe, `Other`).
    pub device_type: Option<String>,
    /// How the kernel reached the driver, when the GPU ran it:
    /// `spirv-exact` (SPIR-V whose every float operation is
    /// `NoContraction`, so the driver may neither fuse nor regroup it: the
    /// Vulkan path) or `wgsl` (WGSL, which the driver may rewrite: Metal,
    /// DX12, or a Vulkan driver without passthrough shaders).
    pub shader: Option<String>,
    /// Why `auto` rendered on the CPU (no adapter, or a scene feature the
    /// GPU kernel does not evaluate yet).
    pub fallback: Option<String>,
    /// Who built the light maps, when the GPU ran the kernel: `gpu` or
    /// `cpu` (`--gpu-maps`).
    pub maps: Option<String>,
}

impl BackendInfo {
    /// The CPU ran the kernel, as asked (`requested`) or after `fallback`.
    pub fn cpu(requested: Backend, fallback: Option<String>) -> BackendInfo {
        BackendInfo {
            requested: requested.name().to_string(),
            backend: "cpu".to_string(),
            fallback,
            ..BackendInfo::default()
        }
    }
}

/// Why the GPU backend could not render a frame, and how to fix it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Unavailable {
    /// What stopped it.
    pub why: String,
    /// The fix to suggest.
    pub fix: &'static str,
}

impl Unavailable {
    /// No usable adapter: install a driver.
    pub fn adapter(why: String) -> Unavailable {
        Unavailable {
            why,
            fix: INSTALL_HINT,
        }
    }

    /// A scene the GPU kernel does not evaluate.
    pub fn scene(why: String) -> Unavailable {
        Unavailable {
            why,
            fix: "render it with --backend cpu (or auto, which falls back to the CPU)",
        }
    }

    /// The adapter failed while running the kernel.
    pub fn run(why: String) -> Unavailable {
        Unavailable {
            why,
            fix: "use --backend cpu, and report the adapter and driver with the scene",
        }
    }
}

/// Why the GPU kernel cannot render `scene` with `model` as it stands, if
/// it cannot (checked before any adapter is opened).
pub fn unsupported(
    _scene: &crate::scene::Scene,
    model: &dyn crate::transport::CanonicalModel,
) -> Option<String> {
    if model.as_table().is_none() && model.as_fit().is_none() {
        return Some(format!(
            "the GPU kernel evaluates the raw table and the compact fit, not the {} model (render.transport)",
            model.name()
        ));
    }
    None
}

/// The GPU adapter [`Backend::Gpu`] would use, or why there is none
/// (opens and closes a device: for tests and diagnostics).
pub fn probe() -> std::result::Result<BackendInfo, String> {
    #[cfg(feature = "gpu")]
    {
        let gpu = device::open(0, true)?;
        Ok(device::info_of(&gpu, Backend::Gpu))
    }
    #[cfg(not(feature = "gpu"))]
    {
        Err("this build has no GPU backend (built without the gpu cargo feature)".to_string())
    }
}

/// The light maps of `cloud` for a sun toward `to_sun` built on the GPU
/// adapter `--backend gpu` uses (rasterised, marched and MIP-mapped there:
/// `docs/gpu.md`, "Light maps on the GPU"); the CPU's are
/// [`crate::lightmaps::LightMaps::build_cloud`].
pub fn light_maps(
    cloud: &crate::geometry::CloudGeometry,
    to_sun: glam::Vec3,
    settings: &crate::lightmaps::LightMapSettings,
) -> Result<crate::lightmaps::LightMaps> {
    #[cfg(feature = "gpu")]
    {
        let gpu = device::shared(0, true).map_err(gpu_error)?;
        maps::build_cloud(&gpu, cloud, to_sun, settings).map_err(gpu_error)
    }
    #[cfg(not(feature = "gpu"))]
    {
        let _ = (cloud, to_sun, settings);
        Err(gpu_error(
            "this build has no GPU backend (built without the gpu cargo feature)".to_string(),
        ))
    }
}

/// The MIP pyramid over `base` built by the GPU's MIP passes alone (the
/// rule of [`crate::lightmaps::Pyramid::from_base`], which it must match bit
/// for bit).
pub fn mip_pyramid(
    base: &crate::lightmaps::Level<{ crate::shader::lightmap::channel::COUNT }>,
) -> Result<crate::lightmaps::Pyramid<{ crate::shader::lightmap::channel::COUNT }>> {
    #[cfg(feature = "gpu")]
    {
        let gpu = device::shared(0, true).map_err(gpu_error)?;
        maps::pyramid(&gpu, base).map_err(gpu_error)
    }
    #[cfg(not(feature = "gpu"))]
    {
        let _ = base;
        Err(gpu_error(
            "this build has no GPU backend (built without the gpu cargo feature)".to_string(),
        ))
    }
}

fn gpu_error(why: String) -> Error {
    Error::arg("--backend gpu", why, INSTALL_HINT)
}

/// [`crate::render::tonemapped`] with the per-pixel operator run on the GPU
/// adapter `--backend gpu` uses (`wgsl/tonemap.wgsl`); the log-average
/// luminance is the CPU's. The same bits as the CPU's on an exact adapter
/// (tested): the PNG of a GPU render is tone-mapped there.
pub fn tonemapped(
    scene: &crate::scene::Scene,
    film: &crate::film::Film,
) -> Result<crate::film::Layer> {
    #[cfg(feature = "gpu")]
    {
        let (px, p, l_avg) = crate::render::tonemap_inputs(scene, film)?;
        let reinhard = scene.output.tone_map == crate::scene::ToneMap::Reinhard;
        let gpu = device::shared(0, true).map_err(gpu_error)?;
        let out = tonemap::tonemap(&gpu, &px, l_avg, p.key, p.white, p.exposure, reinhard)
            .map_err(gpu_error)?;
        crate::film::Layer::from_interleaved(
            crate::film::DEFAULT_LAYER,
            &["R", "G", "B"],
            film.width(),
            film.height(),
            &out,
        )
    }
    #[cfg(not(feature = "gpu"))]
    {
        let _ = (scene, film);
        Err(gpu_error(
            "this build has no GPU backend (built without the gpu cargo feature)".to_string(),
        ))
    }
}
