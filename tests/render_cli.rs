//! `cloudref render` end to end: files written, JSON summary, clear errors
//! (exit 2, nothing written) on bad flags.

use std::process::Command;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cloudref"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

#[test]
fn render_writes_png_and_exr_and_reports_convergence() {
    let dir = std::env::temp_dir().join(format!("cloudref-render-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("slab.png");
    let exr = dir.join("slab.exr");
    let out = bin()
        .args([
            "render",
            "scenes/slab.toml",
            "--width",
            "8",
            "--height",
            "6",
            "--json",
        ])
        .args([
            "--set",
            "render.lightmap_resolution=64",
            "--aov-group",
            "3-4",
        ])
        .arg("-o")
        .arg(&png)
        .arg("--exr")
        .arg(&exr)
        .output()
        .unwrap();
    let v = crate::cli_util::json_of(&out);
    assert_eq!(v["width"], 8);
    assert_eq!(v["ms_pixels"], 48);
    let share = v["converged_share"].as_array().unwrap();
    assert_eq!(share.len(), 8);
    assert!(share.iter().all(|s| s.as_f64().unwrap() >= 0.95));
    let film = cloudref::film::read_exr(&exr).unwrap();
    for name in [
        "",
        "single",
        "group.2",
        "group.31+",
        "iters",
        "step",
        "converged",
        "collector",
    ] {
        assert!(film.layer_by_name(name).is_some(), "layer {name:?} missing");
    }
    assert!(std::fs::metadata(&png).unwrap().len() > 0);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_flags_are_clear_errors_with_exit_2() {
    let dir = std::env::temp_dir().join(format!("cloudref-render-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("never.png");
    for args in [
        vec!["--aov-group", "2-3"],
        vec!["--set", "render.iterations"],
        vec!["--width", "0"],
    ] {
        let out = bin()
            .args(["render", "scenes/slab.toml"])
            .args(&args)
            .arg("-o")
            .arg(&png)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(args[0]), "{args:?}: {err}");
        assert!(!png.exists());
    }
    let out = bin().args(["render", "scenes/slab.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}
