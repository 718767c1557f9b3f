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
//! depends on how much of the collector it already took off. With
//! `by=spread` the bins are those of the lit surface's relief under the
//! collector: the standard deviation of the sun's depth map's Zmin over the
//! collector's Gaussian (RMS radius σ, weights e^{−r²/σ²} over the covered
//! texels of the coarsest pyramid level whose texel is at most σ/8), over σ —
//! 0 for a flat lit face, σ/(2R) under the sun on a sphere of radius R ≫ σ —
//! which shows whether the excess follows the curvature of the lit surface
//! that the tangent slab flattens.
//!
//! `cargo run --release --example depth_split -- SCENE.toml REFERENCE.exr [group=31+] [by=dt|coverage|spread] [key=value]…`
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
/// The relief bins' upper edges (`by=spread`: std(Zmin)/σ; the last open).
const SPREAD_EDGES: [f32; 8] = [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.7, f32::INFINITY];

/// How the pixels are binned.
#[derive(Clone, Copy, PartialEq)]
enum By {
    /// d/t, where p lies in its slab.
    Dt,
    /// The sun's coverage of the collector.
    Coverage,
    /// The lit surface's relief under the collector.
    Spread,
}

/// std(Zmin)/σ of the sun's map under the collector (c, σ) (module docs),
/// `None` where no covered texel lies under it.
fn relief(maps: &cloudref::lightmaps::LightMaps, c: glam::Vec3, sigma: f32) -> Option<f32> {
    use cloudref::lightmaps::{channel, MIN_COVERAGE};
    let lf = maps.frame();
    let levels = maps.pyramid().levels();
    // the coarsest level whose texel is at most σ/8 (level 0 when none is)
    let (lvl, texel) = levels
        .iter()
        .map(|l| (l, lf.texel * lf.width as f32 / l.width as f32))
        .take_while(|&(_, t)| t <= sigma / 8.0)
        .last()
        .unwrap_or((&levels[0], lf.texel));
    let l = lf.to_light(c);
    let r = 2.5 * sigma;
    let span = |x: f32, n: usize| {
        let lo = ((x - r) / texel).floor().max(0.0) as usize;
        let hi = (((x + r) / texel).ceil().max(0.0) as usize).min(n);
        lo..hi
    };
    let (mut sw, mut sz, mut sz2) = (0.0f64, 0.0f64, 0.0f64);
    for j in span(l.y, lvl.height) {
        for i in span(l.x, lvl.width) {
            let t = &lvl.texels[j * lvl.width + i];
            let a = t[channel::A];
            if a.is_nan() || a < MIN_COVERAGE {
                continue;
            }
            let z = (t[channel::AZ_MIN] / a) as f64;
            let (dx, dy) = (
                (i as f32 + 0.5) * texel - l.x,
                (j as f32 + 0.5) * texel - l.y,
            );
            let w = (-(dx * dx + dy * dy) as f64 / (sigma as f64 * sigma as f64)).exp();
            sw += w;
            sz += w * z;
            sz2 += w * z * z;
        }
    }
    (sw > 0.0).then(|| {
        let m = sz / sw;
        ((sz2 / sw - m * m).max(0.0).sqrt() / sigma as f64) as f32
    })
}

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
    let usage = "SCENE.toml REFERENCE.exr [group=31+] [by=dt|coverage|spread] [key=value]…";
    let args = common::scene_and_reference_args(usage)?;
    let mut group = "31+".to_string();
    let mut by = By::Dt;
    let mut overrides: Vec<(&str, &str)> = Vec::new();
    for a in &args[3..] {
        match a.split_once('=') {
            Some(("group", g)) => group = g.to_string(),
            Some(("by", "dt")) => by = By::Dt,
            Some(("by", "coverage")) => by = By::Coverage,
            Some(("by", "spread")) => by = By::Spread,
            Some(("by", v)) => {
                return Err(Error::arg("by", v.to_string(), "dt, coverage or spread"))
            }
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
    // the sun's coverage table, as the render's kernel reads it, or its maps
    let frame = (by != By::Dt)
        .then(|| Frame::prepare(&scene, &settings, &cloud))
        .transpose()?;
    let sat = match &frame {
        Some(f) if by == By::Coverage => Some(f.coverage[0].as_ref().ok_or_else(|| {
            Error::arg(
                "render.model",
                "not \"finite\"",
                "split by coverage with render.model = \"finite\" (render.model='\"finite\"')",
            )
        })?),
        _ => None,
    };
    let edges: &[f32] = match by {
        By::Dt => &EDGES,
        By::Coverage => &COVERAGE_EDGES,
        By::Spread => &SPREAD_EDGES,
    };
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
    // per bin (the last: no collector): pixels, Σ render, Σ reference, Σ q
    let mut bins = vec![(0u64, 0.0f64, 0.0f64, 0.0f64); edges.len() + 1];
    for y in 0..film.height() {
        for x in 0..film.width() {
            if main.get(x, y, ca) <= 0.01 {
                continue;
            }
            let (d, t) = (col.get(x, y, cd), col.get(x, y, ct));
            let c = glam::Vec3::new(col.get(x, y, cx), col.get(x, y, cy), col.get(x, y, cz));
            let sigma = col.get(x, y, cs);
            let q = if t > 0.0 {
                match (by, sat, &frame) {
                    (By::Coverage, Some(sat), _) => Some(sat.lateral_coverage(c, sigma)),
                    (By::Spread, _, Some(f)) => relief(&f.sun.0, c, sigma),
                    _ => Some(d / t),
                }
            } else {
                None
            };
            let k = match q {
                Some(q) => edges.iter().position(|&e| q < e).unwrap_or(edges.len() - 1),
                None => edges.len(),
            };
            bins[k].3 += q.unwrap_or(0.0) as f64;
            bins[k].0 += 1;
            bins[k].1 += rgb(rg, x, y)?;
            bins[k].2 += rgb(fg, x, y)?;
        }
    }
    let total: f64 = bins.iter().map(|b| b.2).sum();
    let by_name = match by {
        By::Dt => "d_over_t",
        By::Coverage => "coverage",
        By::Spread => "spread",
    };
    for (k, &(n, r, f, sq)) in bins.iter().enumerate() {
        let bin = match k {
            k if k == edges.len() => "none".to_string(),
            0 => format!("[0, {})", edges[0]),
            k if k == edges.len() - 1 && edges[k].is_infinite() => format!("≥ {}", edges[k - 1]),
            k if k == edges.len() - 1 => format!("[{}, {}]", edges[k - 1], edges[k]),
            k => format!("[{}, {})", edges[k - 1], edges[k]),
        };
        let ratio = (f > 0.0).then(|| r / f);
        let share = (total > 0.0).then(|| f / total);
        let mean = (n > 0 && k < edges.len()).then(|| sq / n as f64);
        println!(
            "{}",
            serde_json::json!({"group": group, "by": by_name, "bin": bin, "pixels": n, "mean": mean, "reference_share": share, "ratio": ratio})
        );
    }
    Ok(())
}
