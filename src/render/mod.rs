//! The collector-area renderer (paper sections 6–8): [`render`] turns a
//! [`Scene`] into a multi-layer [`Film`] with the per-pixel [`kernel`]; the
//! post-processing stages (aerial perspective, tone mapping) live in [`post`].
//!
//! Conventions: see [`kernel`] and `docs/algorithm.md` (cos θ = 1 forward,
//! lengths in metres, the canonical function's lengths in optical depths of
//! κ = N0 π r_e², eq. 4). Tiles are shaded in parallel with rayon and merged
//! in a fixed order: the output is bit-identical for any thread count.

pub mod kernel;
pub mod phase_cache;
pub mod post;
pub mod sequence;
mod stride;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::Vec3;

use crate::data::{self, DataSource, Shipped};
use crate::film::{Film, DEFAULT_LAYER};
use crate::geometry::CloudGeometry;
use crate::lightmaps::{LightMapSettings, LightMaps, OpticalDepthMap};
use crate::optics::lut::{RgbPhaseLut, LUT_SIZE};
use crate::optics::table_file::PhaseTableFile;
use crate::progress::Progress;
use crate::scene::{Scene, Transport};
use crate::transport::{CanonicalModel, FitModel, Group, TransportTable};
use crate::{Error, Result};
use kernel::{CameraRig, Kernel, KernelParams, Light, PixelOut, MS_GROUPS};

/// The shipped transport table, relative to the repository root (embedded:
/// [`crate::data::TRANSPORT_TABLE`]).
pub const DEFAULT_TABLE: &str = "data/transport.ctt";

/// The shared, scene-independent (per droplet distribution) resources of a
/// render: the canonical transport model and the RGB phase texture. Build
/// once and reuse across frames or renders.
#[derive(Clone)]
pub struct Assets {
    /// Canonical transport function: the raw table or the compact fit (`render.transport`).
    pub model: Arc<dyn CanonicalModel>,
    /// Full-Mie RGB phase texture (650, 550, 450 nm) for single scattering.
    pub phase: Arc<RgbPhaseLut>,
}

/// Finds the transport table: `path` if given, else `transport.ctt` in the
/// `CLOUDREF_DATA` directory, else the table built into the binary
/// ([`crate::data`]; the working directory is not searched).
pub fn resolve_table(path: Option<&Path>) -> DataSource {
    resolve_data(path, &data::TRANSPORT_TABLE)
}

/// The shipped compact fit (`transport = "fit"`), relative to the repository
/// root (embedded: [`crate::data::TRANSPORT_FIT`]).
pub const DEFAULT_FIT: &str = "data/transport-fit.ctf";

/// Finds a shipped data file: `path` if given, else the file of that name in
/// the `CLOUDREF_DATA` directory, else the copy built into the binary.
pub fn resolve_data(path: Option<&Path>, shipped: &'static Shipped) -> DataSource {
    DataSource::resolve(path, shipped)
}

/// Loads the complete transport table found by [`resolve_table`].
pub fn load_table(path: Option<&Path>) -> Result<TransportTable> {
    let src = resolve_table(path);
    match src {
        // the binary's own copy: every check but the file checksum
        DataSource::Embedded(_) => {
            TransportTable::from_shipped_bytes_complete(&src.bytes()?, &src.label())
        }
        DataSource::File { .. } => TransportTable::from_bytes_complete(&src.bytes()?, &src.label()),
    }
}

/// Loads the compact fit found by [`resolve_data`] (default `data/transport-fit.ctf`).
pub fn load_fit(path: Option<&Path>) -> Result<FitModel> {
    let src = resolve_data(path, &data::TRANSPORT_FIT);
    FitModel::from_bytes(&src.bytes()?, &src.label())
}

impl Assets {
    /// Loads the transport model the scene asks for and the RGB phase texture
    /// of its droplets: from `cloud.optics_table` when set, else the shipped
    /// `data/phase-rgb-default.lut` when the droplets match it exactly
    /// (bit-identical to computing it, [`phase_cache`]), else computed.
    pub fn prepare(scene: &Scene, table: Option<&Path>) -> Result<Assets> {
        let model: Arc<dyn CanonicalModel> = match scene.render.transport {
            Transport::Table => Arc::new(load_table(table)?),
            // `table` names the model file whichever model the scene asks for.
            Transport::Fit => Arc::new(load_fit(table)?),
        };
        let phase = match &scene.cloud.optics_table {
            Some(p) => {
                let f = PhaseTableFile::read(p)?;
                if f.wavelengths_nm.len() != 3 {
                    return Err(Error::input(
                        p,
                        "wavelengths_nm",
                        format!(
                            "has {} wavelengths, the renderer needs 3 (R, G, B)",
                            f.wavelengths_nm.len()
                        ),
                        "write it with cloudref optics dsd --wavelengths-nm 650,550,450",
                    ));
                }
                let t = [f.tabulated(0)?, f.tabulated(1)?, f.tabulated(2)?];
                let w = [
                    f.wavelengths_nm[0],
                    f.wavelengths_nm[1],
                    f.wavelengths_nm[2],
                ];
                RgbPhaseLut::new([&t[0], &t[1], &t[2]], w, LUT_SIZE)?
            }
            // The shipped texture when the droplets match it exactly, else computed.
            None => phase_cache::phase_lut(&scene.cloud.droplets(), None)?.0,
        };
        Ok(Assets {
            model,
            phase: Arc::new(phase),
        })
    }
}

