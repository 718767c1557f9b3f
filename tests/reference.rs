//! Reference path tracer: furnace, slab against the slab simulator per order
//! group (z-test), χ² of the samplers, full vs truncated Mie, determinism.
//! `cargo test --release --test suite -- --nocapture reference:: --skip physics_reference` prints the numbers;
//! the thorough variants: `cargo test --release --test suite -- --ignored reference:: --skip physics_reference`.

use std::sync::Arc;

use cloudref::film::{variance_layer_name, Film};
use cloudref::geometry::CloudGeometry;
use cloudref::optics::{HenyeyGreenstein, PhaseFunction};
use cloudref::reference::path::scatter_direction;
use cloudref::reference::{
    group_layer_name, render_reference_with, Media, ReferenceSettings, Scratch, Stop, Tracker,
    DIRECT_LAYER,
};
use cloudref::rng::Rng;
use cloudref::scene::Scene;
use cloudref::transport::{simulate_view, Medium, ViewConfig, ViewOptions, ViewRequest, N_GROUPS};
use glam::DVec3;

fn scene(text: &str, sets: &[(&str, &str)]) -> Scene {
    Scene::from_toml_str_with_overrides(text, "test.toml", sets).unwrap()
}

/// A small sphere with sun, sky and ground light (also used by
/// `reference_walks`).
pub(crate) const SPHERE: &str = r#"
[camera]
position = [0.0, 1500.0, -400.0]
look_at = [0.0, 1500.0, 0.0]
fov_deg = 40.0
width = 6
height = 5
[sun]
direction = [1.0, -0.3, 0.2]
[sky]
enabled = true
[ground_light]
enabled = true
[atmosphere]
aerial_perspective = false
[cloud]
shape = "sphere"
[cloud.sphere]
center = [0.0, 1500.0, 0.0]
radius = 100.0
subdivisions = 2
"#;

fn hg(g: f64) -> Arc<dyn PhaseFunction> {
    Arc::new(HenyeyGreenstein::new(g).unwrap())
}

fn layer_px(f: &Film, name: &str, x: usize, y: usize, c: usize) -> f64 {
    f.layer_by_name(name).unwrap().get(x, y, c) as f64
}

/// A conservative cloud under a uniform environment of radiance 1 and no
/// other light: every walk escapes with throughput 1, so every pixel is 1
/// exactly (zero variance), with and without the hypertexture, full or
/// truncated optics alike.
#[test]
fn furnace_gives_the_environment_radiance() {
    for ht in ["false", "true"] {
        let s = scene(
            SPHERE,
            &[
                ("sun.irradiance", "[0.0, 0.0, 0.0]"),
                ("sky.enabled", "false"),
                ("ground_light.enabled", "false"),
                ("cloud.hypertexture.enabled", ht),
                ("cloud.hypertexture.depth_m", "30.0"),
                ("render.distance_field_resolution", "24"),
            ],
        );
        let geo = CloudGeometry::build(&s).unwrap();
        let media = Media::uniform(hg(0.85), geo.extinction() as f64).unwrap();
        let set = ReferenceSettings {
            stop: Stop::Spp(8),
            environment: Some([1.0, 0.5, 0.25]),
            jitter: true,
            ..Default::default()
        };
        let out = render_reference_with(&s, &geo, &media, &set).unwrap();
        let main = out.film.layer_by_name("").unwrap();
        let var = out.film.layer_by_name("var").unwrap();
        let mut hits = 0;
        for y in 0..5 {
            for x in 0..6 {
                for (c, e) in [1.0f32, 0.5, 0.25].iter().enumerate() {
                    let v = main.get(x, y, c);
                    assert!((v - e).abs() < 1e-6 * e, "ht={ht} ({x},{y}) c{c}: {v}");
                    assert!(var.get(x, y, c) < 1e-12);
                }
                if main.get(x, y, 3) > 0.5 {
                    hits += 1;
                }
            }
        }
        // the sphere fills the middle of the image; scattered light is in the groups
        assert!(hits >= 4, "ht={ht}: {hits} opaque pixels");
        // a corner pixel misses the sphere: all order 0; the centre is mostly scattered light
        let d = out.film.layer_by_name(DIRECT_LAYER).unwrap();
        assert_eq!(d.get(0, 0, 0), 1.0);
        assert!(
            d.get(3, 2, 0) < 0.5,
            "ht={ht}: direct at the centre {}",
            d.get(3, 2, 0)
        );
    }
}

