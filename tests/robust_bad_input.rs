//! Bad input through the `cloudref` binary, one test per class of input:
//! scene TOML, OBJ meshes, transport tables (.ctt), fit files
//! (.ctf), optics tables (.cot), precompute grids, images given to `compare`,
//! and the flags of every subcommand.
//!
//! Every case must: exit with code 2; print one `error:` line naming the
//! file or flag (and, for file content, the field); never panic; and leave no
//! output file (nor a hidden temporary) behind. The function [`fails`] checks
//! all of that; each case adds the words its message must contain.

use cloudref::film::{write_exr, write_png_srgb8, Film};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A fresh scratch directory for one test.
fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cloudref-robust-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// Runs cloudref in the repository root.
fn run(args: &[&dyn AsRef<std::ffi::OsStr>]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cloudref"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Asserts the failure contract: exit 2, no panic, one `error:` line that
/// contains every word of `needles`, and none of `outputs` (nor a temporary
/// sibling of one) exists afterwards. `what` labels the case in messages.
fn fails(what: &str, args: &[&dyn AsRef<std::ffi::OsStr>], needles: &[&str], outputs: &[&Path]) {
    let (code, _out, err) = run(args);
    assert_eq!(code, 2, "{what}: exit code {code}, stderr: {err}");
    assert!(!err.contains("panicked"), "{what}: panicked: {err}");
    assert!(!err.contains("RUST_BACKTRACE"), "{what}: {err}");
    assert!(err.starts_with("error:"), "{what}: {err}");
    let clap_error = err.contains("For more information, try '--help'");
    if !clap_error {
        assert_eq!(err.trim_end().lines().count(), 1, "{what}: one line: {err}");
    }
    for n in needles {
        assert!(err.contains(n), "{what}: message lacks {n:?}: {err}");
    }
    for o in outputs {
        assert!(!o.exists(), "{what}: {} was left behind", o.display());
        if let (Some(d), Some(name)) = (o.parent(), o.file_name()) {
            let tmp_prefix = format!(".{}.tmp", name.to_string_lossy());
            if let Ok(rd) = std::fs::read_dir(d) {
                for e in rd.flatten() {
                    let n = e.file_name().to_string_lossy().into_owned();
                    assert!(!n.starts_with(&tmp_prefix), "{what}: temporary {n} left");
                }
            }
        }
    }
}

/// A tiny sphere render's flags (fast: 4×4, 16² light map, 320 triangles).
const TINY: [&str; 8] = [
    "--width",
    "4",
    "--height",
    "4",
    "--set",
    "render.lightmap_resolution=16",
    "--set",
    "render.iterations=2",
];

fn write(p: &Path, bytes: &[u8]) -> PathBuf {
    std::fs::write(p, bytes).unwrap();
    p.to_path_buf()
}

#[test]
fn scene_toml_malformed_truncated_wrong_types_nonfinite_absurd() {
    let d = dir("scene");
    let png = d.join("out.png");
    let exr = d.join("out.exr");
    let cases: &[(&str, &[u8], &[&str])] = &[
        ("syntax", b"[camera\nfov_deg = 40\n", &["line 1", "syntax"]),
        (
            "truncated",
            b"[camera]\nposition = [0, 1500",
            &["line 2", "unclosed array"],
        ),
        (
            "wrong type: table as integer",
            b"camera = 3\n",
            &["camera (line 1)", "invalid type"],
        ),
        (
            "wrong type: string for number",
            b"[sun]\nelevation_deg = \"high\"\n",
            &["sun.elevation_deg (line 2)", "invalid type"],
        ),
        (
            "wrong type: bool for vector",
            b"[camera]\nlook_at = true\n",
            &["camera.look_at (line 2)"],
        ),
        (
            "nan",
            b"[cloud]\nshape = \"sphere\"\n[cloud.sphere]\nradius = nan\n",
            &["cloud.sphere.radius (line 4)", "fix:"],
        ),
        (
            "inf",
            b"[camera]\nposition = [0, inf, 0]\n",
            &["camera.position (line 2)", "fix:"],
        ),
        (
            "-inf",
            b"[sun]\nirradiance = [1, 1, -inf]\n",
            &["sun.irradiance (line 2)", "fix:"],
        ),
        (
            "absurd image size",
            b"[camera]\nwidth = 100000000\n",
            &["camera.width (line 2)", "fix:"],
        ),
        (
            "absurd light map",
            b"[render]\nlightmap_resolution = 1000000\n",
            &["render.lightmap_resolution (line 2)", "fix:"],
        ),
        (
            "absurd diffuse light map",
            b"[render]\ndiffuse_lightmap_resolution = 1000000\n",
            &["render.diffuse_lightmap_resolution (line 2)", "fix:"],
        ),
        (
            "absurd iterations",
            b"[render]\niterations = 4000000000\n",
            &["render.iterations (line 2)", "fix:"],
        ),
        (
            "absurd subdivisions",
            b"[cloud]\nshape = \"sphere\"\n[cloud.sphere]\nsubdivisions = 40\n",
            &["cloud.sphere.subdivisions (line 4)", "fix:"],
        ),
        (
            "integer overflow",
            b"[camera]\nwidth = 99999999999999999999999\n",
            &["line 2"],
        ),
        (
            "zero sun direction",
            b"[sun]\ndirection = [0, 0, 0]\n",
            &["sun.direction (line 2)", "fix:"],
        ),
        (
            "not UTF-8",
            b"\xff\xfe\x00[camera]\n",
            &["scene.toml", "UTF-8"],
        ),
        (
            "unknown key",
            b"[render]\niteratoins = 3\n",
            &["render.iteratoins (line 2)", "did you mean `iterations`?"],
        ),
        (
            "duplicate key",
            b"[camera]\nfov_deg = 30\nfov_deg = 40\n",
            &["line 3"],
        ),
    ];
    for (what, text, needles) in cases {
        let scene = write(&d.join("scene.toml"), text);
        let mut n: Vec<&str> = vec!["scene.toml"];
        n.extend_from_slice(needles);
        fails(
            what,
            &[&"render", &scene, &"-o", &png, &"--exr", &exr],
            &n,
            &[&png, &exr],
        );
    }
    // A missing file and a directory are I/O errors naming the path.
    let missing = d.join("missing.toml");
    fails(
        "missing file",
        &[&"render", &missing, &"-o", &png],
        &["missing.toml", "No such file"],
        &[&png],
    );
    fails(
        "directory",
        &[&"render", &d, &"-o", &png],
        &["directory"],
        &[&png],
    );
    // --set values go through the same validation and name the override.
    let scene = repo("scenes/sphere.toml");
    for (set, needle) in [
        ("camera.fov_deg=nan", "--set camera.fov_deg=nan"),
        ("camera.width=0", "--set camera.width=0"),
        ("render.iterations=abc", "--set render.iterations=abc"),
        ("camera.nope=1", "unknown key `nope`"),
        ("noequals", "expected KEY=VALUE"),
    ] {
        fails(
            set,
            &[&"render", &scene, &"-o", &png, &"--set", &set],
            &[needle],
            &[&png],
        );
    }
}

#[test]
fn obj_meshes_malformed_open_nonfinite_degenerate() {
    let d = dir("obj");
    let out = d.join("out.obj");
    let scene = write(
        &d.join("mesh.toml"),
        b"[cloud]\nshape = \"mesh\"\nmesh = \"m.obj\"\n",
    );
    let tet = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n";
    let cases: Vec<(&str, Vec<u8>, &[&str])> = vec![
        (
            "index out of range",
            b"v 0 0 0\nv 1 0 0\nf 1 2 3\n".to_vec(),
            &["obj", "out of bounds", "fix:"],
        ),
        (
            "negative index out of range",
            format!("{tet}f 1 3 2\nf 1 -9 2\n").into_bytes(),
            &["obj", "fix:"],
        ),
        (
            "two coordinates",
            b"v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
            &["obj", "parse error", "fix:"],
        ),
        (
            "text for numbers",
            b"v a b c\nf 1 1 1\n".to_vec(),
            &["obj", "fix:"],
        ),
        (
            "not text",
            (0..2000u32)
                .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
                .collect(),
            &["obj", "fix:"],
        ),
        ("empty", Vec::new(), &["no triangles", "fix:"]),
        (
            "open",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
            &["not watertight", "fix:"],
        ),
        (
            "nan vertex",
            "v 0 0 nan\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n"
                .as_bytes()
                .to_vec(),
            &["NaN or infinite", "fix:"],
        ),
        (
            "inf vertex",
            "v 0 0 inf\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n"
                .as_bytes()
                .to_vec(),
            &["NaN or infinite", "fix:"],
        ),
        (
            "inconsistent winding",
            format!("{tet}f 1 2 3\nf 1 2 4\nf 2 3 4\nf 1 4 3\n").into_bytes(),
            &["winding", "fix:"],
        ),
        (
            "all vertices equal (degenerate triangles)",
            b"v 0 0 0\nv 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n".to_vec(),
            &["no volume", "fix:"],
        ),
    ];
    for (what, bytes, needles) in cases {
        write(&d.join("m.obj"), &bytes);
        let mut n = vec!["m.obj"];
        n.extend_from_slice(needles);
        fails(what, &[&"mesh", &scene, &"-o", &out], &n, &[&out]);
    }
    // A missing mesh names the scene field and the resolved path.
    let scene = write(
        &d.join("missing.toml"),
        b"[cloud]\nshape = \"mesh\"\nmesh = \"nope.obj\"\n",
    );
    fails(
        "missing mesh",
        &[&"mesh", &scene, &"-o", &out],
        &["missing.toml", "cloud.mesh (line 3)", "nope.obj", "fix:"],
        &[&out],
    );
}

/// Corruptions of a valid binary file: truncations, a flipped byte in the
/// header and in the data, a bad magic, a bad version, empty, random.
fn corruptions(good: &[u8]) -> Vec<(&'static str, Vec<u8>)> {
    let flip = |at: usize| {
        let mut b = good.to_vec();
        b[at] ^= 0x5a;
        b
    };
    let mut version = good.to_vec();
    version[8..12].copy_from_slice(&7u32.to_le_bytes());
    vec![
        ("empty", Vec::new()),
        ("magic only", good[..8].to_vec()),
        ("truncated to 100 bytes", good[..100].to_vec()),
        ("truncated by 7 bytes", good[..good.len() - 7].to_vec()),
        ("bad magic", flip(2)),
        ("bad version", version),
        ("flipped header byte", flip(20)),
        ("flipped data byte", flip(good.len() / 2)),
        (
            "random",
            (0..4096u32)
                .map(|i| (i.wrapping_mul(2_246_822_519) >> 11) as u8)
                .collect(),
        ),
    ]
}

#[test]
fn transport_tables_corrupt_truncated_incomplete() {
    let d = dir("ctt");
    let png = d.join("out.png");
    let ctf = d.join("out.ctf");
    let scene = repo("scenes/sphere.toml");
    let good = std::fs::read(repo("data/transport-ci.ctt")).unwrap();
    for (what, bytes) in corruptions(&good) {
        let t = write(&d.join("bad.ctt"), &bytes);
        let needles = ["bad.ctt", "fix:"];
        let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> =
            vec![&"render", &scene, &"-o", &png, &"--table", &t];
        for f in &TINY {
            args.push(f);
        }
        fails(what, &args, &needles, &[&png]);
        fails(
            what,
            &[&"fit", &"--table", &t, &"-o", &ctf],
            &needles,
            &[&ctf],
        );
        // merge and --resume read partial tables through the same checks
        let merged = d.join("merged.ctt");
        fails(what, &[&"merge", &t, &"-o", &merged], &needles, &[&merged]);
        fails(
            what,
            &[&"precompute", &"--grid", &"ci", &"--resume", &"-o", &t],
            &needles,
            &[],
        );
    }
    // A shard (a valid but incomplete table) cannot be rendered.
    let part = d.join("part.ctt");
    let (code, _, err) = run(&[
        &"precompute",
        &"--grid",
        &"ci",
        &"--shard",
        &"0/2",
        &"-o",
        &part,
    ]);
    assert_eq!(code, 0, "{err}");
    let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> =
        vec![&"render", &scene, &"-o", &png, &"--table", &part];
    for f in &TINY {
        args.push(f);
    }
    fails(
        "incomplete",
        &args,
        &["part.ctt", "cells", "incomplete", "precompute --resume"],
        &[&png],
    );
    // A missing table is an I/O error naming it.
    let nope = d.join("nope.ctt");
    let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> =
        vec![&"render", &scene, &"-o", &png, &"--table", &nope];
    for f in &TINY {
        args.push(f);
    }
    fails("missing", &args, &["nope.ctt"], &[&png]);
}

#[test]
fn fit_files_corrupt_truncated_and_the_wrong_kind() {
    let d = dir("ctf");
    let png = d.join("out.png");
    let scene = repo("scenes/sphere.toml");
    let good = std::fs::read(repo("data/transport-fit.ctf")).unwrap();
    let mut cases = corruptions(&good);
    cases.push((
        "a table given as a fit",
        std::fs::read(repo("data/transport-ci.ctt")).unwrap(),
    ));
    for (what, bytes) in cases {
        let f = write(&d.join("bad.ctf"), &bytes);
        let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![
            &"render",
            &scene,
            &"-o",
            &png,
            &"--table",
            &f,
            &"--set",
            &"render.transport=\"fit\"",
        ];
        for a in &TINY {
            args.push(a);
        }
        fails(what, &args, &["bad.ctf", "fix:"], &[&png]);
        fails(
            what,
            &[
                &"fit",
                &"--table",
                &repo("data/transport-ci.ctt"),
                &"--fit",
                &f,
                &"--report",
            ],
            &["bad.ctf", "fix:"],
            &[],
        );
    }
}

#[test]
fn optics_tables_corrupt_truncated_wrong_counts() {
    let d = dir("cot");
    let png = d.join("out.png");
    // A valid file to corrupt: a small table written by `optics dsd -o`.
    let good_path = d.join("good.cot");
    let (code, _, err) = run(&[
        &"optics",
        &"dsd",
        &"--wavelengths-nm",
        &"550",
        &"-o",
        &good_path,
    ]);
    assert_eq!(code, 0, "{err}");
    let good = std::fs::read(&good_path).unwrap();
    let mut cases = corruptions(&good);
    let mut counts = good.clone();
    counts[16..20].copy_from_slice(&u32::MAX.to_le_bytes());
    cases.push(("absurd angle count", counts));
    for (what, bytes) in cases {
        write(&d.join("bad.cot"), &bytes);
        let scene = write(
            &d.join("s.toml"),
            b"[cloud]\nshape = \"sphere\"\noptics_table = \"bad.cot\"\n",
        );
        let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&"render", &scene, &"-o", &png];
        for a in &TINY {
            args.push(a);
        }
        fails(what, &args, &["bad.cot", "fix:"], &[&png]);
    }
    // One wavelength where the renderer needs three (R, G, B).
    let scene = write(
        &d.join("s.toml"),
        b"[cloud]\nshape = \"sphere\"\noptics_table = \"good.cot\"\n",
    );
    let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&"render", &scene, &"-o", &png];
    for a in &TINY {
        args.push(a);
    }
    fails(
        "one wavelength",
        &args,
        &["good.cot", "wavelengths_nm", "needs 3", "fix:"],
        &[&png],
    );
}

