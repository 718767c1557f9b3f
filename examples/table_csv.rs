//! One order group of a Monte-Carlo transport table as CSV, one line per
//! table node: the node indices, its inputs (φ_V, ψ_V, φ_L in radians, d/t,
//! t in optical depths) and T there. For studies of the table outside
//! cloudref (`docs/fit_taper_study.py`).
//!
//! `cargo run --release --example table_csv -- GROUP [TABLE.ctt] > group.csv`

use cloudref::transport::{Group, TransportTable, ORDER_GROUPS};
use std::io::Write;
use std::path::Path;

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn run() -> cloudref::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 2 && a.len() != 3 {
        return Err(cloudref::Error::arg(
            "arguments",
            format!("{} given", a.len().saturating_sub(1)),
            "GROUP [TABLE.ctt]",
        ));
    }
    let group = Group::from_label(&a[1]).ok_or_else(|| {
        cloudref::Error::arg(
            "GROUP",
            format!("{:?} is not a group", a[1]),
            format!("one of {}", ORDER_GROUPS.join(", ")),
        )
    })?;
    let table = TransportTable::load(Path::new(a.get(2).map_or("data/transport.ctt", |s| s)))?;
    let gr = table.grid();
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let io = |e: std::io::Error| cloudref::Error::io(Path::new("stdout"), e);
    writeln!(out, "it,iv,ip,il,id,phv,psi,phl,dt,t,T").map_err(io)?;
    for it in 0..gr.n_t {
        for id in 0..gr.n_d {
            for il in 0..gr.n_phi_l {
                for ip in 0..gr.n_psi {
                    for iv in 0..gr.n_phi_v {
                        let [phv, psi, phl, dt, t] = table.sample_point(iv, ip, il, id, it);
                        let c = table.lookup(
                            group,
                            phv.cos() as f32,
                            psi as f32,
                            phl.cos() as f32,
                            (dt * t) as f32,
                            t as f32,
                        );
                        writeln!(
                            out,
                            "{it},{iv},{ip},{il},{id},{phv},{psi},{phl},{dt},{t},{}",
                            c.t
                        )
                        .map_err(io)?;
                    }
                }
            }
        }
    }
    out.flush().map_err(io)?;
    Ok(())
}
