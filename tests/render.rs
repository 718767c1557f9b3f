//! Renderer tests: the slab reproduces the canonical function,
//! single scattering matches the closed form, symmetric scenes give symmetric
//! images, outputs are finite and non-negative over every shipped scene and
//! extreme cameras/suns, the collector search converges on the slab, and
//! 1 vs 2 threads give identical bits. Small images (≤ 64×48) keep the whole
//! file within a few tens of seconds on 2 cores.

use std::path::Path;
use std::sync::OnceLock;

use cloudref::film::Film;
use cloudref::render::kernel::{camera_ray, collector_world, slab_frame, view_angles, CameraRig};
use cloudref::render::{render_with, Assets, RenderOutput, RenderSettings};
use cloudref::scene::Scene;
use cloudref::transport::Group;
use glam::Vec3;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The Mie RGB texture takes seconds: computed once for the whole file.
fn assets() -> &'static Assets {
    static A: OnceLock<Assets> = OnceLock::new();
    A.get_or_init(|| {
        let s = Scene::load(root().join("scenes/slab.toml")).unwrap();
        Assets::prepare(&s, Some(&root().join("data/transport.ctt"))).unwrap()
    })
}

fn scene(name: &str, sets: &[(&str, &str)]) -> Scene {
    let mut all: Vec<(&str, &str)> = vec![
        ("render.lightmap_resolution", "128"),
        ("render.distance_field_resolution", "48"),
    ];
    all.extend_from_slice(sets);
    Scene::load_with_overrides(root().join("scenes").join(name), &all).unwrap()
}

fn render(s: &Scene, w: u32, h: u32) -> RenderOutput {
    let st = RenderSettings {
        width: Some(w),
        height: Some(h),
        ..RenderSettings::default()
    };
    render_with(s, &st, assets()).unwrap()
}

/// The cloud and the prepared frame (light maps, uniforms) of `s` at
/// `w`×`h`, as the render builds them.
fn frame_of(
    s: &Scene,
    w: u32,
    h: u32,
) -> (cloudref::geometry::CloudGeometry, cloudref::render::Frame) {
    let st = RenderSettings {
        width: Some(w),
        height: Some(h),
        ..RenderSettings::default()
    };
    let cloud = cloudref::geometry::CloudGeometry::build_at(s, s.time).unwrap();
    let frame = cloudref::render::Frame::prepare(s, &st, &cloud).unwrap();
    (cloud, frame)
}

fn get(f: &Film, layer: &str, ch: usize, x: usize, y: usize) -> f32 {
    f.layer_by_name(layer).unwrap().get(x, y, ch)
}

#[test]
fn slab_pixels_reproduce_the_canonical_function() {
    let s = scene("slab.toml", &[("render.single_scattering", "false")]);
    let (w, h) = (32u32, 24u32);
    let out = render(&s, w, h);
    let cam = &s.camera;
    let rig = CameraRig::new(cam.position, cam.look_at, cam.up, cam.fov_deg, w, h).unwrap();
    let to_sun = s.sun.to_sun();
    let kappa = s.cloud.droplets().extinction();
    let t_tau = 500.0 * kappa;
    let model = assets().model.as_ref();
    let mut checked = 0;
    for &(x, y) in &[(16u32, 12u32), (3, 3), (28, 20), (5, 18)] {
        let u = -camera_ray(&rig, x, y);
        // Independent frame: n = +y, z = the sun's horizontal azimuth, x = y × z.
        let z = Vec3::new(to_sun.x, 0.0, to_sun.z).normalize();
        let xa = Vec3::Y.cross(z);
        let mu_v = u.y;
        let psi_v = u.dot(xa).atan2(u.dot(z));
        // The renderer's d and t (from the light maps) must be the slab's:
        // p on the lit face (d ≈ 0, within the maps' depth precision) and t = 500 m.
        let (d, t) = (
            get(&out.film, "collector", 4, x as usize, y as usize),
            get(&out.film, "collector", 5, x as usize, y as usize),
        );
        println!("  d {d} t {t} (slab: d 0, t {t_tau})");
        assert!((0.0..0.05).contains(&d), "d = {d} optical depths");
        assert!((t - t_tau).abs() < 0.005 * t_tau, "t = {t} vs {t_tau}");
        let mut want = 0.0f32;
        for g in Group::multiples() {
            want += model.lookup(g, mu_v, psi_v, to_sun.y, d, t).t;
        }
        let got = get(&out.film, "", 1, x as usize, y as usize);
        let rel = (got - want).abs() / want;
        println!("pixel ({x},{y}) μ_V {mu_v:.3} ψ_V {psi_v:.3}: render {got:.5} lookup {want:.5} rel {rel:.2e}");
        assert!(want > 0.01, "the slab reflects: {want}");
        assert!(rel < 2e-3, "pixel ({x},{y}): {got} vs {want}");
        checked += 1;
    }
    assert_eq!(checked, 4);
    // Per-group convergence on the slab: the fixed point is reached at once.
    for (g, share) in out.stats.converged_share.iter().enumerate() {
        assert!(*share >= 0.95, "group {g}: only {share} converged");
    }
    assert!(out.stats.ms_pixels as u32 == w * h);
}

#[test]
fn slab_single_scattering_matches_the_closed_form() {
    // `render.order1 = "paper"`: eq. 1, the physical medium (a = 1 below);
    // the default "truncated": the exponent scaled by a = 1 − f per channel
    // (this view lies outside the 5° forward cone).
    for (order1, truncated) in [("\"paper\"", false), ("\"truncated\"", true)] {
        slab_single_scattering_case(order1, truncated);
    }
}

fn slab_single_scattering_case(order1: &str, truncated: bool) {
    let s = scene(
        "slab.toml",
        &[
            ("render.groups", "false"),
            ("render.march_steps", "64"),
            ("render.order1", order1),
        ],
    );
    let (w, h) = (16u32, 12u32);
    let out = render(&s, w, h);
    let split = cloudref::render::kernel::Order1Split::for_phase(&assets().phase);
    let cam = &s.camera;
    let rig = CameraRig::new(cam.position, cam.look_at, cam.up, cam.fov_deg, w, h).unwrap();
    let to_sun = s.sun.to_sun();
    let kappa = s.cloud.droplets().extinction();
    let (x, y) = (8u32, 6u32);
    let dir = camera_ray(&rig, x, y);
    let mu_v = -dir.y;
    let mu_l = to_sun.y;
    // T1 = p(θ) (1 − e^{−s τ(1 + μ_V/μ_L)/μ_V}) / (s (1 + μ_V/μ_L)), cos θ =
    // dir · to_sun, s the exponent's scale.
    let a = 1.0 + mu_v / mu_l;
    let tau_v = 500.0 * kappa / mu_v;
    assert!(
        dir.dot(to_sun) < split.cos_cone,
        "the view is in the forward cone"
    );
    let p = assets().phase.eval_cos(dir.dot(to_sun));
    for (c, pc) in p.iter().enumerate() {
        let sc = if truncated { split.scale[c] } else { 1.0 };
        let want = pc * (1.0 - (-sc * tau_v * a).exp()) / (sc * a);
        let got = get(&out.film, "single", c, x as usize, y as usize);
        println!("order1 {order1}, channel {c}: single {got:.6} closed form {want:.6}");
        assert!((got - want).abs() < 0.03 * want, "{got} vs {want}");
    }
}