#[test]
fn precompute_grid_files_malformed_and_absurd() {
    let d = dir("grid");
    let out = d.join("out.ctt");
    let base = "phase = \"hg:0.85\"\nn_phi_v = 2\nn_psi = 2\nn_phi_l = 2\nn_d = 2\nn_t = 2\n\
                t_min = 0.5\nt_max = 8.0\nmax_paths = 4\nmin_paths = 2\ntarget_rel_ci = 0.05\n";
    let cases: Vec<(&str, String, &[&str])> = vec![
        // 512⁵ entries used to abort on a 5 PB allocation.
        (
            "absurd grid",
            base.replace(
                "n_phi_v = 2\nn_psi = 2\nn_phi_l = 2\nn_d = 2\nn_t = 2",
                "n_phi_v = 512\nn_psi = 512\nn_phi_l = 512\nn_d = 512\nn_t = 512",
            ),
            &["grid", "table entries", "fix:"],
        ),
        (
            "axis too long",
            base.replace("n_d = 2", "n_d = 100000"),
            &["grid.n_d", "100000", "fix:"],
        ),
        (
            "missing field",
            "phase = \"iso\"\n".into(),
            &["missing field"],
        ),
        (
            "nan range",
            base.replace("t_min = 0.5", "t_min = nan"),
            &["grid.t_min", "fix:"],
        ),
        (
            "inf range",
            base.replace("t_max = 8.0", "t_max = inf"),
            &["t_min/t_max", "fix:"],
        ),
        (
            "bad phase",
            base.replace("hg:0.85", "hg:5"),
            &["phase", "fix:"],
        ),
        (
            "wrong type",
            base.replace("n_t = 2", "n_t = \"two\""),
            &["n_t"],
        ),
        ("unknown field", format!("{base}extra = 1\n"), &["extra"]),
    ];
    for (what, text, needles) in cases {
        let g = write(&d.join("grid.toml"), text.as_bytes());
        fails(
            what,
            &[&"precompute", &"--grid", &g, &"-o", &out],
            needles,
            &[&out],
        );
    }
}

