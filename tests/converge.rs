//! `cloudref converge`: on a tiny cumulus frame, the histograms
//! count every MS pixel once, their cap part is the render's `iters` AOV,
//! the converged share and mean lookups equal `RenderStats` exactly, the
//! raised cap only extends searches stopped by the cap, and every traced
//! trajectory passes through the render's own search result bit for bit.
//! The files written hold the same numbers; bad flags exit 2, writing nothing.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use cloudref::geometry::CloudGeometry;
use cloudref::render::{kernel, render_cloud, Assets, Frame, RenderOutput, RenderSettings};
use cloudref::scene::Scene;
use cloudref::validate::converge::{
    converge_with, stride_sample, write_converge, ConvergeLight, ConvergeOutput, ConvergeSettings,
};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cloudref-conv-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

struct Setup {
    scene: Scene,
    settings: ConvergeSettings,
    assets: Assets,
    cloud: CloudGeometry,
    out: ConvergeOutput,
    render: RenderOutput,
}

/// The cumulus (hypertexture on: searches that take from 1 to the cap
/// lookups) at 32×24 with a cap of 4, so some searches hit it. `converge`
/// searches every multiple-scattering pixel, as the render does with
/// `render.ms_stride = 1` (the shipped file strides its searches).
fn setup() -> &'static Setup {
    static S: OnceLock<Setup> = OnceLock::new();
    S.get_or_init(|| {
        let scene = Scene::load_with_overrides(
            root().join("scenes/cumulus.toml"),
            &[
                ("render.lightmap_resolution", "128"),
                ("render.distance_field_resolution", "64"),
                ("render.iterations", "4"),
                ("render.ms_stride", "1"),
            ],
        )
        .unwrap();
        let settings = ConvergeSettings {
            render: RenderSettings {
                width: Some(32),
                height: Some(24),
                ..Default::default()
            },
            samples: 12,
            pixels: Vec::new(),
            cap_factor: 3,
            other_scheme: true,
            light: ConvergeLight::Sun,
        };
        let assets = Assets::prepare(&scene, None).unwrap();
        let cloud = CloudGeometry::build_at(&scene, scene.time).unwrap();
        let out = converge_with(&scene, &settings, &assets, &cloud).unwrap();
        let render = render_cloud(&scene, &settings.render, &assets, &cloud).unwrap();
        Setup {
            scene,
            settings,
            assets,
            cloud,
            out,
            render,
        }
    })
}

#[test]
fn histograms_count_every_ms_pixel_and_match_the_render() {
    let s = setup();
    let out = &s.out;
    let st = &s.render.stats;
    assert_eq!(out.ms_pixels, st.ms_pixels);
    assert!(
        out.ms_pixels > 100,
        "the cloud should cover the frame: {}",
        out.ms_pixels
    );
    assert_eq!((out.cap, out.raised_cap), (4, 12));
    let iters = s.render.film.layer_by_name("iters").unwrap();
    let conv = s.render.film.layer_by_name("converged").unwrap();
    let mut some_capped = false;
    for (g, gc) in out.groups.iter().enumerate() {
        assert_eq!(
            gc.iterations.iter().sum::<u64>(),
            out.ms_pixels,
            "{}",
            gc.group
        );
        assert_eq!(gc.iterations_raised.iter().sum::<u64>(), out.ms_pixels);
        assert_eq!(gc.ratio.total(), out.ms_pixels);
        assert_eq!(gc.ratio_raised.total(), out.ms_pixels);
        // Exactly the RenderStats numbers (same sums in the same order).
        assert_eq!(gc.converged_share, st.converged_share[g], "{}", gc.group);
        assert_eq!(gc.mean_iterations, st.mean_iterations[g], "{}", gc.group);
        // The cap histogram is the render's `iters` AOV over MS pixels.
        let ms: Vec<usize> = (0..iters.plane(0).len())
            .filter(|&i| iters.plane(0)[i] > 0.0)
            .collect();
        for k in 0..=out.cap as usize {
            let n = ms
                .iter()
                .filter(|&&i| iters.plane(g)[i] as usize == k)
                .count() as u64;
            assert_eq!(gc.iterations[k], n, "group {} k {k}", gc.group);
        }
        let c = ms.iter().filter(|&&i| conv.plane(g)[i] > 0.5).count() as u64;
        assert_eq!(gc.converged, c);
        // A search that stopped before the cap stops at the same lookup with
        // the raised cap; only the capped ones go on.
        for k in 0..out.cap as usize {
            assert_eq!(gc.iterations_raised[k], gc.iterations[k], "k {k}");
        }
        let at_cap = gc.iterations[out.cap as usize];
        let beyond: u64 = gc.iterations_raised[out.cap as usize..].iter().sum();
        assert_eq!(beyond, at_cap);
        assert!(gc.converged_raised >= gc.converged);
        // A search capped without converging either converges later or not:
        // the gain is at most the capped unconverged searches.
        assert!(gc.converged_raised - gc.converged <= at_cap);
        assert!(gc.mean_iterations_raised >= gc.mean_iterations);
        some_capped |= at_cap > 0 && gc.converged < out.ms_pixels;
    }
    assert!(
        some_capped,
        "a cap of 4 should stop some searches on the cumulus"
    );
}

