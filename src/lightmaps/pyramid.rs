//! Premultiplied-alpha MIP pyramids built in software, with one reduction
//! rule that a GPU compute shader can reproduce bit for bit.
//!
//! # Storage
//! A [`Pyramid`] holds `C` f32 channels per texel, row-major, row 0 first
//! (row `j` is light-space `y` in `[j, j+1)` texels, column `i` is `x`).
//! The light maps use `C = 8`, laid out exactly as two RGBA32F textures
//! (see [`super::channel`]); every channel is premultiplied by the coverage
//! `A`, so an empty texel is all zeros and never pulls a filtered depth toward
//! 0: the filtered value is `(A·Z)/A`.
//!
//! # Level sizes (any size, power of two or not)
//! Level 0 is `w × h`. Level `l + 1` has `max(1, floor(w_l / 2)) ×
//! max(1, floor(h_l / 2))` texels — the size rule of OpenGL, Vulkan and
//! Direct3D, so a GPU texture allocated with the same base size has the same
//! level count, `1 + floor(log2(max(w, h)))`.
//!
//! # Reduction rule (level l → l + 1), per axis
//! Coarse index `j` gathers the fine indices
//! - `{2j, 2j+1}` normally;
//! - `{2j, 2j+1, 2j+2}` when `j` is the last coarse index and the fine size
//!   is odd and > 1 (the leftover last row/column is *folded* into the last
//!   coarse texel, so every fine texel contributes to exactly one coarse one);
//! - `{0}` when the fine size is 1 (the axis is already collapsed).
//!
//! The coarse texel is the box average over the product of the two index
//! sets (`nx·ny ∈ {1, 2, 3, 4, 6, 9}` texels), computed per channel in f32 as
//!
//! ```text
//! acc = T[y0][x0];                       // first texel of the set
//! for (y, x) in row-major order, skipping the first: acc = acc + T[y][x];
//! out = acc * W[nx*ny];                  // one multiply by a constant
//! ```
//!
//! with `W[n]` the f32 nearest to `1/n` (`1.0, 0.5, 0x3EAAAAAB, 0.25,
//! 0x3E2AAAAB, 0x3DE38E39` for n = 1, 2, 3, 4, 6, 9). Only IEEE-754 binary32
//! additions and one multiplication are used, in a fixed order, so a shader
//! that writes the same expression (GLSL `precise`, no FMA contraction is
//! possible here anyway) reproduces these levels bit for bit.
//!
//! For power-of-two sizes every coarse texel is the exact box average of the
//! `2^l × 2^l` level-0 texels under it and its centre is registered with the
//! level-0 texel grid. For other sizes the folded texels cover 3 fine texels
//! while being sampled as one, so a coarse level is misregistered by at most
//! one fine texel at the far edge and the folded texels weigh less in the
//! levels above; use power-of-two sizes when exact box filtering matters.

/// The constant weights `W[n]` of the reduction rule, indexed by the number
/// of fine texels `n` (only n = 1, 2, 3, 4, 6, 9 occur).
#[inline]
pub fn box_weight(n: usize) -> f32 {
    match n {
        1 => 1.0,
        2 => 0.5,
        3 => 1.0 / 3.0,
        4 => 0.25,
        6 => 1.0 / 6.0,
        // 9 is the only remaining case the rule produces (3 × 3 corner).
        _ => 1.0 / 9.0,
    }
}

/// Fine index range `[start, start + count)` gathered by coarse index `j`
/// along an axis whose fine size is `fine` (the rule in the module docs).
#[inline]
pub fn footprint(j: usize, fine: usize) -> (usize, usize) {
    if fine <= 1 {
        return (0, 1);
    }
    let coarse = fine / 2;
    if j + 1 == coarse && fine % 2 == 1 {
        (2 * j, 3)
    } else {
        (2 * j, 2)
    }
}

/// Size of the next-coarser level along one axis: `max(1, floor(n / 2))`.
#[inline]
pub fn next_size(n: usize) -> usize {
    (n / 2).max(1)
}

/// Number of MIP levels for a base of `w × h`: `1 + floor(log2(max(w, h)))`.
pub fn level_count(w: usize, h: usize) -> usize {
    let m = w.max(h).max(1);
    (usize::BITS - m.leading_zeros()) as usize
}

