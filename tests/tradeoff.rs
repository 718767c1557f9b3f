//! `cloudref tradeoff` on a tiny sphere (16×12) against a
//! 64-spp truncated-Mie reference: one row per configuration, repeated
//! configurations share one measurement, the Monte-Carlo rows' error falls
//! with spp as the variance predicts, single scattering alone misses most of
//! the light, the metrics are exact on known differences, the Pareto marks
//! are the non-dominated rows; bad input exits 2 and writes nothing.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use cloudref::reference::{render_reference, ReferenceSettings, Stop};
use cloudref::scene::Scene;
use cloudref::validate::tradeoff::{
    errors, mark_pareto, to_csv, tradeoff, write_tradeoff, ReferenceImage, TradeoffOutput,
    TradeoffRow, TradeoffSettings,
};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cloudref-trade-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn sphere() -> PathBuf {
    root().join("scenes/sphere.toml")
}

fn overrides() -> Vec<(String, String)> {
    [
        ("camera.width", "16"),
        ("camera.height", "12"),
        ("render.lightmap_resolution", "128"),
        // a sky light, so that the order1_lights knob has a choice
        ("sky.enabled", "true"),
    ]
    .iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect()
}

/// 64-spp truncated reference of the sphere, seed 1, written once.
fn reference() -> &'static PathBuf {
    static R: OnceLock<PathBuf> = OnceLock::new();
    R.get_or_init(|| {
        let sets = overrides();
        let refs: Vec<(&str, &str)> = sets.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
        let scene = Scene::load_with_overrides(sphere(), &refs).unwrap();
        let out = render_reference(
            &scene,
            &ReferenceSettings {
                stop: Stop::Spp(64),
                truncated: true,
                ..Default::default()
            },
        )
        .unwrap();
        let dir = tmp("ref");
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("ref.exr");
        cloudref::film::write_exr(&p, &out.film).unwrap();
        p
    })
}

fn settings() -> TradeoffSettings {
    TradeoffSettings {
        iterations: vec![1, 10],
        diffuse_iterations: vec![1, 10],
        ms_stride: vec![1, 2],
        march_steps: vec![4],
        lightmap_resolution: vec![64],
        diffuse_lightmap_resolution: vec![64, 128],
        transport: true,
        groups: true,
        reference_spp: vec![2, 8, 32],
        ..Default::default()
    }
}

fn sweep() -> &'static TradeoffOutput {
    static S: OnceLock<TradeoffOutput> = OnceLock::new();
    S.get_or_init(|| tradeoff(&sphere(), &overrides(), reference(), &settings()).unwrap())
}

fn row<'a>(o: &'a TradeoffOutput, knob: &str, value: &str) -> &'a TradeoffRow {
    o.rows
        .iter()
        .find(|r| r.knob == knob && r.value == value)
        .unwrap_or_else(|| panic!("no row {knob}={value}"))
}

