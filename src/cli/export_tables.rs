//! `cloudref export-tables`: write every table the per-pixel kernel reads
//! (the compact fit's tables, the single-scattering RGB phase texture and,
//! with `--raw`, the raw 5D tables) as f32 EXR images plus `manifest.json`.

use clap::Args as ClapArgs;
use cloudref::export::{describe_bytes, export_tables, ExportSources};
use cloudref::render::{resolve_data, resolve_table, Assets};
use cloudref::scene::{Scene, Transport};
use cloudref::transport::{FitModel, TransportTable};
use cloudref::{Error, Result};
use std::path::PathBuf;

/// Export for GPU ports (see docs/fit.md, "Export for GPU ports").
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Output directory (created; files in it are replaced atomically).
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Also export the raw 5D Monte-Carlo tables (raw/transport.exr).
    #[arg(long)]
    pub raw: bool,
    /// The Monte-Carlo table (for --raw and the manifest's checksum).
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// The compact fit (`.ctf`).
    #[arg(long)]
    pub fit: Option<PathBuf>,
    /// Scene whose droplets give the phase texture (default: the default scene's droplets).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Print the manifest as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(a: Args) -> Result<i32> {
    let Some(out) = a.output else {
        return Err(Error::arg(
            "-o",
            "no output directory",
            "give -o DIR (e.g. -o export)",
        ));
    };
    let fit_src = resolve_data(a.fit.as_deref(), &cloudref::data::TRANSPORT_FIT);
    let fit_bytes = fit_src.bytes()?;
    let fit = FitModel::from_bytes(&fit_bytes, &fit_src.label())?;
    let table_src = resolve_table(a.table.as_deref());
    let mut scene = match &a.scene {
        Some(p) => Scene::load(p)?,
        None => Scene::default(),
    };
    let phase_source = match &a.scene {
        Some(p) => format!("droplets of {}", p.display()),
        None => "droplets of the default scene".into(),
    };
    // the phase texture exactly as the renderer builds it (Assets::prepare)
    scene.render.transport = Transport::Fit;
    let assets = Assets::prepare(&scene, a.fit.as_deref())?;
    let (table, raw_source) = if a.raw {
        let b = table_src.bytes()?;
        let label = table_src.label();
        (
            Some(TransportTable::from_bytes_complete(&b, &label)?),
            describe_bytes(&label, &b),
        )
    } else {
        (None, String::new())
    };
    let m = export_tables(
        &out,
        &ExportSources {
            fit: &fit,
            fit_source: describe_bytes(&fit_src.label(), &fit_bytes),
            phase: &assets.phase,
            phase_source,
            raw: table.as_ref().map(|t| (t, raw_source)),
        },
    )?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&m).unwrap_or_default());
    } else {
        let n = m.fit.tables.len() + 1 + usize::from(m.raw.is_some());
        println!(
            "wrote {n} EXR tables and manifest.json to {}",
            out.display()
        );
    }
    Ok(0)
}
