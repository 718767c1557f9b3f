//! Speed against accuracy (`cloudref tradeoff`): sweeps the renderer's knobs
//! one at a time around the scene's settings — the collector-search cap
//! (`render.iterations`), the eye-ray samples (`render.march_steps`), the
//! light-map side (`render.lightmap_resolution`), the canonical function
//! (`render.transport` table or fit), multiple scattering on/off
//! (`render.groups`; off = single scattering only) — and the Monte-Carlo
//! reference tracer's samples per pixel, and measures for each the wall
//! time and the error against a given reference image.
//!
//! **What is compared** (like with like): the light the cloud scatters
//! toward the eye. For the collector renderer that is `single + Σ group.*`
//! (its main layer without what lies behind the cloud — background sky or
//! ground — and, because aerial perspective is forced off, without haze);
//! for a Monte-Carlo image it is `main − direct` (= Σ of its order groups;
//! `direct` is the ground seen through the cloud, 0 without a ground plane).
//! The reference has a black background and no aerial perspective, so the
//! main layers would otherwise differ by the renderer's sky radiance
//! `sky.color/π · (1 − α)`, which is not an error of the method.
//!
//! **Pixels**: those where the reference's opacity `A` (channel A of its
//! main layer) exceeds `alpha_threshold` (default 0.01): the cloud's pixels,
//! the same set for every configuration.
//!
//! **Errors** over those pixels and R, G, B (through [`compare`]):
//! `rel_rms = sqrt(Σ (a − b)²) / sqrt(Σ b²)`, `mean_abs = (1/3n) Σ |a − b|`
//! (radiance units; the mean of the channels' `abs.mean`), and
//! `bias = Σ a / Σ b − 1`. The reference's own noise adds to every error:
//! its floor `noise_floor = sqrt(Σ var) / sqrt(Σ b²)` (variance of the mean,
//! layer `var`) is the expected `rel_rms` of an exact image.
//!
//! **Time**: wall seconds on the machine that runs it. For the renderer,
//! [`render_cloud`] (light maps + per-pixel kernel); for the reference,
//! [`ReferenceOutput::seconds`](crate::reference::ReferenceOutput) (its
//! sample loop). The cloud (mesh, BVH, distance field), the transport model
//! and the Mie optics are built once, outside every timing: they are
//! per-scene costs shared by all configurations.
//!
//! The reference-tracer rows use a seed different from the reference's
//! (`reference.seed` + 1 by default), its phase choice (`reference.phase`)
//! and jitter, so their error is that of an independent estimate.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Serialize;

use crate::film::{read_image, Film, Layer, PngDomain, DEFAULT_LAYER};
use crate::geometry::CloudGeometry;
use crate::plot::{palette, write_png, Axis, Plot, Series, Style};
use crate::progress::Progress;
use crate::reference::{render_reference_with, Media, ReferenceSettings, Stop};
use crate::render::{load_fit, load_table, ms_group_names, render_cloud, Assets, RenderSettings};
use crate::scene::{
    Model, Order1, Order1Attenuation, Order1Lights, Scene, SearchScheme, Transport,
};
use crate::transport::CanonicalModel;
use crate::util::atomic::write_bytes_atomic;
use crate::validate::compare::{compare, CompareInputs, CompareOptions, FlipMode};
use crate::validate::groups::{group_bias, GroupReport};
use crate::{Error, Result};