/// A 20 m slab seen from 500 m below, single scattering only, the sun 60°
/// high in the camera's y–z plane (to_sun = (0, sin 60°, cos 60°)).
const THIN_SLAB_FROM_BELOW: [(&str, &str); 5] = [
    ("cloud.box.max", "[50000.0, 1020.0, 50000.0]"),
    ("render.groups", "false"),
    ("sun.elevation_deg", "60.0"),
    ("sun.azimuth_deg", "90.0"),
    ("camera.position", "[0.0, 500.0, 0.0]"),
];

#[test]
fn forward_scattering_is_toward_the_sun() {
    // A thin slab seen from below: looking into the sun (cos θ = 1, the Mie
    // forward peak) is far brighter in single scattering than looking away.
    let mut base = THIN_SLAB_FROM_BELOW.to_vec();
    base.push(("camera.fov_deg", "10.0"));
    let mut toward = base.clone();
    // Look along the sun (to_sun = (0, sin 60°, cos 60°)).
    toward.push(("camera.look_at", "[0.0, 1366.0, 500.0]"));
    let mut away = base;
    away.push(("camera.look_at", "[0.0, 1366.0, -500.0]"));
    let a = render(&scene("slab.toml", &toward), 8, 6);
    let b = render(&scene("slab.toml", &away), 8, 6);
    let fa = get(&a.film, "single", 1, 4, 3);
    let fb = get(&b.film, "single", 1, 4, 3);
    println!("toward the sun {fa}, away {fb}");
    assert!(fa > 20.0 * fb && fb > 0.0, "{fa} vs {fb}");
}

#[test]
fn truncated_order_one_keeps_the_forward_peak_and_is_continuous_at_the_cone() {
    // Looking up into the sun through the slab: along the image row through
    // the sun the truncated order 1 (p_cone·S_a + (p − p_cone)·S inside the
    // 5° cone, p·S_a outside) falls monotonically away from the sun with no
    // step at the cone's edge, stays above eq. 1 (S_a > S: less
    // attenuation) and, at the sun, keeps eq. 1's forward peak (the excess
    // p_cone (S_a − S) is small against p S there).
    let mut base = THIN_SLAB_FROM_BELOW.to_vec();
    base.extend([
        ("camera.look_at", "[0.0, 1366.0, 500.0]"),
        ("camera.fov_deg", "16.0"),
    ]);
    let (w, h) = (64u32, 48u32);
    let mut paper = base.clone();
    paper.push(("render.order1", "\"paper\""));
    let st = scene("slab.toml", &base);
    let t = render(&st, w, h);
    let p = render(&scene("slab.toml", &paper), w, h);
    let rig = CameraRig::new(
        st.camera.position,
        st.camera.look_at,
        st.camera.up,
        st.camera.fov_deg,
        w,
        h,
    )
    .unwrap();
    let split = cloudref::render::kernel::Order1Split::for_phase(&assets().phase);
    let to_sun = st.sun.to_sun();
    let y = (h / 2) as usize;
    let x0 = (w / 2) as usize;
    let (mut inside, mut outside) = (0, 0);
    let mut prev: Option<(f32, f32)> = None;
    let mut steps = Vec::new();
    for x in x0..w as usize {
        let cos = camera_ray(&rig, x as u32, y as u32).dot(to_sun);
        let (a, b) = (
            get(&t.film, "single", 1, x, y),
            get(&p.film, "single", 1, x, y),
        );
        assert!(a > b && b > 0.0, "pixel {x}: truncated {a} vs eq. 1 {b}");
        if cos > split.cos_cone {
            inside += 1;
        } else {
            outside += 1;
        }
        if let Some((pa, pcos)) = prev {
            assert!(
                a < pa,
                "pixel {x}: {a} after {pa} (cos θ {cos} after {pcos})"
            );
            steps.push((
                (pa / a).ln(),
                pcos > split.cos_cone && cos <= split.cos_cone,
            ));
        }
        prev = Some((a, cos));
    }
    assert!(
        inside >= 3 && outside >= 3,
        "{inside} inside, {outside} outside the cone"
    );
    // the step across the edge is like its neighbours' (no jump)
    let i = steps.iter().position(|s| s.1).unwrap();
    let near = steps[i - 2..=i + 2]
        .iter()
        .filter(|s| !s.1)
        .map(|s| s.0)
        .fold(0.0f32, f32::max);
    println!("log steps around the cone edge {:?}", &steps[i - 2..=i + 2]);
    assert!(
        steps[i].0 < 1.5 * near,
        "step {} at the edge, neighbours ≤ {near}",
        steps[i].0
    );
    // the forward peak: at the sun the two agree within the excess
    let (a, b) = (
        get(&t.film, "single", 1, x0, y),
        get(&p.film, "single", 1, x0, y),
    );
    println!("at the sun: truncated {a}, eq. 1 {b}");
    assert!(a < 1.2 * b, "at the sun: truncated {a} vs eq. 1 {b}");
}

