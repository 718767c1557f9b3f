//! Criterion bench of the canonical transport table's lookups on
//! the inputs of a real render: the shipped cumulus at 200×150 is rendered
//! once (one thread) through a recording model that logs every lookup the
//! collector search makes (the `lookup_all` of each search's shared first
//! iteration, then the per-group lookups of the lockstep iterations, which
//! are regrouped into the 8-lane `lookup_lanes` calls the renderer makes:
//! lane l = the multiple-scattering group l, a new call when the group does not increase).
//! Then, over the whole recorded sequence (in render order, so the table's
//! cache behaviour is that of the render):
//! - `lanes`: [`TransportTable::lookup_lanes`] per recorded call (`lanes_hot`:
//!   the first 64 calls repeated, the table's cache lines hot);
//! - `lanes_scalar`: the same calls as one [`TransportTable::lookup`] per active lane;
//! - `all`: [`TransportTable::lookup_all`] per recorded first iteration.
//!
//! Run: `cargo bench --bench lookup` (a few seconds of setup, then ~10 s).

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use cloudref::render::{render_with, Assets, RenderSettings};
use cloudref::scene::Scene;
use cloudref::transport::{
    Canonical, CanonicalModel, Group, LookupArgs, TransportTable, DEFAULT_TABLE_PATH, N_GROUPS,
};

/// One recorded lookup: the group, `None` for a `lookup_all`.
type Rec = (Option<Group>, [f32; 5]);

struct Recorder {
    table: TransportTable,
    log: Mutex<Vec<Rec>>,
}

impl CanonicalModel for Recorder {
    fn lookup(&self, group: Group, mu_v: f32, psi_v: f32, mu_l: f32, d: f32, t: f32) -> Canonical {
        self.log
            .lock()
            .unwrap()
            .push((Some(group), [mu_v, psi_v, mu_l, d, t]));
        self.table.lookup(group, mu_v, psi_v, mu_l, d, t)
    }
    fn lookup_all(
        &self,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d: f32,
        t: f32,
    ) -> [Canonical; N_GROUPS] {
        self.log
            .lock()
            .unwrap()
            .push((None, [mu_v, psi_v, mu_l, d, t]));
        self.table.lookup_all(mu_v, psi_v, mu_l, d, t)
    }
    fn name(&self) -> &str {
        "recorder"
    }
}

/// The recorded calls: `lookup_all` inputs, and `lookup_lanes` (args, active).
struct Recorded {
    all: Vec<[f32; 5]>,
    lanes: Vec<([LookupArgs; 8], u32)>,
}

