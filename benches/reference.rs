//! Reference path tracer speed: walks per second on the shipped cumulus
//! (4 824 triangles, homogeneous core, HG 0.85 so that one walk serves R, G,
//! B and the Mie optics are not part of the timing), 16×12 pixels × 32 spp (the safe grid, built per run, is part of the timing);
//! and the default droplets' truncated RGB Mie media (three media), one
//! walk for the three channels (`shared`) against one per channel.
//! Run: `cargo bench --bench reference`.

use std::hint::black_box;
use std::sync::Arc;

use cloudref::geometry::CloudGeometry;
use cloudref::optics::HenyeyGreenstein;
use cloudref::reference::{render_reference_with, Media, ReferenceSettings, Stop, Walks};
use cloudref::scene::Scene;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn bench(c: &mut Criterion) {
    let scene = Scene::load_with_overrides(
        concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cumulus.toml"),
        &[
            ("camera.width", "16"),
            ("camera.height", "12"),
            ("cloud.hypertexture.enabled", "false"),
            ("atmosphere.aerial_perspective", "false"),
        ],
    )
    .expect("shipped scene");
    let geo = CloudGeometry::build(&scene).expect("cumulus geometry");
    let media = Media::uniform(
        Arc::new(HenyeyGreenstein::new(0.85).expect("finite g")),
        geo.extinction() as f64,
    )
    .expect("positive extinction");
    let settings = ReferenceSettings {
        stop: Stop::Spp(32),
        ..Default::default()
    };
    let mut g = c.benchmark_group("reference");
    g.sample_size(10);
    g.throughput(Throughput::Elements(16 * 12 * 32));
    g.bench_function("cumulus_hg085_16x12x32spp_walks", |b| {
        b.iter(|| {
            black_box(render_reference_with(&scene, &geo, &media, &settings).expect("render"))
        })
    });
    // The default droplets' RGB Mie media, truncated (three media: three
    // extinctions κ(1 − f_c) and three phase functions), computed once
    // outside the timing: one walk for the three channels against one walk
    // per channel.
    let rgb = Media::from_scene(&scene, &geo, true).expect("the default droplets' optics");
    for walks in [Walks::Shared, Walks::PerChannel] {
        let settings = ReferenceSettings {
            stop: Stop::Spp(32),
            truncated: true,
            walks,
            ..Default::default()
        };
        g.bench_function(
            format!("cumulus_mie_rgb_truncated_16x12x32spp_{}", walks.name()),
            |b| {
                b.iter(|| {
                    black_box(render_reference_with(&scene, &geo, &rgb, &settings).expect("render"))
                })
            },
        );
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