#[test]
fn trajectories_pass_through_the_renders_search_bit_for_bit() {
    let s = setup();
    let out = &s.out;
    assert_eq!(out.trajectories.len(), 12);
    let frame = Frame::prepare(&s.scene, &s.settings.render, &s.cloud).unwrap();
    frame.with_kernel(&s.cloud, &s.assets, |k| {
        for t in &out.trajectories {
            let px = kernel::shade_pixel(k, t.x, t.y);
            assert!(px.has_ms && px.search[0].iterations > 0);
            assert_eq!(t.p, px.ms_point.to_array());
            for (g, pts) in t.groups.iter().enumerate() {
                let r = px.search[g];
                let n = r.iterations as usize;
                assert!(pts.len() >= n, "group {g}: {} < {n}", pts.len());
                for (i, q) in pts.iter().enumerate() {
                    assert_eq!(q.iteration as usize, i);
                    assert_eq!(q.ratio, q.step as f64 / q.sigma as f64);
                    // Only the last point may satisfy the stopping rule.
                    assert_eq!(q.converged, q.step < out.tolerance * q.sigma);
                    if i + 1 < pts.len() {
                        assert!(!q.converged);
                    }
                }
                let q = &pts[n - 1];
                assert_eq!(q.t.to_bits(), r.t.to_bits());
                assert_eq!(q.step.to_bits(), r.step.to_bits());
                assert_eq!(q.sigma.to_bits(), r.sigma.to_bits());
                assert_eq!(q.d_tau.to_bits(), r.d_tau.to_bits());
                assert_eq!(q.t_tau.to_bits(), r.t_tau.to_bits());
                assert_eq!(q.c, r.c.to_array());
                assert_eq!(q.converged, r.converged);
                if r.converged {
                    assert_eq!(pts.len(), n);
                } else if n == out.cap as usize {
                    // Capped: the raised cap may continue, never beyond it.
                    assert!(pts.len() <= out.raised_cap as usize);
                }
            }
        }
    });
    // Deterministic stride over the MS pixels, in row-major order.
    let idx = stride_sample(out.ms_pixels as usize, 12);
    let mut ms = Vec::new();
    let iters = s.render.film.layer_by_name("iters").unwrap();
    for y in 0..out.height {
        for x in 0..out.width {
            if iters.get(x as usize, y as usize, 0) > 0.0 {
                ms.push((x, y));
            }
        }
    }
    let picked: Vec<(u32, u32)> = idx.iter().map(|&i| ms[i]).collect();
    let got: Vec<(u32, u32)> = out.trajectories.iter().map(|t| (t.x, t.y)).collect();
    assert_eq!(got, picked);
}