#[test]
fn slab_frame_round_trips_and_matches_transport_conventions() {
    for &(n, s) in &[
        (Vec3::Y, Vec3::new(0.3, 0.8, 0.5)),
        (Vec3::new(0.2, 0.9, -0.3), Vec3::new(-0.5, 0.6, 0.2)),
        (Vec3::Y, Vec3::Y),
    ] {
        let n = n.normalize();
        let s = s.normalize();
        let f = slab_frame(n, s);
        let (x, y, z) = f;
        // Right-handed orthonormal: x = y × z, y = the lit face's normal.
        assert!((x - y.cross(z)).length() < 1e-5 && (x.length() - 1.0).abs() < 1e-5);
        assert!(x.dot(z).abs() < 1e-5 && y.dot(z).abs() < 1e-5 && y == n);
        // The sun lies in the y–z plane on the +z side: s = (0, μ_L, sin φ_L).
        assert!(s.dot(x).abs() < 1e-5 && s.dot(z) >= -1e-6);
        // u = (sin φ sin ψ, cos φ, sin φ cos ψ) round-trips through view_angles.
        for &(phi, psi) in &[(0.3f32, 0.4f32), (2.0, -2.5), (1.2, 3.0)] {
            let u = x * (phi.sin() * psi.sin()) + y * phi.cos() + z * (phi.sin() * psi.cos());
            let (mu, ps) = view_angles(u, f);
            assert!(
                (mu - phi.cos()).abs() < 1e-5 && (ps - psi).abs() < 1e-4,
                "{mu} {ps}"
            );
        }
        // c_z > 0 is toward the sun's side, c_x along x.
        let foot = Vec3::new(1.0, 2.0, 3.0);
        let c = collector_world(foot, 2.0, 3.0, f, 0.5);
        assert!(((c - foot).dot(z) - 6.0).abs() < 1e-4 && ((c - foot).dot(x) - 4.0).abs() < 1e-4);
    }
}

#[test]
fn symmetric_scene_gives_a_symmetric_image() {
    // Sphere on the axis, sun in the camera's x = 0 plane: mirror in x.
    let s = scene("sphere.toml", &[("sun.direction", "[0.0, -0.5, 0.8]")]);
    let (w, h) = (24u32, 18u32);
    let out = render(&s, w, h);
    let l = out.film.layer_by_name("").unwrap();
    let mut worst = 0.0f32;
    let mut lit = 0;
    for y in 0..h as usize {
        for x in 0..w as usize / 2 {
            let a = l.get(x, y, 1);
            let b = l.get(w as usize - 1 - x, y, 1);
            if a.max(b) > 1e-3 {
                lit += 1;
                worst = worst.max((a - b).abs() / a.max(b));
            }
        }
    }
    println!("mirror asymmetry {worst:.2e} over {lit} pixel pairs");
    assert!(lit > 20, "the sphere is visible");
    assert!(worst < 0.03, "asymmetry {worst}");
}

fn assert_clean(name: &str, out: &RenderOutput) {
    for layer in out.film.layers() {
        let signed = layer.name() == "collector";
        for (i, v) in layer.data().iter().enumerate() {
            assert!(
                v.is_finite(),
                "{name}: layer {:?} sample {i} = {v}",
                layer.name()
            );
            if !signed {
                assert!(
                    *v >= 0.0,
                    "{name}: layer {:?} sample {i} = {v}",
                    layer.name()
                );
            }
        }
    }
}

#[test]
fn no_nan_inf_or_negative_over_shipped_scenes_and_extreme_cases() {
    for name in [
        "cumulus.toml",
        "stratocumulus.toml",
        "sphere.toml",
        "slab.toml",
    ] {
        let s = scene(name, &[]);
        assert_clean(name, &render(&s, 16, 12));
    }
    let cases: &[(&str, &[(&str, &str)])] = &[
        ("grazing sun", &[("sun.elevation_deg", "0.5")]),
        (
            "sun behind the cloud",
            &[("sun.elevation_deg", "10.0"), ("sun.azimuth_deg", "90.0")],
        ),
        ("sun straight down", &[("sun.elevation_deg", "90.0")]),
        (
            "camera inside",
            &[
                ("camera.position", "[0.0, 1600.0, 0.0]"),
                ("camera.look_at", "[0.0, 1600.0, 1000.0]"),
            ],
        ),
        ("ground on", &[("ground.enabled", "true")]),
        ("shading depth 1e-6", &[("render.shading_depth", "1e-6")]),
        ("shading depth 1e30", &[("render.shading_depth", "1e30")]),
    ];
    for (what, sets) in cases {
        let s = scene("cumulus.toml", sets);
        let out = render(&s, 16, 12);
        assert_clean(what, &out);
        if *what == "camera inside" {
            // Every pixel sees cloud from inside.
            let a = out.film.layer_by_name("").unwrap();
            assert!((0..16).all(|x| a.get(x, 6, 3) > 0.5), "inside: opaque");
        }
    }
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    let s = scene("sphere.toml", &[]);
    let run = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(|| render(&s, 20, 14))
    };
    let a = run(1);
    let b = run(2);
    for (la, lb) in a.film.layers().iter().zip(b.film.layers()) {
        let ba: Vec<u32> = la.data().iter().map(|v| v.to_bits()).collect();
        let bb: Vec<u32> = lb.data().iter().map(|v| v.to_bits()).collect();
        assert_eq!(ba, bb, "layer {:?}", la.name());
    }
}

fn fit_and_table_renders() -> (RenderOutput, RenderOutput) {
    let s = scene(
        "slab.toml",
        &[
            ("render.transport", "\"fit\""),
            ("render.single_scattering", "false"),
        ],
    );
    let fit = Assets::prepare(&s, None).unwrap();
    assert!(fit.model.name().starts_with("fit:"), "{}", fit.model.name());
    let assets = Assets {
        model: fit.model.clone(),
        phase: assets().phase.clone(),
    };
    let st = RenderSettings {
        width: Some(16),
        height: Some(12),
        ..RenderSettings::default()
    };
    let out_fit = render_with(&s, &st, &assets).unwrap();
    (out_fit, render(&s, 16, 12))
}

fn green_sum(o: &RenderOutput, layer: &str) -> f64 {
    let l = o.film.layer_by_name(layer).unwrap();
    (0..12)
        .flat_map(|y| (0..16).map(move |x| (x, y)))
        .map(|(x, y)| l.get(x, y, 1) as f64)
        .sum()
}

/// `render.transport = "fit"` loads the shipped compact fit (not the table)
/// and goes through the same kernel; every output stays finite and
/// non-negative (the fit's guards hold inside the renderer too).
#[test]
fn fit_model_renders_through_the_same_kernel() {
    let (out_fit, out_table) = fit_and_table_renders();
    assert_clean("slab (fit)", &out_fit);
    assert!(green_sum(&out_fit, "") > 0.0 && green_sum(&out_table, "") > 0.0);
}

