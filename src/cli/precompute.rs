//! `cloudref precompute`: build a canonical transport table (or one shard of it).

use clap::Args as ClapArgs;
use cloudref::transport::precompute::{load_checkpoint, precompute, PrecomputeOptions, Shard};
use cloudref::transport::{Grid, TransportTable};
use cloudref::util::atomic::{output_format, OutputFormat};
use cloudref::{Error, Result};
use std::path::{Path, PathBuf};

/// Precompute the ⟨T, c, σ⟩ tables by Monte-Carlo. The output is written
/// atomically; with --shard only that shard's cells are computed (merge the
/// parts with `cloudref merge`); with --resume an interrupted run continues
/// from its checkpoint (the output file itself, saved every 30 s).
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Output table (default data/transport.ctt; with --shard i/N,
    /// data/transport.ctt.shard-i-of-N).
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// A preset (ci, default, fine) or a TOML file with the grid fields.
    #[arg(long, default_value = "default")]
    pub grid: String,
    /// Compute only cells c with c mod N = i.
    #[arg(long)]
    pub shard: Option<String>,
    /// Continue from the output file if it exists (same grid and seed).
    #[arg(long)]
    pub resume: bool,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Seconds between checkpoints.
    #[arg(long, default_value_t = 30.0)]
    pub checkpoint_every_s: f64,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Resolves `--grid`: a preset name or a TOML file.
pub fn grid_arg(s: &str) -> Result<Grid> {
    let p = Path::new(s);
    if s.ends_with(".toml") || p.exists() {
        Grid::from_toml_file(p)
    } else {
        Grid::preset(s)
    }
}

/// Runs the command.
pub fn run(a: Args) -> Result<i32> {
    let grid = grid_arg(&a.grid)?;
    let shard = match &a.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::ALL,
    };
    let output = a.output.clone().unwrap_or_else(|| {
        if shard.count > 1 {
            PathBuf::from(format!(
                "data/transport.ctt.shard-{}-of-{}",
                shard.index, shard.count
            ))
        } else {
            PathBuf::from("data/transport.ctt")
        }
    });
    // A table written to e.g. x.png or x.exr would be a trap: refuse another format's extension.
    output_format(&output, "-o", &[OutputFormat::Table])?;
    if let Some(dir) = output.parent() {
        if !dir.as_os_str().is_empty() && !dir.is_dir() {
            return Err(Error::arg(
                "-o",
                format!("directory {} does not exist", dir.display()),
                "create it first",
            ));
        }
    }
    if !(a.checkpoint_every_s.is_finite() && a.checkpoint_every_s >= 0.0) {
        return Err(Error::arg("--checkpoint-every-s", "must be ≥ 0", ""));
    }
    let resume: Option<TransportTable> = if a.resume {
        load_checkpoint(&output)?
    } else {
        None
    };
    let opts = PrecomputeOptions {
        seed: a.seed,
        shard,
        checkpoint: Some(output.clone()),
        checkpoint_every_s: a.checkpoint_every_s,
        progress: true,
    };
    let (table, s) = precompute(&grid, &opts, resume)?;
    table.save(&output)?;
    let complete = table.is_complete();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "output": output.display().to_string(),
                "cells_computed": s.computed,
                "cells_resumed": s.resumed,
                "cells_converged": s.converged,
                "events": s.events,
                "seconds": s.seconds,
                "events_per_second": s.events as f64 / s.seconds.max(1e-9),
                "complete": complete,
            })
        );
    } else {
        println!(
            "{}: {} cells computed ({} met the 95 % CI target, the rest spent the budget), {} resumed, {:.3e} events in {:.1} s ({:.1} M events/s){}",
            output.display(),
            s.computed,
            s.converged,
            s.resumed,
            s.events as f64,
            s.seconds,
            s.events as f64 / s.seconds.max(1e-9) / 1e6,
            if complete { "" } else { "; partial table: merge the shards with `cloudref merge`" }
        );
    }
    Ok(0)
}
