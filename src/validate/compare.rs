//! Image comparison: per-channel error statistics, a tolerance test for
//! deterministic images (GPU port vs this renderer), and a per-pixel z-test
//! for stochastic ones (Monte-Carlo reference with a variance image).
//!
//! Every definition below is also written, with formulas, in
//! `docs/validation.md` (section "compare").
//!
//! # Roles
//! `A` is the image under test, `B` the reference. Relative errors and PSNR
//! are relative to `B`; the variance image belongs to `B`.
//!
//! # Pairs, and non-finite values
//! For each included pixel and channel the pair `(a, b)` is one of:
//! - *both NaN*: a match (counted in `nonfinite_matched`);
//! - *equal* (`a == b`, including `+∞ == +∞` and `+0 == −0`): errors 0;
//! - *non-finite mismatch* (one NaN, or an infinity against anything else):
//!   always fails, counted in `nan_mismatch` / `inf_mismatch`, excluded
//!   from the error statistics (their error is written as +∞ to the maps);
//! - *finite*: `d = |a − b|` and `r = d / max(|b|, rel_floor)` enter the
//!   statistics.
//!
//! # Tolerance test
//! A finite pair passes if `d ≤ abs` **or** `d ≤ rel·|b|` **or**
//! `ulp(a, b) ≤ ulps`, for the tolerances given (a pair fails only when it
//! fails every one). With no tolerance given the test is exact (`abs = 0`).
//! A pixel fails if any of its channels fails; the test passes when at most
//! `max_failing_pixels` pixels fail. When a variance image is given and no
//! tolerance is, the tolerance test is reported but does not decide.
//!
//! # z-test (Mitsuba 3 render-test style)
//! `z = (a − b) / sqrt(var_B + var_A)`, where `var_B` is the variance **of
//! the mean** estimate in `B` (per-sample variance / sample count, what the
//! reference tracer writes) and `var_A` the same for `A` (0 when `A` is
//! deterministic). p-value `p = erfc(|z|/√2)`. A pixel-channel passes when
//! `p > α_s`, with `α_s = 1 − (1 − α)^(1/N)` (Šidák, N = tested
//! pixel-channels) so that, when A and B agree in expectation, the chance
//! that *any* pixel-channel fails is α. The image passes when at least
//! `min_pass_fraction` (99.75 %) of the pixel-channels pass. Pairs with zero
//! total variance fall back to the tolerance test (exact by default).

use super::stats::{sidak_level, two_sided_p, ulp_distance, z_critical};
// FLIP's types live with FLIP (compare depends on flip, never the reverse);
// they are re-exported here, where they were first defined.
pub use super::flip::{FlipMode, FlipReport};
use crate::film::{display_layer_name, Layer};
use crate::{Error, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;

/// Options of [`compare`]. `Default` gives an exact comparison with the
/// Mitsuba z-test settings (α = 0.01, Šidák, 99.75 %) and HDR-FLIP.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CompareOptions {
    /// Absolute tolerance (`--abs`): a pair passes if `|a − b| ≤ abs`.
    pub abs: Option<f64>,
    /// Relative tolerance (`--rel`): a pair passes if `|a − b| ≤ rel·|b|`.
    pub rel: Option<f64>,
    /// ULP tolerance (`--ulps`): a pair passes if `ulp(a, b) ≤ ulps`.
    pub ulps: Option<u64>,
    /// Pixels allowed to fail the tolerance test (`--max-failing-pixels`).
    pub max_failing_pixels: u64,
    /// Floor of the denominator of reported relative errors
    /// (`--rel-floor`): `r = |a − b| / max(|b|, rel_floor)`.
    pub rel_floor: f64,
    /// Percentiles (0..=100) of absolute and relative error to report.
    pub percentiles: Vec<f64>,
    /// Family-wise significance level of the z-test (`--alpha`).
    pub alpha: f64,
    /// Apply the Šidák correction (`false`: every test at level `alpha`).
    pub sidak: bool,
    /// Share of pixel-channels that must pass the z-test (`--min-pass-fraction`).
    pub min_pass_fraction: f64,
    /// Peak value of PSNR (`--psnr-peak`); `None`: max |b| of the channel.
    pub psnr_peak: Option<f64>,
    /// FLIP variant reported.
    pub flip: FlipMode,
    /// FLIP viewing condition in pixels per degree (`--flip-ppd`); the FLIP
    /// default, 67.02, is a 0.7 m wide 4K monitor seen from 0.7 m.
    pub flip_ppd: f64,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            abs: None,
            rel: None,
            ulps: None,
            max_failing_pixels: 0,
            rel_floor: 1e-3,
            percentiles: vec![50.0, 95.0, 99.0],
            alpha: 0.01,
            sidak: true,
            min_pass_fraction: 0.9975,
            psnr_peak: None,
            flip: FlipMode::Hdr,
            flip_ppd: flip_rs::DEFAULT_PPD as f64,
        }
    }
}

