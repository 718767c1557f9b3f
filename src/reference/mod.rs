//! The Monte-Carlo reference: an unbiased volumetric path tracer over exactly
//! the renderer's scene — density, RGB Mie phase functions, camera, lights,
//! ground — with order-resolved layers and per-pixel variance, so the
//! collector renderer (and a GPU port) can be compared with it by a z-test.
//!
//! ```no_run
//! use cloudref::reference::{render_reference, ReferenceSettings, Stop};
//! # fn main() -> cloudref::Result<()> {
//! let scene = cloudref::scene::Scene::load("scenes/sphere.toml")?;
//! let settings = ReferenceSettings { stop: Stop::Spp(64), ..Default::default() };
//! let out = render_reference(&scene, &settings)?;
//! cloudref::film::write_exr("ref.exr", &out.film)?;
//! # Ok(()) }
//! ```
//!
//! Conventions (full text in `docs/validation.md`, section *Reference path
//! tracer*): metres, +y up, propagation directions, cos θ = 1 forward.
//! - **Camera**: pinhole at `camera.position` looking at `look_at`; right =
//!   normalize(forward × up), true up = right × forward; pixel (x, y), origin
//!   top left, is sampled at its centre (x + ½, y + ½) like the renderer, or
//!   uniformly over its square with [`ReferenceSettings::jitter`].
//! - **Lights** (paper §8.1 treats all three as directional): the sun
//!   (propagation `sun.propagation()`, irradiance `sun.irradiance`), the sky
//!   (propagation −y, irradiance `sky.color`), the ground light (propagation
//!   +y, irradiance `ground_light.color`). The physically hemispherical sky is
//!   not modelled. Delta lights are reached only by next-event estimation;
//!   they are never seen directly.
//! - **Ground** (`ground.enabled`): opaque Lambertian plane y = height; it
//!   shadows the sun and sky, not the ground light (which stands for light
//!   from the ground).
//! - **Background**: black, unless [`ReferenceSettings::environment`] gives a
//!   uniform radiance for escaped paths (the furnace test).
//! - **Not modelled**: aerial perspective (a post effect of the renderer) and
//!   tone mapping; the output is linear radiance with exposure 1.
//!
//! Layers: main `R, G, B, A` (A = 1 − transmittance of the cloud along the
//! eye ray, with the physical κ), `direct` (order 0: ground/environment seen
//! directly or through the cloud), `group.<label>` for the 9 order groups
//! ([`crate::transport::ORDER_GROUPS`]: `group.1` is single scattering),
//! `single` (a copy of `group.1` under the renderer's name for it), and
//! the variance of the mean of each in [`variance_layer_name`] (`var`,
//! `direct.var`, `group.2.var`, `single.var`, …).
//!
//! Determinism: sample j of pixel i uses `Rng::for_item(seed, &[i, j])`; each
//! pixel accumulates its samples in order on one thread: same bits for any
//! thread count and any pass schedule, for a fixed sample count (`Stop::Spp`).

pub mod checkpoint;
pub mod media;
pub mod mie_phases;
pub mod path;
pub mod safe;
pub mod tracker;

pub use media::{ChannelMedium, Media};
pub use path::{order_layer, Ground, Light, World, GROUP_LAYERS, N_ORDER_LAYERS};
pub use tracker::{Scratch, Tracker, GRID_MIN_TRIANGLES};

use glam::{DVec3, Vec3};
use rayon::prelude::*;
use std::time::Instant;

use crate::film::{variance_layer_name, Film, DEFAULT_LAYER};
use crate::geometry::CloudGeometry;
use crate::progress::Progress;
use crate::rng::Rng;
use crate::scene::Scene;
use crate::transport::{Group, ORDER_GROUPS};
use crate::{Error, Result};

/// When the progressive rendering stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stop {
    /// Exactly this many samples per pixel (≥ 2): bit-reproducible.
    Spp(u64),
    /// After the pass during which this many seconds have elapsed (the
    /// sample count, hence the result, depends on the machine's speed).
    TimeS(f64),
    /// When the image's relative standard error
    /// sqrt(Σ var) / sqrt(Σ mean²) over the main R, G, B of all pixels is
    /// at most this (checked after each pass; depends on pass boundaries
    /// only through the sample count).
    TargetRelErr(f64),
}

