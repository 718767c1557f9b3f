//! The GPU backend (docs/gpu.md): the stage test (the WGSL kernel fed the
//! CPU-built inputs against the CPU kernel, every shipped scene at 96×72,
//! layer by layer), the scenes the GPU kernel refuses, and the fallback of
//! `--backend auto` with no Vulkan driver.
//!
//! A test that needs an adapter fails when `CI` is set and none is found;
//! elsewhere it prints how to install one (lavapipe) and returns.

use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;

use cloudref::film::Film;
use cloudref::gpu::Backend;
use cloudref::render::{render_with, Assets, RenderOutput, RenderSettings};
use cloudref::scene::Scene;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Whether a GPU adapter is usable: panics under `CI` when not.
fn have_gpu() -> bool {
    static P: OnceLock<Result<String, String>> = OnceLock::new();
    let p = P.get_or_init(|| {
        cloudref::gpu::probe().map(|i| {
            format!(
                "{} ({})",
                i.adapter.unwrap_or_default(),
                i.driver.unwrap_or_default()
            )
        })
    });
    match p {
        Ok(name) => {
            eprintln!("GPU adapter: {name}");
            true
        }
        Err(why) if std::env::var_os("CI").is_some() => {
            panic!(
                "CI is set and no GPU adapter is usable: {why}; {}",
                cloudref::gpu::INSTALL_HINT
            )
        }
        Err(why) => {
            eprintln!(
                "skipped: no GPU adapter ({why}); {}",
                cloudref::gpu::INSTALL_HINT
            );
            false
        }
    }
}

fn assets(s: &Scene) -> Assets {
    Assets::prepare(s, None).unwrap()
}

fn scene(name: &str) -> Scene {
    Scene::load(root().join("scenes").join(name)).unwrap()
}

fn render(s: &Scene, a: &Assets, backend: Backend) -> cloudref::Result<RenderOutput> {
    render_sized(s, a, backend, 96, 72)
}

fn render_sized(
    s: &Scene,
    a: &Assets,
    backend: Backend,
    width: u32,
    height: u32,
) -> cloudref::Result<RenderOutput> {
    let st = RenderSettings {
        width: Some(width),
        height: Some(height),
        backend,
        // the stage form: the GPU kernel fed the CPU's light maps
        gpu_maps: cloudref::gpu::MapsOn::Cpu,
        ..RenderSettings::default()
    };
    render_with(s, &st, a)
}

/// Distance in units in the last place between two f32 (0 for equal bits).
fn ulps(a: f32, b: f32) -> u64 {
    let key = |x: f32| {
        let b = x.to_bits() as i64;
        if b < 0x8000_0000 {
            b
        } else {
            0x8000_0000 - b
        }
    };
    (key(a) - key(b)).unsigned_abs()
}

/// One layer's comparison: values that differ, max ULP, values more than
/// 64 ULP apart, max relative difference (over max(|a|, |b|, 10⁻⁶)), and
/// the layer's value count.
struct Diff {
    layer: String,
    differ: usize,
    max_ulps: u64,
    far: usize,
    max_rel: f64,
    total: usize,
}

fn layer_diffs(cpu: &Film, gpu: &Film) -> Vec<Diff> {
    let mut v = Vec::new();
    for l in cpu.layers() {
        let g = gpu
            .layer_by_name(l.name())
            .unwrap_or_else(|| panic!("the GPU film lacks layer {:?}", l.name()));
        assert_eq!(g.channels(), l.channels(), "layer {:?}", l.name());
        let mut d = Diff {
            layer: l.name().to_string(),
            differ: 0,
            max_ulps: 0,
            far: 0,
            max_rel: 0.0,
            total: l.data().len(),
        };
        for (a, b) in l.data().iter().zip(g.data()) {
            if a.to_bits() != b.to_bits() {
                let u = ulps(*a, *b);
                d.differ += 1;
                d.max_ulps = d.max_ulps.max(u);
                d.far += (u > 64) as usize;
                let (a, b) = (*a as f64, *b as f64);
                d.max_rel = d
                    .max_rel
                    .max((a - b).abs() / a.abs().max(b.abs()).max(1e-6));
            }
        }
        v.push(d);
    }
    v
}

