//! `cloudref render`: render a scene with the collector-area kernel to a
//! tone-mapped PNG and/or a linear multi-layer EXR.

use std::path::PathBuf;

use cloudref::film::{write_exr, write_png_srgb8};
use cloudref::gpu::{Backend, BackendInfo, MapsOn};
use cloudref::render::sequence::{
    check_fps, frame_time, numbered_path, render_sequence, FrameRange, Shard, DEFAULT_FPS,
};
use cloudref::render::{check_settings, parse_group, render, tonemapped, Assets, RenderSettings};
use cloudref::scene::Scene;
use cloudref::util::atomic::{check_output_path, output_format, OutputFormat};
use cloudref::{Error, Result};

/// Render a scene (paper §6–8: single scattering, 8 multiple-scattering
/// groups by collector search, sky and ground lights, aerial perspective).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// Output image; its extension picks the format: `.png` (tone-mapped
    /// 8-bit sRGB; also a name without extension) or `.exr` (the linear
    /// multi-layer EXR, as --exr). Any other image extension is refused (exit 2).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Linear multi-layer EXR (RGBA, single, group.*, iters, step, converged,
    /// collector); the name must not end in another format's extension.
    #[arg(long)]
    pub exr: Option<PathBuf>,
    /// Image width (default: camera.width).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height (default: camera.height).
    #[arg(long)]
    pub height: Option<u32>,
    /// Group whose collector c, σ, d, t go to the `collector` layer: 2, 3-4, 5-6, 7-8, 9-12, 13-18, 19-30, 31+.
    #[arg(long, default_value = "2")]
    pub aov_group: String,
    /// Transport table file (`.ctt`; default: the shipped table). With a
    /// scene whose render.transport = "fit" it names the fit file instead
    /// (--fit says so without the scene's help).
    #[arg(long, conflicts_with = "fit")]
    pub table: Option<PathBuf>,
    /// Render with the compact transport fit read from this file (`.ctf`):
    /// sets render.transport = "fit" (the same flag as `fit`, `tradeoff`
    /// and `export-tables` use for a fit file).
    #[arg(long, value_name = "FILE.ctf")]
    pub fit: Option<PathBuf>,
    /// Animation time, seconds (default: the scene's `time`).
    #[arg(long, conflicts_with = "frames")]
    pub time: Option<f32>,
    /// Render an animation: frames A..B (inclusive; time = frame / fps) to
    /// numbered files, out.png → out.0001.png, out.exr → out.0001.exr.
    #[arg(long, value_name = "A..B")]
    pub frames: Option<String>,
    /// Frames per second of --frames (default 24).
    #[arg(long, requires = "frames")]
    pub fps: Option<f32>,
    /// With --frames: render only shard i of N (0 ≤ i < N; frames whose
    /// position in the range is i mod N), for a cluster job array.
    #[arg(long, value_name = "i/N", requires = "frames")]
    pub shard: Option<String>,
    /// Override a scene value, e.g. --set render.iterations=5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print a JSON summary instead of text: timings, convergence, the
    /// files written, `version`, `threads`, and `settings` (the effective
    /// size, time, [render] section, hypertexture, atmosphere, transport
    /// model and file, AOV group) after the scene file, --set and flags.
    #[arg(long)]
    pub json: bool,
    /// Which processor runs the per-pixel kernel: `gpu` (the WGSL kernel on
    /// a Vulkan, Metal or DX12 adapter; exit 2 when none is usable), `cpu`,
    /// or `auto` (the GPU when usable for the scene, else the CPU, with a
    /// one-line note on stderr). `--json` reports `backend`, `adapter`,
    /// `driver` and `fallback`.
    #[arg(long, default_value = "auto", value_name = "auto|cpu|gpu")]
    pub backend: String,
    /// With the GPU backend, who builds the light maps: `gpu` (rasterised,
    /// marched and MIP-mapped on the GPU: the whole pipeline there) or
    /// `cpu` (the CPU's maps fed to the GPU kernel: the stage form, whose
    /// every layer equals `--backend cpu` on an exact adapter). `--json`
    /// reports it as `maps`.
    #[arg(long, default_value = "gpu", value_name = "gpu|cpu")]
    pub gpu_maps: String,
    /// Build the Hypertexture's distance field from scratch instead of
    /// reading it from the cache (`CLOUDREF_CACHE_DIR`, else
    /// `$XDG_CACHE_HOME/cloudref`, else `~/.cache/cloudref`; a static mesh's
    /// field is stored there on its first render). `--json` reports
    /// `cloud_cache`: `hit`, `miss`, `off`, `reused` (a later frame of an
    /// animation of a static mesh) or why it could not be written.
    #[arg(long)]
    pub no_cache: bool,
    /// Compute the scene droplets' RGB phase texture and write it (with its
    /// parameters) to this file, e.g. data/phase-rgb-default.lut; renders
    /// only when -o/--exr are given too.
    #[arg(long, value_name = "FILE")]
    pub write_phase_lut: Option<PathBuf>,
}