/// How a sample's random walks serve the three colour channels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Walks {
    /// One walk carries all three channels with per-channel weights
    /// (spectral tracking and the balance heuristic over the channels'
    /// phase functions; `docs/validation.md`, *One walk for three
    /// channels*): a third of the walks when the channels' media differ.
    #[default]
    Shared,
    /// One walk per distinct channel medium, each its channel's analog
    /// walk (weights 1 in the cloud).
    PerChannel,
}

impl Walks {
    /// Parses `shared` or `per-channel` (the `--walks` flag).
    pub fn parse(s: &str) -> Result<Walks> {
        match s {
            "shared" => Ok(Walks::Shared),
            "per-channel" => Ok(Walks::PerChannel),
            _ => Err(Error::arg(
                "--walks",
                format!("unknown value {s:?}"),
                "use shared (one walk for R, G, B) or per-channel",
            )),
        }
    }

    /// The flag's spelling.
    pub fn name(self) -> &'static str {
        match self {
            Walks::Shared => "shared",
            Walks::PerChannel => "per-channel",
        }
    }
}

/// Settings of [`render_reference`].
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSettings {
    /// Stopping rule.
    pub stop: Stop,
    /// Largest sample count per pixel for `TimeS` / `TargetRelErr`.
    pub max_spp: u64,
    /// Random seed.
    pub seed: u64,
    /// Truncated (5°) phase functions with κ(1 − f) instead of the full Mie
    /// ones: orders then count as in the collector tables.
    pub truncated: bool,
    /// Sample pixels uniformly over their square (box filter) instead of at
    /// their centres.
    pub jitter: bool,
    /// Radiance of escaped paths (uniform environment), RGB; `None` = black.
    pub environment: Option<[f32; 3]>,
    /// Draw a progress bar (only when stderr is a terminal).
    pub progress: bool,
    /// One walk for the three channels, or one per channel medium. With
    /// one medium for all channels both are the same walk, bit for bit.
    pub walks: Walks,
}

impl Default for ReferenceSettings {
    fn default() -> Self {
        ReferenceSettings {
            stop: Stop::Spp(64),
            max_spp: 1 << 20,
            seed: 1,
            truncated: false,
            jitter: false,
            environment: None,
            progress: false,
            walks: Walks::Shared,
        }
    }
}

/// What [`render_reference`] returns.
#[derive(Clone, Debug)]
pub struct ReferenceOutput {
    /// Mean and variance layers (module docs).
    pub film: Film,
    /// Samples per pixel taken.
    pub spp: u64,
    /// Wall time, s.
    pub seconds: f64,
    /// Final relative standard error of the main RGB (see [`Stop::TargetRelErr`]).
    pub rel_err: f64,
    /// Per channel R, G, B, the median over the pixels with a positive mean
    /// of the pixel's relative standard error (the noise a viewer sees in a
    /// typical pixel; `seconds × (e / 0.05)²` estimates the time to 5 %).
    pub median_pixel_rel_err: [f64; 3],
    /// Scene features the reference does not model (e.g. aerial perspective).
    pub warnings: Vec<String>,
    /// The walks taken ([`effective_walks`]).
    pub walks: Walks,
}

/// A pinhole camera (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye, m.
    pub position: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    tan_half: f64,
    width: usize,
    height: usize,
}

impl Camera {
    /// The scene's camera.
    pub fn from_scene(scene: &Scene) -> Camera {
        let c = &scene.camera;
        let f = (c.look_at - c.position).normalize().as_dvec3();
        let r = f.cross(c.up.as_dvec3()).normalize();
        Camera {
            position: c.position.as_dvec3(),
            forward: f,
            right: r,
            up: r.cross(f),
            tan_half: (0.5 * (c.fov_deg as f64).to_radians()).tan(),
            width: c.width as usize,
            height: c.height as usize,
        }
    }

    /// Unit direction through image position (px, py) in pixels (origin top
    /// left; (x + ½, y + ½) is the centre of pixel (x, y)).
    pub fn direction(&self, px: f64, py: f64) -> DVec3 {
        let aspect = self.width as f64 / self.height as f64;
        let sx = (2.0 * px / self.width as f64 - 1.0) * self.tan_half * aspect;
        let sy = (1.0 - 2.0 * py / self.height as f64) * self.tan_half;
        (self.forward + self.right * sx + self.up * sy).normalize()
    }
}

/// Values per sample: main RGBA, then N_ORDER_LAYERS × RGB.
const NV: usize = 4 + 3 * N_ORDER_LAYERS;

