//! Criterion bench of the GPU backend against the CPU one, same machine,
//! same run: the shipped cumulus (Hypertexture on) and stratocumulus at
//! 64×48, each backend rendering the frame's maps and kernel
//! ([`render_cloud`]) from a cloud built once outside the timing: `cpu`,
//! `gpu` (the GPU kernel fed the CPU's light maps, `--gpu-maps cpu`) and
//! `gpu_maps` (the maps built on the GPU too, the default of `--backend gpu`). The GPU's
//! device and compiled kernel are opened on the first frame and kept, as in
//! an animation. On lavapipe (a CPU Vulkan driver) this measures the WGSL
//! kernel as a CPU program; on a hardware adapter, the GPU.
//! Run: `cargo bench --bench gpu` (prints a note and measures nothing when
//! no adapter is usable).

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;
use std::time::Duration;

use cloudref::geometry::CloudGeometry;
use cloudref::gpu::{Backend, MapsOn};
use cloudref::render::{render_cloud, Assets, RenderSettings};
use cloudref::scene::Scene;

fn bench(c: &mut Criterion) {
    match cloudref::gpu::probe() {
        Ok(i) => eprintln!(
            "GPU adapter: {} ({})",
            i.adapter.unwrap_or_default(),
            i.driver.unwrap_or_default()
        ),
        Err(why) => {
            eprintln!("no GPU adapter ({why}): nothing to measure");
            return;
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut g = c.benchmark_group("gpu");
    g.sample_size(10);
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(10));
    for name in ["stratocumulus", "cumulus"] {
        let scene = Scene::load(root.join(format!("scenes/{name}.toml"))).expect("shipped scene");
        let assets = Assets::prepare(&scene, None).expect("shipped table");
        let cloud = CloudGeometry::build(&scene).expect("cloud");
        for (label, backend, gpu_maps) in [
            ("cpu", Backend::Cpu, MapsOn::Cpu),
            ("gpu", Backend::Gpu, MapsOn::Cpu),
            ("gpu_maps", Backend::Gpu, MapsOn::Gpu),
        ] {
            let settings = RenderSettings {
                width: Some(64),
                height: Some(48),
                backend,
                gpu_maps,
                ..RenderSettings::default()
            };
            // the first frame opens the device and compiles the kernel
            render_cloud(&scene, &settings, &assets, &cloud).expect("render");
            g.bench_function(format!("{name}_64x48_{label}"), |b| {
                b.iter(|| render_cloud(&scene, &settings, &assets, &cloud).expect("render"))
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
