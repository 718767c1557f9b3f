//! The compact fit against the Monte-Carlo table along the depth d, at the
//! table's own depth nodes (q = acos(1 − 2d/t)/π = 0, 0.2, …, 1): per sun
//! zenith φ_L and view angle φ_V (ψ_V = 0), the table's T and the ratio
//! fit / table. Used in `docs/fit.md` (*The lit face*) to show where the
//! paper's depth profile cannot follow the table.
//!
//! `cargo run --release --example fit_profile -- FIT.ctf GROUP T [TABLE.ctt]`
//! (GROUP a label such as `31+`; T an optical thickness, e.g. a table node).

use cloudref::transport::{CanonicalModel, FitModel, Group, TransportTable, ORDER_GROUPS};
use std::path::Path;

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn run() -> cloudref::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 4 && a.len() != 5 {
        return Err(cloudref::Error::arg(
            "arguments",
            format!("{} given", a.len().saturating_sub(1)),
            "FIT.ctf GROUP T [TABLE.ctt]",
        ));
    }
    let fit = FitModel::load(Path::new(&a[1]))?;
    let group = Group::from_label(&a[2]).ok_or_else(|| {
        cloudref::Error::arg(
            "GROUP",
            format!("{:?} is not a group", a[2]),
            format!("one of {}", ORDER_GROUPS.join(", ")),
        )
    })?;
    let t: f32 = a[3]
        .parse()
        .ok()
        .filter(|t: &f32| t.is_finite() && *t > 0.0)
        .ok_or_else(|| {
            cloudref::Error::arg("T", format!("{:?}", a[3]), "a positive optical thickness")
        })?;
    let table = TransportTable::load(Path::new(a.get(4).map_or("data/transport.ctt", |s| s)))?;
    println!(
        "group {}, t = {t}: table T / (fit / table) at q = 0, 0.2, 0.4, 0.6, 0.8, 1",
        a[2]
    );
    for phl in [0f32, 30.0, 60.0] {
        for phv in [0f32, 45.0, 75.0] {
            let (mu_l, mu_v) = (phl.to_radians().cos(), phv.to_radians().cos());
            print!("phi_L {phl:2} phi_V {phv:2}:");
            for k in 0..6 {
                let q = k as f32 / 5.0;
                let d = t * (1.0 - (q * std::f32::consts::PI).cos()) / 2.0;
                let m = table.lookup(group, mu_v, 0.0, mu_l, d, t).t;
                let f = fit.lookup(group, mu_v, 0.0, mu_l, d, t).t;
                if m > 0.0 {
                    print!("  {m:.3e} / {:.3}", f / m);
                } else {
                    print!("  0 / -");
                }
            }
            println!();
        }
    }
    Ok(())
}
