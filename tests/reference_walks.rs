//! One walk for three channels (`--walks shared`, docs/validation.md, *One
//! walk for three channels*): spectral tracking and the three-channel ratio
//! tracking are unbiased per channel, the shared walk gives the per-channel
//! walks' image and order groups within noise on chromatic media (full and
//! truncated Mie, with and without the Hypertexture), and channels with one
//! medium share one walk, the same bits either way.
//! `cargo test --release --test suite -- --nocapture reference_walks::` prints the numbers.

use std::sync::OnceLock;

use cloudref::film::{variance_layer_name, Film};
use cloudref::geometry::CloudGeometry;
use cloudref::optics::PolyOptics;
use cloudref::reference::{
    group_layer_name, render_reference_with, Media, ReferenceSettings, Scratch, Stop, Tracker,
    Walks,
};
use cloudref::rng::Rng;
use cloudref::scene::Scene;
use glam::DVec3;

fn scene(text: &str, sets: &[(&str, &str)]) -> Scene {
    Scene::from_toml_str_with_overrides(text, "test.toml", sets).unwrap()
}

const BOX: &str = r#"
[cloud]
shape = "box"
[cloud.box]
min = [-100.0, 0.0, -100.0]
max = [100.0, 50.0, 100.0]
"#;

/// `reference::SPHERE` at 8×6 without the ground light.
const SPHERE_SETS: [(&str, &str); 3] = [
    ("camera.width", "8"),
    ("camera.height", "6"),
    ("ground_light.enabled", "false"),
];

/// The test sphere with `SPHERE_SETS`, then `sets`.
fn sphere(sets: &[(&str, &str)]) -> Scene {
    let mut all = SPHERE_SETS.to_vec();
    all.extend_from_slice(sets);
    scene(super::reference::SPHERE, &all)
}

/// The default droplets' optics at 650, 550, 450 nm (computed once).
fn rgb_optics() -> &'static [PolyOptics] {
    static O: OnceLock<Vec<PolyOptics>> = OnceLock::new();
    O.get_or_init(|| {
        cloudref::optics::poly::water_cloud_spectrum(
            &cloudref::optics::Dsd::default(),
            &cloudref::optics::poly::DEFAULT_RGB_NM,
            0.0,
            &cloudref::optics::Settings::default(),
            &cloudref::progress::Progress::hidden(),
        )
        .unwrap()
    })
}

/// A ray through the box's top, slanted, and its chord.
fn box_ray() -> (DVec3, DVec3, f64) {
    let d = DVec3::new(0.3, -1.0, 0.1).normalize();
    (DVec3::new(-10.0, 80.0, 5.0), d, 50.0 / -d.y)
}

/// Spectral tracking through a homogeneous box with three extinctions under
/// a larger majorant: per channel the weighted pass-through share is
/// exp(−κ_c L) and the weighted mean collision depth is the truncated
/// exponential's, within 4 standard errors; every weight stays ≥ 0 and the
/// three sum to 3 after every flight.
#[test]
fn spectral_tracking_is_unbiased_per_channel() {
    let geo = CloudGeometry::build(&scene(BOX, &[])).unwrap();
    let tr = Tracker::new(&geo);
    let (o, d, chord) = box_ray();
    let t_in = 30.0 / -d.y;
    let kappa = [0.012, 0.02, 0.03];
    let mut sc = Scratch::default();
    let mut rng = Rng::new(5);
    let n = 200_000;
    // per channel: Σ w·pass, Σ (w·pass)², Σ w·depth·hit, Σ (w·depth·hit)²
    let mut acc = [[0f64; 4]; 3];
    for _ in 0..n {
        let mut w = [1.0; 3];
        let hit = tr.free_flight_rgb(o, d, f64::INFINITY, kappa, 0.04, &mut w, &mut rng, &mut sc);
        assert!(w.iter().all(|&x| x >= 0.0), "{w:?}");
        assert!((w.iter().sum::<f64>() - 3.0).abs() < 1e-9, "{w:?}");
        for c in 0..3 {
            let (p, dep) = match hit {
                Some(t) => (0.0, w[c] * (t - t_in)),
                None => (w[c], 0.0),
            };
            acc[c][0] += p;
            acc[c][1] += p * p;
            acc[c][2] += dep;
            acc[c][3] += dep * dep;
        }
    }
    let nf = n as f64;
    for c in 0..3 {
        let k = kappa[c];
        let pass = (-k * chord).exp();
        // E[depth · 1{hit}] = ∫₀^L t κ e^{−κt} dt
        let depth = (1.0 - (1.0 + k * chord) * pass) / k;
        let m = |s: f64, q: f64| (s / nf, ((q / nf - (s / nf).powi(2)) / nf).sqrt());
        let (p, sp) = m(acc[c][0], acc[c][1]);
        let (t, st) = m(acc[c][2], acc[c][3]);
        println!(
            "κ {k}: pass {p:.5} ± {sp:.1e} (exact {pass:.5}), depth {t:.3} ± {st:.1e} (exact {depth:.3})"
        );
        assert!(
            (p - pass).abs() < 4.0 * sp,
            "channel {c}: pass {p} vs {pass}"
        );
        assert!(
            (t - depth).abs() < 4.0 * st,
            "channel {c}: depth {t} vs {depth}"
        );
    }
    // the three transmittances of one ray, exact in a homogeneous medium
    let t3 = tr.transmittance_rgb(o, d, f64::INFINITY, kappa, &mut rng, &mut sc);
    for c in 0..3 {
        // (the mesh's crossings are f32)
        assert!((t3[c] - (-kappa[c] * chord).exp()).abs() < 1e-5, "{t3:?}");
    }
}