/// The stage test: every layer of every shipped scene the GPU kernel
/// evaluates, against the CPU kernel, must be byte-identical (96×72, the
/// scenes with a Hypertexture 48×36). On Vulkan the
/// kernel reaches the driver as SPIR-V whose every float operation is
/// `NoContraction` (`gpu_shader` = `spirv-exact`), so the driver may not
/// fuse or regroup the CPU's order of operations.
#[test]
fn stage_gpu_kernel_matches_the_cpu_kernel_bit_for_bit() {
    if !have_gpu() {
        return;
    }
    let mut names: Vec<String> = std::fs::read_dir(root().join("scenes"))
        .unwrap()
        .filter_map(|e| {
            let n = e.unwrap().file_name().into_string().unwrap();
            n.ends_with(".toml").then_some(n)
        })
        .collect();
    names.sort();
    let mut evaluated = Vec::new();
    // The slab seen toward the sun (the forward cone of the truncated order
    // 1 inside the view), and the paper's eq. 1 on it.
    let toward_sun = [
        ("sun.elevation_deg", "60.0"),
        ("sun.azimuth_deg", "90.0"),
        ("camera.position", "[0.0, 500.0, 0.0]"),
        ("camera.look_at", "[0.0, 1366.0, 500.0]"),
        ("camera.fov_deg", "16.0"),
    ];
    let mut paper = toward_sun.to_vec();
    paper.push(("render.order1", "\"paper\""));
    let path = root().join("scenes/slab.toml");
    // every light single-scattered, seen from below: the sky light's
    // forward cone is in the view; the sky and ground lights' searches
    // capped below the sun's (each light's own cap), their maps smaller
    // than the sun's (each light's own map size)
    let all_lights = [
        ("render.order1_lights", "\"all\""),
        ("render.diffuse_iterations", "2"),
        ("render.diffuse_lightmap_resolution", "200"),
    ];
    let density = [
        ("render.order1_attenuation", "\"density\""),
        ("render.order1_lights", "\"all\""),
    ];
    let finite = [
        ("render.model", "\"finite\""),
        ("render.search", "\"anderson\""),
    ];
    let mut side = finite.to_vec();
    side.push(("sun.direction", "[1.0, 0.0, 0.0]"));
    // (the shipped scenes cover the shading-depth cap and the finite-extent
    // model: `cumulus.toml` and its views set both, `cumulus-paper.toml`
    // neither)
    let anderson = [("render.search", "\"anderson\"")];
    // the multiple scattering's pixel stride: the lattice pass, then the
    // other pixels interpolated where their corners agree (the shipped
    // stratocumulus strides at 2; stride 3: the corner weights 1/3 and 2/3);
    // and the stratocumulus with every pixel searched
    let stride1 = [("render.ms_stride", "1")];
    let stride3 = [("render.ms_stride", "3"), ("render.ms_tolerance", "0.25")];
    let variants = [
        (
            "stratocumulus.toml, render.ms_stride = 1",
            Scene::load_with_overrides(root().join("scenes/stratocumulus.toml"), &stride1).unwrap(),
        ),
        (
            "cumulus.toml, render.ms_stride = 3, render.ms_tolerance = 0.25",
            Scene::load_with_overrides(root().join("scenes/cumulus.toml"), &stride3).unwrap(),
        ),
        (
            "cumulus.toml (the finite-extent model, the shading-depth cap), the Anderson search",
            Scene::load_with_overrides(root().join("scenes/cumulus.toml"), &anderson).unwrap(),
        ),
        (
            "sphere.toml side-lit, the finite-extent model and the Anderson search",
            Scene::load_with_overrides(root().join("scenes/sphere.toml"), &side).unwrap(),
        ),
        (
            "cumulus.toml, every light attenuated through the density",
            Scene::load_with_overrides(root().join("scenes/cumulus.toml"), &density).unwrap(),
        ),
        (
            "stratocumulus-below.toml, every light single-scattered, the diffuse searches capped at 2, their maps 200²",
            Scene::load_with_overrides(root().join("scenes/stratocumulus-below.toml"), &all_lights)
                .unwrap(),
        ),
        (
            "slab.toml toward the sun",
            Scene::load_with_overrides(&path, &toward_sun).unwrap(),
        ),
        (
            "slab.toml toward the sun, eq. 1",
            Scene::load_with_overrides(&path, &paper).unwrap(),
        ),
    ];
    let scenes = names.iter().map(|n| (n.as_str(), scene(n))).chain(variants);
    for (name, s) in scenes {
        let a = assets(&s);
        if let Some(why) = cloudref::gpu::unsupported(&s, a.model.as_ref()) {
            eprintln!("{name}: not evaluated by the GPU kernel: {why}");
            continue;
        }
        // 96×72; 48×36 for the Hypertexture's scenes, whose noise makes
        // the WGSL kernel on a CPU Vulkan driver about 10× slower per pixel
        let (w, h) = if s.cloud.hypertexture.enabled {
            (48, 36)
        } else {
            (96, 72)
        };
        let cpu = render_sized(&s, &a, Backend::Cpu, w, h).unwrap();
        let gpu = render_sized(&s, &a, Backend::Gpu, w, h).unwrap();
        assert_eq!(gpu.stats.backend.backend, "gpu");
        assert_eq!(cpu.stats.backend.backend, "cpu");
        // the searches' and the lattice's counts (render --json)
        let counts = |o: &RenderOutput| {
            (
                o.stats.ms_pixels,
                o.stats.ms_interpolated_pixels,
                o.stats.ms_interpolated_transports,
                o.stats.converged_share.map(f64::to_bits),
                o.stats.mean_iterations.map(f64::to_bits),
            )
        };
        assert_eq!(counts(&cpu), counts(&gpu), "{name}: the statistics differ");
        if s.render.ms_stride > 1 {
            assert!(
                cpu.stats.ms_interpolated_transports > 0,
                "{name}: nothing interpolated"
            );
        }
        if gpu.stats.backend.api.as_deref() == Some("Vulkan") {
            assert_eq!(gpu.stats.backend.shader.as_deref(), Some("spirv-exact"));
        }
        let mut bad = Vec::new();
        for d in layer_diffs(&cpu.film, &gpu.film) {
            let what = format!(
                "{name} layer {:?}: {} of {} values differ (max {} ULP, {} beyond 64 ULP, max relative {:.2e})",
                d.layer, d.differ, d.total, d.max_ulps, d.far, d.max_rel
            );
            eprintln!("{what}");
            if d.differ > 0 {
                bad.push(what);
            }
        }
        assert!(bad.is_empty(), "not byte-identical:\n{}", bad.join("\n"));
        evaluated.push(name);
    }
    for must in [
        "cumulus.toml",
        "stratocumulus.toml, render.ms_stride = 1",
        "cumulus.toml, render.ms_stride = 3, render.ms_tolerance = 0.25",
        "cumulus-paper.toml",
        "slab.toml",
        "thick-box.toml",
        "sphere.toml",
        "stratocumulus.toml",
    ] {
        assert!(evaluated.contains(&must), "{must} was not evaluated");
    }
}

