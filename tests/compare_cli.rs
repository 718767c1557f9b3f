//! The `cloudref compare` command: exit codes (0 pass, 1 fail, 2 error),
//! JSON, heatmap and error-mask outputs, clear errors, no partial files.

use cloudref::film::{read_exr, read_png, write_exr, write_png_srgb8, Film, Layer, PngDomain};
use cloudref::rng::Rng;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cloudref-cmp-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&dyn AsRef<std::ffi::OsStr>]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cloudref"))
        .arg("compare")
        .args(args.iter().map(|a| a.as_ref()))
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Arguments of one bad invocation, and what its error must mention.
type Case = (Vec<Box<dyn AsRef<std::ffi::OsStr>>>, Vec<&'static str>);

fn gauss(r: &mut Rng) -> f64 {
    let (u, v) = (r.f64_open0(), r.f64());
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// A smooth RGBA "cloud" reference, a test image with a bias in one corner,
/// and a noisy estimate of the reference with its variance of the mean.
/// Writes `ref.exr` (layers: default RGBA, "single"), `test.exr`,
/// `mc.exr` + `mc_var.exr`, `mask.png`, `ref.png`, `test.png` into `dir`.
fn write_example(dir: &Path) {
    let (w, h) = (96usize, 64usize);
    let truth = |x: usize, y: usize, c: usize| {
        let (u, v) = (x as f64 / w as f64 - 0.5, y as f64 / h as f64 - 0.5);
        let d = (u * u * 3.0 + v * v * 6.0).sqrt();
        let cloud = (1.0 - d * 1.8).max(0.0);
        [
            0.35 + 0.9 * cloud,
            0.45 + 0.85 * cloud,
            0.75 + 0.6 * cloud,
            1.0,
        ][c]
    };
    let layer = |name: &str, f: &dyn Fn(usize, usize, usize) -> f64, chans: &[&str]| {
        let mut l = Layer::new(name, chans, w, h).unwrap();
        for c in 0..chans.len() {
            for y in 0..h {
                for x in 0..w {
                    l.set(x, y, c, f(x, y, c) as f32);
                }
            }
        }
        l
    };
    let rgba = ["R", "G", "B", "A"];
    let mut reff = Film::new(w, h).unwrap();
    reff.push_layer(layer("", &truth, &rgba)).unwrap();
    reff.push_layer(layer("single", &|x, y, c| 0.3 * truth(x, y, c), &rgba[..3]))
        .unwrap();
    reff.set_attribute("scene", "synthetic");
    write_exr(dir.join("ref.exr"), &reff).unwrap();
    // Test: the reference plus a 2 % error in the top-left 12×8 corner.
    let test = |x: usize, y: usize, c: usize| {
        let t = truth(x, y, c);
        if x < 12 && y < 8 && c < 3 {
            t * 1.02
        } else {
            t
        }
    };
    let mut tf = Film::new(w, h).unwrap();
    tf.push_layer(layer("", &test, &rgba)).unwrap();
    tf.push_layer(layer("single", &|x, y, c| 0.3 * truth(x, y, c), &rgba[..3]))
        .unwrap();
    write_exr(dir.join("test.exr"), &tf).unwrap();
    // Monte-Carlo estimate of the truth: mean of 4096 samples with
    // per-sample sd 0.1 · value; variance of the mean = (0.1 v)² / 4096.
    let mut rng = Rng::new(2026);
    let noise: Vec<f64> = (0..w * h * 4).map(|_| gauss(&mut rng)).collect();
    let sd = |x: usize, y: usize, c: usize| {
        if c < 3 {
            0.1 * truth(x, y, c) / 64.0
        } else {
            0.0
        }
    };
    let mc =
        |x: usize, y: usize, c: usize| truth(x, y, c) + sd(x, y, c) * noise[(y * w + x) * 4 + c];
    let mut mf = Film::new(w, h).unwrap();
    mf.push_layer(layer("", &mc, &rgba)).unwrap();
    write_exr(dir.join("mc.exr"), &mf).unwrap();
    let mut vf = Film::new(w, h).unwrap();
    vf.push_layer(layer("", &|x, y, c| sd(x, y, c).powi(2), &rgba))
        .unwrap();
    write_exr(dir.join("mc_var.exr"), &vf).unwrap();
    // Mask: everything but the biased corner.
    let m = layer(
        "",
        &|x, y, _| if x < 12 && y < 8 { 0.0 } else { 1.0 },
        &["Y"],
    );
    write_png_srgb8(dir.join("mask.png"), &m).unwrap();
    // PNGs of reference and test (display values: clamp to [0, 1]).
    let disp_ref = |x, y, c| (truth(x, y, c) / 1.6).min(1.0);
    let disp_test = |x, y, c| (test(x, y, c) / 1.6).min(1.0);
    write_png_srgb8(dir.join("ref.png"), &layer("", &disp_ref, &rgba[..3])).unwrap();
    write_png_srgb8(dir.join("test.png"), &layer("", &disp_test, &rgba[..3])).unwrap();
}

#[test]
fn exit_codes_json_and_outputs() {
    let d = tmp("codes");
    write_example(&d);
    let (r, t) = (d.join("ref.exr"), d.join("test.exr"));
    // Identical: pass.
    let (code, out, _) = run(&[&r, &r]);
    assert_eq!(code, 0, "{out}");
    assert!(out.trim_end().ends_with("result: PASS"), "{out}");
    // 96 corner pixels differ by 2 %: fail exactly, pass with --rel 0.03.
    let (code, out, _) = run(&[&t, &r]);
    assert_eq!(code, 1);
    assert!(out.contains("96 of 6144 pixels fail"), "{out}");
    let (code, _, _) = run(&[&t, &r, &"--rel", &"0.03"]);
    assert_eq!(code, 0);
    let (code, _, _) = run(&[&t, &r, &"--rel", &"0.01", &"--max-failing-pixels", &"96"]);
    assert_eq!(code, 0);
    // The mask hides the corner.
    let (code, out, _) = run(&[&t, &r, &"--mask", &d.join("mask.png")]);
    assert_eq!(code, 0, "{out}");
    // Layers other than the default, by name.
    let (code, _, _) = run(&[&t, &r, &"--layer", &"single"]);
    assert_eq!(code, 0);
    // JSON with heatmap and error mask.
    let (hm, em) = (d.join("heat.png"), d.join("err.exr"));
    let (code, out, err) = run(&[
        &t,
        &r,
        &"--abs",
        &"1e-3",
        &"--json",
        &"--heatmap",
        &hm,
        &"--error-mask",
        &em,
        &"--percentile",
        &"99.9",
    ]);
    assert_eq!(code, 1, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["pass"], false);
    assert_eq!(v["tolerance"]["failing_pixels"], 96);
    assert_eq!(v["files"]["a_format"], "exr");
    assert_eq!(v["channels"].as_array().unwrap().len(), 4);
    assert_eq!(v["channels"][3]["name"], "A");
    assert_eq!(v["channels"][0]["abs"]["percentiles"][3]["p"], 99.9);
    assert!(v["flip"]["mean"].as_f64().unwrap() > 0.0);
    assert_eq!(v["flip"]["mode"], "hdr");
    let heat = read_png(&hm, PngDomain::Code).unwrap();
    assert_eq!(
        (heat.width(), heat.height(), heat.channel_count()),
        (96, 64, 3)
    );
    // Top-left (max error) is Magma's top colour, a pixel elsewhere its bottom.
    assert!(heat.get(0, 0, 0) > 0.95 && heat.get(50, 50, 0) < 0.05);
    let mask = read_exr(&em).unwrap();
    let names: Vec<&str> = mask.layers().iter().map(|l| l.name()).collect();
    assert_eq!(names, ["fail", "included", "abs", "rel", "ulps", "flip"]);
    let fail = mask.layer_by_name("fail").unwrap();
    assert_eq!(fail.data().iter().sum::<f32>(), 96.0);
    assert_eq!(fail.get(11, 7, 0), 1.0);
    assert_eq!(fail.get(12, 7, 0), 0.0);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn z_test_from_the_command_line() {
    let d = tmp("z");
    write_example(&d);
    let (r, t, mc, var) = (
        d.join("ref.exr"),
        d.join("test.exr"),
        d.join("mc.exr"),
        d.join("mc_var.exr"),
    );
    // The exact image against the noisy MC estimate with its variance: pass.
    let (code, out, _) = run(&[&r, &mc, &"--var", &var]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("z-test") && out.contains("PASS"), "{out}");
    // The biased image (z = 0.02 / 0.0015625 = 12.8 in the corner): 3 · 96 of
    // 24 576 pixel-channels fail (98.8 % pass < 99.75 %): FAIL.
    let (code, out, _) = run(&[&t, &mc, &"--var", &var, &"--json"]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let failed = v["z_test"]["tested"].as_u64().unwrap() - v["z_test"]["passed"].as_u64().unwrap();
    assert!((288..=290).contains(&failed), "{failed}");
    // ... and passes once the corner is masked out.
    let (code, _, _) = run(&[&t, &mc, &"--var", &var, &"--mask", &d.join("mask.png")]);
    assert_eq!(code, 0);
    // Mean and variance in one file: the variance as layer "var".
    let mut both = read_exr(&mc).unwrap();
    let v = read_exr(&var)
        .unwrap()
        .into_layers()
        .remove(0)
        .renamed("var")
        .unwrap();
    both.push_layer(v).unwrap();
    let mv = d.join("mc_and_var.exr");
    write_exr(&mv, &both).unwrap();
    let (code, out, _) = run(&[&r, &mv, &"--var", &mv, &"--var-layer", &"var", &"--json"]);
    assert_eq!(code, 0, "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["z_test"]["tested"], 96 * 64 * 4);
    // "var" is the conventional name (film::variance_layer_name): found
    // without --var-layer. Had the mean layer (≈ 1) been taken as the
    // variance, |z| would be ≈ 0.02 and the biased corner would pass.
    let mcv = mv.clone();
    let (code, out, _) = run(&[&t, &mcv, &"--var", &mcv, &"--json"]);
    assert_eq!(
        code, 1,
        "the biased corner must fail against the variance in \"var\""
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let failed = v["z_test"]["tested"].as_u64().unwrap() - v["z_test"]["passed"].as_u64().unwrap();
    assert!((288..=290).contains(&failed), "{failed}");
    let (code, _, err) = run(&[&r, &mcv, &"--var", &mcv, &"--var-layer", &"nope"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("layer \"nope\"") && err.contains("\"var\""),
        "{err}"
    );
    // Channels subset: only R and G are tested.
    let (code, out, _) = run(&[&t, &mc, &"--var", &var, &"--channels", &"R,G", &"--json"]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["z_test"]["tested"], 96 * 64 * 2);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn png_inputs_use_code_values_and_ldr_flip() {
    let d = tmp("png");
    write_example(&d);
    let (r, t) = (d.join("ref.png"), d.join("test.png"));
    let (code, out, _) = run(&[&t, &r, &"--json"]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["flip"]["mode"], "ldr");
    assert_eq!(v["files"]["png_domain"], "code");
    // Errors are multiples of one code step, 1/255.
    let max = (0..3)
        .map(|c| v["channels"][c]["abs"]["max"].as_f64().unwrap() * 255.0)
        .fold(0.0, f64::max);
    assert!(
        (max - max.round()).abs() < 1e-4 && max.round() >= 1.0,
        "{max}"
    );
    let (code, _, _) = run(&[&t, &r, &"--abs", &(max.round() / 255.0 + 1e-6).to_string()]);
    assert_eq!(code, 0);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_inputs_exit_2_with_clear_messages_and_no_partial_files() {
    let d = tmp("bad");
    write_example(&d);
    let (r, hm) = (d.join("ref.exr"), d.join("heat.png"));
    let cases: Vec<Case> = vec![
        (
            vec![Box::new(d.join("missing.exr")), Box::new(r.clone())],
            vec!["missing.exr"],
        ),
        (
            vec![Box::new(d.join("ref.png")), Box::new(r.clone())],
            vec!["ref.png", "lacks channel A", "--channels"],
        ),
        (
            vec![
                Box::new(d.join("ref.png")),
                Box::new(r.clone()),
                Box::new("--channels"),
                Box::new("R,G,B"),
                Box::new("--png-domain"),
                Box::new("linear"),
            ],
            vec![],
        ),
        (
            vec![
                Box::new(r.clone()),
                Box::new(r.clone()),
                Box::new("--layer"),
                Box::new("nope"),
            ],
            vec!["ref.exr", "layer \"nope\"", "\"single\""],
        ),
        (
            vec![
                Box::new(r.clone()),
                Box::new(r.clone()),
                Box::new("--alpha"),
                Box::new("2"),
            ],
            vec!["--alpha"],
        ),
        (
            vec![
                Box::new(r.clone()),
                Box::new(r.clone()),
                Box::new("--flip"),
                Box::new("maybe"),
            ],
            vec!["--flip"],
        ),
        (
            vec![
                Box::new(r.clone()),
                Box::new(r.clone()),
                Box::new("--var"),
                Box::new(d.join("mask.png")),
            ],
            vec!["mask.png", "lacks channel R"],
        ),
        (
            vec![
                Box::new(r.clone()),
                Box::new(r.clone()),
                Box::new("--abs"),
                Box::new("x"),
            ],
            vec!["--abs"],
        ),
    ];
    // A size mismatch.
    let mut small = Film::new(5, 5).unwrap();
    small.add_layer("", &["R", "G", "B", "A"]).unwrap();
    write_exr(d.join("small.exr"), &small).unwrap();
    let mut cases = cases;
    cases.push((
        vec![Box::new(d.join("small.exr")), Box::new(r.clone())],
        vec!["small.exr", "5x5", "96x64"],
    ));
    std::fs::write(d.join("junk.exr"), b"not an image at all").unwrap();
    cases.push((
        vec![Box::new(d.join("junk.exr")), Box::new(r.clone())],
        vec!["junk.exr", "neither"],
    ));
    for (args, needles) in cases {
        let mut a: Vec<&dyn AsRef<std::ffi::OsStr>> = args.iter().map(|b| b.as_ref()).collect();
        a.push(&"--heatmap");
        a.push(&hm);
        let (code, out, err) = run(&a);
        if needles.is_empty() {
            // The linear-domain PNG against the EXR is a valid comparison.
            assert!(code == 0 || code == 1, "{err}");
            std::fs::remove_file(&hm).unwrap();
            continue;
        }
        assert_eq!(code, 2, "stdout {out} stderr {err}");
        for n in needles {
            assert!(err.contains(n), "{n:?} not in {err:?}");
        }
        assert!(!err.contains("panicked"), "{err}");
        assert!(!hm.exists(), "heatmap written despite the error");
    }
    let leftovers: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// Writes the example images of docs/validation.md into
/// `target/compare-example/`. Run with
/// `cargo test --release --test suite -- --ignored compare_cli::write_compare_example`.
#[test]
#[ignore]
fn write_compare_example() {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/compare-example");
    std::fs::create_dir_all(&d).unwrap();
    write_example(&d);
    println!("wrote {}", d.display());
}
