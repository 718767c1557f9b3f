//! Validation tools: image comparison (`cloudref compare`), error heatmaps
//! and error-mask EXRs.
//!
//! - [`compare::compare`] works on in-memory [`Layer`]s (A under test, B the
//!   reference, optional variance images and mask).
//! - [`compare_files`] reads the files (EXR or PNG, any layer), picks the
//!   FLIP variant from the formats, and calls it.
//! - [`write_heatmap`] and [`write_error_mask`] write the per-pixel maps.
//!
//! Definitions (formulas, pass rule, z-test assumptions) are in the
//! [`compare`](mod@compare) module documentation and `docs/validation.md`.

pub mod compare;
pub mod converge;
mod flip;
pub mod groups;
mod output;
pub mod stats;
pub mod tradeoff;

pub use compare::{
    compare, ChannelReport, CompareInputs, CompareOptions, CompareReport, Comparison, ErrorMaps,
    ErrorStats, FlipMode, FlipReport, Percentile, ToleranceReport, ZChannel, ZTestReport,
};
pub use output::format_text;

use crate::film::{
    read_image, write_exr, write_png_rgb8, Film, ImageFile, ImageFormat, Layer, PngDomain,
};
use crate::{Error, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// FLIP choice of [`compare_files`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FlipChoice {
    /// LDR-FLIP when both inputs are PNGs read as code values, else HDR-FLIP.
    #[default]
    Auto,
    /// No FLIP.
    Off,
    /// LDR-FLIP.
    Ldr,
    /// HDR-FLIP.
    Hdr,
}

/// The files to compare and how to read them.
#[derive(Clone, Debug, Default)]
pub struct CompareFiles {
    /// Image under test.
    pub a: PathBuf,
    /// Reference.
    pub b: PathBuf,
    /// Variance of the mean of B (`--var`).
    pub var: Option<PathBuf>,
    /// Variance of the mean of A (`--var-a`).
    pub var_a: Option<PathBuf>,
    /// Mask (`--mask`): pixels where its first channel > 0.5 are compared.
    pub mask: Option<PathBuf>,
    /// Layer of A and B (`--layer`; `""` = default layer).
    pub layer: String,
    /// Layer of the variance files (`--var-layer`). `None`: the file's
    /// [`crate::film::variance_layer_name`] of `layer` (`var`,
    /// `group.2.var`) if it has one, else `layer` itself.
    pub var_layer: Option<String>,
    /// Channels to compare (`--channels`; `None` = all of B's).
    pub channels: Option<Vec<String>>,
    /// How PNG codes become floats (`--png-domain`).
    pub png_domain: PngDomain,
    /// FLIP variant (`--flip`).
    pub flip: FlipChoice,
}

/// The inputs as read, for the report.
#[derive(Clone, Debug, Serialize)]
pub struct FilesInfo {
    /// Image under test.
    pub a: PathBuf,
    /// Its format.
    pub a_format: ImageFormat,
    /// Reference.
    pub b: PathBuf,
    /// Its format.
    pub b_format: ImageFormat,
    /// Variance of B.
    pub var: Option<PathBuf>,
    /// Variance of A.
    pub var_a: Option<PathBuf>,
    /// Mask.
    pub mask: Option<PathBuf>,
    /// PNG domain used.
    pub png_domain: PngDomain,
}

/// A comparison of files.
#[derive(Clone, Debug)]
pub struct FileComparison {
    /// What was read.
    pub files: FilesInfo,
    /// The results.
    pub comparison: Comparison,
}

impl FileComparison {
    /// The `--json` document: `{"files": {...}, <CompareReport fields>}`.
    pub fn to_json(&self) -> serde_json::Value {
        #[derive(Serialize)]
        struct Out<'a> {
            files: &'a FilesInfo,
            #[serde(flatten)]
            report: &'a CompareReport,
        }
        serde_json::to_value(Out {
            files: &self.files,
            report: &self.comparison.report,
        })
        .unwrap_or(serde_json::Value::Null) // plain data: serialisation cannot fail
    }
}

