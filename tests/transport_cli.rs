//! The stable `cloudref slab` interface: JSON fields, units, and errors.

use std::process::Command;

fn cloudref(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_cloudref"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn slab_json_has_the_stable_fields() {
    let (code, out, err) = cloudref(&[
        "slab",
        "--phase",
        "hg:0.75",
        "--tau",
        "1",
        "--mu-l",
        "1",
        "--fluxes",
        "--view",
        "0,0,0",
        "--view",
        "0.5,120,-30",
        "--samples",
        "20000",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let groups = v["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 9);
    assert_eq!(groups[0], "1");
    assert_eq!(groups[8], "31+");
    for k in ["R", "T", "R_stderr", "T_stderr"] {
        assert_eq!(v[k].as_array().unwrap().len(), 9, "{k}");
    }
    assert!((v["T_direct"].as_f64().unwrap() - (-1.0f64).exp()).abs() < 1e-12);
    let views = v["views"].as_array().unwrap();
    assert_eq!(views.len(), 2);
    for k in ["T", "T_stderr", "cx", "cz", "sigma"] {
        assert_eq!(views[1][k].as_array().unwrap().len(), 9, "{k}");
    }
    assert_eq!(views[1]["d"].as_f64().unwrap(), 0.5);
    assert_eq!(views[1]["phi_v_deg"].as_f64().unwrap(), 120.0);
    assert_eq!(views[1]["psi_v_deg"].as_f64().unwrap(), -30.0);
    // ψ_V < 0 heads to −x: the collector lies on the +x side (c_x > 0)
    let cx2 = views[1]["cx"][1].as_f64().unwrap();
    assert!(cx2 > 0.0, "{cx2}");
}

#[test]
fn slab_lengths_are_metres_with_t_m() {
    let (code, out, err) = cloudref(&[
        "slab",
        "--phase",
        "iso",
        "--t-m",
        "100",
        "--mu-l",
        "0.5",
        "--view",
        "0.25,60,0",
        "--samples",
        "4000",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["views"][0]["d"].as_f64().unwrap(), 25.0);
    // the collector of a view toward the sun's side lies toward the sun (c_z > 0), tens of metres away
    let cz = v["views"][0]["cz"][2].as_f64().unwrap();
    assert!(cz > 1.0 && cz < 200.0, "{cz}");
}

#[test]
fn bad_arguments_exit_2_with_a_message() {
    // An output path that must never be written (every command below fails first).
    let never = std::env::temp_dir().join(format!("cloudref-never-{}.ctt", std::process::id()));
    let never = never.to_str().unwrap();
    for args in [
        &[
            "slab", "--phase", "hg:2", "--tau", "1", "--mu-l", "1", "--fluxes",
        ][..],
        &[
            "slab", "--phase", "iso", "--tau=-1", "--mu-l", "1", "--fluxes",
        ],
        &[
            "slab", "--phase", "iso", "--tau", "1", "--mu-l", "1.5", "--fluxes",
        ],
        &[
            "slab", "--phase", "iso", "--tau", "1", "--mu-l", "1", "--view", "0.5,30",
        ],
        &["slab", "--phase", "iso", "--tau", "1", "--mu-l", "1"],
        &["precompute", "--grid", "nosuchpreset", "-o", never],
        &["precompute", "--grid", "ci", "--shard", "3/2"],
    ] {
        let (code, _, err) = cloudref(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains("error: invalid"), "{args:?}: {err}");
    }
    let p = std::env::temp_dir().join(format!("cloudref-cli-{}.ctt", std::process::id()));
    std::fs::write(&p, b"not a table").unwrap();
    let (code, _, err) = cloudref(&["merge", p.to_str().unwrap(), "-o", never]);
    assert_eq!(code, 2);
    assert!(err.contains("magic"), "{err}");
    assert!(!std::path::Path::new(never).exists(), "nothing written");
}