/// Runs the command.
pub fn run(a: Args) -> Result<i32> {
    let mut sets = super::parse_sets(&a.set)?;
    if a.fit.is_some() {
        sets.push(("render.transport", "fit"));
    }
    // Every output is checked before anything is written or computed: a bad
    // image name must not leave the phase texture written (no partial output).
    let outputs = outputs(&a)?;
    if let Some(p) = &a.write_phase_lut {
        cloudref::util::atomic::check_output_file(p, "--write-phase-lut", OutputFormat::PhaseLut)?;
        let scene = Scene::load_with_overrides(&a.scene, &sets)?;
        cloudref::render::phase_cache::write(p, &scene.cloud.droplets())?;
        let render_too = a.output.is_some() || a.exr.is_some();
        if !a.json {
            println!("wrote {}", p.display());
        } else if !render_too {
            println!(
                "{}",
                serde_json::json!({ "phase_lut": p.display().to_string() })
            );
        }
        if !render_too {
            return Ok(0);
        }
    }
    if a.output.is_none() && a.exr.is_none() {
        return Err(Error::arg(
            "-o/--exr",
            "no output file given",
            "add -o out.png and/or --exr out.exr",
        ));
    }
    if let Some(t) = a.time {
        if !t.is_finite() {
            return Err(Error::arg("--time", "must be finite", "seconds, e.g. 0"));
        }
    }
    let scene = Scene::load_with_overrides(&a.scene, &sets)?;
    let settings = RenderSettings {
        width: a.width,
        height: a.height,
        table: a.fit.clone().or_else(|| a.table.clone()),
        aov_group: parse_group(&a.aov_group)?,
        time: a.time,
        progress: !a.json,
        backend: Backend::parse(&a.backend)?,
        gpu_maps: MapsOn::parse(&a.gpu_maps)?,
        // a PNG needs the main layer only; an EXR holds every layer
        main_layer_only: !outputs.iter().any(|(_, f)| *f == OutputFormat::Exr),
        cache_dir: if a.no_cache {
            None
        } else {
            cloudref::geometry::field_cache::default_dir()
        },
    };
    if let Some(fr) = &a.frames {
        return run_sequence(&a, &outputs, &scene, &settings, fr);
    }
    let t0 = std::time::Instant::now();
    let out = render(&scene, &settings)?;
    let secs = t0.elapsed().as_secs_f64();
    note_fallback(&out.stats.backend);
    for (p, f) in &outputs {
        write_image(p, *f, &scene, &out)?;
    }
    let names = cloudref::render::ms_group_names();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "scene": a.scene.display().to_string(),
                "version": env!("CARGO_PKG_VERSION"),
                "threads": rayon::current_num_threads(),
                "settings": settings_json(&scene, &settings),
                "width": out.film.width(),
                "height": out.film.height(),
                "seconds": secs,
                "groups": names,
                "ms_pixels": out.stats.ms_pixels,
                "ms_interpolated_pixels": out.stats.ms_interpolated_pixels,
                "ms_interpolated_transports": out.stats.ms_interpolated_transports,
                "converged_share": out.stats.converged_share,
                "mean_iterations": out.stats.mean_iterations,
                "cloud_s": out.stats.cloud_s,
                "cloud_cache": out.stats.cloud_cache,
                "maps_s": out.stats.maps_s,
                "kernel_s": out.stats.kernel_s,
                "backend": out.stats.backend.backend,
                "backend_requested": out.stats.backend.requested,
                "adapter": out.stats.backend.adapter,
                "driver": out.stats.backend.driver,
                "api": out.stats.backend.api,
                "device_type": out.stats.backend.device_type,
                "gpu_shader": out.stats.backend.shader,
                "fallback": out.stats.backend.fallback,
                "maps": out.stats.backend.maps,
                "png": written(&outputs, OutputFormat::Png),
                "exr": written(&outputs, OutputFormat::Exr),
                "outputs": outputs_json(&outputs),
            })
        );
    } else {
        println!(
            "rendered {} ({}×{}) in {secs:.2} s",
            a.scene.display(),
            out.film.width(),
            out.film.height()
        );
        println!(
            "  cloud {:.2} s, light maps {:.2} s, kernel {:.2} s ({})",
            out.stats.cloud_s,
            out.stats.maps_s,
            out.stats.kernel_s,
            backend_text(&out.stats.backend)
        );
        if scene.render.ms_stride > 1 {
            println!(
                "  multiple scattering: {} pixels searched, {} interpolated, {} light-group transports interpolated (render.ms_stride = {})",
                out.stats.ms_pixels,
                out.stats.ms_interpolated_pixels,
                out.stats.ms_interpolated_transports,
                scene.render.ms_stride
            );
        }
        for (g, n) in names.iter().enumerate() {
            println!(
                "  group {n:>5}: converged {:5.1} %, mean iterations {:.2}",
                100.0 * out.stats.converged_share[g],
                out.stats.mean_iterations[g]
            );
        }
    }
    Ok(0)
}

