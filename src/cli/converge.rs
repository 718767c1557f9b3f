//! `cloudref converge SCENE.toml`: convergence of the collector search per
//! order group (histograms, raised-cap share, sampled trajectories) as
//! CSV + PNG + summary.json. Definitions in `docs/validation.md`.

use std::path::PathBuf;

use cloudref::render::RenderSettings;
use cloudref::scene::Scene;
use cloudref::validate::converge::{
    converge, summary_json, write_converge, ConvergeLight, ConvergeSettings,
};
use cloudref::Result;

/// Convergence of the sun's (or the sky or ground light's) collector
/// searches of a scene's frame: per
/// group, lookups-to-converge and final step/σ histograms, the share
/// converged within the cap and within a raised cap, and the residual
/// trajectories of sampled pixels.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// Output directory (created if missing).
    #[arg(short, long, default_value = "converge")]
    pub output: PathBuf,
    /// Image width (default: camera.width).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height (default: camera.height).
    #[arg(long)]
    pub height: Option<u32>,
    /// Override a scene value, e.g. --set render.iterations=5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Pixels whose searches are traced iteration by iteration (fixed stride over the MS pixels).
    #[arg(long, default_value_t = 16)]
    pub samples: usize,
    /// Also trace this pixel, `X,Y` (column, row; row 0 at the top), after
    /// the --samples ones (repeatable; it must be on the cloud).
    #[arg(long = "pixel", value_name = "X,Y")]
    pub pixel: Vec<String>,
    /// The raised cap is this many times render.iterations.
    #[arg(long, default_value_t = 3)]
    pub cap_factor: u32,
    /// Do not run the other collector search (render.search paper ↔
    /// anderson) for converge_schemes.csv / .png.
    #[arg(long)]
    pub no_other_scheme: bool,
    /// Transport table file (`.ctt`; default: the shipped table). With a
    /// scene whose render.transport = "fit" it names the fit file instead
    /// (--fit says so without the scene's help).
    #[arg(long, conflicts_with = "fit")]
    pub table: Option<PathBuf>,
    /// Use the compact transport fit read from this file (`.ctf`): sets
    /// render.transport = "fit", as `render --fit` does.
    #[arg(long, value_name = "FILE.ctf")]
    pub fit: Option<PathBuf>,
    /// Animation time, seconds (default: the scene's `time`).
    #[arg(long)]
    pub time: Option<f32>,
    /// Whose searches to measure: `sun`, or the diffuse `sky` or `ground`
    /// light (each under its own cap: render.iterations for the sun,
    /// render.diffuse_iterations for the others).
    #[arg(long, value_enum, default_value_t = LightArg::Sun)]
    pub light: LightArg,
    /// Print summary.json on stdout instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(a: Args) -> Result<i32> {
    let mut sets = super::parse_sets(&a.set)?;
    if a.fit.is_some() {
        sets.push(("render.transport", "fit"));
    }
    if let Some(t) = a.time {
        if !t.is_finite() {
            return Err(cloudref::Error::arg(
                "--time",
                "must be finite",
                "seconds, e.g. 0",
            ));
        }
    }
    let scene = Scene::load_with_overrides(&a.scene, &sets)?;
    let settings = ConvergeSettings {
        render: RenderSettings {
            width: a.width,
            height: a.height,
            table: a.fit.clone().or_else(|| a.table.clone()),
            time: a.time,
            ..Default::default()
        },
        samples: a.samples,
        pixels: a
            .pixel
            .iter()
            .map(|s| parse_pixel(s))
            .collect::<Result<Vec<_>>>()?,
        cap_factor: a.cap_factor,
        other_scheme: !a.no_other_scheme,
        light: match a.light {
            LightArg::Sun => ConvergeLight::Sun,
            LightArg::Sky => ConvergeLight::Sky,
            LightArg::Ground => ConvergeLight::Ground,
        },
    };
    let out = converge(&scene, &settings)?;
    let written = write_converge(&a.output, &out)?;
    if a.json {
        println!("{}", summary_json(&out));
        return Ok(0);
    }
    println!(
        "{} ({}x{}), {} light: {} MS pixels, cap {}, raised cap {}, tolerance {}, {:.2} s",
        a.scene.display(),
        out.width,
        out.height,
        out.light.name(),
        out.ms_pixels,
        out.cap,
        out.raised_cap,
        out.tolerance,
        out.seconds
    );
    if scene.render.ms_stride > 1 {
        println!(
            "  every multiple-scattering pixel searched (the scene's render strides its searches, \
             render.ms_stride = {}, and counts only those it runs: compare with --set \
             render.ms_stride=1)",
            scene.render.ms_stride
        );
    }
    println!(
        "  search \"{}\": group   converged  (raised)  T-weighted   mean lookups  (raised)",
        out.scheme
    );
    for g in &out.groups {
        println!(
            "  {:>15}   {:7.2} %  {:7.2} %   {:7.2} %   {:12.2}  {:8.2}",
            g.group,
            100.0 * g.converged_share,
            100.0 * g.converged_share_raised,
            100.0 * g.converged_t_share,
            g.mean_iterations,
            g.mean_iterations_raised
        );
    }
    if let Some(o) = &out.other {
        println!(
            "  search \"{}\" at the same points: group   converged  T-weighted   mean lookups",
            o.scheme
        );
        for g in &o.groups {
            println!(
                "  {:>32}   {:7.2} %   {:7.2} %   {:12.2}",
                g.group,
                100.0 * g.converged_share,
                100.0 * g.converged_t_share,
                g.mean_iterations
            );
        }
    }
    println!("wrote {} files to {}", written.len(), a.output.display());
    Ok(0)
}

/// `--light`.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum LightArg {
    /// The sun.
    Sun,
    /// The sky light (toward +y).
    Sky,
    /// The ground light (toward −y).
    Ground,
}

/// `X,Y` as two pixel indices.
fn parse_pixel(s: &str) -> Result<(u32, u32)> {
    let parsed = s
        .split_once(',')
        .and_then(|(x, y)| Some((x.trim().parse().ok()?, y.trim().parse().ok()?)));
    parsed.ok_or_else(|| {
        cloudref::Error::arg(
            "--pixel",
            format!("{s:?} is not X,Y"),
            "a column and a row, e.g. --pixel 360,470",
        )
    })
}