/// The world of a scene: lights and ground exactly as the scene format
/// defines them (module docs).
pub fn scene_world<'a>(
    scene: &Scene,
    geometry: &'a CloudGeometry,
    media: &'a Media,
    environment: Option<[f32; 3]>,
) -> World<'a> {
    let v = |c: Vec3| [c.x as f64, c.y as f64, c.z as f64];
    let mut lights = Vec::new();
    if scene.sun.irradiance != Vec3::ZERO {
        lights.push(Light {
            to_light: scene.sun.to_sun().as_dvec3().normalize(),
            irradiance: v(scene.sun.irradiance),
            shadowed_by_ground: true,
        });
    }
    if scene.sky.enabled && scene.sky.color != Vec3::ZERO {
        lights.push(Light {
            to_light: DVec3::Y,
            irradiance: v(scene.sky.color),
            shadowed_by_ground: true,
        });
    }
    if scene.ground_light.enabled && scene.ground_light.color != Vec3::ZERO {
        lights.push(Light {
            to_light: -DVec3::Y,
            irradiance: v(scene.ground_light.color),
            shadowed_by_ground: false,
        });
    }
    let ground = scene.ground.enabled.then(|| Ground {
        height: scene.ground.height as f64,
        albedo: v(scene.ground.albedo),
    });
    World {
        tracker: Tracker::with_safe_grid(geometry),
        media,
        lights,
        ground,
        environment: environment.map_or([0.0; 3], |e| [e[0] as f64, e[1] as f64, e[2] as f64]),
    }
}

/// Renders the reference of `scene` (builds its geometry and optics).
pub fn render_reference(scene: &Scene, settings: &ReferenceSettings) -> Result<ReferenceOutput> {
    check_settings(settings)?;
    let geometry = CloudGeometry::build(scene)?;
    let media = Media::from_scene(scene, &geometry, settings.truncated)?;
    render_reference_with(scene, &geometry, &media, settings)
}

fn check_settings(s: &ReferenceSettings) -> Result<()> {
    match s.stop {
        Stop::Spp(n) if n < 2 => Err(Error::arg(
            "--spp",
            format!("must be at least 2 (the variance needs two samples), got {n}"),
            "e.g. --spp 64",
        )),
        Stop::TimeS(t) if !(t.is_finite() && t > 0.0) => Err(Error::arg(
            "--time-s",
            format!("must be finite and > 0, got {t}"),
            "e.g. --time-s 60",
        )),
        Stop::TargetRelErr(e) if !(e.is_finite() && e > 0.0) => Err(Error::arg(
            "--target-rel-err",
            format!("must be finite and > 0, got {e}"),
            "e.g. --target-rel-err 0.01",
        )),
        _ if s.max_spp < 2 => Err(Error::arg("max_spp", "must be at least 2", "")),
        _ => {
            if let Some(e) = s.environment {
                if e.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
                    return Err(Error::arg(
                        "environment",
                        "radiance must be finite and ≥ 0",
                        "",
                    ));
                }
            }
            Ok(())
        }
    }
}

/// Renders with given geometry and media (e.g. validation media from
/// [`Media::uniform`]).
pub fn render_reference_with(
    scene: &Scene,
    geometry: &CloudGeometry,
    media: &Media,
    settings: &ReferenceSettings,
) -> Result<ReferenceOutput> {
    render_reference_inner(scene, geometry, media, settings, None)
}

/// [`render_reference`] saving its state to a checkpoint (after passes, at
/// most every `ckpt.every_s` seconds, and at the end) and, with
/// `ckpt.resume`, starting from that checkpoint when it exists: the result
/// is bit-identical to an uninterrupted run of the same total samples
/// ([`checkpoint`] says why). A checkpoint of more samples than `Stop::Spp`
/// asks for is an error.
pub fn render_reference_checkpointed(
    scene: &Scene,
    settings: &ReferenceSettings,
    ckpt: &checkpoint::CheckpointSettings,
) -> Result<ReferenceOutput> {
    check_settings(settings)?;
    if !(ckpt.every_s.is_finite() && ckpt.every_s >= 0.0) {
        return Err(Error::arg(
            "--checkpoint-every-s",
            format!("must be finite and ≥ 0, got {}", ckpt.every_s),
            "e.g. --checkpoint-every-s 60",
        ));
    }
    crate::util::atomic::check_output_path(&ckpt.path, "--checkpoint")?;
    let geometry = CloudGeometry::build(scene)?;
    let media = Media::from_scene(scene, &geometry, settings.truncated)?;
    render_reference_inner(scene, &geometry, &media, settings, Some(ckpt))
}

