//! Per-order-group bias of a collector render against a Monte-Carlo
//! reference: where in the scattering orders the two images differ.
//!
//! The collector renderer writes single scattering (`single`) and the 8
//! multiple-scattering groups (`group.2` … `group.31+`); the reference tracer
//! (`cloudref reference`) writes every order group `group.1` … `group.31+`
//! with their variances of the mean (`group.<g>.var`). This module sums each
//! group over the cloud's pixels (reference opacity `A` > a threshold) and
//! the R, G, B channels, and reports `ratio = Σ render / Σ reference` with
//! the reference sum's standard error `√Σ var`.
//!
//! **What the groups mean on each side** (why order 1 is special): the
//! render's `single` is eq. 1 with the **full** Mie phase function and the
//! full extinction κ — order 1 of the physical medium. Its groups come from
//! the transport table, computed with the **5°-truncated** phase function
//! (`docs/transport.md`), so they are orders ≥ 2 of the *truncated* medium.
//! A reference made with `--truncated` counts orders in the truncated medium
//! (the right comparison for groups 2 … 31+), one made without it in the
//! physical medium (the right comparison for `single` against `group.1`).
//! Light whose only wide-angle event is its last one but which crossed
//! forward-cone events before (truncated order 1, physical order ≥ 2) is in
//! neither side of the render: `docs/validation.md`, *Where the bias lives*.

use serde::Serialize;

use crate::film::{Film, DEFAULT_LAYER};
use crate::render::ms_group_names;
use crate::{Error, Result};

/// One order group's sums.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupBias {
    /// Group name: `1` (the render's `single`), `2`, `3-4`, …, `31+`, or
    /// `total` (single + all groups against the reference's Σ groups).
    pub group: String,
    /// Σ of the render's layer over the compared pixels and R, G, B.
    pub render: f64,
    /// Σ of the reference's layer over the same pixels and channels.
    pub reference: f64,
    /// Standard error of `reference`: √ of the summed variances of the mean,
    /// the channels' standard errors added before squaring where one walk
    /// carried all three (`reference.walks = "shared"`).
    pub reference_se: f64,
    /// `render / reference` (0 when the reference sum is 0).
    pub ratio: f64,
}

/// The per-group comparison of a render against a reference.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupReport {
    /// Pixels compared (reference A > threshold).
    pub pixels: u64,
    /// Groups `1`, `2`, …, `31+`, then `total`.
    pub groups: Vec<GroupBias>,
}

impl GroupReport {
    /// The entry of group `name` (`"1"`, `"31+"`, `"total"`, …).
    pub fn group(&self, name: &str) -> Option<&GroupBias> {
        self.groups.iter().find(|g| g.group == name)
    }
}

/// The R, G, B planes of `film`'s layer `layer`.
fn rgb_planes<'a>(film: &'a Film, layer: &str) -> Result<[&'a [f32]; 3]> {
    let l = film.layer_by_name(layer).ok_or_else(|| {
        Error::arg(
            "image",
            format!("has no layer {layer:?}"),
            "pass a collector render EXR (cloudref render --exr) and a reference EXR (cloudref reference)",
        )
    })?;
    let plane = |c: &str| {
        l.channel_index(c).map(|i| l.plane(i)).ok_or_else(|| {
            Error::arg(
                "image",
                format!("layer {layer:?} has no channel {c}"),
                "pass images written by cloudref",
            )
        })
    };
    Ok([plane("R")?, plane("G")?, plane("B")?])
}

fn rgb_sum(film: &Film, layer: &str, mask: &[bool]) -> Result<f64> {
    let mut s = 0f64;
    for plane in rgb_planes(film, layer)? {
        for (v, &k) in plane.iter().zip(mask) {
            if k {
                s += *v as f64;
            }
        }
    }
    Ok(s)
}

