//! `cloudref optics mie|dsd`: single-sphere Mie and cloud phase tables.
//! Stable interface: scripts and tests depend on these flag and JSON names.

use clap::Subcommand;
use cloudref::optics::figure::write_phase_plot;
use cloudref::optics::mie::sphere;
use cloudref::optics::poly::water_cloud_spectrum;
use cloudref::optics::table_file::PhaseTableFile;
use cloudref::optics::{Complex, Dsd, PolyOptics, Settings};
use cloudref::progress::Progress;
use cloudref::util::atomic::{check_output_file, OutputFormat};
use cloudref::{Error, Result};
use serde_json::json;
use std::path::PathBuf;

/// Optics: Lorenz–Mie scattering of water droplets.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub command: OpticsCommand,
}

#[derive(Subcommand, Debug)]
pub enum OpticsCommand {
    /// One homogeneous sphere: Q_ext, Q_sca, Q_back, g, S1, S2 and p(θ).
    Mie(Box<MieArgs>),
    /// A droplet size distribution: polydisperse phase function per wavelength.
    Dsd(Box<DsdArgs>),
}

#[derive(clap::Args, Debug)]
pub struct MieArgs {
    /// Size parameter x = 2πr/λ (> 0, tested up to 20000).
    #[arg(long, allow_hyphen_values = true)]
    pub x: String,
    /// Relative refractive index RE,IM with the convention m = n − ik (Wiscombe's MIEV0):
    /// absorption is a NEGATIVE imaginary part, e.g. 1.33,-1e-8. A real part of 0 means a
    /// perfectly conducting sphere. (BHMIE's S1, S2 are the complex conjugates of ours.)
    #[arg(long, allow_hyphen_values = true)]
    pub m: String,
    /// Scattering angles in degrees (0 = forward), comma-separated.
    #[arg(long, default_value = "0,30,90,180", allow_hyphen_values = true)]
    pub angles_deg: String,
    /// Print JSON: {"x","m","qext","qsca","qback","g","angles_deg","s1","s2","phase"}.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args, Debug)]
pub struct DsdArgs {
    /// Distribution: gamma (the paper's modified Gamma, eq. 3) or c1 (Deirmendjian's cloud C.1,
    /// n ∝ r⁶ e^(−1.5 r), r in µm).
    #[arg(long, default_value = "gamma")]
    pub dsd: String,
    /// Effective radius r_e = (γ+2) r_n in µm (gamma only; default 6).
    #[arg(long, allow_hyphen_values = true)]
    pub re_um: Option<String>,
    /// Width γ of the modified Gamma (gamma only; default 2).
    #[arg(long, allow_hyphen_values = true)]
    pub gamma: Option<String>,
    /// Total droplet number density N0 in m⁻³ (default 4e8 for gamma, 1e8 for c1).
    #[arg(long, allow_hyphen_values = true)]
    pub n0: Option<String>,
    /// Wavelengths in nm, comma-separated (water index of Hale & Querry 1973: 200..200000 nm).
    #[arg(long, default_value = "650,550,450", allow_hyphen_values = true)]
    pub wavelengths_nm: String,
    /// "Modified Mie" truncation cone half-angle in degrees: the forward peak inside it is
    /// flattened to its edge value and the extinction scaled by (1 − ω f). 0 = full Mie.
    #[arg(long, default_value = "0", allow_hyphen_values = true)]
    pub truncate_deg: String,
    /// Report p at these angles in degrees (default: every node of the table's grid).
    #[arg(long, allow_hyphen_values = true)]
    pub angles_deg: Option<String>,
    /// Print JSON: {"wavelengths_nm","g","forward_fraction","truncated_fraction",
    /// "extinction_per_m","extinction_eq4_per_m","angles_deg","phase"}.
    #[arg(long)]
    pub json: bool,
    /// Write the tables to this file (binary format v1, see docs/optics.md).
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Draw log p(θ) (the paper's figure 2, with a polar inset) to this PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Size-parameter step of the radius quadrature where the DSD weight is large (convergence
    /// studies; default 0.05).
    #[arg(long, allow_hyphen_values = true)]
    pub dx: Option<String>,
    /// Fraction of the DSD weight left out at each end of the radius range (default 1e-7).
    #[arg(long, allow_hyphen_values = true)]
    pub tail: Option<String>,
    /// Divide every step of the angular grid by this factor (convergence studies; default 1).
    #[arg(long, allow_hyphen_values = true)]
    pub angle_refine: Option<String>,
    /// A refractive index N,K (m = N − iK) for every wavelength instead of the water index.
    #[arg(long, allow_hyphen_values = true)]
    pub index: Option<String>,
}

pub fn run(args: Args) -> Result<i32> {
    match args.command {
        OpticsCommand::Mie(a) => mie(*a),
        OpticsCommand::Dsd(a) => dsd(*a),
    }
}

fn number(flag: &str, s: &str, fix: &str) -> Result<f64> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| Error::arg(flag, format!("'{s}' is not a number"), fix))?;
    if !v.is_finite() {
        return Err(Error::arg(flag, format!("'{s}' is not finite"), fix));
    }
    Ok(v)
}

