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
//! bin `"none"`. With `by=coverage` the bins are those of the sun's coverage
//! C_l of the group's collector instead (`render.model = "finite"`: the
//! share of the collector's Gaussian on the cloud as the sun sees it; 0 …
//! 1 in fifths), which shows whether the finite model's remaining excess
//! depends on how much of the collector it already took off.
//!
//! `cargo run --release --example depth_split -- SCENE.toml REFERENCE.exr [group=31+] [by=dt|coverage] [key=value]…`
//! (the reference of the same scene, size and overrides, `--truncated`;
//! each `key=value` as `--set` takes it).

mod common;

use cloudref::film::{Film, DEFAULT_LAYER};
use cloudref::geometry::CloudGeometry;
use cloudref::render::{parse_group, render_cloud, Assets, Frame, RenderSettings};
use cloudref::scene::Scene;
use cloudref::{Error, Result};

/// The d/t bins' upper edges (the last closed).
const EDGES: [f32; 6] = [0.1, 0.3, 0.5, 0.7, 0.9, 1.0];
/// The coverage bins' upper edges (`by=coverage`; the last closed).
const COVERAGE_EDGES: [f32; 5] = [0.2, 0.4, 0.6, 0.8, 1.0];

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
    let usage = "SCENE.toml REFERENCE.exr [group=31+] [by=dt|coverage] [key=value]…";
    let args = common::scene_and_reference_args(usage)?;
    let mut group = "31+".to_string();
    let mut by_coverage = false;
    let mut overrides: Vec<(&str, &str)> = Vec::new();
    for a in &args[3..] {
        match a.split_once('=') {
            Some(("group", g)) => group = g.to_string(),
            Some(("by", "dt")) => by_coverage = false,
            Some(("by", "coverage")) => by_coverage = true,
            Some(("by", v)) => return Err(Error::arg("by", v.to_string(), "dt or coverage")),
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
    // the sun's coverage table, as the render's kernel reads it
    let frame = by_coverage
        .then(|| Frame::prepare(&scene, &settings, &cloud))
        .transpose()?;
    let sat = match &frame {
        Some(f) => Some(f.coverage[0].as_ref().ok_or_else(|| {
            Error::arg(
                "render.model",
                "not \"finite\"",
                "split by coverage with render.model = \"finite\" (render.model='\"finite\"')",
            )
        })?),
        None => None,
    };
    let edges: &[f32] = if by_coverage { &COVERAGE_EDGES } else { &EDGES };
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
    let (cx, cy, cz, cs) = (
        ch(col, "cx")?,
        ch(col, "cy")?,
        ch(col, "cz")?,
        ch(col, "sigma")?,
    );
    let rgb = |l: &cloudref::film::Layer, x: usize, y: usize| -> Result<f64> {
        let mut s = 0.0;
        for c in ["R", "G", "B"] {
            s += l.get(x, y, ch(l, c)?) as f64;
        }
        Ok(s)
    };
    // per bin (the last: no collector): pixels, Σ render, Σ reference
    let mut bins = vec![(0u64, 0.0f64, 0.0f64); edges.len() + 1];
    for y in 0..film.height() {
        for x in 0..film.width() {
            if main.get(x, y, ca) <= 0.01 {
                continue;
            }
            let (d, t) = (col.get(x, y, cd), col.get(x, y, ct));
            let k = if t > 0.0 {
                let q = match sat {
                    Some(sat) => {
                        let c = glam::Vec3::new(
                            col.get(x, y, cx),
                            col.get(x, y, cy),
                            col.get(x, y, cz),
                        );
                        sat.lateral_coverage(c, col.get(x, y, cs))
                    }
                    None => d / t,
                };
                edges.iter().position(|&e| q < e).unwrap_or(edges.len() - 1)
            } else {
                edges.len()
            };
            bins[k].0 += 1;
            bins[k].1 += rgb(rg, x, y)?;
            bins[k].2 += rgb(fg, x, y)?;
        }
    }
    let total: f64 = bins.iter().map(|b| b.2).sum();
    for (k, &(n, r, f)) in bins.iter().enumerate() {
        let bin = match k {
            k if k == edges.len() => "none".to_string(),
            0 => format!("[0, {})", edges[0]),
            k if k == edges.len() - 1 => format!("[{}, {}]", edges[k - 1], edges[k]),
            k => format!("[{}, {})", edges[k - 1], edges[k]),
        };
        let ratio = (f > 0.0).then(|| r / f);
        let share = (total > 0.0).then(|| f / total);
        println!(
            "{}",
            serde_json::json!({"group": group, "by": if by_coverage { "coverage" } else { "d_over_t" }, "bin": bin, "pixels": n, "reference_share": share, "ratio": ratio})
        );
    }
    Ok(())
}
