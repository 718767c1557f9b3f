//! The human-readable report of `cloudref compare`.

use super::{CompareReport, ErrorStats, FileComparison, FlipMode};
use crate::film::display_layer_name;
use std::fmt::Write;

fn g(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if x.is_infinite() {
        "inf".into()
    } else if (1e-3..1e4).contains(&x.abs()) {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

fn stats_table(
    out: &mut String,
    title: &str,
    r: &CompareReport,
    pick: fn(&super::ChannelReport) -> &Option<ErrorStats>,
) {
    let ps: Vec<f64> = r
        .channels
        .iter()
        .find_map(|c| pick(c).as_ref())
        .map(|s| s.percentiles.iter().map(|p| p.p).collect())
        .unwrap_or_default();
    let _ = write!(out, "{title:<10}{:>11}{:>11}", "max", "mean");
    for p in &ps {
        let _ = write!(out, "{:>11}", format!("p{p}"));
    }
    out.push('\n');
    for c in &r.channels {
        let _ = write!(out, "  {:<8}", c.name);
        match pick(c) {
            Some(s) => {
                let _ = write!(out, "{:>11}{:>11}", g(s.max), g(s.mean));
                for p in &s.percentiles {
                    let _ = write!(out, "{:>11}", g(p.value));
                }
            }
            None => {
                let _ = write!(out, "{:>11}", "(no finite pair)");
            }
        }
        out.push('\n');
    }
}

/// The text report: inputs, per-channel tables (absolute error, relative
/// error, ULPs / PSNR / counts), the tolerance test, the z-test, FLIP,
/// notes, and the verdict on the last line (`result: PASS` or `result: FAIL
/// (reasons)`).
pub fn format_text(fc: &FileComparison) -> String {
    let r = &fc.comparison.report;
    let f = &fc.files;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "A (test):      {} ({:?})\nB (reference): {} ({:?})",
        f.a.display(),
        f.a_format,
        f.b.display(),
        f.b_format
    );
    if let Some(v) = &f.var {
        let _ = writeln!(o, "variance of B: {}", v.display());
    }
    if let Some(v) = &f.var_a {
        let _ = writeln!(o, "variance of A: {}", v.display());
    }
    if let Some(m) = &f.mask {
        let _ = writeln!(o, "mask:          {}", m.display());
    }
    let _ = writeln!(
        o,
        "layer {}, {}x{}, {} of {} pixels compared, channels {}",
        display_layer_name(&r.layer),
        r.width,
        r.height,
        r.included_pixels,
        r.pixels,
        r.channels
            .iter()
            .map(|c| c.name.as_str())
            .collect::<Vec<_>>()
            .join(",")
    );
    stats_table(&mut o, "abs error", r, |c| &c.abs);
    stats_table(&mut o, "rel error", r, |c| &c.rel);
    let _ = writeln!(
        o,
        "{:<10}{:>11}{:>11}{:>11}{:>11}{:>11}{:>11}",
        "", "max ulps", "PSNR dB", "mean A/B", "failing", "NaN diff", "inf diff"
    );
    for c in &r.channels {
        let _ = writeln!(
            o,
            "  {:<8}{:>11}{:>11}{:>11}{:>11}{:>11}{:>11}",
            c.name,
            c.max_ulps.map_or("-".into(), |u| u.to_string()),
            c.psnr_db.map_or("inf".into(), |p| format!("{p:.2}")),
            c.mean_ratio.map_or("-".into(), |m| format!("{m:.5}")),
            c.failing,
            c.nan_mismatch,
            c.inf_mismatch
        );
    }
    let t = &r.tolerance;
    let mut given = Vec::new();
    if let Some(x) = t.abs {
        given.push(format!("abs {}", g(x)));
    }
    if let Some(x) = t.rel {
        given.push(format!("rel {}", g(x)));
    }
    if let Some(x) = t.ulps {
        given.push(format!("ulps {x}"));
    }
    let rule = if given.is_empty() {
        "exact".to_string()
    } else {
        given.join(" or ")
    };
    let _ = writeln!(
        o,
        "tolerance ({rule}): {} of {} pixels fail (at most {} allowed): {}",
        t.failing_pixels,
        r.included_pixels,
        t.max_failing_pixels,
        if !t.active {
            "not checked (z-test decides)"
        } else if t.pass {
            "PASS"
        } else {
            "FAIL"
        }
    );
    if let Some(z) = &r.z_test {
        let _ = writeln!(
            o,
            "z-test (alpha {}{}, level {}, |z| < {:.3}{}): {} of {} pixel-channels pass = {:.4} % (at least {:.4} %): {}",
            z.alpha,
            if z.sidak { ", Sidak" } else { "" },
            g(z.level),
            z.z_critical,
            if z.var_a { ", with var of A" } else { "" },
            z.passed,
            z.tested,
            100.0 * z.pass_fraction,
            100.0 * z.min_pass_fraction,
            if z.pass { "PASS" } else { "FAIL" }
        );
        for c in &r.channels {
            if let Some(zc) = &c.z {
                let _ = writeln!(
                    o,
                    "  {:<8} mean z {:+.4}, max |z| {}, {} of {} pass, {} with zero variance",
                    c.name,
                    zc.mean_z,
                    g(zc.max_abs_z),
                    zc.passed,
                    zc.tested,
                    zc.zero_variance
                );
            }
        }
    }
    if let Some(fl) = &r.flip {
        let mode = if fl.mode == FlipMode::Ldr {
            "LDR"
        } else {
            "HDR"
        };
        let exp = fl
            .exposures
            .map(|(a, b, n)| format!(", exposures {a:.2}..{b:.2} stops x{n}, ACES"))
            .unwrap_or_default();
        let _ = writeln!(
            o,
            "FLIP ({mode}, {:.1} px/deg{exp}): mean {:.4}, p50 {:.4}, p95 {:.4}, p99 {:.4}, max {:.4} (report only)",
            fl.ppd, fl.mean, fl.p50, fl.p95, fl.p99, fl.max
        );
    }
    for n in &r.notes {
        let _ = writeln!(o, "note: {n}");
    }
    if r.pass {
        o.push_str("result: PASS\n");
    } else {
        let _ = writeln!(o, "result: FAIL ({})", r.reasons.join("; "));
    }
    o
}