impl CompareOptions {
    /// Checks every value; errors name the CLI flag.
    pub fn validate(&self) -> Result<()> {
        let nonneg = |name: &str, v: Option<f64>| -> Result<()> {
            match v {
                Some(x) if !(x.is_finite() && x >= 0.0) => Err(Error::arg(
                    name,
                    format!("must be a finite number ≥ 0, got {x}"),
                    "e.g. 1e-3",
                )),
                _ => Ok(()),
            }
        };
        nonneg("--abs", self.abs)?;
        nonneg("--rel", self.rel)?;
        nonneg("--psnr-peak", self.psnr_peak)?;
        if !(self.rel_floor.is_finite() && self.rel_floor > 0.0) {
            return Err(Error::arg(
                "--rel-floor",
                format!("must be > 0, got {}", self.rel_floor),
                "e.g. 1e-3",
            ));
        }
        for &p in &self.percentiles {
            if !(0.0..=100.0).contains(&p) {
                return Err(Error::arg(
                    "--percentile",
                    format!("must lie in 0..=100, got {p}"),
                    "e.g. 99.9",
                ));
            }
        }
        if !(self.alpha > 0.0 && self.alpha < 1.0) {
            return Err(Error::arg(
                "--alpha",
                format!("must lie in (0, 1), got {}", self.alpha),
                "e.g. 0.01",
            ));
        }
        if !(0.0..=1.0).contains(&self.min_pass_fraction) {
            return Err(Error::arg(
                "--min-pass-fraction",
                format!("must lie in [0, 1], got {}", self.min_pass_fraction),
                "e.g. 0.9975",
            ));
        }
        if !(self.flip_ppd.is_finite() && self.flip_ppd > 0.0) {
            return Err(Error::arg(
                "--flip-ppd",
                format!("must be > 0, got {}", self.flip_ppd),
                "e.g. 67",
            ));
        }
        Ok(())
    }

    fn tolerance_given(&self) -> bool {
        self.abs.is_some() || self.rel.is_some() || self.ulps.is_some()
    }
}

/// The images to compare. Each `*_name` is used in error messages (a file
/// name, by [`super::compare_files`]).
#[derive(Clone, Debug)]
pub struct CompareInputs<'a> {
    /// Image under test.
    pub a: &'a Layer,
    /// Reference.
    pub b: &'a Layer,
    /// Variance of the mean of B, per pixel and channel (channels matched
    /// by name with B's).
    pub var_b: Option<&'a Layer>,
    /// Variance of the mean of A, if A is stochastic too.
    pub var_a: Option<&'a Layer>,
    /// Mask: a pixel is compared where the mask's first channel is > 0.5.
    pub mask: Option<&'a Layer>,
    /// Names for messages: A, B, var_B, var_A, mask.
    pub names: [PathBuf; 5],
}

impl<'a> CompareInputs<'a> {
    /// A against B, nothing else.
    pub fn new(a: &'a Layer, b: &'a Layer) -> Self {
        CompareInputs {
            a,
            b,
            var_b: None,
            var_a: None,
            mask: None,
            names: ["A", "B", "VAR", "VAR_A", "MASK"].map(PathBuf::from),
        }
    }
    /// With the variance of B.
    pub fn var(mut self, v: &'a Layer) -> Self {
        self.var_b = Some(v);
        self
    }
    /// With a mask.
    pub fn mask(mut self, m: &'a Layer) -> Self {
        self.mask = Some(m);
        self
    }
}

/// Maximum, mean and percentiles of one error measure over the finite pairs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Largest value.
    pub max: f64,
    /// Mean (summed in f64 in pixel order).
    pub mean: f64,
    /// `(p, value)` for each requested percentile (nearest rank).
    pub percentiles: Vec<Percentile>,
}

/// One percentile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Percentile {
    /// Percent, 0..=100.
    pub p: f64,
    /// The error at that rank.
    pub value: f64,
}