/// The input files, each read once (for one layer or for all of them).
struct Loaded {
    a: ImageFile,
    b: ImageFile,
    var: Option<ImageFile>,
    var_a: Option<ImageFile>,
    mask: Option<Layer>,
}

fn load_all(files: &CompareFiles) -> Result<Loaded> {
    let read = |p: &Option<PathBuf>| -> Result<Option<ImageFile>> {
        p.as_ref()
            .map(|p| read_image(p, files.png_domain))
            .transpose()
    };
    let mask = match &files.mask {
        Some(p) => {
            let img = read_image(p, PngDomain::Code)?;
            let l = img.film.into_layers().into_iter().next().ok_or_else(|| {
                Error::input(p, "layers", "the mask has no layer", "pass an image")
            })?;
            Some(l)
        }
        None => None,
    };
    Ok(Loaded {
        a: read_image(&files.a, files.png_domain)?,
        b: read_image(&files.b, files.png_domain)?,
        var: read(&files.var)?,
        var_a: read(&files.var_a)?,
        mask,
    })
}

/// Layer `name` of `img` (read from `path`), or the layer it holds under an
/// alias of the name ([`crate::film::LAYER_ALIASES`]), returned under `name`.
fn layer_of(img: &ImageFile, name: &str, path: &Path) -> Result<Layer> {
    let id = img
        .film
        .find_layer(name)
        .ok_or_else(|| img.film.missing_layer(name, path))?;
    let l = img.film.layer(id).clone();
    if l.name() == name {
        Ok(l)
    } else {
        l.renamed(name)
    }
}

/// The note [`compare_files`] adds when one image is an EXR and the other a
/// PNG: an EXR holds linear values, a PNG tone-mapped sRGB codes, so their
/// differences measure the tone map as much as the images.
pub fn format_note(a: ImageFormat, b: ImageFormat, domain: PngDomain) -> Option<String> {
    if a == b {
        return None;
    }
    let (exr, png) = if a == ImageFormat::Exr {
        ("A", "B")
    } else {
        ("B", "A")
    };
    Some(match domain {
        PngDomain::Code => format!(
            "{exr} is an EXR (linear values) and {png} a PNG read as sRGB codes / 255 (--png-domain code): the values are on different scales; compare an EXR with an EXR (or a PNG with a PNG), or read the PNG with --png-domain linear"
        ),
        PngDomain::Linear => format!(
            "{exr} is an EXR (linear values) and {png} a PNG decoded to linear (--png-domain linear): a PNG written by cloudref render is tone-mapped first, so expect differences from the tone map; compare an EXR with an EXR for the renderer's values"
        ),
    })
}

