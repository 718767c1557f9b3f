//! The named views of `scenes/` show the effects they are named for: the
//! cloudbow of `glory.toml` sits where the droplets' Mie phase function puts
//! it, red outside blue; the backlit cumulus has a silver lining (its rim
//! brighter than its body); and every shipped scene renders to finite,
//! non-negative, not-all-black images. Small images keep the file within a
//! few seconds.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use cloudref::render::kernel::{camera_ray, CameraRig};
use cloudref::render::{render_with, Assets, RenderOutput, RenderSettings};
use cloudref::scene::Scene;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The default droplets' assets (every shipped scene uses them), once.
fn assets() -> &'static Assets {
    static A: OnceLock<Assets> = OnceLock::new();
    A.get_or_init(|| {
        let s = Scene::load(root().join("scenes/glory.toml")).unwrap();
        Assets::prepare(&s, Some(&root().join("data/transport.ctt"))).unwrap()
    })
}

fn load(path: &Path, sets: &[(&str, &str)]) -> Scene {
    let mut all: Vec<(&str, &str)> = vec![
        ("render.lightmap_resolution", "128"),
        ("render.distance_field_resolution", "64"),
    ];
    all.extend_from_slice(sets);
    Scene::load_with_overrides(path, &all).unwrap_or_else(|e| panic!("{e}"))
}

fn render(s: &Scene, w: u32, h: u32) -> RenderOutput {
    let st = RenderSettings {
        width: Some(w),
        height: Some(h),
        ..RenderSettings::default()
    };
    render_with(s, &st, assets()).unwrap_or_else(|e| panic!("{e}"))
}

