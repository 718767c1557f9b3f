//! What the examples that rescale the kernel's order groups against a
//! reference share (`two_collectors`, `depth_coverage`): the render and the
//! kernel at the reference's size, the pixels whose multiple scattering one
//! eye-ray segment carries, and the per-group comparison of a rescaled film.

#![allow(dead_code)]

use glam::Vec3;

use cloudref::film::Film;
use cloudref::geometry::CloudGeometry;
use cloudref::render::kernel::{self, MS_GROUPS};
use cloudref::render::{ms_group_names, render_cloud, Assets, Frame, RenderSettings};
use cloudref::scene::Scene;
use cloudref::validate::groups::{group_bias, GroupReport};
use cloudref::{Error, Result};

/// A scene rendered at its reference's size, with what its kernel needs.
pub struct Prepared {
    /// The render (every layer).
    pub film: Film,
    /// The cloud the render used.
    pub cloud: CloudGeometry,
    /// Tables and phase texture.
    pub assets: Assets,
    /// The frame (light maps), for [`Frame::with_kernel`].
    pub frame: Frame,
}

/// Renders `scene` at `reference`'s size and prepares its frame.
pub fn prepare(scene: &Scene, reference: &Film) -> Result<Prepared> {
    let settings = RenderSettings {
        width: Some(reference.width() as u32),
        height: Some(reference.height() as u32),
        ..RenderSettings::default()
    };
    let cloud = CloudGeometry::build(scene)?;
    let assets = Assets::prepare(scene, None)?;
    let film = render_cloud(scene, &settings, &assets, &cloud)?.film;
    let frame = Frame::prepare(scene, &settings, &cloud)?;
    Ok(Prepared {
        film,
        cloud,
        assets,
        frame,
    })
}

/// The shading point p and the direction toward the eye u of pixel (x, y)'s
/// multiple scattering, when the kernel shaded some there and its eye ray
/// crosses the mesh once (one segment: the group layers hold that
/// segment's radiance only).
pub fn single_segment_ms(k: &kernel::Kernel, x: u32, y: u32) -> Option<(Vec3, Vec3)> {
    let o = kernel::shade_pixel(k, x, y);
    if !o.has_ms {
        return None;
    }
    let dir = kernel::camera_ray(&k.camera, x, y);
    let t_ground = kernel::ground_distance(k, k.camera.origin, dir);
    let mut segments = 0;
    kernel::eye_segments(k, k.camera.origin, dir, t_ground, |_, _| {
        segments += 1;
        true
    });
    (segments == 1).then_some((o.ms_point, -dir))
}

/// `film` with every group layer's pixel i scaled by `factor(i)[g]` per
/// channel, compared with `reference` per group over the pixels whose
/// reference opacity exceeds `alpha` ([`group_bias`]).
pub fn rescaled_bias(
    film: &Film,
    reference: &Film,
    alpha: f32,
    factor: impl Fn(usize) -> [Vec3; MS_GROUPS],
) -> Result<GroupReport> {
    let mut film = film.clone();
    let w = film.width();
    let n = w * film.height();
    let factors: Vec<[Vec3; MS_GROUPS]> = (0..n).map(factor).collect();
    for (g, name) in ms_group_names().iter().enumerate() {
        let id = film
            .layer_id(&format!("group.{name}"))
            .ok_or_else(|| Error::arg("render", "no group layer", "render with groups on"))?;
        let layer = film.layer_mut(id);
        for (i, f) in factors.iter().enumerate() {
            let (x, y) = (i % w, i / w);
            for (c, m) in f[g].to_array().into_iter().enumerate() {
                let v = layer.get(x, y, c) * m;
                layer.set(x, y, c, v);
            }
        }
    }
    group_bias(&film, reference, alpha)
}

/// A report's groups as JSON: ratio, reference sum and its standard error.
pub fn groups_json(rep: &GroupReport) -> Vec<serde_json::Value> {
    rep.groups
        .iter()
        .map(|g| {
            serde_json::json!({"group": g.group, "ratio": g.ratio, "reference": g.reference, "reference_se": g.reference_se})
        })
        .collect()
}

/// The command line, checked to name at least a scene and a reference
/// (`usage`: the arguments after the program's name, for the error).
pub fn scene_and_reference_args(usage: &str) -> Result<Vec<String>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        return Err(Error::arg(
            "arguments",
            format!("{} given", args.len().saturating_sub(1)),
            usage,
        ));
    }
    Ok(args)
}