/// The stage test with the compact fit (`render.transport = "fit"`): the
/// GPU kernel evaluates the fit's tables (`wgsl/shader/fit.wgsl`) and gives
/// the CPU's bits on every layer, for the three forms and both between-node
/// rules, on a scene without and one with a Hypertexture.
#[test]
fn stage_gpu_kernel_with_the_compact_fit_matches_the_cpu_bit_for_bit() {
    if !have_gpu() {
        return;
    }
    use cloudref::transport::fit::{Form, Interp};
    use cloudref::transport::{CanonicalModel, FitModel};
    let fit = cloudref::render::load_fit(None).unwrap();
    // the extended form's tables (C2, O_v, S_v) on the shipped fit: smooth
    // made-up values, to exercise the shader's extended path
    let ax = fit.axes().clone();
    let groups = fit
        .groups()
        .iter()
        .map(|g| {
            let mut g = g.clone();
            g.c2 = (0..ax.t.n * ax.phi_l.n)
                .map(|k| 1.0 + 0.1 * (k as f32 * 0.37).sin())
                .collect();
            g.o_v = (0..ax.phi_v.n)
                .map(|k| 0.02 * (k as f32 * 0.5).cos())
                .collect();
            g.s_v = (0..ax.phi_v.n).map(|k| 0.01 * k as f32).collect();
            g.y = Vec::new();
            g
        })
        .collect();
    let extended = FitModel::new(
        Form::Extended,
        Interp::Params,
        ax.clone(),
        groups,
        fit.t_range(),
    )
    .unwrap();
    // the tapered form's Y on the shipped fit's paper tables: made-up values,
    // 0 on some nodes (the factor 1 there) and up to 3 elsewhere
    let groups = fit
        .groups()
        .iter()
        .map(|g| {
            let mut g = g.clone();
            (g.c2, g.o_v, g.s_v) = (Vec::new(), Vec::new(), Vec::new());
            g.y = (0..ax.t.n * ax.phi_v.n)
                .map(|k| (1.5 + 1.5 * (k as f32 * 0.61).sin()).max(0.4) - 0.4)
                .collect();
            g
        })
        .collect();
    let tapered = FitModel::new(Form::Tapered, Interp::Params, ax, groups, fit.t_range()).unwrap();
    let models = [
        fit.with_interp(Interp::Params),
        fit.with_interp(Interp::Nodes),
        extended.with_interp(Interp::Params),
        extended.with_interp(Interp::Nodes),
        tapered.with_interp(Interp::Params),
        tapered.with_interp(Interp::Nodes),
    ];
    for (name, w, h) in [("sphere.toml", 96, 72), ("cumulus.toml", 48, 36)] {
        let s = Scene::load_with_overrides(
            root().join("scenes").join(name),
            &[("render.transport", "\"fit\"")],
        )
        .unwrap();
        for model in &models {
            let mut a = assets(&s);
            a.model = std::sync::Arc::new(model.clone());
            let gpu = render_sized(&s, &a, Backend::Gpu, w, h).unwrap();
            assert_eq!(gpu.stats.backend.backend, "gpu");
            let cpu = render_sized(&s, &a, Backend::Cpu, w, h).unwrap();
            assert_eq!(
                gpu.film
                    .attributes()
                    .get("cloudref.transport")
                    .map(String::as_str),
                Some(a.model.name()),
                "the fit, not the table"
            );
            for d in layer_diffs(&cpu.film, &gpu.film) {
                assert_eq!(
                    d.differ,
                    0,
                    "{name} {} layer {:?}: {} of {} values differ (max {} ULP)",
                    model.name(),
                    d.layer,
                    d.differ,
                    d.total,
                    d.max_ulps
                );
            }
        }
    }
}

/// `auto` takes a hardware adapter, never a software one (lavapipe is
/// slower than the CPU kernel): with only lavapipe it renders on the CPU and
/// says why; `gpu` takes whichever adapter there is.
#[test]
fn auto_takes_hardware_adapters_only() {
    if !have_gpu() {
        return;
    }
    let info = cloudref::gpu::probe().unwrap();
    let s = scene("slab.toml");
    let a = assets(&s);
    let auto = render(&s, &a, Backend::Auto).unwrap();
    if info.device_type.as_deref() == Some("Cpu") {
        assert_eq!(auto.stats.backend.backend, "cpu");
        let why = auto.stats.backend.fallback.unwrap_or_default();
        assert!(why.contains("software"), "{why}");
        let cpu = render(&s, &a, Backend::Cpu).unwrap();
        assert!(layer_diffs(&cpu.film, &auto.film)
            .iter()
            .all(|d| d.differ == 0));
    } else {
        assert_eq!(auto.stats.backend.backend, "gpu");
    }
    let gpu = render(&s, &a, Backend::Gpu).unwrap();
    assert_eq!(gpu.stats.backend.backend, "gpu");
    assert_eq!(gpu.stats.backend.device_type, info.device_type);
}