/// Through the Hypertexture's varying density: the three-channel ratio
/// tracking (with its Russian roulette) and spectral tracking's weighted
/// pass-through share both estimate each channel's transmittance, and agree
/// with the one-channel ratio tracking of the same κ_c, within 4 standard
/// errors.
#[test]
fn three_channel_transmittance_is_unbiased_through_the_hypertexture() {
    let geo = CloudGeometry::build(&scene(
        BOX,
        &[
            ("cloud.hypertexture.enabled", "true"),
            ("cloud.hypertexture.depth_m", "20.0"),
            ("render.distance_field_resolution", "32"),
        ],
    ))
    .unwrap();
    let tr = Tracker::new(&geo);
    let (o, d, chord) = box_ray();
    // optical depths along the chord of 1.6 … 4: the roulette plays
    let kappa = [0.025, 0.04, 0.06];
    let mut sc = Scratch::default();
    let mut rng = Rng::new(11);
    let n = 60_000;
    let mut s = [[0f64; 6]; 3];
    for _ in 0..n {
        let t3 = tr.transmittance_rgb(o, d, f64::INFINITY, kappa, &mut rng, &mut sc);
        let mut w = [1.0; 3];
        let hit = tr.free_flight_rgb(o, d, f64::INFINITY, kappa, 0.06, &mut w, &mut rng, &mut sc);
        for c in 0..3 {
            let one = tr.transmittance(o, d, f64::INFINITY, kappa[c], &mut rng, &mut sc);
            let pass = if hit.is_none() { w[c] } else { 0.0 };
            for (i, v) in [t3[c], one, pass].into_iter().enumerate() {
                s[c][2 * i] += v;
                s[c][2 * i + 1] += v * v;
            }
        }
    }
    let nf = n as f64;
    for c in 0..3 {
        let m: Vec<(f64, f64)> = (0..3)
            .map(|i| {
                let (a, q) = (s[c][2 * i] / nf, s[c][2 * i + 1] / nf);
                (a, (q - a * a).max(0.0) / nf)
            })
            .collect();
        println!(
            "κ {}: three-channel {:.5}, one-channel {:.5}, spectral pass {:.5} (homogeneous {:.5})",
            kappa[c],
            m[0].0,
            m[1].0,
            m[2].0,
            (-kappa[c] * chord).exp()
        );
        for (i, j) in [(0, 1), (2, 1)] {
            let z = (m[i].0 - m[j].0) / (m[i].1 + m[j].1).sqrt();
            assert!(z.abs() < 4.0, "channel {c}: estimates {i} and {j}: z = {z}");
        }
        assert!(
            m[1].0 > (-kappa[c] * chord).exp() * 1.05,
            "the layer thins the box"
        );
    }
}

