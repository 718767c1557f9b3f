//! Output files and flags across subcommands: a file's extension picks its
//! format or the command refuses it (exit 2, naming the flag, the file and
//! the fix, before any work and without writing anything); unified flag
//! names and their older spellings give the same bytes; `render --json`
//! reports the version, the thread count and the effective settings.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SPHERE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/sphere.toml");
const FIT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/transport-fit.ctf");
const CI_TABLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/transport-ci.ctt");

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cloudref-outputs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cloudref"))
        .args(args.iter().map(|a| a.as_ref()))
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn files_in(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A small render of the sphere: 24x16, two collector iterations.
fn small() -> Vec<&'static str> {
    vec![
        "--width",
        "24",
        "--height",
        "16",
        "--set",
        "render.iterations=2",
        "--set",
        "cloud.sphere.subdivisions=2",
    ]
}

#[test]
fn render_o_exr_writes_the_exr_and_o_png_the_png() {
    let d = dir("render");
    let (x, y, p) = (d.join("x.exr"), d.join("y.exr"), d.join("p.png"));
    let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&"render", &SPHERE, &"-o", &x];
    let s = small();
    for a in &s {
        args.push(a);
    }
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&x).unwrap();
    assert_eq!(
        &bytes[..4],
        &[0x76, 0x2f, 0x31, 0x01],
        "-o x.exr is not an EXR"
    );
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_default();
    assert!(j.is_null(), "text output expected without --json");
    // The same bytes as --exr (one film, one writer), and -o p.png is a PNG.
    let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> =
        vec![&"render", &SPHERE, &"--exr", &y, &"-o", &p, &"--json"];
    for a in &s {
        args.push(a);
    }
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&y).unwrap(), bytes);
    assert_eq!(&std::fs::read(&p).unwrap()[..4], b"\x89PNG");
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["exr"], y.display().to_string());
    assert_eq!(j["png"], p.display().to_string());
    assert_eq!(j["outputs"][0]["format"], "exr");
    assert_eq!(j["outputs"][1]["format"], "png");
    assert_eq!(files_in(&d), ["p.png", "x.exr", "y.exr"]);
}

#[test]
fn mismatched_extensions_exit_2_naming_flag_file_and_fix_and_write_nothing() {
    let d = dir("mismatch");
    let f = |n: &str| d.join(n);
    let (png_as_exr, jpg, ref_png, obj_png) = (f("a.png"), f("b.jpg"), f("r.png"), f("m.png"));
    let (heat_exr, mask_png, fit_ctt, plot_exr) = (f("h.exr"), f("e.png"), f("f.ctt"), f("s.exr"));
    let (lut_png, optics_png, optics_plot) = (f("l.png"), f("o.png"), f("o.exr"));
    let (pre_exr, merge_png) = (f("p.exr"), f("g.png"));
    let exr_in = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/docs/img/missing-on-purpose.exr"
    );
    #[allow(clippy::type_complexity)]
    let cases: Vec<(Vec<&dyn AsRef<std::ffi::OsStr>>, &str, &PathBuf, &str)> = vec![
        (
            vec![&"render", &SPHERE, &"--exr", &png_as_exr],
            "--exr",
            &png_as_exr,
            "a.exr",
        ),
        (
            vec![&"render", &SPHERE, &"-o", &jpg],
            "-o",
            &jpg,
            "b.png or ",
        ),
        (
            vec![&"render", &SPHERE, &"--write-phase-lut", &lut_png],
            "--write-phase-lut",
            &lut_png,
            "l.lut",
        ),
        (
            vec![&"reference", &SPHERE, &"--spp", &"1", &"-o", &ref_png],
            "-o",
            &ref_png,
            "r.exr",
        ),
        (
            vec![&"mesh", &SPHERE, &"-o", &obj_png],
            "-o",
            &obj_png,
            "m.obj",
        ),
        (
            vec![&"compare", &exr_in, &exr_in, &"--heatmap", &heat_exr],
            "--heatmap",
            &heat_exr,
            "h.png",
        ),
        (
            vec![&"compare", &exr_in, &exr_in, &"--error-mask", &mask_png],
            "--error-mask",
            &mask_png,
            "e.exr",
        ),
        (
            vec![&"fit", &"--table", &CI_TABLE, &"-o", &fit_ctt],
            "-o",
            &fit_ctt,
            "f.ctf",
        ),
        (
            vec![&"precompute", &"--grid", &"ci", &"-o", &pre_exr],
            "-o",
            &pre_exr,
            "p.ctt",
        ),
        (
            vec![&"merge", &CI_TABLE, &"-o", &merge_png],
            "-o",
            &merge_png,
            "g.ctt",
        ),
        (
            vec![&"plot-slab", &"fluxes", &"--plot", &plot_exr],
            "--plot",
            &plot_exr,
            "s.png",
        ),
        (
            vec![&"optics", &"dsd", &"-o", &optics_png],
            "-o",
            &optics_png,
            "another extension",
        ),
        (
            vec![&"optics", &"dsd", &"--plot", &optics_plot],
            "--plot",
            &optics_plot,
            "o.png",
        ),
    ];
    for (args, flag, file, fix) in cases {
        let o = run(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{flag} {}: {e}", file.display());
        assert!(e.contains(&format!("invalid {flag}:")), "{e}");
        assert!(e.contains(&file.display().to_string()), "{e}");
        assert!(e.contains("fix: ") && e.contains(fix), "{e}");
    }
    assert!(files_in(&d).is_empty(), "{:?}", files_in(&d));
}