/// Acceptance test for the compact fit: on the slab, every group's
/// multiple scattering (summed green channel) from the shipped fit is within
/// a factor FIT_FACTOR of the table's. Measured with data/transport-fit.ctf
/// (docs/fit.md, the tapered form on groups 9-12 … 31+, read with the
/// "nodes" rule): ratios 1.027 (group 2), 0.989, 0.987, 0.998, 1.000, 0.996,
/// 0.998, 0.992 (31+), image 0.995 (the paper form alone: 0.874 and 0.864
/// for 19-30 and 31+, image 0.930). A fit
/// whose parameters are interpolated between nodes gives 1.69 … 0.82 and
/// fails this bound; the fit's T-weighted error is 14–41 % per group between
/// the nodes, so 1.25 is the honest bound for a refit, not a noise margin.
const FIT_FACTOR: f64 = 1.25;

#[test]
fn fit_agrees_with_the_table_per_group_on_the_slab() {
    let (out_fit, out_table) = fit_and_table_renders();
    let mut bad = Vec::new();
    for g in ["2", "3-4", "5-6", "7-8", "9-12", "13-18", "19-30", "31+"] {
        let name = format!("group.{g}");
        let (f, t) = (green_sum(&out_fit, &name), green_sum(&out_table, &name));
        println!("{name}: fit {f:.4e}, table {t:.4e}, ratio {:.3}", f / t);
        if !(f / t > 1.0 / FIT_FACTOR && f / t < FIT_FACTOR) {
            bad.push(name);
        }
    }
    let (f, t) = (green_sum(&out_fit, ""), green_sum(&out_table, ""));
    println!("image: fit {f:.4e}, table {t:.4e}, ratio {:.3}", f / t);
    assert!(bad.is_empty(), "outside a factor {FIT_FACTOR}: {bad:?}");
}

/// A render that keeps only the main layer (what a PNG needs: 4 of the
/// film's 61 channels) has the full render's main layer and statistics bit
/// for bit, and no other layer.
#[test]
fn main_layer_only_gives_the_same_image_and_statistics() {
    // the shipped file strides its searches (an `interpolated` layer more);
    // searching every pixel too
    for (stride, layers) in [("2", 15), ("1", 14)] {
        let s = scene("cumulus.toml", &[("render.ms_stride", stride)]);
        let (w, h) = (40u32, 30u32);
        let full = render(&s, w, h);
        let st = RenderSettings {
            width: Some(w),
            height: Some(h),
            main_layer_only: true,
            ..RenderSettings::default()
        };
        let lean = render_with(&s, &st, assets()).unwrap();
        assert_eq!(full.film.layers().len(), layers, "stride {stride}");
        assert_eq!(lean.film.layers().len(), 1);
        let (a, b) = (
            full.film.layer_by_name("").unwrap().data(),
            lean.film.layer_by_name("").unwrap().data(),
        );
        assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
        // the statistics are those of the full film's AOVs: a pixel counts
        // where one of its groups' sun searches ran, a group where its own
        // did (with the stride, an interpolated group did not)
        let it = full.film.layer_by_name("iters").unwrap();
        let cv = full.film.layer_by_name("converged").unwrap();
        let n = (w * h) as usize;
        let any = (0..n).filter(|&i| (0..8).any(|g| it.plane(g)[i] > 0.0));
        assert_eq!(full.stats.ms_pixels, any.count() as u64);
        for g in 0..8 {
            let ms: Vec<usize> = (0..n).filter(|&i| it.plane(g)[i] > 0.0).collect();
            assert!(!ms.is_empty());
            let conv = ms.iter().filter(|&&i| cv.plane(g)[i] > 0.5).count() as f64;
            let iters: f64 = ms.iter().map(|&i| it.plane(g)[i] as f64).sum();
            assert_eq!(full.stats.converged_share[g], conv / ms.len() as f64);
            assert_eq!(full.stats.mean_iterations[g], iters / ms.len() as f64);
        }
        assert_eq!(full.stats.ms_pixels, lean.stats.ms_pixels);
        assert_eq!(full.stats.converged_share, lean.stats.converged_share);
        assert_eq!(full.stats.mean_iterations, lean.stats.mean_iterations);
        assert_eq!(
            full.stats.ms_interpolated_transports,
            lean.stats.ms_interpolated_transports
        );
        assert_eq!(stride == "2", full.stats.ms_interpolated_transports > 0);
    }
}

