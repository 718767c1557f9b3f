//! The stable `cloudref optics` command line: flags, JSON fields, exit codes.

use cloudref::optics::table_file::PhaseTableFile;
use std::process::Command;

fn cloudref(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cloudref"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn keys(v: &serde_json::Value) -> Vec<String> {
    let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
    k.sort();
    k
}

#[test]
fn mie_json_has_the_stable_fields_and_bhmie_values() {
    let (rc, out, err) = cloudref(&[
        "optics",
        "mie",
        "--x",
        "5.21282",
        "--m",
        "1.55,0",
        "--angles-deg",
        "0,90,180",
        "--json",
    ]);
    assert_eq!(rc, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        keys(&v),
        [
            "angles_deg",
            "g",
            "m",
            "phase",
            "qback",
            "qext",
            "qsca",
            "s1",
            "s2",
            "x"
        ]
    );
    let f = |k: &str| v[k].as_f64().unwrap();
    assert!((f("qext") - 3.10543).abs() < 2e-5 && (f("qback") - 2.92534).abs() < 2e-5);
    assert!((f("g") - 0.63314).abs() < 1e-5);
    assert_eq!(v["s1"].as_array().unwrap().len(), 3);
    assert_eq!(v["s1"][0].as_array().unwrap().len(), 2);
    assert_eq!(v["m"], serde_json::json!([1.55, 0.0]));
    // p(θ) = (|S1|² + |S2|²)/(2π x² Q_sca)
    let s = |k: &str, i: usize, j: usize| v[k][i][j].as_f64().unwrap();
    let i2 = s("s1", 1, 0).powi(2)
        + s("s1", 1, 1).powi(2)
        + s("s2", 1, 0).powi(2)
        + s("s2", 1, 1).powi(2);
    let p = i2 / (2.0 * std::f64::consts::PI * 5.21282f64.powi(2) * f("qsca"));
    assert!((v["phase"][1].as_f64().unwrap() - p).abs() < 1e-12);
}

#[test]
fn bad_arguments_exit_2_with_one_line() {
    for args in [
        &["optics", "mie", "--x", "0", "--m", "1.33,0"][..],
        &["optics", "mie", "--x", "-3", "--m", "1.33,0"],
        &["optics", "mie", "--x", "abc", "--m", "1.33,0"],
        &["optics", "mie", "--x", "1", "--m", "1.33"],
        &["optics", "mie", "--x", "1", "--m", "1.33,i"],
        &["optics", "mie", "--x", "1", "--m", "1.33,0.1"],
        &[
            "optics",
            "mie",
            "--x",
            "1",
            "--m",
            "1.33,0",
            "--angles-deg",
            "0,200",
        ],
        &["optics", "dsd", "--re-um", "0"],
        &["optics", "dsd", "--re-um", "-6"],
        &["optics", "dsd", "--gamma", "0"],
        &["optics", "dsd", "--gamma", "-1"],
        &["optics", "dsd", "--n0", "-1"],
        &["optics", "dsd", "--wavelengths-nm", "0"],
        &["optics", "dsd", "--wavelengths-nm", "-550"],
        &["optics", "dsd", "--wavelengths-nm", "150"],
        &["optics", "dsd", "--dsd", "lognormal"],
        &["optics", "dsd", "--truncate-deg", "100"],
        &["optics", "dsd", "--dsd", "c1", "--re-um", "6"],
    ] {
        let (rc, out, err) = cloudref(args);
        assert_eq!(rc, 2, "{args:?}: rc {rc}, stderr {err}");
        assert!(out.is_empty(), "{args:?}: printed {out}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("error: invalid --"), "{args:?}: {err}");
    }
}

#[test]
fn dsd_json_table_file_and_plot() {
    let dir = std::env::temp_dir().join(format!("cloudref-optics-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let table = dir.join("c1.phase");
    let png = dir.join("c1.png");
    let (rc, out, err) = cloudref(&[
        "optics",
        "dsd",
        "--dsd",
        "c1",
        "--wavelengths-nm",
        "700",
        "--truncate-deg",
        "5",
        "--angles-deg",
        "0,2,5,90,180",
        "--json",
        "-o",
        table.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert_eq!(rc, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        keys(&v),
        [
            "angles_deg",
            "extinction_eq4_per_m",
            "extinction_per_m",
            "forward_fraction",
            "g",
            "phase",
            "truncated_fraction",
            "wavelengths_nm"
        ]
    );
    let p = v["phase"][0].as_array().unwrap();
    assert_eq!(p.len(), 5);
    // truncated at 5°: flat inside the cone
    assert!(
        (p[0].as_f64().unwrap() - p[2].as_f64().unwrap()).abs() < 1e-9 * p[0].as_f64().unwrap()
    );
    let ff = v["forward_fraction"][0].as_f64().unwrap();
    let f = v["truncated_fraction"][0].as_f64().unwrap();
    assert!(f > 0.0 && f < ff && ff < 1.0);
    // table file: loads, validates, agrees with the JSON
    let t = PhaseTableFile::read(&table).unwrap();
    assert_eq!(t.wavelengths_nm, vec![700.0]);
    assert_eq!(t.truncate_deg, 5.0);
    assert_eq!(t.g[0], v["g"][0].as_f64().unwrap());
    let tab = t.tabulated(0).unwrap();
    assert!((tab.eval_theta(90f64.to_radians()) - p[3].as_f64().unwrap()).abs() < 1e-12);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    // a corrupted table is refused with an error naming the file
    let mut b = std::fs::read(&table).unwrap();
    b[100] ^= 0xff;
    std::fs::write(&table, &b).unwrap();
    let e = PhaseTableFile::read(&table).unwrap_err().to_string();
    assert!(e.contains("c1.phase") && e.contains("checksum"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