/// Compares layer `layer` of the loaded files.
fn compare_loaded(
    files: &CompareFiles,
    opts: &CompareOptions,
    l: &Loaded,
    layer: &str,
) -> Result<FileComparison> {
    let (fa, fb) = (l.a.format, l.b.format);
    let mut a = layer_of(&l.a, layer, &files.a)?;
    let mut b = layer_of(&l.b, layer, &files.b)?;
    if let Some(ch) = &files.channels {
        let names: Vec<&str> = ch.iter().map(|s| s.as_str()).collect();
        if names.is_empty() {
            return Err(Error::arg(
                "--channels",
                "empty list",
                "e.g. --channels R,G,B",
            ));
        }
        a = a.select(&names, &files.a)?;
        b = b.select(&names, &files.b)?;
    }
    if (a.width(), a.height()) != (b.width(), b.height()) {
        return Err(Error::input(
            &files.a,
            "size",
            format!(
                "A is {}x{} but B ({}) is {}x{}",
                a.width(),
                a.height(),
                files.b.display(),
                b.width(),
                b.height()
            ),
            "compare images of the same size",
        ));
    }
    let load_var = |img: &ImageFile, p: &Path| -> Result<Layer> {
        if let Some(v) = &files.var_layer {
            return layer_of(img, v, p);
        }
        let conventional = crate::film::variance_layer_name(layer);
        if img.film.find_layer(&conventional).is_some() {
            layer_of(img, &conventional, p)
        } else {
            layer_of(img, layer, p)
        }
    };
    let var_b = match (&l.var, &files.var) {
        (Some(img), Some(p)) => Some(load_var(img, p)?),
        _ => None,
    };
    let var_a = match (&l.var_a, &files.var_a) {
        (Some(img), Some(p)) => Some(load_var(img, p)?),
        _ => None,
    };
    let mut o = opts.clone();
    o.flip = match files.flip {
        FlipChoice::Off => FlipMode::Off,
        FlipChoice::Ldr => FlipMode::Ldr,
        FlipChoice::Hdr => FlipMode::Hdr,
        FlipChoice::Auto => {
            if fa == ImageFormat::Png
                && fb == ImageFormat::Png
                && files.png_domain == PngDomain::Code
            {
                FlipMode::Ldr
            } else {
                FlipMode::Hdr
            }
        }
    };
    let mut inputs = CompareInputs::new(&a, &b);
    inputs.var_b = var_b.as_ref();
    inputs.var_a = var_a.as_ref();
    inputs.mask = l.mask.as_ref();
    let unnamed = PathBuf::new;
    inputs.names = [
        files.a.clone(),
        files.b.clone(),
        files.var.clone().unwrap_or_else(unnamed),
        files.var_a.clone().unwrap_or_else(unnamed),
        files.mask.clone().unwrap_or_else(unnamed),
    ];
    let mut comparison = compare(&inputs, &o)?;
    if let Some(n) = format_note(fa, fb, files.png_domain) {
        comparison.report.notes.insert(0, n);
    }
    Ok(FileComparison {
        files: files_info(files, fa, fb),
        comparison,
    })
}

fn files_info(files: &CompareFiles, fa: ImageFormat, fb: ImageFormat) -> FilesInfo {
    FilesInfo {
        a: files.a.clone(),
        a_format: fa,
        b: files.b.clone(),
        b_format: fb,
        var: files.var.clone(),
        var_a: files.var_a.clone(),
        mask: files.mask.clone(),
        png_domain: files.png_domain,
    }
}

/// Reads the files and compares them (see [`compare::compare`]). Errors name
/// the file and the field (missing file, unknown format, missing layer or
/// channel, size mismatch, bad variance). When one file is an EXR and the
/// other a PNG, the report's notes start with [`format_note`].
pub fn compare_files(files: &CompareFiles, opts: &CompareOptions) -> Result<FileComparison> {
    opts.validate()?;
    let l = load_all(files)?;
    compare_loaded(files, opts, &l, &files.layer)
}

/// The layers `--all-layers` compares: every layer of B that A holds too
/// (under its name or an alias, [`crate::film::LAYER_ALIASES`]), in B's
/// order, except variance layers (`var`, `<layer>.var` of a layer of B):
/// they are the uncertainty of a layer, not an image to test.
pub fn shared_layers(a: &Film, b: &Film) -> Vec<String> {
    let names: Vec<&str> = b.layers().iter().map(|l| l.name()).collect();
    names
        .iter()
        .filter(|n| {
            !names
                .iter()
                .any(|m| crate::film::variance_layer_name(m) == **n)
        })
        .filter(|n| a.find_layer(n).is_some())
        // A layer that A holds only under an alias is compared once, under
        // the name B gives it first (B's `group.1` is A's `single`: not twice).
        .filter(|n| {
            a.layer_id(n).is_some()
                || !crate::film::layer_aliases(n)
                    .iter()
                    .any(|m| a.layer_id(m).is_some() && names.contains(&m.as_str()))
        })
        .map(|n| n.to_string())
        .collect()
}

