//! The per-frame build of the shipped scenes, stage by stage: the cloud
//! (mesh + BVH + distance field, `CloudGeometry::build`) of every shipped
//! scene, the cumulus's cloud stage split into its three steps, and the
//! three light maps of a cumulus frame (sun, sky toward +y, ground toward −y)
//! on one thread, so the figure is one core's work whatever the machine's
//! core count. The kernel and the whole frame: `benches/render.rs`; the light
//! maps on all threads: `benches/lightmaps.rs`.
//!
//! Run: `cargo bench --bench frame_build` (or `-- cloud/` for the cloud
//! stage alone). Each sample takes up to seconds, so the sample size is
//! criterion's minimum (10).

use criterion::{criterion_group, criterion_main, Criterion};
use glam::Vec3;
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use cloudref::geometry::{Bvh, CloudGeometry, DistanceField};
use cloudref::lightmaps::{LightMapSettings, LightMaps};
use cloudref::scene::scene_mesh;
use cloudref::scene::Scene;

fn shipped(name: &str) -> Scene {
    Scene::load(Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{name}.toml")))
        .expect("shipped scene")
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("frame_build");
    g.sample_size(10);
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(10));
    for name in ["cumulus", "stratocumulus", "sphere"] {
        let scene = shipped(name);
        g.bench_function(format!("cloud/{name}"), |b| {
            b.iter(|| black_box(CloudGeometry::build(&scene).expect("cloud")))
        });
    }

    // The cumulus's cloud stage, step by step.
    let scene = shipped("cumulus");
    let ht = &scene.cloud.hypertexture;
    g.bench_function("cloud_split/cumulus_mesh", |b| {
        b.iter(|| black_box(scene_mesh(&scene, scene.time).expect("mesh")))
    });
    let (mesh, _) = scene_mesh(&scene, scene.time).expect("mesh");
    g.bench_function("cloud_split/cumulus_bvh", |b| {
        b.iter(|| black_box(Bvh::build(&mesh)))
    });
    let bvh = Bvh::build(&mesh);
    g.bench_function("cloud_split/cumulus_distance_field", |b| {
        b.iter(|| {
            black_box(
                DistanceField::build(
                    &mesh,
                    &bvh,
                    ht.depth_m,
                    scene.render.distance_field_resolution,
                    u64::MAX,
                )
                .expect("distance field"),
            )
        })
    });

    // The three light maps of a frame on one thread (the calling thread).
    let cloud = CloudGeometry::build(&scene).expect("cloud");
    let set = LightMapSettings::from_scene(&scene).expect("light-map settings");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .use_current_thread()
        .build()
        .expect("one-thread pool");
    g.bench_function("lightmaps_one_thread/cumulus_three_lights", |b| {
        b.iter(|| {
            pool.install(|| {
                for dir in [scene.sun.to_sun(), Vec3::Y, -Vec3::Y] {
                    black_box(LightMaps::build_cloud(&cloud, dir, &set).expect("light maps"));
                }
            })
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    // Plots off: criterion's plotters backend needs system fonts.
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
