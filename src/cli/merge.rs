//! `cloudref merge`: join precompute shards into one table.

use clap::Args as ClapArgs;
use cloudref::transport::precompute::{check_merged, merge_part};
use cloudref::transport::TransportTable;
use cloudref::util::atomic::{output_format, OutputFormat};
use cloudref::{Error, Result};
use std::path::PathBuf;

/// Merge the shard files of one precompute job (same grid and seed) into one
/// table, bit-identical to a single run. Written atomically. The parts are
/// read one at a time: two tables in memory, whatever their number.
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
    output_format(&a.output, "-o", &[OutputFormat::Table])?;
    let (first_path, rest) = a
        .parts
        .split_first()
        .ok_or_else(|| Error::arg("PARTS", "no input tables", "pass the shard files"))?;
    let mut t = TransportTable::load_any(first_path)?;
    for p in rest {
        let part = TransportTable::load_any(p)?;
        merge_part(&mut t, first_path, &part, p)?;
    }
    check_merged(&t, a.allow_partial)?;
    t.save(&a.output)?;
    let done = t.cells().iter().filter(|c| c.done).count();
    println!(
        "{}: {} of {} cells from {} parts",
        a.output.display(),
        done,
        t.cells().len(),
        a.parts.len()
    );
    Ok(0)
}