/// Which knobs a sweep covers and at which values.
#[derive(Clone, Debug, PartialEq)]
pub struct TradeoffSettings {
    /// `render.iterations` values (empty: not swept).
    pub iterations: Vec<u32>,
    /// `render.diffuse_iterations` values (the sky and ground lights' search
    /// cap; swept only when the scene has a sky or ground light).
    pub diffuse_iterations: Vec<u32>,
    /// `render.ms_stride` values (the multiple scattering's pixel stride, at
    /// the scene's `render.ms_tolerance`).
    pub ms_stride: Vec<u32>,
    /// `render.march_steps` values.
    pub march_steps: Vec<u32>,
    /// `render.lightmap_resolution` values.
    pub lightmap_resolution: Vec<u32>,
    /// `render.diffuse_lightmap_resolution` values (the sky and ground
    /// lights' maps; swept only when the scene has a sky or ground light).
    pub diffuse_lightmap_resolution: Vec<u32>,
    /// Compare `render.transport` = table and fit.
    pub transport: bool,
    /// Compare `render.groups` = true and false (single scattering only).
    pub groups: bool,
    /// Compare `render.order1` = truncated and paper, (when the scene has a
    /// sky or ground light) `render.order1_lights` = sun and all, and (with
    /// a Hypertexture) `render.order1_attenuation` = surface and density.
    pub order1: bool,
    /// Compare `render.model` = paper and finite, `render.search` =
    /// paper and anderson, and `render.shading_depth` = 1 against the scene's.
    pub model: bool,
    /// Samples per pixel of the reference-tracer rows (each ≥ 2; empty: none).
    pub reference_spp: Vec<u64>,
    /// Seed of the reference-tracer rows (`None`: the reference's seed + 1).
    pub reference_seed: Option<u64>,
    /// Pixels compared: reference opacity A > this.
    pub alpha_threshold: f32,
    /// Transport table file (default: the shipped one).
    pub table: Option<PathBuf>,
    /// Compact-fit file (default: the shipped one).
    pub fit: Option<PathBuf>,
    /// Progress bar on a terminal.
    pub progress: bool,
}

impl Default for TradeoffSettings {
    fn default() -> Self {
        TradeoffSettings {
            iterations: vec![1, 2, 3, 5, 10, 20],
            diffuse_iterations: vec![1, 2, 3, 5],
            ms_stride: vec![1, 2, 3],
            march_steps: vec![4, 8, 16, 32, 64],
            lightmap_resolution: vec![128, 256, 512, 1024],
            diffuse_lightmap_resolution: vec![128, 256, 512],
            transport: true,
            groups: true,
            order1: true,
            model: true,
            reference_spp: vec![2, 4, 16, 64],
            reference_seed: None,
            alpha_threshold: 0.01,
            table: None,
            fit: None,
            progress: false,
        }
    }
}

/// One measured configuration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TradeoffRow {
    /// `collector` (the renderer) or `reference` (the Monte-Carlo tracer).
    pub method: String,
    /// The knob varied: `baseline`, `iterations`, `diffuse_iterations`, `ms_stride`, `march_steps`,
    /// `lightmap_resolution`, `diffuse_lightmap_resolution`, `transport`, `groups`, `order1`,
    /// `order1_lights`, `order1_attenuation`, `model`, `search`, `spp`.
    pub knob: String,
    /// Its value (`table`/`fit`, `on`/`off`, numbers).
    pub value: String,
    /// The scene overrides of this configuration (`key=value;…`), or the
    /// reference settings.
    pub config: String,
    /// Wall seconds (see module docs for what is timed).
    pub seconds: f64,
    /// sqrt(Σ (a − b)²) / sqrt(Σ b²).
    pub rel_rms: f64,
    /// Mean |a − b| over the pixels and R, G, B.
    pub mean_abs: f64,
    /// Σ a / Σ b − 1.
    pub bias: f64,
    /// On the Pareto front of (seconds, rel_rms) over all rows.
    pub pareto: bool,
}

/// What [`tradeoff`] measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TradeoffOutput {
    /// Scene file.
    pub scene: PathBuf,
    /// Reference file.
    pub reference: PathBuf,
    /// Image size.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Pixels compared.
    pub pixels: u64,
    /// The reference's expected rel_rms against the truth (module docs).
    pub noise_floor: f64,
    /// The reference's attributes (spp, seed, phase, …).
    pub reference_info: Vec<(String, String)>,
    /// The scene's values of the swept knobs.
    pub baseline: Vec<(String, String)>,
    /// One row per configuration, in sweep order.
    pub rows: Vec<TradeoffRow>,
    /// Seconds spent building the cloud, models and optics (not in any row).
    pub setup_seconds: f64,
    /// The baseline render's per-order-group sums against the reference's
    /// order groups ([`crate::validate::groups`]); `None` when the reference
    /// has no order-group layers.
    pub groups: Option<GroupReport>,
}

