//! `cloudref render`: render a scene with the collector-area kernel to a
//! tone-mapped PNG and/or a linear multi-layer EXR.

use std::path::PathBuf;

use cloudref::film::{write_exr, write_png_srgb8};
use cloudref::render::sequence::{
    check_fps, frame_time, numbered_path, render_sequence, FrameRange, Shard, DEFAULT_FPS,
};
use cloudref::render::{check_settings, parse_group, render, tonemapped, Assets, RenderSettings};
use cloudref::scene::Scene;
use cloudref::{Error, Result};

/// Render a scene (paper §6–8: single scattering, 8 multiple-scattering
/// groups by collector search, sky and ground lights, aerial perspective).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// Tone-mapped 8-bit sRGB PNG.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Linear multi-layer EXR (RGBA, single, group.*, iters, step, converged, collector).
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
    /// Transport model file: the table (default data/transport.ctt) or, with
    /// render.transport = "fit", the compact fit (default data/transport-fit.ctf).
    #[arg(long)]
    pub table: Option<PathBuf>,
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
    /// Print a JSON summary instead of text.
    #[arg(long)]
    pub json: bool,
    /// Compute the scene droplets' RGB phase texture and write it (with its
    /// parameters) to this file, e.g. data/phase-rgb-default.lut; renders
    /// only when -o/--exr are given too.
    #[arg(long, value_name = "FILE")]
    pub write_phase_lut: Option<PathBuf>,
}

/// Runs the command.
pub fn run(a: Args) -> Result<i32> {
    let sets = super::parse_sets(&a.set)?;
    if let Some(p) = &a.write_phase_lut {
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
    // Both outputs are checked before rendering: a bad PNG path must not
    // leave the EXR written (no partial output).
    if let Some(p) = &a.exr {
        cloudref::util::atomic::check_output_path(p, "--exr")?;
    }
    if let Some(p) = &a.output {
        cloudref::util::atomic::check_output_path(p, "-o")?;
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
        table: a.table.clone(),
        aov_group: parse_group(&a.aov_group)?,
        time: a.time,
        progress: !a.json,
    };
    if let Some(fr) = &a.frames {
        return run_sequence(&a, &scene, &settings, fr);
    }
    let t0 = std::time::Instant::now();
    let out = render(&scene, &settings)?;
    let secs = t0.elapsed().as_secs_f64();
    if let Some(p) = &a.exr {
        write_exr(p, &out.film)?;
    }
    if let Some(p) = &a.output {
        write_png_srgb8(p, &tonemapped(&scene, &out.film)?)?;
    }
    let names = cloudref::render::ms_group_names();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "scene": a.scene.display().to_string(),
                "width": out.film.width(),
                "height": out.film.height(),
                "seconds": secs,
                "groups": names,
                "ms_pixels": out.stats.ms_pixels,
                "converged_share": out.stats.converged_share,
                "mean_iterations": out.stats.mean_iterations,
                "cloud_s": out.stats.cloud_s,
                "maps_s": out.stats.maps_s,
                "kernel_s": out.stats.kernel_s,
                "png": a.output.as_ref().map(|p| p.display().to_string()),
                "exr": a.exr.as_ref().map(|p| p.display().to_string()),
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
            "  cloud {:.2} s, light maps {:.2} s, kernel {:.2} s",
            out.stats.cloud_s, out.stats.maps_s, out.stats.kernel_s
        );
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
fn run_sequence(a: &Args, scene: &Scene, settings: &RenderSettings, frames: &str) -> Result<i32> {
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
    render_sequence(scene, settings, &assets, &list, fps, |frame, out| {
        let png = a.output.as_ref().map(|p| numbered_path(p, frame));
        let exr = a.exr.as_ref().map(|p| numbered_path(p, frame));
        if let Some(p) = &exr {
            write_exr(p, &out.film)?;
        }
        if let Some(p) = &png {
            write_png_srgb8(p, &tonemapped(scene, &out.film)?)?;
        }
        let secs = last.elapsed().as_secs_f64();
        last = std::time::Instant::now();
        let rec = serde_json::json!({
            "frame": frame,
            "time": frame_time(frame, fps),
            "seconds": secs,
            "cloud_s": out.stats.cloud_s,
            "maps_s": out.stats.maps_s,
            "kernel_s": out.stats.kernel_s,
            "ms_pixels": out.stats.ms_pixels,
            "converged_share": out.stats.converged_share,
            "png": png.as_ref().map(|p| p.display().to_string()),
            "exr": exr.as_ref().map(|p| p.display().to_string()),
        });
        if !a.json {
            println!(
                "frame {frame} (t = {:.4} s) in {secs:.2} s: {}",
                frame_time(frame, fps),
                png.as_ref()
                    .or(exr.as_ref())
                    .map(|p| p.display().to_string())
                    .unwrap_or_default()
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