impl ErrorStats {
    /// The value at percentile `p`, if it was requested.
    pub fn at(&self, p: f64) -> Option<f64> {
        self.percentiles.iter().find(|q| q.p == p).map(|q| q.value)
    }
}

/// z-test results of one channel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ZChannel {
    /// Pixel-channels tested.
    pub tested: u64,
    /// Pixel-channels that passed.
    pub passed: u64,
    /// Largest |z| over pairs with non-zero variance.
    pub max_abs_z: f64,
    /// Mean z (a bias shows as a mean far from 0: its standard error is
    /// about 1/√tested).
    pub mean_z: f64,
    /// Pairs that differ but whose total variance is 0 (judged by the
    /// tolerance test instead; equal pairs are not counted).
    pub zero_variance: u64,
}

/// Results for one channel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChannelReport {
    /// Channel name.
    pub name: String,
    /// Finite pairs (the population of the statistics).
    pub finite_pairs: u64,
    /// |a − b|; `None` when there is no finite pair.
    pub abs: Option<ErrorStats>,
    /// |a − b| / max(|b|, rel_floor).
    pub rel: Option<ErrorStats>,
    /// Largest ULP distance over pairs without NaN.
    pub max_ulps: Option<u64>,
    /// Mean squared error over finite pairs.
    pub mse: Option<f64>,
    /// Mean of A over the finite pairs.
    pub mean_a: Option<f64>,
    /// Mean of B over the finite pairs.
    pub mean_b: Option<f64>,
    /// `mean_a / mean_b` (the bias of A's total); `None` when mean_b is 0.
    pub mean_ratio: Option<f64>,
    /// Peak used for PSNR.
    pub psnr_peak: Option<f64>,
    /// `10 log10(peak² / mse)`; `None` when mse = 0 (identical) or peak = 0.
    pub psnr_db: Option<f64>,
    /// Pairs failing the tolerance test.
    pub failing: u64,
    /// Pairs where exactly one value is NaN.
    pub nan_mismatch: u64,
    /// Pairs with an infinity against a different value.
    pub inf_mismatch: u64,
    /// Pairs both NaN or the same infinity.
    pub nonfinite_matched: u64,
    /// z-test of this channel, with a variance image.
    pub z: Option<ZChannel>,
}

/// The tolerance test.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ToleranceReport {
    /// Whether it decides the result (false: z-test only).
    pub active: bool,
    /// Tolerances in force (all `None`: exact).
    pub abs: Option<f64>,
    /// Relative tolerance.
    pub rel: Option<f64>,
    /// ULP tolerance.
    pub ulps: Option<u64>,
    /// Pixels with at least one failing channel.
    pub failing_pixels: u64,
    /// Allowed failing pixels.
    pub max_failing_pixels: u64,
    /// `failing_pixels ≤ max_failing_pixels`.
    pub pass: bool,
}

/// The z-test over all channels.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ZTestReport {
    /// Family-wise level α.
    pub alpha: f64,
    /// Whether the Šidák correction was applied.
    pub sidak: bool,
    /// Per-test level α_s.
    pub level: f64,
    /// |z| at which p = α_s.
    pub z_critical: f64,
    /// Whether A's own variance was included.
    pub var_a: bool,
    /// Pixel-channels tested.
    pub tested: u64,
    /// Pixel-channels passing.
    pub passed: u64,
    /// passed / tested.
    pub pass_fraction: f64,
    /// Required share.
    pub min_pass_fraction: f64,
    /// `pass_fraction ≥ min_pass_fraction`.
    pub pass: bool,
}

/// Everything [`compare`] found. Serialises to the `--json` output.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CompareReport {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Layer compared (`""`: the default layer).
    pub layer: String,
    /// All pixels.
    pub pixels: u64,
    /// Pixels inside the mask.
    pub included_pixels: u64,
    /// Per channel.
    pub channels: Vec<ChannelReport>,
    /// Tolerance test.
    pub tolerance: ToleranceReport,
    /// z-test, with a variance image.
    pub z_test: Option<ZTestReport>,
    /// FLIP, when computed.
    pub flip: Option<FlipReport>,
    /// Remarks (e.g. why FLIP was skipped).
    pub notes: Vec<String>,
    /// Overall verdict.
    pub pass: bool,
    /// Why it failed (empty on pass).
    pub reasons: Vec<String>,
}