/// Per layer (main and every order group) and channel: the image sums of two
/// films' z-score with both variances, and the share of pixel-channels with
/// |z| > 4.
fn agree(a: &Film, b: &Film, what: &str) {
    let mut layers = vec![String::new()];
    layers.extend((0..cloudref::transport::N_GROUPS).map(group_layer_name));
    let (mut n, mut bad) = (0, 0);
    for l in layers {
        let (ma, va) = (
            a.layer_by_name(&l).unwrap(),
            a.layer_by_name(&variance_layer_name(&l)).unwrap(),
        );
        let (mb, vb) = (
            b.layer_by_name(&l).unwrap(),
            b.layer_by_name(&variance_layer_name(&l)).unwrap(),
        );
        for c in 0..3 {
            let (mut sa, mut sb, mut sv) = (0.0, 0.0, 0.0);
            for y in 0..a.height() {
                for x in 0..a.width() {
                    let v = (va.get(x, y, c) + vb.get(x, y, c)) as f64;
                    let (p, q) = (ma.get(x, y, c) as f64, mb.get(x, y, c) as f64);
                    sa += p;
                    sb += q;
                    sv += v;
                    if v > 0.0 {
                        n += 1;
                        bad += (((p - q) / v.sqrt()).abs() > 4.0) as usize;
                    }
                }
            }
            let z = if sv > 0.0 { (sa - sb) / sv.sqrt() } else { 0.0 };
            if l.is_empty() || c == 1 {
                println!(
                    "{what} {l:>11} c{c}: shared Σ {sa:.5}, per-channel Σ {sb:.5}, z = {z:+.2}"
                );
            }
            assert!(z.abs() < 4.0, "{what} layer {l:?} channel {c}: z = {z}");
        }
    }
    assert!(n > 200, "{what}: {n}");
    assert!(
        bad * 100 <= n,
        "{what}: {bad} of {n} pixel-channels |z| > 4"
    );
}

/// The shared walk against the per-channel walks on the default droplets'
/// RGB Mie phases (three media): full Mie on the plain sphere, truncated
/// Mie (three extinctions κ(1 − f_c), spectral tracking's null collisions)
/// without and with the Hypertexture (ratio tracking with roulette); every order group
/// of every channel agrees within noise, and the shared walk's median pixel
/// error is not above 1.5 times the per-channel walks' (it runs a third of
/// the walks).
#[test]
fn shared_walk_matches_the_per_channel_walks_on_rgb_mie() {
    for (truncated, hyper, size) in [(false, false, "8"), (true, false, "12"), (true, true, "8")] {
        let mut sets = vec![("camera.width", size), ("camera.height", size)];
        if hyper {
            sets.push(("cloud.hypertexture.enabled", "true"));
            sets.push(("cloud.hypertexture.depth_m", "20.0"));
            sets.push(("render.distance_field_resolution", "32"));
        }
        let s = sphere(&sets);
        let geo = CloudGeometry::build(&s).unwrap();
        let media = Media::from_optics(rgb_optics(), geo.extinction() as f64, truncated).unwrap();
        assert_eq!(media.media.len(), 3);
        let run = |walks: Walks, seed: u64| {
            let set = ReferenceSettings {
                stop: Stop::Spp(768),
                seed,
                jitter: true,
                walks,
                ..Default::default()
            };
            render_reference_with(&s, &geo, &media, &set).unwrap()
        };
        let (a, b) = (run(Walks::Shared, 1), run(Walks::PerChannel, 2));
        let what = match (truncated, hyper) {
            (false, _) => "full",
            (true, false) => "truncated",
            (true, true) => "truncated + Hypertexture",
        };
        println!(
            "{what}: median pixel error shared {:?}, per-channel {:?}",
            a.median_pixel_rel_err, b.median_pixel_rel_err
        );
        agree(&a.film, &b.film, what);
        for c in 0..3 {
            assert!(
                a.median_pixel_rel_err[c] <= 1.5 * b.median_pixel_rel_err[c],
                "{what} channel {c}: {:?} vs {:?}",
                a.median_pixel_rel_err,
                b.median_pixel_rel_err
            );
        }
    }
}

