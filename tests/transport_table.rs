//! Transport tables: the `ci` preset regenerated bit for bit, shards merged
//! equal to one run, resume, the file format's rejections, and the lookup's
//! texture semantics against the simulator at the samples.

use cloudref::transport::precompute::{merge, precompute, PrecomputeOptions, Shard};
use cloudref::transport::*;
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cloudref-table-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn ci_table(shard: Shard, threads: usize) -> TransportTable {
    let grid = Grid::preset("ci").unwrap();
    let opts = PrecomputeOptions {
        shard,
        ..Default::default()
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| precompute(&grid, &opts, None).unwrap().0)
}

#[test]
fn ci_preset_is_reproducible_and_shards_merge_bit_identical() {
    let one = ci_table(Shard::ALL, 2);
    assert!(one.is_complete());
    let again = ci_table(Shard::ALL, 1);
    let a = one.to_bytes().unwrap();
    assert_eq!(a, again.to_bytes().unwrap(), "1 vs 2 threads");
    let parts: Vec<(PathBuf, TransportTable)> = (0..3)
        .map(|i| {
            let t = ci_table(Shard { index: i, count: 3 }, 2);
            assert!(!t.is_complete());
            // through the file format, as a cluster job would
            let p = tmp(&format!("part{i}.ctt"));
            t.save(&p).unwrap();
            (p.clone(), TransportTable::load_any(&p).unwrap())
        })
        .collect();
    let merged = merge(&parts, false).unwrap();
    assert_eq!(merged.to_bytes().unwrap(), a, "3 shards merged == one run");
    // missing shard → error naming the problem
    let e = merge(&parts[..2], false).unwrap_err().to_string();
    assert!(e.contains("cells are in no part"), "{e}");
    // the committed CI table (data/transport-ci.ctt) is exactly this run
    let committed =
        std::fs::read("data/transport-ci.ctt").expect("data/transport-ci.ctt is committed");
    assert_eq!(
        committed, a,
        "data/transport-ci.ctt differs from `cloudref precompute --grid ci`"
    );
}

#[test]
fn resume_from_a_checkpoint_loses_nothing() {
    let grid = Grid::preset("ci").unwrap();
    let full = precompute(&grid, &PrecomputeOptions::default(), None)
        .unwrap()
        .0;
    // an "interrupted" run: only shard 0/2 done, saved as the checkpoint
    let half = ci_table(Shard { index: 0, count: 2 }, 2);
    let p = tmp("ckpt.ctt");
    half.save(&p).unwrap();
    let ck = TransportTable::load_any(&p).unwrap();
    let (done, s) = precompute(&grid, &PrecomputeOptions::default(), Some(ck)).unwrap();
    assert_eq!(s.resumed, half.cells().iter().filter(|c| c.done).count());
    assert_eq!(s.computed + s.resumed, grid.n_cells());
    assert_eq!(done.to_bytes().unwrap(), full.to_bytes().unwrap());
    // a checkpoint of another seed is refused
    let other = PrecomputeOptions {
        seed: 2,
        ..Default::default()
    };
    assert!(precompute(&grid, &other, Some(half)).is_err());
}

#[test]
fn loader_rejects_bad_files_with_clear_errors() {
    let t = ci_table(Shard::ALL, 2);
    let good = t.to_bytes().unwrap();
    let p = tmp("bad.ctt");
    let try_load = |b: &[u8]| {
        std::fs::write(&p, b).unwrap();
        TransportTable::load(&p).unwrap_err().to_string()
    };
    let mut b = good.clone();
    b[0] = b'X';
    assert!(try_load(&b).contains("magic"));
    let mut b = good.clone();
    b[8] = 99;
    assert!(try_load(&b).contains("version"));
    let mut b = good.clone();
    let n = b.len();
    b[n / 2] ^= 1;
    assert!(try_load(&b).contains("checksum"));
    assert!(try_load(&good[..good.len() - 100]).contains("checksum"));
    // a partial table is refused by `load` (the renderer's loader)
    let part = ci_table(Shard { index: 1, count: 2 }, 2);
    part.save(&p).unwrap();
    assert!(TransportTable::load(&p)
        .unwrap_err()
        .to_string()
        .contains("incomplete"));
    // and the good one round-trips (stderr at f16 precision)
    std::fs::write(&p, &good).unwrap();
    let back = TransportTable::load(&p).unwrap();
    assert_eq!(back.values(), t.values());
    assert_eq!(back.header(), t.header());
    for (a, b) in back.stderr().iter().zip(t.stderr()) {
        assert!((a - b).abs() <= 1e-3 * b.abs() + 1e-7, "{a} vs {b}");
    }
}