/// Per-pixel results, for heatmaps and the error-mask EXR. Non-finite
/// mismatches are +∞ in `abs`, `rel`, `ulps` and `z`.
#[derive(Clone, Debug)]
pub struct ErrorMaps {
    /// |a − b| per channel (B's channel names).
    pub abs: Layer,
    /// Relative error per channel.
    pub rel: Layer,
    /// ULP distance per channel (as f32).
    pub ulps: Layer,
    /// z per channel (0 where the variance is 0 and the pair passes).
    pub z: Option<Layer>,
    /// FLIP error (`Y`).
    pub flip: Option<Layer>,
    /// 1 where the pixel fails (tolerance test when active, or z-test).
    pub fail: Layer,
    /// 1 where the pixel is inside the mask.
    pub included: Layer,
}

/// A report and its per-pixel maps.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// The numbers.
    pub report: CompareReport,
    /// The maps.
    pub maps: ErrorMaps,
}

/// Max, mean and nearest-rank percentiles, by selection (O(n) per
/// percentile) rather than a full sort: the same values a sort would give.
fn stats(mut v: Vec<f64>, ps: &[f64]) -> Option<ErrorStats> {
    if v.is_empty() {
        return None;
    }
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n as f64;
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // Ranks in ascending order; select each in the part above the previous.
    let mut order: Vec<(usize, f64)> = ps
        .iter()
        .map(|&p| ((p / 100.0 * n as f64).ceil() as usize).clamp(1, n) - 1)
        .zip(ps.iter().copied())
        .collect();
    order.sort_by_key(|&(r, _)| r);
    let mut values = vec![0.0; ps.len()];
    let mut lo = 0usize;
    for &(r, p) in &order {
        let (_, x, _) = v[lo..].select_nth_unstable_by(r - lo, f64::total_cmp);
        let x = *x;
        lo = r;
        for (slot, &q) in values.iter_mut().zip(ps) {
            if q == p {
                *slot = x;
            }
        }
    }
    Some(ErrorStats {
        max,
        mean,
        percentiles: ps
            .iter()
            .zip(values)
            .map(|(&p, value)| Percentile { p, value })
            .collect(),
    })
}

struct ChannelPlanes<'a> {
    a: &'a [f32],
    b: &'a [f32],
    var_b: Option<&'a [f32]>,
    var_a: Option<&'a [f32]>,
}

struct ChannelResult {
    report: ChannelReport,
    abs: Vec<f32>,
    rel: Vec<f32>,
    ulps: Vec<f32>,
    z: Option<Vec<f32>>,
    tol_fail: Vec<bool>,
    z_fail: Vec<bool>,
}