/// The `--json` summary of a `cloudref` run that must exit 0.
fn json_of(out: &std::process::Output) -> serde_json::Value {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn cloudref(args: &[&str], no_vulkan: bool) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cloudref"));
    c.args(args).current_dir(root());
    if no_vulkan {
        let missing = root().join("target/no-such-vulkan-icd.json");
        c.env("VK_ICD_FILENAMES", &missing)
            .env("VK_DRIVER_FILES", &missing);
    }
    c.output().unwrap()
}

/// With no Vulkan driver: `auto` renders on the CPU, exits 0, says so on
/// stderr and in `--json`; `gpu` exits 2 saying how to install one.
#[test]
fn no_vulkan_driver_auto_falls_back_and_gpu_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("s.png");
    let png = png.to_str().unwrap();
    let base = [
        "render",
        "scenes/sphere.toml",
        "--width",
        "16",
        "--height",
        "12",
        "-o",
        png,
    ];
    let auto = cloudref(
        &[&base[..], &["--backend", "auto", "--json"]].concat(),
        true,
    );
    let err = String::from_utf8_lossy(&auto.stderr);
    assert_eq!(auto.status.code(), Some(0), "{err}");
    assert!(err.contains("--backend auto rendered on the CPU"), "{err}");
    let j: serde_json::Value = serde_json::from_slice(&auto.stdout).unwrap();
    assert_eq!(j["backend"], "cpu");
    assert_eq!(j["backend_requested"], "auto");
    assert!(
        j["fallback"]
            .as_str()
            .unwrap_or_default()
            .contains("no GPU adapter"),
        "{j}"
    );
    assert!(Path::new(png).exists());
    let gpu = cloudref(&[&base[..], &["--backend", "gpu"]].concat(), true);
    let err = String::from_utf8_lossy(&gpu.stderr);
    assert_eq!(gpu.status.code(), Some(2), "{err}");
    assert!(err.contains("mesa-vulkan-drivers"), "{err}");
    let cpu = cloudref(&[&base[..], &["--backend", "cpu", "--json"]].concat(), true);
    assert_eq!(cpu.status.code(), Some(0));
    let j: serde_json::Value = serde_json::from_slice(&cpu.stdout).unwrap();
    assert_eq!(j["backend"], "cpu");
    assert!(j["fallback"].is_null());
    let bad = cloudref(&[&base[..], &["--backend", "opengl"]].concat(), false);
    assert_eq!(bad.status.code(), Some(2));
}

/// `--backend gpu` renders a shipped scene end to end (PNG and EXR with
/// every layer) and reports the adapter.
#[test]
fn backend_gpu_renders_a_scene_to_png_and_exr() {
    if !have_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("s.png");
    let exr = dir.path().join("s.exr");
    let out = cloudref(
        &[
            "render",
            "scenes/sphere.toml",
            "--width",
            "24",
            "--height",
            "18",
            "--backend",
            "gpu",
            "--json",
            "-o",
            png.to_str().unwrap(),
            "--exr",
            exr.to_str().unwrap(),
        ],
        false,
    );
    let j = json_of(&out);
    assert_eq!(j["backend"], "gpu");
    assert_eq!(
        j["maps"], "gpu",
        "the default builds the light maps on the GPU: {j}"
    );
    assert!(j["adapter"].as_str().is_some_and(|a| !a.is_empty()), "{j}");
    let film = cloudref::film::read_exr(&exr).unwrap();
    for l in [
        "single",
        "group.2",
        "iters",
        "step",
        "converged",
        "collector",
    ] {
        assert!(film.layer_by_name(l).is_some(), "layer {l}");
    }
    // the sphere is in the frame: some pixel is opaque, lit by both terms
    let a = film.layer_by_name("").unwrap();
    assert!(a.plane(3).iter().any(|x| *x > 0.9));
    assert!(film
        .layer_by_name("group.2")
        .unwrap()
        .plane(1)
        .iter()
        .any(|x| *x > 0.0));
}