/// `--frames A..B [--fps F] [--shard i/N]`: the shard's frames, each written
/// to numbered files; one JSON object (or one text line) per frame, then a summary.
fn run_sequence(
    a: &Args,
    outputs: &[(PathBuf, OutputFormat)],
    scene: &Scene,
    settings: &RenderSettings,
    frames: &str,
) -> Result<i32> {
    let range = FrameRange::parse(frames)?;
    let fps = check_fps(a.fps.unwrap_or(DEFAULT_FPS))?;
    let shard = match &a.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::ALL,
    };
    check_settings(scene, settings)?;
    let list = range.shard(shard);
    let t0 = std::time::Instant::now();
    let assets = Assets::prepare(scene, settings.table.as_deref())?;
    let mut done = Vec::with_capacity(list.len());
    let mut last = std::time::Instant::now();
    let mut noted = false;
    render_sequence(scene, settings, &assets, &list, fps, |frame, out| {
        if !noted {
            note_fallback(&out.stats.backend);
            noted = true;
        }
        let files: Vec<(PathBuf, OutputFormat)> = outputs
            .iter()
            .map(|(p, f)| (numbered_path(p, frame), *f))
            .collect();
        for (p, f) in &files {
            write_image(p, *f, scene, &out)?;
        }
        let png = written(&files, OutputFormat::Png);
        let exr = written(&files, OutputFormat::Exr);
        let secs = last.elapsed().as_secs_f64();
        last = std::time::Instant::now();
        let rec = serde_json::json!({
            "frame": frame,
            "time": frame_time(frame, fps),
            "seconds": secs,
            "cloud_s": out.stats.cloud_s,
            "cloud_cache": out.stats.cloud_cache,
            "maps_s": out.stats.maps_s,
            "kernel_s": out.stats.kernel_s,
            "ms_pixels": out.stats.ms_pixels,
            "ms_interpolated_pixels": out.stats.ms_interpolated_pixels,
            "ms_interpolated_transports": out.stats.ms_interpolated_transports,
            "converged_share": out.stats.converged_share,
            "backend": out.stats.backend.backend,
            "adapter": out.stats.backend.adapter,
            "fallback": out.stats.backend.fallback,
            "maps": out.stats.backend.maps,
            "png": png,
            "exr": exr,
            "outputs": outputs_json(&files),
        });
        if !a.json {
            println!(
                "frame {frame} (t = {:.4} s) in {secs:.2} s: {}",
                frame_time(frame, fps),
                png.or(exr).unwrap_or_default()
            );
        }
        done.push(rec);
        Ok(())
    })?;
    let secs = t0.elapsed().as_secs_f64();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "scene": a.scene.display().to_string(),
                "version": env!("CARGO_PKG_VERSION"),
                "threads": rayon::current_num_threads(),
                "settings": settings_json(scene, settings),
                "first": range.first,
                "last": range.last,
                "fps": fps,
                "shard": format!("{}/{}", shard.index, shard.count),
                "seconds": secs,
                "groups": cloudref::render::ms_group_names(),
                "frames": done,
            })
        );
    } else {
        println!(
            "rendered {} frame(s) of {} ({}..{}, shard {}/{}) in {secs:.2} s",
            done.len(),
            a.scene.display(),
            range.first,
            range.last,
            shard.index,
            shard.count
        );
    }
    Ok(0)
}

