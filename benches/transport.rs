//! Slab Monte-Carlo speed: scattering events per second on one core.
//! `cargo bench --bench transport`. Throughput is reported in events/s
//! ("elements"); each benchmark runs on the calling thread only.

use cloudref::optics::HenyeyGreenstein;
use cloudref::rng::Rng;
use cloudref::transport::walk::{trace_adjoint, trace_forward};
use cloudref::transport::Medium;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glam::DVec3;
use std::hint::black_box;

fn forward_events(phase: &dyn cloudref::optics::PhaseFunction, tau: f64, n: u64) -> u64 {
    let dir = DVec3::new(0.0, -0.8, -0.6);
    (0..n)
        .map(|i| trace_forward(phase, tau, dir, &mut Rng::for_item(1, &[0, i])).1 as u64)
        .sum()
}

fn bench(c: &mut Criterion) {
    let hg = HenyeyGreenstein::new(0.85).unwrap();
    let mie = Medium::from_spec(&cloudref::transport::PhaseSpec::Mie, "bench").unwrap();
    let mut g = c.benchmark_group("slab");
    g.sample_size(10);

    // the bare walk (free path + phase sampling + rotation), HG g = 0.85, τ = 32
    let n = 2000;
    let ev = forward_events(&hg, 32.0, n);
    g.throughput(Throughput::Elements(ev));
    g.bench_function("forward_walk_hg085_tau32", |b| {
        b.iter(|| black_box(forward_events(&hg, 32.0, n)))
    });

    // the same walk with the tabulated truncated Mie sampler (exact inverse CDF)
    let ev = forward_events(mie.phase(), 32.0, n);
    g.throughput(Throughput::Elements(ev));
    g.bench_function("forward_walk_mie_tau32", |b| {
        b.iter(|| black_box(forward_events(mie.phase(), 32.0, n)))
    });

    // adjoint walk with next-event estimation toward 30 suns at every vertex
    // (the table's inner loop: 5 ψ × 6 φ_L), truncated Mie, τ = 16, d = 1
    let suns: Vec<DVec3> = (0..30)
        .map(|k| {
            let (psi, mu) = ((k % 5) as f64 * 0.785, 1.0 - (k / 5) as f64 * 0.15);
            let s = (1.0 - mu * mu).sqrt();
            DVec3::new(-s * psi.sin(), mu, s * psi.cos())
        })
        .collect();
    let adj = |n: u64| {
        let mut acc = 0.0;
        let mut events = 0u64;
        let phase = mie.phase();
        for i in 0..n {
            let mut rng = Rng::for_item(2, &[0, i]);
            events += trace_adjoint(
                phase,
                16.0,
                1.0,
                DVec3::new(0.0, -0.6, -0.8),
                &mut rng,
                |_, x, v| {
                    let h = -x.y;
                    for s in &suns {
                        acc += phase.eval(s.dot(v)) * (-h / s.y).exp();
                    }
                },
            ) as u64;
        }
        (events, acc)
    };
    let (ev, _) = adj(500);
    g.throughput(Throughput::Elements(ev));
    g.bench_function("adjoint_nee30_mie_tau16", |b| {
        b.iter(|| black_box(adj(500)))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    // no HTML plots: criterion's plotting backend needs system fonts
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