fn list(flag: &str, s: &str, fix: &str) -> Result<Vec<f64>> {
    let v: Result<Vec<f64>> = s.split(',').map(|p| number(flag, p, fix)).collect();
    let v = v?;
    if v.is_empty() {
        return Err(Error::arg(flag, "empty list", fix));
    }
    Ok(v)
}

/// The integration settings of `optics dsd`: the defaults, with `--dx`, `--tail` and
/// `--angle-refine` applied (checked by `Settings`' own validation too).
fn dsd_settings(a: &DsdArgs) -> Result<Settings> {
    let mut s = Settings::default();
    if let Some(v) = &a.dx {
        let dx = number("--dx", v, "e.g. --dx 0.025")?;
        if !(1e-3..=10.0).contains(&dx) {
            return Err(Error::arg(
                "--dx",
                format!("must be in [0.001, 10], got {dx}"),
                "e.g. --dx 0.025 (the default is 0.05)",
            ));
        }
        s.dx = dx;
    }
    if let Some(v) = &a.tail {
        let tail = number("--tail", v, "e.g. --tail 1e-9")?;
        if !(tail > 0.0 && tail < 0.01) {
            return Err(Error::arg(
                "--tail",
                format!("must be in (0, 0.01), got {tail}"),
                "e.g. --tail 1e-9 (the default is 1e-7)",
            ));
        }
        s.tail = tail;
    }
    if let Some(v) = &a.angle_refine {
        let f = number("--angle-refine", v, "e.g. --angle-refine 2")?;
        if !(1.0..=16.0).contains(&f) {
            return Err(Error::arg(
                "--angle-refine",
                format!("must be in [1, 16], got {f}"),
                "e.g. --angle-refine 2 (halves every angular step)",
            ));
        }
        for seg in &mut s.grid_deg {
            seg.1 /= f;
        }
    }
    Ok(s)
}

fn angles(flag: &str, s: &str) -> Result<Vec<f64>> {
    let fix = "comma-separated degrees in [0, 180], e.g. 0,30,90,180";
    let v = list(flag, s, fix)?;
    if let Some(bad) = v.iter().find(|a| !(0.0..=180.0).contains(*a)) {
        return Err(Error::arg(flag, format!("{bad} is outside [0, 180]"), fix));
    }
    Ok(v)
}

fn mie(a: MieArgs) -> Result<i32> {
    let x = number("--x", &a.x, "e.g. --x 10")?;
    if x <= 0.0 {
        return Err(Error::arg(
            "--x",
            format!("must be > 0, got {x}"),
            "x = 2πr/λ, e.g. 10",
        ));
    }
    let fix = "write --m RE,IM with m = n − ik, e.g. --m 1.33,-1e-8";
    let parts = list("--m", &a.m, fix)?;
    if parts.len() != 2 {
        return Err(Error::arg(
            "--m",
            format!("'{}' must be two numbers RE,IM", a.m),
            fix,
        ));
    }
    let m = Complex::new(parts[0], parts[1]);
    let ang = angles("--angles-deg", &a.angles_deg)?;
    let rad: Vec<f64> = ang.iter().map(|d| d.to_radians()).collect();
    let r = sphere(x, m, &rad).map_err(|e| match e {
        Error::Argument { name, message, fix } if name.contains("refractive") => Error::Argument {
            name: "--m".into(),
            message,
            fix,
        },
        Error::Argument { name, message, fix } if name.contains("size parameter") => {
            Error::Argument {
                name: "--x".into(),
                message,
                fix,
            }
        }
        e => e,
    })?;
    let pair = |c: &Complex| json!([c.re, c.im]);
    if a.json {
        let j = json!({
            "x": x,
            "m": [m.re, m.im],
            "qext": r.eff.qext,
            "qsca": r.eff.qsca,
            "qback": r.eff.qback,
            "g": r.eff.g,
            "angles_deg": ang,
            "s1": r.s1.iter().map(pair).collect::<Vec<_>>(),
            "s2": r.s2.iter().map(pair).collect::<Vec<_>>(),
            "phase": r.phase,
        });
        println!("{j}");
    } else {
        println!(
            "Mie sphere x = {x}, m = {} {} {}i (m = n − ik)",
            m.re,
            if m.im < 0.0 { "−" } else { "+" },
            m.im.abs()
        );
        println!(
            "Q_ext = {:.8}  Q_sca = {:.8}  Q_back = {:.8}  g = {:.8}",
            r.eff.qext, r.eff.qsca, r.eff.qback, r.eff.g
        );
        println!(
            "{:>10} {:>28} {:>28} {:>14}",
            "θ (deg)", "S1", "S2", "p (sr⁻¹)"
        );
        let c = |z: &Complex| format!("{:+.6e} {:+.6e}i", z.re, z.im);
        for (i, deg) in ang.iter().enumerate() {
            println!(
                "{:>10} {:>28} {:>28} {:>14.6e}",
                deg,
                c(&r.s1[i]),
                c(&r.s2[i]),
                r.phase[i]
            );
        }
    }
    Ok(0)
}