/// Per-render options beyond the scene file (defaults: the scene's size and
/// time, the shipped table, AOV group 0 = "2", no progress bar).
#[derive(Clone, Debug, Default)]
pub struct RenderSettings {
    /// Image width (default: the scene's camera.width).
    pub width: Option<u32>,
    /// Image height (default: the scene's camera.height).
    pub height: Option<u32>,
    /// Transport table path (default [`resolve_table`]).
    pub table: Option<PathBuf>,
    /// Group index 0..8 (into the 8 multiple-scattering groups) whose
    /// collector, σ, d, t are written to the `collector` layer.
    pub aov_group: usize,
    /// Animation time (default: the scene's `time`).
    pub time: Option<f32>,
    /// Show a progress bar (on a terminal).
    pub progress: bool,
    /// Which processor runs the per-pixel kernel (default: the CPU;
    /// [`crate::gpu`]).
    pub backend: crate::gpu::Backend,
    /// Who builds the light maps when the GPU runs the kernel (default:
    /// the GPU; [`crate::gpu::MapsOn::Cpu`] is the stage form).
    pub gpu_maps: crate::gpu::MapsOn,
    /// Fill only the main layer (RGBA), not the AOVs (default: every layer):
    /// what a PNG needs, at 4 of the film's 61 channels. The image and the
    /// statistics are the same bits either way.
    pub main_layer_only: bool,
    /// The distance-field cache directory (default: none, every build from
    /// scratch; `cloudref render` uses [`crate::geometry::field_cache::default_dir`]).
    pub cache_dir: Option<PathBuf>,
}

/// The multiple-scattering group names (`"2"`, `"3-4"`, …, `"31+"`).
pub fn ms_group_names() -> [&'static str; MS_GROUPS] {
    std::array::from_fn(|g| Group::multiple(g).label())
}

/// Parses a group name (`"3-4"`) or index (`"2"` is the group named "2").
pub fn parse_group(name: &str) -> Result<usize> {
    ms_group_names()
        .iter()
        .position(|g| *g == name)
        .ok_or_else(|| {
            Error::arg(
                "--aov-group",
                format!("unknown group {name:?}"),
                format!("use one of {}", ms_group_names().join(", ")),
            )
        })
}

/// Convergence statistics of the sun's collector searches.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RenderStats {
    /// Pixels where a collector search ran (the sun's, for at least one
    /// group); `converged_share` and `mean_iterations` are over the
    /// searches that ran, per group.
    pub ms_pixels: u64,
    /// Pixels of which at least one light's group transport was
    /// interpolated from the `render.ms_stride` lattice (0 with stride 1).
    pub ms_interpolated_pixels: u64,
    /// The (pixel, light, group) transports interpolated instead of
    /// searched (0 with stride 1).
    pub ms_interpolated_transports: u64,
    /// Per group: share of those pixels whose search converged within the cap.
    pub converged_share: [f64; MS_GROUPS],
    /// Per group: mean iterations.
    pub mean_iterations: [f64; MS_GROUPS],
    /// Wall seconds spent building the cloud (mesh, BVH, distance field); 0 in [`render_cloud`].
    pub cloud_s: f64,
    /// What the distance-field cache did for this frame's cloud.
    pub cloud_cache: crate::geometry::field_cache::CacheUse,
    /// Wall seconds spent building the light maps (sun, sky, ground).
    pub maps_s: f64,
    /// Wall seconds spent in the per-pixel kernel.
    pub kernel_s: f64,
    /// Which backend ran the kernel, and why `auto` fell back to the CPU.
    pub backend: crate::gpu::BackendInfo,
}

/// A rendered frame: the film (layers below) and statistics.
///
/// Layers: `""` (R, G, B, A: final linear radiance, A = opacity), `single`
/// (R, G, B), `group.<name>` (R, G, B) for each multiple-scattering group,
/// `iters` and `step` and `converged` (channels = the 8 group names; the
/// sun's search), `collector` (cx, cy, cz, sigma, d, t for the AOV group:
/// world metres, d and t in optical depths), and with `render.ms_stride > 1`
/// `interpolated` (channels = the group names: how many lights' transports
/// of the group were interpolated from the lattice, not searched).
pub struct RenderOutput {
    /// The image and AOVs.
    pub film: Film,
    /// Convergence statistics.
    pub stats: RenderStats,
}

/// The image size of a render, after checking the settings (size in
/// 1..=16384, AOV group in range) — done before any expensive work.
pub fn check_settings(scene: &Scene, settings: &RenderSettings) -> Result<(u32, u32)> {
    let w = settings.width.unwrap_or(scene.camera.width);
    let h = settings.height.unwrap_or(scene.camera.height);
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(Error::arg(
            "--width/--height",
            format!("{w}×{h} is outside 1..=16384"),
            "use e.g. --width 800 --height 600",
        ));
    }
    if settings.aov_group >= MS_GROUPS {
        return Err(Error::arg(
            "--aov-group",
            "group index out of range",
            "use 0..8",
        ));
    }
    Ok((w, h))
}