pub use crate::shader::texture::Level;

/// A MIP pyramid of premultiplied texels; level 0 is the finest.
#[derive(Clone, Debug, PartialEq)]
pub struct Pyramid<const C: usize> {
    levels: Vec<Level<C>>,
}

impl<const C: usize> Pyramid<C> {
    /// Builds every level above `base` with the reduction rule of the module
    /// docs (rows of each level in parallel; the result does not depend on
    /// the thread count). Returns an error if `base.texels.len()` is not
    /// `width * height` or a size is 0.
    pub fn from_base(base: Level<C>) -> crate::Result<Self> {
        if base.width == 0 || base.height == 0 || base.texels.len() != base.width * base.height {
            return Err(crate::Error::arg(
                "pyramid base level",
                format!(
                    "{} texels for a {}×{} level",
                    base.texels.len(),
                    base.width,
                    base.height
                ),
                "give width*height texels, width and height ≥ 1",
            ));
        }
        let n = level_count(base.width, base.height);
        let mut levels = Vec::with_capacity(n);
        levels.push(base);
        for _ in 1..n {
            // `levels` is non-empty: the base was pushed above.
            let next = reduce(&levels[levels.len() - 1]);
            levels.push(next);
        }
        Ok(Pyramid { levels })
    }

    /// A pyramid from all its levels, built elsewhere (e.g. by a GPU's MIP
    /// passes): checks that there are [`level_count`] levels whose sizes
    /// follow [`next_size`] and whose texel counts match them.
    pub fn from_levels(levels: Vec<Level<C>>) -> crate::Result<Self> {
        let bad = |why: String| {
            crate::Error::arg(
                "pyramid levels",
                why,
                "give every level, finest first, with the sizes of the module docs",
            )
        };
        let Some(base) = levels.first() else {
            return Err(bad("no level".to_string()));
        };
        let n = level_count(base.width, base.height);
        if base.width == 0 || base.height == 0 || levels.len() != n {
            return Err(bad(format!(
                "{} levels over a {}×{} base, which has {n}",
                levels.len(),
                base.width,
                base.height
            )));
        }
        let (mut w, mut h) = (base.width, base.height);
        for (l, lv) in levels.iter().enumerate() {
            if lv.width != w || lv.height != h || lv.texels.len() != w * h {
                return Err(bad(format!(
                    "level {l} is {}×{} with {} texels, the rule gives {w}×{h}",
                    lv.width,
                    lv.height,
                    lv.texels.len()
                )));
            }
            w = next_size(w);
            h = next_size(h);
        }
        Ok(Pyramid { levels })
    }

    /// Number of levels (≥ 1); the last one is 1×1 along its longer axis.
    #[inline]
    pub fn len(&self) -> usize {
        self.levels.len()
    }

    /// Always false: a pyramid has at least its base level.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Level `l` (0 = finest); `l` must be `< len()`.
    #[inline]
    pub fn level(&self, l: usize) -> &Level<C> {
        &self.levels[l]
    }

    /// All levels, finest first.
    #[inline]
    pub fn levels(&self) -> &[Level<C>] {
        &self.levels
    }
}

/// One reduction step (level l → l + 1) with the rule of the module docs.
pub fn reduce<const C: usize>(fine: &Level<C>) -> Level<C> {
    use rayon::prelude::*;
    let w = next_size(fine.width);
    let h = next_size(fine.height);
    let mut texels = vec![[0.0f32; C]; w * h];
    texels.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        let (y0, ny) = footprint(j, fine.height);
        for (i, out) in row.iter_mut().enumerate() {
            let (x0, nx) = footprint(i, fine.width);
            let mut acc = *fine.at(x0, y0);
            for y in y0..y0 + ny {
                for x in x0..x0 + nx {
                    if y == y0 && x == x0 {
                        continue;
                    }
                    let t = fine.at(x, y);
                    for c in 0..C {
                        acc[c] += t[c];
                    }
                }
            }
            let wgt = box_weight(nx * ny);
            for c in 0..C {
                out[c] = acc[c] * wgt;
            }
        }
    });
    Level {
        width: w,
        height: h,
        texels,
    }
}
