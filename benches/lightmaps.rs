//! Light-map speed: the full per-frame build (maps + pyramid) of the cumulus
//! at 512², by rasterisation (the default for meshes) and by one BVH ray per
//! texel (the reference), the pyramid alone, and the renderer's queries.
//!
//! Run: `cargo bench --bench lightmaps` (numbers in docs/performance.md);
//! the Hypertexture builds alone: `cargo bench --bench lightmaps -- cumulus_toml`;
//! the finite model's coverage on a render's collectors: `-- coverage`.

use cloudref::geometry::generate::{cumulus, CumulusParams};
use cloudref::geometry::Bvh;
use cloudref::lightmaps::{LightMapSettings, LightMaps, MeshCaster, NormalMode, Pyramid};
use cloudref::rng::Rng;
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use glam::Vec3;
use std::hint::black_box;

fn to_sun() -> Vec3 {
    Vec3::new(0.35, 0.8, -0.25).normalize()
}

fn bench(c: &mut Criterion) {
    let mesh = cumulus(&CumulusParams::default());
    let bvh = Bvh::build(&mesh);
    let caster = MeshCaster::new(&bvh, &mesh, NormalMode::Smooth);
    let set = LightMapSettings::default();
    let mut g = c.benchmark_group("lightmaps");
    g.sample_size(10);
    g.bench_function("build_cumulus_512_raster", |b| {
        b.iter(|| {
            black_box(
                LightMaps::build_mesh(&mesh, to_sun(), &set, NormalMode::Smooth, None).unwrap(),
            )
        })
    });
    g.bench_function("build_cumulus_512_rays", |b| {
        b.iter(|| {
            black_box(
                LightMaps::build(&caster, caster.enclosing_points(), to_sun(), &set, None).unwrap(),
            )
        })
    });
    let maps = LightMaps::build(&caster, caster.enclosing_points(), to_sun(), &set, None).unwrap();
    let base = maps.pyramid().level(0).clone();
    g.bench_function("pyramid_512", |b| {
        b.iter_batched(
            || base.clone(),
            |l| black_box(Pyramid::from_base(l).unwrap()),
            BatchSize::LargeInput,
        )
    });
    // 4096 queries at random points in the cloud's bounds and random σ.
    let (lo, hi) = bvh.bounds();
    let mut rng = Rng::new(3);
    let pts: Vec<(Vec3, f32)> = (0..4096)
        .map(|_| {
            let p = lo + (hi - lo) * Vec3::new(rng.f32(), rng.f32(), rng.f32());
            (p, rng.f32() * 400.0)
        })
        .collect();
    // Coherent access, as neighbouring pixels of a render make: a 64×64
    // grid of points across the cloud's middle at one σ.
    let coherent: Vec<(Vec3, f32)> = (0..4096)
        .map(|k| {
            let (i, j) = ((k % 64) as f32 / 64.0, (k / 64) as f32 / 64.0);
            (
                lo + (hi - lo) * Vec3::new(0.2 + 0.6 * i, 0.5, 0.2 + 0.6 * j),
                50.0,
            )
        })
        .collect();
    g.sample_size(30);
    g.bench_function("surface_query_coherent_x4096", |b| {
        b.iter(|| {
            let mut acc = 0.0f32;
            for &(p, s) in &coherent {
                let smp = maps.surface(p, s);
                acc += smp.z_min + smp.normal.x;
            }
            black_box(acc)
        })
    });
    g.bench_function("surface_query_x4096", |b| {
        b.iter(|| {
            let mut acc = 0.0f32;
            for &(p, s) in &pts {
                let smp = maps.surface(p, s);
                acc += smp.z_min + smp.normal.x;
            }
            black_box(acc)
        })
    });
    g.bench_function("sun_distance_x4096", |b| {
        b.iter(|| {
            let mut acc = 0.0f32;
            for &(p, _) in &pts {
                acc += maps.sun_distance(p);
            }
            black_box(acc)
        })
    });
    // The shipped scene, Hypertexture on (distance field at the scene's 256):
    // the renderer's per-frame call.
    let scene =
        cloudref::scene::Scene::load(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cumulus.toml"))
            .unwrap();
    let cloud = cloudref::geometry::CloudGeometry::build(&scene).unwrap();
    let set = LightMapSettings::from_scene(&scene).unwrap();
    g.sample_size(10);
    g.bench_function("build_cumulus_toml_512_hypertexture", |b| {
        b.iter(|| black_box(LightMaps::build_cloud(&cloud, scene.sun.to_sun(), &set).unwrap()))
    });
    // The other two lights of a frame (paper §8.1): sky from above, ground
    // from below, and the whole per-frame set.
    g.bench_function("build_cumulus_toml_512_sky", |b| {
        b.iter(|| black_box(LightMaps::build_cloud(&cloud, Vec3::Y, &set).unwrap()))
    });
    g.bench_function("build_cumulus_toml_512_ground", |b| {
        b.iter(|| black_box(LightMaps::build_cloud(&cloud, -Vec3::Y, &set).unwrap()))
    });
    g.bench_function("build_cumulus_toml_512_three_lights", |b| {
        b.iter(|| {
            black_box(LightMaps::build_cloud(&cloud, scene.sun.to_sun(), &set).unwrap());
            black_box(LightMaps::build_cloud(&cloud, Vec3::Y, &set).unwrap());
            black_box(LightMaps::build_cloud(&cloud, -Vec3::Y, &set).unwrap())
        })
    });
    // `render.order1_attenuation = "density"`: the sun's optical-depth map
    // (rasterised crossings, the band marched with the full density).
    let sun_maps = LightMaps::build_cloud(&cloud, scene.sun.to_sun(), &set).unwrap();
    let march = cloudref::lightmaps::cloud_march(&cloud).unwrap();
    g.bench_function("tau_map_cumulus_toml_512_sun", |b| {
        b.iter(|| {
            black_box(
                cloudref::lightmaps::OpticalDepthMap::build(
                    cloud.mesh(),
                    sun_maps.frame(),
                    &march,
                    cloud.extinction(),
                )
                .unwrap(),
            )
        })
    });
    g.finish();
    coverage(c);
}

/// The finite model's coverage (`CoverageSat::lateral_coverage`) on the
/// collectors of a real render: the shipped cumulus at 200×150, every
/// multiple-scattering pixel in the render's tile order (16×16 tiles, rows
/// within a tile), each light's search per group run once to record its
/// (c, σ); the bench replays the recorded calls in that order, so that the
/// tables' cache behaviour is the render's.
fn coverage(c: &mut Criterion) {
    use cloudref::render::kernel::{self, MS_GROUPS};
    use cloudref::render::{Assets, Frame, RenderSettings};
    use cloudref::transport::Group;
    let scene =
        cloudref::scene::Scene::load(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cumulus.toml"))
            .unwrap();
    let cloud = cloudref::geometry::CloudGeometry::build(&scene).unwrap();
    let assets = Assets::prepare(&scene, None).unwrap();
    let settings = RenderSettings {
        width: Some(200),
        height: Some(150),
        ..RenderSettings::default()
    };
    let frame = Frame::prepare(&scene, &settings, &cloud).unwrap();
    let (w, h) = (frame.width, frame.height);
    let (sats, calls) = frame.with_kernel(&cloud, &assets, |k| {
        let sats: Vec<_> = k
            .lights
            .iter()
            .map(|l| {
                l.coverage
                    .expect("the shipped cumulus uses the finite model")
                    .clone()
            })
            .collect();
        let mut calls: Vec<(usize, Vec3, f32)> = Vec::new();
        for (ty, tx) in
            (0..h.div_ceil(16)).flat_map(|ty| (0..w.div_ceil(16)).map(move |tx| (ty, tx)))
        {
            for y in ty * 16..(ty * 16 + 16).min(h) {
                for x in tx * 16..(tx * 16 + 16).min(w) {
                    let o = kernel::shade_pixel(k, x, y);
                    if !o.has_ms {
                        continue;
                    }
                    let u = -kernel::camera_ray(&k.camera, x, y);
                    for (li, light) in k.lights.iter().enumerate() {
                        let mut prm = k.params;
                        prm.iterations = light.iterations;
                        for g in 0..MS_GROUPS {
                            let r = kernel::collector_search(
                                k.model,
                                light.maps,
                                light.to_light,
                                Group::multiple(g),
                                o.ms_point,
                                u,
                                &prm,
                            );
                            if r.t > 0.0 {
                                calls.push((li, r.c, r.sigma));
                            }
                        }
                    }
                }
            }
        }
        (sats, calls)
    });
    let mut g = c.benchmark_group("lightmaps");
    g.sample_size(20);
    g.bench_function(
        format!("coverage_cumulus_200x150_{}_calls", calls.len()),
        |b| {
            b.iter(|| {
                let mut s = 0.0f32;
                for &(li, cc, sigma) in &calls {
                    s += sats[li].lateral_coverage(cc, sigma);
                }
                black_box(s)
            })
        },
    );
    g.finish();
}

criterion_group! {
    name = benches;
    // Plots off: criterion's plotters backend panics on this machine's fonts,
    // and the numbers are what docs/performance.md records.
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