#[test]
fn one_row_per_configuration_and_shared_measurements() {
    let o = sweep();
    let expect = [
        ("collector", "baseline", "scene"),
        ("collector", "iterations", "1"),
        ("collector", "iterations", "10"),
        ("collector", "diffuse_iterations", "1"),
        ("collector", "diffuse_iterations", "10"),
        ("collector", "ms_stride", "1"),
        ("collector", "ms_stride", "2"),
        ("collector", "march_steps", "4"),
        ("collector", "lightmap_resolution", "64"),
        ("collector", "diffuse_lightmap_resolution", "64"),
        ("collector", "diffuse_lightmap_resolution", "128"),
        ("collector", "transport", "table"),
        ("collector", "transport", "fit"),
        ("collector", "groups", "on"),
        ("collector", "groups", "off"),
        ("collector", "order1", "truncated"),
        ("collector", "order1", "paper"),
        ("collector", "order1_lights", "sun"),
        ("collector", "order1_lights", "all"),
        ("collector", "model", "paper"),
        ("collector", "model", "finite"),
        ("collector", "search", "paper"),
        ("collector", "search", "anderson"),
        ("collector", "shading_depth", "1"),
        ("reference", "spp", "2"),
        ("reference", "spp", "8"),
        ("reference", "spp", "32"),
    ];
    let got: Vec<(&str, &str, &str)> = o
        .rows
        .iter()
        .map(|r| (r.method.as_str(), r.knob.as_str(), r.value.as_str()))
        .collect();
    assert_eq!(got, expect);
    assert_eq!((o.width, o.height), (16, 12));
    assert!(o.pixels > 20 && o.pixels < 16 * 12, "{}", o.pixels);
    // The scene's own values (iterations 10, table, groups on) are the
    // baseline configuration: measured once, the same numbers.
    let b = row(o, "baseline", "scene");
    for (k, v) in [
        ("iterations", "10"),
        ("diffuse_iterations", "10"),
        ("diffuse_lightmap_resolution", "128"),
        ("ms_stride", "1"),
        ("transport", "table"),
        ("groups", "on"),
        ("order1", "truncated"),
        ("order1_lights", "sun"),
        ("model", "paper"),
        ("search", "paper"),
    ] {
        let r = row(o, k, v);
        assert_eq!(
            (r.seconds, r.rel_rms, r.mean_abs, r.bias),
            (b.seconds, b.rel_rms, b.mean_abs, b.bias),
            "{k}={v}"
        );
    }
    for r in &o.rows {
        assert!(r.seconds > 0.0 && r.seconds.is_finite(), "{r:?}");
        assert!(r.rel_rms >= 0.0 && r.rel_rms.is_finite(), "{r:?}");
        assert!(r.mean_abs >= 0.0 && r.mean_abs.is_finite(), "{r:?}");
    }
    // Without a Hypertexture p is the mesh entry (ρ = 1): the cap on the
    // shading point's optical depth changes nothing.
    assert_eq!(row(o, "shading_depth", "1").rel_rms, b.rel_rms);
    // A coarser knob changes the image (the sweep really re-renders).
    assert_ne!(row(o, "iterations", "1").rel_rms, b.rel_rms);
    assert_ne!(row(o, "diffuse_iterations", "1").rel_rms, b.rel_rms);
    assert_ne!(row(o, "ms_stride", "2").rel_rms, b.rel_rms);
    assert_ne!(row(o, "lightmap_resolution", "64").rel_rms, b.rel_rms);
    // The sky's order 1 adds light; eq. 1 removes some (the truncated
    // medium's order 1 that is physical order ≥ 2).
    assert!(row(o, "order1_lights", "all").bias > b.bias);
    assert!(row(o, "order1", "paper").bias < b.bias);
    // The paper's infinite slab keeps the light a sphere loses through its
    // sides; the finite model removes most of it.
    let f = row(o, "model", "finite");
    assert!(
        b.bias > 0.3 && f.bias.abs() < 0.5 * b.bias,
        "{} vs {}",
        f.bias,
        b.bias
    );
    // CSV: a header and one line per row.
    let csv = to_csv(o);
    assert_eq!(csv.lines().count(), 1 + expect.len());
    assert!(csv
        .lines()
        .nth(1)
        .unwrap()
        .starts_with("collector,baseline,scene,"));
}

#[test]
fn monte_carlo_error_falls_with_spp_as_its_variance_predicts() {
    let o = sweep();
    let e: Vec<f64> = ["2", "8", "32"]
        .iter()
        .map(|n| row(o, "spp", n).rel_rms)
        .collect();
    assert!(e[0] > e[1] && e[1] > e[2], "{e:?}");
    // An independent N-spp estimate against the 64-spp reference:
    // E[rel_rms²] = floor² (64/N + 1). Heavy tails make few-spp estimates
    // err low, so only 32 spp is held to it (within a factor 1.6).
    assert!(o.noise_floor > 0.0);
    let predicted = o.noise_floor * (64.0f64 / 32.0 + 1.0).sqrt();
    let ratio = e[2] / predicted;
    assert!(
        ratio > 0.6 && ratio < 1.6,
        "32 spp: {} vs {predicted}",
        e[2]
    );
    // Unbiased: the image mean agrees within its noise (here < 15 %).
    assert!(
        row(o, "spp", "32").bias.abs() < 0.15,
        "{:?}",
        row(o, "spp", "32")
    );
}

#[test]
fn single_scattering_alone_misses_most_of_the_light() {
    let o = sweep();
    let on = row(o, "groups", "on");
    let off = row(o, "groups", "off");
    // A sphere of optical radius 22: most light leaving it scattered more than once.
    assert!(off.bias < -0.7, "{off:?}");
    assert!(off.rel_rms > on.rel_rms, "{off:?} vs {on:?}");
    assert!(off.mean_abs > on.mean_abs);
}