/// Renders `scene` with the shipped (or given) table; see [`render_with`].
pub fn render(scene: &Scene, settings: &RenderSettings) -> Result<RenderOutput> {
    check_settings(scene, settings)?;
    let assets = Assets::prepare(scene, settings.table.as_deref())?;
    render_with(scene, settings, &assets)
}

/// Builds the cloud and light maps for the frame and renders it with `assets`.
pub fn render_with(
    scene: &Scene,
    settings: &RenderSettings,
    assets: &Assets,
) -> Result<RenderOutput> {
    let time = settings.time.unwrap_or(scene.time);
    let t0 = std::time::Instant::now();
    let (cloud, cache) =
        CloudGeometry::build_at_cached(scene, time, settings.cache_dir.as_deref())?;
    let cloud_s = t0.elapsed().as_secs_f64();
    let mut out = render_cloud(scene, settings, assets, &cloud)?;
    out.stats.cloud_s = cloud_s;
    out.stats.cloud_cache = cache;
    Ok(out)
}

/// Everything the per-pixel kernel reads for one frame besides the cloud and
/// the assets: the camera rig, the light maps of the sun, sky and ground
/// lights (those the scene enables), and the uniforms. Build it with
/// [`Frame::prepare`], then shade with [`Frame::with_kernel`] — the way
/// [`render_cloud`] and the convergence tools drive the same kernel.
pub struct Frame {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The camera.
    pub rig: CameraRig,
    /// Sun maps, direction toward the sun and irradiance.
    pub sun: (LightMaps, Vec3, Vec3),
    /// Sky light maps (toward +y) and irradiance, when the sky is on.
    pub sky: Option<(LightMaps, Vec3)>,
    /// Ground light maps (toward −y) and irradiance, when the ground light is on.
    pub ground: Option<(LightMaps, Vec3)>,
    /// The kernel's uniforms.
    /// Its `order1` is `None` here; [`Frame::with_kernel`] sets it from the
    /// assets' phase texture when the scene asks for the truncated order 1.
    pub params: KernelParams,
    /// `render.order1 = "truncated"`.
    pub truncated_order1: bool,
    /// `render.order1_lights = "all"`: the sky and ground lights are
    /// single-scattered too (the sun always is).
    pub single_all_lights: bool,
    /// `render.diffuse_iterations` (default `render.iterations`): the sky and
    /// ground lights' cap on search iterations.
    pub diffuse_iterations: u32,
    /// The optical-depth maps of the sun, sky and ground lights
    /// (`render.order1_attenuation = "density"` with a Hypertexture; `None`
    /// where a light is not single-scattered or the depth maps' l is used).
    pub taus: [Option<OpticalDepthMap>; 3],
    /// The coverage tables of the sun, sky and ground lights
    /// (`render.model = "finite"`; `None` for the paper's model or an
    /// absent light).
    pub coverage: [Option<crate::lightmaps::CoverageSat>; 3],
    /// Wall seconds spent building the light maps.
    pub maps_s: f64,
}

impl Frame {
    /// Checks the settings, fits the camera and builds the light maps of
    /// `cloud` for `scene`'s sun, sky and ground lights.
    pub fn prepare(
        scene: &Scene,
        settings: &RenderSettings,
        cloud: &CloudGeometry,
    ) -> Result<Frame> {
        Frame::prepare_with(scene, settings, cloud, &LightMaps::build_cloud)
    }

