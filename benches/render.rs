//! Criterion bench of the renderer at the paper's 800×600:
//! the shipped cumulus (Hypertexture on, 8 groups, 10 iterations, sun, sky
//! and ground lights) and the shipped stratocumulus (no Hypertexture). The
//! cloud (mesh, BVH, distance field) is built once outside the timing; each
//! iteration builds the three lights' maps and runs the kernel
//! ([`render_cloud`]), i.e. one frame of a static cloud. Each sample takes
//! seconds, so the sample size is criterion's minimum (10).
//! The cumulus runs as shipped (`cumulus_…`: the finite-extent model, the
//! shading-depth cap, the sky and ground lights capped at 2 iterations and
//! their maps at 256², the searches on every second pixel) and as `scenes/cumulus-paper.toml` (`cumulus_paper_…`:
//! the paper's method); the paper's cumulus also runs with
//! `render.model = "finite"` and with `render.search = "anderson"`
//! (`cumulus_finite_…`, `cumulus_anderson_…`), and both with the sky and ground lights' searches capped at 2
//! iterations (`render.diffuse_iterations = 2`: `…_diffuse2_…`) and with
//! the collector searches on every second pixel (`render.ms_stride = 2`:
//! `…_stride2_…`); the paper's cumulus also with the sky and ground lights'
//! maps at 256² (`render.diffuse_lightmap_resolution = 256`, as the shipped
//! cumulus: `cumulus_diffusemaps256_…`). The stratocumulus runs as shipped
//! (`stratocumulus_…`: its sky and ground lights capped at 2 iterations,
//! their maps 256², the searches on every second pixel, 8 march steps) and
//! the paper's way (`stratocumulus_paper_…`: every light searched and mapped
//! alike, at every pixel, 32 march steps); its `_diffuse2_` and `_stride2_` variants are one setting away
//! from the paper's way.
//! The two shipped scenes also run as a PNG-only command renders them
//! (`…_maps_and_kernel_png`: the main layer only, not the AOVs an EXR
//! carries).
//! Run: `cargo bench --bench render` (or `-- cumulus` for one scene).

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;
use std::time::Duration;

use cloudref::geometry::CloudGeometry;
use cloudref::render::{render_cloud, Assets, RenderSettings};
use cloudref::scene::Scene;

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut g = c.benchmark_group("render");
    g.sample_size(10);
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(20));
    type Overrides<'a> = &'a [(&'a str, &'a str)];
    // `cumulus` is the default scene as shipped (the finite-extent model and
    // the shading-depth cap); `cumulus_paper` the same cloud and view with
    // the paper's method, and the other cumulus variants are one setting
    // away from the paper's.
    // the stratocumulus's sky and ground lights searched and mapped like the
    // sun's, every pixel searched, 32 march steps (the paper's way; the
    // shipped file caps the diffuse lights, strides the searches and marches
    // 8 steps)
    const PAPER_DIFFUSE: Overrides = &[
        ("render.diffuse_iterations", "10"),
        ("render.diffuse_lightmap_resolution", "512"),
        ("render.ms_stride", "1"),
        ("render.march_steps", "32"),
    ];
    let variants: [(&str, &str, Overrides); 11] = [
        ("cumulus", "cumulus", &[]),
        ("cumulus_paper", "cumulus-paper", &[]),
        (
            "cumulus_finite",
            "cumulus-paper",
            &[("render.model", "\"finite\"")],
        ),
        (
            "cumulus_anderson",
            "cumulus-paper",
            &[("render.search", "\"anderson\"")],
        ),
        (
            "cumulus_diffuse2",
            "cumulus-paper",
            &[("render.diffuse_iterations", "2")],
        ),
        (
            "cumulus_stride2",
            "cumulus-paper",
            &[("render.ms_stride", "2")],
        ),
        (
            "cumulus_diffusemaps256",
            "cumulus-paper",
            &[("render.diffuse_lightmap_resolution", "256")],
        ),
        ("stratocumulus", "stratocumulus", &[]),
        ("stratocumulus_paper", "stratocumulus", PAPER_DIFFUSE),
        (
            "stratocumulus_diffuse2",
            "stratocumulus",
            &[
                ("render.diffuse_iterations", "2"),
                ("render.diffuse_lightmap_resolution", "512"),
                ("render.ms_stride", "1"),
                ("render.march_steps", "32"),
            ],
        ),
        (
            "stratocumulus_stride2",
            "stratocumulus",
            &[
                ("render.ms_stride", "2"),
                ("render.diffuse_iterations", "10"),
                ("render.diffuse_lightmap_resolution", "512"),
                ("render.march_steps", "32"),
            ],
        ),
    ];
    for (name, file, sets) in variants {
        let scene = Scene::load_with_overrides(root.join(format!("scenes/{file}.toml")), sets)
            .expect("shipped scene");
        let assets = Assets::prepare(&scene, None).expect("shipped table");
        let cloud = CloudGeometry::build(&scene).expect("cloud");
        let settings = RenderSettings {
            width: Some(800),
            height: Some(600),
            ..RenderSettings::default()
        };
        g.bench_function(format!("{name}_800x600_maps_and_kernel"), |b| {
            b.iter(|| render_cloud(&scene, &settings, &assets, &cloud).expect("render"))
        });
        // the shipped scenes as a PNG-only command renders them: the main
        // layer only (`RenderSettings::main_layer_only`), not every AOV
        if sets.is_empty() && !name.contains("paper") {
            let png = RenderSettings {
                main_layer_only: true,
                ..settings.clone()
            };
            g.bench_function(format!("{name}_800x600_maps_and_kernel_png"), |b| {
                b.iter(|| render_cloud(&scene, &png, &assets, &cloud).expect("render"))
            });
        }
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