/// Channels with equal phase tables share one medium: three equal tables
/// give one medium (and the shared and per-channel walks the same bits),
/// two equal and one other give two; `median_pixel_rel_err` is the median
/// over the positive pixels of the film's sqrt(var) / mean.
#[test]
fn equal_channels_share_one_medium_and_one_walk() {
    let o = rgb_optics();
    let green = o[1].phase_full.clone();
    let s = sphere(&[("camera.width", "6"), ("camera.height", "4")]);
    let geo = CloudGeometry::build(&s).unwrap();
    let k = geo.extinction() as f64;
    for truncated in [false, true] {
        let one =
            Media::from_full_phases([green.clone(), green.clone(), green.clone()], k, truncated)
                .unwrap();
        assert_eq!(one.media.len(), 1);
        assert_eq!(one.channel, [0, 0, 0]);
        let two = Media::from_full_phases(
            [
                o[0].phase_full.clone(),
                o[0].phase_full.clone(),
                green.clone(),
            ],
            k,
            truncated,
        )
        .unwrap();
        assert_eq!(two.media.len(), 2);
        assert_eq!(two.channel, [0, 0, 1]);
        let run = |walks| {
            let set = ReferenceSettings {
                stop: Stop::Spp(8),
                walks,
                ..Default::default()
            };
            render_reference_with(&s, &geo, &one, &set).unwrap()
        };
        let (a, b) = (run(Walks::Shared), run(Walks::PerChannel));
        for (la, lb) in a.film.layers().iter().zip(b.film.layers()) {
            assert!(
                la.data()
                    .iter()
                    .zip(lb.data())
                    .all(|(p, q)| p.to_bits() == q.to_bits()),
                "layer {:?}",
                la.name()
            );
        }
        let main = a.film.layer_by_name("").unwrap();
        // the median pixel error from the film's layers
        let var = a.film.layer_by_name("var").unwrap();
        let mut e: Vec<f64> = (0..main.plane(1).len())
            .filter(|&i| main.plane(1)[i] > 0.0)
            .map(|i| (var.plane(1)[i] as f64).sqrt() / main.plane(1)[i] as f64)
            .collect();
        e.sort_by(f64::total_cmp);
        let m = e[e.len() / 2];
        let got = a.median_pixel_rel_err[1];
        assert!((got - m).abs() <= 1e-5 * m, "{got} vs {m}");
    }
}

/// `reference --walks`: the JSON says which, a bad value exits 2 naming the
/// flag and writes nothing.
#[test]
fn cli_walks_flag() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("r.exr");
    let run = |walks: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_cloudref"))
            .args([
                "reference",
                "scenes/sphere.toml",
                "--width",
                "4",
                "--height",
                "3",
            ])
            .args(["--spp", "2", "--walks", walks, "--json", "-o"])
            .arg(&exr)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap()
    };
    let bad = run("hero");
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("--walks") && err.contains("per-channel"),
        "{err}"
    );
    assert!(!exr.exists());
    let ok = run("per-channel");
    assert_eq!(
        ok.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    assert_eq!(j["walks"], "per-channel");
    let e = j["median_pixel_rel_err"].as_array().unwrap();
    assert!(e.iter().all(|x| x.as_f64().is_some_and(|v| v > 0.0)), "{j}");
    let film = cloudref::film::read_exr(&exr).unwrap();
    assert_eq!(
        film.attributes().get("reference.walks").map(String::as_str),
        Some("per-channel")
    );
}