fn render_reference_inner(
    scene: &Scene,
    geometry: &CloudGeometry,
    media: &Media,
    settings: &ReferenceSettings,
    ckpt: Option<&checkpoint::CheckpointSettings>,
) -> Result<ReferenceOutput> {
    check_settings(settings)?;
    let cam = Camera::from_scene(scene);
    let (w, h) = (cam.width, cam.height);
    let npix = w * h;
    let bytes = npix as u64 * (NV as u64) * 16;
    if let Some(avail) = crate::scene::available_memory_bytes() {
        if bytes > avail / 10 * 9 {
            return Err(Error::arg(
                "--width/--height",
                format!(
                    "the reference's accumulators need {} MiB, more than 90 % of the available memory",
                    bytes >> 20
                ),
                "render a smaller image",
            ));
        }
    }
    // from here: the safe grid's build (in the world's tracker) is part of the run
    let t0 = Instant::now();
    let world = scene_world(scene, geometry, media, settings.environment);
    let warnings = unmodelled(scene);
    let mut sums = vec![0.0f64; npix * NV * 2];
    let target = match settings.stop {
        Stop::Spp(n) => n,
        _ => settings.max_spp,
    };
    let bar = if settings.progress {
        Progress::new(target * h as u64, "reference")
    } else {
        Progress::hidden()
    };
    let mut done = 0u64;
    let mut pass = 2u64;
    let fp = checkpoint::fingerprint(scene, settings, w, h, NV);
    if let Some(c) = ckpt.filter(|c| c.resume) {
        if let Some(saved) = checkpoint::read(&c.path)? {
            if saved.fingerprint != fp || saved.sums.len() != sums.len() {
                return Err(Error::input(
                    &c.path,
                    "fingerprint",
                    "the checkpoint was made with another scene, size, seed, phase, jitter, walks or version",
                    "resume with the same scene, --set, --width/--height, --seed, --truncated, --jitter and --walks, or delete it",
                ));
            }
            if let Stop::Spp(n) = settings.stop {
                if saved.done > n {
                    return Err(Error::arg(
                        "--spp",
                        format!(
                            "the checkpoint already holds {} samples per pixel, more than {n}",
                            saved.done
                        ),
                        format!("ask for --spp {} or more", saved.done),
                    ));
                }
            }
            done = saved.done;
            pass = saved.pass;
            sums = saved.sums;
        }
    }
    let save = |sums: &Vec<f64>, done: u64, pass: u64| -> Result<()> {
        match ckpt {
            Some(c) => checkpoint::write(
                &c.path,
                &checkpoint::Checkpoint {
                    fingerprint: fp,
                    done,
                    pass,
                    sums: sums.clone(),
                },
            ),
            None => Ok(()),
        }
    };
    let mut last_save = Instant::now();
    bar.inc(done * h as u64);
    let mut rel_err = if done >= 2 {
        relative_error(&sums, done)
    } else {
        f64::INFINITY
    };
    // the media of the per-medium walks; empty: one walk for all channels
    let mut unique = Vec::new();
    for (c, &m) in media.channel.iter().enumerate() {
        if !media.channel[..c].contains(&m) {
            unique.push(m);
        }
    }
    if settings.walks == Walks::Shared && unique.len() > 1 {
        unique.clear();
    }
    while done < target {
        let n = pass.min(target - done);
        let first = done;
        sums.par_chunks_mut(w * NV * 2)
            .enumerate()
            .for_each(|(y, row)| {
                let mut scratch = Scratch::default();
                for x in 0..w {
                    let pix = (y * w + x) as u64;
                    let acc = &mut row[x * NV * 2..(x + 1) * NV * 2];
                    for j in first..first + n {
                        let mut rng = Rng::for_item(settings.seed, &[pix, j]);
                        let v = sample(
                            &world,
                            &cam,
                            &unique,
                            x,
                            y,
                            settings.jitter,
                            &mut rng,
                            &mut scratch,
                        );
                        for (i, &vi) in v.iter().enumerate() {
                            acc[2 * i] += vi;
                            acc[2 * i + 1] += vi * vi;
                        }
                    }
                }
                bar.inc(n);
            });
        done += n;
        rel_err = relative_error(&sums, done);
        let stop = match settings.stop {
            Stop::Spp(_) => false,
            Stop::TimeS(t) => t0.elapsed().as_secs_f64() >= t,
            Stop::TargetRelErr(e) => rel_err <= e,
        };
        if stop {
            break;
        }
        pass = (pass * 2).min(64);
        if let Some(c) = ckpt {
            if done < target && last_save.elapsed().as_secs_f64() >= c.every_s {
                save(&sums, done, pass)?;
                last_save = Instant::now();
            }
        }
    }
    bar.finish();
    save(&sums, done, pass)?;
    let film = make_film(w, h, &sums, done, scene, settings, media)?;
    Ok(ReferenceOutput {
        film,
        spp: done,
        seconds: t0.elapsed().as_secs_f64(),
        rel_err,
        median_pixel_rel_err: if done >= 2 {
            median_pixel_relative_error(&sums, done)
        } else {
            [f64::INFINITY; 3]
        },
        warnings,
        walks: effective_walks(media, settings.walks),
    })
}

