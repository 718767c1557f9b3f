//! Used by `scripts/gallery.sh`: for one scene's collector render and
//! Monte-Carlo reference (EXRs of the same size, pixel centres, aerial
//! perspective off), writes
//! - the reference as the render shows it: its black background replaced by
//!   the render's (`R, G, B += (1 − A)·L_bg` on every pixel whose eye ray
//!   meets no ground, `L_bg` = [`cloudref::render::background_radiance`]: the
//!   background lights nothing in either, so this is display only), as an EXR
//!   (for `cloudref compare`'s heat map) and tone-mapped as the scene says
//!   at the render's log-average luminance (so that a brightness difference
//!   stays visible instead of being exposed away);
//! - a bar chart of the per-order-group ratio Σ render / Σ reference
//!   (`cloudref::validate::groups::group_bias`, over the pixels where the
//!   reference's opacity exceeds 0.5), and prints the ratios as one JSON line.
//!
//! `cargo run --release --example gallery_groups -- SCENE.toml RENDER.exr REFERENCE.exr REF.png BARS.png REF-SHOWN.exr`

use cloudref::plot::{write_png, Axis, Plot, Series, Style};
use cloudref::scene::Scene;
use cloudref::validate::groups::group_bias;

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn run() -> cloudref::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 7 {
        return Err(cloudref::Error::arg(
            "arguments",
            format!("{} given", a.len().saturating_sub(1)),
            "SCENE.toml RENDER.exr REFERENCE.exr REF.png BARS.png REF-SHOWN.exr",
        ));
    }
    let scene = Scene::load(&a[1])?;
    let render = cloudref::film::read_exr(&a[2])?;
    let reference = cloudref::film::read_exr(&a[3])?;
    let shown = over_background(&scene, &reference)?;
    cloudref::film::write_exr(&a[6], &shown)?;
    let (_, _, lavg) = cloudref::render::tonemap_inputs(&scene, &render)?;
    let png = cloudref::render::tonemapped_at(&scene, &shown, lavg)?;
    cloudref::film::write_png_srgb8(&a[4], &png)?;
    let report = group_bias(&render, &reference, 0.5)?;
    let name = std::path::Path::new(&a[1])
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut series = Vec::new();
    for (i, g) in report.groups.iter().enumerate() {
        let (x0, x1) = (i as f64 + 0.15, i as f64 + 0.85);
        let y = if g.reference > 0.0 { g.ratio } else { 0.0 };
        series.push(Series {
            label: String::new(),
            points: vec![(x0, 0.0), (x0, y), (x1, y), (x1, 0.0), (x0, 0.0)],
            color: if g.group == "total" {
                (0, 0, 0)
            } else {
                (0, 114, 178)
            },
            style: Style::Line,
        });
    }
    let n = report.groups.len() as f64;
    series.push(Series {
        label: "render = reference".into(),
        points: vec![(0.0, 1.0), (n, 1.0)],
        color: (213, 94, 0),
        style: Style::Line,
    });
    let labels: Vec<&str> = report.groups.iter().map(|g| g.group.as_str()).collect();
    let plot = Plot {
        title: format!("{name}: Σ render / Σ reference per group"),
        x: Axis {
            label: format!("group: {}", labels.join(" | ")),
            log: false,
            range: Some((0.0, n)),
        },
        y: Axis {
            label: "ratio".into(),
            log: false,
            range: Some((0.0, 2.5)),
        },
        series,
        size: (480, 240),
    };
    write_png(&plot, &a[5])?;
    let groups: Vec<serde_json::Value> = report
        .groups
        .iter()
        .map(|g| serde_json::json!({"group": g.group, "ratio": g.ratio, "reference_se": g.reference_se, "reference": g.reference}))
        .collect();
    println!(
        "{}",
        serde_json::json!({"scene": name, "pixels": report.pixels, "groups": groups})
    );
    Ok(())
}

/// The reference film with its main `R, G, B` over the render's background:
/// `+ (1 − A)·L_bg` where the pixel centre's eye ray meets no ground (module
/// docs); every other layer as it was.
fn over_background(
    scene: &Scene,
    reference: &cloudref::film::Film,
) -> cloudref::Result<cloudref::film::Film> {
    use cloudref::render::kernel::pixel::{camera_ray, CameraRig};
    let (w, h) = (reference.width(), reference.height());
    let c = &scene.camera;
    let rig = CameraRig::new(c.position, c.look_at, c.up, c.fov_deg, w as u32, h as u32)
        .ok_or_else(|| cloudref::Error::arg("camera", "degenerate", "fix the scene's camera"))?;
    let bg = cloudref::render::background_radiance(scene);
    let g = &scene.ground;
    let mut film = reference.clone();
    let id = film
        .layer_id(cloudref::film::DEFAULT_LAYER)
        .ok_or_else(|| {
            cloudref::Error::arg("reference", "no main layer", "pass a reference EXR")
        })?;
    let layer = film.layer_mut(id);
    let ch = |n: &str| layer.channel_index(n);
    let (Some(r), Some(gc), Some(b), Some(al)) = (ch("R"), ch("G"), ch("B"), ch("A")) else {
        return Err(cloudref::Error::arg(
            "reference",
            "main layer without R, G, B, A",
            "pass a `cloudref reference` EXR",
        ));
    };
    for y in 0..h {
        for x in 0..w {
            let d = camera_ray(&rig, x as u32, y as u32);
            let t_ground = (g.height - c.position.y) / d.y;
            if g.enabled && d.y != 0.0 && t_ground > 0.0 {
                continue;
            }
            let tr = (1.0 - layer.get(x, y, al)).clamp(0.0, 1.0);
            for (k, cc) in [r, gc, b].into_iter().enumerate() {
                let v = layer.get(x, y, cc) + tr * bg[k];
                layer.set(x, y, cc, v);
            }
        }
    }
    Ok(film)
}