fn same_bits(a: &Film, b: &Film, layer: &str) -> bool {
    let (a, b) = (
        a.layer_by_name(layer).unwrap().data(),
        b.layer_by_name(layer).unwrap().data(),
    );
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The shipped scene `file` at 40×30 with `render.diffuse_iterations` set
/// to each cap (`None`: the file's own setting).
fn at_diffuse_caps<const N: usize>(file: &str, caps: [Option<&str>; N]) -> [RenderOutput; N] {
    caps.map(|c| {
        let sets: Vec<(&str, &str)> = c
            .map(|v| ("render.diffuse_iterations", v))
            .into_iter()
            .collect();
        render(&scene(file, &sets), 40, 30)
    })
}

/// `render.diffuse_iterations` caps the sky and ground lights' searches and
/// nothing else: with the sun dark the image is that of `render.iterations`
/// at the same cap; with the sun lit, the sun's search (its AOVs) and single
/// scattering keep their bits while the groups change, and the cap at
/// `render.iterations` is the scene as it was (`cumulus-paper.toml`: no
/// cap in the file; the default cumulus ships with one, next test).
#[test]
fn diffuse_iterations_caps_only_the_sky_and_ground_searches() {
    let (w, h) = (40u32, 30u32);
    let dark = [("sun.irradiance", "[0.0, 0.0, 0.0]")];
    let with = |sets: &[(&str, &str)]| {
        let mut all = dark.to_vec();
        all.extend_from_slice(sets);
        render(&scene("cumulus-paper.toml", &all), w, h)
    };
    let capped = with(&[("render.diffuse_iterations", "2")]);
    let two = with(&[("render.iterations", "2")]);
    let ten = with(&[]);
    for layer in ["", "group.2", "group.31+"] {
        assert!(same_bits(&capped.film, &two.film, layer), "{layer}");
    }
    // the cap changes the diffuse lights' light: a cap of 2 is not 10
    assert!(!same_bits(&capped.film, &ten.film, "group.31+"));

    let [base, same, one] = at_diffuse_caps("cumulus-paper.toml", [None, Some("10"), Some("1")]);
    for l in base.film.layers() {
        assert!(same_bits(&base.film, &same.film, l.name()), "{}", l.name());
    }
    for layer in ["single", "iters", "step", "converged", "collector"] {
        assert!(same_bits(&base.film, &one.film, layer), "{layer}");
    }
    assert!(!same_bits(&base.film, &one.film, "group.2"));
    assert_eq!(base.stats.mean_iterations, one.stats.mean_iterations);
}

/// The default cumulus's file caps the sky and ground lights at 2 lookups
/// and nothing else: its render is the uncapped file's with
/// `render.diffuse_iterations = 2`, bit for bit on every layer, and the
/// sun's searches and single scattering are those of the uncapped render.
#[test]
fn the_default_cumulus_caps_only_its_diffuse_lights_at_two() {
    let [shipped, capped, uncapped] =
        at_diffuse_caps("cumulus.toml", [None, Some("2"), Some("10")]);
    for l in shipped.film.layers() {
        assert!(
            same_bits(&shipped.film, &capped.film, l.name()),
            "{}",
            l.name()
        );
    }
    for layer in ["single", "iters", "step", "converged", "collector"] {
        assert!(same_bits(&shipped.film, &uncapped.film, layer), "{layer}");
    }
    assert!(!same_bits(&shipped.film, &uncapped.film, "group.2"));
}

/// `render.diffuse_lightmap_resolution` sizes the sky and ground lights'
/// maps and nothing else: the sun's maps keep the scene's resolution; with
/// the sky and ground lights off the image keeps every bit; with them on the
/// sun's single scattering and searches keep theirs, and each group's light
/// moves by little (the diffuse lights read their maps at their
/// collectors' scales σ, well above either texel); set to
/// `render.lightmap_resolution` it is the scene as it was.
#[test]
fn diffuse_lightmap_resolution_sizes_only_the_sky_and_ground_maps() {
    let (w, h) = (40u32, 30u32);
    let coarse_set = [("render.diffuse_lightmap_resolution", "64")];
    let s = scene("cumulus-paper.toml", &coarse_set);
    let (_, frame) = frame_of(&s, w, h);
    let size = |m: &cloudref::lightmaps::LightMaps| (m.frame().width, m.frame().height);
    assert_eq!(size(&frame.sun.0), (128, 128));
    assert_eq!(size(&frame.sky.as_ref().unwrap().0), (64, 64));
    assert_eq!(size(&frame.ground.as_ref().unwrap().0), (64, 64));

    let base = render(&scene("cumulus-paper.toml", &[]), w, h);
    let same = render(
        &scene(
            "cumulus-paper.toml",
            &[("render.diffuse_lightmap_resolution", "128")],
        ),
        w,
        h,
    );
    for l in base.film.layers() {
        assert!(same_bits(&base.film, &same.film, l.name()), "{}", l.name());
    }
    let coarse = render(&s, w, h);
    for layer in ["single", "iters", "step", "converged", "collector"] {
        assert!(same_bits(&base.film, &coarse.film, layer), "{layer}");
    }
    assert!(!same_bits(&base.film, &coarse.film, "group.2"));
    let sum = |f: &Film, layer: &str| -> f64 {
        let l = f.layer_by_name(layer).unwrap();
        (0..h as usize)
            .flat_map(|y| (0..w as usize).map(move |x| (x, y)))
            .map(|(x, y)| (0..3).map(|c| l.get(x, y, c) as f64).sum::<f64>())
            .sum()
    };
    for g in cloudref::render::ms_group_names() {
        let layer = format!("group.{g}");
        let (a, b) = (sum(&base.film, &layer), sum(&coarse.film, &layer));
        assert!(a > 0.0 && (b / a - 1.0).abs() < 0.02, "{layer}: {b} / {a}");
    }

    let dark = [("sky.enabled", "false"), ("ground_light.enabled", "false")];
    let sun_only = render(&scene("cumulus-paper.toml", &dark), w, h);
    let mut dark_coarse = dark.to_vec();
    dark_coarse.extend_from_slice(&coarse_set);
    let sun_only_coarse = render(&scene("cumulus-paper.toml", &dark_coarse), w, h);
    for l in sun_only.film.layers() {
        assert!(
            same_bits(&sun_only.film, &sun_only_coarse.film, l.name()),
            "{}",
            l.name()
        );
    }
}

/// `render.ms_stride = 2`: the lattice pixels (even x and y) keep every
/// layer's bits, and so does a pixel that interpolated nothing (its
/// `interpolated` layer all 0); a pixel that interpolated keeps its opacity
/// and single scattering, and where a group's three lights were all
/// interpolated its radiance per unit weight lies between its corners'.
/// The counts add up, a tiny tolerance interpolates less, and the result
/// does not depend on the tile size or the thread count.
#[test]
fn ms_stride_interpolates_only_where_the_lattice_agrees() {
    let (w, h) = (48u32, 36u32);
    let base = render(&scene("cumulus-paper.toml", &[]), w, h);
    let strided = |sets: &[(&str, &str)]| {
        let mut all = vec![("render.ms_stride", "2")];
        all.extend_from_slice(sets);
        render(&scene("cumulus-paper.toml", &all), w, h)
    };
    let s2 = strided(&[]);
    let (bf, sf) = (&base.film, &s2.film);
    assert!(bf.layer_by_name("interpolated").is_none());
    let layers: Vec<String> = bf.layers().iter().map(|l| l.name().to_string()).collect();
    let px_same = |x: usize, y: usize| {
        layers.iter().all(|l| {
            let (a, b) = (bf.layer_by_name(l).unwrap(), sf.layer_by_name(l).unwrap());
            (0..a.channels().len()).all(|c| a.get(x, y, c).to_bits() == b.get(x, y, c).to_bits())
        })
    };
    // Σ over the corners' lights of E·T per unit weight: every pixel used
    // here has one segment, whose weight is its opacity A (to rounding).
    let unit = |g: &str, x: usize, y: usize| {
        let a = get(sf, "", 3, x, y) as f64;
        (0..3).map(|c| get(sf, g, c, x, y) as f64).sum::<f64>() / a
    };
    let names = cloudref::render::ms_group_names();
    let (mut pixels, mut transports, mut checked) = (0u64, 0u64, 0u64);
    let (mut ms_base, mut ms_s2) = (0.0f64, 0.0f64);
    for y in 0..h as usize {
        for x in 0..w as usize {
            let n: Vec<f32> = (0..8).map(|g| get(sf, "interpolated", g, x, y)).collect();
            let lattice = x % 2 == 0 && y % 2 == 0;
            if lattice || n.iter().all(|&v| v == 0.0) {
                assert!(px_same(x, y), "({x}, {y}) changed");
                continue;
            }
            pixels += 1;
            transports += n.iter().map(|&v| v as u64).sum::<u64>();
            for c in 0..3 {
                let (a, b) = (get(bf, "single", c, x, y), get(sf, "single", c, x, y));
                assert_eq!(a.to_bits(), b.to_bits());
            }
            assert_eq!(
                get(bf, "", 3, x, y).to_bits(),
                get(sf, "", 3, x, y).to_bits()
            );
            let (x0, y0) = (x - x % 2, y - y % 2);
            let corners: Vec<(usize, usize)> =
                [(x0, y0), (x0 + 2, y0), (x0, y0 + 2), (x0 + 2, y0 + 2)]
                    .into_iter()
                    .filter(|&(cx, cy)| (cx == x0 || x % 2 == 1) && (cy == y0 || y % 2 == 1))
                    .collect();
            for (gi, name) in names.iter().enumerate() {
                let g = format!("group.{name}");
                let (a, b) = (get(bf, &g, 1, x, y), get(sf, &g, 1, x, y));
                assert!(b.is_finite() && b >= 0.0);
                ms_base += a as f64;
                ms_s2 += b as f64;
                if n[gi] < 3.0 || get(sf, "", 3, x, y) <= 1e-3 {
                    continue;
                }
                checked += 1;
                let u = unit(&g, x, y);
                let cs: Vec<f64> = corners.iter().map(|&(cx, cy)| unit(&g, cx, cy)).collect();
                let (lo, hi) = cs
                    .iter()
                    .fold((f64::MAX, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
                assert!(
                    u >= lo * (1.0 - 1e-3) && u <= hi * (1.0 + 1e-3),
                    "{g} ({x}, {y}): {u} outside [{lo}, {hi}]"
                );
            }
        }
    }
    assert_eq!(pixels, s2.stats.ms_interpolated_pixels);
    assert_eq!(transports, s2.stats.ms_interpolated_transports);
    assert!(
        pixels >= 30 && checked >= 100,
        "{pixels} pixels, {checked} groups"
    );
    assert_eq!(base.stats.ms_interpolated_pixels, 0);
    assert!((ms_s2 / ms_base - 1.0).abs() < 0.01, "{ms_s2} vs {ms_base}");

    let tight = strided(&[("render.ms_tolerance", "0.01")]);
    assert!(tight.stats.ms_interpolated_transports < transports / 2);

    let tiles = strided(&[("render.tile_size", "7")]);
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| strided(&[]));
    for l in sf.layers() {
        assert!(
            same_bits(sf, &tiles.film, l.name()),
            "{}: tile size",
            l.name()
        );
        assert!(
            same_bits(sf, &one_thread.film, l.name()),
            "{}: threads",
            l.name()
        );
    }
    // the GPU kernel runs the same lattice (its bits: tests/gpu.rs)
    let s = scene("cumulus.toml", &[("render.ms_stride", "2")]);
    assert!(cloudref::gpu::unsupported(&s, assets().model.as_ref()).is_none());
}

/// Every pixel's kernel output of `s` at `w`×`h` (the render's own kernel).
fn pixels(s: &Scene, w: u32, h: u32) -> Vec<cloudref::render::kernel::PixelOut> {
    let (cloud, frame) = frame_of(s, w, h);
    frame.with_kernel(&cloud, assets(), |k| {
        (0..w * h)
            .map(|i| cloudref::render::kernel::shade_pixel(k, i % w, i / w))
            .collect()
    })
}

/// The search for p, step by step on a ray along +x (abscissa = position),
/// steps of 1 m each adding dτ = 0.4: without a cap the ρ0 crossing, else
/// the densest sample; with a cap C the ρ0 crossing where its eye depth is
/// at most the target `C·m(τ_s/C)`, else the point at the target depth.
#[test]
fn shading_point_takes_the_rho0_crossing_or_the_target_depth_whichever_is_nearer() {
    use cloudref::render::kernel::shading_point::{shading_depth_target, ShadingPoint, StepDepth};
    let at = |x: f32| Vec3::new(x, 0.0, 0.0);
    let run = |rho: &[f32], cap: f32| {
        let mut sp = ShadingPoint::start(at(0.0), 0.0, 0.5, cap);
        let mut tau = 0.0f32;
        for (i, &r) in rho.iter().enumerate() {
            let depth = StepDepth { tau, dtau: 0.4 };
            if sp.searching(tau) {
                sp.step(r, at(i as f32 + 1.0), i as f32, 1.0, depth, at);
            }
            sp.record_depth(i as f32, 1.0, depth);
            tau += 0.4;
        }
        (sp.point(tau, rho.len() as f32, at).x, tau)
    };
    let inf = f32::INFINITY;
    // no cap: ρ0 = 0.5 crossed in the second step, at 1 + 0.25/0.5; else
    // the densest sample
    assert_eq!(run(&[0.25, 0.75, 1.0], inf).0, 1.5);
    assert_eq!(run(&[0.1, 0.3, 0.2], inf).0, 2.0);
    // cap 1 on a thick segment (τ_s = 8): the crossing at depth 0.6 is
    // nearer than the target m(8) = 0.99732
    let thick = |head: &[f32]| {
        let mut v = head.to_vec();
        v.resize(20, 0.1);
        v
    };
    assert_eq!(run(&thick(&[0.25, 0.75]), 1.0).0, 1.5);
    // ... no crossing: p at the target depth, 0.99732/0.4 m in
    let target = shading_depth_target(8.0, 1.0);
    assert!((target - (1.0 - 8.0 / (8f64.exp_m1()) as f32)).abs() < 1e-6);
    let (x, _) = run(&thick(&[]), 1.0);
    assert!((x - target / 0.4).abs() < 1e-5, "{x}");
    // ... a crossing deeper than the target (at 3.2 + 0.5): the target
    let mut late = thick(&[]);
    late[3] = 0.9;
    let (x, _) = run(&late, 1.0);
    assert!((x - target / 0.4).abs() < 1e-5, "{x}");
    // a huge cap: the target is half a thin segment's depth, so p is the
    // nearer of the crossing and the half-depth point
    // (τ_s = 2: the target is 1.0, 2.5 m in)
    let (x, _) = run(&[0.25, 0.75, 1.0, 1.0, 1.0], 1e30);
    assert!((x - 1.5).abs() < 1e-5, "{x}");
    let (x, _) = run(&[0.1, 0.1, 0.1, 0.9, 1.0], 1e30);
    assert!((x - 2.5).abs() < 1e-4, "{x}");
    let (x, _) = run(&[0.1, 0.2, 0.3], 1e30);
    assert!((x - 1.5).abs() < 1e-4, "{x}");
}

/// p is continuous in the segment's optical depth τ_s across the cap: on a
/// 10 m segment of uniform density below ρ0, τ_s from 0.2 to 4 in steps of
/// 0.005 moves p by less than 2 cm per step, from the middle (a thin
/// segment) toward the target depth C of a thick one. (The fixed cap put p
/// at the densest sample below C and at depth C above it: a jump from the
/// segment's front to its far end as τ_s crossed C.)
#[test]
fn the_capped_shading_point_is_continuous_in_the_segment_depth() {
    use cloudref::render::kernel::shading_point::{ShadingPoint, StepDepth};
    let at = |x: f32| Vec3::new(x, 0.0, 0.0);
    let n = 10;
    let mut prev: Option<f32> = None;
    let mut jumps = 0.0f32;
    for i in 0..=760 {
        let tau_s = 0.2 + 0.005 * i as f32;
        let dtau = tau_s / n as f32;
        let mut sp = ShadingPoint::start(at(0.0), 0.2, 0.5, 1.0);
        let mut tau = 0.0f32;
        for s in 0..n {
            let depth = StepDepth { tau, dtau };
            if sp.searching(tau) {
                sp.step(0.2, at(s as f32 + 1.0), s as f32, 1.0, depth, at);
            }
            sp.record_depth(s as f32, 1.0, depth);
            tau += dtau;
        }
        let x = sp.point(tau, n as f32, at).x;
        assert!(x > 0.0 && x <= 5.0, "τ_s {tau_s}: x {x}");
        if let Some(p) = prev {
            assert!(x <= p + 1e-4, "τ_s {tau_s}: p moved back, {p} → {x}");
            jumps = jumps.max(p - x);
        }
        prev = Some(x);
    }
    assert!(jumps < 0.02, "largest step of p {jumps} m");
    // thin: the middle; thick (τ_s = 4): near the target depth 1 − 4/(e⁴ − 1)
    let last = prev.unwrap();
    assert!((last - 10.0 * 0.925 / 4.0).abs() < 0.01, "{last}");
}

/// The capped shading point stays on the segment at the extremes: caps from
/// 10⁻³⁰ to 10³⁰, steps of zero, infinite or NaN optical depth, a segment
/// whose depth never reaches the first level.
#[test]
fn the_capped_shading_point_stays_on_the_segment_at_the_extremes() {
    use cloudref::render::kernel::shading_point::{ShadingPoint, StepDepth};
    let at = |x: f32| Vec3::new(x, 0.0, 0.0);
    for cap in [1e-30f32, 1e-6, 1.0, 1e6, 1e30, f32::MAX] {
        for dtaus in [
            &[0.4f32, 0.4, 0.4][..],
            &[0.0, 0.0, 0.0],
            &[1e-30, 1e-30, 1e-30],
            &[0.4, f32::INFINITY, 0.4],
            &[0.4, f32::NAN, 0.4],
            &[1e30, 1e30, 1e30],
        ] {
            let mut sp = ShadingPoint::start(at(0.0), 0.1, 0.5, cap);
            let mut tau = 0.0f32;
            for (i, &d) in dtaus.iter().enumerate() {
                let depth = StepDepth { tau, dtau: d };
                if sp.searching(tau) {
                    sp.step(0.1, at(i as f32 + 1.0), i as f32, 1.0, depth, at);
                }
                sp.record_depth(i as f32, 1.0, depth);
                tau += d;
            }
            let x = sp.point(tau, 3.0, at).x;
            assert!(
                x.is_finite() && (0.0..=3.0).contains(&x),
                "cap {cap}, dτ {dtaus:?}: x {x}"
            );
        }
    }
}

/// `mean_received_depth` against the closed form in f64, on both sides of
/// its series/closed-form switch at y = 1/4, with its limits.
#[test]
fn the_mean_received_depth_matches_its_closed_form() {
    use cloudref::render::kernel::shading_point::mean_received_depth;
    let exact = |y: f64| 1.0 - y / y.exp_m1();
    for i in 1..=400 {
        let y = (1e-4 * 1.04f64.powi(i)) as f32;
        let m = mean_received_depth(y) as f64;
        let e = exact(y as f64);
        assert!((m - e).abs() <= 4e-6 * e, "y {y}: {m} against {e}");
        assert!(m <= 0.5 * y as f64 && m <= 1.0, "y {y}: {m}");
    }
    assert_eq!(mean_received_depth(0.0), 0.0);
    assert_eq!(mean_received_depth(100.0), 1.0);
    assert_eq!(mean_received_depth(f32::INFINITY), 1.0);
    assert_eq!(mean_received_depth(f32::NAN), 1.0);
}

/// `render.shading_depth` on the base's rim: it moves the shading point p
/// of some pixels nearer to the camera (the eye rays that cross more than
/// the target depth before ρ reaches ρ0) and changes nothing else of the
/// march (opacity and single scattering keep their bits).
#[test]
fn shading_depth_moves_rim_shading_points_nearer_and_changes_nothing_else() {
    let (w, h) = (48u32, 36u32);
    let rim = |cap: Option<&'static str>| {
        let mut sets = vec![
            ("camera.look_at", "[-150.0, 1140.0, 0.0]"),
            ("camera.fov_deg", "14.0"),
        ];
        sets.extend(cap.map(|c| ("render.shading_depth", c)));
        scene("cumulus-paper.toml", &sets)
    };
    let none = rim(None);
    let cam = none.camera.position;
    let base = pixels(&none, w, h);
    let capped = pixels(&rim(Some("1")), w, h);
    let mut nearer = 0;
    for (a, b) in base.iter().zip(&capped) {
        assert_eq!(a.alpha.to_bits(), b.alpha.to_bits());
        assert_eq!(
            a.single.to_array().map(f32::to_bits),
            b.single.to_array().map(f32::to_bits)
        );
        assert_eq!(a.has_ms, b.has_ms);
        if a.has_ms {
            let (da, db) = (a.ms_point.distance(cam), b.ms_point.distance(cam));
            nearer += (db < da - 1.0) as usize;
        }
    }
    assert!(nearer > 0, "no rim pixel's p moved");
}

/// The default view has no dark line along a silhouette: in the window
/// around the right-hand turret's lower silhouette (columns 505–675, rows
/// 255–345 of the 800×600 default render) no pixel is both darker than the
/// sky (green) and below 0.6× its brightest 8-neighbour. The fixed depth
/// cap drew a one-pixel line of 55 such pixels there (grazing segments just
/// deeper than the cap had p at their far, shadowed end); the target depth
/// continuous in the segment's depth leaves none.
#[test]
fn the_default_view_has_no_dark_line_along_the_turret_silhouette() {
    let s = Scene::load(root().join("scenes/cumulus.toml")).unwrap();
    let (cloud, frame) = frame_of(&s, 800, 600);
    let (x0, x1, y0, y1) = (504u32, 676u32, 254u32, 346u32);
    let (w, h) = ((x1 - x0 + 1) as usize, (y1 - y0 + 1) as usize);
    let px: Vec<(f32, f32)> = frame.with_kernel(&cloud, assets(), |k| {
        (0..w * h)
            .map(|i| {
                let o = cloudref::render::kernel::shade_pixel(
                    k,
                    x0 + (i % w) as u32,
                    y0 + (i / w) as u32,
                );
                (o.rgb.y, o.alpha)
            })
            .collect()
    });
    let sky: Vec<f32> = px.iter().filter(|p| p.1 == 0.0).map(|p| p.0).collect();
    assert!(sky.len() > 1000, "{} sky pixels", sky.len());
    let sky_g = sky.iter().cloned().fold(f32::INFINITY, f32::min);
    let g = |x: usize, y: usize| px[y * w + x].0;
    let (mut cloud_px, mut dark) = (0, Vec::new());
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let v = g(x, y);
            cloud_px += (px[y * w + x].1 > 0.0) as usize;
            let nb = (0..9)
                .map(|j| g(x + j % 3 - 1, y + j / 3 - 1))
                .fold(0.0f32, f32::max);
            if v < sky_g && v < 0.6 * nb {
                dark.push((x0 as usize + x, y0 as usize + y));
            }
        }
    }
    assert!(cloud_px > 5000, "{cloud_px} cloud pixels");
    assert!(
        dark.len() <= 2,
        "{} dark-line pixels: {:?}",
        dark.len(),
        &dark[..dark.len().min(8)]
    );
}