/// The table built into the binary is loaded without its file checksum
/// (`TransportTable::from_shipped_bytes_complete`): so the bytes must match
/// it here, and the shipped loader must give `from_bytes`'s table, bit for
/// bit, its standard errors decoded in bulk as the f16 values one at a time.
/// Every other check still runs on it.
#[test]
fn the_embedded_table_matches_its_checksum_and_loads_as_a_file_does() {
    use cloudref::util::checksum::fnv1a64;
    let b = cloudref::data::TRANSPORT_TABLE.bytes;
    let body = b.len() - 8;
    let stored = u64::from_le_bytes(b[body..].try_into().unwrap());
    assert_eq!(fnv1a64(&b[..body]), stored, "data/transport.ctt is corrupt");
    let name = std::path::Path::new("<embedded data/transport.ctt>");
    let file = TransportTable::from_bytes_complete(b, name).unwrap();
    let shipped = TransportTable::from_shipped_bytes_complete(b, name).unwrap();
    assert_eq!(file.header(), shipped.header());
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
    assert_eq!(bits(file.values()), bits(shipped.values()));
    assert_eq!(bits(file.stderr()), bits(shipped.stderr()));
    // the last n_vals · 2 bytes before the checksum are the f16 errors,
    // relative for T (every fourth), absolute for c and σ
    let n = file.values().len();
    let raw = &b[body - 2 * n..body];
    for (i, ch) in raw.chunks_exact(2).enumerate().step_by(997) {
        let x = half::f16::from_le_bytes([ch[0], ch[1]]).to_f32();
        let want = if i % 4 == 0 { x * file.values()[i] } else { x };
        assert_eq!(file.stderr()[i].to_bits(), want.to_bits(), "stderr {i}");
    }
    // what the renderer loads is that table
    let render = cloudref::render::load_table(None).unwrap();
    assert_eq!(bits(render.values()), bits(file.values()));
    // structure is still checked: a wrong version is refused
    let mut bad = b.to_vec();
    bad[8] = 99;
    let e = TransportTable::from_shipped_bytes_complete(&bad, name).unwrap_err();
    assert!(e.to_string().contains("version"), "{e}");
}

