//! Convergence of the collector search (`cloudref converge`): how many
//! fixed-point iterations (paper §6.1, figure 9) each pixel's sun search
//! (or, with [`ConvergeSettings::light`], its sky or ground light's search)
//! needs per order group, where its last step stands against the stopping
//! rule, and whether more iterations than the light's cap would converge.
//!
//! Everything is measured on the **very kernel a render runs**
//! ([`Frame::prepare`] + [`Frame::with_kernel`] + [`kernel::shade_pixel`]):
//! the histograms at the cap hold exactly the render's `iters`/`step`/
//! `converged` AOVs, so the share converged equals
//! [`RenderStats::converged_share`](crate::render::RenderStats) bit for bit
//! for a render that searches every pixel (`render.ms_stride = 1`; with a
//! stride the render searches a subset of the pixels and counts only those).
//!
//! Definitions (also in `docs/validation.md`, *Convergence*):
//! - An **MS pixel** is a pixel whose sun search in group "2" made at least
//!   one lookup (the render's `iters` AOV > 0, the pixels `RenderStats`
//!   counts). All groups start from the same p and σ0, so a pixel with one
//!   lookup in one group has one in all. For the sky or ground light: a
//!   pixel with a multiple-scattering segment whose search for that light,
//!   run again at the render's shading point with the light's cap
//!   (`render.diffuse_iterations`), made at least one lookup in group "2".
//! - **Residual** of an iteration: `step/σ = ‖c_{i+1} − c′_i‖ / σ_{i+1}`
//!   (metres over metres); the search converges when it falls below
//!   `render.tolerance`. **|ΔT|/T** = `|T_i − T_{i−1}| / T_i` (undefined at
//!   the first lookup and where T_i = 0: written empty / not plotted).
//! - **Raised cap**: the same search, same bits, with the cap multiplied by
//!   `cap_factor` (default 3). Its first `cap` iterations are the render's,
//!   so it answers "would more iterations converge?".
//! - **Trajectories**: `samples` MS pixels taken at a fixed stride in
//!   row-major order of the MS pixels (the k-th of n is the
//!   ⌊(k + ½)·n/samples⌋-th): deterministic, no random numbers; then the
//!   `pixels` asked for by name (`--pixel X,Y`), in order. For each,
//!   every iteration of the light's search of every group under the raised cap,
//!   through [`kernel::collector_search_traced`] (p = the pixel's
//!   `ms_point`, u = −camera ray).
//!
//! Deterministic: pixels are shaded in parallel and gathered in row-major
//! order; every sum runs in that order.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;

use crate::geometry::CloudGeometry;
use crate::plot::{palette, write_png, Axis, Plot, Series, Style};
use crate::render::kernel::{self, CollectorResult, KernelParams, MS_GROUPS};
use crate::render::{ms_group_names, Assets, Frame, RenderSettings};
use crate::scene::Scene;
use crate::transport::Group;
use crate::util::atomic::write_bytes_atomic;
use crate::{Error, Result};

/// Lower edge of the step/σ histogram, log10 (values below land in the first bin).
pub const RATIO_LOG10_MIN: f64 = -5.0;
/// Upper edge of the step/σ histogram, log10 (values above land in the last bin).
pub const RATIO_LOG10_MAX: f64 = 1.0;
/// Bins of the step/σ histogram (0.25 decade each).
pub const RATIO_BINS: usize = 24;

/// Settings of [`converge`].
#[derive(Clone, Debug)]
pub struct ConvergeSettings {
    /// Image size, table, time (the render's settings; the AOV group is unused).
    pub render: RenderSettings,
    /// Trajectories to record (MS pixels at a fixed stride); 0 records none.
    pub samples: usize,
    /// Pixels `(x, y)` traced after the `samples` strided ones, in this
    /// order (each must be an MS pixel of the frame).
    pub pixels: Vec<(u32, u32)>,
    /// The raised cap is `cap_factor × render.iterations` (≥ 1).
    pub cap_factor: u32,
    /// Also run the other collector search (`render.search` paper ↔
    /// anderson) at the same shading points, for [`ConvergeOutput::other`].
    pub other_scheme: bool,
    /// Whose searches are measured: the sun's (the default) or the sky or
    /// ground light's, each under its own cap.
    pub light: ConvergeLight,
}

/// The light whose collector searches [`converge`] measures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ConvergeLight {
    /// The sun (cap `render.iterations`).
    #[default]
    Sun,
    /// The sky light, toward +y (cap `render.diffuse_iterations`).
    Sky,
    /// The ground light, toward −y (cap `render.diffuse_iterations`).
    Ground,
}