/// Every per-pair quantity of one channel, in pixel order.
fn channel(
    name: &str,
    p: &ChannelPlanes,
    included: &[bool],
    n_incl: usize,
    level: f64,
    opts: &CompareOptions,
) -> ChannelResult {
    let n = p.b.len();
    let mut out = ChannelResult {
        report: ChannelReport {
            name: name.to_string(),
            finite_pairs: 0,
            abs: None,
            rel: None,
            max_ulps: None,
            mse: None,
            mean_a: None,
            mean_b: None,
            mean_ratio: None,
            psnr_peak: None,
            psnr_db: None,
            failing: 0,
            nan_mismatch: 0,
            inf_mismatch: 0,
            nonfinite_matched: 0,
            z: None,
        },
        abs: vec![0.0; n],
        rel: vec![0.0; n],
        ulps: vec![0.0; n],
        z: p.var_b.map(|_| vec![0.0; n]),
        tol_fail: vec![false; n],
        z_fail: vec![false; n],
    };
    let r = &mut out.report;
    let mut absv = Vec::with_capacity(n_incl);
    let mut relv = Vec::with_capacity(n_incl);
    let (mut sq, mut peak) = (0.0f64, 0.0f64);
    let (mut sum_a, mut sum_b) = (0.0f64, 0.0f64);
    let mut zc = ZChannel {
        tested: 0,
        passed: 0,
        max_abs_z: 0.0,
        mean_z: 0.0,
        zero_variance: 0,
    };
    let (mut zsum, mut zcount) = (0.0f64, 0u64);
    for i in 0..n {
        if !included[i] {
            continue;
        }
        let (x, y) = (p.a[i], p.b[i]);
        let pass = pair_passes(x, y, opts);
        if !pass {
            r.failing += 1;
            out.tol_fail[i] = true;
        }
        let u = ulp_distance(x, y);
        if let Some(u) = u {
            r.max_ulps = Some(r.max_ulps.map_or(u, |m| m.max(u)));
        }
        let finite = x.is_finite() && y.is_finite();
        let (d, rel) = if finite {
            let d = (x as f64 - y as f64).abs();
            let rel = d / (y as f64).abs().max(opts.rel_floor);
            absv.push(d);
            relv.push(rel);
            sq += d * d;
            sum_a += x as f64;
            sum_b += y as f64;
            peak = peak.max((y as f64).abs());
            (d, rel)
        } else if (x.is_nan() && y.is_nan()) || x == y {
            r.nonfinite_matched += 1;
            (0.0, 0.0)
        } else {
            if x.is_nan() || y.is_nan() {
                r.nan_mismatch += 1;
            } else {
                r.inf_mismatch += 1;
            }
            (f64::INFINITY, f64::INFINITY)
        };
        out.abs[i] = d as f32;
        out.rel[i] = rel as f32;
        out.ulps[i] = u.map_or(f32::INFINITY, |u| u as f32);
        if let (Some(pvb), Some(zm)) = (p.var_b, out.z.as_mut()) {
            zc.tested += 1;
            let var = pvb[i] as f64 + p.var_a.map_or(0.0, |v| v[i] as f64);
            let (zv, ok) = if !finite || x == y {
                (if pass { 0.0 } else { f64::INFINITY }, pass)
            } else if var == 0.0 {
                zc.zero_variance += 1;
                (if pass { 0.0 } else { f64::INFINITY }, pass)
            } else {
                let z = (x as f64 - y as f64) / var.sqrt();
                zc.max_abs_z = zc.max_abs_z.max(z.abs());
                zsum += z;
                zcount += 1;
                (z, two_sided_p(z) > level)
            };
            if ok {
                zc.passed += 1;
            } else {
                out.z_fail[i] = true;
            }
            zm[i] = zv as f32;
        }
    }
    r.finite_pairs = absv.len() as u64;
    r.mse = (!absv.is_empty()).then(|| sq / absv.len() as f64);
    r.mean_a = (!absv.is_empty()).then(|| sum_a / absv.len() as f64);
    r.mean_b = (!absv.is_empty()).then(|| sum_b / absv.len() as f64);
    r.mean_ratio = (sum_b != 0.0).then(|| sum_a / sum_b);
    r.psnr_peak = opts.psnr_peak.or((!absv.is_empty()).then_some(peak));
    r.psnr_db = match (r.mse, r.psnr_peak) {
        (Some(m), Some(pk)) if m > 0.0 && pk > 0.0 => Some(10.0 * (pk * pk / m).log10()),
        _ => None,
    };
    r.abs = stats(absv, &opts.percentiles);
    r.rel = stats(relv, &opts.percentiles);
    if p.var_b.is_some() {
        zc.mean_z = if zcount > 0 {
            zsum / zcount as f64
        } else {
            0.0
        };
        r.z = Some(zc);
    }
    out
}

/// Outcome of one pair under the tolerance test.
#[inline]
fn pair_passes(a: f32, b: f32, o: &CompareOptions) -> bool {
    if a.is_nan() || b.is_nan() {
        return a.is_nan() && b.is_nan();
    }
    if a == b {
        return true;
    }
    if !a.is_finite() || !b.is_finite() {
        return false;
    }
    let d = (a as f64 - b as f64).abs();
    if !o.tolerance_given() {
        return false; // exact, and a != b
    }
    o.abs.is_some_and(|t| d <= t)
        || o.rel.is_some_and(|r| d <= r * (b as f64).abs())
        || o.ulps
            .is_some_and(|u| ulp_distance(a, b).is_some_and(|x| x <= u))
}

fn match_channels(
    what: &Layer,
    what_name: &std::path::Path,
    b: &Layer,
    role: &str,
) -> Result<Vec<usize>> {
    if what.width() != b.width() || what.height() != b.height() {
        return Err(Error::input(
            what_name,
            "size",
            format!(
                "{} is {}x{}, the reference B is {}x{}",
                role,
                what.width(),
                what.height(),
                b.width(),
                b.height()
            ),
            "compare images of the same size",
        ));
    }
    b.channels()
        .iter()
        .map(|c| {
            what.channel_index(c).ok_or_else(|| {
                Error::input(
                    what_name,
                    format!("layer {} channel {c:?}", display_layer_name(what.name())),
                    format!(
                        "{role} lacks channel {c} of B (it has {})",
                        what.channels().join(", ")
                    ),
                    "select common channels with --channels, or another layer with --layer",
                )
            })
        })
        .collect()
}