#[test]
fn compare_images_truncated_wrong_sizes_missing_layers() {
    let d = dir("compare");
    let heat = d.join("heat.png");
    let mask = d.join("mask.exr");
    let (a, small, png) = (d.join("a.exr"), d.join("small.exr"), d.join("a.png"));
    // Images written by the library (a render would cost seconds of Mie).
    for (w, exr, png) in [(8, &a, Some(&png)), (4, &small, None)] {
        let mut film = Film::new(w, 6).unwrap();
        let id = film.add_layer("", &["R", "G", "B", "A"]).unwrap();
        let g = film.add_layer("group.2", &["R", "G", "B"]).unwrap();
        for y in 0..6 {
            for x in 0..w {
                let v = 0.1 + 0.01 * (x + w * y) as f32;
                film.layer_mut(id).set_pixel(x, y, &[v, v, v, 1.0]);
                film.layer_mut(g).set_pixel(x, y, &[v, 0.5 * v, 0.0]);
            }
        }
        write_exr(exr, &film).unwrap();
        if let Some(p) = png {
            write_png_srgb8(p, film.layer(id)).unwrap();
        }
    }
    let exr_bytes = std::fs::read(&a).unwrap();
    let png_bytes = std::fs::read(&png).unwrap();
    let tr_exr = write(&d.join("tr.exr"), &exr_bytes[..exr_bytes.len() / 2]);
    let hd_exr = write(&d.join("hd.exr"), &exr_bytes[..40]);
    let tr_png = write(&d.join("tr.png"), &png_bytes[..png_bytes.len() / 2]);
    let hd_png = write(&d.join("hd.png"), &png_bytes[..20]);
    let tiny = write(&d.join("tiny.exr"), &exr_bytes[..3]);
    let text = write(&d.join("text.exr"), b"not an image at all\n");
    let outs = [&*heat, &*mask];
    let cmp = |what: &str, extra: &[&dyn AsRef<std::ffi::OsStr>], needles: &[&str]| {
        let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&"compare"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&[&"--heatmap", &heat, &"--error-mask", &mask]);
        fails(what, &args, needles, &outs);
    };
    cmp(
        "truncated EXR as A",
        &[&tr_exr, &a],
        &["tr.exr", "truncated"],
    );
    cmp(
        "truncated EXR as B",
        &[&a, &tr_exr],
        &["tr.exr", "truncated"],
    );
    cmp("EXR header only", &[&hd_exr, &a], &["hd.exr"]);
    cmp("truncated PNG", &[&tr_png, &png], &["tr.png", "PNG"]);
    cmp("PNG signature only", &[&png, &hd_png], &["hd.png", "PNG"]);
    cmp("3-byte file", &[&tiny, &a], &["tiny.exr", "too short"]);
    cmp(
        "not an image",
        &[&text, &a],
        &["text.exr", "neither OpenEXR nor PNG"],
    );
    cmp(
        "sizes differ",
        &[&small, &a],
        &["small.exr", "size", "fix:"],
    );
    cmp(
        "variance of another size",
        &[&a, &a, &"--var", &small],
        &["small.exr", "variance", "fix:"],
    );
    cmp(
        "mask of another size",
        &[&a, &a, &"--mask", &small],
        &["small.exr", "mask", "fix:"],
    );
    cmp(
        "missing layer",
        &[&a, &a, &"--layer", &"group.99"],
        &["a.exr", "group.99", "no such layer", "fix:"],
    );
    cmp(
        "missing variance layer",
        &[&a, &a, &"--var", &a, &"--var-layer", &"nope"],
        &["nope", "no such layer"],
    );
    cmp(
        "missing channel",
        &[&a, &a, &"--channels", &"R,X"],
        &["channel \"X\"", "fix:"],
    );
    cmp(
        "PNG has only the main layer",
        &[&png, &a, &"--layer", &"group.2"],
        &["a.png", "group.2", "no such layer"],
    );
    cmp("missing file", &[&d.join("nope.exr"), &a], &["nope.exr"]);
}

