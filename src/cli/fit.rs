//! `cloudref fit`: fit the paper's compact canonical transport function to a
//! Monte-Carlo table, write it, and report its accuracy.

use clap::Args as ClapArgs;
use cloudref::transport::fit::{accuracy_report, fit_table, FitOptions, Form, Interp};
use cloudref::transport::{FitModel, TransportTable};
use cloudref::util::atomic::{check_output_file, OutputFormat};
use cloudref::{Error, Result};
use std::path::PathBuf;

/// Fit (`--table T.ctt -o F.ctf`), or report the accuracy of a fit file
/// against a table (`--table T.ctt --fit F.ctf --report`), or both.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// The Monte-Carlo table (`.ctt`).
    #[arg(long, default_value = "data/transport.ctt")]
    pub table: PathBuf,
    /// Output fit file (`.ctf`), written atomically.
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Read this fit instead of fitting (with --report).
    #[arg(long)]
    pub fit: Option<PathBuf>,
    /// Print the per-group accuracy table (fit vs table, with the MC error).
    #[arg(long)]
    pub report: bool,
    /// Write figure-8-style plots of every group into this directory
    /// (fig8-fit-GROUP.png); `--plots` is accepted too.
    #[arg(long = "plot", alias = "plots", value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Levenberg–Marquardt iterations per sub-fit.
    #[arg(long, default_value_t = FitOptions::default().max_iter)]
    pub max_iter: usize,
    /// T-weighting exponent α of the fit (entries weigh (T/T_max)^α; 0: relative error).
    #[arg(long, default_value_t = FitOptions::default().t_weight)]
    pub t_weight: f64,
    /// Extra weight of the lit-face entries (d = 0) in the T fit (1: every depth alike).
    #[arg(long, default_value_t = FitOptions::default().lit_face_weight)]
    pub lit_face_weight: f64,
    /// Entries below this fraction of a group's largest T are fitted by absolute, not relative, error.
    #[arg(long, default_value_t = FitOptions::default().rel_floor)]
    pub rel_floor: f64,
    /// Smoothness weight between neighbouring (t, phi_V) nodes of the T parameters.
    #[arg(long, default_value_t = FitOptions::default().smooth)]
    pub smooth: f64,
    /// Analytic form to fit: paper (the paper's section 5.2), extended
    /// (C = C(t,phi_V)*C2(t,phi_L); sigma's O and S functions of phi_V) or
    /// tapered (T's depth profile times (1 - d/t)^Y(t,phi_V)).
    #[arg(long, default_value = "paper")]
    pub form: String,
    /// With --form tapered: the order groups that get the taper, comma-separated
    /// labels (e.g. 7-8,9-12,19-30,31+); the others are fitted in the paper's
    /// form and stored with Y = 0. Default: every group.
    #[arg(long, value_name = "GROUPS")]
    pub taper_groups: Option<String>,
    /// Between-node rule of A, B1, C, D: params (interpolate the parameters,
    /// the paper's rule) or nodes (blend the 4 neighbouring nodes' profiles).
    /// Default when fitting: nodes. With --fit, re-reads that fit's tables with this rule.
    #[arg(long)]
    pub interp: Option<String>,
    /// Round every table value to f16 before reporting and writing (the accuracy of half-precision tables).
    #[arg(long)]
    pub f16: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(a: Args) -> Result<i32> {
    if let Some(p) = &a.output {
        check_output_file(p, "-o", OutputFormat::Fit)?;
    }
    let table = TransportTable::load(&a.table)?;
    let form = Form::parse(&a.form).ok_or_else(|| {
        Error::arg(
            "--form",
            format!("unknown form {:?}", a.form),
            "use --form paper, --form extended or --form tapered",
        )
    })?;
    let interp = match &a.interp {
        None => None,
        Some(s) => Some(Interp::parse(s).ok_or_else(|| {
            Error::arg(
                "--interp",
                format!("unknown rule {s:?}"),
                "use --interp params or --interp nodes",
            )
        })?),
    };
    let taper_groups = match &a.taper_groups {
        None => None,
        Some(s) => Some(
            s.split(',')
                .map(|l| {
                    let l = l.trim();
                    cloudref::transport::Group::from_label(l)
                        .map(|g| g.index())
                        .ok_or_else(|| {
                            Error::arg(
                                "--taper-groups",
                                format!("unknown order group {l:?}"),
                                format!(
                                    "give comma-separated labels among {}",
                                    cloudref::transport::ORDER_GROUPS.join(", ")
                                ),
                            )
                        })
                })
                .collect::<Result<Vec<usize>>>()?,
        ),
    };
    let start = std::time::Instant::now();
    let (model, stats) = match &a.fit {
        Some(f) => {
            let m = FitModel::load(f)?;
            (
                interp.map_or_else(|| m.clone(), |i| m.with_interp(i)),
                Vec::new(),
            )
        }
        None => {
            if a.output.is_none() && !a.report {
                return Err(Error::arg(
                    "-o",
                    "nothing to do",
                    "give -o FILE.ctf to write the fit, or --report",
                ));
            }
            let opt = FitOptions {
                max_iter: a.max_iter,
                t_weight: a.t_weight,
                lit_face_weight: a.lit_face_weight,
                rel_floor: a.rel_floor,
                smooth: a.smooth,
                form,
                interp: interp.unwrap_or(FitOptions::default().interp),
                taper_groups,
                ..FitOptions::default()
            };
            fit_table(&table, &opt)?
        }
    };
    let secs = start.elapsed().as_secs_f64();
    let model = if a.f16 { model.quantized_f16() } else { model };
    if let Some(o) = &a.output {
        let src = format!("{} ({})", a.table.display(), table.header().generator);
        model.save(o, &src)?;
    }
    if let Some(dir) = &a.plot {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        for (g, label) in cloudref::transport::ORDER_GROUPS.iter().enumerate() {
            let p = dir.join(format!("fig8-fit-{label}.png"));
            cloudref::transport::fit::plot_fig8(&model, &table, g, &p)?;
            println!("wrote {}", p.display());
        }
    }
    let acc = if a.report {
        accuracy_report(&model, &table)
    } else {
        Vec::new()
    };
    if a.json {
        let j = serde_json::json!({
            "table": a.table.display().to_string(),
            "output": a.output.as_ref().map(|p| p.display().to_string()),
            "form": model.form().name(),
            "interp": model.interp().name(),
            "seconds": secs,
            "fit": stats,
            "accuracy": acc,
        });
        println!("{}", serde_json::to_string_pretty(&j).unwrap_or_default());
        return Ok(0);
    }
    if !stats.is_empty() {
        println!(
            "fitted '{}' to {} in {secs:.1} s",
            model.form().name(),
            a.table.display()
        );
        for s in &stats {
            println!(
                "  {:>6}: T {} pts, {} it, chi2/pt {:.3} (start {:.3}); c {} pts chi2/pt {:.3}; sigma chi2/pt {:.3}",
                s.group,
                s.t_points,
                s.t_iterations,
                s.t_chi2 / s.t_points.max(1) as f64,
                s.t_chi2_start / s.t_points.max(1) as f64,
                s.c_points,
                s.c_chi2 / (2 * s.c_points.max(1)) as f64,
                s.sigma_chi2 / s.c_points.max(1) as f64
            );
        }
    }
    if let Some(o) = &a.output {
        println!("wrote {}", o.display());
    }
    if a.report {
        println!("| group | entries | T rel RMS | T rel p99 | T rel RMS (T-w) | T rel p99 (T-w) | max ratio (nodes) | MC rel se median | MC rel se (T-w) | between nodes: T rel RMS | between nodes: T rel RMS (T-w) | max ratio | ΣT fit/table (nodes) | ΣT fit/table (between) | |Δc|/σ (T-w) | MC se c/σ (T-w) | Δσ/σ (T-w) | MC se σ/σ (T-w) |");
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for r in &acc {
            println!(
                "| {} | {} | {:.1} % | {:.1} % | {:.1} % | {:.1} % | {:.1e} | {:.1} % | {:.1} % | {:.1} % | {:.1} % | {:.1e} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} % | {:.1} % |",
                r.group,
                r.entries,
                100.0 * r.t_rel_rms,
                100.0 * r.t_rel_p99,
                100.0 * r.t_rel_rms_tw,
                100.0 * r.t_rel_p99_tw,
                r.t_max_ratio,
                100.0 * r.mc_rel_se_median,
                100.0 * r.mc_rel_se_tw,
                100.0 * r.mid_t_rel_rms,
                100.0 * r.mid_t_rel_rms_tw,
                r.mid_t_max_ratio,
                r.t_sum_ratio,
                r.mid_t_sum_ratio,
                r.c_err_sigma_tw,
                r.mc_c_se_sigma_tw,
                100.0 * r.sigma_rel_tw,
                100.0 * r.mc_sigma_rel_se_tw
            );
        }
    }
    Ok(0)
}