/// The reference image's compared quantity, mask and noise.
pub struct ReferenceImage {
    /// Σ of the scattered light (main − direct), R, G, B.
    pub scattered: Layer,
    /// 1 where the reference's A > threshold.
    pub mask: Layer,
    /// Its variance of the mean (layer `var`), R, G, B, if present.
    pub var: Option<Layer>,
    /// EXR attributes.
    pub attributes: Vec<(String, String)>,
}

fn rgb_of(film: &Film, name: &str, file: &Path) -> Result<[Vec<f32>; 3]> {
    let l = film.require_layer(name, file)?;
    let ch = |c: &str| -> Result<Vec<f32>> {
        let i = l.channel_index(c).ok_or_else(|| {
            Error::input(
                file,
                format!("layer {name:?}"),
                format!("has no channel {c}"),
                "pass an image written by cloudref reference",
            )
        })?;
        Ok(l.plane(i).to_vec())
    };
    Ok([ch("R")?, ch("G")?, ch("B")?])
}

fn rgb_layer(w: usize, h: usize, planes: [Vec<f32>; 3]) -> Result<Layer> {
    let [r, g, b] = planes;
    let mut data = r;
    data.extend_from_slice(&g);
    data.extend_from_slice(&b);
    Layer::from_planes(DEFAULT_LAYER, &["R", "G", "B"], w, h, data)
}

/// `main − direct` of a Monte-Carlo film (`direct` missing: taken as 0).
pub fn mc_scattered(film: &Film, file: &Path) -> Result<Layer> {
    let mut main = rgb_of(film, DEFAULT_LAYER, file)?;
    if film.layer_by_name("direct").is_some() {
        let d = rgb_of(film, "direct", file)?;
        for (m, d) in main.iter_mut().zip(&d) {
            for (a, b) in m.iter_mut().zip(d) {
                *a -= b;
            }
        }
    }
    rgb_layer(film.width(), film.height(), main)
}

/// `single + Σ group.*` of a collector render.
pub fn render_scattered(film: &Film, file: &Path) -> Result<Layer> {
    let mut acc = rgb_of(film, "single", file)?;
    for n in ms_group_names() {
        let g = rgb_of(film, &format!("group.{n}"), file)?;
        for (m, d) in acc.iter_mut().zip(&g) {
            for (a, b) in m.iter_mut().zip(d) {
                *a += b;
            }
        }
    }
    rgb_layer(film.width(), film.height(), acc)
}

impl ReferenceImage {
    /// Reads a reference EXR (written by `cloudref reference`).
    pub fn read(path: &Path, alpha_threshold: f32) -> Result<ReferenceImage> {
        let img = read_image(path, PngDomain::Code)?;
        let film = img.film;
        let scattered = mc_scattered(&film, path)?;
        let main = film.require_layer(DEFAULT_LAYER, path)?;
        let a = main.channel_index("A").ok_or_else(|| {
            Error::input(
                path,
                "main layer",
                "has no channel A (opacity)",
                "pass an image written by cloudref reference",
            )
        })?;
        let m: Vec<f32> = main
            .plane(a)
            .iter()
            .map(|v| if *v > alpha_threshold { 1.0 } else { 0.0 })
            .collect();
        let mask = Layer::from_planes(DEFAULT_LAYER, &["Y"], film.width(), film.height(), m)?;
        let var = match film.layer_by_name("var") {
            Some(_) => Some(rgb_layer(
                film.width(),
                film.height(),
                rgb_of(&film, "var", path)?,
            )?),
            None => None,
        };
        let attributes = film
            .attributes()
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        Ok(ReferenceImage {
            scattered,
            mask,
            var,
            attributes,
        })
    }

    fn attr(&self, k: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(a, _)| a == k)
            .map(|(_, v)| v.as_str())
    }
}