    /// [`Frame::prepare`] with the light maps of each light built by `build`
    /// (cloud, direction toward the light, resolution): the CPU's
    /// [`LightMaps::build_cloud`], or the GPU's.
    pub fn prepare_with(
        scene: &Scene,
        settings: &RenderSettings,
        cloud: &CloudGeometry,
        build: &(dyn Fn(&CloudGeometry, Vec3, &LightMapSettings) -> Result<LightMaps> + Sync),
    ) -> Result<Frame> {
        let (w, h) = check_settings(scene, settings)?;
        let cam = &scene.camera;
        let rig = CameraRig::new(cam.position, cam.look_at, cam.up, cam.fov_deg, w, h).ok_or_else(
            || {
                Error::input(
                    &scene.source,
                    "camera",
                    "position, look_at and up give no view frame",
                    "make look_at differ from position and up not parallel to the view",
                )
            },
        )?;
        let lm = LightMapSettings::from_scene(scene)?;
        // `render.diffuse_lightmap_resolution`: the sky and ground lights'
        // maps (left out: the sun's resolution)
        let lm_diffuse = LightMapSettings::diffuse_from_scene(scene)?;
        let t_maps = std::time::Instant::now();
        let sun_dir = scene.sun.to_sun();
        // The three builds run side by side (rayon::join): each is
        // parallel over bands internally, and joining them fills the cores
        // that one build's last bands leave idle. Every build is
        // deterministic, so the maps are the same bits as built in turn.
        let build_opt = |on: bool, dir: Vec3| -> Result<Option<LightMaps>> {
            if on {
                build(cloud, dir, &lm_diffuse).map(Some)
            } else {
                Ok(None)
            }
        };
        let (sun_maps, (sky_maps, ground_maps)) = rayon::join(
            || build(cloud, sun_dir, &lm),
            || {
                rayon::join(
                    || build_opt(scene.sky.enabled, Vec3::Y),
                    || build_opt(scene.ground_light.enabled, -Vec3::Y),
                )
            },
        );
        let sun_maps = sun_maps?;
        let sky = sky_maps?.map(|m| (m, scene.sky.color));
        let ground = ground_maps?.map(|m| (m, scene.ground_light.color));
        // `render.order1_attenuation = "density"`: an optical-depth map per
        // single-scattered light, only where a Hypertexture makes the
        // density differ from the depth maps' full density below ρ0.
        let all = scene.render.order1_lights == crate::scene::Order1Lights::All;
        let march = (scene.render.order1_attenuation == crate::scene::Order1Attenuation::Density
            && scene.render.single_scattering)
            .then(|| crate::lightmaps::cloud_march(cloud))
            .flatten();
        let tau_of = |m: Option<&LightMaps>| -> Result<Option<OpticalDepthMap>> {
            match (m, &march) {
                (Some(m), Some(h)) => {
                    OpticalDepthMap::build(cloud.mesh(), m.frame(), h, cloud.extinction()).map(Some)
                }
                _ => Ok(None),
            }
        };
        let (sun_tau, (sky_tau, ground_tau)) = rayon::join(
            || tau_of(Some(&sun_maps)),
            || {
                rayon::join(
                    || tau_of(sky.as_ref().filter(|_| all).map(|s| &s.0)),
                    || tau_of(ground.as_ref().filter(|_| all).map(|g| &g.0)),
                )
            },
        );
        let taus = [sun_tau?, sky_tau?, ground_tau?];
        // `render.model = "finite"`: each light's coverage table.
        let finite = scene.render.model == crate::scene::Model::Finite && scene.render.groups;
        let sat = |m: Option<&LightMaps>| {
            m.filter(|_| finite)
                .map(crate::lightmaps::CoverageSat::build)
        };
        let coverage = [
            sat(Some(&sun_maps)),
            sat(sky.as_ref().map(|s| &s.0)),
            sat(ground.as_ref().map(|g| &g.0)),
        ];
        let maps_s = t_maps.elapsed().as_secs_f64();
        let atm = &scene.atmosphere;
        let params = KernelParams {
            kappa: cloud.extinction(),
            rho0: cloud.iso_level(),
            shading_depth: scene.render.shading_depth.unwrap_or(f32::INFINITY),
            march_steps: scene.render.march_steps,
            iterations: scene.render.iterations,
            tolerance: scene.render.tolerance,
            sigma0: scene.render.sigma0_m,
            extend_slab: scene.render.slab_depth == crate::scene::SlabDepth::Extend,
            anderson: scene.render.search == crate::scene::SearchScheme::Anderson,
            single_scattering: scene.render.single_scattering,
            // set from the phase texture by `with_kernel`
            order1: None,
            multiple_scattering: scene.render.groups,
            aerial: atm.aerial_perspective.then_some(post::AerialParams {
                beta_rayleigh: atm.beta_rayleigh,
                beta_mie: atm.beta_mie,
                g_mie: atm.g_mie,
            }),
            ground: scene
                .ground
                .enabled
                .then_some((scene.ground.height, scene.ground.albedo)),
            background: background_radiance(scene),
            sky_irradiance: if scene.sky.enabled {
                scene.sky.color
            } else {
                Vec3::ZERO
            },
            camera_inside: cloud.bvh().contains(cam.position),
            aov_group: settings.aov_group,
        };
        Ok(Frame {
            width: w,
            height: h,
            rig,
            sun: (sun_maps, sun_dir, scene.sun.irradiance),
            sky,
            ground,
            params,
            truncated_order1: scene.render.order1 == crate::scene::Order1::Truncated,
            single_all_lights: scene.render.order1_lights == crate::scene::Order1Lights::All,
            diffuse_iterations: scene
                .render
                .diffuse_iterations
                .unwrap_or(scene.render.iterations),
            taus,
            coverage,
            maps_s,
        })
    }

    /// The lights in kernel order: sun (single-scattered), then sky, ground
    /// (single-scattered with `render.order1_lights = "all"`).
    pub fn lights(&self) -> Vec<Light<'_>> {
        let mut lights = vec![Light {
            maps: &self.sun.0,
            to_light: self.sun.1,
            irradiance: self.sun.2,
            single: true,
            tau: self.taus[0].as_ref(),
            coverage: self.coverage[0].as_ref(),
            iterations: self.params.iterations,
        }];
        if let Some((m, e)) = &self.sky {
            lights.push(Light {
                maps: m,
                to_light: Vec3::Y,
                irradiance: *e,
                single: self.single_all_lights,
                tau: self.taus[1].as_ref(),
                coverage: self.coverage[1].as_ref(),
                iterations: self.diffuse_iterations,
            });
        }
        if let Some((m, e)) = &self.ground {
            lights.push(Light {
                maps: m,
                to_light: -Vec3::Y,
                irradiance: *e,
                single: self.single_all_lights,
                tau: self.taus[2].as_ref(),
                coverage: self.coverage[2].as_ref(),
                iterations: self.diffuse_iterations,
            });
        }
        lights
    }

    /// Runs `f` with the frame's kernel over `cloud` and `assets`.
    pub fn with_kernel<R>(
        &self,
        cloud: &CloudGeometry,
        assets: &Assets,
        f: impl FnOnce(&Kernel) -> R,
    ) -> R {
        let lights = self.lights();
        let mut params = self.params;
        if self.truncated_order1 {
            params.order1 = Some(kernel::Order1Split::for_phase(&assets.phase));
        }
        let k = Kernel {
            cloud,
            model: assets.model.as_ref(),
            phase: assets.phase.as_ref(),
            lights: &lights,
            camera: self.rig,
            params,
        };
        f(&k)
    }
}

