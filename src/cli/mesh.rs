//! `cloudref mesh`: build a scene's cloud mesh (procedural or loaded),
//! validate it, report it, and optionally write it as OBJ.

use std::path::PathBuf;

use cloudref::util::atomic::{check_output_file, OutputFormat};

use cloudref::scene::scene_mesh;
use cloudref::scene::Scene;
use cloudref::{Error, Result};

/// Build, validate and export the cloud mesh of a scene.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// Write the mesh to this Wavefront OBJ file.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Animation time, seconds (default: the scene's `time`).
    #[arg(long)]
    pub time: Option<f32>,
    /// Override a scene value, e.g. --set cloud.cumulus.seed=3 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(a: Args) -> Result<i32> {
    let sets = super::parse_sets(&a.set)?;
    if let Some(p) = &a.output {
        check_output_file(p, "-o", OutputFormat::Obj)?;
    }
    let scene = Scene::load_with_overrides(&a.scene, &sets)?;
    let time = a.time.unwrap_or(scene.time);
    if !time.is_finite() {
        return Err(Error::arg("--time", "must be finite", "seconds, e.g. 0"));
    }
    let (mesh, warnings) = scene_mesh(&scene, time)?;
    let r = mesh.validate();
    let (lo, hi) = mesh.bounds();
    if let Some(out) = &a.output {
        mesh.write_obj(out)?;
    }
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "scene": a.scene.display().to_string(),
                "time": time,
                "vertices": mesh.positions.len(),
                "triangles": mesh.triangle_count(),
                "bounds_min": lo.to_array(),
                "bounds_max": hi.to_array(),
                "area_m2": mesh.area(),
                "volume_m3": r.signed_volume,
                "closed": r.is_closed_and_consistent(),
                "degenerate_triangles": r.degenerate_triangles,
                "warnings": warnings,
                "output": a.output.as_ref().map(|p| p.display().to_string()),
            })
        );
    } else {
        println!(
            "{}: {} triangles, {} vertices, bounds {lo} .. {hi}, area {:.4e} m², volume {:.4e} m³, closed and consistently wound",
            a.scene.display(),
            mesh.triangle_count(),
            mesh.positions.len(),
            mesh.area(),
            r.signed_volume
        );
        for w in &warnings {
            println!("warning: {w}");
        }
        if let Some(out) = &a.output {
            println!("wrote {}", out.display());
        }
    }
    Ok(0)
}
