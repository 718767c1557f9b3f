//! `cloudref slab`: one Monte-Carlo slab simulation (fluxes and/or views).

use clap::Args as ClapArgs;
use cloudref::transport::{
    simulate_fluxes, simulate_view, FluxOptions, Medium, PhaseSpec, ViewConfig, ViewOptions,
    ViewRequest, DEFAULT_EXTINCTION_PER_M, ORDER_GROUPS,
};
use cloudref::{Error, Result};
use serde_json::{json, Value};

/// Simulate light transport in a plane-parallel cloud slab lit by the sun on
/// its top face. Lengths are metres with --t-m, optical depths with --tau.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Phase function: iso, hg:G, mie (truncated forward peak) or mie-full.
    #[arg(long)]
    pub phase: String,
    /// Optical thickness of the physical medium (full phase function).
    #[arg(long, conflicts_with = "t_m", required_unless_present = "t_m")]
    pub tau: Option<f64>,
    /// Thickness in metres, at the default cloud extinction (0.045239 m⁻¹).
    #[arg(long = "t-m")]
    pub t_m: Option<f64>,
    /// μ_L = cos φ_L, the cosine of the sun's zenith angle from the lit face's normal.
    #[arg(long = "mu-l")]
    pub mu_l: f64,
    /// A viewpoint D_OVER_T,PHI_V_DEG,PSI_V_DEG: depth as a fraction of t,
    /// φ_V = angle(u, n) of the radiance's travel direction u, ψ_V its azimuth
    /// from the sun's (0 = toward the sun's side). Repeatable.
    #[arg(long = "view", allow_hyphen_values = true)]
    pub views: Vec<String>,
    /// Also compute plane albedo and transmittances per order group.
    #[arg(long)]
    pub fluxes: bool,
    /// Sample budget: photons for --fluxes, paths per --view (default 4194304 / 262144).
    #[arg(long)]
    pub samples: Option<u64>,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

fn parse_view(s: &str) -> Result<(f64, f64, f64)> {
    let fix = "write --view D_OVER_T,PHI_V_DEG,PSI_V_DEG, e.g. --view 0.1,30,0";
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(Error::arg(
            "--view",
            format!("'{s}' needs 3 comma-separated numbers"),
            fix,
        ));
    }
    let mut v = [0.0; 3];
    for (x, p) in v.iter_mut().zip(&parts) {
        *x = p
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| Error::arg("--view", format!("'{p}' in '{s}' is not a number"), fix))?;
    }
    if !(0.0..=1.0).contains(&v[0]) {
        return Err(Error::arg(
            "--view",
            format!("D_OVER_T = {} must be in [0, 1]", v[0]),
            fix,
        ));
    }
    if !(0.0..=180.0).contains(&v[1]) {
        return Err(Error::arg(
            "--view",
            format!("PHI_V_DEG = {} must be in [0, 180]", v[1]),
            fix,
        ));
    }
    Ok((v[0], v[1], v[2]))
}