/// Renders an already built cloud (light maps rebuilt: they depend on the sun).
pub fn render_cloud(
    scene: &Scene,
    settings: &RenderSettings,
    assets: &Assets,
    cloud: &CloudGeometry,
) -> Result<RenderOutput> {
    use crate::gpu::{Backend, BackendInfo};
    let mut fallback = None;
    let frame = match settings.backend {
        Backend::Cpu => Frame::prepare(scene, settings, cloud)?,
        b => match gpu_frame(scene, settings, assets, cloud) {
            Ok(f) => f,
            Err(e) if b == Backend::Auto => {
                fallback = Some(e.why);
                Frame::prepare(scene, settings, cloud)?
            }
            Err(e) => return Err(Error::arg("--backend", format!("gpu: {}", e.why), e.fix)),
        },
    };
    frame.with_kernel(cloud, assets, |k| {
        let fallback = match settings.backend {
            Backend::Cpu => None,
            _ if fallback.is_some() => fallback,
            b => match gpu_film(scene, settings, assets, &frame, k) {
                Ok(out) => return Ok(out),
                Err(e) if b == Backend::Auto => Some(e.why),
                Err(e) => return Err(Error::arg("--backend", format!("gpu: {}", e.why), e.fix)),
            },
        };
        let mut out = shade_film(scene, settings, assets, &frame, k)?;
        out.stats.backend = BackendInfo::cpu(settings.backend, fallback);
        Ok(out)
    })
}

/// The frame with its light maps built where `settings.gpu_maps` says: on
/// the GPU (after the checks that the GPU kernel can render the scene at
/// all), or on the CPU; `Err` says why the GPU cannot.
#[cfg(feature = "gpu")]
fn gpu_frame(
    scene: &Scene,
    settings: &RenderSettings,
    assets: &Assets,
    cloud: &CloudGeometry,
) -> std::result::Result<Frame, crate::gpu::Unavailable> {
    use crate::gpu::{MapsOn, Unavailable};
    if settings.gpu_maps == MapsOn::Cpu {
        return Frame::prepare(scene, settings, cloud)
            .map_err(|e| Unavailable::scene(e.to_string()));
    }
    if let Some(why) = crate::gpu::unsupported(scene, assets.model.as_ref()) {
        return Err(Unavailable::scene(why));
    }
    let gpu = crate::gpu::device::shared(0, settings.backend == crate::gpu::Backend::Gpu)
        .map_err(Unavailable::adapter)?;
    let build = |c: &CloudGeometry, dir: Vec3, lm: &LightMapSettings| {
        crate::gpu::maps::build_cloud(&gpu, c, dir, lm)
            .map_err(|e| Error::arg("--gpu-maps gpu", e, "use --gpu-maps cpu"))
    };
    Frame::prepare_with(scene, settings, cloud, &build).map_err(|e| Unavailable::run(e.to_string()))
}

/// Without the `gpu` feature there is no GPU backend.
#[cfg(not(feature = "gpu"))]
fn gpu_frame(
    _scene: &Scene,
    _settings: &RenderSettings,
    _assets: &Assets,
    _cloud: &CloudGeometry,
) -> std::result::Result<Frame, crate::gpu::Unavailable> {
    Err(crate::gpu::Unavailable {
        why: "this build has no GPU backend (built without the gpu cargo feature)".to_string(),
        fix: "build with the default features (cargo build --release), or use --backend cpu",
    })
}