fn record(root: &Path, table: &TransportTable) -> Recorded {
    let scene = Scene::load(root.join("scenes/cumulus.toml")).expect("shipped scene");
    let base = Assets::prepare(&scene, None).expect("shipped assets");
    let rec = Arc::new(Recorder {
        table: table.clone(),
        log: Mutex::new(Vec::new()),
    });
    let assets = Assets {
        model: rec.clone(),
        phase: base.phase.clone(),
    };
    let settings = RenderSettings {
        width: Some(200),
        height: Some(150),
        ..RenderSettings::default()
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool")
        .install(|| render_with(&scene, &settings, &assets).expect("render"));
    let log = std::mem::take(&mut *rec.log.lock().unwrap());
    let mut out = Recorded {
        all: Vec::new(),
        lanes: Vec::new(),
    };
    let mut cur: Option<([LookupArgs; 8], u32, usize)> = None;
    for (g, x) in log {
        let Some(g) = g else {
            out.lanes.extend(cur.take().map(|(a, m, _)| (a, m)));
            out.all.push(x);
            continue;
        };
        // the lane of a multiple-scattering group (single scattering: none)
        let Some(l) = g.multiple_index() else {
            out.lanes.extend(cur.take().map(|(a, m, _)| (a, m)));
            continue;
        };
        if let Some((a, m, last)) = cur.as_mut() {
            if l > *last {
                a[l] = args(g, x);
                *m |= 1 << l;
                *last = l;
                continue;
            }
        }
        out.lanes.extend(cur.take().map(|(a, m, _)| (a, m)));
        let mut a = [LookupArgs::default(); 8];
        a[l] = args(g, x);
        cur = Some((a, 1 << l, l));
    }
    out.lanes.extend(cur.take().map(|(a, m, _)| (a, m)));
    out
}

fn args(group: Group, x: [f32; 5]) -> LookupArgs {
    LookupArgs {
        group,
        mu_v: x[0],
        psi_v: x[1],
        mu_l: x[2],
        d_tau: x[3],
        t_tau: x[4],
    }
}

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let table = TransportTable::load(&root.join(DEFAULT_TABLE_PATH)).expect("shipped table");
    let rec = record(root, &table);
    let live: u64 = rec.lanes.iter().map(|(_, m)| m.count_ones() as u64).sum();
    eprintln!(
        "recorded {} lookup_all, {} lookup_lanes calls ({:.2} live lanes per call); table {} KiB",
        rec.all.len(),
        rec.lanes.len(),
        live as f64 / rec.lanes.len().max(1) as f64,
        table.values().len() * 4 / 1024
    );
    let mut hist = [0usize; 9];
    for (_, m) in &rec.lanes {
        hist[m.count_ones() as usize] += 1;
    }
    eprintln!("calls by live lanes 0..=8: {hist:?}");
    let mut g = c.benchmark_group("lookup");
    g.sample_size(10);
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(3));
    g.bench_function("lanes", |b| {
        b.iter(|| {
            let mut s = 0.0f32;
            for (a, m) in &rec.lanes {
                let r = table.lookup_lanes(black_box(a), *m);
                s += r.iter().map(|c| c.t + c.sigma).sum::<f32>();
            }
            s
        })
    });
    // The packed lookups are the scalar lookups on every recorded call.
    for (a, m) in &rec.lanes {
        let x = table.lookup_lanes(a, *m);
        for (l, a) in a.iter().enumerate() {
            let y = if m & (1 << l) != 0 {
                table.lookup(a.group, a.mu_v, a.psi_v, a.mu_l, a.d_tau, a.t_tau)
            } else {
                Canonical::default()
            };
            let b = |c: &Canonical| [c.t, c.cx, c.cz, c.sigma].map(f32::to_bits);
            assert_eq!(b(&x[l]), b(&y), "lane {l} of {a:?} ({m:#b})");
        }
    }
    // The first 64 calls over and over: the table's cache lines stay hot.
    let hot: Vec<_> = rec
        .lanes
        .iter()
        .take(64)
        .cycle()
        .take(rec.lanes.len())
        .cloned()
        .collect();
    g.bench_function("lanes_hot", |b| {
        b.iter(|| {
            let mut s = 0.0f32;
            for (a, m) in &hot {
                let r = table.lookup_lanes(black_box(a), *m);
                s += r.iter().map(|c| c.t + c.sigma).sum::<f32>();
            }
            s
        })
    });
    g.bench_function("lanes_scalar", |b| {
        b.iter(|| {
            let mut s = 0.0f32;
            for (a, m) in &rec.lanes {
                for (l, a) in black_box(a).iter().enumerate() {
                    if m & (1 << l) != 0 {
                        let r = table.lookup(a.group, a.mu_v, a.psi_v, a.mu_l, a.d_tau, a.t_tau);
                        s += r.t + r.sigma;
                    }
                }
            }
            s
        })
    });
    g.bench_function("all", |b| {
        b.iter(|| {
            let mut s = 0.0f32;
            for x in &rec.all {
                let x = black_box(x);
                let r = table.lookup_all(x[0], x[1], x[2], x[3], x[4]);
                s += r.iter().map(|c| c.t + c.sigma).sum::<f32>();
            }
            s
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
