//! Geometry speed: BVH rays/s (closest hit, occlusion, all crossings), the
//! crossing grid's walk (whole rays, and stopped after 50 m inside),
//! distance-field build time and memory, hypertexture density and noise
//! evaluations/s. Run: `cargo bench --bench geometry`.
//! The 512³ distance field (the paper's resolution) is built once outside
//! criterion (it takes seconds) and its time and memory printed to stderr.

use std::hint::black_box;
use std::time::Instant;

use cloudref::geometry::generate::{
    cumulus, icosphere, stratocumulus, CumulusParams, StratocumulusParams,
};
use cloudref::geometry::{
    Bvh, CrossingGrid, DistanceField, Hypertexture, HypertextureParams, Mesh, Perlin, Ray,
};
use cloudref::rng::Rng;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glam::Vec3;

const RAYS: usize = 10_000;

/// Rays from a sphere around the mesh toward random points of its bounds.
fn rays(mesh: &Mesh) -> Vec<Ray> {
    let (lo, hi) = mesh.bounds();
    let c = (lo + hi) * 0.5;
    let r = (hi - lo).length();
    let mut rng = Rng::new(1);
    (0..RAYS)
        .map(|_| {
            let z = 2.0 * rng.f32() - 1.0;
            let phi = std::f32::consts::TAU * rng.f32();
            let s = (1.0 - z * z).sqrt();
            let o = c + Vec3::new(s * phi.cos(), z, s * phi.sin()) * r;
            let t = lo + (hi - lo) * Vec3::new(rng.f32(), rng.f32(), rng.f32());
            Ray::new(o, (t - o).normalize())
        })
        .collect()
}

fn bench_bvh(c: &mut Criterion) {
    let meshes = [
        ("cumulus", cumulus(&CumulusParams::default())),
        (
            "stratocumulus",
            stratocumulus(&StratocumulusParams::default(), 0.0),
        ),
        ("sphere", icosphere(Vec3::new(0.0, 1500.0, 0.0), 500.0, 5)),
    ];
    let mut g = c.benchmark_group("bvh");
    g.throughput(Throughput::Elements(RAYS as u64));
    for (name, mesh) in &meshes {
        let t = Instant::now();
        let bvh = Bvh::build(mesh);
        eprintln!(
            "bvh build {name} ({} triangles): {:?}",
            mesh.triangle_count(),
            t.elapsed()
        );
        let rays = rays(mesh);
        g.bench_function(format!("closest_hit/{name}"), |b| {
            b.iter(|| {
                let mut n = 0u32;
                for r in &rays {
                    n += bvh.closest_hit(r, f32::INFINITY).is_some() as u32;
                }
                black_box(n)
            })
        });
        g.bench_function(format!("occluded/{name}"), |b| {
            b.iter(|| {
                let mut n = 0u32;
                for r in &rays {
                    n += bvh.occluded(r, f32::INFINITY) as u32;
                }
                black_box(n)
            })
        });
        let mut out = Vec::with_capacity(64);
        g.bench_function(format!("crossings/{name}"), |b| {
            b.iter(|| {
                let mut n = 0usize;
                for r in &rays {
                    bvh.crossings(r, &mut out);
                    n += out.len();
                }
                black_box(n)
            })
        });
        let t = Instant::now();
        let grid = CrossingGrid::build(&bvh).unwrap();
        eprintln!(
            "crossing grid {name}: {:?}, {:?} cells of {:.1} m, {} listed",
            t.elapsed(),
            grid.dims(),
            grid.cell(),
            grid.listed()
        );
        // the walk over the whole ray, and stopped after 50 m inside (a
        // free flight or a shadow ray that ends there)
        for (label, reach) in [("grid_walk", f64::INFINITY), ("grid_walk_50m", 50.0)] {
            let (mut pieces, mut hits) = (Vec::new(), Vec::new());
            g.bench_function(format!("{label}/{name}"), |b| {
                b.iter(|| {
                    let mut n = 0.0f64;
                    for r in &rays {
                        let (o, d) = (r.origin.as_dvec3(), r.dir.as_dvec3());
                        let mut wk = grid.walk(&bvh, o, d, f64::INFINITY);
                        let mut inside = 0.0;
                        'ray: loop {
                            pieces.clear();
                            if !wk.advance(&mut pieces, &mut hits) {
                                break;
                            }
                            for &(a, b) in &pieces {
                                inside += b - a;
                                if inside >= reach {
                                    break 'ray;
                                }
                            }
                        }
                        n += inside;
                    }
                    black_box(n)
                })
            });
        }
    }
    g.finish();
}