/// `--pixel X,Y`: the named pixels come after the strided ones, each the
/// same trajectory as when the stride picks it; a pixel off the cloud or off
/// the image is an error naming the flag.
#[test]
fn named_pixels_are_traced_after_the_strided_ones() {
    let s = setup();
    let (a, b) = (&s.out.trajectories[7], &s.out.trajectories[2]);
    let set = ConvergeSettings {
        samples: 3,
        pixels: vec![(a.x, a.y), (b.x, b.y)],
        other_scheme: false,
        ..s.settings.clone()
    };
    let out = converge_with(&s.scene, &set, &s.assets, &s.cloud).unwrap();
    assert_eq!(out.trajectories.len(), 5);
    let strided = ConvergeSettings {
        pixels: Vec::new(),
        ..set.clone()
    };
    let only = converge_with(&s.scene, &strided, &s.assets, &s.cloud).unwrap();
    assert_eq!(out.trajectories[..3], only.trajectories[..]);
    assert_eq!(&out.trajectories[3], a);
    assert_eq!(&out.trajectories[4], b);
    // The histograms do not depend on what is traced.
    assert_eq!(out.groups, s.out.groups);
    let iters = s.render.film.layer_by_name("iters").unwrap();
    let sky = (0..s.out.height)
        .flat_map(|y| (0..s.out.width).map(move |x| (x, y)))
        .find(|&(x, y)| iters.get(x as usize, y as usize, 0) == 0.0)
        .expect("a pixel without a search");
    for bad in [sky, (s.out.width, 0), (0, s.out.height)] {
        let e = converge_with(
            &s.scene,
            &ConvergeSettings {
                pixels: vec![bad],
                ..set.clone()
            },
            &s.assets,
            &s.cloud,
        )
        .expect_err("a pixel without a search is refused");
        assert!(e.to_string().contains("--pixel"), "{e}");
    }
}

#[test]
fn stride_sample_is_even_distinct_and_bounded() {
    assert_eq!(stride_sample(10, 5), vec![1, 3, 5, 7, 9]);
    assert_eq!(stride_sample(3, 10), vec![0, 1, 2]);
    assert!(stride_sample(0, 4).is_empty());
    let v = stride_sample(1_000_003, 16);
    assert!(v.windows(2).all(|w| w[0] < w[1]) && *v.last().unwrap() < 1_000_003);
}

#[test]
fn one_and_two_threads_give_the_same_measurement() {
    let s = setup();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let one = pool
        .install(|| converge_with(&s.scene, &s.settings, &s.assets, &s.cloud))
        .unwrap();
    assert_eq!(one.groups, s.out.groups);
    assert_eq!(one.trajectories, s.out.trajectories);
    assert_eq!(one.other, s.out.other);
}

#[test]
fn files_hold_the_measurement() {
    let s = setup();
    let dir = tmp("files");
    let written = write_converge(&dir, &s.out).unwrap();
    // 4 CSV + summary + 3 histogram plots + the schemes' plot + 2 × 8
    // trajectory plots.
    assert_eq!(written.len(), 5 + 4 + 16);
    for p in &written {
        assert!(std::fs::metadata(p).unwrap().len() > 0, "{}", p.display());
    }
    let it = std::fs::read_to_string(dir.join("converge_iterations.csv")).unwrap();
    let lines: Vec<&str> = it.lines().collect();
    assert_eq!(lines.len(), 1 + s.out.raised_cap as usize + 1);
    // Column sums of the CSV = MS pixels.
    let cols = lines[0].split(',').count();
    assert_eq!(cols, 1 + 16);
    for c in 1..cols {
        let sum: u64 = lines[1..]
            .iter()
            .map(|l| l.split(',').nth(c).unwrap().parse::<u64>().unwrap())
            .sum();
        assert_eq!(sum, s.out.ms_pixels, "column {c}");
    }
    let tr = std::fs::read_to_string(dir.join("converge_trajectories.csv")).unwrap();
    let points: usize = s
        .out
        .trajectories
        .iter()
        .map(|t| t.groups.iter().map(|g| g.len()).sum::<usize>())
        .sum();
    assert_eq!(tr.lines().count(), 1 + points);
    assert!(!tr.contains("NaN") && !tr.contains("inf"));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(j["ms_pixels"].as_u64(), Some(s.out.ms_pixels));
    assert_eq!(
        j["groups"][0]["converged_share"].as_f64(),
        Some(s.out.groups[0].converged_share)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// On a scene that strides its render's searches (the shipped cumulus),
/// `converge` still searches every multiple-scattering pixel: its counts are
/// those of the stride-1 render, whatever the stride, and it says so.
#[test]
fn a_strided_scene_is_measured_at_every_pixel_and_the_cli_says_so() {
    let run = |sets: &[&str]| {
        let dir = tmp(&format!("strided{}", sets.len()));
        let o = Command::new(env!("CARGO_BIN_EXE_cloudref"))
            .arg("converge")
            .arg(root().join("scenes/cumulus.toml"))
            .args(["--width", "24", "--height", "18", "--samples", "0", "-o"])
            .arg(&dir)
            .args(["--set", "render.lightmap_resolution=128"])
            .args(["--set", "render.distance_field_resolution=48"])
            .args(sets)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0));
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        (String::from_utf8_lossy(&o.stdout).into_owned(), j)
    };
    let (strided, a) = run(&[]);
    let (every, b) = run(&["--set", "render.ms_stride=1"]);
    let note = "every multiple-scattering pixel searched";
    assert!(strided.contains(note), "{strided}");
    assert!(!every.contains(note), "{every}");
    assert!(a["ms_pixels"].as_u64().unwrap() > 50);
    assert_eq!(a["ms_pixels"], b["ms_pixels"]);
    assert_eq!(a["groups"], b["groups"]);
}

