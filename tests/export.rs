//! `cloudref export-tables`: the exported EXR files and manifest.json are
//! enough to rebuild every table the per-pixel kernel reads, bit for bit —
//! the fit, the RGB phase texture and the raw 5D table give identical f32
//! lookups from the export as from the in-memory models, on random and
//! edge inputs.

use cloudref::export::{
    export_tables, read_fit, read_manifest, read_phase_lut, read_raw_table, ExportSources,
};
use cloudref::film::read_exr;
use cloudref::render::Assets;
use cloudref::rng::Rng;
use cloudref::scene::{Scene, Transport};
use cloudref::transport::fit::{fit_table, FitOptions, Form, Interp};
use cloudref::transport::{CanonicalModel, FitModel, TransportTable, N_GROUPS};
use std::path::{Path, PathBuf};
use std::process::Command;

fn export_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cloudref-export-{tag}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

fn edges() -> Vec<f32> {
    vec![
        0.0,
        -0.0,
        1.0,
        -1.0,
        1e-7,
        -1e-7,
        1.0 - 1e-7,
        0.5,
        3.0,
        -3.5,
        std::f32::consts::PI,
        -std::f32::consts::PI,
        1e30,
        -1e30,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        128.0,
        0.25,
    ]
}

fn same(
    a: [cloudref::transport::Canonical; N_GROUPS],
    b: [cloudref::transport::Canonical; N_GROUPS],
    at: &str,
) {
    for g in 0..N_GROUPS {
        for (x, y) in [
            (a[g].t, b[g].t),
            (a[g].cx, b[g].cx),
            (a[g].cz, b[g].cz),
            (a[g].sigma, b[g].sigma),
        ] {
            assert_eq!(x.to_bits(), y.to_bits(), "group {g} at {at}: {x} vs {y}");
        }
    }
}

/// Random inputs over (and beyond) the domain plus every combination of edges.
fn inputs(n: usize) -> Vec<[f32; 5]> {
    let mut v = Vec::new();
    let mut r = Rng::for_item(7, &[1]);
    for _ in 0..n {
        let t = (r.f64() * 6.0 - 1.5).exp() as f32;
        v.push([
            (2.2 * r.f64() - 1.1) as f32,
            (8.0 * r.f64() - 4.0) as f32,
            (1.2 * r.f64() - 0.1) as f32,
            (1.2 * r.f64() - 0.1) as f32 * t,
            t,
        ]);
    }
    let e = edges();
    for (i, &a) in e.iter().enumerate() {
        for &b in &e {
            v.push([a, b, e[(i * 7) % e.len()], b, a.abs() * 10.0]);
            v.push([b, a, a, 0.0, b]);
        }
    }
    v
}