/// A wide box slab seen from above against `transport::simulate_view` at
/// d = 0 for the same HG medium, sun and view: every order group and the
/// total agree by a z-test (|z| < 4 with both standard errors).
#[test]
fn slab_matches_the_slab_simulator_per_group() {
    slab_case(0.5, 2.0, 60.0, 30.0, 12_000, 1 << 15);
}

/// Thicker slab, more samples (run with --ignored).
#[test]
#[ignore]
fn slab_matches_the_slab_simulator_thorough() {
    slab_case(0.85, 8.0, 45.0, 40.0, 200_000, 1 << 18);
}

fn slab_case(g: f64, tau: f64, sun_zenith_deg: f64, view_zenith_deg: f64, spp: u64, paths: u64) {
    let kappa = cloudref::scene::Droplets::default().extinction() as f64;
    let t_m = tau / kappa;
    let (vz, sz) = (view_zenith_deg.to_radians(), sun_zenith_deg.to_radians());
    // slab top y = 1000 + t_m; the pixel's ray hits the top at the origin
    let top = 1000.0 + t_m;
    let dist = 2000.0;
    // eye on the sun's side (ψ_V = 0): the sun toward +z, the eye at +z too
    let eye = [0.0, top + dist * vz.cos(), dist * vz.sin()];
    let to_sun = [0.0, sz.cos(), sz.sin()];
    let text = format!(
        r#"
[camera]
position = [{}, {}, {}]
look_at = [0.0, {top}, 0.0]
fov_deg = 0.5
width = 1
height = 1
[sun]
direction = [{}, {}, {}]
[sky]
enabled = false
[ground_light]
enabled = false
[atmosphere]
aerial_perspective = false
[cloud]
shape = "box"
[cloud.box]
min = [-30000.0, 1000.0, -30000.0]
max = [30000.0, {top}, 30000.0]
"#,
        eye[0], eye[1], eye[2], -to_sun[0], -to_sun[1], -to_sun[2]
    );
    let s = scene(&text, &[]);
    let geo = CloudGeometry::build(&s).unwrap();
    let media = Media::uniform(hg(g), geo.extinction() as f64).unwrap();
    let set = ReferenceSettings {
        stop: Stop::Spp(spp),
        seed: 3,
        ..Default::default()
    };
    let out = render_reference_with(&s, &geo, &media, &set).unwrap();
    let sim = simulate_view(
        &Medium::henyey_greenstein(g).unwrap(),
        &ViewRequest {
            tau: geo.extinction() as f64 * t_m,
            depth: 0.0,
            mu_v: vz.cos(),
            configs: vec![ViewConfig {
                psi: 0.0,
                mu_l: sz.cos(),
            }],
        },
        &ViewOptions {
            max_paths: paths,
            min_paths: paths,
            target_rel_ci: 1e-9,
            seed: 5,
            stream: 0,
        },
    )
    .unwrap();
    // order 1 in closed form: T₁ = p(cos θ)(1 − e^{−aL})/a, a = 1 + μ_V/μ_L, L = τ/μ_V
    let (mv, ml) = (vz.cos(), sz.cos());
    let cos_t = -(sz.cos() * vz.cos() + sz.sin() * vz.sin());
    let a_ = 1.0 + mv / ml;
    let t1 = HenyeyGreenstein::new(g).unwrap().eval(cos_t) * (1.0 - (-a_ * tau / mv).exp()) / a_;
    let r1 = layer_px(&out.film, &group_layer_name(0), 0, 0, 1);
    let z1 = (r1 - t1) / layer_px(&out.film, "group.1.var", 0, 0, 1).sqrt();
    println!("order 1: reference {r1:.6e}, closed form {t1:.6e}: z = {z1:+.2}");
    assert!(z1.abs() < 4.0, "order 1 z = {z1}");
    let mut total = (0.0, 0.0);
    for gi in 0..N_GROUPS {
        let name = group_layer_name(gi);
        let a = layer_px(&out.film, &name, 0, 0, 1);
        let va = layer_px(&out.film, &variance_layer_name(&name), 0, 0, 1);
        let e = &sim.groups[0][gi];
        let z = (a - e.t) / (va + e.t_se * e.t_se).sqrt().max(1e-30);
        println!(
            "group {name:10} reference {a:.6e} ± {:.1e}   simulator {:.6e} ± {:.1e}   z = {z:+.2}",
            va.sqrt(),
            e.t,
            e.t_se
        );
        if e.t > 1e-6 {
            assert!(z.abs() < 4.0, "{name}: z = {z}");
        }
        total.0 += a;
        total.1 += va;
    }
    let e = &sim.total[0];
    let z = (total.0 - e.t) / (total.1 + e.t_se * e.t_se).sqrt();
    println!("total {:.6e} vs {:.6e}: z = {z:+.2}", total.0, e.t);
    assert!(z.abs() < 4.0);
    // R, G, B identical (one walk), direct layer empty (no ground)
    assert_eq!(
        layer_px(&out.film, "", 0, 0, 0),
        layer_px(&out.film, "", 0, 0, 2)
    );
    assert_eq!(layer_px(&out.film, DIRECT_LAYER, 0, 0, 0), 0.0);
    // ≥ 4 se resolution of the total: the test can fail
    let rel = total.1.sqrt() / total.0;
    println!("relative se of the total {rel:.2e}");
    assert!(rel < 0.02);
}