/// One sample of pixel (x, y): NV values. `unique`: the media of the
/// per-medium walks, or empty for one walk serving all channels.
#[allow(clippy::too_many_arguments)]
fn sample(
    world: &World,
    cam: &Camera,
    unique: &[usize],
    x: usize,
    y: usize,
    jitter: bool,
    rng: &mut Rng,
    s: &mut Scratch,
) -> [f64; NV] {
    let (jx, jy) = if jitter {
        (rng.f64(), rng.f64())
    } else {
        (0.5, 0.5)
    };
    let d = cam.direction(x as f64 + jx, y as f64 + jy);
    let o = cam.position;
    let mut out = [0.0f64; NV];
    // A: opacity of the cloud along the eye ray (up to the ground), physical κ
    let tg = match &world.ground {
        Some(g) if d.y < 0.0 && o.y > g.height => (g.height - o.y) / d.y,
        _ => f64::INFINITY,
    };
    s.set_origin_inside(false);
    out[3] = 1.0
        - world
            .tracker
            .transmittance(o, d, tg, world.media.extinction_full, rng, s);
    let mut acc = [[0.0f64; 3]; N_ORDER_LAYERS];
    if unique.is_empty() {
        world.trace_rgb(o, d, rng, s, &mut acc);
    }
    for &m in unique {
        world.trace(m, o, d, rng, s, &mut acc);
    }
    for (l, a) in acc.iter().enumerate() {
        for c in 0..3 {
            out[c] += a[c];
            out[4 + 3 * l + c] = a[c];
        }
    }
    out
}

/// The walks a run takes: [`Walks::Shared`] whenever one walk serves all
/// three channels (one medium for all, or asked for), so that a consumer
/// knows the channels' noise is correlated.
pub fn effective_walks(media: &Media, asked: Walks) -> Walks {
    let one = media.channel.iter().all(|&m| m == media.channel[0]);
    if one {
        Walks::Shared
    } else {
        asked
    }
}

/// Per channel R, G, B: the median over the pixels whose mean is positive
/// of the pixel's relative standard error sqrt(var of the mean) / mean
/// (infinite when no pixel's mean is positive).
fn median_pixel_relative_error(sums: &[f64], n: u64) -> [f64; 3] {
    let nf = n as f64;
    std::array::from_fn(|c| {
        let mut e: Vec<f64> = sums
            .chunks_exact(NV * 2)
            .filter_map(|px| {
                let (s, q) = (px[2 * c], px[2 * c + 1]);
                let mean = s / nf;
                (mean > 0.0).then(|| ((q - s * mean) / (nf * (nf - 1.0))).max(0.0).sqrt() / mean)
            })
            .collect();
        if e.is_empty() {
            return f64::INFINITY;
        }
        let mid = e.len() / 2;
        let (_, m, _) = e.select_nth_unstable_by(mid, f64::total_cmp);
        *m
    })
}

fn relative_error(sums: &[f64], n: u64) -> f64 {
    let nf = n as f64;
    let (mut var, mut m2) = (0.0, 0.0);
    for px in sums.chunks_exact(NV * 2) {
        for c in 0..3 {
            let (s, q) = (px[2 * c], px[2 * c + 1]);
            let mean = s / nf;
            var += ((q - s * mean) / (nf * (nf - 1.0))).max(0.0);
            m2 += mean * mean;
        }
    }
    if m2 > 0.0 {
        (var / m2).sqrt()
    } else if var > 0.0 {
        f64::INFINITY
    } else {
        0.0
    }
}

