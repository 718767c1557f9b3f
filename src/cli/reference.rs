//! `cloudref reference SCENE.toml`: the Monte-Carlo ground truth of a scene
//! (mean and variance layers in one EXR). Definitions in `docs/validation.md`.

use std::path::PathBuf;

use cloudref::reference::checkpoint::CheckpointSettings;
use cloudref::reference::{
    render_reference, render_reference_checkpointed, ReferenceSettings, Stop,
};
use cloudref::scene::Scene;
use cloudref::Result;

/// Unbiased path-traced reference of a scene: main RGBA, order-group layers
/// (`group.1` … `group.31+`; single scattering also as `single`, the
/// renderer's name) and the variance of the mean of each (for `cloudref
/// compare --var`). What the tracer does not model (aerial perspective; the
/// renderer's render.groups / render.single_scattering switches) is named on
/// stderr before the run starts.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// Samples per pixel (bit-reproducible; default 64 when no stop is given).
    #[arg(long, conflicts_with_all = ["time_s", "target_rel_err"])]
    pub spp: Option<u64>,
    /// Stop after this many seconds (the result depends on the machine's speed).
    #[arg(long, conflicts_with = "target_rel_err")]
    pub time_s: Option<f64>,
    /// Stop when the image's relative standard error is at most E.
    #[arg(long, value_name = "E")]
    pub target_rel_err: Option<f64>,
    /// Most samples per pixel with --time-s / --target-rel-err.
    #[arg(long, default_value_t = 1 << 20)]
    pub max_spp: u64,
    /// Output EXR (the name must not end in another format's extension).
    #[arg(short, long, default_value = "reference.exr")]
    pub output: PathBuf,
    /// Image width (overrides camera.width).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height (overrides camera.height).
    #[arg(long)]
    pub height: Option<u32>,
    /// Override a scene value, e.g. --set sun.elevation_deg=30 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Use the 5°-truncated phase functions with κ(1 − f): orders as in the collector tables.
    #[arg(long)]
    pub truncated: bool,
    /// Sample each pixel over its square (box filter) instead of at its centre.
    #[arg(long)]
    pub jitter: bool,
    /// How a sample's walks serve R, G, B: `shared` (one walk carries the
    /// three channels, per-channel weights) or `per-channel` (one walk per
    /// channel medium).
    #[arg(long, default_value = "shared", value_name = "shared|per-channel")]
    pub walks: String,
    /// Save the run's state (per-pixel sums) to this file, atomically, after
    /// passes and at the end, so it can be resumed or extended with --resume.
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Minimum seconds between checkpoints during the run.
    #[arg(long, default_value_t = 60.0, value_name = "S")]
    pub checkpoint_every_s: f64,
    /// Start from the --checkpoint file when it exists (same scene and
    /// settings); the result is bit-identical to an uninterrupted run.
    #[arg(long, requires = "checkpoint")]
    pub resume: bool,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
    /// Compute the scene droplets' full Mie phase functions at R, G, B and
    /// write them (with their parameters) to this file, e.g.
    /// data/phase-mie-default.cpm, instead of tracing.
    #[arg(long, value_name = "FILE")]
    pub write_mie_phases: Option<PathBuf>,
}

/// Runs the command.
pub fn run(a: Args) -> Result<i32> {
    let mut sets: Vec<(String, String)> = super::parse_sets(&a.set)?
        .into_iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    if let Some(w) = a.width {
        sets.push(("camera.width".into(), w.to_string()));
    }
    if let Some(h) = a.height {
        sets.push(("camera.height".into(), h.to_string()));
    }
    let refs: Vec<(&str, &str)> = sets.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
    let scene = Scene::load_with_overrides(&a.scene, &refs)?;
    if let Some(p) = &a.write_mie_phases {
        cloudref::util::atomic::check_output_file(
            p,
            "--write-mie-phases",
            cloudref::util::atomic::OutputFormat::MiePhases,
        )?;
        cloudref::reference::mie_phases::write(p, &scene.cloud.droplets())?;
        if a.json {
            println!(
                "{}",
                serde_json::json!({ "mie_phases": p.display().to_string() })
            );
        } else {
            println!("wrote {}", p.display());
        }
        return Ok(0);
    }
    // Fail before the (possibly hours-long) run, not after it.
    cloudref::util::atomic::check_output_file(
        &a.output,
        "-o",
        cloudref::util::atomic::OutputFormat::Exr,
    )?;
    // What the tracer ignores is said before the run, not after it: a
    // user can stop and fix the scene without waiting for the result.
    for w in cloudref::reference::unmodelled(&scene) {
        eprintln!("warning: {w}");
    }
    let stop = match (a.spp, a.time_s, a.target_rel_err) {
        (Some(n), _, _) => Stop::Spp(n),
        (_, Some(t), _) => Stop::TimeS(t),
        (_, _, Some(e)) => Stop::TargetRelErr(e),
        _ => Stop::Spp(64),
    };
    let settings = ReferenceSettings {
        stop,
        max_spp: a.max_spp,
        seed: a.seed,
        truncated: a.truncated,
        jitter: a.jitter,
        environment: None,
        progress: true,
        walks: cloudref::reference::Walks::parse(&a.walks)?,
    };
    let out = match &a.checkpoint {
        Some(path) => render_reference_checkpointed(
            &scene,
            &settings,
            &CheckpointSettings {
                path: path.clone(),
                every_s: a.checkpoint_every_s,
                resume: a.resume,
            },
        )?,
        None => render_reference(&scene, &settings)?,
    };
    cloudref::film::write_exr(&a.output, &out.film)?;
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "scene": a.scene.display().to_string(),
                "output": a.output.display().to_string(),
                "width": out.film.width(),
                "height": out.film.height(),
                "spp": out.spp,
                "seconds": out.seconds,
                "rel_err": out.rel_err,
                "median_pixel_rel_err": out.median_pixel_rel_err,
                "truncated": a.truncated,
                "walks": out.walks.name(),
                "warnings": out.warnings,
            })
        );
    } else {
        println!(
            "{}: {}x{}, {} spp, {:.1} s, relative standard error {:.3e}",
            a.output.display(),
            out.film.width(),
            out.film.height(),
            out.spp,
            out.seconds,
            out.rel_err
        );
    }
    Ok(0)
}