/// Errors of `a` against the reference over its mask: (rel_rms, mean_abs, bias).
pub fn errors(a: &Layer, r: &ReferenceImage) -> Result<(f64, f64, f64)> {
    let opts = CompareOptions {
        flip: FlipMode::Off,
        percentiles: vec![],
        ..Default::default()
    };
    let c = compare(&CompareInputs::new(a, &r.scattered).mask(&r.mask), &opts)?;
    let (mut se, mut sb2, mut sa, mut sb, mut mabs) = (0f64, 0f64, 0f64, 0f64, 0f64);
    for ch in &c.report.channels {
        se += ch.mse.unwrap_or(0.0) * ch.finite_pairs as f64;
        mabs += ch.abs.as_ref().map_or(0.0, |s| s.mean);
    }
    let m = r.mask.plane(0);
    for c in 0..3 {
        for ((&va, &vb), &k) in a.plane(c).iter().zip(r.scattered.plane(c)).zip(m) {
            if k > 0.5 {
                sb2 += vb as f64 * vb as f64;
                sa += va as f64;
                sb += vb as f64;
            }
        }
    }
    let nch = c.report.channels.len().max(1) as f64;
    let rel = if sb2 > 0.0 { (se / sb2).sqrt() } else { 0.0 };
    let bias = if sb != 0.0 { sa / sb - 1.0 } else { 0.0 };
    Ok((rel, mabs / nch, bias))
}

/// Marks each row on the Pareto front of (seconds, rel_rms): no other row
/// is at least as fast and at least as accurate, and better in one.
pub fn mark_pareto(rows: &mut [TradeoffRow]) {
    let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.seconds, r.rel_rms)).collect();
    for (i, r) in rows.iter_mut().enumerate() {
        let (t, e) = pts[i];
        r.pareto = !pts
            .iter()
            .enumerate()
            .any(|(j, &(tj, ej))| j != i && tj <= t && ej <= e && (tj < t || ej < e));
    }
}

struct Config {
    knob: &'static str,
    value: String,
    sets: Vec<(String, String)>,
}

fn check(s: &TradeoffSettings) -> Result<()> {
    if let Some(&n) = s.reference_spp.iter().find(|&&n| n < 2) {
        return Err(Error::arg(
            "--ref-spp",
            format!("every value must be ≥ 2 (the reference needs a variance), got {n}"),
            "e.g. --ref-spp 2,4,16,64",
        ));
    }
    if s.iterations.contains(&0)
        || s.diffuse_iterations.contains(&0)
        || s.ms_stride.contains(&0)
        || s.march_steps.contains(&0)
        || s.lightmap_resolution.contains(&0)
        || s.diffuse_lightmap_resolution.contains(&0)
    {
        return Err(Error::arg(
            "--iterations/--diffuse-iterations/--ms-stride/--march-steps/--lightmap-resolution/--diffuse-lightmap-resolution",
            "values must be ≥ 1",
            "e.g. --iterations 1,2,5,10",
        ));
    }
    if !(s.alpha_threshold.is_finite() && (0.0..1.0).contains(&s.alpha_threshold)) {
        return Err(Error::arg(
            "--alpha-threshold",
            format!("must lie in [0, 1), got {}", s.alpha_threshold),
            "e.g. 0.01",
        ));
    }
    Ok(())
}

