//! `cloudref compare --all-layers` (one verdict per shared layer), the note
//! on an EXR compared with a PNG, the `single` / `group.1` names of single
//! scattering, `reference`'s warnings before the run, and the README's
//! ground-truth sequence, run as written.

use cloudref::film::{read_exr, write_exr, write_png_srgb8, Film, Layer};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cloudref-layers-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cloudref"))
}

fn run(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    bin()
        .args(args.iter().map(|a| a.as_ref()))
        .output()
        .unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A 16x8 film with the given layers, each filled with `value(layer index)`.
fn film(layers: &[(&str, &[&str])], value: impl Fn(usize) -> f32) -> Film {
    let mut f = Film::new(16, 8).unwrap();
    for (i, (name, chans)) in layers.iter().enumerate() {
        let mut l = Layer::new(name, chans, 16, 8).unwrap();
        l.data_mut().iter_mut().for_each(|v| *v = value(i));
        f.push_layer(l).unwrap();
    }
    f
}

const RGBA: &[&str] = &["R", "G", "B", "A"];
const RGB: &[&str] = &["R", "G", "B"];

#[test]
fn all_layers_gives_one_verdict_per_shared_layer_and_fails_if_any_fails() {
    let d = dir("all");
    // B: a reference-like file (main, var, group.1, group.1.var, group.2, only_b);
    // A: a render-like one (main, single, group.2, only_a).
    let b = film(
        &[
            ("", RGBA),
            ("var", RGBA),
            ("group.1", RGB),
            ("group.1.var", RGB),
            ("group.2", RGB),
            ("only_b", RGB),
        ],
        |i| 0.25 * (i + 1) as f32,
    );
    let a_same = film(
        &[
            ("", RGBA),
            ("single", RGB),
            ("group.2", RGB),
            ("only_a", RGB),
        ],
        |i| [0.25, 0.75, 1.25, 9.0][i],
    );
    // As a_same, but group.2 off by 1 %.
    let a_off = film(
        &[
            ("", RGBA),
            ("single", RGB),
            ("group.2", RGB),
            ("only_a", RGB),
        ],
        |i| [0.25, 0.75, 1.25 * 1.01, 9.0][i],
    );
    let (pb, pa, po) = (d.join("b.exr"), d.join("a.exr"), d.join("off.exr"));
    write_exr(&pb, &b).unwrap();
    write_exr(&pa, &a_same).unwrap();
    write_exr(&po, &a_off).unwrap();

    let o = run(&[&"compare", &pa, &pb, &"--all-layers", &"--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let names: Vec<&str> = j["layers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["layer"].as_str().unwrap())
        .collect();
    // Shared: main, group.1 (A's `single`, read under B's name), group.2;
    // not the variance layers, not the layers one file lacks.
    assert_eq!(names, ["", "group.1", "group.2"]);
    assert_eq!(j["pass"], true);
    assert!(j["layers"]
        .as_array()
        .unwrap()
        .iter()
        .all(|l| l["pass"] == true));

    let o = run(&[&"compare", &po, &pb, &"--all-layers", &"--json"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["pass"], false);
    let verdicts: Vec<bool> = j["layers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["pass"].as_bool().unwrap())
        .collect();
    assert_eq!(verdicts, [true, true, false]);
    // A tolerance covering the 1 % passes every layer.
    let o = run(&[&"compare", &po, &pb, &"--all-layers", &"--rel", &"0.02"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stdout));
    let out = text(&o.stdout);
    assert!(out.contains("layer \"group.2\""), "{out}");
    assert!(out.contains("result: PASS (3 layers)"), "{out}");
    let o = run(&[&"compare", &po, &pb, &"--all-layers"]);
    let out = text(&o.stdout);
    assert!(
        out.contains("result: FAIL (1 of 3 layers: \"group.2\")"),
        "{out}"
    );
    // --all-layers with --layer is a flag error; files sharing no layer are an input error.
    let o = run(&[
        &"compare",
        &pa,
        &pb,
        &"--all-layers",
        &"--layer",
        &"group.2",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let lone = d.join("lone.exr");
    write_exr(&lone, &film(&[("x", RGB)], |_| 1.0)).unwrap();
    let o = run(&[&"compare", &lone, &pb, &"--all-layers"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("shares no layer"),
        "{}",
        text(&o.stderr)
    );
    // A misspelt layer: exit 2, and the closest name (strsim) as the fix.
    let o = run(&[&"compare", &pa, &pb, &"--layer", &"group2"]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(e.contains("layer \"group2\": no such layer"), "{e}");
    assert!(e.contains("fix: did you mean --layer group.2?"), "{e}");
}

#[test]
fn single_and_group_1_name_the_same_layer_in_either_file() {
    let d = dir("alias");
    let r = film(&[("", RGBA), ("single", RGB)], |i| [0.5, 0.125][i]);
    let m = film(&[("", RGBA), ("group.1", RGB), ("group.1.var", RGB)], |i| {
        [0.5, 0.125, 1e-4][i]
    });
    let (pr, pm) = (d.join("render.exr"), d.join("ref.exr"));
    write_exr(&pr, &r).unwrap();
    write_exr(&pm, &m).unwrap();
    for layer in ["single", "group.1"] {
        let o = run(&[
            &"compare", &pr, &pm, &"--var", &pm, &"--layer", &layer, &"--json",
        ]);
        assert_eq!(o.status.code(), Some(0), "{layer}: {}", text(&o.stderr));
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(j["layer"], layer);
        // The variance was found under the alias too: the z-test ran.
        assert!(j["z_test"].is_object(), "{layer}: {j}");
    }
}

#[test]
fn an_exr_against_a_png_gets_a_note_on_stderr_and_in_json() {
    let d = dir("note");
    let f = film(&[("", RGB)], |_| 0.5);
    let (pe, pp) = (d.join("a.exr"), d.join("b.png"));
    write_exr(&pe, &f).unwrap();
    write_png_srgb8(&pp, &f.layers()[0]).unwrap();
    let o = run(&[&"compare", &pe, &pp, &"--json", &"--rel", &"1"]);
    let err = text(&o.stderr);
    assert!(
        err.contains("note: A is an EXR (linear values) and B a PNG"),
        "{err}"
    );
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let notes = j["notes"].as_array().unwrap();
    assert!(notes[0].as_str().unwrap().contains("sRGB codes"), "{j}");
    // Two EXRs: no such note.
    let o = run(&[&"compare", &pe, &pe, &"--json"]);
    assert!(!text(&o.stderr).contains("note:"));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(j["notes"].as_array().unwrap().is_empty(), "{j}");
}

const SPHERE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/sphere.toml");

#[test]
fn reference_writes_single_as_group_1_and_warns_before_it_runs() {
    let d = dir("reference");
    let out = d.join("r.exr");
    let o = run(&[
        &"reference",
        &SPHERE,
        &"--spp",
        &"4",
        &"--width",
        &"12",
        &"--height",
        &"9",
        &"--set",
        &"cloud.sphere.subdivisions=2",
        &"-o",
        &out,
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(!text(&o.stderr).contains("warning"), "{}", text(&o.stderr));
    let f = read_exr(&out).unwrap();
    for (a, b) in [("single", "group.1"), ("single.var", "group.1.var")] {
        let (la, lb) = (
            f.layer_by_name(a).unwrap_or_else(|| panic!("no {a}")),
            f.layer_by_name(b).unwrap(),
        );
        assert_eq!(la.data(), lb.data(), "{a} vs {b}");
        assert!(la.data().iter().any(|v| *v > 0.0), "{a} is black");
    }
    // The warning comes before the run: here the run never starts (a
    // corrupt checkpoint to resume), and the warning is still there, first.
    let ckpt = d.join("bad.ckpt");
    std::fs::write(&ckpt, b"not a checkpoint").unwrap();
    let o = run(&[
        &"reference",
        &SPHERE,
        &"--spp",
        &"4",
        &"--width",
        &"12",
        &"--height",
        &"9",
        &"--set",
        &"atmosphere.aerial_perspective=true",
        &"--set",
        &"render.groups=false",
        &"--checkpoint",
        &ckpt,
        &"--resume",
        &"-o",
        &d.join("r2.exr"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    let w = err.find("warning: atmosphere.aerial_perspective is on");
    let g = err.find("warning: render.groups is off");
    let e = err.find("error:");
    assert!(w.is_some() && g.is_some() && e.is_some(), "{err}");
    assert!(w < e && g < e, "{err}");
    assert!(!d.join("r2.exr").exists());
}

/// The README's ground-truth sequence, command for command (`cargo run
/// --release --` is the binary under test): a second, independent
/// Monte-Carlo estimate passes the z-test against the first.
#[test]
fn readme_ground_truth_sequence_passes_as_written() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let lines: Vec<&str> = [
        "reference scenes/cumulus.toml --width 64 --height 48 --spp 16 --truncated -o ref.exr",
        "reference scenes/cumulus.toml --width 64 --height 48 --spp 16 --truncated --seed 2 -o gpu.exr",
        "compare gpu.exr ref.exr --var ref.exr --var-a gpu.exr --json",
        "compare gpu.exr ref.exr --var ref.exr --var-a gpu.exr --all-layers",
    ]
    .to_vec();
    let d = dir("readme");
    std::fs::create_dir_all(d.join("scenes")).unwrap();
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cumulus.toml"),
        d.join("scenes/cumulus.toml"),
    )
    .unwrap();
    for l in &lines {
        let cmd = format!("cargo run --release -- {l}  #");
        assert!(readme.contains(&cmd), "README lacks `{cmd}`");
        let o = bin()
            .current_dir(&d)
            .args(l.split_whitespace())
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(0),
            "{l}: {}{}",
            text(&o.stdout),
            text(&o.stderr)
        );
        if l.contains("--json") {
            let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(j["pass"], true);
            assert!(j["z_test"]["pass_fraction"].as_f64().unwrap() >= 0.9975);
        }
    }
    assert!(Path::new(&d.join("gpu.exr")).exists());
}