#[test]
fn lookup_hits_samples_interpolates_and_clamps() {
    let t = ci_table(Shard::ALL, 2);
    let g = t.grid().clone();
    // at every sample point the lookup returns the stored value (f32 rounding
    // of the coordinates can move the texel position by ~1e-7)
    for it in 0..g.n_t {
        for id in 0..g.n_d {
            for il in 0..g.n_phi_l {
                for ip in 0..g.n_psi {
                    for iv in 0..g.n_phi_v {
                        let p = t.sample_point(iv, ip, il, id, it);
                        let (mu_v, psi, mu_l) = (p[0].cos() as f32, p[1] as f32, p[2].cos() as f32);
                        let (tt, d) = (p[4] as f32, (p[3] * p[4]) as f32);
                        let e = t.entry(iv, ip, il, id, it);
                        for grp in 0..N_GROUPS {
                            let c = t.lookup(Group::new(grp), mu_v, psi, mu_l, d, tt);
                            let v = t.values()[e + grp * 4];
                            assert!(
                                (c.t - v).abs() <= 1e-4 * v.abs() + 1e-6,
                                "T {grp} {iv}{ip}{il}{id}{it}: {} vs {v}",
                                c.t
                            );
                        }
                    }
                }
            }
        }
    }
    // ψ symmetry applied by the lookup: c_x odd, the rest even
    let a = t.lookup(Group::new(2), 0.5, 1.0, 0.7, 1.0, 3.0);
    let b = t.lookup(Group::new(2), 0.5, -1.0, 0.7, 1.0, 3.0);
    assert!(a.cx != 0.0);
    assert_eq!(a.cx, -b.cx);
    // in the sun's plane c_x is exactly 0 (stored so), and continuous through ψ = 0
    assert_eq!(t.lookup(Group::new(2), 0.5, 0.0, 0.7, 1.0, 3.0).cx, 0.0);
    let c90 = t
        .lookup(
            Group::new(2),
            0.5,
            std::f32::consts::FRAC_PI_2,
            0.7,
            1.0,
            3.0,
        )
        .cx;
    let near = t.lookup(Group::new(2), 0.5, 1e-3, 0.7, 1.0, 3.0).cx;
    assert!(near.abs() <= 1e-3 * c90.abs() + 1e-7, "{near} vs {c90}");
    assert_eq!((a.t, a.cz, a.sigma), (b.t, b.cz, b.sigma));
    // clamping: beyond t_max equals t_max; μ_L → 0 gives T = 0 (grazing row)
    let hi = t.lookup(Group::new(3), 0.2, 0.3, 0.8, 4.0, 8.0);
    let beyond = t.lookup(Group::new(3), 0.2, 0.3, 0.8, 4.0 * 50.0, 8.0 * 50.0);
    assert!((hi.t - beyond.t).abs() <= 1e-6 * hi.t.abs() + 1e-9);
    assert_eq!(t.lookup(Group::new(1), 0.2, 0.3, 0.0, 1.0, 2.0).t, 0.0);
    // halfway between two φ_V samples, the blend is the mean of the two
    let (p0, p1) = (t.sample_point(0, 0, 0, 0, 0), t.sample_point(1, 0, 0, 0, 0));
    let mid = ((p0[0] + p1[0]) / 2.0).cos() as f32;
    let c = t.lookup(Group::new(0), mid, 0.0, 1.0, 0.0, p0[4] as f32);
    let want = 0.5 * (t.values()[t.entry(0, 0, 0, 0, 0)] + t.values()[t.entry(1, 0, 0, 0, 0)]);
    assert!(
        (c.t - want).abs() <= 1e-4 * want.abs() + 1e-7,
        "{} vs {want}",
        c.t
    );
    // every lookup over a sweep of odd inputs is finite
    for &x in &[-2.0f32, -1.0, 0.0, 1e-8, 0.5, 1.0, 3.0, f32::INFINITY] {
        for c in t.lookup_all(x, x, x, x.abs(), x.abs()) {
            assert!(
                c.t.is_finite() && c.cx.is_finite() && c.cz.is_finite() && c.sigma.is_finite(),
                "{x}"
            );
        }
    }
}

#[test]
fn table_samples_equal_direct_simulation() {
    // one cell of the ci table recomputed through simulate_view
    let t = ci_table(Shard::ALL, 2);
    let g = t.grid().clone();
    let (iv, id, it) = (1, 1, 1);
    let c = (it * g.n_d + id) * g.n_phi_v + iv;
    let p = t.sample_point(iv, 1, 1, id, it);
    let mut configs = Vec::new();
    for il in 0..g.n_phi_l - 1 {
        for ip in 0..g.n_psi {
            let q = t.sample_point(iv, ip, il, id, it);
            configs.push(ViewConfig {
                psi: q[1],
                mu_l: q[2].cos(),
            });
        }
    }
    let req = ViewRequest {
        tau: p[4],
        depth: p[3] * p[4],
        mu_v: p[0].cos(),
        configs,
    };
    let opts = ViewOptions {
        max_paths: g.max_paths,
        min_paths: g.min_paths,
        target_rel_ci: g.target_rel_ci,
        seed: 1,
        stream: c as u64,
    };
    let m = Medium::henyey_greenstein(0.85).unwrap();
    let r = simulate_view(&m, &req, &opts).unwrap();
    let e = t.entry(iv, 1, 1, id, it);
    let k = g.n_psi + 1; // il = 1, ip = 1 (ψ = 90°: c_x kept)
    for grp in 0..N_GROUPS {
        assert_eq!(t.values()[e + grp * 4], r.groups[k][grp].t as f32);
        assert_eq!(t.values()[e + grp * 4 + 1], r.groups[k][grp].cx as f32);
        assert_eq!(t.values()[e + grp * 4 + 3], r.groups[k][grp].sigma as f32);
    }
}