fn chi2(counts: &[f64], expected: &[f64]) -> f64 {
    counts
        .iter()
        .zip(expected)
        .map(|(c, e)| (c - e) * (c - e) / e)
        .sum()
}

/// Free-flight distances through a homogeneous box (from outside, along a
/// slanted ray): the distance past the entry point is Exp(κ) truncated at the
/// chord, χ² over 20 bins + the pass-through bin. With the hypertexture on,
/// the pass-through fraction equals the mean ratio-tracking transmittance.
#[test]
fn free_flight_is_exponential_chi2() {
    let text = r#"
[cloud]
shape = "box"
[cloud.box]
min = [-100.0, 0.0, -100.0]
max = [100.0, 50.0, 100.0]
"#;
    let s = scene(text, &[]);
    let geo = CloudGeometry::build(&s).unwrap();
    let tr = Tracker::new(&geo);
    let kappa = 0.05;
    let d = DVec3::new(0.3, -1.0, 0.1).normalize();
    let o = DVec3::new(-10.0, 80.0, 5.0);
    let t_in = 30.0 / -d.y; // enters the top y = 50
    let chord = 50.0 / -d.y;
    let mut sc = Scratch::default();
    let mut rng = Rng::new(17);
    let bins = 20;
    let n = 200_000;
    let mut counts = vec![0f64; bins + 1];
    for _ in 0..n {
        match tr.free_flight(o, d, f64::INFINITY, kappa, &mut rng, &mut sc) {
            Some(t) => {
                let u = (t - t_in) / chord;
                assert!((-1e-4..=1.0 + 1e-4).contains(&u), "{t}");
                counts[((u * bins as f64) as usize).min(bins - 1)] += 1.0;
            }
            None => counts[bins] += 1.0,
        }
    }
    let cdf = |u: f64| 1.0 - (-kappa * chord * u).exp();
    let mut e: Vec<f64> = (0..bins)
        .map(|b| n as f64 * (cdf((b + 1) as f64 / bins as f64) - cdf(b as f64 / bins as f64)))
        .collect();
    e.push(n as f64 * (-kappa * chord).exp());
    let x = chi2(&counts, &e);
    println!("free flight χ² = {x:.1} (20 dof)");
    assert!(x < 45.3, "χ² = {x}"); // P = 0.001 at 20 dof
                                   // transmittance is exact for the homogeneous box
    let t = tr.transmittance(o, d, f64::INFINITY, kappa, &mut rng, &mut sc);
    assert!((t - (-kappa * chord).exp()).abs() < 1e-5);

    // hypertexture: P(pass) = E[ratio-tracking transmittance]
    let s = scene(
        text,
        &[
            ("cloud.hypertexture.enabled", "true"),
            ("cloud.hypertexture.depth_m", "20.0"),
            ("render.distance_field_resolution", "32"),
        ],
    );
    let geo = CloudGeometry::build(&s).unwrap();
    let tr = Tracker::new(&geo);
    let n = 100_000;
    let (mut pass, mut ts, mut ts2) = (0.0, 0.0, 0.0);
    for _ in 0..n {
        if tr
            .free_flight(o, d, f64::INFINITY, kappa, &mut rng, &mut sc)
            .is_none()
        {
            pass += 1.0;
        }
        let t = tr.transmittance(o, d, f64::INFINITY, kappa, &mut rng, &mut sc);
        ts += t;
        ts2 += t * t;
    }
    let (p, m) = (pass / n as f64, ts / n as f64);
    let se = (p * (1.0 - p) / n as f64 + (ts2 / n as f64 - m * m) / n as f64).sqrt();
    println!("hypertexture: P(pass) = {p:.5}, mean T = {m:.5} ± {se:.1e}");
    assert!((p - m).abs() < 4.0 * se);
    assert!(
        p > (-kappa * chord).exp() + 10.0 * se,
        "the layer is thinner than the core"
    );
}

