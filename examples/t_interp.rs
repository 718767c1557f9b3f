//! The table's interpolation along the thickness t, measured: at the
//! midpoint (in ln t) of every t cell of a table, the slab simulator's T
//! against `TransportTable::lookup`, on a fixed set of views on the angular
//! and depth nodes of the `default` preset (so that, for a table of that
//! preset, only the t blend is between nodes).
//!
//! Per view (one d/t, φ_V, ψ_V, μ_L) the error is Σ_g |T̂_g − T_g| / Σ_g T_g
//! over the order groups 2 … 31+; printed as mean (max) per d/t, then, per
//! group, Σ lookup / Σ simulator over all the views (where the blend sits
//! low or high on average). Used in `docs/transport.md` (*Lookup*).
//!
//! `cargo run --release --example t_interp -- [TABLE.ctt] [PATHS]`
//! (default `data/transport.ctt`, 131072 paths per view cell).

use cloudref::transport::{
    simulate_view, Group, Medium, PhaseSpec, TransportTable, ViewConfig, ViewOptions, ViewRequest,
    ORDER_GROUPS,
};
use std::path::Path;

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

/// d/t on the depth nodes q = 0, 0.4, 1 (q = acos(1 − 2d/t)/π).
const DEPTHS: [f64; 3] = [0.0, 0.345_491_502_812_526_3, 1.0];
/// φ_V in degrees (table nodes).
const PHI_V: [f64; 4] = [15.0, 60.0, 120.0, 165.0];
/// ψ_V in degrees (table nodes).
const PSI_V: [f64; 3] = [0.0, 90.0, 180.0];
/// Sun zeniths φ_L in degrees (table nodes).
const PHI_L: [f64; 2] = [30.0, 60.0];

fn run() -> cloudref::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() > 3 {
        return Err(cloudref::Error::arg(
            "arguments",
            format!("{} given", a.len() - 1),
            "[TABLE.ctt] [PATHS]",
        ));
    }
    let path = a.get(1).map_or("data/transport.ctt", |s| s);
    let table = TransportTable::load(Path::new(path))?;
    let paths: u64 =
        match a.get(2) {
            None => 1 << 17,
            Some(s) => s.parse().ok().filter(|&n| n >= 4096).ok_or_else(|| {
                cloudref::Error::arg("PATHS", format!("{s:?}"), "an integer ≥ 4096")
            })?,
        };
    let spec = PhaseSpec::parse(&table.grid().phase, "the table's phase")?;
    let medium = Medium::from_spec(&spec, "the table's phase")?;
    let gr = table.grid();
    let groups: Vec<Group> = ORDER_GROUPS[1..]
        .iter()
        .filter_map(|g| Group::from_label(g))
        .collect();
    let ln_lo = gr.t_min.ln();
    let step = (gr.t_max.ln() - ln_lo) / (gr.n_t - 1) as f64;
    // per d/t: (sum of errors, max error, views)
    let mut per_d = [(0.0f64, 0.0f64, 0usize); DEPTHS.len()];
    let mut sums = vec![(0.0f64, 0.0f64); groups.len()];
    let mut stream = 0u64;
    for it in 0..gr.n_t - 1 {
        let t = (ln_lo + (it as f64 + 0.5) * step).exp();
        for (k, &dt) in DEPTHS.iter().enumerate() {
            for &phv in &PHI_V {
                let configs: Vec<ViewConfig> = PHI_L
                    .iter()
                    .flat_map(|&phl| {
                        PSI_V.iter().map(move |&psi| ViewConfig {
                            psi: psi.to_radians(),
                            mu_l: phl.to_radians().cos(),
                        })
                    })
                    .collect();
                let req = ViewRequest {
                    tau: t,
                    depth: dt * t,
                    mu_v: phv.to_radians().cos(),
                    configs,
                };
                let opts = ViewOptions {
                    max_paths: paths,
                    min_paths: paths.min(1 << 12),
                    seed: 1,
                    stream,
                    ..Default::default()
                };
                stream += 1;
                let r = simulate_view(&medium, &req, &opts)?;
                for (c, cfg) in req.configs.iter().enumerate() {
                    let (mut err, mut tot) = (0.0, 0.0);
                    for (j, &g) in groups.iter().enumerate() {
                        let truth = r.groups[c][j + 1].t;
                        let l = table
                            .lookup(
                                g,
                                phv.to_radians().cos() as f32,
                                cfg.psi as f32,
                                cfg.mu_l as f32,
                                (dt * t) as f32,
                                t as f32,
                            )
                            .t as f64;
                        err += (l - truth).abs();
                        tot += truth;
                        sums[j].0 += l;
                        sums[j].1 += truth;
                    }
                    if tot > 0.0 {
                        let e = err / tot;
                        per_d[k].0 += e;
                        per_d[k].1 = per_d[k].1.max(e);
                        per_d[k].2 += 1;
                    }
                }
            }
        }
        eprintln!("t = {t:.4} done");
    }
    println!(
        "{path}: {} t nodes, {} midpoints, {paths} paths per view cell",
        gr.n_t,
        gr.n_t - 1
    );
    println!("d/t      mean error (max)   views");
    for (k, &dt) in DEPTHS.iter().enumerate() {
        let (s, m, n) = per_d[k];
        println!("{dt:.3}    {:.3} ({:.3})      {n}", s / n.max(1) as f64, m);
    }
    println!("group  Σ lookup / Σ simulator");
    for (j, g) in ORDER_GROUPS[1..].iter().enumerate() {
        println!("{g:>5}  {:.3}", sums[j].0 / sums[j].1);
    }
    Ok(())
}