#[test]
fn metrics_are_exact_on_known_differences() {
    let r = ReferenceImage::read(reference(), 0.01).unwrap();
    let (e, m, b) = errors(&r.scattered, &r).unwrap();
    assert_eq!((e, m, b), (0.0, 0.0, 0.0));
    let mut scaled = r.scattered.clone();
    for v in scaled.data_mut() {
        *v *= 1.25;
    }
    let (e, m, b) = errors(&scaled, &r).unwrap();
    assert!((e - 0.25).abs() < 1e-6, "{e}");
    assert!((b - 0.25).abs() < 1e-6, "{b}");
    // mean |a − b| = 0.25 × mean b over the mask and channels.
    let mask = r.mask.plane(0);
    let (mut s, mut n) = (0f64, 0f64);
    for c in 0..3 {
        for (v, k) in r.scattered.plane(c).iter().zip(mask) {
            if *k > 0.5 {
                s += *v as f64;
                n += 1.0;
            }
        }
    }
    assert!(
        (m - 0.25 * s / n).abs() < 1e-6 * s / n,
        "{m} vs {}",
        0.25 * s / n
    );
    // Pixels outside the mask do not count.
    let mut outside = r.scattered.clone();
    for c in 0..3 {
        for (v, k) in outside.plane_mut(c).iter_mut().zip(mask) {
            if *k <= 0.5 {
                *v += 100.0;
            }
        }
    }
    assert_eq!(errors(&outside, &r).unwrap(), (0.0, 0.0, 0.0));
}

fn r(seconds: f64, rel_rms: f64) -> TradeoffRow {
    TradeoffRow {
        method: "collector".into(),
        knob: "x".into(),
        value: String::new(),
        config: String::new(),
        seconds,
        rel_rms,
        mean_abs: 0.0,
        bias: 0.0,
        pareto: false,
    }
}

#[test]
fn pareto_marks_exactly_the_non_dominated_rows() {
    let mut rows = vec![
        r(1.0, 0.5),
        r(2.0, 0.3),
        r(2.0, 0.4), // dominated by (2, 0.3)
        r(3.0, 0.3), // dominated by (2, 0.3)
        r(4.0, 0.1),
        r(0.5, 0.9),
        r(5.0, 0.2), // dominated by (4, 0.1)
    ];
    mark_pareto(&mut rows);
    let m: Vec<bool> = rows.iter().map(|r| r.pareto).collect();
    assert_eq!(m, vec![true, true, false, false, true, true, false]);
    // On the sweep: every row off the front is dominated by one on it.
    let o = sweep();
    for a in o.rows.iter().filter(|r| !r.pareto) {
        assert!(
            o.rows.iter().any(|b| b.pareto
                && b.seconds <= a.seconds
                && b.rel_rms <= a.rel_rms
                && (b.seconds < a.seconds || b.rel_rms < a.rel_rms)),
            "{a:?}"
        );
    }
}

#[test]
fn files_are_written() {
    let dir = tmp("files");
    let w = write_tradeoff(&dir, sweep()).unwrap();
    assert_eq!(w.len(), 3);
    let csv = std::fs::read_to_string(dir.join("tradeoff.csv")).unwrap();
    assert_eq!(csv, to_csv(sweep()));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("tradeoff.json")).unwrap()).unwrap();
    assert_eq!(j["rows"].as_array().unwrap().len(), sweep().rows.len());
    assert!(std::fs::metadata(dir.join("tradeoff.png")).unwrap().len() > 1000);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mismatched_reference_and_shared_seed_are_errors() {
    let mut small = overrides();
    small[0].1 = "8".into();
    let e = tradeoff(&sphere(), &small, reference(), &settings())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("size") && e.contains("16x12"), "{e}");
    let s = TradeoffSettings {
        reference_seed: Some(1),
        ..settings()
    };
    let e = tradeoff(&sphere(), &overrides(), reference(), &s)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("--ref-seed"), "{e}");
}

#[test]
fn cli_rejects_bad_lists_and_writes_nothing() {
    let dir = tmp("cli");
    for args in [
        vec!["--ref-spp", "1"],
        vec!["--iterations", "1,x"],
        vec!["--march-steps", "0"],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_cloudref"))
            .arg("tradeoff")
            .arg(sphere())
            .arg("--reference")
            .arg(reference())
            .args(["--width", "16", "--height", "12", "-o"])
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