/// The frame on the GPU backend; `Err` says why it cannot run there.
#[cfg(feature = "gpu")]
fn gpu_film(
    scene: &Scene,
    settings: &RenderSettings,
    assets: &Assets,
    frame: &Frame,
    k: &Kernel,
) -> std::result::Result<RenderOutput, crate::gpu::Unavailable> {
    use crate::gpu::Unavailable;
    if let Some(why) = crate::gpu::unsupported(scene, assets.model.as_ref()) {
        return Err(Unavailable::scene(why));
    }
    let model = crate::gpu::kernel::Model::of(assets.model.as_ref()).ok_or_else(|| {
        Unavailable::scene(format!(
            "the GPU kernel evaluates the raw table and the compact fit, not the {} model",
            assets.model.name()
        ))
    })?;
    crate::gpu::kernel::check_fits(k).map_err(Unavailable::scene)?;
    let ms = crate::gpu::kernel::MsStride {
        stride: scene.render.ms_stride,
        tolerance: scene.render.ms_tolerance,
    };
    let gpu = crate::gpu::device::shared(
        crate::gpu::kernel::largest_buffer(k, model, ms),
        settings.backend == crate::gpu::Backend::Gpu,
    )
    .map_err(Unavailable::adapter)?;
    let (mut film, ids) = FilmLayers::new(scene, settings, assets, frame.width, frame.height)
        .map_err(|e| Unavailable::scene(e.to_string()))?;
    let t_kernel = std::time::Instant::now();
    let counts =
        crate::gpu::kernel::shade(&gpu, k, model, &mut film, &ids, ms).map_err(Unavailable::run)?;
    let mut stats = counts.stats();
    stats.maps_s = frame.maps_s;
    stats.kernel_s = t_kernel.elapsed().as_secs_f64();
    stats.backend = crate::gpu::device::info_of(&gpu, settings.backend);
    stats.backend.maps = Some(settings.gpu_maps.name().to_string());
    Ok(RenderOutput { film, stats })
}

/// Without the `gpu` feature there is no GPU backend.
#[cfg(not(feature = "gpu"))]
fn gpu_film(
    _scene: &Scene,
    _settings: &RenderSettings,
    _assets: &Assets,
    _frame: &Frame,
    _k: &Kernel,
) -> std::result::Result<RenderOutput, crate::gpu::Unavailable> {
    Err(crate::gpu::Unavailable {
        why: "this build has no GPU backend (built without the gpu cargo feature)".to_string(),
        fix: "build with the default features (cargo build --release), or use --backend cpu",
    })
}

/// The layers of a rendered film (the [`RenderOutput`] docs), as both
/// backends write them: the main layer, and the AOVs unless the settings
/// leave them out ([`RenderSettings::main_layer_only`]).
pub(crate) struct FilmLayers {
    pub rgba: crate::film::LayerId,
    pub aovs: Option<AovLayers>,
}

/// The AOV layers of a film.
pub(crate) struct AovLayers {
    pub single: crate::film::LayerId,
    pub groups: Vec<crate::film::LayerId>,
    pub iters: crate::film::LayerId,
    pub step: crate::film::LayerId,
    pub conv: crate::film::LayerId,
    pub coll: crate::film::LayerId,
    /// `render.ms_stride > 1`: per group, the lights interpolated.
    pub interp: Option<crate::film::LayerId>,
}

/// The most words [`pixel_words`] writes for one pixel.
pub(crate) const PIXEL_WORDS: usize = 4 + 3 + 3 * MS_GROUPS + 4 * MS_GROUPS + 6;

/// One pixel's film words, in the order of [`FilmLayers::set_words`]: RGBA,
/// then (with the AOVs) single, the groups' RGB, the sun's iterations,
/// steps and converged flags, the AOV group's collector, and (with
/// `render.ms_stride > 1`) the interpolated counts; `out.len()` words of
/// them (`FilmLayers::words`).
pub(crate) fn pixel_words(px: &PixelOut, ag: usize, out: &mut [f32]) {
    let s = &px.search[ag];
    let words = [px.rgb.x, px.rgb.y, px.rgb.z, px.alpha]
        .into_iter()
        .chain(px.single.to_array())
        .chain(px.groups.iter().flat_map(|g| g.to_array()))
        .chain(px.search.iter().map(|r| r.iterations as f32))
        .chain(px.search.iter().map(|r| r.step))
        .chain(
            px.search
                .iter()
                .map(|r| if r.converged { 1.0 } else { 0.0 }),
        )
        .chain([s.c.x, s.c.y, s.c.z, s.sigma, s.d_tau, s.t_tau])
        .chain(px.interpolated.iter().map(|&v| v as f32));
    for (o, v) in out.iter_mut().zip(words) {
        *o = v;
    }
}

impl FilmLayers {
    /// The words of one pixel of this film ([`pixel_words`]).
    pub(crate) fn words(&self) -> usize {
        match &self.aovs {
            None => 4,
            Some(a) => PIXEL_WORDS - 8 + if a.interp.is_some() { 8 } else { 0 },
        }
    }

    /// Writes one pixel's [`pixel_words`] into the tile.
    pub(crate) fn set_words(&self, t: &mut crate::film::Tile, x: usize, y: usize, w: &[f32]) {
        self.split_words(w, |id, v| t.set(id, x, y, v));
    }

    /// Hands each layer its slice of one pixel's words (the order of
    /// [`pixel_words`], which is also the GPU kernel's output order).
    fn split_words(&self, w: &[f32], mut put: impl FnMut(crate::film::LayerId, &[f32])) {
        put(self.rgba, &w[0..4]);
        let Some(a) = &self.aovs else {
            return;
        };
        put(a.single, &w[4..7]);
        for (g, id) in a.groups.iter().enumerate() {
            put(*id, &w[7 + 3 * g..10 + 3 * g]);
        }
        let o = 7 + 3 * MS_GROUPS;
        put(a.iters, &w[o..o + MS_GROUPS]);
        let o = o + MS_GROUPS;
        put(a.step, &w[o..o + MS_GROUPS]);
        let o = o + MS_GROUPS;
        put(a.conv, &w[o..o + MS_GROUPS]);
        let o = o + MS_GROUPS;
        put(a.coll, &w[o..o + 6]);
        if let Some(id) = a.interp {
            let o = o + 6;
            put(id, &w[o..o + MS_GROUPS]);
        }
    }