/// An animation renders on the GPU frame by frame (the device and the
/// compiled kernel are kept after the first), each frame byte-identical to
/// the CPU's frame of the same time.
#[test]
fn animation_frames_on_the_gpu_match_the_cpu_frames() {
    if !have_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let run = |backend: &str| {
        let exr = dir.path().join(format!("{backend}.exr"));
        let out = cloudref(
            &[
                "render",
                "scenes/stratocumulus.toml",
                "--width",
                "32",
                "--height",
                "24",
                "--frames",
                "0..2",
                "--backend",
                backend,
                "--gpu-maps",
                "cpu",
                "--json",
                "--exr",
                exr.to_str().unwrap(),
            ],
            false,
        );
        let j = json_of(&out);
        let frames = j["frames"].as_array().unwrap().clone();
        assert_eq!(frames.len(), 3, "{j}");
        for f in &frames {
            assert_eq!(f["backend"], backend, "{f}");
        }
        (0..3)
            .map(|i| {
                cloudref::film::read_exr(dir.path().join(format!("{backend}.{i:04}.exr"))).unwrap()
            })
            .collect::<Vec<Film>>()
    };
    let (gpu, cpu) = (run("gpu"), run("cpu"));
    for (i, (g, c)) in gpu.iter().zip(&cpu).enumerate() {
        let bad: Vec<String> = layer_diffs(c, g)
            .into_iter()
            .filter(|d| d.differ > 0)
            .map(|d| format!("{}: {} values", d.layer, d.differ))
            .collect();
        assert!(bad.is_empty(), "frame {i} differs: {bad:?}");
    }
    // the stratocumulus surface moves with time: the frames differ
    assert_ne!(
        cpu[0].layer_by_name("single").unwrap().data(),
        cpu[2].layer_by_name("single").unwrap().data()
    );
}

/// The exactness contract at its root: each f32 function of the shader
/// module (`src/shader/math.rs`), as the adapter evaluates the kernel's
/// SPIR-V, gives the CPU's bits on a sweep of ordinary, tiny, huge and
/// special inputs (NaN matches any NaN: the kernel never outputs one).
#[cfg(feature = "gpu")]
#[test]
fn shader_math_functions_match_the_cpu_bit_for_bit() {
    use cloudref::gpu::probe::PROBE_N;
    use cloudref::shader::math::{
        acos_f32, atan2_f32, exp_f32, exp_m1_f32, ln_1p_f32, ln_f32, log2_ge1, log_f32,
        mean_received_depth, sin_cos_f32,
    };
    if !have_gpu() {
        return;
    }
    let mut rng = cloudref::rng::Rng::new(0x6d61_7468);
    let mut xs: Vec<[f32; 2]> = Vec::new();
    let specials = [
        0.0f32,
        -0.0,
        1.0,
        -1.0,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        f32::MIN_POSITIVE,
        1e-45,
        -1e-45,
        f32::MAX,
        -f32::MAX,
        88.72,
        -87.3,
        -103.9,
        1e-7,
        -0.999_999_9,
        std::f32::consts::PI,
        16_777_216.0,
    ];
    for &a in &specials {
        for &b in &specials {
            xs.push([a, b]);
        }
    }
    for k in 0..200_000 {
        let u = rng.f32();
        let x = match k % 5 {
            0 => (u - 0.5) * 220.0,         // the exponentials' whole range
            1 => (u * 2.0 - 1.0) * 1.2,     // acos, ln_1p near 0 and −1
            2 => (u * 80.0 - 40.0).exp2(),  // logarithms over decades
            3 => (u - 0.5) * 4096.0,        // sine and cosine
            _ => -(u * 60.0 - 30.0).exp2(), // negative decades
        };
        let y = (rng.f32() - 0.5) * 8.0;
        xs.push([x, y]);
    }
    let got = cloudref::gpu::probe::math_probe(&xs).unwrap();
    let mut bad = [0usize; PROBE_N];
    let mut first: [Option<String>; PROBE_N] = Default::default();
    for (&[x, y], g) in xs.iter().zip(&got) {
        let (s, c) = sin_cos_f32(x);
        let want = [
            exp_f32(x),
            exp_m1_f32(x),
            ln_1p_f32(x),
            ln_f32(x.abs().max(1e-30)),
            log_f32(x),
            acos_f32(x.clamp(-1.0, 1.0)),
            atan2_f32(x, y),
            s,
            c,
            log2_ge1(x.abs().max(1.0)),
            mean_received_depth(x.abs()),
        ];
        for f in 0..PROBE_N {
            let (a, b) = (g[f], want[f]);
            if a.to_bits() != b.to_bits() && !(a.is_nan() && b.is_nan()) {
                bad[f] += 1;
                first[f].get_or_insert(format!("x = {x:e}, y = {y:e}: GPU {a:e}, CPU {b:e}"));
            }
        }
    }
    let report: Vec<String> = (0..PROBE_N)
        .filter(|&f| bad[f] > 0)
        .map(|f| {
            format!(
                "{}: {} of {} differ, e.g. {}",
                cloudref::gpu::probe::PROBE_FUNCTIONS[f],
                bad[f],
                xs.len(),
                first[f].as_deref().unwrap_or_default()
            )
        })
        .collect();
    assert!(report.is_empty(), "{}", report.join("\n"));
}

/// Level-0 differences of the GPU-built light maps from the CPU's.
#[derive(Debug, Default)]
struct MapDiff {
    /// Texels covered on the CPU.
    covered: usize,
    /// Texels covered on one side only.
    coverage_differs: usize,
    /// Texels covered on both sides whose crossing counts differ.
    crossings_differ: usize,
    /// The depth extent of the map (largest Zmax), metres.
    extent: f32,
    /// Largest |ΔZmax| over texels covered on both sides, in units of
    /// `extent·2⁻²³` (the map's f32 depth precision).
    zmax_units: f32,
    /// The same for Zmin.
    zmin_units: f32,
    /// Texels covered on both sides whose Zmin differs by more than 1 cm.
    zmin_far: usize,
    /// Largest angle between the normals, degrees.
    normal_deg: f32,
    /// Texels covered on both sides whose normals differ by more than 0.1°.
    normal_far: usize,
}