/// The safe grid (`reference::safe`): on a sphere mesh its ball radius never
/// exceeds the point's distance to the triangles and is 0 outside; a
/// tracker with it gives, from a point deep inside, the free-flight law and
/// the transmittance of the tracker without it (the crossings for every
/// ray): the collision-depth histogram by χ² (20 bins + the pass-through
/// bin), and the mean transmittance toward three directions within 4
/// standard errors of the exact exp(−κ L), with and without the
/// Hypertexture (there against the grid-free tracker's estimate).
#[test]
fn safe_balls_keep_the_free_flight_law_and_the_transmittance() {
    use cloudref::reference::safe::SafeGrid;
    let big = [
        ("cloud.sphere.radius", "500.0"),
        ("cloud.sphere.subdivisions", "4"),
    ];
    let geo = CloudGeometry::build(&sphere(&big)).unwrap();
    let grid = SafeGrid::build(&geo).unwrap();
    let c = DVec3::new(0.0, 1500.0, 0.0);
    let mut rng = Rng::new(3);
    let mut deep = 0;
    for _ in 0..2000 {
        let p = c + DVec3::new(rng.f64() - 0.5, rng.f64() - 0.5, rng.f64() - 0.5) * 1200.0;
        let r = grid.safe(p);
        let d = geo.bvh().closest_point(p.as_vec3(), 2000.0).unwrap().0 as f64;
        if (p - c).length() > 500.0 {
            assert_eq!(r, 0.0, "outside at {p}");
        }
        assert!(r <= d, "safe {r} beyond the surface distance {d} at {p}");
        deep += (r > 100.0) as usize;
    }
    assert!(deep > 100, "the grid knows the interior: {deep}");

    let with = Tracker::with_safe_grid(&geo);
    let o = c + DVec3::new(30.0, -20.0, 10.0);
    assert!(grid.safe(o) > 150.0, "{}", grid.safe(o));
    let d = DVec3::new(0.3, 0.8, -0.2).normalize();
    let kappa = 0.006;
    let mut sc = Scratch::default();
    let mut cr = Vec::new();
    geo.bvh().crossings(
        &cloudref::geometry::Ray::new(o.as_vec3(), d.as_vec3()),
        &mut cr,
    );
    let exit = cr[0].t as f64;
    let (bins, n) = (20, 100_000);
    let mut counts = vec![0f64; bins + 1];
    for _ in 0..n {
        match with.free_flight(o, d, f64::INFINITY, kappa, &mut rng, &mut sc) {
            Some(t) => counts[((t / exit * bins as f64) as usize).min(bins - 1)] += 1.0,
            None => counts[bins] += 1.0,
        }
    }
    let cdf = |u: f64| 1.0 - (-kappa * exit * u).exp();
    let mut e: Vec<f64> = (0..bins)
        .map(|b| n as f64 * (cdf((b + 1) as f64 / bins as f64) - cdf(b as f64 / bins as f64)))
        .collect();
    e.push(n as f64 * (-kappa * exit).exp());
    let x2: f64 = counts
        .iter()
        .zip(&e)
        .map(|(o, e)| (o - e) * (o - e) / e)
        .sum();
    println!("safe-ball free flight: χ² = {x2:.1} (20 dof), exit {exit:.1} m");
    assert!(x2 < 45.3, "χ² = {x2}");

    for hyper in [false, true] {
        let geo_h;
        let (with, without) = if hyper {
            let mut sets = big.to_vec();
            sets.extend([
                ("cloud.hypertexture.enabled", "true"),
                ("cloud.hypertexture.depth_m", "200.0"),
                ("render.distance_field_resolution", "48"),
            ]);
            geo_h = CloudGeometry::build(&sphere(&sets)).unwrap();
            (Tracker::with_safe_grid(&geo_h), Tracker::new(&geo_h))
        } else {
            (Tracker::with_safe_grid(&geo), Tracker::new(&geo))
        };
        // the ball's part exp(−κ r) below 0.1: the roulette plays
        let kappa = 0.015;
        for dir in [d, -d, DVec3::X] {
            let m = 40_000;
            let (mut a, mut a2, mut b, mut b2) = (0.0, 0.0, 0.0, 0.0);
            for _ in 0..m {
                let x = with.transmittance(o, dir, f64::INFINITY, kappa, &mut rng, &mut sc);
                let y = without.transmittance(o, dir, f64::INFINITY, kappa, &mut rng, &mut sc);
                a += x;
                a2 += x * x;
                b += y;
                b2 += y * y;
            }
            let mf = m as f64;
            let (ma, mb) = (a / mf, b / mf);
            let se = ((a2 / mf - ma * ma).max(0.0) / mf + (b2 / mf - mb * mb).max(0.0) / mf).sqrt();
            println!("hyper {hyper} {dir}: with the grid {ma:.5}, without {mb:.5} ± {se:.1e}");
            assert!(
                (ma - mb).abs() <= 4.0 * se + 1e-12,
                "hyper {hyper} {dir}: {ma} vs {mb}"
            );
            assert!(ma > 0.0);
            // the three-channel estimate, channel by channel
            let k3 = [kappa, 0.9 * kappa, 0.8 * kappa];
            let mut s3 = [[0f64; 4]; 3];
            for _ in 0..m {
                let x = with.transmittance_rgb(o, dir, f64::INFINITY, k3, &mut rng, &mut sc);
                let y = without.transmittance_rgb(o, dir, f64::INFINITY, k3, &mut rng, &mut sc);
                for ch in 0..3 {
                    s3[ch][0] += x[ch];
                    s3[ch][1] += x[ch] * x[ch];
                    s3[ch][2] += y[ch];
                    s3[ch][3] += y[ch] * y[ch];
                }
            }
            for (ch, v) in s3.iter().enumerate() {
                let (ma, mb) = (v[0] / mf, v[2] / mf);
                let se = ((v[1] / mf - ma * ma).max(0.0) / mf
                    + (v[3] / mf - mb * mb).max(0.0) / mf)
                    .sqrt();
                assert!(
                    (ma - mb).abs() <= 4.0 * se + 1e-12,
                    "hyper {hyper} {dir} channel {ch}: {ma} vs {mb} ± {se}"
                );
            }
        }
    }
}

