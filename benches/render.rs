//! Criterion bench of the renderer on the shipped cumulus (Hypertexture on,
//! 8 groups, 10 iterations). The paper's size 800×600 takes tens of seconds on
//! the 2-core dev VM, so the bench renders 200×150 (1/16 of the pixels) and
//! the 800×600 figure in docs/performance.md comes from `cloudref render`.
//! Run: `cargo bench --bench render`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;

use cloudref::geometry::CloudGeometry;
use cloudref::render::{render_cloud, Assets, RenderSettings};
use cloudref::scene::Scene;

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = Scene::load(root.join("scenes/cumulus.toml")).expect("shipped scene");
    let assets = Assets::prepare(&scene, None).expect("shipped table");
    let cloud = CloudGeometry::build(&scene).expect("cloud");
    let settings = RenderSettings {
        width: Some(200),
        height: Some(150),
        ..RenderSettings::default()
    };
    let mut g = c.benchmark_group("render");
    g.sample_size(10);
    g.bench_function("cumulus_200x150_maps_and_kernel", |b| {
        b.iter(|| render_cloud(&scene, &settings, &assets, &cloud).expect("render"))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