fn map_diff(cpu: &cloudref::lightmaps::LightMaps, gpu: &cloudref::lightmaps::LightMaps) -> MapDiff {
    use cloudref::shader::lightmap::channel;
    let (a, b) = (cpu.pyramid().level(0), gpu.pyramid().level(0));
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut d = MapDiff {
        extent: a
            .texels
            .iter()
            .map(|t| t[channel::AZ_MAX])
            .fold(0.0, f32::max),
        ..MapDiff::default()
    };
    let unit = d.extent.max(1.0) * f32::EPSILON / 2.0;
    for (k, (s, t)) in a.texels.iter().zip(&b.texels).enumerate() {
        let (ca, cb) = (s[channel::A] > 0.0, t[channel::A] > 0.0);
        d.covered += ca as usize;
        if ca != cb {
            d.coverage_differs += 1;
            continue;
        }
        if !ca {
            continue;
        }
        if cpu.crossings()[k] != gpu.crossings()[k] {
            d.crossings_differ += 1;
        }
        let dz0 = (s[channel::AZ_MIN] - t[channel::AZ_MIN]).abs();
        let dz1 = (s[channel::AZ_MAX] - t[channel::AZ_MAX]).abs();
        d.zmin_units = d.zmin_units.max(dz0 / unit);
        d.zmax_units = d.zmax_units.max(dz1 / unit);
        d.zmin_far += (dz0 > 0.01) as usize;
        let n0 = glam::Vec3::new(s[4], s[5], s[6]);
        let n1 = glam::Vec3::new(t[4], t[5], t[6]);
        let ang = n0.dot(n1).clamp(-1.0, 1.0).acos().to_degrees();
        d.normal_deg = d.normal_deg.max(ang);
        d.normal_far += (ang > 0.1) as usize;
    }
    d
}

/// The maps test: the light maps the GPU rasterises, marches and MIP-maps
/// against the CPU's, for the sun of every shipped scene and the sky and
/// ground of the cumulus, within the budget of docs/gpu.md ("Light maps on
/// the GPU"): the rasteriser's (coverage and crossings equal but at edge
/// ties, depths within 1024 units of the map's f32 precision, normals within
/// 0.1°) and, with a Hypertexture, the march's (coverage on at most 2 % of
/// the covered texels, Zmin beyond 1 cm and normals beyond 0.1° on at most
/// 10 % may differ: the march starts from a depth that differs by the
/// rasteriser's rounding, and past the first mesh interval the GPU keeps the
/// first entry's normal).
#[test]
fn gpu_light_maps_match_the_cpu_maps_within_the_budget() {
    if !have_gpu() {
        return;
    }
    let mut names: Vec<String> = std::fs::read_dir(root().join("scenes"))
        .unwrap()
        .filter_map(|e| {
            let n = e.ok()?.file_name().into_string().ok()?;
            n.ends_with(".toml").then_some(n)
        })
        .collect();
    // the cumulus itself first: its maps are the ones checked at 512²
    names.sort_by_key(|n| (n != "cumulus.toml", n.clone()));
    let mut checked = 0;
    let mut seen: Vec<(String, [u32; 3])> = Vec::new();
    for name in names {
        let s = scene(&name);
        // the cumulus' other views light the same cloud: a sun direction
        // already checked is not checked again, and the views' maps are
        // checked at 256² (the Hypertexture's march on a CPU Vulkan driver
        // takes seconds per 512² map)
        let view = name.starts_with("cumulus-");
        let key = (
            format!("{:?}", s.cloud),
            s.sun.to_sun().to_array().map(f32::to_bits),
        );
        if view && seen.contains(&key) {
            eprintln!("{name} sun: the cumulus' sun, already checked");
            continue;
        }
        seen.push(key);
        let cloud = cloudref::geometry::CloudGeometry::build_at(&s, s.time).unwrap();
        let mut settings = cloudref::lightmaps::LightMapSettings::from_scene(&s).unwrap();
        if view {
            settings.width = 256;
            settings.height = 256;
        }
        let mut lights = vec![("sun", s.sun.to_sun())];
        if name == "cumulus.toml" {
            lights.push(("sky", glam::Vec3::Y));
            lights.push(("ground", -glam::Vec3::Y));
        }
        for (light, dir) in lights {
            let cpu = cloudref::lightmaps::LightMaps::build_cloud(&cloud, dir, &settings).unwrap();
            let gpu = cloudref::gpu::light_maps(&cloud, dir, &settings).unwrap();
            // The levels above 0 follow from level 0 by the same rule.
            assert_eq!(
                gpu.pyramid(),
                &cloudref::lightmaps::Pyramid::from_base(gpu.pyramid().level(0).clone()).unwrap(),
                "{name} {light}: the GPU's MIP levels are not its level 0's"
            );
            let d = map_diff(&cpu, &gpu);
            eprintln!("{name} {light}: {d:?}");
            let hyper = cloud.hypertexture().is_some();
            let covered = d.covered.max(1) as f64;
            assert!(
                d.crossings_differ as f64 <= 1e-3 * covered,
                "{name} {light}: crossings {d:?}"
            );
            assert!(d.zmax_units <= 1024.0, "{name} {light}: Zmax {d:?}");
            if hyper {
                // the normal of the interval where the march found Zmin:
                // after the first, the GPU keeps the first entry's
                assert!(
                    d.normal_far as f64 <= 0.1 * covered,
                    "{name} {light}: normals {d:?}"
                );
                assert!(
                    d.coverage_differs as f64 <= 0.02 * covered,
                    "{name} {light}: coverage {d:?}"
                );
                assert!(
                    d.zmin_far as f64 <= 0.1 * covered,
                    "{name} {light}: Zmin {d:?}"
                );
            } else {
                assert!(d.normal_deg <= 0.1, "{name} {light}: normals {d:?}");
                assert!(
                    d.coverage_differs as f64 <= 1e-3 * covered,
                    "{name} {light}: coverage {d:?}"
                );
                assert!(d.zmin_units <= 1024.0, "{name} {light}: Zmin {d:?}");
            }
            checked += 1;
        }
    }
    assert!(checked >= 11, "only {checked} maps checked");
}