/// Compares `inputs.a` against the reference `inputs.b` channel by channel
/// (B's channels, found by name in A and in the variance images), as the
/// module documentation defines. Errors on mismatched sizes, missing
/// channels, or negative / non-finite variances, naming the input.
///
/// ```
/// use cloudref::film::Layer;
/// use cloudref::validate::compare::{compare, CompareInputs, CompareOptions};
/// let b = Layer::from_planes("", &["Y"], 4, 1, vec![1.0, 2.0, 3.0, 4.0])?;
/// let a = Layer::from_planes("", &["Y"], 4, 1, vec![1.0, 2.0, 3.0, 4.5])?;
/// let opts = CompareOptions { abs: Some(0.1), ..CompareOptions::default() };
/// let c = compare(&CompareInputs::new(&a, &b), &opts)?;
/// assert_eq!(c.report.tolerance.failing_pixels, 1);
/// assert!(!c.report.pass);
/// assert_eq!(c.report.channels[0].abs.as_ref().unwrap().max, 0.5);
/// # Ok::<(), cloudref::Error>(())
/// ```
pub fn compare(inputs: &CompareInputs, opts: &CompareOptions) -> Result<Comparison> {
    opts.validate()?;
    let (a, b) = (inputs.a, inputs.b);
    let [na, _nb, nvb, nva, nm] = &inputs.names;
    let (w, h) = (b.width(), b.height());
    let n = w * h;
    let ach = match_channels(a, na, b, "A")?;
    let vbch = match inputs.var_b {
        Some(v) => Some(match_channels(v, nvb, b, "the variance of B")?),
        None => None,
    };
    let vach = match inputs.var_a {
        Some(v) => Some(match_channels(v, nva, b, "the variance of A")?),
        None => None,
    };
    if inputs.var_a.is_some() && inputs.var_b.is_none() {
        return Err(Error::arg(
            "--var-a",
            "a variance of A without a variance of B",
            "pass --var as well",
        ));
    }
    let included: Vec<bool> = match inputs.mask {
        Some(m) => {
            if m.width() != w || m.height() != h {
                return Err(Error::input(
                    nm,
                    "size",
                    format!("mask is {}x{}, the images {w}x{h}", m.width(), m.height()),
                    "make the mask the images' size",
                ));
            }
            m.plane(0).iter().map(|&v| v > 0.5).collect()
        }
        None => vec![true; n],
    };
    let n_incl = included.iter().filter(|&&i| i).count() as u64;
    let nc = b.channel_count();
    let names: Vec<&str> = b.channels().iter().map(|s| s.as_str()).collect();
    // Validate variances first (so an error leaves nothing computed).
    for (vl, chans, vn) in [(inputs.var_b, &vbch, nvb), (inputs.var_a, &vach, nva)] {
        if let (Some(v), Some(chans)) = (vl, chans) {
            for (k, &c) in chans.iter().enumerate() {
                for (i, &x) in v.plane(c).iter().enumerate() {
                    if included[i] && !(x.is_finite() && x >= 0.0) {
                        return Err(Error::input(
                            vn,
                            format!("channel {} pixel ({}, {})", names[k], i % w, i / w),
                            format!("variance is {x}"),
                            "a variance image holds finite values ≥ 0",
                        ));
                    }
                }
            }
        }
    }
    let tested_total = n_incl * nc as u64;
    let level = if opts.sidak {
        sidak_level(opts.alpha, tested_total.max(1))
    } else {
        opts.alpha
    };
    let has_var = inputs.var_b.is_some();
    // Channels are independent: run them in parallel, collect in order.
    let per: Vec<ChannelResult> = (0..nc)
        .into_par_iter()
        .map(|k| {
            let planes = ChannelPlanes {
                a: a.plane(ach[k]),
                b: b.plane(k),
                var_b: inputs.var_b.zip(vbch.as_ref()).map(|(v, c)| v.plane(c[k])),
                var_a: inputs.var_a.zip(vach.as_ref()).map(|(v, c)| v.plane(c[k])),
            };
            channel(names[k], &planes, &included, n_incl as usize, level, opts)
        })
        .collect();
    let mut abs_map = Layer::new("abs", &names, w, h)?;
    let mut rel_map = Layer::new("rel", &names, w, h)?;
    let mut ulp_map = Layer::new("ulps", &names, w, h)?;
    let mut z_map = if has_var {
        Some(Layer::new("z", &names, w, h)?)
    } else {
        None
    };
    let mut tol_fail_px = vec![false; n];
    let mut z_fail_px = vec![false; n];
    let mut channels = Vec::with_capacity(nc);
    for (k, r) in per.into_iter().enumerate() {
        abs_map.plane_mut(k).copy_from_slice(&r.abs);
        rel_map.plane_mut(k).copy_from_slice(&r.rel);
        ulp_map.plane_mut(k).copy_from_slice(&r.ulps);
        if let (Some(zm), Some(z)) = (z_map.as_mut(), &r.z) {
            zm.plane_mut(k).copy_from_slice(z);
        }
        for i in 0..n {
            tol_fail_px[i] |= r.tol_fail[i];
            z_fail_px[i] |= r.z_fail[i];
        }
        channels.push(r.report);
    }

    let failing_pixels = tol_fail_px.iter().filter(|&&f| f).count() as u64;
    let tol_active = inputs.var_b.is_none() || opts.tolerance_given();
    let tolerance = ToleranceReport {
        active: tol_active,
        abs: opts.abs,
        rel: opts.rel,
        ulps: opts.ulps,
        failing_pixels,
        max_failing_pixels: opts.max_failing_pixels,
        pass: failing_pixels <= opts.max_failing_pixels,
    };
    let mut reasons = Vec::new();
    if tol_active && !tolerance.pass {
        reasons.push(format!(
            "{failing_pixels} pixels fail the tolerance test (at most {} allowed)",
            opts.max_failing_pixels
        ));
    }
    let z_test = z_map.as_ref().map(|_| {
        let tested: u64 = channels
            .iter()
            .filter_map(|c| c.z.as_ref())
            .map(|z| z.tested)
            .sum();
        let passed: u64 = channels
            .iter()
            .filter_map(|c| c.z.as_ref())
            .map(|z| z.passed)
            .sum();
        let frac = if tested > 0 {
            passed as f64 / tested as f64
        } else {
            1.0
        };
        ZTestReport {
            alpha: opts.alpha,
            sidak: opts.sidak,
            level,
            z_critical: z_critical(level),
            var_a: inputs.var_a.is_some(),
            tested,
            passed,
            pass_fraction: frac,
            min_pass_fraction: opts.min_pass_fraction,
            pass: frac >= opts.min_pass_fraction,
        }
    });
    if let Some(z) = &z_test {
        if !z.pass {
            reasons.push(format!(
                "z-test: {:.4} % of pixel-channels pass (at least {:.4} % required)",
                100.0 * z.pass_fraction,
                100.0 * z.min_pass_fraction
            ));
        }
    }
    let mut notes = Vec::new();
    if n_incl == 0 {
        notes.push("the mask excludes every pixel: nothing was compared".to_string());
    }
    let (flip, flip_map) = match super::flip::flip(a, b, &included, opts.flip, opts.flip_ppd) {
        Ok(Some((r, m))) => (Some(r), Some(m)),
        Ok(None) => (None, None),
        Err(note) => {
            notes.push(note);
            (None, None)
        }
    };
    let mut fail = Layer::new("fail", &["Y"], w, h)?;
    let mut incl = Layer::new("included", &["Y"], w, h)?;
    for i in 0..n {
        let f = (tol_active && tol_fail_px[i]) || z_fail_px[i];
        fail.data_mut()[i] = if f { 1.0 } else { 0.0 };
        incl.data_mut()[i] = if included[i] { 1.0 } else { 0.0 };
    }
    let report = CompareReport {
        width: w,
        height: h,
        layer: b.name().to_string(),
        pixels: n as u64,
        included_pixels: n_incl,
        channels,
        tolerance,
        z_test,
        flip,
        notes,
        pass: reasons.is_empty(),
        reasons,
    };
    Ok(Comparison {
        report,
        maps: ErrorMaps {
            abs: abs_map,
            rel: rel_map,
            ulps: ulp_map,
            z: z_map,
            flip: flip_map,
            fail,
            included: incl,
        },
    })
}