/// Every layer both files share ([`shared_layers`]), compared one by one
/// with the same options.
#[derive(Clone, Debug)]
pub struct LayersComparison {
    /// What was read.
    pub files: FilesInfo,
    /// One comparison per shared layer, in B's layer order.
    pub layers: Vec<FileComparison>,
    /// Notes on the whole comparison (e.g. [`format_note`]).
    pub notes: Vec<String>,
}

impl LayersComparison {
    /// True when every layer passes (and there is at least one).
    pub fn pass(&self) -> bool {
        !self.layers.is_empty() && self.layers.iter().all(|l| l.comparison.report.pass)
    }

    /// The `--all-layers --json` document: `{"files": {...}, "pass": bool,
    /// "notes": [...], "layers": [{"layer": name, "pass": bool, <CompareReport
    /// fields>}, ...]}`.
    pub fn to_json(&self) -> serde_json::Value {
        #[derive(Serialize)]
        struct Out<'a> {
            files: &'a FilesInfo,
            pass: bool,
            notes: &'a [String],
            layers: Vec<&'a CompareReport>,
        }
        serde_json::to_value(Out {
            files: &self.files,
            pass: self.pass(),
            notes: &self.notes,
            layers: self.layers.iter().map(|l| &l.comparison.report).collect(),
        })
        .unwrap_or(serde_json::Value::Null) // plain data: serialisation cannot fail
    }
}

/// Compares every layer the two files share ([`shared_layers`]); errors
/// when they share none. `files.layer` and `files.var_layer` are not used.
pub fn compare_all_layers(files: &CompareFiles, opts: &CompareOptions) -> Result<LayersComparison> {
    opts.validate()?;
    let l = load_all(files)?;
    let names = shared_layers(&l.a.film, &l.b.film);
    if names.is_empty() {
        return Err(Error::input(
            &files.a,
            "layers",
            format!(
                "shares no layer with {} (A has {}; B has {})",
                files.b.display(),
                l.a.film.layer_list(),
                l.b.film.layer_list()
            ),
            "compare files written by the same kind of command, or pick layers with --layer",
        ));
    }
    let mut layers = Vec::with_capacity(names.len());
    for n in &names {
        let mut fc = compare_loaded(files, opts, &l, n)?;
        // The format note belongs to the whole comparison, said once.
        if format_note(l.a.format, l.b.format, files.png_domain).is_some() {
            fc.comparison.report.notes.remove(0);
        }
        layers.push(fc);
    }
    Ok(LayersComparison {
        files: files_info(files, l.a.format, l.b.format),
        layers,
        notes: format_note(l.a.format, l.b.format, files.png_domain)
            .into_iter()
            .collect(),
    })
}

/// What a heatmap shows per pixel: the largest value over channels of...
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum HeatmapMetric {
    /// `z` when a variance was given, else `abs`.
    #[default]
    Auto,
    /// |a − b|.
    Abs,
    /// Relative error.
    Rel,
    /// |z|, scaled so that 1 (the top colour) is the z-test's critical |z|.
    Z,
    /// FLIP error (scale 1).
    Flip,
}

/// The grey drawn for pixels outside the mask.
pub const HEATMAP_EXCLUDED: [u8; 3] = [128, 128, 128];

