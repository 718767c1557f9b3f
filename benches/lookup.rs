//! Criterion bench of the canonical transport table's lookups (issue 7) on
//! the inputs of a real render: the shipped cumulus at 200×150 is rendered
//! once (one thread) through a recording model that logs every lookup the
//! collector search makes (the `lookup_all` of each search's shared first
//! iteration, then the per-group lookups of the lockstep iterations, which
//! are regrouped into the 8-lane `lookup_lanes` calls the renderer makes:
//! lane g − 1 = group g, a new call when the group does not increase).
//! Then, over the whole recorded sequence (in render order, so the table's
//! cache behaviour is that of the render):
//! - `lanes`: [`TransportTable::lookup_lanes`] per recorded call;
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
use cloudref::transport::table::{acos_f32, ln_f32, LookupArgs};
use cloudref::transport::{
    Canonical, CanonicalModel, TransportTable, DEFAULT_TABLE_PATH, N_GROUPS,
};

/// One recorded lookup: `group` = usize::MAX marks a `lookup_all`.
type Rec = (usize, [f32; 5]);

struct Recorder {
    table: TransportTable,
    log: Mutex<Vec<Rec>>,
}

impl CanonicalModel for Recorder {
    fn lookup(&self, group: usize, mu_v: f32, psi_v: f32, mu_l: f32, d: f32, t: f32) -> Canonical {
        self.log
            .lock()
            .unwrap()
            .push((group, [mu_v, psi_v, mu_l, d, t]));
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
            .push((usize::MAX, [mu_v, psi_v, mu_l, d, t]));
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
        if g == usize::MAX {
            out.lanes.extend(cur.take().map(|(a, m, _)| (a, m)));
            out.all.push(x);
            continue;
        }
        if let Some((a, m, last)) = cur.as_mut() {
            if g > *last && (1..=8).contains(&g) {
                a[g - 1] = args(g, x);
                *m |= 1 << (g - 1);
                *last = g;
                continue;
            }
        }
        out.lanes.extend(cur.take().map(|(a, m, _)| (a, m)));
        if (1..=8).contains(&g) {
            let mut a = [LookupArgs::default(); 8];
            a[g - 1] = args(g, x);
            cur = Some((a, 1 << (g - 1), g));
        }
    }
    out.lanes.extend(cur.take().map(|(a, m, _)| (a, m)));
    out
}

fn args(group: usize, x: [f32; 5]) -> LookupArgs {
    LookupArgs {
        group,
        mu_v: x[0],
        psi_v: x[1],
        mu_l: x[2],
        d_tau: x[3],
        t_tau: x[4],
    }
}

