//! `cloudref compare A B`: compares an image under test (A) with a
//! reference (B); exit 0 on pass, 1 on fail, 2 on error. Definitions in
//! `docs/validation.md`.

use cloudref::film::{image_format, PngDomain};
use cloudref::util::atomic::{check_output_file, OutputFormat};
use cloudref::validate::{
    compare_all_layers, compare_files, format_note, format_text, write_error_mask, write_heatmap,
    CompareFiles, CompareOptions, FlipChoice, HeatmapMetric,
};
use cloudref::{Error, Result};
use std::path::PathBuf;

/// Compare image A (under test) with reference B (EXR or PNG, any layer):
/// per-channel error statistics, a tolerance test, a z-test with a variance
/// image, FLIP. Exit 0 on pass, 1 on fail, 2 on error.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Image under test (EXR or PNG).
    pub a: PathBuf,
    /// Reference image (EXR or PNG).
    pub b: PathBuf,
    /// Variance of the mean of B per pixel and channel (EXR or PNG): enables the z-test.
    #[arg(long, value_name = "VAR.exr")]
    pub var: Option<PathBuf>,
    /// Variance of the mean of A, when A is stochastic too (added to B's).
    #[arg(long, value_name = "VAR_A.exr")]
    pub var_a: Option<PathBuf>,
    /// Mask image: only pixels whose first channel is > 0.5 are compared.
    #[arg(long, value_name = "M")]
    pub mask: Option<PathBuf>,
    /// Absolute tolerance: a value passes if |a - b| <= TOL.
    #[arg(long = "abs", value_name = "TOL")]
    pub abs_tol: Option<f64>,
    /// Relative tolerance: a value passes if |a - b| <= TOL * |b|.
    #[arg(long = "rel", value_name = "TOL")]
    pub rel_tol: Option<f64>,
    /// ULP tolerance: a value passes if its f32 ULP distance is <= N.
    #[arg(long, value_name = "N")]
    pub ulps: Option<u64>,
    /// Pixels allowed to fail the tolerance test.
    #[arg(long, value_name = "K", default_value_t = 0)]
    pub max_failing_pixels: u64,
    /// Write an error heatmap PNG (Magma colour map).
    #[arg(long, value_name = "out.png")]
    pub heatmap: Option<PathBuf>,
    /// What the heatmap shows: auto (z with --var, else abs), abs, rel, z, flip.
    #[arg(long, value_name = "M", default_value = "auto")]
    pub heatmap_metric: String,
    /// Value drawn at the top colour of the heatmap (default: see docs).
    #[arg(long, value_name = "V")]
    pub heatmap_max: Option<f64>,
    /// Write per-pixel errors and failures as a multi-layer EXR.
    #[arg(long, value_name = "out.exr")]
    pub error_mask: Option<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Layer of A and B to compare (default: the main layer). `single` and
    /// `group.1` (single scattering) name the same layer: a file that has
    /// only one of them is read under either name.
    #[arg(long, value_name = "NAME", default_value = "")]
    pub layer: String,
    /// Compare every layer both files share (not their variance layers),
    /// one verdict each; exit 0 only if every layer passes.
    #[arg(long, conflicts_with_all = ["layer", "var_layer", "heatmap", "error_mask"])]
    pub all_layers: bool,
    /// Layer of the variance images (default: "<layer>.var", or "var" for the main
    /// layer, when the file has it; else --layer).
    #[arg(long, value_name = "NAME")]
    pub var_layer: Option<String>,
    /// Channels to compare, comma separated (default: all of B's).
    #[arg(long, value_name = "R,G,B", value_delimiter = ',')]
    pub channels: Option<Vec<String>>,
    /// Extra percentile of the errors to report (repeatable; 50, 95, 99 always).
    #[arg(long, value_name = "P")]
    pub percentile: Vec<f64>,
    /// Floor of the denominator of reported relative errors.
    #[arg(long, value_name = "F", default_value_t = 1e-3)]
    pub rel_floor: f64,
    /// Family-wise significance level of the z-test.
    #[arg(long, value_name = "A", default_value_t = 0.01)]
    pub alpha: f64,
    /// Test every pixel-channel at --alpha, without the Sidak correction.
    #[arg(long)]
    pub no_sidak: bool,
    /// Share of pixel-channels that must pass the z-test.
    #[arg(long, value_name = "F", default_value_t = 0.9975)]
    pub min_pass_fraction: f64,
    /// PSNR peak value (default: max |B| per channel).
    #[arg(long, value_name = "V")]
    pub psnr_peak: Option<f64>,
    /// FLIP: auto (LDR for two PNGs, else HDR), ldr, hdr, off.
    #[arg(long, value_name = "MODE", default_value = "auto")]
    pub flip: String,
    /// FLIP viewing condition, pixels per degree.
    #[arg(long, value_name = "PPD", default_value_t = 67.02)]
    pub flip_ppd: f64,
    /// How PNG values are read: code (code / 255, default) or linear (sRGB decoded).
    #[arg(long, value_name = "D", default_value = "code")]
    pub png_domain: String,
}

