//! Where along its tangent slab a group's excess sits, measured against the
//! reference (`docs/validation.md`, *The eye's side of the collector*).
//!
//! Renders a scene at its reference's size with the `collector` layer of
//! one order group (`--aov-group`), then splits the pixels where the
//! reference's opacity exceeds 0.01 by where the shading point p lies in
//! that group's slab, d/t (d: p's optical depth below the lit face along the
//! normal, t: the slab's optical thickness; 0 on the lit face, 1 on the far
//! face), and prints per bin the pixel count, the reference's share of the
//! group's light and the ratio Σ render / Σ reference of the group's R + G +
//! B, as one JSON line per bin. Pixels without a collector (t = 0) form the
//! bin `"none"`.
//!
//! `cargo run --release --example depth_split -- SCENE.toml REFERENCE.exr [group=31+] [key=value]…`
//! (the reference of the same scene, size and overrides, `--truncated`;
//! each `key=value` as `--set` takes it).

use cloudref::film::{Film, DEFAULT_LAYER};
use cloudref::geometry::CloudGeometry;
use cloudref::render::{parse_group, render_cloud, Assets, RenderSettings};
use cloudref::scene::Scene;
use cloudref::{Error, Result};

/// The d/t bins' upper edges (the last closed).
const EDGES: [f32; 6] = [0.1, 0.3, 0.5, 0.7, 0.9, 1.0];

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

/// `film`'s layer `n`, or an error naming `what` ("render", "reference").
fn layer<'a>(what: &str, film: &'a Film, n: &str) -> Result<&'a cloudref::film::Layer> {
    film.layer_by_name(n).ok_or_else(|| {
        Error::arg(
            what,
            format!("no layer {n:?}"),
            "pass an EXR written by cloudref reference of the same scene",
        )
    })
}

fn run() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "SCENE.toml REFERENCE.exr [group=31+] [key=value]…";
    if args.len() < 3 {
        return Err(Error::arg(
            "arguments",
            format!("{} given", args.len().saturating_sub(1)),
            usage,
        ));
    }
    let mut group = "31+".to_string();
    let mut overrides: Vec<(&str, &str)> = Vec::new();
    for a in &args[3..] {
        match a.split_once('=') {
            Some(("group", g)) => group = g.to_string(),
            Some(kv) => overrides.push(kv),
            None => return Err(Error::arg("arguments", a.clone(), usage)),
        }
    }
    let scene = Scene::load_with_overrides(&args[1], &overrides)?;
    let reference = cloudref::film::read_exr(&args[2])?;
    let settings = RenderSettings {
        width: Some(reference.width() as u32),
        height: Some(reference.height() as u32),
        aov_group: parse_group(&group)?,
        ..RenderSettings::default()
    };
    let cloud = CloudGeometry::build(&scene)?;
    let assets = Assets::prepare(&scene, None)?;
    let film = render_cloud(&scene, &settings, &assets, &cloud)?.film;
    let name = format!("group.{group}");
    let (rg, fg) = (
        layer("render", &film, &name)?,
        layer("reference", &reference, &name)?,
    );
    let (col, main) = (
        layer("render", &film, "collector")?,
        layer("reference", &reference, DEFAULT_LAYER)?,
    );
    let ch = |l: &cloudref::film::Layer, c: &str| {
        l.channel_index(c)
            .ok_or_else(|| Error::arg("layer", format!("no channel {c:?}"), "render every layer"))
    };
    let (cd, ct, ca) = (ch(col, "d")?, ch(col, "t")?, ch(main, "A")?);
    let rgb = |l: &cloudref::film::Layer, x: usize, y: usize| -> Result<f64> {
        let mut s = 0.0;
        for c in ["R", "G", "B"] {
            s += l.get(x, y, ch(l, c)?) as f64;
        }
        Ok(s)
    };
    // per bin (the last: no collector): pixels, Σ render, Σ reference
    let mut bins = [(0u64, 0.0f64, 0.0f64); EDGES.len() + 1];
    for y in 0..film.height() {
        for x in 0..film.width() {
            if main.get(x, y, ca) <= 0.01 {
                continue;
            }
            let (d, t) = (col.get(x, y, cd), col.get(x, y, ct));
            let k = if t > 0.0 {
                let q = d / t;
                EDGES.iter().position(|&e| q < e).unwrap_or(EDGES.len() - 1)
            } else {
                EDGES.len()
            };
            bins[k].0 += 1;
            bins[k].1 += rgb(rg, x, y)?;
            bins[k].2 += rgb(fg, x, y)?;
        }
    }
    let total: f64 = bins.iter().map(|b| b.2).sum();
    for (k, &(n, r, f)) in bins.iter().enumerate() {
        let bin = match k {
            k if k == EDGES.len() => "none".to_string(),
            0 => format!("[0, {})", EDGES[0]),
            k if k == EDGES.len() - 1 => format!("[{}, {}]", EDGES[k - 1], EDGES[k]),
            k => format!("[{}, {})", EDGES[k - 1], EDGES[k]),
        };
        let ratio = (f > 0.0).then(|| r / f);
        let share = (total > 0.0).then(|| f / total);
        println!(
            "{}",
            serde_json::json!({"group": group, "d_over_t": bin, "pixels": n, "reference_share": share, "ratio": ratio})
        );
    }
    Ok(())
}