/// The one-line stderr note of `--backend auto` rendering on the CPU.
fn note_fallback(b: &BackendInfo) {
    if let Some(why) = &b.fallback {
        eprintln!("note: --backend auto rendered on the CPU: {why}");
    }
}

/// `gpu: <adapter>` or `cpu`, for the text summary.
fn backend_text(b: &BackendInfo) -> String {
    match &b.adapter {
        Some(name) => format!("{}: {name}", b.backend),
        None => b.backend.clone(),
    }
}

/// The image files to write, in order (the `--exr` file first, then `-o`),
/// with the format of each: `-o` takes its format from its extension
/// (`.png` or no extension: PNG; `.exr`: EXR), `--exr` is always an EXR.
/// Checked before any work, so a bad name costs nothing and writes nothing.
fn outputs(a: &Args) -> Result<Vec<(PathBuf, OutputFormat)>> {
    let mut v = Vec::new();
    if let Some(p) = &a.exr {
        check_output_path(p, "--exr")?;
        v.push((p.clone(), output_format(p, "--exr", &[OutputFormat::Exr])?));
    }
    if let Some(p) = &a.output {
        check_output_path(p, "-o")?;
        let f = output_format(p, "-o", &[OutputFormat::Png, OutputFormat::Exr])?;
        if v.iter().any(|(q, _)| q == p) {
            return Err(Error::arg(
                "-o",
                format!("{} is also the --exr file", p.display()),
                "give -o and --exr different files (or only one of them)",
            ));
        }
        v.push((p.clone(), f));
    }
    Ok(v)
}

/// Writes the film as `format`: the linear multi-layer EXR, or the
/// tone-mapped 8-bit sRGB PNG (tone-mapped on the GPU when its kernel ran
/// there).
fn write_image(
    path: &std::path::Path,
    format: OutputFormat,
    scene: &Scene,
    out: &cloudref::render::RenderOutput,
) -> Result<()> {
    let film = &out.film;
    match format {
        OutputFormat::Exr => write_exr(path, film),
        _ if out.stats.backend.backend == "gpu" => {
            write_png_srgb8(path, &cloudref::gpu::tonemapped(scene, film)?)
        }
        _ => write_png_srgb8(path, &tonemapped(scene, film)?),
    }
}

/// The first written file of `format`, for the JSON fields `png` / `exr`.
fn written(files: &[(PathBuf, OutputFormat)], format: OutputFormat) -> Option<String> {
    files
        .iter()
        .find(|(_, f)| *f == format)
        .map(|(p, _)| p.display().to_string())
}

/// `[{"path": ..., "format": "png" | "exr"}, ...]`.
fn outputs_json(files: &[(PathBuf, OutputFormat)]) -> serde_json::Value {
    files
        .iter()
        .map(|(p, f)| {
            serde_json::json!({
                "path": p.display().to_string(),
                "format": if *f == OutputFormat::Exr { "exr" } else { "png" },
            })
        })
        .collect()
}

/// The settings a render ran with, after the scene file, `--set`, and the
/// flags: image size, time, the `[render]` section (iterations, tolerance,
/// σ0, march steps, map resolutions, transport model, groups on/off, …),
/// the Hypertexture and atmosphere sections, the transport model file and
/// the AOV group. `transport.file` is null for the shipped model.
fn settings_json(scene: &Scene, settings: &RenderSettings) -> serde_json::Value {
    let width = settings.width.unwrap_or(scene.camera.width);
    let height = settings.height.unwrap_or(scene.camera.height);
    serde_json::json!({
        "width": width,
        "height": height,
        "time": settings.time.unwrap_or(scene.time),
        "render": shortest(&scene.render),
        "hypertexture": shortest(&scene.cloud.hypertexture),
        "atmosphere": shortest(&scene.atmosphere),
        "transport": {
            "model": scene.render.transport,
            "file": settings.table.as_ref().map(|p| p.display().to_string()),
        },
        "aov_group": cloudref::render::ms_group_names()[settings.aov_group],
        "groups": cloudref::render::ms_group_names(),
    })
}

/// `value` as JSON with each f32 written as its shortest decimal (`2e-6`,
/// not the `1.9999999949504854e-6` of the f32 widened to f64).
fn shortest<T: serde::Serialize>(value: &T) -> serde_json::Value {
    serde_json::to_string(value)
        .and_then(|s| serde_json::from_str(&s))
        .unwrap_or(serde_json::Value::Null)
}