/// The eye ray's segments lie inside the mesh and the ray between them
/// outside, also where the ray grazes a silhouette edge or vertex (an
/// entering and an exiting triangle at one `t`). On the default cumulus at
/// 800×600, the pixels (350, 203) and (484, 252) graze a turret's silhouette
/// in front of the body: taking the graze's exit as an entry swapped inside
/// and outside for the rest of the ray, and they showed the sky through the
/// cloud (opacity 0). Rows 195–260 hold both and about 52 000 other rays.
#[test]
fn eye_segments_stay_inside_the_mesh_where_the_ray_grazes_the_silhouette() {
    use cloudref::render::kernel::eye_segments;
    let (w, h) = (800u32, 600u32);
    let s = Scene::load(root().join("scenes/cumulus.toml")).unwrap();
    let (cloud, frame) = frame_of(&s, w, h);
    let bvh = cloud.bvh();
    let (mut rays, mut long) = (0usize, 0usize);
    let mut bad = Vec::new();
    frame.with_kernel(&cloud, assets(), |k| {
        for y in 195..=260 {
            for x in 0..w {
                let o = k.camera.origin;
                let dir = camera_ray(&k.camera, x, y);
                let mut segs = Vec::new();
                eye_segments(k, o, dir, f32::INFINITY, |a, b| {
                    segs.push((a, b));
                    true
                });
                rays += 1;
                let mut prev = 0.0f32;
                for (i, &(a, b)) in segs.iter().enumerate() {
                    assert!(a <= b, "({x}, {y}) segment {i}: {a} > {b}");
                    // inside: the middle of a segment longer than a metre
                    if b - a > 1.0 {
                        long += 1;
                        if !bvh.contains(o + dir * (0.5 * (a + b))) {
                            bad.push(format!("({x}, {y}) segment {i} [{a}, {b}] outside"));
                        }
                    }
                    // outside: the middle of a gap longer than a metre
                    if i > 0 && a - prev > 1.0 && bvh.contains(o + dir * (0.5 * (prev + a))) {
                        bad.push(format!("({x}, {y}) gap [{prev}, {a}] inside"));
                    }
                    prev = b;
                }
            }
        }
        // and the two pixels are opaque: the body is behind them
        for (x, y) in [(350, 203), (484, 252)] {
            let a = cloudref::render::kernel::shade_pixel(k, x, y).alpha;
            assert!(a > 0.99, "({x}, {y}): opacity {a}");
        }
    });
    assert!(
        rays == 66 * 800 && long > 20_000,
        "{rays} rays, {long} long segments"
    );
    assert!(
        bad.is_empty(),
        "{} bad: {:?}",
        bad.len(),
        &bad[..bad.len().min(8)]
    );
}