/// The reference's tracker with the crossing grid (safe balls and the
/// grid's lazy walk, with the roulette piece by piece) against the tracker that queries the
/// mesh's crossings for every ray, on the shipped cumulus's mesh (turrets:
/// rays that leave and enter again) from points anywhere in its bounds,
/// inside, outside and near the surface, in random directions: for each of
/// 24 rays the free flight's escape share and mean collision depth, and
/// the transmittance's mean (exact without the grid), within 4 standard
/// errors.
#[test]
fn crossing_grid_keeps_the_free_flight_law_and_the_transmittance() {
    let text = std::fs::read_to_string("scenes/cumulus.toml").unwrap();
    let s = scene(&text, &[("cloud.hypertexture.enabled", "false")]);
    let geo = CloudGeometry::build(&s).unwrap();
    // the cumulus is below the triangle count where the reference's tracker
    // takes the grid: forced on
    let with = Tracker::with_safe_grid(&geo).with_crossing_grid(true);
    let without = Tracker::new(&geo);
    let (lo, hi) = geo.bounds();
    let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
    let mut rng = Rng::new(11);
    let mut sc = Scratch::default();
    let kappa = 0.01;
    let (mut tested_inside, mut tested_outside) = (0, 0);
    for k in 0..24 {
        let o = lo + (hi - lo) * DVec3::new(rng.f64(), rng.f64(), rng.f64());
        let z = 2.0 * rng.f64() - 1.0;
        let phi = std::f64::consts::TAU * rng.f64();
        let sz = (1.0 - z * z).sqrt();
        let d = DVec3::new(sz * phi.cos(), sz * phi.sin(), z);
        if geo.bvh().contains(o.as_vec3()) {
            tested_inside += 1;
        } else {
            tested_outside += 1;
        }
        let n = 20_000;
        // free flights: [escapes, Σ t, Σ t²] of the collisions
        let mut f = [[0f64; 3]; 2];
        for (i, tk) in [&with, &without].iter().enumerate() {
            for _ in 0..n {
                match tk.free_flight(o, d, f64::INFINITY, kappa, &mut rng, &mut sc) {
                    Some(t) => {
                        f[i][1] += t;
                        f[i][2] += t * t;
                    }
                    None => f[i][0] += 1.0,
                }
            }
        }
        let nf = n as f64;
        let (pa, pb) = (f[0][0] / nf, f[1][0] / nf);
        let se = ((pa * (1.0 - pa) + pb * (1.0 - pb)) / nf).sqrt();
        assert!(
            (pa - pb).abs() <= 4.0 * se + 1e-9,
            "ray {k}: escapes {pa} vs {pb}"
        );
        let (ca, cb) = (nf - f[0][0], nf - f[1][0]);
        if ca > 100.0 && cb > 100.0 {
            let (ma, mb) = (f[0][1] / ca, f[1][1] / cb);
            let va = f[0][2] / ca - ma * ma;
            let vb = f[1][2] / cb - mb * mb;
            let se = (va / ca + vb / cb).sqrt();
            assert!(
                (ma - mb).abs() <= 4.0 * se,
                "ray {k}: mean depth {ma} vs {mb} ± {se}"
            );
        }
        // transmittance: exact without the grid
        let exact = without.transmittance(o, d, f64::INFINITY, kappa, &mut rng, &mut sc);
        let (mut a, mut a2) = (0.0, 0.0);
        for _ in 0..n {
            let x = with.transmittance(o, d, f64::INFINITY, kappa, &mut rng, &mut sc);
            a += x;
            a2 += x * x;
        }
        let m = a / nf;
        // the sample's standard error, or at least the roulette's own (a
        // survivor carries about 0.1: variance ≈ 0.1 T), for the faint rays
        // that no sample survives
        let se = ((a2 / nf - m * m).max(0.1 * exact - exact * exact).max(0.0) / nf).sqrt();
        assert!(
            (m - exact).abs() <= 4.0 * se + 1e-12,
            "ray {k}: T {m} vs {exact} ± {se}"
        );
    }
    assert!(
        tested_inside >= 4 && tested_outside >= 4,
        "{tested_inside} {tested_outside}"
    );
}