impl ConvergeLight {
    /// `"sun"`, `"sky"` or `"ground"`.
    pub fn name(self) -> &'static str {
        match self {
            ConvergeLight::Sun => "sun",
            ConvergeLight::Sky => "sky",
            ConvergeLight::Ground => "ground",
        }
    }

    /// The light's index in [`Frame::lights`] (sun, then sky, then ground,
    /// each when on), or an error naming the setting that turns it on.
    fn index(self, frame: &Frame) -> Result<usize> {
        let (sky, ground) = (frame.sky.is_some(), frame.ground.is_some());
        match self {
            ConvergeLight::Sun => Ok(0),
            ConvergeLight::Sky if sky => Ok(1),
            ConvergeLight::Ground if ground => Ok(1 + sky as usize),
            l => {
                let key = if l == ConvergeLight::Sky {
                    "sky.enabled"
                } else {
                    "ground_light.enabled"
                };
                Err(Error::arg(
                    "--light",
                    format!("the scene has no {} light ({key} = false)", l.name()),
                    format!("--set {key}=true, or --light sun"),
                ))
            }
        }
    }
}

impl Default for ConvergeSettings {
    fn default() -> Self {
        ConvergeSettings {
            render: RenderSettings::default(),
            samples: 16,
            pixels: Vec::new(),
            cap_factor: 3,
            other_scheme: true,
            light: ConvergeLight::Sun,
        }
    }
}

/// Histogram of log10(step/σ) over the MS pixels: [`RATIO_BINS`] equal bins
/// over [[`RATIO_LOG10_MIN`], [`RATIO_LOG10_MAX`]] (out-of-range values
/// clamped into the end bins) plus the pixels whose step is exactly 0.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RatioHistogram {
    /// Bin edges, log10(step/σ); `counts.len() + 1` of them.
    pub log10_edges: Vec<f64>,
    /// Pixels per bin.
    pub counts: Vec<u64>,
    /// Pixels whose final step is exactly 0 (an exact fixed point).
    pub zero: u64,
}

impl RatioHistogram {
    fn new() -> Self {
        let w = (RATIO_LOG10_MAX - RATIO_LOG10_MIN) / RATIO_BINS as f64;
        RatioHistogram {
            log10_edges: (0..=RATIO_BINS)
                .map(|i| RATIO_LOG10_MIN + w * i as f64)
                .collect(),
            counts: vec![0; RATIO_BINS],
            zero: 0,
        }
    }

    fn add(&mut self, step: f32, sigma: f32) {
        let r = step as f64 / sigma as f64;
        if r.is_nan() || r <= 0.0 || r.is_infinite() {
            // step = 0 (σ is ≥ 1/κ > 0, so r is never NaN from the kernel);
            // a non-finite r would be a kernel defect: count it with the zeros
            // rather than lose the pixel from the total.
            self.zero += 1;
            return;
        }
        let f = (r.log10() - RATIO_LOG10_MIN) / (RATIO_LOG10_MAX - RATIO_LOG10_MIN);
        let b = ((f * RATIO_BINS as f64).floor().max(0.0) as usize).min(RATIO_BINS - 1);
        self.counts[b] += 1;
    }

    /// All pixels counted (bins + zeros).
    pub fn total(&self) -> u64 {
        self.counts.iter().sum::<u64>() + self.zero
    }
}

/// Convergence of one order group's search (the measured light's) over the MS pixels.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupConvergence {
    /// Group name ("2", "3-4", …, "31+").
    pub group: String,
    /// `iterations[k]`: MS pixels whose search made k lookups under the
    /// scene's cap (k = 0..=cap; the render's `iters` AOV).
    pub iterations: Vec<u64>,
    /// The same under the raised cap (k = 0..=raised cap).
    pub iterations_raised: Vec<u64>,
    /// MS pixels converged within the cap.
    pub converged: u64,
    /// `converged / ms_pixels` (= `RenderStats::converged_share`).
    pub converged_share: f64,
    /// MS pixels converged within the raised cap.
    pub converged_raised: u64,
    /// `converged_raised / ms_pixels`.
    pub converged_share_raised: f64,
    /// Mean lookups under the cap (= `RenderStats::mean_iterations`).
    pub mean_iterations: f64,
    /// Mean lookups under the raised cap.
    pub mean_iterations_raised: f64,
    /// Share of the group's Σ T (the light's canonical T at the cap, summed
    /// over the MS pixels) in the converged searches.
    pub converged_t_share: f64,
    /// Final step/σ under the cap (the render's `step` AOV over its σ).
    pub ratio: RatioHistogram,
    /// Final step/σ under the raised cap.
    pub ratio_raised: RatioHistogram,
}

