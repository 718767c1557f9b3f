//! `render.ms_stride`: the collector searches on a coarser lattice of
//! pixels, interpolated between where the transports agree
//! (`docs/algorithm.md`, *The multiple scattering's pixel stride*).
//!
//! With stride S the pixels (i·S, j·S) — the lattice — are shaded in full
//! first. Every other pixel marches its own eye ray (opacity, single
//! scattering, its shading point p and weight w) and then, where the rule
//! below allows, takes its group radiance from the lattice instead of
//! searching: per group `w · Σ_c b_c U_c`, with `U_c` the lattice pixel c's
//! group radiance per unit weight (`Σ_lights E · T`), `b_c` the bilinear
//! weights of the pixel between its lattice corners (corners of weight 0
//! left out, the rest in the order (x₀, y₀), (x₁, y₀), (x₀, y₁), (x₁, y₁)).
//! The rule: the pixel's eye ray and every corner's have exactly one
//! multiple-scattering segment; every corner lies in the image; the pixel's
//! distance to p lies within one optical depth (1/κ) of the corners' range
//! of distances to theirs; and per group the corners' `U` (R + G + B) agree,
//! `max − min ≤ ms_tolerance · max`. Elsewhere the pixel searches as with
//! stride 1. The lattice depends on the image size only, so the result is
//! the same for every tile size and thread count.

use glam::Vec3;
use rayon::prelude::*;

use super::kernel::{self, shade_ms, Kernel, MsRequest, PixelOut, MS_GROUPS};

/// One lattice pixel: its full output and what the others interpolate.
#[derive(Clone, Copy, Debug, Default)]
struct Node {
    out: PixelOut,
    /// Σ_lights E · T per group (radiance per unit weight).
    unit: [Vec3; MS_GROUPS],
    /// The distance from the eye to its shading point.
    dist: f32,
    /// Exactly one multiple-scattering segment.
    single_segment: bool,
}

/// The shaded lattice of one frame.
pub(crate) struct Lattice {
    stride: u32,
    tolerance: f32,
    width: u32,
    height: u32,
    cols: u32,
    nodes: Vec<Node>,
}

impl Lattice {
    /// Shades the lattice pixels (i·stride, j·stride) of a `width × height`
    /// image, rows in parallel.
    pub(crate) fn shade(k: &Kernel, width: u32, height: u32, stride: u32, tolerance: f32) -> Self {
        let s = stride.max(1);
        let cols = (width - 1) / s + 1;
        let rows = (height - 1) / s + 1;
        let nodes: Vec<Node> = (0..cols * rows)
            .into_par_iter()
            .map(|i| {
                let (x, y) = ((i % cols) * s, (i / cols) * s);
                let mut unit = [Vec3::ZERO; MS_GROUPS];
                let mut single = None;
                let out = kernel::shade_pixel_with(k, x, y, |reqs, dir, out| {
                    for r in reqs {
                        shade_ms(k, r, dir, out, Some(&mut unit));
                    }
                    if let [r] = reqs {
                        single = Some(r.p.distance(k.camera.origin));
                    }
                });
                Node {
                    out,
                    unit,
                    dist: single.unwrap_or(0.0),
                    single_segment: single.is_some(),
                }
            })
            .collect();
        Lattice {
            stride: s,
            tolerance,
            width,
            height,
            cols,
            nodes,
        }
    }

    /// Pixel (x, y): a lattice pixel's stored output, else the pixel
    /// marched and its multiple scattering interpolated where the rule
    /// allows (module docs), searched elsewhere. The flag says whether it
    /// was interpolated.
    pub(crate) fn pixel(&self, k: &Kernel, x: u32, y: u32) -> (PixelOut, bool) {
        let s = self.stride;
        if x.is_multiple_of(s) && y.is_multiple_of(s) {
            return (
                self.nodes[((y / s) * self.cols + x / s) as usize].out,
                false,
            );
        }
        let mut interpolated = false;
        let out = kernel::shade_pixel_with(k, x, y, |reqs, dir, out| {
            if let Some(unit) = self.interpolate(k, x, y, reqs) {
                let r = &reqs[0];
                for (g, u) in unit.iter().enumerate() {
                    out.groups[g] = *u * r.w;
                }
                out.has_ms = true;
                out.ms_point = r.p;
                interpolated = true;
            } else {
                for r in reqs {
                    shade_ms(k, r, dir, out, None);
                }
            }
        });
        (out, interpolated)
    }

    /// The interpolated radiance per unit weight of pixel (x, y) with its
    /// requests `reqs`, or `None` where the rule refuses (module docs).
    fn interpolate(
        &self,
        k: &Kernel,
        x: u32,
        y: u32,
        reqs: &[MsRequest],
    ) -> Option<[Vec3; MS_GROUPS]> {
        let [r] = reqs else {
            return None;
        };
        let s = self.stride;
        let (i0, j0) = (x / s, y / s);
        let (rx, ry) = (x % s, y % s);
        if (rx > 0 && (i0 + 1) * s >= self.width) || (ry > 0 && (j0 + 1) * s >= self.height) {
            return None;
        }
        let (fx, fy) = (rx as f32 / s as f32, ry as f32 / s as f32);
        let mut corners = [(0usize, 0.0f32); 4];
        let mut n = 0;
        for (di, dj, b) in [
            (0, 0, (1.0 - fx) * (1.0 - fy)),
            (1, 0, fx * (1.0 - fy)),
            (0, 1, (1.0 - fx) * fy),
            (1, 1, fx * fy),
        ] {
            if b > 0.0 {
                corners[n] = (((j0 + dj) * self.cols + i0 + di) as usize, b);
                n += 1;
            }
        }
        let corners = &corners[..n];
        let node = |c: usize| &self.nodes[c];
        if corners.iter().any(|&(c, _)| !node(c).single_segment) {
            return None;
        }
        // The pixel sees the corners' surface: its distance to p within one
        // optical depth of theirs.
        let dist = r.p.distance(k.camera.origin);
        let slack = 1.0 / k.params.kappa;
        let (lo, hi) = corners
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &(c, _)| {
                (a.min(node(c).dist), b.max(node(c).dist))
            });
        let near = dist >= lo - slack && dist <= hi + slack;
        if !near {
            return None;
        }
        let mut unit = [Vec3::ZERO; MS_GROUPS];
        for (g, u) in unit.iter_mut().enumerate() {
            let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
            for &(c, _) in corners {
                let v = node(c).unit[g];
                let m = v.x + v.y + v.z;
                lo = lo.min(m);
                hi = hi.max(m);
            }
            let agree = hi - lo <= self.tolerance * hi;
            if !agree {
                return None;
            }
            for &(c, b) in corners {
                *u += node(c).unit[g] * b;
            }
        }
        Some(unit)
    }
}