#[test]
fn export_rebuilds_every_table_bit_for_bit() {
    let dir = export_dir("all");
    let out = Command::new(env!("CARGO_BIN_EXE_cloudref"))
        .args([
            "export-tables",
            "--raw",
            "--table",
            "data/transport-ci.ctt",
            "--fit",
            "data/transport-fit.ctf",
            "-o",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // the manifest describes every file, with the right image sizes
    let m = read_manifest(&dir).unwrap();
    assert_eq!(m.groups.len(), N_GROUPS);
    // the shipped fit's tapered form: the paper's 18 tables and Y
    assert_eq!(m.fit.form, "tapered");
    assert_eq!(m.fit.tables.len(), 19);
    assert!(m.fit.formulas.iter().any(|f| f.0 == "tapered"));
    assert!(m
        .fit
        .formulas
        .iter()
        .any(|f| f.0 == "T" && f.1.contains("ln(d + D)/ln(B + D)")));
    assert!(m.sampling_rule.contains("clamp-to-edge"));
    assert!(m
        .fit
        .formulas
        .iter()
        .any(|f| f.0 == "interp" && f.1.contains("d_k = min((d/t)*t_k, t_k)")));
    assert!(m.fit.source.contains("fnv1a64="));
    assert!(m.raw.as_ref().unwrap().source.contains("fnv1a64="));
    for e in m
        .fit
        .tables
        .iter()
        .chain([&m.phase_lut.table, &m.raw.as_ref().unwrap().table])
    {
        let f = read_exr(dir.join(&e.file)).unwrap();
        assert_eq!([f.height(), f.width()], e.shape, "{}", e.file);
    }

    // fit: the rebuilt model is the same model, lookups are the same bits
    let fit = FitModel::load(Path::new("data/transport-fit.ctf")).unwrap();
    let back = read_fit(&dir).unwrap();
    assert_eq!(back, fit);
    assert_eq!(m.fit.interp, fit.interp());
    assert_eq!(m.fit.t_nodes, fit.t_nodes());
    // and one texel read straight from its image
    let a = read_exr(dir.join("fit/A.exr")).unwrap();
    let l = a.layer_by_name("").unwrap();
    let c = l.channel_index("3-4").unwrap();
    let nv = fit.axes().phi_v.n;
    assert_eq!(
        l.get(2, 1, c).to_bits(),
        fit.groups()[2].a[nv + 2].to_bits()
    );
    for x in inputs(3000) {
        same(
            fit.lookup_all(x[0], x[1], x[2], x[3], x[4]),
            back.lookup_all(x[0], x[1], x[2], x[3], x[4]),
            &format!("{x:?}"),
        );
    }

    // raw table
    let table = TransportTable::load(Path::new("data/transport-ci.ctt")).unwrap();
    let raw = read_raw_table(&dir).unwrap();
    assert_eq!(raw.values(), table.values());
    for x in inputs(2000) {
        same(
            table.lookup_all(x[0], x[1], x[2], x[3], x[4]),
            raw.lookup_all(x[0], x[1], x[2], x[3], x[4]),
            &format!("{x:?}"),
        );
    }

    // phase texture: as the renderer builds it for the default scene
    let mut scene = Scene::default();
    scene.render.transport = Transport::Fit;
    let assets = Assets::prepare(&scene, Some(Path::new("data/transport-fit.ctf"))).unwrap();
    let lut = read_phase_lut(&dir).unwrap();
    assert_eq!(&lut, assets.phase.as_ref());
    let mut r = Rng::for_item(7, &[2]);
    let mut thetas: Vec<f32> = (0..5000).map(|_| (r.f64() * 3.3 - 0.05) as f32).collect();
    thetas.extend(edges());
    for th in thetas {
        let (p, q) = (assets.phase.eval_theta(th), lut.eval_theta(th));
        for k in 0..3 {
            assert_eq!(p[k].to_bits(), q[k].to_bits(), "theta {th}");
        }
        let (p, q) = (assets.phase.eval_cos(th.cos()), lut.eval_cos(th.cos()));
        assert_eq!(p.map(f32::to_bits), q.map(f32::to_bits));
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The extended form's extra tables (C2, O_v, S_v), the tapered form's Y
/// and both between-node rules export and read back bit for bit too.
#[test]
fn extended_and_tapered_forms_export_bit_for_bit() {
    let table = TransportTable::load(Path::new("data/transport-ci.ctt")).unwrap();
    let opt = FitOptions {
        max_iter: 20,
        form: Form::Extended,
        ..FitOptions::default()
    };
    let (ext, _) = fit_table(&table, &opt).unwrap();
    // the tapered form, its taper on two groups (the others' Y = 0)
    let opt = FitOptions {
        max_iter: 20,
        form: Form::Tapered,
        taper_groups: Some(vec![4, 8]),
        ..FitOptions::default()
    };
    let (tap, _) = fit_table(&table, &opt).unwrap();
    assert!(tap.groups()[8].y.iter().any(|&y| y > 0.0));
    let mut scene = Scene::default();
    scene.render.transport = Transport::Fit;
    let assets = Assets::prepare(&scene, Some(Path::new("data/transport-fit.ctf"))).unwrap();
    for fit in [
        ext.clone(),
        ext.with_interp(Interp::Params),
        tap.clone(),
        tap.with_interp(Interp::Params),
    ] {
        let form = fit.form().name();
        let dir = export_dir(&format!("{form}-{}", fit.interp().name()));
        let m = export_tables(
            &dir,
            &ExportSources {
                fit: &fit,
                fit_source: "ci extended".into(),
                phase: assets.phase.as_ref(),
                phase_source: "default scene".into(),
                raw: None,
            },
        )
        .unwrap();
        assert_eq!(m.fit.form, form);
        assert_eq!(m.fit.tables.len(), if form == "extended" { 21 } else { 19 });
        assert!(m.fit.formulas.iter().any(|f| f.0 == form));
        let back = read_fit(&dir).unwrap();
        assert_eq!(back, fit);
        for x in inputs(1000) {
            same(
                fit.lookup_all(x[0], x[1], x[2], x[3], x[4]),
                back.lookup_all(x[0], x[1], x[2], x[3], x[4]),
                &format!("{x:?}"),
            );
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn export_errors_name_the_flag_or_file() {
    let out = Command::new(env!("CARGO_BIN_EXE_cloudref"))
        .args(["export-tables"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("-o"));
    let dir = export_dir("bad");
    let out = Command::new(env!("CARGO_BIN_EXE_cloudref"))
        .args(["export-tables", "--fit", "no/such.ctf", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("such.ctf"));
    // reading an export without raw tables asks for --raw
    let e = read_raw_table(Path::new("no/such/dir"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("manifest.json"), "{e}");
}