/// The session-3 `lookup_lanes` (before the packed-lane rewrite), kept here
/// as the bench's baseline, over the table's public API.
#[allow(clippy::needless_range_loop)]
#[inline(never)]
fn old_lookup_lanes<const L: usize>(
    table: &TransportTable,
    args: &[LookupArgs; L],
    active: u32,
) -> [Canonical; L] {
    // Per lane: the axis coordinates, every lane (dead lanes compute on
    // their arguments too and are masked below): straight-line code once
    // ψ is wrapped (out-of-range ψ, which the kernel never passes, take
    // the scalar libm path first).
    let mut live = 0u32;
    let mut psi = [0.0f32; L];
    for l in 0..L {
        if active & (1 << l) != 0 && args[l].group < N_GROUPS {
            live |= 1 << l;
        }
        psi[l] = args[l].psi_v;
        if psi[l].abs() > std::f32::consts::PI {
            psi[l] = psi[l].sin().atan2(psi[l].cos());
        }
    }
    let mut x = [[0.0f32; L]; 5];
    let mut flip = [1.0f32; L];
    for l in 0..L {
        let a = &args[l];
        let (xl, f) = old_coords(a.mu_v, psi[l], a.mu_l, a.d_tau, a.t_tau);
        for ax in 0..5 {
            x[ax][l] = xl[ax];
        }
        flip[l] = f;
    }
    // Per axis, all lanes at once (straight-line f32 code LLVM
    // vectorises): TableAxis::locate's texel position, its lower sample's
    // offset and the two weights; dead lanes get offset 0, weights 0.
    // Offsets count quads (4 values: one group's T, c_x, c_z, σ).
    let g = &table.header.grid;
    let n = [g.n_phi_v, g.n_psi, g.n_phi_l, g.n_d, g.n_t];
    let mut lo_o = [[0u32; L]; 5];
    let mut hi_o = [[0u32; L]; 5];
    let mut lo_w = [[0.0f32; L]; 5];
    let mut hi_w = [[0.0f32; L]; 5];
    let mut stride = N_GROUPS as u32; // N_GROUPS·4 values = N_GROUPS quads
    for ax in 0..5 {
        let axis = &table.axes()[ax];
        let n_a = n[ax];
        for l in 0..L {
            let (i0, w) = axis.locate(x[ax][l]);
            let alive = live & (1 << l) != 0;
            lo_o[ax][l] = if alive { i0 as u32 * stride } else { 0 };
            hi_o[ax][l] = if alive {
                (i0 + 1).min(n_a - 1) as u32 * stride
            } else {
                0
            };
            lo_w[ax][l] = if alive { 1.0 - w } else { 0.0 };
            hi_w[ax][l] = if alive { w } else { 0.0 };
        }
        stride *= n_a as u32;
    }
    // The tensor-product expansion of `corners_strided`, lanes inner:
    // the same left-to-right weight products per lane.
    let mut off = [[0u32; L]; 32];
    let mut wt = [[0.0f32; L]; 32];
    for l in 0..L {
        off[0][l] = if live & (1 << l) != 0 {
            args[l].group as u32
        } else {
            0
        };
        wt[0][l] = 1.0;
    }
    let mut len = 1usize;
    for ax in 0..5 {
        for k in 0..len {
            for l in 0..L {
                let (o, w) = (off[k][l], wt[k][l]);
                off[k + len][l] = o + hi_o[ax][l];
                wt[k + len][l] = w * hi_w[ax][l];
                off[k][l] = o + lo_o[ax][l];
                wt[k][l] = w * lo_w[ax][l];
            }
        }
        len *= 2;
    }
    let (quads, _) = table.values.as_chunks::<4>();
    let mut acc = [[0.0f32; 4]; L];
    for k in 0..32 {
        for l in 0..L {
            // Dead lanes read quad 0 with weight 0 (finite values: 0).
            let v = &quads[off[k][l] as usize];
            let w = wt[k][l];
            for f in 0..4 {
                acc[l][f] += w * v[f];
            }
        }
    }
    std::array::from_fn(|l| {
        if live & (1 << l) == 0 {
            return Canonical::default();
        }
        Canonical {
            t: acc[l][0],
            cx: acc[l][1] * flip[l],
            cz: acc[l][2],
            sigma: acc[l][3],
        }
    })
}

/// The session-3 `lookup_all` (corners then a 36-value blend per corner).
#[allow(clippy::needless_range_loop)]
#[inline(never)]
fn old_lookup_all(table: &TransportTable, x: &[f32; 5]) -> [Canonical; N_GROUPS] {
    const W: usize = N_GROUPS * 4;
    let psi = if x[1].abs() <= std::f32::consts::PI {
        x[1]
    } else {
        x[1].sin().atan2(x[1].cos())
    };
    let (c, flip) = old_coords(x[0], psi, x[2], x[3], x[4]);
    let g = &table.header.grid;
    let n = [g.n_phi_v, g.n_psi, g.n_phi_l, g.n_d, g.n_t];
    let mut stride = [0usize; 5];
    let mut s = W;
    for a in 0..5 {
        stride[a] = s;
        s *= n[a];
    }
    let mut offset = [0usize; 32];
    let mut weight = [0.0f32; 32];
    weight[0] = 1.0;
    let mut len = 1usize;
    for a in 0..5 {
        let (i0, w) = table.axes()[a].locate(c[a]);
        let lo = (i0 * stride[a], 1.0 - w);
        let hi = ((i0 + 1).min(n[a] - 1) * stride[a], w);
        for k in 0..len {
            let (o, x) = (offset[k], weight[k]);
            offset[k + len] = o + hi.0;
            weight[k + len] = x * hi.1;
            offset[k] = o + lo.0;
            weight[k] = x * lo.1;
        }
        len *= 2;
    }
    let mut acc = [0.0f32; W];
    for k in 0..32 {
        let (e, wt) = (offset[k], weight[k]);
        let v: &[f32; W] = table.values[e..e + W].try_into().unwrap();
        for f in 0..W {
            acc[f] += wt * v[f];
        }
    }
    std::array::from_fn(|g| Canonical {
        t: acc[4 * g],
        cx: acc[4 * g + 1] * flip,
        cz: acc[4 * g + 2],
        sigma: acc[4 * g + 3],
    })
}