/// The MIP passes reproduce the CPU's pyramid bit for bit, at a power-of-two
/// size and at odd sizes (the folded last row and column).
#[test]
fn gpu_mip_passes_match_the_cpu_pyramid_bit_for_bit() {
    if !have_gpu() {
        return;
    }
    use cloudref::lightmaps::{Level, Pyramid};
    let mut rng = cloudref::rng::Rng::new(7);
    for (w, h) in [(64usize, 64usize), (37, 20), (1, 9), (5, 1)] {
        let texels = (0..w * h)
            .map(|_| {
                let a = if rng.f32() < 0.3 { 0.0 } else { rng.f32() };
                std::array::from_fn(|c| {
                    if c == 3 || c == 7 {
                        a
                    } else {
                        a * (rng.f32() * 2000.0 - 500.0)
                    }
                })
            })
            .collect();
        let base = Level {
            width: w,
            height: h,
            texels,
        };
        let cpu = Pyramid::from_base(base.clone()).unwrap();
        let gpu = cloudref::gpu::mip_pyramid(&base).unwrap();
        assert_eq!(cpu.len(), gpu.len());
        for l in 0..cpu.len() {
            let (a, b) = (cpu.level(l), gpu.level(l));
            for (s, t) in a.texels.iter().zip(&b.texels) {
                assert_eq!(
                    s.map(f32::to_bits),
                    t.map(f32::to_bits),
                    "{w}×{h} level {l}"
                );
            }
        }
    }
}

/// Per layer of a `cloudref compare --all-layers --json` report: the largest
/// relative error and its 95th and 99th percentiles over the channels (the
/// tool's relative errors: the denominator floored at 10⁻³), and the most
/// values of one channel that fail `--rel`.
fn layer_errors(report: &serde_json::Value) -> Vec<(String, [f64; 3], u64)> {
    report["layers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| {
            let mut e = [0f64; 3];
            let mut failing = 0;
            for c in l["channels"].as_array().unwrap() {
                let r = &c["rel"];
                let p = |q: f64| {
                    r["percentiles"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .find(|x| x["p"].as_f64() == Some(q))
                        .and_then(|x| x["value"].as_f64())
                        .unwrap()
                };
                e[0] = e[0].max(r["max"].as_f64().unwrap());
                e[1] = e[1].max(p(95.0));
                e[2] = e[2].max(p(99.0));
                failing = failing.max(c["failing"].as_u64().unwrap());
            }
            (l["layer"].as_str().unwrap_or("").to_string(), e, failing)
        })
        .collect()
}