/// The shipped stratocumulus marches 8 steps per eye-ray segment instead of
/// 32: its density is uniform (no Hypertexture), so the exponentially spaced
/// steps integrate its single scattering nearly exactly. Per pixel the
/// 8-step image stays within 1 % of the 32-step one (at 800×600 the largest
/// change is 0.34 %, docs/performance.md), 4 steps are farther from it than
/// 8, and the setting is in effect (the images differ).
#[test]
fn the_stratocumulus_needs_few_march_steps() {
    let shipped = scene("stratocumulus.toml", &[]);
    assert_eq!(shipped.render.march_steps, 8);
    let (w, h) = (96, 72);
    let main = |steps: &str| {
        let s = scene("stratocumulus.toml", &[("render.march_steps", steps)]);
        let out = render(&s, w, h);
        let l = out.film.layer_by_name("").unwrap();
        (0..h as usize)
            .flat_map(|y| (0..w as usize).map(move |x| (x, y)))
            .map(|(x, y)| [0, 1, 2].map(|c| l.get(x, y, c)))
            .collect::<Vec<_>>()
    };
    let (m4, m8, m32) = (main("4"), main("8"), main("32"));
    let worst = |a: &[[f32; 3]]| {
        a.iter()
            .zip(&m32)
            .flat_map(|(p, q)| p.iter().zip(q))
            .filter(|(_, q)| **q > 1e-3)
            .map(|(p, q)| ((p - q) / q).abs())
            .fold(0.0f32, f32::max)
    };
    let (e4, e8) = (worst(&m4), worst(&m8));
    println!("largest per-pixel change against 32 steps: 4 steps {e4:.2e}, 8 steps {e8:.2e}");
    assert!(m32.iter().filter(|p| p[1] > 1e-3).count() > (w * h / 2) as usize);
    assert!(e8 > 0.0 && e8 < 0.01, "8 steps: {e8}");
    assert!(e4 > e8, "4 steps {e4} against 8 steps {e8}");
}