/// What the reference tracer ignores in `scene`, one sentence each with the
/// fix: aerial perspective (a post effect of the renderer), and the
/// renderer's switches `render.single_scattering` / `render.groups` (the
/// tracer always sums every scattering order). Empty when the reference
/// and the renderer see the same scene. `cloudref reference` prints these
/// before it starts, and [`ReferenceOutput::warnings`] repeats them.
pub fn unmodelled(scene: &Scene) -> Vec<String> {
    let mut w = Vec::new();
    if scene.atmosphere.aerial_perspective {
        w.push(
            "atmosphere.aerial_perspective is on: the reference does not model it (compare with --set atmosphere.aerial_perspective=false)".to_string(),
        );
    }
    if !scene.render.single_scattering {
        w.push(
            "render.single_scattering is off: the reference ignores it and still writes single scattering (layers `single` and `group.1`, and in RGBA)".to_string(),
        );
    }
    if !scene.render.groups {
        w.push(
            "render.groups is off: the reference ignores it and still writes multiple scattering (layers `group.2` … `group.31+`, and in RGBA)".to_string(),
        );
    }
    w
}

/// The layer name of single scattering, in the renderer's EXR and (as well
/// as [`group_layer_name`]`(0)`, `group.1`) in the reference's.
pub const SINGLE_LAYER: &str = "single";

/// The layer name of order group `g` (0..9): `group.<label>`, e.g. `group.1`
/// (single scattering), `group.3-4`, `group.31+`.
pub fn group_layer_name(g: usize) -> String {
    format!("group.{}", ORDER_GROUPS[g])
}

/// The layer name of the unscattered (order 0) contribution.
pub const DIRECT_LAYER: &str = "direct";

fn make_film(
    w: usize,
    h: usize,
    sums: &[f64],
    n: u64,
    scene: &Scene,
    settings: &ReferenceSettings,
    media: &Media,
) -> Result<Film> {
    let mut film = Film::new(w, h)?;
    let nf = n as f64;
    let mut names = vec![(DEFAULT_LAYER.to_string(), 0usize, 4usize)];
    names.push((DIRECT_LAYER.to_string(), 4, 3));
    let group_at = |g: Group| 4 + 3 * (GROUP_LAYERS + g.index());
    for g in Group::all() {
        names.push((group_layer_name(g.index()), group_at(g), 3));
    }
    // Single scattering under the renderer's name too (the same samples as
    // `group.1`), so that one name reads it from both files.
    names.push((SINGLE_LAYER.to_string(), group_at(Group::SINGLE), 3));
    for (name, off, nc) in &names {
        let chans: &[&str] = if *nc == 4 {
            &["R", "G", "B", "A"]
        } else {
            &["R", "G", "B"]
        };
        let mean_id = film.add_layer(name, chans)?;
        let var_id = film.add_layer(&variance_layer_name(name), chans)?;
        for y in 0..h {
            for x in 0..w {
                let px = &sums[(y * w + x) * NV * 2..];
                let mut mv = [0f32; 4];
                let mut vv = [0f32; 4];
                for c in 0..*nc {
                    let (s, q) = (px[2 * (off + c)], px[2 * (off + c) + 1]);
                    let mean = s / nf;
                    mv[c] = mean as f32;
                    vv[c] = ((q - s * mean) / (nf * (nf - 1.0))).max(0.0) as f32;
                }
                film.set(mean_id, x, y, &mv[..*nc]);
                film.set(var_id, x, y, &vv[..*nc]);
            }
        }
    }
    film.set_attribute("reference.scene", &scene.source.display().to_string());
    film.set_attribute("reference.spp", &n.to_string());
    film.set_attribute("reference.seed", &settings.seed.to_string());
    film.set_attribute(
        "reference.phase",
        if media.truncated {
            "mie-truncated-5deg"
        } else {
            "mie-full"
        },
    );
    film.set_attribute(
        "reference.extinction_per_m",
        &format!("{}", media.extinction_full),
    );
    film.set_attribute("reference.jitter", &settings.jitter.to_string());
    film.set_attribute(
        "reference.walks",
        effective_walks(media, settings.walks).name(),
    );
    Ok(film)
}