fn shipped() -> Vec<PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(root().join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

/// The primary cloudbow of a curve v(θ) sampled over `pts` (θ in degrees,
/// ascending, from the ring's outer side at 130° to 160°): the angle of its
/// maximum, and the angle of its outer half-maximum edge, where v first
/// reaches halfway from v(130°) to the maximum (linearly interpolated). The
/// edge is the ring's outer radius: for these small droplets the three
/// wavelengths peak within a fraction of a degree of each other (about
/// 142.5°), and red is outside blue through its broader outer flank.
fn cloudbow(pts: &[(f32, f32)]) -> (f32, f32) {
    let pts: Vec<(f32, f32)> = pts
        .iter()
        .copied()
        .filter(|p| (130.0..=160.0).contains(&p.0))
        .collect();
    let (mut peak, mut vmax) = (0.0f32, f32::NEG_INFINITY);
    for &(t, v) in &pts {
        if v > vmax {
            (peak, vmax) = (t, v);
        }
    }
    let half = 0.5 * (pts[0].1 + vmax);
    let mut edge = pts[0].0;
    for w in pts.windows(2) {
        let ((t0, v0), (t1, v1)) = (w[0], w[1]);
        if v0 < half && v1 >= half {
            edge = t0 + (t1 - t0) * (half - v0) / (v1 - v0);
            break;
        }
    }
    (peak, edge)
}

/// [`cloudbow`] of channel `c` of the renderer's phase texture.
fn phase_cloudbow(c: usize) -> (f32, f32) {
    let pts: Vec<(f32, f32)> = (0..=3000)
        .map(|k| {
            let deg = 130.0 + 30.0 * k as f32 / 3000.0;
            (deg, assets().phase.eval_theta(deg.to_radians())[c])
        })
        .collect();
    cloudbow(&pts)
}

#[test]
fn glory_scene_shows_the_cloudbow_where_the_phase_function_puts_it_red_outside_blue() {
    // One column through the antisolar point (the image centre), finely
    // sampled in angle: 100° over 400 rows, 0.25° a row.
    let path = root().join("scenes/glory.toml");
    let s = load(&path, &[("render.groups", "false")]);
    let (w, h) = (3u32, 400u32);
    let out = render(&s, w, h);
    let single = out.film.layer_by_name("single").unwrap();
    let cam = &s.camera;
    let rig = CameraRig::new(cam.position, cam.look_at, cam.up, cam.fov_deg, w, h).unwrap();
    let to_sun = s.sun.to_sun();
    let theta: Vec<f32> = (0..h)
        .map(|y| {
            let d = camera_ray(&rig, 1, y);
            d.dot(to_sun).clamp(-1.0, 1.0).acos().to_degrees()
        })
        .collect();
    // The centre row looks at the antisolar point, the glory (θ ≈ 180°).
    let mid = h as usize / 2;
    assert!(theta[mid] > 179.0, "centre row θ = {}", theta[mid]);
    let want: Vec<(f32, f32)> = (0..3).map(phase_cloudbow).collect();
    println!("phase cloudbow (peak, outer edge) R, G, B: {want:?}");
    assert!(
        want[0].1 < want[2].1 - 0.5,
        "phase: red outside blue {want:?}"
    );
    // Above and below the antisolar point, each channel's ring.
    for (side, rows) in [
        ("above", (0..mid).collect::<Vec<_>>()),
        ("below", (mid..h as usize).rev().collect()),
    ] {
        // Ascending θ: from the image edge toward the antisolar point.
        let got: Vec<(f32, f32)> = (0..3)
            .map(|c| {
                let pts: Vec<(f32, f32)> = rows
                    .iter()
                    .map(|&y| (theta[y], single.get(1, y, c)))
                    .collect();
                assert!(pts.windows(2).all(|p| p[1].0 > p[0].0), "{side}: θ ascends");
                cloudbow(&pts)
            })
            .collect();
        println!("{side}: ring (peak, outer edge) R, G, B: {got:?}");
        for c in 0..3 {
            assert!(
                (got[c].0 - want[c].0).abs() <= 2.0,
                "{side}, channel {c}: ring maximum at {}°, phase peak at {}°",
                got[c].0,
                want[c].0
            );
        }
        // Red outside blue: its outer edge farther from the antisolar point.
        assert!(
            got[0].1 < got[2].1,
            "{side}: red {:?} vs blue {:?}",
            got[0],
            got[2]
        );
    }
}

/// Mean Rec. 709 luminance of the main layer over `pixels`.
fn mean_luminance(out: &RenderOutput, pixels: &[(usize, usize)]) -> f32 {
    let l = out.film.layer_by_name("").unwrap();
    let sum: f32 = pixels
        .iter()
        .map(|&(x, y)| 0.2126 * l.get(x, y, 0) + 0.7152 * l.get(x, y, 1) + 0.0722 * l.get(x, y, 2))
        .sum();
    sum / pixels.len() as f32
}

#[test]
fn backlit_cumulus_has_a_silver_lining() {
    let s = load(&root().join("scenes/cumulus-backlit.toml"), &[]);
    let (w, h) = (80usize, 60usize);
    let out = render(&s, w as u32, h as u32);
    let a = out.film.layer_by_name("").unwrap();
    let alpha = |x: usize, y: usize| a.get(x, y, 3);
    // The rim: opaque pixels within 2 pixels of the sky; the body: opaque
    // pixels 8 or more pixels away from it.
    let mut rim = Vec::new();
    let mut body = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if alpha(x, y) < 0.9 {
                continue;
            }
            let near = |r: usize| {
                (y.saturating_sub(r)..(y + r + 1).min(h)).any(|yy| {
                    (x.saturating_sub(r)..(x + r + 1).min(w)).any(|xx| alpha(xx, yy) < 0.5)
                })
            };
            if near(2) {
                rim.push((x, y));
            } else if !near(8) {
                body.push((x, y));
            }
        }
    }
    assert!(
        rim.len() > 50 && body.len() > 50,
        "rim {} body {}",
        rim.len(),
        body.len()
    );
    let (lr, lb) = (mean_luminance(&out, &rim), mean_luminance(&out, &body));
    println!(
        "backlit: rim {lr:.4} over {} px, body {lb:.4} over {} px",
        rim.len(),
        body.len()
    );
    assert!(lr > 1.2 * lb, "rim {lr} not brighter than body {lb}");
    // The same cloud lit from the camera's side has no such rim: the
    // brightening is the forward scattering toward a sun behind the cloud.
    let f = load(&root().join("scenes/cumulus-frontlit.toml"), &[]);
    let fo = render(&f, w as u32, h as u32);
    let (fr, fb) = (mean_luminance(&fo, &rim), mean_luminance(&fo, &body));
    println!("front-lit: rim {fr:.4}, body {fb:.4}");
    assert!(fr < fb, "front-lit rim {fr} vs body {fb}");
}