/// Runs the command.
pub fn run(a: Args) -> Result<i32> {
    let spec = PhaseSpec::parse(&a.phase, "--phase")?;
    let medium = Medium::from_spec(&spec, "--phase")?;
    let (tau, metres_per_tau, unit) = match (a.tau, a.t_m) {
        (Some(t), None) => (t, 1.0, "optical depth"),
        (None, Some(m)) => {
            if !(m.is_finite() && m > 0.0) {
                return Err(Error::arg(
                    "--t-m",
                    format!("must be > 0, got {m}"),
                    "thickness in metres",
                ));
            }
            (
                m * DEFAULT_EXTINCTION_PER_M,
                1.0 / DEFAULT_EXTINCTION_PER_M,
                "m",
            )
        }
        _ => {
            return Err(Error::arg(
                "--tau/--t-m",
                "give exactly one",
                "e.g. --tau 10 or --t-m 500",
            ))
        }
    };
    cloudref::transport::flux::check_tau(tau, if a.tau.is_some() { "--tau" } else { "--t-m" })?;
    cloudref::transport::flux::check_mu(a.mu_l, "--mu-l")?;
    if a.views.is_empty() && !a.fluxes {
        return Err(Error::arg(
            "--view/--fluxes",
            "nothing to compute",
            "add --fluxes and/or --view D,PHI,PSI",
        ));
    }
    if a.samples == Some(0) || a.samples == Some(1) {
        return Err(Error::arg(
            "--samples",
            "need at least 2",
            "e.g. --samples 100000",
        ));
    }
    let mut out = serde_json::Map::new();
    out.insert("groups".into(), json!(ORDER_GROUPS));
    let mut text = String::new();
    if a.fluxes {
        let n = a.samples.unwrap_or(1 << 22);
        let opts = FluxOptions {
            max_photons: n,
            min_photons: n.min(1 << 16),
            seed: a.seed,
            ..Default::default()
        };
        let f = simulate_fluxes(&medium, tau, a.mu_l, &opts)?;
        out.insert("R".into(), json!(f.r));
        out.insert("T".into(), json!(f.t));
        out.insert("R_stderr".into(), json!(f.r_se));
        out.insert("T_stderr".into(), json!(f.t_se));
        out.insert("T_direct".into(), json!(f.t_direct));
        out.insert("R_total".into(), json!(f.r_total.0));
        out.insert("T_total".into(), json!(f.t_total.0));
        out.insert("photons".into(), json!(f.photons));
        out.insert("stopped".into(), json!(f.stop.as_str()));
        text += &format!(
            "R = {:.6} ± {:.6}   T_diffuse = {:.6} ± {:.6}   T_direct = {:.6}   ({} photons, stopped: {})\n",
            f.r_total.0,
            f.r_total.1,
            f.t_total.0,
            f.t_total.1,
            f.t_direct,
            f.photons,
            f.stop.as_str()
        );
        for (g, name) in ORDER_GROUPS.iter().enumerate() {
            text += &format!("  {name:>5}: R {:.6}  T {:.6}\n", f.r[g], f.t[g]);
        }
    }
    let mut views: Vec<Value> = Vec::new();
    for (i, v) in a.views.iter().enumerate() {
        let (dt, phi_deg, psi_deg) = parse_view(v)?;
        let n = a.samples.unwrap_or(1 << 18);
        let req = ViewRequest {
            tau,
            depth: dt * tau,
            mu_v: phi_deg.to_radians().cos(),
            configs: vec![ViewConfig {
                psi: psi_deg.to_radians(),
                mu_l: a.mu_l,
            }],
        };
        let opts = ViewOptions {
            max_paths: n,
            min_paths: n.min(1 << 12),
            seed: a.seed,
            stream: i as u64,
            ..Default::default()
        };
        let r = simulate_view(&medium, &req, &opts)?;
        let g = &r.groups[0];
        let l = metres_per_tau;
        let col = |f: &dyn Fn(&cloudref::transport::GroupEstimate) -> f64| {
            g.iter().map(f).collect::<Vec<f64>>()
        };
        views.push(json!({
            "d": dt * tau * l,
            "phi_v_deg": phi_deg,
            "psi_v_deg": psi_deg,
            "T": col(&|e| e.t),
            "T_stderr": col(&|e| e.t_se),
            "cx": col(&|e| e.cx * l),
            "cz": col(&|e| e.cz * l),
            "sigma": col(&|e| e.sigma * l),
            "cx_stderr": col(&|e| e.cx_se * l),
            "cz_stderr": col(&|e| e.cz_se * l),
            "sigma_stderr": col(&|e| e.sigma_se * l),
            "T_total": r.total[0].t,
            "T_total_stderr": r.total[0].t_se,
            "paths": r.paths,
            "stopped": r.stop.as_str(),
        }));
        let tot = r.total[0];
        text += &format!(
            "view d = {:.4} {unit}, φ_V = {phi_deg}°, ψ_V = {psi_deg}°: T = {:.6e} ± {:.2e}, c = ({:.4}, {:.4}) {unit}, σ = {:.4} {unit} ({} paths, stopped: {})\n",
            dt * tau * l,
            tot.t,
            tot.t_se,
            tot.cx * l,
            tot.cz * l,
            tot.sigma * l,
            r.paths,
            r.stop.as_str()
        );
        for (k, name) in ORDER_GROUPS.iter().enumerate() {
            text += &format!(
                "  {name:>5}: T {:.6e} ± {:.1e}  c ({:.4}, {:.4})  σ {:.4}\n",
                g[k].t,
                g[k].t_se,
                g[k].cx * l,
                g[k].cz * l,
                g[k].sigma * l
            );
        }
    }
    if !a.views.is_empty() {
        out.insert("views".into(), Value::Array(views));
    }
    out.insert("length_unit".into(), json!(unit));
    if a.json {
        println!("{}", Value::Object(out));
    } else {
        print!("{text}");
    }
    Ok(0)
}