fn bench_field(c: &mut Criterion) {
    let mesh = cumulus(&CumulusParams::default());
    let bvh = Bvh::build(&mesh);
    let depth = 100.0;
    let mut g = c.benchmark_group("distance_field");
    g.sample_size(10);
    for res in [128u32, 256] {
        let df = DistanceField::build(&mesh, &bvh, depth, res, u64::MAX).unwrap();
        let st = df.stats();
        eprintln!(
            "distance field cumulus {res}: dims {} stored bricks {} of {} ({} computed), {:.1} MiB held, {:.1} MiB peak (dense f32 would be {:.1} MiB)",
            st.dims,
            st.stored_bricks,
            st.bricks.x * st.bricks.y * st.bricks.z,
            st.computed_bricks,
            st.bytes as f64 / 1048576.0,
            st.peak_bytes as f64 / 1048576.0,
            (st.dims.x * st.dims.y * st.dims.z) as f64 * 4.0 / 1048576.0
        );
        g.bench_function(format!("build_cumulus/{res}"), |b| {
            b.iter(|| black_box(DistanceField::build(&mesh, &bvh, depth, res, u64::MAX).unwrap()))
        });
    }
    g.finish();
    if std::env::var_os("CLOUDREF_BENCH_SKIP_512").is_none() {
        let t = Instant::now();
        let df = DistanceField::build(&mesh, &bvh, depth, 512, u64::MAX).unwrap();
        let st = df.stats();
        eprintln!(
            "distance field cumulus 512 (one build): {:?}, dims {}, stored bricks {}, {:.1} MiB held, {:.1} MiB peak (dense f32: {:.1} MiB)",
            t.elapsed(),
            st.dims,
            st.stored_bricks,
            st.bytes as f64 / 1048576.0,
            st.peak_bytes as f64 / 1048576.0,
            (st.dims.x * st.dims.y * st.dims.z) as f64 * 4.0 / 1048576.0
        );
    }
}

fn bench_density(c: &mut Criterion) {
    let mesh = cumulus(&CumulusParams::default());
    let bvh = Bvh::build(&mesh);
    let df = DistanceField::build(&mesh, &bvh, 100.0, 256, u64::MAX).unwrap();
    let ht = Hypertexture::new(
        df,
        HypertextureParams {
            depth: 100.0,
            frequency: 0.01,
            octaves: 4,
            amplitude: 1.0,
            sharpness: 6.0,
            seed: 1,
            offset: Vec3::ZERO,
        },
    );
    // Points in the layer: just inside the surface along the rays' hits.
    let mut pts = Vec::new();
    for r in rays(&mesh) {
        if let Some(h) = bvh.closest_hit(&r, f32::INFINITY) {
            pts.push(r.at(h.t + 30.0));
        }
    }
    let mut g = c.benchmark_group("hypertexture");
    g.throughput(Throughput::Elements(pts.len() as u64));
    g.bench_function("density_in_layer", |b| {
        b.iter(|| pts.iter().map(|&p| ht.density(p)).sum::<f32>())
    });
    g.bench_function("distance_sample", |b| {
        b.iter(|| pts.iter().map(|&p| ht.field().sample(p)).sum::<f32>())
    });
    let perlin = Perlin::new(1);
    g.bench_function("fbm4_f32", |b| {
        b.iter(|| pts.iter().map(|&p| perlin.fbm(p * 0.01, 4)).sum::<f32>())
    });
    let reference = {
        use noise::MultiFractal;
        noise::Fbm::<noise::Perlin>::new(1).set_octaves(4)
    };
    g.bench_function("fbm4_noise_crate_f64", |b| {
        use noise::NoiseFn;
        b.iter(|| {
            pts.iter()
                .map(|&p| reference.get([p.x as f64 * 0.01, p.y as f64 * 0.01, p.z as f64 * 0.01]))
                .sum::<f64>()
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    // No plots: the plotters backend needs a system font this machine lacks.
    config = Criterion::default().without_plots();
    targets = bench_bvh, bench_field, bench_density
}
criterion_main!(benches);