/// One iteration of a recorded search: the [`CollectorResult`] after it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrajectoryPoint {
    /// Iteration index, 0-based (lookup number − 1).
    pub iteration: u32,
    /// ‖c_{i+1} − c′_i‖, m.
    pub step: f32,
    /// σ_{i+1}, m.
    pub sigma: f32,
    /// step/σ (the residual; converged when < tolerance).
    pub ratio: f64,
    /// Canonical T of this lookup, sr⁻¹ per unit irradiance.
    pub t: f32,
    /// |T_i − T_{i−1}| / T_i; `None` at the first lookup or where T_i = 0.
    pub rel_dt: Option<f64>,
    /// The stopping rule held at this iteration.
    pub converged: bool,
    /// c_{i+1}, world m.
    pub c: [f32; 3],
    /// d of this lookup, optical depths.
    pub d_tau: f32,
    /// t (thickness) of this lookup, optical depths.
    pub t_tau: f32,
}

/// The recorded searches of one sampled pixel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Trajectory {
    /// Pixel column.
    pub x: u32,
    /// Pixel row (0 = top).
    pub y: u32,
    /// Shading point p, world m.
    pub p: [f32; 3],
    /// Per group (8), every iteration under the raised cap, in order.
    pub groups: Vec<Vec<TrajectoryPoint>>,
}

/// One group's convergence under the other collector search (at the cap).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SchemeGroup {
    /// Group name.
    pub group: String,
    /// MS pixels converged within the cap.
    pub converged: u64,
    /// `converged / ms_pixels`.
    pub converged_share: f64,
    /// Share of the group's Σ T (this search's T) in its converged searches.
    pub converged_t_share: f64,
    /// Mean iterations (the `iters` AOV it would write).
    pub mean_iterations: f64,
}

/// The other collector search (`render.search`) run at the render's shading
/// points with the scene's cap and tolerance.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SchemeConvergence {
    /// `"paper"` or `"anderson"`.
    pub scheme: String,
    /// Per group.
    pub groups: Vec<SchemeGroup>,
}

/// What [`converge`] measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ConvergeOutput {
    /// Scene file.
    pub scene: PathBuf,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The light's cap (`render.iterations` for the sun,
    /// `render.diffuse_iterations` for the sky and ground lights).
    pub cap: u32,
    /// The raised cap.
    pub raised_cap: u32,
    /// `render.tolerance`.
    pub tolerance: f32,
    /// The light whose searches were measured.
    pub light: ConvergeLight,
    /// Pixels whose search (the measured light's) made at least one lookup (see module docs).
    pub ms_pixels: u64,
    /// Per group.
    pub groups: Vec<GroupConvergence>,
    /// Sampled pixels' searches.
    pub trajectories: Vec<Trajectory>,
    /// The scene's collector search (`render.search`: `"paper"` or `"anderson"`).
    pub scheme: String,
    /// The other search at the same shading points (`ConvergeSettings::other_scheme`).
    pub other: Option<SchemeConvergence>,
    /// Wall seconds: light maps + shading + raised searches (the cloud excluded).
    pub seconds: f64,
}

/// Builds the assets and the cloud of `scene` and runs [`converge_with`].
pub fn converge(scene: &Scene, settings: &ConvergeSettings) -> Result<ConvergeOutput> {
    check(scene, settings)?;
    let assets = Assets::prepare(scene, settings.render.table.as_deref())?;
    let time = settings.render.time.unwrap_or(scene.time);
    let cloud = CloudGeometry::build_at(scene, time)?;
    converge_with(scene, settings, &assets, &cloud)
}

fn check(scene: &Scene, s: &ConvergeSettings) -> Result<()> {
    crate::render::check_settings(scene, &s.render)?;
    if s.cap_factor == 0 || s.cap_factor.saturating_mul(scene.render.iterations) > 100_000 {
        return Err(Error::arg(
            "--cap-factor",
            format!(
                "must be ≥ 1 with cap-factor × render.iterations ≤ 100000, got {} × {}",
                s.cap_factor, scene.render.iterations
            ),
            "e.g. --cap-factor 3",
        ));
    }
    if s.samples > 10_000 {
        return Err(Error::arg(
            "--samples",
            format!("at most 10000 trajectories, got {}", s.samples),
            "e.g. --samples 16",
        ));
    }
    Ok(())
}

/// Which `samples` of `n` items the trajectories take: the
/// ⌊(k + ½)·n/samples⌋-th for k = 0..min(samples, n), distinct and increasing.
pub fn stride_sample(n: usize, samples: usize) -> Vec<usize> {
    let m = samples.min(n);
    (0..m)
        .map(|k| ((2 * k + 1) as u128 * n as u128 / (2 * m) as u128) as usize)
        .collect()
}

