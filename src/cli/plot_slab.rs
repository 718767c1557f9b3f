//! `cloudref plot-slab`: figure-3 and figure-8 style plots of slab transport.

#![allow(clippy::needless_range_loop)] // per-group series indexed in parallel

use clap::{Args as ClapArgs, Subcommand};
use cloudref::plot::{palette, write_png, Axis, Plot, Series, Style};
use cloudref::transport::{
    simulate_fluxes, simulate_view, FluxOptions, Medium, PhaseSpec, TransportTable, ViewConfig,
    ViewOptions, ViewRequest, DEFAULT_EXTINCTION_PER_M, N_GROUPS, ORDER_GROUPS,
};
use cloudref::{Error, Result};
use std::path::PathBuf;

use cloudref::util::atomic::{check_output_file, OutputFormat};

/// One colour per group: the 8-colour palette plus grey for the ninth.
fn color(g: usize) -> (u8, u8, u8) {
    if g < 8 {
        palette(g)
    } else {
        (128, 128, 128)
    }
}

/// Draw slab-transport plots to PNG.
#[derive(ClapArgs, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

/// Which plot.
#[derive(Subcommand, Debug)]
pub enum What {
    /// Figure 3 (right): R and T of each order group vs slab thickness.
    Fluxes(FluxArgs),
    /// Figures 3 (left) and 8: T of each group vs φ_V at fixed (ψ_V, φ_L, d, t).
    Bsdf(BsdfArgs),
}

/// `plot-slab fluxes`.
#[derive(ClapArgs, Debug)]
pub struct FluxArgs {
    /// Phase function: iso, hg:G, mie, mie-full.
    #[arg(long, default_value = "mie")]
    pub phase: String,
    /// μ_L of the sun.
    #[arg(long = "mu-l", default_value_t = 1.0)]
    pub mu_l: f64,
    /// Thinnest slab, metres (default extinction 0.045239 m⁻¹).
    #[arg(long = "t-min-m", default_value_t = 10.0)]
    pub t_min_m: f64,
    /// Thickest slab, metres.
    #[arg(long = "t-max-m", default_value_t = 2000.0)]
    pub t_max_m: f64,
    /// Number of thicknesses (log-spaced).
    #[arg(long, default_value_t = 10)]
    pub n: usize,
    /// Photons per thickness.
    #[arg(long, default_value_t = 200_000)]
    pub samples: u64,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The figure (PNG); `-o` and `--output` are accepted too.
    #[arg(
        long = "plot",
        short_alias = 'o',
        alias = "output",
        value_name = "FILE.png"
    )]
    pub plot: PathBuf,
}

/// `plot-slab bsdf`.
#[derive(ClapArgs, Debug)]
pub struct BsdfArgs {
    /// Phase function: iso, hg:G, mie, mie-full.
    #[arg(long, default_value = "mie")]
    pub phase: String,
    /// Slab thickness in metres (default: the paper's figure 3, 1000 m).
    #[arg(long = "t-m", default_value_t = 1000.0)]
    pub t_m: f64,
    /// Viewpoint depth in metres (figure 3: 100 m).
    #[arg(long = "d-m", default_value_t = 100.0)]
    pub d_m: f64,
    /// Sun zenith angle φ_L in degrees (figure 3: 75°, figure 8: 15°).
    #[arg(long = "phi-l-deg", default_value_t = 75.0)]
    pub phi_l_deg: f64,
    /// View azimuth ψ_V in degrees.
    #[arg(long = "psi-v-deg", default_value_t = 0.0)]
    pub psi_v_deg: f64,
    /// Number of φ_V values over [0, 180]°.
    #[arg(long = "n-phi", default_value_t = 19)]
    pub n_phi: usize,
    /// Paths per φ_V.
    #[arg(long, default_value_t = 20_000)]
    pub samples: u64,
    /// Also draw the lookups of this table (lines; Monte-Carlo as points).
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The figure (PNG); `-o` and `--output` are accepted too.
    #[arg(
        long = "plot",
        short_alias = 'o',
        alias = "output",
        value_name = "FILE.png"
    )]
    pub plot: PathBuf,
}

/// Runs the command.
pub fn run(a: Args) -> Result<i32> {
    match a.what {
        What::Fluxes(f) => fluxes(f),
        What::Bsdf(b) => bsdf(b),
    }
}

