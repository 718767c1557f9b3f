//! `render.ms_stride`: the collector searches on a coarser lattice of
//! pixels, interpolated between where the transports agree
//! (`docs/algorithm.md`, *The multiple scattering's pixel stride*).
//!
//! With stride S the pixels (i·S, j·S) — the lattice — are shaded in full
//! first. Every other pixel marches its own eye ray (opacity, single
//! scattering, its shading point p and weight w) and then, per light l and
//! group g, takes that light's group radiance from the lattice instead of
//! searching where the rule below allows: `w · Σ_c b_c U_c,l,g`, with
//! `U_c,l,g = E_l · T` the lattice pixel c's radiance per unit weight, `b_c`
//! the bilinear weights of the pixel between its lattice corners (corners
//! of weight 0 left out, the rest in the order (x₀, y₀), (x₁, y₀), (x₀, y₁),
//! (x₁, y₁)). The rule: the pixel's eye ray and every corner's have exactly
//! one multiple-scattering segment; every corner lies in the image; the
//! pixel's distance to p lies within one optical depth (1/κ) of the
//! corners' range of distances to theirs (else every search runs); and the
//! corners' `U_c,l,g` (R + G + B) agree, `max − min ≤ ms_tolerance · max`.
//! The (l, g) that fail it are searched (the light's lockstep search with
//! those groups' lanes only). The lattice depends on the image size only,
//! so the result is the same for every tile size and thread count.

use glam::Vec3;
use rayon::prelude::*;

use super::kernel::{
    self, shade_ms, shade_ms_blend, Kernel, MsRequest, PixelOut, MAX_LIGHTS, MS_GROUPS,
};
use super::{pixel_words, FilmLayers, SearchCounts};

/// What the other pixels interpolate from one lattice pixel.
#[derive(Clone, Copy, Debug, Default)]
struct Node {
    /// E · T per light and group (radiance per unit weight).
    unit: [[Vec3; MS_GROUPS]; MAX_LIGHTS],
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
    /// The lattice pixels' film words (`pixel_words`), `words` per node.
    film: Vec<f32>,
    words: usize,
}

impl Lattice {
    /// Shades the lattice pixels (i·stride, j·stride) of a `width × height`
    /// image, in parallel: their film words for `layers` (AOV group `ag`),
    /// what the others interpolate, and their searches' counts.
    pub(crate) fn shade(
        k: &Kernel,
        width: u32,
        height: u32,
        stride: u32,
        tolerance: f32,
        layers: &FilmLayers,
        ag: usize,
    ) -> (Self, SearchCounts) {
        let s = stride.max(1);
        let cols = (width - 1) / s + 1;
        let rows = (height - 1) / s + 1;
        let words = layers.words();
        let n = (cols * rows) as usize;
        let mut nodes = vec![Node::default(); n];
        let mut film = vec![0f32; n * words];
        // Row by row in parallel, each row's nodes and words in place; the
        // counts are integer sums (any order gives the same).
        let counts = nodes
            .par_chunks_mut(cols as usize)
            .zip(film.par_chunks_mut(cols as usize * words))
            .enumerate()
            .map(|(j, (row, row_words))| {
                let mut counts = SearchCounts::default();
                for (i, node) in row.iter_mut().enumerate() {
                    let (x, y) = (i as u32 * s, j as u32 * s);
                    let mut unit = [[Vec3::ZERO; MS_GROUPS]; MAX_LIGHTS];
                    let mut single = None;
                    let out = kernel::shade_pixel_with(k, x, y, |reqs, dir, out| {
                        for r in reqs {
                            shade_ms(k, r, dir, out, Some(&mut unit));
                        }
                        if let [r] = reqs {
                            single = Some(r.p.distance(k.camera.origin));
                        }
                    });
                    pixel_words(&out, ag, &mut row_words[i * words..(i + 1) * words]);
                    counts.add_pixel(&out);
                    *node = Node {
                        unit,
                        dist: single.unwrap_or(0.0),
                        single_segment: single.is_some(),
                    };
                }
                counts
            })
            .reduce(SearchCounts::default, |mut a, b| {
                a.merge(&b);
                a
            });
        let lattice = Lattice {
            stride: s,
            tolerance,
            width,
            height,
            cols,
            nodes,
            film,
            words,
        };
        (lattice, counts)
    }

