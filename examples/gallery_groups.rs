//! Used by `scripts/gallery.sh`: for one scene's collector render and
//! Monte-Carlo reference (EXRs of the same size), writes the reference
//! tone-mapped as the scene says (the same operator as `cloudref render`'s
//! PNG) and a bar chart of the per-order-group ratio Σ render / Σ reference
//! (`cloudref::validate::groups::group_bias`, over the pixels where the
//! reference's opacity exceeds 0.5), and prints the ratios as one JSON line.
//!
//! `cargo run --release --example gallery_groups -- SCENE.toml RENDER.exr REFERENCE.exr REF.png BARS.png`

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
    if a.len() != 6 {
        return Err(cloudref::Error::arg(
            "arguments",
            format!("{} given", a.len().saturating_sub(1)),
            "SCENE.toml RENDER.exr REFERENCE.exr REF.png BARS.png",
        ));
    }
    let scene = Scene::load(&a[1])?;
    let render = cloudref::film::read_exr(&a[2])?;
    let reference = cloudref::film::read_exr(&a[3])?;
    let png = cloudref::render::tonemapped(&scene, &reference)?;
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
