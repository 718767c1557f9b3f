//! `cloudref render`: render a scene with the collector-area kernel to a
//! tone-mapped PNG and/or a linear multi-layer EXR.

use std::path::PathBuf;

use cloudref::film::{write_exr, write_png_srgb8};
use cloudref::render::{parse_group, render, tonemapped, RenderSettings};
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
    #[arg(long)]
    pub time: Option<f32>,
    /// Override a scene value, e.g. --set render.iterations=5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print a JSON summary instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(a: Args) -> Result<i32> {
    let sets = super::parse_sets(&a.set)?;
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
        cloudref::atomic::check_output_path(p, "--exr")?;
    }
    if let Some(p) = &a.output {
        cloudref::atomic::check_output_path(p, "-o")?;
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