#[test]
fn unified_flags_and_their_old_spellings_give_the_same_bytes() {
    let d = dir("aliases");
    // render --fit FILE is render.transport = "fit" with --table FILE.
    let s = small();
    let (a, b) = (d.join("fit-a.exr"), d.join("fit-b.exr"));
    let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&"render", &SPHERE, &"--fit", &FIT];
    args.extend(s.iter().map(|x| x as &dyn AsRef<std::ffi::OsStr>));
    args.extend([&"--exr" as &dyn AsRef<std::ffi::OsStr>, &a]);
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![
        &"render",
        &SPHERE,
        &"--set",
        &"render.transport=fit",
        &"--table",
        &FIT,
    ];
    args.extend(s.iter().map(|x| x as &dyn AsRef<std::ffi::OsStr>));
    args.extend([&"--exr" as &dyn AsRef<std::ffi::OsStr>, &b]);
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // ... and differs from the table's render (the flag took effect).
    let c = d.join("table.exr");
    let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&"render", &SPHERE];
    args.extend(s.iter().map(|x| x as &dyn AsRef<std::ffi::OsStr>));
    args.extend([&"--exr" as &dyn AsRef<std::ffi::OsStr>, &c]);
    assert!(run(&args).status.success());
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap());
    // --table and --fit together are a flag error.
    let o = run(&[
        &"render", &SPHERE, &"--fit", &FIT, &"--table", &FIT, &"-o", &c,
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));

    // plot-slab: --plot, and the earlier -o / --output.
    let plots: Vec<PathBuf> = ["p1.png", "p2.png", "p3.png"]
        .iter()
        .map(|n| d.join(n))
        .collect();
    for (flag, p) in ["--plot", "-o", "--output"].iter().zip(&plots) {
        let o = run(&[
            &"plot-slab",
            &"fluxes",
            &"--n",
            &"2",
            &"--samples",
            &"2000",
            flag,
            p,
        ]);
        assert!(o.status.success(), "{flag}: {}", stderr(&o));
    }
    let first = std::fs::read(&plots[0]).unwrap();
    assert_eq!(&first[..4], b"\x89PNG");
    for p in &plots[1..] {
        assert_eq!(std::fs::read(p).unwrap(), first);
    }

    // fit: --plot DIR, and the earlier --plots DIR.
    let (p1, p2) = (d.join("fit1"), d.join("fit2"));
    for (flag, p) in [("--plot", &p1), ("--plots", &p2)] {
        std::fs::create_dir_all(p).unwrap();
        let o = run(&[&"fit", &"--table", &CI_TABLE, &"--fit", &FIT, &flag, p]);
        assert!(o.status.success(), "{flag}: {}", stderr(&o));
    }
    let (l1, l2) = (files_in(&p1), files_in(&p2));
    assert!(l1.iter().any(|f| f.starts_with("fig8-fit-")), "{l1:?}");
    assert_eq!(l1, l2);
    for f in &l1 {
        assert_eq!(
            std::fs::read(p1.join(f)).unwrap(),
            std::fs::read(p2.join(f)).unwrap()
        );
    }
}

#[test]
fn render_json_reports_version_threads_and_effective_settings() {
    let d = dir("json");
    let x = d.join("x.png");
    let o = run(&[
        &"--threads",
        &"2",
        &"render",
        &SPHERE,
        &"--width",
        &"20",
        &"--height",
        &"10",
        &"--set",
        &"render.iterations=3",
        &"--set",
        &"render.tolerance=0.05",
        &"--set",
        &"cloud.hypertexture.enabled=true",
        &"--fit",
        &FIT,
        &"--aov-group",
        &"3-4",
        &"-o",
        &x,
        &"--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(j["threads"], 2);
    let s = &j["settings"];
    assert_eq!(
        (s["width"].as_u64(), s["height"].as_u64()),
        (Some(20), Some(10))
    );
    assert_eq!(s["render"]["iterations"], 3);
    assert_eq!(s["render"]["tolerance"], 0.05);
    assert_eq!(s["render"]["transport"], "fit");
    assert_eq!(s["transport"]["model"], "fit");
    assert_eq!(s["transport"]["file"], FIT);
    assert_eq!(s["hypertexture"]["enabled"], true);
    assert_eq!(s["atmosphere"]["aerial_perspective"], false);
    assert_eq!(s["aov_group"], "3-4");
    assert_eq!(s["groups"].as_array().map(|g| g.len()), Some(8));
}

/// A reader that goes away (`cloudref … | head`) ends the command quietly,
/// by SIGPIPE as Unix tools end, never with a panic on stderr.
#[cfg(unix)]
#[test]
fn a_closed_stdout_ends_the_command_without_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_cloudref"))
        .args(["info"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // close the read end before the command writes
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    // ended by SIGPIPE (13 on Linux and the BSDs), or, had it written all
    // before the pipe closed, a success
    assert!(
        out.status.signal() == Some(13) || out.status.success(),
        "{:?}: {err}",
        out.status
    );
}