/// Writes an error heatmap PNG, atomically: per pixel `v` = the largest
/// value of `metric` over the channels, colour = Magma (a perceptually
/// uniform colour map, black → purple → orange → light yellow; FLIP's own
/// map) at `clamp(v / scale, 0, 1)`. `scale` is `max` if given, else 1 for
/// FLIP, the critical |z| for z, and the largest `v` over included pixels
/// otherwise. Non-finite mismatches take the top colour, excluded pixels
/// grey. Returns the metric used and the scale.
pub fn write_heatmap(
    path: impl AsRef<Path>,
    c: &Comparison,
    metric: HeatmapMetric,
    max: Option<f64>,
) -> Result<(HeatmapMetric, f64)> {
    let path = path.as_ref();
    let m = &c.maps;
    let metric = match metric {
        HeatmapMetric::Auto if m.z.is_some() => HeatmapMetric::Z,
        HeatmapMetric::Auto => HeatmapMetric::Abs,
        x => x,
    };
    let src: &Layer = match metric {
        HeatmapMetric::Abs | HeatmapMetric::Auto => &m.abs,
        HeatmapMetric::Rel => &m.rel,
        HeatmapMetric::Z => m.z.as_ref().ok_or_else(|| {
            Error::arg(
                "--heatmap-metric",
                "z needs a variance image",
                "pass --var, or use abs",
            )
        })?,
        HeatmapMetric::Flip => m.flip.as_ref().ok_or_else(|| {
            Error::arg(
                "--heatmap-metric",
                "FLIP was not computed",
                "use --flip auto, or abs",
            )
        })?,
    };
    let (w, h) = (src.width(), src.height());
    let incl = m.included.plane(0);
    let v: Vec<f64> = (0..w * h)
        .map(|i| {
            (0..src.channel_count())
                .map(|k| (src.plane(k)[i] as f64).abs())
                .fold(0.0, f64::max)
        })
        .collect();
    let scale = match (max, metric) {
        (Some(s), _) => {
            if !(s.is_finite() && s > 0.0) {
                return Err(Error::arg(
                    "--heatmap-max",
                    format!("must be > 0, got {s}"),
                    "",
                ));
            }
            s
        }
        (None, HeatmapMetric::Flip) => 1.0,
        (None, HeatmapMetric::Z) => c.report.z_test.as_ref().map_or(1.0, |z| z.z_critical),
        (None, _) => v
            .iter()
            .zip(incl)
            .filter(|(x, &i)| i > 0.5 && x.is_finite())
            .map(|(x, _)| *x)
            .fold(0.0, f64::max),
    };
    let mut rgb = vec![0u8; w * h * 3];
    for i in 0..w * h {
        let px = if incl[i] <= 0.5 {
            HEATMAP_EXCLUDED
        } else {
            let t = if !v[i].is_finite() {
                1.0
            } else if scale > 0.0 {
                (v[i] / scale).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let e = flip_rs::MAGMA[(t * 255.0).round() as usize];
            e.map(|x| (x * 255.0).round().clamp(0.0, 255.0) as u8)
        };
        rgb[3 * i..3 * i + 3].copy_from_slice(&px);
    }
    write_png_rgb8(path, w, h, &rgb)?;
    Ok((metric, scale))
}

/// Writes the per-pixel results as a multi-layer EXR, atomically: layers
/// `fail` (Y: 1 where the pixel fails), `included` (Y: 1 inside the mask),
/// `abs`, `rel`, `ulps` (B's channels), `z` (with a variance) and `flip`
/// (Y, when computed). Attributes `compare.a`, `compare.b`, `compare.pass`.
pub fn write_error_mask(path: impl AsRef<Path>, fc: &FileComparison) -> Result<()> {
    let m = &fc.comparison.maps;
    let mut film = Film::new(m.abs.width(), m.abs.height())?;
    film.push_layer(m.fail.clone())?;
    film.push_layer(m.included.clone())?;
    film.push_layer(m.abs.clone())?;
    film.push_layer(m.rel.clone())?;
    film.push_layer(m.ulps.clone())?;
    if let Some(z) = &m.z {
        film.push_layer(z.clone())?;
    }
    if let Some(f) = &m.flip {
        film.push_layer(f.clone())?;
    }
    film.set_attribute("compare.a", &fc.files.a.display().to_string());
    film.set_attribute("compare.b", &fc.files.b.display().to_string());
    film.set_attribute(
        "compare.pass",
        if fc.comparison.report.pass {
            "true"
        } else {
            "false"
        },
    );
    write_exr(path, &film)
}
