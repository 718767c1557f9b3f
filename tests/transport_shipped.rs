//! The shipped table `data/transport.ctt` loads (magic, version, size,
//! checksum, complete) and its samples are what they claim: an independent
//! Monte-Carlo run at one sample point agrees with the stored values.

use cloudref::transport::*;
use std::path::Path;

#[test]
fn shipped_table_loads_and_matches_an_independent_run() {
    let t = TransportTable::load(Path::new(DEFAULT_TABLE_PATH)).unwrap();
    assert_eq!(t.header().grid, Grid::preset("default").unwrap());
    assert!(
        t.header().phase_id.starts_with("mie:"),
        "{}",
        t.header().phase_id
    );
    assert!(t.values().iter().all(|v| v.is_finite()));
    // T ≥ 0 and σ ≥ 0 everywhere
    for e in t.values().chunks_exact(4) {
        assert!(e[0] >= 0.0 && e[3] >= 0.0);
    }
    // sample φ_V = 30°, ψ = 0, φ_L = 15°, d = 0, t = 4.6 (reflection off a thin cloud)
    let (iv, ip, il, id, it) = (2, 0, 1, 0, 2);
    let p = t.sample_point(iv, ip, il, id, it);
    let m = Medium::from_spec(&PhaseSpec::Mie, "test").unwrap();
    let req = ViewRequest {
        tau: p[4],
        depth: p[3] * p[4],
        mu_v: p[0].cos(),
        configs: vec![ViewConfig {
            psi: p[1],
            mu_l: p[2].cos(),
        }],
    };
    let opts = ViewOptions {
        max_paths: 40_000,
        min_paths: 40_000,
        seed: 99,
        ..Default::default()
    };
    let r = simulate_view(&m, &req, &opts).unwrap();
    let e = t.entry(iv, ip, il, id, it);
    let total: f64 = r.groups[0].iter().map(|g| g.t).sum();
    let mut checked = 0;
    for (g, mc) in r.groups[0].iter().enumerate() {
        let (tab, tab_se) = (t.values()[e + g * 4] as f64, t.stderr()[e + g * 4] as f64);
        if mc.t < 0.1 * total {
            continue;
        }
        let se = tab_se.hypot(mc.t_se);
        println!(
            "group {}: table {tab:.5e} ± {tab_se:.1e}, MC {:.5e} ± {:.1e}",
            ORDER_GROUPS[g], mc.t, mc.t_se
        );
        assert!(
            (tab - mc.t).abs() <= 3.5 * se,
            "group {}: {tab} vs {}",
            ORDER_GROUPS[g],
            mc.t
        );
        checked += 1;
    }
    assert!(checked >= 2);
}