#[test]
fn cli_rejects_bad_flags_and_writes_nothing() {
    let dir = tmp("cli");
    for args in [
        vec!["--cap-factor", "0"],
        vec!["--set", "render.iterations"],
        vec!["--width", "0"],
        vec!["--pixel", "3x4"],
        vec!["--pixel", "4000,0"],
        // slab.toml has neither diffuse light
        vec!["--light", "sky"],
        vec!["--light", "ground"],
        vec!["--light", "moon"],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_cloudref"))
            .arg("converge")
            .arg(root().join("scenes/slab.toml"))
            .arg("-o")
            .arg(&dir)
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("error"), "{err}");
        assert!(!dir.exists(), "{args:?} wrote {}", dir.display());
    }
}

#[test]
fn the_other_search_is_the_anderson_render_and_converges_more() {
    let s = setup();
    assert_eq!(s.out.scheme, "paper");
    let other = s.out.other.as_ref().expect("the other search ran");
    assert_eq!(other.scheme, "anderson");
    // The same scene rendered with render.search = "anderson": its
    // histograms (the render's AOVs) are the other search's figures.
    let mut a = s.scene.clone();
    a.render.search = cloudref::scene::SearchScheme::Anderson;
    let set = ConvergeSettings {
        samples: 0,
        other_scheme: false,
        ..s.settings.clone()
    };
    let out = converge_with(&a, &set, &s.assets, &s.cloud).unwrap();
    assert_eq!(out.ms_pixels, s.out.ms_pixels, "the same shading points");
    assert!(out.other.is_none());
    for (g, o) in out.groups.iter().zip(&other.groups) {
        assert_eq!(g.group, o.group);
        assert_eq!(g.converged, o.converged, "group {}", g.group);
        assert_eq!(
            g.converged_t_share, o.converged_t_share,
            "group {}",
            g.group
        );
        assert!((g.mean_iterations - o.mean_iterations).abs() < 1e-9);
    }
    // Anderson's step ends the 2-cycles and the slow walks: more searches
    // converge within the cap in every group but the fastest.
    for (p, o) in s.out.groups.iter().zip(&other.groups).take(7) {
        println!(
            "group {}: paper {:.3} (T {:.3}), anderson {:.3} (T {:.3})",
            p.group, p.converged_share, p.converged_t_share, o.converged_share, o.converged_t_share
        );
        assert!(
            o.converged_share >= p.converged_share,
            "group {}: anderson {} against paper {}",
            p.group,
            o.converged_share,
            p.converged_share
        );
    }
}

/// Runs `converge_with` on `scene` (cloud and assets prepared here) for
/// `light`, 32×24, no other search.
fn measure(scene: &Scene, light: ConvergeLight, samples: usize) -> ConvergeOutput {
    let settings = ConvergeSettings {
        render: RenderSettings {
            width: Some(32),
            height: Some(24),
            ..Default::default()
        },
        samples,
        other_scheme: false,
        light,
        ..Default::default()
    };
    let assets = Assets::prepare(scene, None).unwrap();
    let cloud = CloudGeometry::build_at(scene, scene.time).unwrap();
    converge_with(scene, &settings, &assets, &cloud).unwrap()
}