    /// The film words of pixel (x, y) when it is a lattice pixel.
    pub(crate) fn stored(&self, x: u32, y: u32) -> Option<&[f32]> {
        let s = self.stride;
        if !(x.is_multiple_of(s) && y.is_multiple_of(s)) {
            return None;
        }
        let i = ((y / s) * self.cols + x / s) as usize;
        Some(&self.film[i * self.words..(i + 1) * self.words])
    }

    /// Pixel (x, y) off the lattice ([`Lattice::stored`] has the lattice's):
    /// marched, and each light's group transport interpolated where the
    /// rule allows (module docs), searched elsewhere.
    pub(crate) fn pixel(&self, k: &Kernel, x: u32, y: u32) -> PixelOut {
        kernel::shade_pixel_with(k, x, y, |reqs, dir, out| {
            match self.corners(k, x, y, reqs) {
                Some(c) => self.shade_interpolated(k, &reqs[0], dir, &c, out),
                None => {
                    for r in reqs {
                        shade_ms(k, r, dir, out, None);
                    }
                }
            }
        })
    }

    /// The lattice corners of pixel (x, y) with their bilinear weights, or
    /// `None` where the rule's segment, image and distance conditions fail
    /// (module docs).
    fn corners(&self, k: &Kernel, x: u32, y: u32, reqs: &[MsRequest]) -> Option<Corners> {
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
        let mut c = Corners::default();
        for (di, dj, b) in [
            (0, 0, (1.0 - fx) * (1.0 - fy)),
            (1, 0, fx * (1.0 - fy)),
            (0, 1, (1.0 - fx) * fy),
            (1, 1, fx * fy),
        ] {
            if b > 0.0 {
                c.at[c.n] = (((j0 + dj) * self.cols + i0 + di) as usize, b);
                c.n += 1;
            }
        }
        let corners = &c.at[..c.n];
        let node = |i: usize| &self.nodes[i];
        if corners.iter().any(|&(i, _)| !node(i).single_segment) {
            return None;
        }
        // The pixel sees the corners' surface: its distance to p within one
        // optical depth of theirs.
        let dist = r.p.distance(k.camera.origin);
        let slack = 1.0 / k.params.kappa;
        let (lo, hi) = corners
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &(i, _)| {
                (a.min(node(i).dist), b.max(node(i).dist))
            });
        let near = dist >= lo - slack && dist <= hi + slack;
        near.then_some(c)
    }

    /// The segment's multiple scattering with each light's agreeing groups
    /// interpolated from `c` and the others searched (module docs), into
    /// `out` as [`shade_ms`] writes it (lights in order, then groups).
    fn shade_interpolated(
        &self,
        k: &Kernel,
        r: &MsRequest,
        dir: Vec3,
        c: &Corners,
        out: &mut PixelOut,
    ) {
        let corners = &c.at[..c.n];
        shade_ms_blend(k, r, dir, out, None, |li| {
            let mut unit = [Vec3::ZERO; MS_GROUPS];
            let mut search = 0u32;
            for (g, u) in unit.iter_mut().enumerate() {
                let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
                for &(i, _) in corners {
                    let v = self.nodes[i].unit[li][g];
                    let m = v.x + v.y + v.z;
                    lo = lo.min(m);
                    hi = hi.max(m);
                }
                let agree = hi - lo <= self.tolerance * hi;
                if agree {
                    for &(i, b) in corners {
                        *u += self.nodes[i].unit[li][g] * b;
                    }
                } else {
                    search |= 1 << g;
                }
            }
            (search, unit)
        });
    }
}

/// A pixel's lattice corners: (node index, bilinear weight), `n` of them.
#[derive(Clone, Copy, Debug, Default)]
struct Corners {
    at: [(usize, f32); 4],
    n: usize,
}