/// Direction construction: cos θ = 1 is forward; the angle to the old
/// direction has the phase function's distribution and the azimuth is
/// uniform (χ², 20 bins each).
#[test]
fn scatter_direction_chi2() {
    let v = DVec3::new(0.2, -0.9, 0.4).normalize();
    assert!((scatter_direction(v, 1.0, 1.3) - v).length() < 1e-12);
    assert!((scatter_direction(v, -1.0, 0.3) + v).length() < 1e-12);
    let p = HenyeyGreenstein::new(0.7).unwrap();
    let mut rng = Rng::new(4);
    let (bins, n) = (20usize, 200_000);
    let mut cb = vec![0f64; bins];
    let mut ab = vec![0f64; bins];
    // a fixed reference axis perpendicular to v for the azimuth
    let a1 = v.cross(DVec3::X).normalize();
    let a2 = v.cross(a1);
    for _ in 0..n {
        let c = p.sample_cos(rng.f64());
        let w = scatter_direction(v, c, std::f64::consts::TAU * rng.f64());
        assert!((w.length() - 1.0).abs() < 1e-12);
        let mu = w.dot(v).clamp(-1.0, 1.0);
        cb[(((mu + 1.0) / 2.0 * bins as f64) as usize).min(bins - 1)] += 1.0;
        let phi = w.dot(a2).atan2(w.dot(a1)) + std::f64::consts::PI;
        ab[((phi / std::f64::consts::TAU * bins as f64) as usize).min(bins - 1)] += 1.0;
    }
    let g: f64 = 0.7;
    let cdf = |mu: f64| {
        (1.0 - g * g) / (2.0 * g) * ((1.0 + g * g - 2.0 * g * mu).powf(-0.5) - 1.0 / (1.0 + g))
    };
    let ec: Vec<f64> = (0..bins)
        .map(|b| {
            let a = -1.0 + 2.0 * b as f64 / bins as f64;
            n as f64 * (cdf(a + 2.0 / bins as f64) - cdf(a))
        })
        .collect();
    let ea = vec![n as f64 / bins as f64; bins];
    let (xc, xa) = (chi2(&cb, &ec), chi2(&ab, &ea));
    println!("cos θ χ² = {xc:.1}, azimuth χ² = {xa:.1} (19 dof)");
    assert!(xc < 43.8 && xa < 43.8);
}

fn films_equal(a: &Film, b: &Film) -> bool {
    a.layers().len() == b.layers().len()
        && a.layers().iter().zip(b.layers()).all(|(x, y)| {
            x.name() == y.name()
                && x.data()
                    .iter()
                    .zip(y.data())
                    .all(|(p, q)| p.to_bits() == q.to_bits())
        })
}