#[test]
fn every_shipped_scene_renders_finite_non_negative_and_not_black() {
    let files = shipped();
    for want in [
        "cumulus-backlit.toml",
        "cumulus-frontlit.toml",
        "cumulus-inside.toml",
        "cumulus-sidelit.toml",
        "glory.toml",
        "stratocumulus-below.toml",
    ] {
        assert!(
            files.iter().any(|p| p.ends_with(want)),
            "{want} missing from scenes/"
        );
    }
    for f in &files {
        let s = load(f, &[]);
        let out = render(&s, 16, 12);
        let name = f.file_name().unwrap().to_string_lossy();
        let mut lit = 0usize;
        for layer in out.film.layers() {
            // The collector layer holds world positions (signed).
            let signed = layer.name() == "collector";
            for (i, v) in layer.data().iter().enumerate() {
                assert!(
                    v.is_finite() && (signed || *v >= 0.0),
                    "{name}: layer {:?} sample {i} = {v}",
                    layer.name()
                );
            }
        }
        let main = out.film.layer_by_name("").unwrap();
        for y in 0..12 {
            for x in 0..16 {
                if main.get(x, y, 0) + main.get(x, y, 1) + main.get(x, y, 2) > 1e-3 {
                    lit += 1;
                }
            }
        }
        // At least a tenth of the view is lit (the sphere, on black, fills a
        // quarter of it; sky scenes all of it).
        assert!(lit >= 192 / 10, "{name}: only {lit} of 192 pixels lit");
        let png = cloudref::render::tonemapped(&s, &out.film).unwrap();
        let codes_max = png.data().iter().cloned().fold(0.0f32, f32::max);
        assert!(codes_max > 0.1, "{name}: tone-mapped image is black");
    }
}

#[test]
fn a_cumulus_scene_without_the_turrets_key_keeps_its_mesh() {
    // The default cumulus scene before turrets existed (its camera and sun,
    // 18 cells, no `turrets` key): the same bytes as the generator's
    // defaults, 4 824 triangles; the shipped default has turrets.
    let old = Scene::load(root().join("tests/data/cumulus-smooth.toml")).unwrap();
    assert_eq!(old.cloud.cumulus.as_ref().unwrap().turrets, 0);
    let (mesh, _) = cloudref::scene::scene_mesh(&old, 0.0).unwrap();
    let want = cloudref::geometry::generate::cumulus(
        &cloudref::geometry::generate::CumulusParams::default(),
    );
    assert_eq!(mesh.triangle_count(), 4_824);
    assert_eq!(mesh.to_bytes(), want.to_bytes());
    let new = Scene::load(root().join("scenes/cumulus.toml")).unwrap();
    assert_eq!(new.cloud.cumulus.as_ref().unwrap().turrets, 2);
    let (turreted, _) = cloudref::scene::scene_mesh(&new, 0.0).unwrap();
    assert_ne!(turreted.to_bytes(), want.to_bytes());
    // A bad value names the key and the range.
    let e = Scene::load_with_overrides(
        root().join("scenes/cumulus.toml"),
        &[("cloud.cumulus.turrets", "4")],
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("cloud.cumulus.turrets") && e.contains("0..=3"),
        "{e}"
    );
}