/// The session-3 `coords_wrapped`.
fn old_coords(mu_v: f32, psi: f32, mu_l: f32, d_tau: f32, t_tau: f32) -> ([f32; 5], f32) {
    let phi_v = acos_f32(mu_v.clamp(-1.0, 1.0));
    let flip = if psi < 0.0 { -1.0 } else { 1.0 };
    let phi_l = acos_f32(mu_l.clamp(0.0, 1.0));
    let t = t_tau.max(1e-30);
    let q = acos_f32((1.0 - 2.0 * (d_tau / t)).clamp(-1.0, 1.0)) * std::f32::consts::FRAC_1_PI;
    ([phi_v, psi.abs(), phi_l, q, ln_f32(t)], flip)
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
        table.values.len() * 4 / 1024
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
    // The rewrite is bit-identical to the baseline on every recorded call.
    for (a, m) in &rec.lanes {
        let (x, y) = (table.lookup_lanes(a, *m), old_lookup_lanes(&table, a, *m));
        for l in 0..8 {
            let b = |c: &Canonical| [c.t, c.cx, c.cz, c.sigma].map(f32::to_bits);
            assert_eq!(b(&x[l]), b(&y[l]), "lane {l} of {a:?} ({m:#b})");
        }
    }
    let hot: Vec<_> = rec
        .lanes
        .iter()
        .take(64)
        .cycle()
        .take(rec.lanes.len())
        .cloned()
        .collect();
    // Old and new alternated pass by pass, the fastest pass of each kept:
    // robust to the load of a shared machine, unlike one criterion group
    // after the other.
    let pass = |new: bool| {
        let t0 = std::time::Instant::now();
        let mut s = 0.0f32;
        for (a, m) in &rec.lanes {
            let r = if new {
                table.lookup_lanes(black_box(a), *m)
            } else {
                old_lookup_lanes(&table, black_box(a), *m)
            };
            s += r.iter().map(|c| c.t + c.sigma).sum::<f32>();
        }
        black_box(s);
        t0.elapsed().as_secs_f64()
    };
    let pass_all = |new: bool| {
        let t0 = std::time::Instant::now();
        let mut s = 0.0f32;
        for x in &rec.all {
            let x = black_box(x);
            let r = if new {
                table.lookup_all(x[0], x[1], x[2], x[3], x[4])
            } else {
                old_lookup_all(&table, x)
            };
            s += r.iter().map(|c| c.t + c.sigma).sum::<f32>();
        }
        black_box(s);
        t0.elapsed().as_secs_f64()
    };
    for x in &rec.all {
        let (a, b) = (
            table.lookup_all(x[0], x[1], x[2], x[3], x[4]),
            old_lookup_all(&table, x),
        );
        for g in 0..N_GROUPS {
            let b2 = |c: &Canonical| [c.t, c.cx, c.cz, c.sigma].map(f32::to_bits);
            assert_eq!(b2(&a[g]), b2(&b[g]), "group {g} of lookup_all{x:?}");
        }
    }
    let mut best = [f64::MAX; 4];
    for _ in 0..15 {
        best[0] = best[0].min(pass(true));
        best[1] = best[1].min(pass(false));
        best[2] = best[2].min(pass_all(true));
        best[3] = best[3].min(pass_all(false));
    }
    eprintln!(
        "A/B, fastest of 15 alternated passes over the recorded calls: lookup_lanes {:.2} ms, session-3 lookup_lanes {:.2} ms ({:.2}x); lookup_all {:.2} ms, session-3 lookup_all {:.2} ms ({:.2}x)",
        best[0] * 1e3,
        best[1] * 1e3,
        best[1] / best[0],
        best[2] * 1e3,
        best[3] * 1e3,
        best[3] / best[2],
    );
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
    g.bench_function("lanes_session3_hot", |b| {
        b.iter(|| {
            let mut s = 0.0f32;
            for (a, m) in &hot {
                let r = old_lookup_lanes(&table, black_box(a), *m);
                s += r.iter().map(|c| c.t + c.sigma).sum::<f32>();
            }
            s
        })
    });
    g.bench_function("lanes_session3", |b| {
        b.iter(|| {
            let mut s = 0.0f32;
            for (a, m) in &rec.lanes {
                let r = old_lookup_lanes(&table, black_box(a), *m);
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