/// Runs the comparison, prints the report, writes the requested maps.
pub fn run(a: Args) -> Result<i32> {
    let flip = match a.flip.as_str() {
        "auto" => FlipChoice::Auto,
        "off" => FlipChoice::Off,
        "ldr" => FlipChoice::Ldr,
        "hdr" => FlipChoice::Hdr,
        x => {
            return Err(Error::arg(
                "--flip",
                format!("unknown mode {x:?}"),
                "use auto, ldr, hdr or off",
            ))
        }
    };
    let png_domain = match a.png_domain.as_str() {
        "code" => PngDomain::Code,
        "linear" => PngDomain::Linear,
        x => {
            return Err(Error::arg(
                "--png-domain",
                format!("unknown domain {x:?}"),
                "use code or linear",
            ))
        }
    };
    let metric = match a.heatmap_metric.as_str() {
        "auto" => HeatmapMetric::Auto,
        "abs" => HeatmapMetric::Abs,
        "rel" => HeatmapMetric::Rel,
        "z" => HeatmapMetric::Z,
        "flip" => HeatmapMetric::Flip,
        x => {
            return Err(Error::arg(
                "--heatmap-metric",
                format!("unknown metric {x:?}"),
                "use auto, abs, rel, z or flip",
            ))
        }
    };
    let mut percentiles = vec![50.0, 95.0, 99.0];
    for p in a.percentile {
        if !percentiles.contains(&p) {
            percentiles.push(p);
        }
    }
    let opts = CompareOptions {
        abs: a.abs_tol,
        rel: a.rel_tol,
        ulps: a.ulps,
        max_failing_pixels: a.max_failing_pixels,
        rel_floor: a.rel_floor,
        percentiles,
        alpha: a.alpha,
        sidak: !a.no_sidak,
        min_pass_fraction: a.min_pass_fraction,
        psnr_peak: a.psnr_peak,
        flip_ppd: a.flip_ppd,
        ..CompareOptions::default()
    };
    let files = CompareFiles {
        a: a.a,
        b: a.b,
        var: a.var,
        var_a: a.var_a,
        mask: a.mask,
        layer: a.layer,
        var_layer: a.var_layer,
        channels: a.channels,
        png_domain,
        flip,
    };
    if a.all_layers {
        return all_layers(&files, &opts, a.json);
    }
    // Both maps are checked first: a bad second path must not leave the
    // first map written (no partial output).
    if let Some(p) = &a.heatmap {
        check_output_file(p, "--heatmap", OutputFormat::Png)?;
    }
    if let Some(p) = &a.error_mask {
        check_output_file(p, "--error-mask", OutputFormat::Exr)?;
    }
    let fc = compare_files(&files, &opts)?;
    // On stderr too (the JSON report has it in "notes"), before the report:
    // it explains the differences that follow. An error stays one line.
    note_formats(&files);
    let mut written = Vec::new();
    if let Some(p) = &a.heatmap {
        let (m, s) = write_heatmap(p, &fc.comparison, metric, a.heatmap_max)?;
        written.push(serde_json::json!({"heatmap": p, "metric": m, "scale": s}));
    }
    if let Some(p) = &a.error_mask {
        write_error_mask(p, &fc)?;
        written.push(serde_json::json!({"error_mask": p}));
    }
    if a.json {
        let mut v = fc.to_json();
        v["written"] = serde_json::Value::Array(written);
        println!("{v:#}");
    } else {
        let text = format_text(&fc);
        let (body, last) = text
            .trim_end()
            .rsplit_once('\n')
            .unwrap_or(("", text.trim_end()));
        println!("{body}");
        for w in &written {
            if let Some(p) = w.get("heatmap") {
                println!(
                    "heatmap: {} ({}, top colour = {:.4e})",
                    p.as_str().unwrap_or(""),
                    w["metric"].as_str().unwrap_or(""),
                    w["scale"].as_f64().unwrap_or(0.0)
                );
            }
            if let Some(p) = w.get("error_mask") {
                println!("error mask: {}", p.as_str().unwrap_or(""));
            }
        }
        println!("{last}");
    }
    Ok(if fc.comparison.report.pass { 0 } else { 1 })
}

/// `--all-layers`: one verdict line per shared layer (or one JSON document),
/// then the overall result; exit 0 only if every layer passes.
fn all_layers(files: &CompareFiles, opts: &CompareOptions, json: bool) -> Result<i32> {
    let lc = compare_all_layers(files, opts)?;
    note_formats(files);
    if json {
        println!("{:#}", lc.to_json());
    } else {
        println!(
            "A (test):      {} ({:?})\nB (reference): {} ({:?})",
            lc.files.a.display(),
            lc.files.a_format,
            lc.files.b.display(),
            lc.files.b_format
        );
        for fc in &lc.layers {
            let r = &fc.comparison.report;
            let verdict = if r.pass {
                "PASS".to_string()
            } else {
                format!("FAIL ({})", r.reasons.join("; "))
            };
            println!(
                "layer {:<16} {verdict}",
                cloudref::film::display_layer_name(&r.layer)
            );
        }
        let failed: Vec<String> = lc
            .layers
            .iter()
            .filter(|fc| !fc.comparison.report.pass)
            .map(|fc| cloudref::film::display_layer_name(&fc.comparison.report.layer))
            .collect();
        if failed.is_empty() {
            println!("result: PASS ({} layers)", lc.layers.len());
        } else {
            println!(
                "result: FAIL ({} of {} layers: {})",
                failed.len(),
                lc.layers.len(),
                failed.join(", ")
            );
        }
    }
    Ok(if lc.pass() { 0 } else { 1 })
}

/// Prints [`format_note`] on stderr when A and B differ in format.
fn note_formats(files: &CompareFiles) {
    if let (Ok(fa), Ok(fb)) = (image_format(&files.a), image_format(&files.b)) {
        if let Some(n) = format_note(fa, fb, files.png_domain) {
            eprintln!("note: {n}");
        }
    }
}
