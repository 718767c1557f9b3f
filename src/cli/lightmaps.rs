//! `cloudref lightmaps`: build a scene's light maps (Zmin, Zmax, N, A,
//! crossings, MIP pyramid), report them, and optionally write debug PNGs.

use std::path::PathBuf;

use cloudref::geometry::CloudGeometry;
use cloudref::lightmaps::debug::{write_debug_png, DebugMap};
use cloudref::lightmaps::{LightMapSettings, LightMaps};
use cloudref::scene::Scene;
use cloudref::{Error, Result};

/// Build a scene's light maps and show where the first-entry/last-exit
/// assumption breaks (crossings > 2).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// Write lightmap_{zmin,zmax,thickness,normal,coverage,crossings}.png into this directory.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// MIP level of the PNGs (0 = full resolution; clamped to the last level).
    #[arg(long, default_value_t = 0)]
    pub level: usize,
    /// Animation time, seconds (default: the scene's `time`).
    #[arg(long)]
    pub time: Option<f32>,
    /// Override a scene value, e.g. --set render.lightmap_resolution=256 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Who builds the maps: `cpu` (the reference) or `gpu` (rasterised,
    /// marched and MIP-mapped on a GPU adapter; exit 2 when none is usable).
    #[arg(long, default_value = "cpu", value_name = "cpu|gpu")]
    pub backend: String,
    /// Write level 0 as an EXR with the layers zmin, zmax, normal (X, Y, Z),
    /// coverage and crossings, to compare two builds with
    /// `cloudref compare A.exr B.exr --all-layers`.
    #[arg(long, value_name = "FILE")]
    pub exr: Option<PathBuf>,
}

/// Runs the command.
pub fn run(a: Args) -> Result<i32> {
    let sets = super::parse_sets(&a.set)?;
    let scene = Scene::load_with_overrides(&a.scene, &sets)?;
    let time = a.time.unwrap_or(scene.time);
    if !time.is_finite() {
        return Err(Error::arg("--time", "must be finite", "seconds, e.g. 0"));
    }
    if let Some(path) = &a.exr {
        cloudref::util::atomic::check_output_path(path, "--exr")?;
    }
    let settings = LightMapSettings::from_scene(&scene)?;
    let cloud = CloudGeometry::build_at(&scene, time)?;
    let t0 = std::time::Instant::now();
    let maps = match a.backend.as_str() {
        "cpu" => LightMaps::build_cloud(&cloud, scene.sun.to_sun(), &settings)?,
        "gpu" => cloudref::gpu::light_maps(&cloud, scene.sun.to_sun(), &settings)?,
        other => {
            return Err(Error::arg(
                "--backend",
                format!("unknown backend {other:?}"),
                "use cpu or gpu",
            ))
        }
    };
    let build_ms = t0.elapsed().as_secs_f64() * 1e3;
    let mut written = Vec::new();
    if let Some(dir) = &a.output {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        for m in DebugMap::ALL {
            let path = dir.join(format!("lightmap_{}.png", m.name()));
            write_debug_png(&maps, m, a.level, &path)?;
            written.push(path.display().to_string());
        }
    }
    if let Some(path) = &a.exr {
        write_level0_exr(&maps, path)?;
        written.push(path.display().to_string());
    }
    let f = maps.frame();
    let st = maps.stats();
    let frac = st.non_convex as f64 / st.covered.max(1) as f64;
    if a.json {
        let v3 = |v: glam::Vec3| [v.x, v.y, v.z];
        println!(
            "{}",
            serde_json::json!({
                "scene": a.scene.display().to_string(),
                "backend": a.backend,
                "resolution": [f.width, f.height],
                "levels": maps.pyramid().len(),
                "texel_m": f.texel,
                "to_sun": v3(f.to_sun),
                "frame": {
                    "origin": v3(f.origin),
                    "x_axis": v3(f.x_axis),
                    "y_axis": v3(f.y_axis),
                    "z_axis": v3(f.z_axis),
                },
                "hypertexture": cloud.hypertexture().is_some(),
                "covered_texels": st.covered,
                "non_convex_texels": st.non_convex,
                "non_convex_fraction": frac,
                "tenuous_texels": st.tenuous,
                "build_ms": build_ms,
                "written": written,
            })
        );
    } else {
        println!(
            "light maps {}×{} ({} levels), texel {:.3} m, hypertexture {}",
            f.width,
            f.height,
            maps.pyramid().len(),
            f.texel,
            if cloud.hypertexture().is_some() {
                "on"
            } else {
                "off"
            }
        );
        println!(
            "covered {} texels; non-convex (crossings > 2) {} ({:.2} %); tenuous (hypertexture left empty) {}",
            st.covered,
            st.non_convex,
            100.0 * frac,
            st.tenuous
        );
        println!("built in {build_ms:.1} ms");
        for p in &written {
            println!("wrote {p}");
        }
    }
    Ok(0)
}

/// Level 0 of `maps` as an EXR (the layers of [`Args::exr`]; depths in
/// metres along the light, zero where the texel is empty).
fn write_level0_exr(maps: &LightMaps, path: &std::path::Path) -> Result<()> {
    use cloudref::shader::lightmap::channel;
    let lv = maps.pyramid().level(0);
    let mut film = cloudref::film::Film::new(lv.width, lv.height)?;
    let zmin = film.add_layer("zmin", &["Z"])?;
    let zmax = film.add_layer("zmax", &["Z"])?;
    let normal = film.add_layer("normal", &["X", "Y", "Z"])?;
    let coverage = film.add_layer("coverage", &["A"])?;
    let crossings = film.add_layer("crossings", &["N"])?;
    for (k, t) in lv.texels.iter().enumerate() {
        let (x, y) = (k % lv.width, k / lv.width);
        film.set(zmin, x, y, &[t[channel::AZ_MIN]]);
        film.set(zmax, x, y, &[t[channel::AZ_MAX]]);
        film.set(normal, x, y, &[t[4], t[5], t[6]]);
        film.set(coverage, x, y, &[t[channel::A]]);
        let n = maps.crossings().get(k).copied().unwrap_or(0);
        film.set(crossings, x, y, &[n as f32]);
    }
    cloudref::film::write_exr(path, &film)
}
