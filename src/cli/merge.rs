//! `cloudref merge`: join precompute shards into one table.

use clap::Args as ClapArgs;
use cloudref::transport::precompute::merge;
use cloudref::transport::TransportTable;
use cloudref::Result;
use std::path::PathBuf;

/// Merge the shard files of one precompute job (same grid and seed) into one
/// table, bit-identical to a single run. Written atomically.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Shard files.
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// Output table.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Allow cells missing from every part (the output stays partial).
    #[arg(long)]
    pub allow_partial: bool,
}

/// Runs the command.
pub fn run(a: Args) -> Result<i32> {
    let mut parts = Vec::with_capacity(a.parts.len());
    for p in &a.parts {
        parts.push((p.clone(), TransportTable::load_any(p)?));
    }
    let t = merge(&parts, a.allow_partial)?;
    t.save(&a.output)?;
    let done = t.cells.iter().filter(|c| c.done).count();
    println!(
        "{}: {} of {} cells from {} parts",
        a.output.display(),
        done,
        t.cells.len(),
        parts.len()
    );
    Ok(0)
}