/// Same bits on 1 and 2 threads (sun, sky, ground light, ground plane,
/// hypertexture, jitter); main = direct + Σ groups.
#[test]
fn deterministic_for_any_thread_count_and_layers_add_up() {
    let s = scene(
        SPHERE,
        &[
            ("ground.enabled", "true"),
            ("ground.height", "1450.0"),
            ("camera.position", "[0.0, 1560.0, -400.0]"),
            ("camera.look_at", "[0.0, 1480.0, 0.0]"),
            ("cloud.hypertexture.enabled", "true"),
            ("cloud.hypertexture.depth_m", "30.0"),
            ("render.distance_field_resolution", "24"),
        ],
    );
    let geo = CloudGeometry::build(&s).unwrap();
    let media = Media::uniform(hg(0.8), geo.extinction() as f64).unwrap();
    let set = ReferenceSettings {
        stop: Stop::Spp(6),
        jitter: true,
        ..Default::default()
    };
    let run = |t: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap()
            .install(|| render_reference_with(&s, &geo, &media, &set).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert!(films_equal(&a.film, &b.film));
    let f = &a.film;
    let mut direct_seen = false;
    for y in 0..5 {
        for x in 0..6 {
            for c in 0..3 {
                let main = layer_px(f, "", x, y, c);
                let mut sum = layer_px(f, DIRECT_LAYER, x, y, c);
                direct_seen |= sum > 0.0;
                for g in 0..N_GROUPS {
                    sum += layer_px(f, &group_layer_name(g), x, y, c);
                }
                assert!(
                    (main - sum).abs() <= 1e-5 * main.max(1e-6),
                    "{main} vs {sum}"
                );
                assert!(main.is_finite() && main >= 0.0);
            }
        }
    }
    assert!(direct_seen, "the ground is seen in the lower pixels");
    // a different seed gives different bits
    let c = render_reference_with(
        &s,
        &geo,
        &media,
        &ReferenceSettings {
            seed: 2,
            ..set.clone()
        },
    )
    .unwrap();
    assert!(!films_equal(&a.film, &c.film));
}

/// Full Mie (κ) and 5°-truncated Mie (κ(1 − f)) RGB media give the same
/// image within noise (per-pixel z over all pixel-channels, and the image
/// mean), the truncated walks being shorter.
#[test]
fn full_and_truncated_mie_agree() {
    mie_case(32, 8, 6);
}

#[test]
#[ignore]
fn full_and_truncated_mie_agree_thorough() {
    mie_case(512, 16, 12);
}

fn mie_case(spp: u64, w: u32, h: u32) {
    let (ws, hs) = (w.to_string(), h.to_string());
    let s = scene(
        SPHERE,
        &[
            ("camera.width", &ws),
            ("camera.height", &hs),
            ("ground_light.enabled", "false"),
        ],
    );
    let geo = CloudGeometry::build(&s).unwrap();
    let optics = cloudref::optics::poly::water_cloud_spectrum(
        &cloudref::optics::Dsd::default(),
        &cloudref::optics::poly::DEFAULT_RGB_NM,
        0.0,
        &cloudref::optics::Settings::default(),
        &cloudref::progress::Progress::hidden(),
    )
    .unwrap();
    let k = geo.extinction() as f64;
    let full = Media::from_optics(&optics, k, false).unwrap();
    let trunc = Media::from_optics(&optics, k, true).unwrap();
    assert!(trunc.media[1].extinction < 0.7 * k && trunc.media[1].truncation > 0.3);
    let set = ReferenceSettings {
        stop: Stop::Spp(spp),
        ..Default::default()
    };
    let a = render_reference_with(&s, &geo, &full, &set).unwrap().film;
    let b = render_reference_with(&s, &geo, &trunc, &set).unwrap().film;
    let (ma, va) = (
        a.layer_by_name("").unwrap(),
        a.layer_by_name("var").unwrap(),
    );
    let (mb, vb) = (
        b.layer_by_name("").unwrap(),
        b.layer_by_name("var").unwrap(),
    );
    let (mut n, mut bad, mut sa, mut sb, mut sv) = (0, 0, 0.0, 0.0, 0.0);
    for y in 0..h as usize {
        for x in 0..w as usize {
            for c in 0..3 {
                let v = (va.get(x, y, c) + vb.get(x, y, c)) as f64;
                let (p, q) = (ma.get(x, y, c) as f64, mb.get(x, y, c) as f64);
                sa += p;
                sb += q;
                sv += v;
                if v > 0.0 {
                    n += 1;
                    if ((p - q) / v.sqrt()).abs() > 4.0 {
                        bad += 1;
                    }
                }
            }
        }
    }
    let z = (sa - sb) / sv.sqrt();
    println!(
        "full Σ {sa:.5} vs truncated Σ {sb:.5}: z = {z:+.2}; {bad} of {n} pixel-channels |z| > 4"
    );
    assert!(n > 20);
    assert!(bad * 50 <= n, "{bad} of {n}");
    assert!(z.abs() < 4.0, "image sums differ: z = {z}");
}

/// Bad settings are errors naming the flag.
#[test]
fn bad_settings_are_errors() {
    let s = scene(SPHERE, &[]);
    let geo = CloudGeometry::build(&s).unwrap();
    let media = Media::uniform(hg(0.5), 0.05).unwrap();
    for stop in [
        Stop::Spp(1),
        Stop::TimeS(-1.0),
        Stop::TargetRelErr(f64::NAN),
    ] {
        let e = render_reference_with(
            &s,
            &geo,
            &media,
            &ReferenceSettings {
                stop,
                ..Default::default()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("--"), "{e}");
    }
    assert!(Media::uniform(hg(0.5), 0.0).is_err());
}

#[test]
fn shipped_mie_phases_are_exactly_the_computed_ones() {
    // ~2 s of CPU: the guard that keeps data/phase-mie-default.cpm in step
    // with the optics code (regenerate with the command in mie_phases' docs).
    use cloudref::reference::mie_phases::{self, MieHeader};
    use cloudref::render::phase_cache::PhaseSource;
    let d = cloudref::scene::Droplets::default();
    let (shipped, src) = mie_phases::full_phases(&d, None).unwrap();
    assert!(
        matches!(src, PhaseSource::Embedded(_)),
        "the default droplets read the embedded file"
    );
    let fresh = mie_phases::compute(&d).unwrap();
    assert!(
        shipped == fresh,
        "every field of every channel, bit for bit"
    );
    // the parts round-trip: the file is what this build writes
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(root.join(mie_phases::DEFAULT_MIE_PHASES)).unwrap();
    let header = MieHeader::for_droplets(&d, &fresh);
    assert_eq!(mie_phases::to_bytes(&header, &fresh).unwrap(), bytes);
    // Other droplets are computed, not read.
    let mut other = d.clone();
    other.r_e_um = 6.5;
    assert!(!header.matches(&other) && header.matches(&d));
}

#[test]
fn corrupt_mie_phase_file_is_a_clear_error() {
    use cloudref::reference::mie_phases;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("cloudref-mie-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.cpm");
    let good = std::fs::read(root.join(mie_phases::DEFAULT_MIE_PHASES)).unwrap();
    let d = cloudref::scene::Droplets::default();
    let err = |b: &[u8]| {
        std::fs::write(&p, b).unwrap();
        mie_phases::full_phases(&d, Some(&p))
            .unwrap_err()
            .to_string()
    };
    let mut flipped = good.clone();
    let n = flipped.len();
    flipped[n / 2] ^= 0x40;
    let e = err(&flipped);
    assert!(e.contains("bad.cpm") && e.contains("checksum"), "{e}");
    let e = err(&good[..20]);
    assert!(e.contains("bad.cpm") && e.contains("magic"), "{e}");
    let e = err(b"CLDRLUT\0 not this kind of file");
    assert!(e.contains("magic"), "{e}");
    // a body that passes the checksum but not the table's checks: the CDF
    // of the first channel no longer ends at 1 (re-hashed)
    let h = u32::from_le_bytes(good[12..16].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&good[16..16 + h]).unwrap();
    let k = header["nodes"][0].as_u64().unwrap() as usize;
    let mut bad = good[..n - 8].to_vec();
    let last_cdf = 16 + h + 8 * (3 * k - 1);
    bad[last_cdf..last_cdf + 8].copy_from_slice(&0.5f64.to_le_bytes());
    let sum = cloudref::util::checksum::fnv1a64(&bad);
    bad.extend_from_slice(&sum.to_le_bytes());
    let e = err(&bad);
    assert!(e.contains("bad.cpm") && e.contains("CDF"), "{e}");
    // node counts that do not fit the body (absurd ones included): a size error
    let (mut header, phases) = mie_phases::from_bytes(&good, &p).unwrap();
    for nodes in [
        [usize::MAX / 2; 3],
        [header.nodes[0] + 1, header.nodes[1], header.nodes[2]],
    ] {
        header.nodes = nodes;
        let e = err(&mie_phases::to_bytes(&header, &phases).unwrap());
        assert!(e.contains("bad.cpm") && e.contains("size"), "{e}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cli_write_mie_phases_reproduces_the_shipped_file_byte_for_byte() {
    use cloudref::reference::mie_phases;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = crate::cli_util::assert_writes_the_shipped_file(
        &["reference", "scenes/cumulus.toml"],
        "--write-mie-phases",
        "mie_phases",
        "x.cpm",
        mie_phases::DEFAULT_MIE_PHASES,
    );
    // a name that announces another format is refused before any work
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cloudref"))
        .current_dir(root)
        .args(["reference", "scenes/cumulus.toml", "--write-mie-phases"])
        .arg(dir.join("y.exr"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--write-mie-phases"));
    assert!(!dir.join("y.exr").exists());
    std::fs::remove_dir_all(&dir).ok();
}