    /// A `w`×`h` film with its layers and the attributes of the render.
    pub(crate) fn new(
        scene: &Scene,
        settings: &RenderSettings,
        assets: &Assets,
        w: u32,
        h: u32,
    ) -> Result<(Film, FilmLayers)> {
        let names = ms_group_names();
        let mut film = Film::new(w as usize, h as usize)?;
        let rgba = film.add_layer(DEFAULT_LAYER, &["R", "G", "B", "A"])?;
        let aovs = if settings.main_layer_only {
            None
        } else {
            let single = film.add_layer("single", &["R", "G", "B"])?;
            let mut groups = Vec::with_capacity(MS_GROUPS);
            for n in names {
                groups.push(film.add_layer(&format!("group.{n}"), &["R", "G", "B"])?);
            }
            let iters = film.add_layer("iters", &names)?;
            let step = film.add_layer("step", &names)?;
            let conv = film.add_layer("converged", &names)?;
            let coll = film.add_layer("collector", &["cx", "cy", "cz", "sigma", "d", "t"])?;
            let interp = if scene.render.ms_stride > 1 {
                Some(film.add_layer("interpolated", &names)?)
            } else {
                None
            };
            Some(AovLayers {
                single,
                groups,
                iters,
                step,
                conv,
                coll,
                interp,
            })
        };
        film.set_attribute("cloudref.scene", &scene.source.display().to_string());
        film.set_attribute("cloudref.transport", assets.model.name());
        film.set_attribute("cloudref.aov_group", names[settings.aov_group]);
        Ok((film, FilmLayers { rgba, aovs }))
    }

    /// Writes one pixel of the GPU kernel's output words (RGBA, single, the
    /// 8 groups' RGB, iters, step, converged, collector, in that order).
    #[cfg(feature = "gpu")]
    pub(crate) fn write(&self, film: &mut Film, x: usize, y: usize, px: &[f32]) {
        self.split_words(px, |id, v| film.layer_mut(id).set_pixel(x, y, v));
    }
}

/// The convergence counts of a render, summed pixel by pixel: integers, so
/// the sum is the same in any order (tiles, threads).
#[derive(Default)]
pub(crate) struct SearchCounts {
    ms_pixels: u64,
    interpolated: u64,
    interpolated_lanes: u64,
    searched: [u64; MS_GROUPS],
    converged: [u64; MS_GROUPS],
    iterations: [u64; MS_GROUPS],
}

impl SearchCounts {
    /// Adds one pixel's searches (iteration counts and converged flags of
    /// the 8 groups): a group counts where its search ran at least once, a
    /// pixel where one of its groups did. Without `render.ms_stride` every
    /// group of a pixel runs or none does.
    pub(crate) fn add(
        &mut self,
        iterations: impl Fn(usize) -> u32,
        converged: impl Fn(usize) -> bool,
    ) {
        let mut any = false;
        for g in 0..MS_GROUPS {
            if iterations(g) == 0 {
                continue;
            }
            any = true;
            self.searched[g] += 1;
            self.converged[g] += converged(g) as u64;
            self.iterations[g] += iterations(g) as u64;
        }
        self.ms_pixels += any as u64;
    }

    /// Adds one pixel's searches and interpolated transports.
    pub(crate) fn add_pixel(&mut self, px: &PixelOut) {
        self.add_interpolated(&px.interpolated);
        self.add(|g| px.search[g].iterations, |g| px.search[g].converged);
    }

    /// Adds one pixel's interpolated transports (per group, the number of
    /// lights interpolated).
    pub(crate) fn add_interpolated(&mut self, per_group: &[u8; MS_GROUPS]) {
        let n: u64 = per_group.iter().map(|&v| v as u64).sum();
        self.interpolated += (n > 0) as u64;
        self.interpolated_lanes += n;
    }

    pub(crate) fn merge(&mut self, o: &SearchCounts) {
        self.ms_pixels += o.ms_pixels;
        self.interpolated += o.interpolated;
        self.interpolated_lanes += o.interpolated_lanes;
        for g in 0..MS_GROUPS {
            self.searched[g] += o.searched[g];
            self.converged[g] += o.converged[g];
            self.iterations[g] += o.iterations[g];
        }
    }

    /// The statistics of these counts.
    pub(crate) fn stats(&self) -> RenderStats {
        let mut s = RenderStats {
            ms_pixels: self.ms_pixels,
            ms_interpolated_pixels: self.interpolated,
            ms_interpolated_transports: self.interpolated_lanes,
            ..RenderStats::default()
        };
        for g in 0..MS_GROUPS {
            let m = self.searched[g].max(1) as f64;
            s.converged_share[g] = self.converged[g] as f64 / m;
            s.mean_iterations[g] = self.iterations[g] as f64 / m;
        }
        s
    }
}