/// Runs the measurement with prepared assets and cloud (module docs).
pub fn converge_with(
    scene: &Scene,
    settings: &ConvergeSettings,
    assets: &Assets,
    cloud: &CloudGeometry,
) -> Result<ConvergeOutput> {
    check(scene, settings)?;
    let t0 = std::time::Instant::now();
    let frame = Frame::prepare(scene, &settings.render, cloud)?;
    let li = settings.light.index(&frame)?;
    let (w, h) = (frame.width, frame.height);
    // The light's own cap: the sun's `render.iterations`, the sky's and
    // ground's `render.diffuse_iterations`.
    let mut light_prm: KernelParams = frame.params;
    light_prm.iterations = frame.lights()[li].iterations;
    let cap = light_prm.iterations.max(1);
    let raised_cap = cap * settings.cap_factor;
    let mut raised_prm: KernelParams = light_prm;
    raised_prm.iterations = raised_cap;
    let mut other_prm: KernelParams = light_prm;
    other_prm.anderson = !frame.params.anderson;
    let scheme_name = |a: bool| if a { "anderson" } else { "paper" };
    let names = ms_group_names();
    if let Some(&(x, y)) = settings.pixels.iter().find(|(x, y)| *x >= w || *y >= h) {
        return Err(Error::arg(
            "--pixel",
            format!("{x},{y} is outside the {w}×{h} image"),
            format!("0 ≤ x < {w}, 0 ≤ y < {h} (row 0 at the top)"),
        ));
    }
    let out = frame.with_kernel(cloud, assets, |k| -> Result<_> {
        // The render's pixels, row-major.
        let px: Vec<(u32, u32, kernel::PixelOut)> = (0..h)
            .into_par_iter()
            .flat_map_iter(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| (x, y, kernel::shade_pixel(k, x, y)))
            .collect();
        let light = &k.lights[li];
        // The light's searches at the render's shading points: the sun's
        // are the render's own (`PixelOut::search`); another light's are
        // run again at the same point and cap, which is what the render
        // ran (the last multiple-scattering segment's, as for the sun).
        let searched: Vec<(u32, u32, kernel::PixelOut)> = if li == 0 {
            px
        } else {
            px.into_par_iter()
                .map(|(x, y, mut o)| {
                    if o.has_ms {
                        let u = -kernel::camera_ray(&k.camera, x, y);
                        o.search = kernel::collector_search_groups(
                            k.model,
                            light.maps,
                            light.to_light,
                            o.ms_point,
                            u,
                            &light_prm,
                        );
                    }
                    (x, y, o)
                })
                .collect()
        };
        let ms: Vec<&(u32, u32, kernel::PixelOut)> = searched
            .iter()
            .filter(|(_, _, o)| o.search[0].iterations > 0)
            .collect();
        let search_raised = |x: u32, y: u32, p: glam::Vec3, g: usize| -> CollectorResult {
            let u = -kernel::camera_ray(&k.camera, x, y);
            kernel::collector_search(
                k.model,
                light.maps,
                light.to_light,
                Group::multiple(g),
                p,
                u,
                &raised_prm,
            )
        };
        // Raised-cap searches: only where the render stopped at the cap
        // without converging (elsewhere the raised search is the same search).
        let raised: Vec<[CollectorResult; MS_GROUPS]> = ms
            .par_iter()
            .map(|(x, y, o)| {
                std::array::from_fn(|g| {
                    let r = o.search[g];
                    if r.converged || r.iterations < cap {
                        r
                    } else {
                        search_raised(*x, *y, o.ms_point, g)
                    }
                })
            })
            .collect();
        let n_ms = ms.len() as u64;
        let m = n_ms.max(1) as f64;
        let groups: Vec<GroupConvergence> = (0..MS_GROUPS)
            .map(|g| {
                let mut gc = GroupConvergence {
                    group: names[g].to_string(),
                    iterations: vec![0; cap as usize + 1],
                    iterations_raised: vec![0; raised_cap as usize + 1],
                    converged: 0,
                    converged_share: 0.0,
                    converged_raised: 0,
                    converged_share_raised: 0.0,
                    mean_iterations: 0.0,
                    mean_iterations_raised: 0.0,
                    converged_t_share: 0.0,
                    ratio: RatioHistogram::new(),
                    ratio_raised: RatioHistogram::new(),
                };
                let (mut sum, mut sum_r) = (0f64, 0f64);
                let (mut t_all, mut t_conv) = (0f64, 0f64);
                for ((_, _, o), r) in ms.iter().zip(&raised) {
                    let t = o.search[g].t as f64;
                    t_all += t;
                    if o.search[g].converged {
                        t_conv += t;
                    }
                    let s = &o.search[g];
                    let rr = &r[g];
                    gc.iterations[(s.iterations as usize).min(cap as usize)] += 1;
                    gc.iterations_raised[(rr.iterations as usize).min(raised_cap as usize)] += 1;
                    gc.converged += s.converged as u64;
                    gc.converged_raised += rr.converged as u64;
                    // As RenderStats: the f32 AOV value summed in f64, row-major.
                    sum += s.iterations as f32 as f64;
                    sum_r += rr.iterations as f64;
                    gc.ratio.add(s.step, s.sigma);
                    gc.ratio_raised.add(rr.step, rr.sigma);
                }
                gc.converged_share = gc.converged as f64 / m;
                gc.converged_share_raised = gc.converged_raised as f64 / m;
                gc.mean_iterations = sum / m;
                gc.mean_iterations_raised = sum_r / m;
                gc.converged_t_share = if t_all > 0.0 { t_conv / t_all } else { 0.0 };
                gc
            })
            .collect();
        // The other search at the same shading points, the scene's cap.
        let other = settings.other_scheme.then(|| {
            let res: Vec<[CollectorResult; MS_GROUPS]> = ms
                .par_iter()
                .map(|(x, y, o)| {
                    let u = -kernel::camera_ray(&k.camera, *x, *y);
                    kernel::collector_search_groups(
                        k.model,
                        light.maps,
                        light.to_light,
                        o.ms_point,
                        u,
                        &other_prm,
                    )
                })
                .collect();
            SchemeConvergence {
                scheme: scheme_name(other_prm.anderson).to_string(),
                groups: (0..MS_GROUPS)
                    .map(|g| {
                        let (mut conv, mut it, mut t_all, mut t_conv) = (0u64, 0f64, 0f64, 0f64);
                        for r in &res {
                            let r = &r[g];
                            conv += r.converged as u64;
                            it += r.iterations as f64;
                            t_all += r.t as f64;
                            if r.converged {
                                t_conv += r.t as f64;
                            }
                        }
                        SchemeGroup {
                            group: names[g].to_string(),
                            converged: conv,
                            converged_share: conv as f64 / m,
                            converged_t_share: if t_all > 0.0 { t_conv / t_all } else { 0.0 },
                            mean_iterations: it / m,
                        }
                    })
                    .collect(),
            }
        });
        let mut traced = stride_sample(ms.len(), settings.samples);
        for &(x, y) in &settings.pixels {
            let i = ms
                .binary_search_by_key(&(y, x), |(px, py, _)| (*py, *px))
                .map_err(|_| {
                    Error::arg(
                        "--pixel",
                        format!("{x},{y}: the {} light's collector search made no lookup there (no cloud on the eye ray, or no light on it)", settings.light.name()),
                        "pick a pixel on the cloud (render --exr and read the `iters.2` layer: > 0)",
                    )
                })?;
            traced.push(i);
        }
        let trajectories: Vec<Trajectory> = traced
            .into_iter()
            .map(|i| {
                let (x, y, o) = ms[i];
                let u = -kernel::camera_ray(&k.camera, *x, *y);
                let groups = (0..MS_GROUPS)
                    .map(|g| {
                        let mut pts: Vec<TrajectoryPoint> = Vec::new();
                        let mut t_prev: Option<f32> = None;
                        kernel::collector_search_traced(
                            k.model,
                            light.maps,
                            light.to_light,
                            Group::multiple(g),
                            o.ms_point,
                            u,
                            &raised_prm,
                            |s| {
                                let r = &s.result;
                                let rel_dt = match t_prev {
                                    Some(tp) if r.t > 0.0 => {
                                        Some((r.t as f64 - tp as f64).abs() / r.t as f64)
                                    }
                                    _ => None,
                                };
                                t_prev = Some(r.t);
                                pts.push(TrajectoryPoint {
                                    iteration: s.iteration,
                                    step: r.step,
                                    sigma: r.sigma,
                                    ratio: r.step as f64 / r.sigma as f64,
                                    t: r.t,
                                    rel_dt,
                                    converged: r.converged,
                                    c: r.c.to_array(),
                                    d_tau: r.d_tau,
                                    t_tau: r.t_tau,
                                });
                            },
                        );
                        pts
                    })
                    .collect();
                Trajectory {
                    x: *x,
                    y: *y,
                    p: o.ms_point.to_array(),
                    groups,
                }
            })
            .collect();
        Ok((n_ms, groups, trajectories, other))
    })?;
    Ok(ConvergeOutput {
        scene: scene.source.clone(),
        width: w,
        height: h,
        cap,
        raised_cap,
        tolerance: frame.params.tolerance,
        light: settings.light,
        ms_pixels: out.0,
        groups: out.1,
        trajectories: out.2,
        scheme: scheme_name(frame.params.anderson).to_string(),
        other: out.3,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

fn csv_f(v: f64) -> String {
    if v.is_finite() {
        format!("{v:e}")
    } else {
        String::new()
    }
}

/// Sanitised file stem of a group name ("3-4" → "g3-4", "31+" → "g31plus").
pub fn group_file_stem(name: &str) -> String {
    format!("g{}", name.replace('+', "plus"))
}

/// `summary.json`: everything but the per-iteration trajectories (those
/// are in `converge_trajectories.csv`).
pub fn summary_json(out: &ConvergeOutput) -> serde_json::Value {
    serde_json::json!({
        "scene": out.scene.display().to_string(),
        "width": out.width,
        "height": out.height,
        "cap": out.cap,
        "raised_cap": out.raised_cap,
        "tolerance": out.tolerance,
        "light": out.light,
        "ms_pixels": out.ms_pixels,
        "seconds": out.seconds,
        "samples": out.trajectories.len(),
        "sampled_pixels": out.trajectories.iter().map(|t| [t.x, t.y]).collect::<Vec<_>>(),
        "groups": out.groups,
        "scheme": out.scheme,
        "other_scheme": out.other,
    })
}

/// Writes the CSVs, the PNG plots and `summary.json` into `dir` (created
/// if missing); returns the files written, in order.
///
/// - `converge_iterations.csv`: `iterations, cap.<g>…, raised.<g>…` (pixels
///   per lookup count), `converge_iterations.png` (cap) and
///   `converge_iterations_raised.png`;
/// - `converge_ratio.csv`: `bin, log10_lo, log10_hi, cap.<g>…, raised.<g>…`
///   (first row `zero`: exact fixed points), `converge_ratio.png`;
/// - `converge_trajectories.csv`: `sample, x, y, group, iteration, step_m,
///   sigma_m, step_over_sigma, t, rel_dt, converged, within_cap, c_x_m,
///   c_y_m, c_z_m, d_tau, t_tau` (c = c_{i+1}; d, t of the lookup);
///   `converge_traj_<g>.png` (step/σ per iteration) and
///   `converge_dt_<g>.png` (|ΔT|/T per iteration) per group;
/// - `converge_schemes.csv`: `scheme, group, converged_share,
///   converged_t_share, mean_iterations`, the scene's search then the other
///   one (when run), and `converge_schemes.png` (shares per group);
/// - `summary.json` ([`summary_json`]).
pub fn write_converge(dir: impl AsRef<Path>, out: &ConvergeOutput) -> Result<Vec<PathBuf>> {
    let dir = dir.as_ref();
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut written = Vec::new();
    let mut put = |name: &str, bytes: Vec<u8>| -> Result<()> {
        let p = dir.join(name);
        write_bytes_atomic(&p, &bytes)?;
        written.push(p);
        Ok(())
    };
    let names: Vec<&str> = out.groups.iter().map(|g| g.group.as_str()).collect();
    let head = |prefix: &str| {
        names
            .iter()
            .map(|n| format!("{prefix}.{n}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    // Iterations.
    let mut s = format!("iterations,{},{}\n", head("cap"), head("raised"));
    for k in 0..=out.raised_cap as usize {
        let cap: Vec<String> = out
            .groups
            .iter()
            .map(|g| g.iterations.get(k).copied().unwrap_or(0).to_string())
            .collect();
        let raised: Vec<String> = out
            .groups
            .iter()
            .map(|g| g.iterations_raised[k].to_string())
            .collect();
        s += &format!("{k},{},{}\n", cap.join(","), raised.join(","));
    }
    put("converge_iterations.csv", s.into_bytes())?;
    // Ratio.
    let mut s = format!("bin,log10_lo,log10_hi,{},{}\n", head("cap"), head("raised"));
    let zc: Vec<String> = out
        .groups
        .iter()
        .map(|g| g.ratio.zero.to_string())
        .collect();
    let zr: Vec<String> = out
        .groups
        .iter()
        .map(|g| g.ratio_raised.zero.to_string())
        .collect();
    s += &format!("zero,,,{},{}\n", zc.join(","), zr.join(","));
    let edges = RatioHistogram::new().log10_edges;
    for b in 0..RATIO_BINS {
        let e = &edges;
        let c: Vec<String> = out
            .groups
            .iter()
            .map(|g| g.ratio.counts[b].to_string())
            .collect();
        let r: Vec<String> = out
            .groups
            .iter()
            .map(|g| g.ratio_raised.counts[b].to_string())
            .collect();
        s += &format!(
            "{b},{},{},{},{}\n",
            e[b],
            e[b + 1],
            c.join(","),
            r.join(",")
        );
    }
    put("converge_ratio.csv", s.into_bytes())?;
    // Trajectories.
    let mut s = String::from(
        "sample,x,y,group,iteration,step_m,sigma_m,step_over_sigma,t,rel_dt,converged,within_cap,c_x_m,c_y_m,c_z_m,d_tau,t_tau\n",
    );
    for (i, t) in out.trajectories.iter().enumerate() {
        for (g, pts) in t.groups.iter().enumerate() {
            for q in pts {
                s += &format!(
                    "{i},{},{},{},{},{:e},{:e},{},{:e},{},{},{},{:e},{:e},{:e},{:e},{:e}\n",
                    t.x,
                    t.y,
                    names[g],
                    q.iteration,
                    q.step,
                    q.sigma,
                    csv_f(q.ratio),
                    q.t,
                    q.rel_dt.map_or(String::new(), csv_f),
                    q.converged as u8,
                    (q.iteration < out.cap) as u8,
                    q.c[0],
                    q.c[1],
                    q.c[2],
                    q.d_tau,
                    q.t_tau
                );
            }
        }
    }
    put("converge_trajectories.csv", s.into_bytes())?;
    let json = serde_json::to_string_pretty(&summary_json(out))
        .map_err(|e| Error::arg("summary.json", e.to_string(), ""))?;
    put("summary.json", json.into_bytes())?;
    // Both searches side by side (the scene's first).
    let schemes: Vec<SchemeConvergence> = std::iter::once(SchemeConvergence {
        scheme: out.scheme.clone(),
        groups: out
            .groups
            .iter()
            .map(|g| SchemeGroup {
                group: g.group.clone(),
                converged: g.converged,
                converged_share: g.converged_share,
                converged_t_share: g.converged_t_share,
                mean_iterations: g.mean_iterations,
            })
            .collect(),
    })
    .chain(out.other.iter().cloned())
    .collect();
    let mut s = String::from("scheme,group,converged_share,converged_t_share,mean_iterations\n");
    for sc in &schemes {
        for g in &sc.groups {
            s += &format!(
                "{},{},{},{},{}\n",
                sc.scheme, g.group, g.converged_share, g.converged_t_share, g.mean_iterations
            );
        }
    }
    put("converge_schemes.csv", s.into_bytes())?;
    // Plots.
    let step_curve = |counts: &[u64], x0: f64, dx: f64| -> Vec<(f64, f64)> {
        // A histogram as a step line: share of the MS pixels per bin.
        let m = out.ms_pixels.max(1) as f64;
        let mut v = Vec::with_capacity(2 * counts.len());
        for (i, c) in counts.iter().enumerate() {
            let y = *c as f64 / m;
            v.push((x0 + dx * i as f64, y));
            v.push((x0 + dx * (i + 1) as f64, y));
        }
        v
    };
    let mut plots: Vec<(String, Plot)> = Vec::new();
    let frame = |title: String, x: &str, y: &str, ylog: bool| Plot {
        title,
        x: Axis {
            label: x.into(),
            ..Default::default()
        },
        y: Axis {
            label: y.into(),
            log: ylog,
            range: None,
        },
        series: Vec::new(),
        size: (900, 600),
    };
    for (raised, file) in [
        (false, "converge_iterations.png"),
        (true, "converge_iterations_raised.png"),
    ] {
        let c = if raised { out.raised_cap } else { out.cap };
        let mut p = frame(
            format!(
                "{}: lookups per {} search (cap {c}, {} MS pixels)",
                scene_name(out),
                out.light.name(),
                out.ms_pixels
            ),
            "lookups (the last bin includes the searches stopped by the cap)",
            "share of MS pixels",
            false,
        );
        for (g, gc) in out.groups.iter().enumerate() {
            let counts = if raised {
                &gc.iterations_raised
            } else {
                &gc.iterations
            };
            let share = if raised {
                gc.converged_share_raised
            } else {
                gc.converged_share
            };
            p.series.push(Series {
                label: format!("{} ({:.1} % converged)", gc.group, 100.0 * share),
                points: step_curve(counts, -0.5, 1.0),
                color: palette(g),
                style: Style::Line,
            });
        }
        plots.push((file.into(), p));
    }
    let mut p = frame(
        format!(
            "{}: final step/σ at the cap {} (tolerance {})",
            scene_name(out),
            out.cap,
            out.tolerance
        ),
        "log10 step/σ",
        "share of MS pixels",
        false,
    );
    let dx = (RATIO_LOG10_MAX - RATIO_LOG10_MIN) / RATIO_BINS as f64;
    for (g, gc) in out.groups.iter().enumerate() {
        p.series.push(Series {
            label: gc.group.clone(),
            points: step_curve(&gc.ratio.counts, RATIO_LOG10_MIN, dx),
            color: palette(g),
            style: Style::Line,
        });
    }
    let top = out
        .groups
        .iter()
        .flat_map(|g| g.ratio.counts.iter())
        .copied()
        .max()
        .unwrap_or(0) as f64
        / out.ms_pixels.max(1) as f64;
    let lt = (out.tolerance as f64).log10();
    p.series.push(Series {
        label: "tolerance".into(),
        points: vec![(lt, 0.0), (lt, top)],
        color: TOLERANCE_GREY,
        style: Style::Line,
    });
    plots.push(("converge_ratio.png".into(), p));
    let mut p = frame(
        format!(
            "{}: searches converged within the cap {} ({} MS pixels)",
            scene_name(out),
            out.cap,
            out.ms_pixels
        ),
        "order group (1 = 2, 2 = 3-4, 3 = 5-6, 4 = 7-8, 5 = 9-12, 6 = 13-18, 7 = 19-30, 8 = 31+)",
        "share converged",
        false,
    );
    p.y.range = Some((0.0, 1.0));
    for (i, sc) in schemes.iter().enumerate() {
        let gs = &sc.groups;
        let pts = |f: fn(&SchemeGroup) -> f64| -> Vec<(f64, f64)> {
            gs.iter()
                .enumerate()
                .map(|(g, v)| (g as f64 + 1.0, f(v)))
                .collect()
        };
        let mean = gs.iter().map(|v| v.mean_iterations).sum::<f64>() / gs.len().max(1) as f64;
        let scheme = &sc.scheme;
        p.series.push(Series {
            label: format!("{scheme}: pixels (mean {mean:.2} lookups)"),
            points: pts(|v| v.converged_share),
            color: palette(2 * i),
            style: Style::LinePoints,
        });
        p.series.push(Series {
            label: format!("{scheme}: T-weighted"),
            points: pts(|v| v.converged_t_share),
            color: palette(2 * i + 1),
            style: Style::LinePoints,
        });
    }
    plots.push(("converge_schemes.png".into(), p));
    for (g, name) in names.iter().enumerate() {
        for (dt, kind) in [(false, "traj"), (true, "dt")] {
            let mut p = frame(
                format!(
                    "{}: group {name}, {} sampled pixels (cap {}, raised {})",
                    scene_name(out),
                    out.trajectories.len(),
                    out.cap,
                    out.raised_cap
                ),
                "lookup",
                if dt { "|ΔT|/T" } else { "step/σ" },
                true,
            );
            for (i, t) in out.trajectories.iter().enumerate() {
                let pts: Vec<(f64, f64)> = t.groups[g]
                    .iter()
                    .filter_map(|q| {
                        let y = if dt { q.rel_dt? } else { q.ratio };
                        Some((q.iteration as f64 + 1.0, y))
                    })
                    .collect();
                p.series.push(Series {
                    label: String::new(),
                    points: pts,
                    color: palette(i),
                    style: Style::LinePoints,
                });
            }
            let ys = p
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|q| q.1))
                .filter(|v| *v > 0.0 && v.is_finite());
            let (lo, hi) = ys.fold((f64::INFINITY, 0f64), |(l, h), v| (l.min(v), h.max(v)));
            if lo.is_finite() && hi > 0.0 {
                let xc = out.cap as f64 + 0.5;
                p.series.push(Series {
                    label: format!("cap {}", out.cap),
                    points: vec![(xc, lo), (xc, hi)],
                    color: CAP_GREY,
                    style: Style::Line,
                });
            }
            if !dt {
                let tol = out.tolerance as f64;
                p.series.push(Series {
                    label: "tolerance".into(),
                    points: vec![(1.0, tol), (out.raised_cap as f64, tol)],
                    color: TOLERANCE_GREY,
                    style: Style::Line,
                });
            }
            plots.push((format!("converge_{kind}_{}.png", group_file_stem(name)), p));
        }
    }
    for (file, p) in plots {
        let path = dir.join(&file);
        write_png(&p, &path)?;
        written.push(path);
    }
    Ok(written)
}

/// Colour of the tolerance lines (the palette's eighth colour is black).
const TOLERANCE_GREY: (u8, u8, u8) = (150, 150, 150);
/// Colour of the scene's cap line on the trajectory plots.
const CAP_GREY: (u8, u8, u8) = (200, 200, 200);

fn scene_name(out: &ConvergeOutput) -> String {
    out.scene
        .file_stem()
        .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned())
}