/// A walk from a collision point may start in the inside state
/// (`Scratch::set_origin_inside`): on the side-lit sphere's mesh (20 480
/// triangles, the crossing grid on) free flights and shadow rays from
/// collision points give the same bits with the hint as with the inside
/// test, and the hint is really used: from a point outside, pointed away
/// from the mesh, it makes the ray collide where it escapes.
#[test]
fn collision_points_start_their_walks_inside_with_the_same_results() {
    let text = std::fs::read_to_string("scenes/sphere.toml").unwrap();
    let s = scene(&text, &[]);
    let geo = CloudGeometry::build(&s).unwrap();
    assert!(geo.bvh().triangle_count() >= cloudref::reference::GRID_MIN_TRIANGLES);
    let tk = Tracker::with_safe_grid(&geo);
    let (lo, hi) = geo.bounds();
    let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
    let (c, r) = ((lo + hi) * 0.5, (hi.x - lo.x) * 0.5);
    let kappa = geo.extinction() as f64;
    let mut rng = Rng::new(5);
    let mut sc = Scratch::default();
    let unit = |rng: &mut Rng| {
        let z = 2.0 * rng.f64() - 1.0;
        let phi = std::f64::consts::TAU * rng.f64();
        let sz = (1.0 - z * z).sqrt();
        DVec3::new(sz * phi.cos(), sz * phi.sin(), z)
    };
    let mut points = 0;
    while points < 2000 {
        // a collision point: a flight from outside toward the sphere
        let o = c + unit(&mut rng) * (2.0 * r);
        let d = (c + unit(&mut rng) * (0.9 * r) - o).normalize();
        sc.set_origin_inside(false);
        let Some(t) = tk.free_flight(o, d, f64::INFINITY, kappa, &mut rng, &mut sc) else {
            continue;
        };
        points += 1;
        let x = o + d * t;
        let dir = unit(&mut rng);
        let mut results = Vec::new();
        for hint in [false, true] {
            let mut g = rng.clone();
            sc.set_origin_inside(hint);
            let f = tk.free_flight(x, dir, f64::INFINITY, kappa, &mut g, &mut sc);
            let tr = tk.transmittance(x, dir, f64::INFINITY, kappa, &mut g, &mut sc);
            results.push((f.map(f64::to_bits), tr.to_bits()));
        }
        assert_eq!(
            results[0], results[1],
            "collision point {x:?}, direction {dir:?}"
        );
        rng.f64();
    }
    // outside the sphere, in a corner of its grid's box, pointed away from
    // it: without the hint every flight escapes; with it the ray reads as
    // inside up to the box's edge (≈ 90 m, 4 optical depths) and collides
    let o = c + DVec3::splat(0.9 * r);
    let away = DVec3::ONE.normalize();
    let mut collide = [0; 2];
    for (i, hint) in [false, true].into_iter().enumerate() {
        for _ in 0..20 {
            sc.set_origin_inside(hint);
            let f = tk.free_flight(o, away, f64::INFINITY, kappa, &mut rng, &mut sc);
            collide[i] += f.is_some() as usize;
        }
    }
    assert!(
        collide[0] == 0 && collide[1] >= 15,
        "collisions without / with the hint: {collide:?}"
    );
}
