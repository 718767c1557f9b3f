//! `cloudref tradeoff SCENE.toml --reference REF.exr`: sweeps the renderer's
//! knobs and the reference tracer's spp; time and error against the
//! reference as CSV, JSON and a Pareto plot. Definitions in `docs/validation.md`.

use std::path::PathBuf;

use cloudref::validate::tradeoff::{tradeoff, write_tradeoff, TradeoffSettings};
use cloudref::Result;

/// Speed against accuracy: each knob swept around the scene's settings
/// (one at a time), and the Monte-Carlo tracer at several spp, timed and
/// compared with a reference image over the cloud's pixels.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// Reference EXR from `cloudref reference` at the same size and --set.
    #[arg(long, value_name = "REF.exr")]
    pub reference: PathBuf,
    /// Output directory (created if missing).
    #[arg(short, long, default_value = "tradeoff")]
    pub output: PathBuf,
    /// Image width (sets camera.width; must match the reference).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height (sets camera.height; must match the reference).
    #[arg(long)]
    pub height: Option<u32>,
    /// Override a scene value (repeatable); atmosphere.aerial_perspective is always set false.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// render.iterations values ("none": not swept).
    #[arg(long, default_value = "1,2,3,5,10,20")]
    pub iterations: String,
    /// render.diffuse_iterations values, the sky and ground lights' search cap
    /// ("none": not swept; swept only with a sky or ground light).
    #[arg(long, default_value = "1,2,3,5")]
    pub diffuse_iterations: String,
    /// render.ms_stride values, the multiple scattering's pixel stride at the
    /// scene's render.ms_tolerance ("none": not swept).
    #[arg(long, default_value = "1,2,3")]
    pub ms_stride: String,
    /// render.march_steps values ("none": not swept).
    #[arg(long, default_value = "4,8,16,32,64")]
    pub march_steps: String,
    /// render.lightmap_resolution values ("none": not swept).
    #[arg(long, default_value = "128,256,512,1024")]
    pub lightmap_resolution: String,
    /// render.diffuse_lightmap_resolution values, the sky and ground lights'
    /// maps ("none": not swept; swept only with a sky or ground light).
    #[arg(long, default_value = "128,256,512")]
    pub diffuse_lightmap_resolution: String,
    /// Reference-tracer spp values, each ≥ 2 ("none": no reference rows).
    #[arg(long, default_value = "2,4,16,64")]
    pub ref_spp: String,
    /// Seed of the reference-tracer rows (default: the reference's + 1).
    #[arg(long)]
    pub ref_seed: Option<u64>,
    /// Do not compare transport table and fit.
    #[arg(long)]
    pub no_transport: bool,
    /// Do not compare multiple scattering on and off.
    #[arg(long)]
    pub no_groups: bool,
    /// Do not compare the order-1 rules (render.order1 truncated/paper,
    /// render.order1_lights sun/all, render.order1_attenuation surface/density).
    #[arg(long)]
    pub no_order1: bool,
    /// Do not compare the models and searches (render.model paper/finite,
    /// render.search paper/anderson, render.shading_depth 1).
    #[arg(long)]
    pub no_model: bool,
    /// Pixels compared: reference opacity above this.
    #[arg(long, default_value_t = 0.01)]
    pub alpha_threshold: f32,
    /// Transport table file (default: the shipped one).
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Compact-fit file (default: the shipped one).
    #[arg(long)]
    pub fit: Option<PathBuf>,
    /// Print tradeoff.json on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
}

fn list<T: std::str::FromStr>(flag: &str, s: &str) -> Result<Vec<T>> {
    let s = s.trim();
    if s.is_empty() || s == "none" {
        return Ok(Vec::new());
    }
    s.split(',')
        .map(|v| {
            v.trim().parse::<T>().map_err(|_| {
                cloudref::Error::arg(
                    flag,
                    format!("{v:?} is not a whole number"),
                    "give a comma-separated list, e.g. 1,2,5, or none",
                )
            })
        })
        .collect()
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
    let settings = TradeoffSettings {
        iterations: list("--iterations", &a.iterations)?,
        diffuse_iterations: list("--diffuse-iterations", &a.diffuse_iterations)?,
        ms_stride: list("--ms-stride", &a.ms_stride)?,
        march_steps: list("--march-steps", &a.march_steps)?,
        lightmap_resolution: list("--lightmap-resolution", &a.lightmap_resolution)?,
        diffuse_lightmap_resolution: list(
            "--diffuse-lightmap-resolution",
            &a.diffuse_lightmap_resolution,
        )?,
        transport: !a.no_transport,
        groups: !a.no_groups,
        order1: !a.no_order1,
        model: !a.no_model,
        reference_spp: list("--ref-spp", &a.ref_spp)?,
        reference_seed: a.ref_seed,
        alpha_threshold: a.alpha_threshold,
        table: a.table.clone(),
        fit: a.fit.clone(),
        progress: !a.json,
    };
    let out = tradeoff(&a.scene, &sets, &a.reference, &settings)?;
    write_tradeoff(&a.output, &out)?;
    if a.json {
        println!(
            "{}",
            serde_json::to_string(&out).unwrap_or_else(|_| "null".into())
        );
        return Ok(0);
    }
    println!(
        "{} ({}x{}) against {}: {} cloud pixels, reference noise floor {:.4} (setup {:.1} s, untimed)",
        a.scene.display(),
        out.width,
        out.height,
        a.reference.display(),
        out.pixels,
        out.noise_floor,
        out.setup_seconds
    );
    println!(
        "  {:<10} {:<20} {:>8} {:>10} {:>11} {:>11} {:>9}  pareto",
        "method", "knob", "value", "seconds", "rel RMS", "mean |d|", "bias"
    );
    for r in &out.rows {
        println!(
            "  {:<10} {:<20} {:>8} {:>10.3} {:>11.4e} {:>11.4e} {:>+9.4}  {}",
            r.method,
            r.knob,
            r.value,
            r.seconds,
            r.rel_rms,
            r.mean_abs,
            r.bias,
            if r.pareto { "*" } else { "" }
        );
    }
    if let Some(g) = &out.groups {
        println!(
            "  baseline per order group (render / reference, Σ over cloud pixels and R, G, B):"
        );
        for e in &g.groups {
            println!(
                "  {:>6} {:>12.4} {:>12.4} ± {:<10.4} ratio {:.3}",
                e.group, e.render, e.reference, e.reference_se, e.ratio
            );
        }
    }
    println!(
        "wrote tradeoff.csv, tradeoff.png, tradeoff.json to {} (seconds: wall time on this machine)",
        a.output.display()
    );
    Ok(0)
}