fn shade_film(
    scene: &Scene,
    settings: &RenderSettings,
    assets: &Assets,
    frame: &Frame,
    k: &Kernel,
) -> Result<RenderOutput> {
    let (w, h) = (frame.width, frame.height);
    let maps_s = frame.maps_s;
    let (mut film, ids) = FilmLayers::new(scene, settings, assets, w, h)?;
    let tile = scene.render.tile_size.max(1) as usize;
    let n_tiles = film.tile_rects(tile).len() as u64;
    let progress = if settings.progress {
        Progress::new(n_tiles, "render")
    } else {
        Progress::hidden()
    };
    let ag = settings.aov_group;
    let counts = std::sync::Mutex::new(SearchCounts::default());
    let t_kernel = std::time::Instant::now();
    // `render.ms_stride`: the lattice pixels shaded first (stride.rs).
    let stride = scene.render.ms_stride;
    let lattice = (stride > 1).then(|| {
        let (l, c) = stride::Lattice::shade(k, w, h, stride, scene.render.ms_tolerance, &ids, ag);
        counts.lock().unwrap_or_else(|e| e.into_inner()).merge(&c);
        l
    });
    let nw = ids.words();
    film.render_tiles(tile, |t| {
        let r = t.rect();
        let mut local = SearchCounts::default();
        let mut words = [0f32; PIXEL_WORDS];
        for y in r.y0..r.y0 + r.height {
            for x in r.x0..r.x0 + r.width {
                let (x32, y32) = (x as u32, y as u32);
                if let Some(stored) = lattice.as_ref().and_then(|l| l.stored(x32, y32)) {
                    ids.set_words(t, x, y, stored);
                    continue;
                }
                let px: PixelOut = match &lattice {
                    Some(l) => l.pixel(k, x32, y32),
                    None => kernel::shade_pixel(k, x32, y32),
                };
                local.add_pixel(&px);
                pixel_words(&px, ag, &mut words[..nw]);
                ids.set_words(t, x, y, &words[..nw]);
            }
        }
        counts
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .merge(&local);
        progress.inc(1);
    });
    progress.finish();
    let mut stats = counts
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .stats();
    stats.maps_s = maps_s;
    stats.kernel_s = t_kernel.elapsed().as_secs_f64();
    Ok(RenderOutput { film, stats })
}

/// The radiance of the background an eye ray sees where it meets neither the
/// cloud nor the ground: the sky's, `sky.color / π` (a uniform sky of
/// horizontal irradiance E has radiance E/π), black without a sky. It lights
/// nothing: the sky's light on the cloud is the sky light.
pub fn background_radiance(scene: &Scene) -> Vec3 {
    if scene.sky.enabled {
        scene.sky.color * std::f32::consts::FRAC_1_PI
    } else {
        Vec3::ZERO
    }
}

/// The film's main layer as pixels, the tone map's parameters and the
/// log-average luminance L̄ (the inputs of [`tonemapped`] and of its GPU
/// twin, [`crate::gpu::tonemapped`]).
pub fn tonemap_inputs(scene: &Scene, film: &Film) -> Result<(Vec<Vec3>, post::ToneMapParams, f32)> {
    let main = film
        .layer_by_name(DEFAULT_LAYER)
        .ok_or_else(|| Error::arg("film", "no main layer", "render first"))?;
    let n = film.width() * film.height();
    let px: Vec<Vec3> = (0..n)
        .map(|i| Vec3::new(main.plane(0)[i], main.plane(1)[i], main.plane(2)[i]))
        .collect();
    let o = &scene.output;
    let tp = post::ToneMapParams {
        key: o.key,
        white: o.white,
        exposure: o.exposure,
    };
    let lavg = post::log_average_luminance(&px, o.exposure);
    Ok((px, tp, lavg))
}

/// Tone maps the film's main layer for the PNG (post.rs; Reinhard or exposure+clamp).
pub fn tonemapped(scene: &Scene, film: &Film) -> Result<crate::film::Layer> {
    let (_, _, lavg) = tonemap_inputs(scene, film)?;
    tonemapped_at(scene, film, lavg)
}

/// [`tonemapped`] at a given log-average luminance L̄ instead of the film's
/// own: two films tone-mapped at the same L̄ (one's) keep their brightness
/// ratio on screen (the gallery shows the reference at the render's L̄).
pub fn tonemapped_at(scene: &Scene, film: &Film, lavg: f32) -> Result<crate::film::Layer> {
    let (px, tp, _) = tonemap_inputs(scene, film)?;
    let o = &scene.output;
    let n = px.len();
    let mut out: Vec<f32> = Vec::with_capacity(n * 3);
    for p in &px {
        let c = match o.tone_map {
            crate::scene::ToneMap::Reinhard => post::tonemap_reinhard(*p, lavg, &tp),
            crate::scene::ToneMap::None => (*p * o.exposure).clamp(Vec3::ZERO, Vec3::ONE),
        };
        out.extend_from_slice(&c.to_array());
    }
    crate::film::Layer::from_interleaved(
        DEFAULT_LAYER,
        &["R", "G", "B"],
        film.width(),
        film.height(),
        &out,
    )
}