/// Runs the sweep: `scene_path` loaded with `overrides` (`--set`, plus
/// `camera.width`/`camera.height` for a size) and
/// `atmosphere.aerial_perspective = false`, against the reference EXR.
pub fn tradeoff(
    scene_path: &Path,
    overrides: &[(String, String)],
    reference: &Path,
    settings: &TradeoffSettings,
) -> Result<TradeoffOutput> {
    check(settings)?;
    let t_setup = std::time::Instant::now();
    let mut base_sets: Vec<(String, String)> = overrides.to_vec();
    base_sets.push(("atmosphere.aerial_perspective".into(), "false".into()));
    let load = |extra: &[(String, String)]| -> Result<Scene> {
        let all: Vec<(&str, &str)> = base_sets
            .iter()
            .chain(extra)
            .map(|(k, v)| (k.as_str(), v.as_str()))
            .collect();
        Scene::load_with_overrides(scene_path, &all)
    };
    let base = load(&[])?;
    let (w, h) = (base.camera.width, base.camera.height);
    let refimg = ReferenceImage::read(reference, settings.alpha_threshold)?;
    // Order groups of the reference (a film without them gives no group report).
    let ref_film = read_image(reference, PngDomain::Code)?.film;
    let mut groups: Option<GroupReport> = None;
    if (refimg.scattered.width(), refimg.scattered.height()) != (w as usize, h as usize) {
        return Err(Error::input(
            reference,
            "size",
            format!(
                "the reference is {}x{} but the scene renders {w}x{h}",
                refimg.scattered.width(),
                refimg.scattered.height()
            ),
            "pass the same --width/--height (and --set) to tradeoff as to cloudref reference",
        ));
    }
    let pixels = refimg.mask.plane(0).iter().filter(|v| **v > 0.5).count() as u64;
    if pixels == 0 {
        return Err(Error::input(
            reference,
            "A",
            format!(
                "no pixel has opacity above {} (no cloud in view)",
                settings.alpha_threshold
            ),
            "check the reference's scene and size, or lower --alpha-threshold",
        ));
    }
    let noise_floor = match &refimg.var {
        Some(v) => {
            let (mut sv, mut sb2) = (0f64, 0f64);
            let m = refimg.mask.plane(0);
            for c in 0..3 {
                for ((&vv, &vb), &k) in v.plane(c).iter().zip(refimg.scattered.plane(c)).zip(m) {
                    if k > 0.5 {
                        sv += vv.max(0.0) as f64;
                        sb2 += vb as f64 * vb as f64;
                    }
                }
            }
            if sb2 > 0.0 {
                (sv / sb2).sqrt()
            } else {
                0.0
            }
        }
        None => 0.0,
    };
    // The reference-tracer rows' seed must differ from the reference's.
    let ref_seed: u64 = refimg
        .attr("reference.seed")
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let seed = settings
        .reference_seed
        .unwrap_or_else(|| ref_seed.wrapping_add(1));
    if !settings.reference_spp.is_empty() && seed == ref_seed {
        return Err(Error::arg(
            "--ref-seed",
            format!("equals the reference's seed {ref_seed}: the estimates would share samples"),
            "pick another seed (default: the reference's + 1)",
        ));
    }
    // Configurations, one knob at a time around the scene's values.
    let r = &base.render;
    let tname = |t: Transport| match t {
        Transport::Table => "table",
        Transport::Fit => "fit",
    };
    let onoff = |b: bool| if b { "on" } else { "off" };
    let o1name = |o: Order1| match o {
        Order1::Truncated => "truncated",
        Order1::Paper => "paper",
    };
    let o1lname = |o: Order1Lights| match o {
        Order1Lights::Sun => "sun",
        Order1Lights::All => "all",
    };
    let baseline = vec![
        ("iterations".to_string(), r.iterations.to_string()),
        (
            "diffuse_iterations".to_string(),
            r.diffuse_iterations.unwrap_or(r.iterations).to_string(),
        ),
        ("ms_stride".to_string(), r.ms_stride.to_string()),
        ("march_steps".to_string(), r.march_steps.to_string()),
        (
            "lightmap_resolution".to_string(),
            r.lightmap_resolution.to_string(),
        ),
        (
            "diffuse_lightmap_resolution".to_string(),
            r.diffuse_lightmap_resolution
                .unwrap_or(r.lightmap_resolution)
                .to_string(),
        ),
        ("transport".to_string(), tname(r.transport).to_string()),
        ("groups".to_string(), onoff(r.groups).to_string()),
        ("order1".to_string(), o1name(r.order1).to_string()),
        (
            "order1_lights".to_string(),
            o1lname(r.order1_lights).to_string(),
        ),
        (
            "order1_attenuation".to_string(),
            match r.order1_attenuation {
                Order1Attenuation::Surface => "surface",
                Order1Attenuation::Density => "density",
            }
            .to_string(),
        ),
        (
            "model".to_string(),
            match r.model {
                Model::Paper => "paper",
                Model::Finite => "finite",
            }
            .to_string(),
        ),
        (
            "search".to_string(),
            match r.search {
                SearchScheme::Paper => "paper",
                SearchScheme::Anderson => "anderson",
            }
            .to_string(),
        ),
        (
            "shading_depth".to_string(),
            r.shading_depth
                .map_or_else(|| "none".to_string(), |t| t.to_string()),
        ),
    ];
    let mut configs = vec![Config {
        knob: "baseline",
        value: "scene".into(),
        sets: vec![],
    }];
    let one = |knob: &'static str, key: &str, v: String, shown: String| Config {
        knob,
        value: shown,
        sets: vec![(format!("render.{key}"), v)],
    };
    // only a scene with a sky or ground light has a second search to cap
    // and second maps to size
    let env = (base.sky.enabled && base.sky.color != glam::Vec3::ZERO)
        || (base.ground_light.enabled && base.ground_light.color != glam::Vec3::ZERO);
    let none: &[u32] = &[];
    let numeric: [(&'static str, &[u32]); 6] = [
        ("iterations", &settings.iterations),
        (
            "diffuse_iterations",
            if env {
                &settings.diffuse_iterations
            } else {
                none
            },
        ),
        ("ms_stride", &settings.ms_stride),
        ("march_steps", &settings.march_steps),
        ("lightmap_resolution", &settings.lightmap_resolution),
        (
            "diffuse_lightmap_resolution",
            if env {
                &settings.diffuse_lightmap_resolution
            } else {
                none
            },
        ),
    ];
    for (knob, values) in numeric {
        for &v in values {
            configs.push(one(knob, knob, v.to_string(), v.to_string()));
        }
    }
    if settings.transport {
        for t in ["table", "fit"] {
            configs.push(one("transport", "transport", format!("\"{t}\""), t.into()));
        }
    }
    if settings.groups {
        for g in [true, false] {
            configs.push(one("groups", "groups", g.to_string(), onoff(g).into()));
        }
    }
    if settings.order1 {
        for o in ["truncated", "paper"] {
            configs.push(one("order1", "order1", format!("\"{o}\""), o.into()));
        }
        // only a scene with a sky or ground light has a choice here
        if env {
            for o in ["sun", "all"] {
                configs.push(one(
                    "order1_lights",
                    "order1_lights",
                    format!("\"{o}\""),
                    o.into(),
                ));
            }
        }
        // only a Hypertexture makes the density differ from the depth maps'
        if base.cloud.hypertexture.enabled {
            for o in ["surface", "density"] {
                configs.push(one(
                    "order1_attenuation",
                    "order1_attenuation",
                    format!("\"{o}\""),
                    o.into(),
                ));
            }
        }
    }
    if settings.model {
        for o in ["paper", "finite"] {
            configs.push(one("model", "model", format!("\"{o}\""), o.into()));
        }
        for o in ["paper", "anderson"] {
            configs.push(one("search", "search", format!("\"{o}\""), o.into()));
        }
        // the shading point's optical-depth cap at the mean visible depth
        configs.push(one(
            "shading_depth",
            "shading_depth",
            "1".into(),
            "1".into(),
        ));
    }
    // Shared, untimed resources.
    let cloud = CloudGeometry::build_at(&base, base.time)?;
    let assets = Assets::prepare(&base, settings.table.as_deref())?;
    let other_model: Option<Arc<dyn CanonicalModel>> = if settings.transport {
        Some(match base.render.transport {
            Transport::Table => Arc::new(load_fit(settings.fit.as_deref())?),
            Transport::Fit => Arc::new(load_table(settings.table.as_deref())?),
        })
    } else {
        None
    };
    let media = if settings.reference_spp.is_empty() {
        None
    } else {
        let truncated = refimg.attr("reference.phase") == Some("mie-truncated-5deg");
        Some(Media::from_scene(&base, &cloud, truncated)?)
    };
    let setup_seconds = t_setup.elapsed().as_secs_f64();
    let total = configs.len() + settings.reference_spp.len();
    let bar = if settings.progress {
        Progress::new(total as u64, "tradeoff")
    } else {
        Progress::hidden()
    };
    let mut rows: Vec<TradeoffRow> = Vec::with_capacity(total);
    // Configurations equal to one already measured (the baseline value of a
    // knob) reuse its measurement: same image, one timing.
    let mut done: Vec<(String, f64, f64, f64, f64)> = Vec::new();
    let rs = RenderSettings::default();
    for c in &configs {
        let scene = load(&c.sets)?;
        let key = format!(
            "{}|{}|{}|{}|{}|{}|{}|{:?}|{}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
            scene.render.iterations,
            scene
                .render
                .diffuse_iterations
                .unwrap_or(scene.render.iterations),
            scene.render.ms_stride,
            scene.render.ms_tolerance,
            scene.render.march_steps,
            scene.render.lightmap_resolution,
            scene
                .render
                .diffuse_lightmap_resolution
                .unwrap_or(scene.render.lightmap_resolution),
            scene.render.transport,
            scene.render.groups,
            scene.render.order1,
            scene.render.order1_lights,
            scene.render.order1_attenuation,
            scene.render.model,
            scene.render.search,
            scene.render.shading_depth.map(f32::to_bits)
        );
        let m = match done.iter().find(|d| d.0 == key) {
            Some(d) => (d.1, d.2, d.3, d.4),
            None => {
                let a = if scene.render.transport == base.render.transport {
                    assets.clone()
                } else {
                    Assets {
                        // Present whenever a transport other than the base's is configured.
                        model: other_model.clone().ok_or_else(|| {
                            Error::arg("transport", "no model loaded", "enable the transport knob")
                        })?,
                        phase: assets.phase.clone(),
                    }
                };
                let t0 = std::time::Instant::now();
                let out = render_cloud(&scene, &rs, &a, &cloud)?;
                let secs = t0.elapsed().as_secs_f64();
                let img = render_scattered(&out.film, scene_path)?;
                let (e, ma, b) = errors(&img, &refimg)?;
                if c.knob == "baseline" && ref_film.layer_by_name("group.1").is_some() {
                    groups = Some(group_bias(&out.film, &ref_film, settings.alpha_threshold)?);
                }
                done.push((key, secs, e, ma, b));
                (secs, e, ma, b)
            }
        };
        rows.push(TradeoffRow {
            method: "collector".into(),
            knob: c.knob.into(),
            value: c.value.clone(),
            config: c
                .sets
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(";"),
            seconds: m.0,
            rel_rms: m.1,
            mean_abs: m.2,
            bias: m.3,
            pareto: false,
        });
        bar.inc(1);
    }
    if let Some(media) = &media {
        let jitter = refimg.attr("reference.jitter") == Some("true");
        for &n in &settings.reference_spp {
            let rset = ReferenceSettings {
                stop: Stop::Spp(n),
                seed,
                truncated: media.truncated,
                jitter,
                ..Default::default()
            };
            let out = render_reference_with(&base, &cloud, media, &rset)?;
            let img = mc_scattered(&out.film, scene_path)?;
            let (e, ma, b) = errors(&img, &refimg)?;
            rows.push(TradeoffRow {
                method: "reference".into(),
                knob: "spp".into(),
                value: n.to_string(),
                config: format!(
                    "spp={n};seed={seed};phase={};jitter={jitter}",
                    if media.truncated {
                        "mie-truncated-5deg"
                    } else {
                        "mie-full"
                    }
                ),
                seconds: out.seconds,
                rel_rms: e,
                mean_abs: ma,
                bias: b,
                pareto: false,
            });
            bar.inc(1);
        }
    }
    bar.finish();
    mark_pareto(&mut rows);
    Ok(TradeoffOutput {
        scene: scene_path.to_path_buf(),
        reference: reference.to_path_buf(),
        width: w,
        height: h,
        pixels,
        noise_floor,
        reference_info: refimg.attributes.clone(),
        baseline,
        rows,
        setup_seconds,
        groups,
    })
}