fn fluxes(a: FluxArgs) -> Result<i32> {
    check_output_file(&a.plot, "--plot", OutputFormat::Png)?;
    let medium = Medium::from_spec(&PhaseSpec::parse(&a.phase, "--phase")?, "--phase")?;
    if !(a.t_min_m > 0.0 && a.t_max_m > a.t_min_m && a.n >= 2) {
        return Err(Error::arg(
            "--t-min-m/--t-max-m/--n",
            "need 0 < t_min < t_max and n ≥ 2",
            "",
        ));
    }
    let mut r = vec![Vec::new(); N_GROUPS];
    let mut t = vec![Vec::new(); N_GROUPS];
    for i in 0..a.n {
        let tm = a.t_min_m * (a.t_max_m / a.t_min_m).powf(i as f64 / (a.n - 1) as f64);
        let opts = FluxOptions {
            max_photons: a.samples,
            min_photons: a.samples,
            seed: a.seed,
            ..Default::default()
        };
        let f = simulate_fluxes(&medium, tm * DEFAULT_EXTINCTION_PER_M, a.mu_l, &opts)?;
        for g in 0..N_GROUPS {
            r[g].push((tm, f.r[g]));
            t[g].push((tm, f.t[g]));
        }
    }
    let mut series = Vec::new();
    for g in 0..N_GROUPS {
        series.push(Series {
            label: format!("R {}", ORDER_GROUPS[g]),
            points: r[g].clone(),
            color: color(g),
            style: Style::Line,
        });
        series.push(Series {
            label: format!("T {}", ORDER_GROUPS[g]),
            points: t[g].clone(),
            color: color(g),
            style: Style::LinePoints,
        });
    }
    let plot = Plot {
        title: format!(
            "Slab R (lines) and diffuse T (points) per order group, {}, μL = {}",
            a.phase, a.mu_l
        ),
        x: Axis {
            label: "thickness t (m)".into(),
            log: true,
            range: None,
        },
        y: Axis {
            label: "fraction of incident flux".into(),
            log: false,
            range: None,
        },
        series,
        size: (1100, 750),
    };
    write_png(&plot, &a.plot)?;
    println!("wrote {}", a.plot.display());
    Ok(0)
}

fn bsdf(a: BsdfArgs) -> Result<i32> {
    check_output_file(&a.plot, "--plot", OutputFormat::Png)?;
    let medium = Medium::from_spec(&PhaseSpec::parse(&a.phase, "--phase")?, "--phase")?;
    if !(a.t_m > 0.0 && a.d_m >= 0.0 && a.d_m <= a.t_m) {
        return Err(Error::arg("--t-m/--d-m", "need t > 0 and 0 ≤ d ≤ t", ""));
    }
    if a.n_phi < 2 {
        return Err(Error::arg("--n-phi", "need at least 2", ""));
    }
    let table = match &a.table {
        Some(p) => Some(TransportTable::load(p)?),
        None => None,
    };
    let (tau, d) = (
        a.t_m * DEFAULT_EXTINCTION_PER_M,
        a.d_m * DEFAULT_EXTINCTION_PER_M,
    );
    let mu_l = a.phi_l_deg.to_radians().cos();
    let psi = a.psi_v_deg.to_radians();
    let mut mc = vec![Vec::new(); N_GROUPS];
    let mut tab = vec![Vec::new(); N_GROUPS];
    for i in 0..a.n_phi {
        let phi = 180.0 * i as f64 / (a.n_phi - 1) as f64;
        let req = ViewRequest {
            tau,
            depth: d,
            mu_v: phi.to_radians().cos(),
            configs: vec![ViewConfig { psi, mu_l }],
        };
        let opts = ViewOptions {
            max_paths: a.samples,
            min_paths: a.samples,
            seed: a.seed,
            stream: i as u64,
            ..Default::default()
        };
        let r = simulate_view(&medium, &req, &opts)?;
        for g in 0..N_GROUPS {
            mc[g].push((phi, r.groups[0][g].t));
        }
        if let Some(t) = &table {
            let c = t.lookup_all(
                phi.to_radians().cos() as f32,
                psi as f32,
                mu_l as f32,
                d as f32,
                tau as f32,
            );
            for g in 0..N_GROUPS {
                tab[g].push((phi, c[g].t as f64));
            }
        }
    }
    let mut series = Vec::new();
    for g in 0..N_GROUPS {
        series.push(Series {
            label: format!("{} (MC)", ORDER_GROUPS[g]),
            points: mc[g].clone(),
            color: color(g),
            style: if table.is_some() {
                Style::Points
            } else {
                Style::LinePoints
            },
        });
        if table.is_some() {
            series.push(Series {
                label: String::new(),
                points: tab[g].clone(),
                color: color(g),
                style: Style::Line,
            });
        }
    }
    let plot = Plot {
        title: format!(
            "T per order group vs φV: t = {} m, d = {} m, φL = {}°, ψV = {}°, {}{}",
            a.t_m,
            a.d_m,
            a.phi_l_deg,
            a.psi_v_deg,
            a.phase,
            if table.is_some() {
                " (lines: table lookup)"
            } else {
                ""
            }
        ),
        x: Axis {
            label: "φV (deg; 0 = up out of the lit face)".into(),
            log: false,
            range: Some((0.0, 180.0)),
        },
        y: Axis {
            label: "T (sr⁻¹ per unit sun irradiance)".into(),
            log: true,
            range: None,
        },
        series,
        size: (1100, 750),
    };
    write_png(&plot, &a.plot)?;
    println!("wrote {}", a.plot.display());
    Ok(0)
}
