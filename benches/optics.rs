//! Optics benchmarks: the default RGB polydisperse table (target: under 60 s
//! on 2 cores), one Mie series, and the per-event costs the
//! Monte-Carlo and the renderer pay (table sampling, f32 RGB lookup).
//!
//! Run: `cargo bench --bench optics` (see docs/performance.md).

use cloudref::optics::lut::{RgbPhaseLut, LUT_SIZE};
use cloudref::optics::mie::mie_coefficients;
use cloudref::optics::poly::{water_cloud_spectrum, DEFAULT_RGB_NM};
use cloudref::optics::{
    cloud_c1_phase_0p7um, default_cloud_550nm, Complex, Dsd, PhaseFunction, Settings,
};
use cloudref::progress::Progress;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::Duration;

fn rgb_table(c: &mut Criterion) {
    let mut g = c.benchmark_group("optics");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.bench_function("rgb_table_default_cloud", |b| {
        b.iter(|| {
            water_cloud_spectrum(
                &Dsd::default(),
                &DEFAULT_RGB_NM,
                5.0,
                &Settings::default(),
                &Progress::hidden(),
            )
            .unwrap()
        })
    });
    g.bench_function("default_cloud_550nm_truncated", |b| {
        b.iter(|| default_cloud_550nm(5.0).unwrap())
    });
    g.bench_function("cloud_c1_phase_0p7um", |b| {
        b.iter(|| cloud_c1_phase_0p7um().unwrap())
    });
    g.finish();
}

fn per_call(c: &mut Criterion) {
    let mut g = c.benchmark_group("optics");
    g.measurement_time(Duration::from_secs(2));
    g.bench_function("mie_coefficients_x1000", |b| {
        b.iter(|| mie_coefficients(black_box(1000.0), Complex::new(1.333, -1.96e-9)).unwrap())
    });
    let o = default_cloud_550nm(0.0).unwrap();
    let t = o.phase;
    let mut u = 0.0f64;
    g.bench_function("tabulated_sample_cos", |b| {
        b.iter(|| {
            u += 0.618_033_988_749_895;
            if u >= 1.0 {
                u -= 1.0;
            }
            t.sample_cos(black_box(u))
        })
    });
    g.bench_function("tabulated_eval", |b| {
        b.iter(|| {
            u += 0.618_033_988_749_895;
            if u >= 1.0 {
                u -= 1.0;
            }
            t.eval(black_box(2.0 * u - 1.0))
        })
    });
    let lut = RgbPhaseLut::new([&t, &t, &t], DEFAULT_RGB_NM, LUT_SIZE).unwrap();
    let mut v = 0.0f32;
    g.bench_function("rgb_lut_eval_cos_f32", |b| {
        b.iter(|| {
            v += 0.618_034;
            if v >= 1.0 {
                v -= 1.0;
            }
            lut.eval_cos(black_box(2.0 * v - 1.0))
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    // no plots: the plotters backend needs system fonts the CI image lacks
    config = Criterion::default().without_plots();
    targets = rgb_table, per_call
}
criterion_main!(benches);