/// The whole-pipeline test: the GPU's light maps and kernel against the CPU
/// render, layer by layer through `cloudref compare --all-layers`, within
/// the budget of docs/gpu.md ("The whole pipeline"): every scene without a
/// Hypertexture at 96×72, and the cumulus (Hypertexture) at 48×36. The
/// renders run in this process, so the device and its compiled kernel are
/// shared (the CLI's GPU path is `backend_gpu_renders_a_scene_to_png_and_exr`).
#[test]
fn whole_gpu_pipeline_matches_the_cpu_render_within_the_budget() {
    if !have_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // (scene, size, [RGBA max, RGBA p95, RGBA p99], single max, groups p95,
    // groups p99, share of pixels whose iteration counts differ)
    let plain = ([5e-2, 1e-3, 2e-3], 1e-3, 2e-3, 5e-3, 0.01);
    let hyper = ([0.5, 2e-2, 6e-2], 5e-2, 5e-2, 0.3, 0.06);
    let mut cases: Vec<(&str, u32, u32, _)> = [
        "sphere",
        "slab",
        "thick-box",
        "stratocumulus",
        "stratocumulus-below",
        "glory",
    ]
    .iter()
    .map(|s| (*s, 96, 72, plain))
    .collect();
    cases.push(("cumulus", 48, 36, hyper));
    for (name, w, h, (rgba, single, g95, g99, iters)) in cases {
        let s = scene(&format!("{name}.toml"));
        let a = assets(&s);
        let exr = |b: &str| dir.path().join(format!("{name}-{b}.exr"));
        for (b, backend) in [("cpu", Backend::Cpu), ("gpu", Backend::Gpu)] {
            let st = RenderSettings {
                width: Some(w),
                height: Some(h),
                backend,
                gpu_maps: cloudref::gpu::MapsOn::Gpu,
                ..RenderSettings::default()
            };
            let out = render_with(&s, &st, &a).unwrap();
            assert_eq!(out.stats.backend.backend, b);
            if b == "gpu" {
                assert_eq!(out.stats.backend.maps.as_deref(), Some("gpu"));
            }
            cloudref::film::write_exr(exr(b), &out.film).unwrap();
        }
        let out = cloudref(
            &[
                "compare",
                exr("gpu").to_str().unwrap(),
                exr("cpu").to_str().unwrap(),
                "--all-layers",
                "--rel",
                "1e-3",
                "--json",
            ],
            false,
        );
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let layers = layer_errors(&report);
        assert!(layers.len() >= 14, "{name}: {} layers", layers.len());
        let px = (w * h) as f64;
        for (layer, e, failing) in layers {
            eprintln!(
                "{name} {layer:>12}: max {:.1e} p95 {:.1e} p99 {:.1e}, {failing} beyond 1e-3",
                e[0], e[1], e[2]
            );
            let within = |ok: bool, what: &str| {
                assert!(
                    ok,
                    "{name} layer {layer:?}: {what} (max {:.2e}, p95 {:.2e}, p99 {:.2e})",
                    e[0], e[1], e[2]
                )
            };
            match layer.as_str() {
                "" => {
                    within(e[0] <= rgba[0], "RGBA max");
                    within(e[1] <= rgba[1], "RGBA p95");
                    within(e[2] <= rgba[2], "RGBA p99");
                }
                "single" => within(e[0] <= single, "single max"),
                l if l.starts_with("group.") => {
                    within(e[1] <= g95, "group p95");
                    within(e[2] <= g99, "group p99");
                }
                "iters" => within(failing as f64 <= iters * px, "iteration counts"),
                _ => {}
            }
        }
    }
}

/// The tone map on the GPU (`wgsl/tonemap.wgsl`, the PNG of a GPU render)
/// gives the CPU's bits: Reinhard with a finite and an infinite white point,
/// and exposure-and-clamp, on values from black to far beyond white.
#[test]
fn gpu_tone_map_matches_the_cpu_bit_for_bit() {
    if !have_gpu() {
        return;
    }
    let (w, h) = (61usize, 37usize);
    let mut film = Film::new(w, h).unwrap();
    let id = film
        .add_layer(cloudref::film::DEFAULT_LAYER, &["R", "G", "B", "A"])
        .unwrap();
    let mut rng = cloudref::rng::Rng::new(11);
    for y in 0..h {
        for x in 0..w {
            let scale = 10f32.powf(rng.f32() * 8.0 - 5.0);
            let v =
                [rng.f32(), rng.f32(), rng.f32()].map(|c| if c < 0.05 { 0.0 } else { c * scale });
            film.set(id, x, y, &[v[0], v[1], v[2], 1.0]);
        }
    }
    let base = scene("sphere.toml");
    let mut checked = 0;
    for (tone, white, exposure) in [
        ("reinhard", 2.0f32, 1.0f32),
        ("reinhard", f32::INFINITY, 0.7),
        ("none", 1.0, 3.0),
    ] {
        let mut s = base.clone();
        s.output.tone_map = if tone == "reinhard" {
            cloudref::scene::ToneMap::Reinhard
        } else {
            cloudref::scene::ToneMap::None
        };
        s.output.white = white;
        s.output.exposure = exposure;
        let cpu = cloudref::render::tonemapped(&s, &film).unwrap();
        let gpu = cloudref::gpu::tonemapped(&s, &film).unwrap();
        let bad = cpu
            .data()
            .iter()
            .zip(gpu.data())
            .filter(|(a, b)| a.to_bits() != b.to_bits())
            .count();
        assert_eq!(
            bad, 0,
            "{tone} white {white} exposure {exposure}: {bad} values differ"
        );
        // the operator does something: not all black, not all clipped
        assert!(cpu.data().iter().any(|v| *v > 0.0 && *v < 1.0), "{tone}");
        checked += 1;
    }
    assert_eq!(checked, 3);
}

/// The PNG of a GPU render (kernel fed the CPU's maps, tone map on the GPU)
/// is the CPU's PNG byte for byte.
#[test]
fn gpu_png_equals_the_cpu_png_in_the_stage_form() {
    if !have_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let png = |b: &str| {
        let p = dir.path().join(format!("{b}.png"));
        let out = cloudref(
            &[
                "render",
                "scenes/sphere.toml",
                "--width",
                "40",
                "--height",
                "30",
                "--backend",
                b,
                "--gpu-maps",
                "cpu",
                "--json",
                "-o",
                p.to_str().unwrap(),
            ],
            false,
        );
        assert_eq!(json_of(&out)["backend"], b);
        std::fs::read(p).unwrap()
    };
    let (cpu, gpu) = (png("cpu"), png("gpu"));
    assert!(cpu.len() > 100);
    assert!(cpu == gpu, "the PNGs differ");
}