/// The sky light is a light toward +y: with the sun overhead (light
/// travelling along −y), the same map size and the same cap (the file's
/// cap of 2 on the diffuse lights lifted to the sun's), its searches
/// are the sun's bit for bit — histograms, shares and every traced
/// iteration — so `--light sky` measures the searches the render runs for
/// it, not the sun's or another light's.
#[test]
fn the_sky_light_measures_as_a_sun_overhead() {
    let text = std::fs::read_to_string(root().join("scenes/cumulus.toml")).unwrap();
    assert!(text.contains("\nelevation_deg = 40.0\n") && text.contains("\nazimuth_deg = -60.0\n"));
    let text = text
        .replace(
            "\nelevation_deg = 40.0\n",
            "\ndirection = [0.0, -1.0, 0.0]\n",
        )
        .replace("\nazimuth_deg = -60.0\n", "\n");
    let dir = tmp("overhead");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("overhead.toml");
    std::fs::write(&path, text).unwrap();
    let scene = Scene::load_with_overrides(
        &path,
        &[
            ("render.lightmap_resolution", "128"),
            ("render.diffuse_lightmap_resolution", "128"),
            ("render.distance_field_resolution", "64"),
            ("render.iterations", "4"),
            ("render.diffuse_iterations", "4"),
        ],
    )
    .unwrap();
    let sun = measure(&scene, ConvergeLight::Sun, 6);
    let sky = measure(&scene, ConvergeLight::Sky, 6);
    let ground = measure(&scene, ConvergeLight::Ground, 6);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(sun.ms_pixels > 100, "{}", sun.ms_pixels);
    assert_eq!(
        (sun.light, sky.light),
        (ConvergeLight::Sun, ConvergeLight::Sky)
    );
    assert_eq!(sky.ms_pixels, sun.ms_pixels);
    assert_eq!(sky.groups, sun.groups);
    assert_eq!(sky.trajectories, sun.trajectories);
    // Some searches stop at the cap: the comparison covers every kind.
    assert!(sun.groups[0].iterations[4] > 0 && sun.groups[0].converged > 0);
    // The ground light, from below, is another search.
    assert_ne!(ground.groups, sun.groups);
}

/// The sky and ground lights are measured under `render.diffuse_iterations`,
/// the sun under `render.iterations`; every MS pixel is counted once per
/// group under each cap.
#[test]
fn the_diffuse_lights_are_measured_under_their_own_cap() {
    let s = setup();
    let mut scene = s.scene.clone();
    scene.render.diffuse_iterations = Some(2);
    for (light, cap) in [
        (ConvergeLight::Sun, 4),
        (ConvergeLight::Sky, 2),
        (ConvergeLight::Ground, 2),
    ] {
        let out = measure(&scene, light, 2);
        assert_eq!((out.cap, out.raised_cap), (cap, 3 * cap), "{light:?}");
        assert!(out.ms_pixels > 100, "{light:?}: {}", out.ms_pixels);
        for g in &out.groups {
            assert_eq!(g.iterations.len() as u32, cap + 1, "{light:?}");
            assert_eq!(g.iterations.iter().sum::<u64>(), out.ms_pixels, "{light:?}");
            assert_eq!(g.iterations_raised.iter().sum::<u64>(), out.ms_pixels);
            assert!(g.mean_iterations <= cap as f64 && g.mean_iterations >= 1.0);
            assert!(g.converged_raised >= g.converged, "{light:?}");
        }
        for t in &out.trajectories {
            for g in &t.groups {
                assert!(!g.is_empty() && g.len() as u32 <= 3 * cap, "{light:?}");
            }
        }
    }
    // The sun's measure does not depend on the diffuse lights' cap.
    assert_eq!(measure(&scene, ConvergeLight::Sun, 0).groups, {
        let mut a = s.scene.clone();
        a.render.diffuse_iterations = None;
        measure(&a, ConvergeLight::Sun, 0).groups
    });
}

/// On the infinite slab every light's tangent slab is the slab itself: the
/// sky light's search (from above, the lit top) and the ground light's
/// (from below, the lit base) reach their fixed point at the second lookup
/// in every pixel, as the sun's does.
#[test]
fn on_the_slab_every_lights_search_converges_at_the_second_lookup() {
    let scene = Scene::load_with_overrides(
        root().join("scenes/slab.toml"),
        &[("sky.enabled", "true"), ("ground_light.enabled", "true")],
    )
    .unwrap();
    for light in [
        ConvergeLight::Sun,
        ConvergeLight::Sky,
        ConvergeLight::Ground,
    ] {
        let out = measure(&scene, light, 0);
        assert_eq!(out.ms_pixels, 32 * 24, "{light:?}");
        for g in &out.groups {
            assert_eq!(g.converged, out.ms_pixels, "{light:?} {}", g.group);
            assert_eq!(g.mean_iterations, 2.0, "{light:?} {}", g.group);
        }
    }
}
