//! FLIP, the perceptual error of Andersson et al. (HPG 2020; HDR-FLIP,
//! Eurographics 2021), through the pure-Rust `flip-rs` crate (a port of
//! NVIDIA's FLIP v1.7; no C++ toolchain needed, unlike `nv-flip`). Its
//! means agree with NVIDIA's `flip-evaluator` to 1e-4 (LDR) and 5e-4 (HDR)
//! relative on the example of `docs/validation.md`.
//!
//! - LDR-FLIP takes sRGB-encoded values in [0, 1] (PNG code values).
//! - HDR-FLIP takes linear values, tone-maps both images with ACES over a
//!   range of exposures derived from the reference B (start from its
//!   maximum luminance, stop from its median), and keeps, per pixel, the
//!   largest LDR-FLIP over the exposures.
//!
//! FLIP needs colour: channels `R, G, B` of both images, or a single `Y`
//! channel (replicated as grey). The FLIP map is computed over the whole
//! image (its filters see neighbours), then pooled over the included
//! pixels. FLIP is a report line: it never decides pass or fail.

use super::stats::percentile_sorted;
use crate::film::Layer;
use serde::Serialize;

/// Which FLIP variant to report (Andersson et al. 2020; 2021 for HDR).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FlipMode {
    /// No FLIP line.
    Off,
    /// LDR-FLIP: inputs are sRGB-encoded values in [0, 1] (PNG codes).
    Ldr,
    /// HDR-FLIP: inputs are linear; tone-mapped (ACES) over an exposure
    /// range derived from B, the maximum over exposures reported.
    #[default]
    Hdr,
}

/// The FLIP report line.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FlipReport {
    /// LDR or HDR.
    pub mode: FlipMode,
    /// Pixels per degree.
    pub ppd: f64,
    /// Mean FLIP error over included pixels (0 = identical, 1 = maximal).
    pub mean: f64,
    /// Median (nearest rank).
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
    /// HDR: (start, stop) exposures in stops, and their count.
    pub exposures: Option<(f64, f64, usize)>,
}

fn rgb(l: &Layer) -> Option<Vec<f32>> {
    let idx: Vec<usize> = match (
        l.channel_index("R"),
        l.channel_index("G"),
        l.channel_index("B"),
    ) {
        (Some(r), Some(g), Some(b)) => vec![r, g, b],
        _ => {
            let y = l.channel_index("Y")?;
            vec![y, y, y]
        }
    };
    let n = l.width() * l.height();
    let mut out = vec![0.0f32; 3 * n];
    for (k, &c) in idx.iter().enumerate() {
        for (i, &v) in l.plane(c).iter().enumerate() {
            out[3 * i + k] = v;
        }
    }
    Some(out)
}

/// FLIP (`mode`, at `flip_ppd` pixels per degree) of A against B, pooled over `included`; `Ok(None)` when off,
/// `Err(note)` when it cannot be computed (the note says why).
pub(crate) fn flip(
    a: &Layer,
    b: &Layer,
    included: &[bool],
    mode: FlipMode,
    flip_ppd: f64,
) -> Result<Option<(FlipReport, Layer)>, String> {
    if mode == FlipMode::Off {
        return Ok(None);
    }
    let (w, h) = (b.width(), b.height());
    let (Some(ra), Some(rb)) = (rgb(a), rgb(b)) else {
        return Err("FLIP skipped: it needs channels R, G, B (or Y) in both images".into());
    };
    if ra.iter().chain(&rb).any(|v| !v.is_finite()) {
        return Err("FLIP skipped: the images hold non-finite values".into());
    }
    let mk = |v: Vec<f32>| flip_rs::RgbImage::new(w, h, v);
    let (ta, tb) = match (mk(ra), mk(rb)) {
        (Ok(x), Ok(y)) => (x, y),
        _ => return Err("FLIP skipped: image too large for FLIP".into()),
    };
    let ppd = flip_ppd as f32;
    let (map, exposures) = match mode {
        FlipMode::Ldr => (
            flip_rs::ldr_flip(&tb, &ta, ppd).map_err(|e| format!("FLIP skipped: {e:?}"))?,
            None,
        ),
        _ => {
            let mut o = flip_rs::HdrOptions::default();
            o.ppd = ppd;
            o.return_exposure_map = false;
            let r = flip_rs::hdr_flip(&tb, &ta, o).map_err(|e| {
                format!("FLIP skipped: {e:?} (an all-black reference has no exposure range)")
            })?;
            let p = r.parameters;
            (
                r.error_map,
                Some((
                    p.start_exposure as f64,
                    p.stop_exposure as f64,
                    p.num_exposures,
                )),
            )
        }
    };
    let px = map.pixels();
    let mut v: Vec<f64> = px
        .iter()
        .zip(included)
        .filter(|(_, &i)| i)
        .map(|(&e, _)| e as f64)
        .collect();
    if v.is_empty() {
        return Err("FLIP skipped: no pixel inside the mask".into());
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    v.sort_unstable_by(f64::total_cmp);
    let q = |p: f64| percentile_sorted(&v, p).unwrap_or(0.0);
    let report = FlipReport {
        mode,
        ppd: flip_ppd,
        mean,
        p50: q(50.0),
        p95: q(95.0),
        p99: q(99.0),
        max: q(100.0),
        exposures,
    };
    let layer = Layer::from_planes("flip", &["Y"], w, h, px.to_vec())
        .map_err(|e| format!("FLIP skipped: {e}"))?;
    Ok(Some((report, layer)))
}