/// Flags of every subcommand: out-of-range, NaN, malformed, and output
/// paths in directories that do not exist (the check runs before any work,
/// so a render with a bad PNG path does not leave its EXR behind).
#[test]
fn cli_flags_of_every_subcommand() {
    let d = dir("flags");
    let scene = repo("scenes/sphere.toml");
    let (png, exr, ctt) = (d.join("o.png"), d.join("o.exr"), d.join("o.ctt"));
    let nodir = d.join("no-such-dir");
    let (np, ne) = (nodir.join("o.png"), nodir.join("o.exr"));
    let table = repo("data/transport-ci.ctt");
    let (cot, ctf) = (d.join("o.cot"), d.join("o.ctf"));
    let (nodir_ctt, nodir_obj) = (nodir.join("o.ctt"), nodir.join("o.obj"));
    let nope_ctt = d.join("nope.ctt");
    type Case<'a> = (&'a str, Vec<&'a dyn AsRef<std::ffi::OsStr>>, Vec<&'a str>);
    let cases: Vec<Case> = vec![
        (
            "--threads 0",
            vec![&"--threads", &"0", &"info"],
            vec!["--threads"],
        ),
        (
            "--threads absurd",
            vec![&"--threads", &"100000", &"info"],
            vec!["--threads", "at most"],
        ),
        ("unknown subcommand", vec![&"rendr"], vec!["rendr"]),
        // render
        (
            "render no output",
            vec![&"render", &scene],
            vec!["-o/--exr"],
        ),
        (
            "render width 0",
            vec![&"render", &scene, &"-o", &png, &"--width", &"0"],
            vec!["--width"],
        ),
        (
            "render absurd size",
            vec![
                &"render",
                &scene,
                &"-o",
                &png,
                &"--width",
                &"99999",
                &"--height",
                &"99999",
            ],
            vec!["--width/--height"],
        ),
        (
            "render width negative",
            vec![&"render", &scene, &"-o", &png, &"--width=-3"],
            vec!["--width"],
        ),
        (
            "render time nan",
            vec![&"render", &scene, &"-o", &png, &"--time", &"nan"],
            vec!["--time"],
        ),
        (
            "render aov group",
            vec![&"render", &scene, &"-o", &png, &"--aov-group", &"99"],
            vec!["--aov-group", "fix:"],
        ),
        (
            "render bad PNG dir leaves no EXR",
            vec![&"render", &scene, &"--exr", &exr, &"-o", &np],
            vec!["-o", "does not exist"],
        ),
        (
            "render bad EXR dir leaves no PNG",
            vec![&"render", &scene, &"--exr", &ne, &"-o", &png],
            vec!["--exr", "does not exist"],
        ),
        (
            "render output is a directory",
            vec![&"render", &scene, &"-o", &d],
            vec!["-o", "is a directory"],
        ),
        // reference
        (
            "reference spp 1",
            vec![&"reference", &scene, &"--spp", &"1", &"-o", &exr],
            vec!["--spp", "fix:"],
        ),
        (
            "reference time nan",
            vec![&"reference", &scene, &"--time-s", &"nan", &"-o", &exr],
            vec!["--time-s"],
        ),
        (
            "reference target 0",
            vec![&"reference", &scene, &"--target-rel-err", &"0", &"-o", &exr],
            vec!["--target-rel-err"],
        ),
        (
            "reference conflicting stops",
            vec![
                &"reference",
                &scene,
                &"--spp",
                &"4",
                &"--time-s",
                &"3",
                &"-o",
                &exr,
            ],
            vec!["--spp"],
        ),
        (
            "reference bad output dir",
            vec![&"reference", &scene, &"--spp", &"2", &"-o", &ne],
            vec!["-o", "does not exist"],
        ),
        // precompute, merge, fit
        (
            "precompute preset",
            vec![&"precompute", &"--grid", &"huge", &"-o", &ctt],
            vec!["--grid", "fix:"],
        ),
        (
            "precompute shard",
            vec![
                &"precompute",
                &"--grid",
                &"ci",
                &"--shard",
                &"2/2",
                &"-o",
                &ctt,
            ],
            vec!["--shard", "fix:"],
        ),
        (
            "precompute checkpoint nan",
            vec![
                &"precompute",
                &"--grid",
                &"ci",
                &"--checkpoint-every-s",
                &"nan",
                &"-o",
                &ctt,
            ],
            vec!["--checkpoint-every-s"],
        ),
        (
            "precompute bad dir",
            vec![&"precompute", &"--grid", &"ci", &"-o", &nodir_ctt],
            vec!["-o", "does not exist"],
        ),
        (
            "merge missing part",
            vec![&"merge", &nope_ctt, &"-o", &ctt],
            vec!["nope.ctt"],
        ),
        (
            "fit max-iter 0",
            vec![&"fit", &"--table", &table, &"-o", &ctf, &"--max-iter", &"0"],
            vec!["max_iter"],
        ),
        // optics
        (
            "mie x nan",
            vec![&"optics", &"mie", &"--x", &"nan", &"--m", &"1.33,0"],
            vec!["--x"],
        ),
        (
            "mie x absurd",
            vec![&"optics", &"mie", &"--x", &"1e9", &"--m", &"1.33,0"],
            vec!["--x", "fix:"],
        ),
        (
            "mie m one number",
            vec![&"optics", &"mie", &"--x", &"1", &"--m", &"1.33"],
            vec!["--m", "fix:"],
        ),
        (
            "mie m gain",
            vec![&"optics", &"mie", &"--x", &"1", &"--m", &"1.33,0.1"],
            vec!["--m", "fix:"],
        ),
        (
            "mie angle 200",
            vec![
                &"optics",
                &"mie",
                &"--x",
                &"1",
                &"--m",
                &"1.33,0",
                &"--angles-deg",
                &"200",
            ],
            vec!["--angles-deg"],
        ),
        (
            "dsd re inf",
            vec![&"optics", &"dsd", &"--re-um", &"inf", &"-o", &cot],
            vec!["--re-um"],
        ),
        (
            "dsd wavelength",
            vec![&"optics", &"dsd", &"--wavelengths-nm", &"10", &"-o", &cot],
            vec!["--wavelengths-nm", "fix:"],
        ),
        (
            "dsd truncation",
            vec![&"optics", &"dsd", &"--truncate-deg", &"200", &"-o", &cot],
            vec!["--truncate-deg", "fix:"],
        ),
        // slab, plot-slab
        (
            "slab phase",
            vec![&"slab", &"--phase", &"foo", &"--tau", &"1", &"--mu-l", &"1"],
            vec!["--phase", "fix:"],
        ),
        (
            "slab tau absurd",
            vec![
                &"slab", &"--phase", &"iso", &"--tau", &"1e300", &"--mu-l", &"1",
            ],
            vec!["--tau"],
        ),
        (
            "slab mu-l 0",
            vec![&"slab", &"--phase", &"iso", &"--tau", &"1", &"--mu-l", &"0"],
            vec!["--mu-l", "fix:"],
        ),
        (
            "slab mu-l nan",
            vec![
                &"slab", &"--phase", &"iso", &"--tau", &"1", &"--mu-l", &"nan",
            ],
            vec!["--mu-l"],
        ),
        (
            "slab view",
            vec![
                &"slab", &"--phase", &"iso", &"--tau", &"1", &"--mu-l", &"1", &"--view", &"2,0,0",
            ],
            vec!["--view", "fix:"],
        ),
        (
            "plot-slab n",
            vec![&"plot-slab", &"fluxes", &"-o", &png, &"--n", &"0"],
            vec!["--n"],
        ),
        (
            "plot-slab d > t",
            vec![&"plot-slab", &"bsdf", &"-o", &png, &"--d-m", &"5000"],
            vec!["--d-m"],
        ),
        // mesh, lightmaps
        (
            "mesh time",
            vec![&"mesh", &scene, &"--time", &"inf"],
            vec!["--time"],
        ),
        (
            "mesh bad dir",
            vec![&"mesh", &scene, &"-o", &nodir_obj],
            vec!["o.obj"],
        ),
        (
            "lightmaps time",
            vec![&"lightmaps", &scene, &"--time", &"nan"],
            vec!["--time"],
        ),
        // compare
        (
            "compare abs nan",
            vec![&"compare", &table, &table, &"--abs", &"nan"],
            vec!["--abs"],
        ),
        (
            "compare alpha",
            vec![&"compare", &table, &table, &"--alpha", &"1.5"],
            vec!["--alpha"],
        ),
        (
            "compare flip mode",
            vec![&"compare", &table, &table, &"--flip", &"maybe"],
            vec!["--flip", "fix:"],
        ),
        (
            "compare bad heatmap dir",
            vec![&"compare", &table, &table, &"--heatmap", &np],
            vec!["--heatmap", "does not exist"],
        ),
    ];
    for (what, args, needles) in &cases {
        fails(what, args, needles, &[&png, &exr, &ctt]);
    }
}