fn dsd(a: DsdArgs) -> Result<i32> {
    // Output names are checked before the (possibly long) Mie computation.
    if let Some(p) = &a.output {
        check_output_file(p, "-o", OutputFormat::OpticsTable)?;
    }
    if let Some(p) = &a.plot {
        check_output_file(p, "--plot", OutputFormat::Png)?;
    }
    let dsd = match a.dsd.as_str() {
        "gamma" => {
            let re = a
                .re_um
                .as_deref()
                .map(|s| number("--re-um", s, "e.g. --re-um 6"))
                .transpose()?;
            let g = a
                .gamma
                .as_deref()
                .map(|s| number("--gamma", s, "e.g. --gamma 2"))
                .transpose()?;
            let n0 =
                a.n0.as_deref()
                    .map(|s| number("--n0", s, "e.g. --n0 4e8"))
                    .transpose()?;
            Dsd::ModifiedGamma {
                re_um: re.unwrap_or(6.0),
                gamma: g.unwrap_or(2.0),
                n0_per_m3: n0.unwrap_or(4e8),
            }
        }
        "c1" => {
            if a.re_um.is_some() || a.gamma.is_some() {
                return Err(Error::arg(
                    "--re-um/--gamma",
                    "cloud C.1 has a fixed shape (r_e = 6 µm, γ = 7)",
                    "drop them, or use --dsd gamma",
                ));
            }
            let n0 =
                a.n0.as_deref()
                    .map(|s| number("--n0", s, "e.g. --n0 1e8"))
                    .transpose()?;
            Dsd::CloudC1 {
                n0_per_m3: n0.unwrap_or(1e8),
            }
        }
        other => {
            return Err(Error::arg(
                "--dsd",
                format!("unknown distribution '{other}'"),
                "use gamma or c1",
            ))
        }
    };
    dsd.validate()?;
    let wl = list(
        "--wavelengths-nm",
        &a.wavelengths_nm,
        "e.g. --wavelengths-nm 650,550,450",
    )?;
    if let Some(bad) = wl.iter().find(|w| **w <= 0.0) {
        return Err(Error::arg(
            "--wavelengths-nm",
            format!("{bad} must be > 0"),
            "e.g. 650,550,450",
        ));
    }
    let truncate = number(
        "--truncate-deg",
        &a.truncate_deg,
        "use 5 (the paper's value) or 0",
    )?;
    if !(0.0..=90.0).contains(&truncate) {
        return Err(Error::arg(
            "--truncate-deg",
            format!("must be in [0, 90], got {truncate}"),
            "use 5 or 0",
        ));
    }
    let report_angles = a
        .angles_deg
        .as_deref()
        .map(|s| angles("--angles-deg", s))
        .transpose()?;
    let settings = dsd_settings(&a)?;
    let index = a
        .index
        .as_deref()
        .map(|s| {
            let fix = "N,K with N > 0 and K ≥ 0 (m = N − iK), e.g. --index 1.3346,1.1e-9";
            let v = list("--index", s, fix)?;
            match v[..] {
                [n, k] if n > 0.0 && k >= 0.0 => Ok(Complex::new(n, -k)),
                _ => Err(Error::arg("--index", format!("'{s}' is not N,K"), fix)),
            }
        })
        .transpose()?;
    let progress = Progress::new(wl.len() as u64, "Mie");
    let optics = match index {
        None => water_cloud_spectrum(&dsd, &wl, truncate, &settings, &progress),
        Some(m) => wl
            .iter()
            .map(|&w| {
                let o = cloudref::optics::polydisperse(&dsd, w, m, truncate, &settings);
                progress.inc(1);
                o
            })
            .collect(),
    }
    .map_err(|e| match e {
        Error::Argument { name, message, fix } if name == "wavelength" => Error::Argument {
            name: "--wavelengths-nm".into(),
            message,
            fix,
        },
        e => e,
    })?;
    progress.finish();
    if let Some(path) = &a.output {
        PhaseTableFile::from_optics(&optics)?.write(path)?;
    }
    if let Some(path) = &a.plot {
        let name = match dsd {
            Dsd::CloudC1 { .. } => "cloud C.1".to_string(),
            Dsd::ModifiedGamma { re_um, gamma, .. } => {
                format!("modified Gamma r_e = {re_um} µm, γ = {gamma}")
            }
        };
        let trunc = if truncate > 0.0 {
            format!(", truncated at {truncate}°")
        } else {
            String::new()
        };
        write_phase_plot(path, &optics, &format!("Mie phase function, {name}{trunc}"))?;
    }
    let angles_deg: Vec<f64> = match &report_angles {
        Some(v) => v.clone(),
        None => optics[0]
            .phase
            .theta_nodes()
            .iter()
            .map(|t| t.to_degrees())
            .collect(),
    };
    let phase_at = |o: &PolyOptics| -> Vec<f64> {
        match &report_angles {
            Some(v) => v
                .iter()
                .map(|d| o.phase.eval_theta(d.to_radians()))
                .collect(),
            None => o.phase.values_by_theta(),
        }
    };
    if a.json {
        let j = json!({
            "wavelengths_nm": wl,
            "g": optics.iter().map(|o| o.g).collect::<Vec<_>>(),
            "forward_fraction": optics.iter().map(|o| o.forward_fraction).collect::<Vec<_>>(),
            "truncated_fraction": optics.iter().map(|o| o.truncated_fraction).collect::<Vec<_>>(),
            "extinction_per_m": optics.iter().map(|o| o.extinction_per_m).collect::<Vec<_>>(),
            "extinction_eq4_per_m": optics[0].extinction_eq4_per_m,
            "angles_deg": angles_deg,
            "phase": optics.iter().map(phase_at).collect::<Vec<_>>(),
        });
        println!("{j}");
    } else {
        let cone = if truncate > 0.0 { truncate } else { 5.0 };
        println!(
            "{}: r_e = {} µm, N0 = {:e} m⁻³, eq. 4 κ = N0 π r_e² = {:.6} m⁻¹",
            a.dsd,
            dsd.effective_radius_um(),
            dsd.n0_per_m3(),
            optics[0].extinction_eq4_per_m
        );
        println!(
            "{:>8} {:>10} {:>10} {:>12} {:>10} {:>14} {:>14}",
            "λ (nm)",
            "g",
            "g (Mie)",
            format!("E(<{cone}°)"),
            "f cut",
            "κ (m⁻¹)",
            "κ Mie (m⁻¹)"
        );
        for o in &optics {
            println!(
                "{:>8} {:>10.6} {:>10.6} {:>12.6} {:>10.6} {:>14.6e} {:>14.6e}",
                o.wavelength_nm,
                o.g,
                o.g_mie,
                o.forward_fraction,
                o.truncated_fraction,
                o.extinction_per_m,
                o.extinction_mie_per_m
            );
        }
        if report_angles.is_some() {
            println!(
                "{:>10} {}",
                "θ (deg)",
                wl.iter()
                    .map(|w| format!("{:>14}", format!("p {w} nm")))
                    .collect::<String>()
            );
            let cols: Vec<Vec<f64>> = optics.iter().map(phase_at).collect();
            for (i, d) in angles_deg.iter().enumerate() {
                println!(
                    "{:>10} {}",
                    d,
                    cols.iter()
                        .map(|c| format!("{:>14.6e}", c[i]))
                        .collect::<String>()
                );
            }
        }
    }
    Ok(0)
}