/// The CSV: a header and one line per row (`method, knob, value, config,
/// seconds, rel_rms, mean_abs, bias, pareto`).
pub fn to_csv(out: &TradeoffOutput) -> String {
    let mut s = String::from("method,knob,value,config,seconds,rel_rms,mean_abs,bias,pareto\n");
    for r in &out.rows {
        s += &format!(
            "{},{},{},\"{}\",{:.6},{:.6e},{:.6e},{:.6e},{}\n",
            r.method,
            r.knob,
            r.value,
            r.config.replace('"', "\"\""),
            r.seconds,
            r.rel_rms,
            r.mean_abs,
            r.bias,
            r.pareto as u8
        );
    }
    s
}

/// The Pareto plot: time against relative RMS error, log–log, one curve
/// per knob (in sweep order) and one for the reference tracer, the front
/// in black, the reference's noise floor as a grey line.
///
/// Rows with `rel_rms` above [`PLOT_MAX_REL_RMS`] (a broken configuration,
/// e.g. a diverging model) stay in the CSV but are not drawn, so they do not
/// flatten the other curves; the title says how many were left out.
pub fn pareto_plot(out: &TradeoffOutput) -> Plot {
    let drawn = |r: &TradeoffRow| r.rel_rms <= PLOT_MAX_REL_RMS;
    let off_scale = out.rows.iter().filter(|r| !drawn(r)).count();
    let mut series = Vec::new();
    let mut knobs: Vec<(&str, &str)> = Vec::new();
    for r in &out.rows {
        if r.knob != "baseline" && !knobs.contains(&(r.method.as_str(), r.knob.as_str())) {
            knobs.push((r.method.as_str(), r.knob.as_str()));
        }
    }
    for (i, (m, k)) in knobs.iter().enumerate() {
        let pts: Vec<(f64, f64)> = out
            .rows
            .iter()
            .filter(|r| r.method == *m && r.knob == *k && drawn(r))
            .map(|r| (r.seconds, r.rel_rms))
            .collect();
        let vals: Vec<&str> = out
            .rows
            .iter()
            .filter(|r| r.method == *m && r.knob == *k && drawn(r))
            .map(|r| r.value.as_str())
            .collect();
        if pts.is_empty() {
            continue;
        }
        series.push(Series {
            label: if *m == "reference" {
                format!("reference spp {}", vals.join(","))
            } else {
                format!("{k} {}", vals.join(","))
            },
            points: pts,
            color: palette(i),
            style: Style::LinePoints,
        });
    }
    let mut front: Vec<(f64, f64)> = out
        .rows
        .iter()
        .filter(|r| r.pareto)
        .map(|r| (r.seconds, r.rel_rms))
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    front.dedup();
    series.push(Series {
        label: "Pareto front".into(),
        points: front,
        color: (0, 0, 0),
        style: Style::Line,
    });
    if let Some(b) = out.rows.iter().find(|r| r.knob == "baseline") {
        series.push(Series {
            label: "scene settings".into(),
            points: vec![(b.seconds, b.rel_rms)],
            color: (0, 0, 0),
            style: Style::Points,
        });
    }
    if out.noise_floor > 0.0 {
        let (lo, hi) = out.rows.iter().fold((f64::INFINITY, 0f64), |(l, h), r| {
            (l.min(r.seconds), h.max(r.seconds))
        });
        if lo.is_finite() && hi > 0.0 {
            series.push(Series {
                label: "reference noise floor".into(),
                points: vec![(lo, out.noise_floor), (hi, out.noise_floor)],
                color: (150, 150, 150),
                style: Style::Line,
            });
        }
    }
    let name = out
        .scene
        .file_stem()
        .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned());
    Plot {
        title: format!(
            "{name} {}x{}: time vs error against {}{}",
            out.width,
            out.height,
            out.reference
                .file_name()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
            if off_scale > 0 {
                format!(" ({off_scale} off scale, rel RMS > {PLOT_MAX_REL_RMS})")
            } else {
                String::new()
            }
        ),
        x: Axis {
            label: "wall time, s (this machine)".into(),
            log: true,
            range: None,
        },
        y: Axis {
            label: "relative RMS error".into(),
            log: true,
            range: None,
        },
        series,
        size: (1000, 700),
    }
}

/// Rows whose relative RMS error exceeds this are left out of the plot.
pub const PLOT_MAX_REL_RMS: f64 = 100.0;

/// Writes `tradeoff.csv`, `tradeoff.png` and `tradeoff.json` into `dir`.
pub fn write_tradeoff(dir: impl AsRef<Path>, out: &TradeoffOutput) -> Result<Vec<PathBuf>> {
    let dir = dir.as_ref();
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let csv = dir.join("tradeoff.csv");
    write_bytes_atomic(&csv, to_csv(out).as_bytes())?;
    let json = dir.join("tradeoff.json");
    let text = serde_json::to_string_pretty(out)
        .map_err(|e| Error::arg("tradeoff.json", e.to_string(), ""))?;
    write_bytes_atomic(&json, text.as_bytes())?;
    let png = dir.join("tradeoff.png");
    write_png(&pareto_plot(out), &png)?;
    Ok(vec![csv, png, json])
}