/// The variance of the R + G + B sum over the masked pixels of a variance
/// layer: Σ_pixels Σ_c var_c when the channels are independent walks, and
/// when one walk carries all three (`reference.walks = "shared"`) the
/// Cauchy–Schwarz bound Σ_pixels (Σ_c √var_c)², exact for fully correlated
/// channels and at most 3× the independent sum.
fn rgb_var_sum(film: &Film, layer: &str, mask: &[bool], shared: bool) -> Result<f64> {
    if !shared {
        return rgb_sum(film, layer, mask);
    }
    let planes = rgb_planes(film, layer)?;
    let mut s = 0f64;
    for (p, &k) in mask.iter().enumerate() {
        if k {
            let sd: f64 = planes.iter().map(|pl| (pl[p] as f64).max(0.0).sqrt()).sum();
            s += sd * sd;
        }
    }
    Ok(s)
}

/// Per-group sums of `render` (a collector film: `single`, `group.2` …)
/// against `reference` (a reference film: `group.1` … with `.var` layers)
/// over the pixels where the reference's opacity A exceeds
/// `alpha_threshold`. Errors when the sizes differ or a layer is missing.
pub fn group_bias(render: &Film, reference: &Film, alpha_threshold: f32) -> Result<GroupReport> {
    if (render.width(), render.height()) != (reference.width(), reference.height()) {
        return Err(Error::arg(
            "images",
            format!(
                "sizes differ: render {}x{}, reference {}x{}",
                render.width(),
                render.height(),
                reference.width(),
                reference.height()
            ),
            "render and reference the same scene at the same --width/--height",
        ));
    }
    let main = reference.layer_by_name(DEFAULT_LAYER).ok_or_else(|| {
        Error::arg(
            "reference",
            "has no main layer",
            "pass an EXR written by cloudref reference",
        )
    })?;
    let a = main.channel_index("A").ok_or_else(|| {
        Error::arg(
            "reference",
            "main layer has no channel A (opacity)",
            "pass an EXR written by cloudref reference",
        )
    })?;
    let mask: Vec<bool> = main.plane(a).iter().map(|v| *v > alpha_threshold).collect();
    let pixels = mask.iter().filter(|k| **k).count() as u64;
    // one walk for the three channels: their noise is correlated
    let shared = reference
        .attributes()
        .get("reference.walks")
        .is_some_and(|w| w == "shared");
    let mut pairs: Vec<(String, String, String)> =
        vec![("1".into(), "single".into(), "group.1".into())];
    for n in ms_group_names() {
        pairs.push((n.to_string(), format!("group.{n}"), format!("group.{n}")));
    }
    let mut groups = Vec::with_capacity(pairs.len() + 1);
    let (mut tr, mut tm, mut tv) = (0f64, 0f64, 0f64);
    for (name, lr, lm) in pairs {
        let r = rgb_sum(render, &lr, &mask)?;
        let m = rgb_sum(reference, &lm, &mask)?;
        let v = rgb_var_sum(reference, &format!("{lm}.var"), &mask, shared)?.max(0.0);
        tr += r;
        tm += m;
        tv += v;
        groups.push(GroupBias {
            group: name,
            render: r,
            reference: m,
            reference_se: v.sqrt(),
            ratio: if m != 0.0 { r / m } else { 0.0 },
        });
    }
    groups.push(GroupBias {
        group: "total".into(),
        render: tr,
        reference: tm,
        // Groups of one walk are correlated; the sum of their variances is
        // an approximation of the total's (the main layer's `var` is exact).
        reference_se: tv.sqrt(),
        ratio: if tm != 0.0 { tr / tm } else { 0.0 },
    });
    Ok(GroupReport { pixels, groups })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2×1 films: pixel 0 is cloud (A = 0.5), pixel 1 is not (A = 0);
    /// every group layer holds (R, G, B) = (k, 2k, 3k) at pixel 0 and 100 at
    /// pixel 1, k = 1 + group index, on the render, and twice that on the
    /// reference, with variance 0.04 per channel.
    fn films() -> (Film, Film) {
        let mut r = Film::new(2, 1).unwrap();
        let mut m = Film::new(2, 1).unwrap();
        let id = m.add_layer(DEFAULT_LAYER, &["R", "G", "B", "A"]).unwrap();
        m.layer_mut(id).set_pixel(0, 0, &[0.0, 0.0, 0.0, 0.5]);
        let names: Vec<String> = std::iter::once("1".to_string())
            .chain(ms_group_names().iter().map(|n| n.to_string()))
            .collect();
        for (k, n) in names.iter().enumerate() {
            let v = 1.0 + k as f32;
            let lr = if n == "1" {
                "single".to_string()
            } else {
                format!("group.{n}")
            };
            let a = r.add_layer(&lr, &["R", "G", "B"]).unwrap();
            r.layer_mut(a).set_pixel(0, 0, &[v, 2.0 * v, 3.0 * v]);
            r.layer_mut(a).set_pixel(1, 0, &[100.0; 3]);
            let b = m
                .add_layer(&format!("group.{n}"), &["R", "G", "B"])
                .unwrap();
            m.layer_mut(b).set_pixel(0, 0, &[2.0 * v, 4.0 * v, 6.0 * v]);
            m.layer_mut(b).set_pixel(1, 0, &[100.0; 3]);
            let bv = m
                .add_layer(&format!("group.{n}.var"), &["R", "G", "B"])
                .unwrap();
            m.layer_mut(bv).set_pixel(0, 0, &[0.04; 3]);
        }
        (r, m)
    }

    #[test]
    fn sums_ratios_and_errors_over_the_cloud_pixels_only() {
        let (r, m) = films();
        let rep = group_bias(&r, &m, 0.01).unwrap();
        assert_eq!(rep.pixels, 1);
        assert_eq!(rep.groups.len(), 10);
        for (k, g) in rep.groups[..9].iter().enumerate() {
            let v = 1.0 + k as f64;
            assert_eq!(g.render, 6.0 * v, "group {}", g.group);
            assert_eq!(g.reference, 12.0 * v);
            assert_eq!(g.ratio, 0.5);
            assert!((g.reference_se - 0.12f64.sqrt()).abs() < 1e-6);
        }
        let t = rep.group("total").unwrap();
        assert_eq!((t.render, t.reference, t.ratio), (270.0, 540.0, 0.5));
        assert!((t.reference_se - (9.0 * 0.12f64).sqrt()).abs() < 1e-6);
        // One walk for the three channels: the channels' standard errors
        // add, √(3 · 0.2)² = 0.6 per group.
        let mut shared = m.clone();
        shared.set_attribute("reference.walks", "shared");
        let rep = group_bias(&r, &shared, 0.01).unwrap();
        for g in &rep.groups[..9] {
            assert!((g.reference_se - 0.6).abs() < 1e-6, "{}", g.reference_se);
        }
        shared.set_attribute("reference.walks", "per-channel");
        let rep = group_bias(&r, &shared, 0.01).unwrap();
        assert!((rep.groups[0].reference_se - 0.12f64.sqrt()).abs() < 1e-6);
        // Excluding the cloud pixel (threshold above its A) leaves nothing.
        let none = group_bias(&r, &m, 0.6).unwrap();
        assert_eq!(none.pixels, 0);
        assert_eq!(none.group("31+").unwrap().ratio, 0.0);
    }

    #[test]
    fn missing_layers_and_size_mismatch_are_errors() {
        let (_, m) = films();
        // The reference passed as the render has no `single`.
        let e = group_bias(&m, &m, 0.01).unwrap_err().to_string();
        assert!(e.contains("single"), "{e}");
        let small = Film::new(1, 1).unwrap();
        let e = group_bias(&small, &m, 0.01).unwrap_err().to_string();
        assert!(e.contains("sizes differ"), "{e}");
    }
}
