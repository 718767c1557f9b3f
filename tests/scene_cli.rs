//! `cloudref mesh`: JSON report, OBJ export, exit code 2 with a clear error.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cloudref"))
}

#[test]
fn mesh_command_reports_and_exports() {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = std::env::temp_dir().join(format!("cloudref-cli-{}.obj", std::process::id()));
    let o = bin()
        .args([
            "mesh",
            &format!("{root}/scenes/sphere.toml"),
            "--json",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["triangles"], 20480);
    assert_eq!(v["closed"], true);
    let vol = v["volume_m3"].as_f64().unwrap();
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 500f64.powi(3);
    assert!(vol < exact && vol > 0.99 * exact, "{vol}");
    let back = cloudref::geometry::Mesh::load_obj(&out).unwrap();
    assert_eq!(back.triangle_count(), 20480);
    std::fs::remove_file(&out).unwrap();
}

#[test]
fn mesh_command_errors_exit_2_with_the_fix() {
    let root = env!("CARGO_MANIFEST_DIR");
    let o = bin()
        .args([
            "mesh",
            &format!("{root}/scenes/cumulus.toml"),
            "--set",
            "cloud.cumulus.sed=3",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("--set cloud.cumulus.sed=3") && e.contains("did you mean `seed`?"),
        "{e}"
    );
    let o = bin()
        .args(["mesh", "does/not/exist.toml"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("does/not/exist.toml"));
}
