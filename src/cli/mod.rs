//! Subcommands. Each lives in its own file and only parses, calls the
//! library, and prints.

mod compare;
mod converge;
mod export_tables;
mod fit;
mod lightmaps;
mod merge;
mod mesh;
mod plot_slab;
mod precompute;
mod reference;
mod render;
mod slab;
mod tradeoff;

use clap::{Parser, Subcommand};
use cloudref::{Error, Result};

mod optics;

/// cloudref: a CPU reference renderer for clouds (collector-area method of
/// Bouthors et al. 2007/2008).
#[derive(Parser, Debug)]
#[command(name = "cloudref", version, about, long_about = None)]
pub struct Cli {
    /// Worker threads (default: all cores). Results are identical for any value.
    #[arg(long, global = true)]
    pub threads: Option<usize>,

    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Print version, build and thread information.
    Info(InfoArgs),
    /// Mie scattering: one sphere (`mie`) or a droplet size distribution (`dsd`).
    Optics(optics::Args),
    /// Monte-Carlo light transport in a plane-parallel cloud slab.
    Slab(slab::Args),
    /// Precompute the canonical transport tables (or one shard).
    Precompute(precompute::Args),
    /// Merge precompute shards into one table.
    Merge(merge::Args),
    /// Figure-3 / figure-8 style slab-transport plots.
    PlotSlab(plot_slab::Args),
    /// Build, validate and export a scene's cloud mesh (OBJ).
    Mesh(mesh::Args),
    /// Build a scene's light maps (Zmin, Zmax, N, pyramids); debug PNGs and stats.
    Lightmaps(lightmaps::Args),
    /// Compare an image under test with a reference (exit 0 pass, 1 fail, 2 error).
    Compare(Box<compare::Args>),
    /// Render a scene (collector-area method) to PNG / multi-layer EXR.
    Render(Box<render::Args>),
    /// Unbiased Monte-Carlo reference of a scene (mean + variance layers, order groups).
    Reference(reference::Args),
    /// Fit the paper's compact transport function to a table; accuracy report.
    Fit(fit::Args),
    /// Convergence of the collector search per group: histograms, trajectories (CSV + PNG).
    Converge(converge::Args),
    /// Speed vs accuracy sweep of the renderer's knobs and the reference's spp; Pareto plot.
    Tradeoff(Box<tradeoff::Args>),
    /// Export every table the per-pixel kernel reads (fit, phase LUT, raw) as EXR + manifest.json.
    ExportTables(export_tables::Args),
}

#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The most worker threads `--threads` accepts: far above any machine's
/// cores, low enough that spawning them cannot stall the process.
const MAX_THREADS: usize = 1024;

/// Runs a parsed command line inside a thread pool of the requested size and
/// returns the process exit code.
pub fn run(cli: Cli) -> Result<i32> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = cli.threads {
        if n == 0 {
            return Err(Error::arg(
                "--threads",
                "must be at least 1",
                "omit it to use all cores",
            ));
        }
        if n > MAX_THREADS {
            return Err(Error::arg(
                "--threads",
                format!("must be at most {MAX_THREADS}, got {n}"),
                "omit it to use all cores",
            ));
        }
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| Error::arg("--threads", e.to_string(), ""))?;
    pool.install(|| match cli.command {
        Command::Info(a) => info(a),
        Command::Optics(a) => optics::run(a),
        Command::Slab(a) => slab::run(a),
        Command::Precompute(a) => precompute::run(a),
        Command::Merge(a) => merge::run(a),
        Command::PlotSlab(a) => plot_slab::run(a),
        Command::Mesh(a) => mesh::run(a),
        Command::Lightmaps(a) => lightmaps::run(a),
        Command::Compare(a) => compare::run(*a),
        Command::Render(a) => render::run(*a),
        Command::Reference(a) => reference::run(a),
        Command::Fit(a) => fit::run(a),
        Command::Converge(a) => converge::run(a),
        Command::Tradeoff(a) => tradeoff::run(*a),
        Command::ExportTables(a) => export_tables::run(a),
    })
}

/// Splits `--set KEY=VALUE` arguments into (key, value) pairs; shared by every
/// command that loads a scene, so the error reads the same everywhere.
pub fn parse_sets(sets: &[String]) -> Result<Vec<(&str, &str)>> {
    sets.iter()
        .map(|s| {
            s.split_once('=').ok_or_else(|| {
                Error::arg(
                    format!("--set {s}"),
                    "expected KEY=VALUE",
                    "e.g. --set render.iterations=4",
                )
            })
        })
        .collect()
}

fn info(a: InfoArgs) -> Result<i32> {
    let version = env!("CARGO_PKG_VERSION");
    let threads = rayon::current_num_threads();
    if a.json {
        println!(
            "{}",
            serde_json::json!({ "name": "cloudref", "version": version, "threads": threads })
        );
    } else {
        println!("cloudref {version} ({threads} threads)");
    }
    Ok(0)
}
