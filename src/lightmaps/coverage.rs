//! The summed-area table of a light's coverage (`render.model = "finite"`):
//! the level-0 coverage `A` of its light maps integrated from the map's
//! corner, from which the finite-extent model reads the fraction of each
//! group's collector that falls on the cloud
//! ([`crate::shader::lightmap::lateral_coverage`], `docs/algorithm.md`,
//! *The finite-extent model*).

use glam::Vec3;

use super::maps::LightMaps;
use crate::shader::lightmap::{self as lm, channel};
use crate::shader::texture::Level;

/// `(width + 1) × (height + 1)` nodes `S[j][i] = Σ_{j' < j, i' < i} A[j'][i']`
/// of a light's level-0 coverage, and the light's view.
#[derive(Clone, Debug, PartialEq)]
pub struct CoverageSat {
    /// The nodes (one channel), row `j` at `[j (width + 1), (j + 1)(width + 1))`.
    pub nodes: Level<1>,
    /// The light-view transform of the maps it was built from.
    pub view: lm::LightView,
    /// [`lm::sat_cell_values`] of every cell (`width × height` of the
    /// coverage, row-major): what the kernel reads, one 16-byte entry per
    /// box corner.
    pub cells: Vec<[f32; 4]>,
}

impl CoverageSat {
    /// The table of `maps`' level 0, summed row by row in order:
    /// `S[j+1][i+1] = S[j][i+1] + (A[j][0] + … + A[j][i])`, the row sum
    /// accumulated left to right (one thread: the bits never depend on the
    /// thread count).
    pub fn build(maps: &LightMaps) -> CoverageSat {
        let l0 = &maps.pyramid().levels()[0];
        Self::from_coverage(maps.frame().view(), l0.width, l0.height, |i, j| {
            l0.at(i, j)[channel::A]
        })
    }

    /// The table of a `width × height` coverage field `a(i, j)` (column,
    /// row) seen through `view`, summed as [`CoverageSat::build`] does.
    pub fn from_coverage(
        view: lm::LightView,
        width: usize,
        height: usize,
        a: impl Fn(usize, usize) -> f32,
    ) -> CoverageSat {
        let (w, h) = (width, height);
        let mut nodes = vec![[0.0f32; 1]; (w + 1) * (h + 1)];
        for j in 0..h {
            let mut run = 0.0f32;
            for i in 0..w {
                run += a(i, j);
                nodes[(j + 1) * (w + 1) + i + 1] = [nodes[j * (w + 1) + i + 1][0] + run];
            }
        }
        let nodes = Level {
            width: w + 1,
            height: h + 1,
            texels: nodes,
        };
        let cells = (0..h)
            .flat_map(|j| (0..w).map(move |i| (i, j)))
            .map(|(i, j)| lm::sat_cell_values(&nodes, i, j))
            .collect();
        CoverageSat { nodes, view, cells }
    }

    /// The fraction of a collector (centre `c`, RMS radius `sigma`, metres)
    /// on the cloud ([`crate::shader::lightmap::lateral_coverage`]).
    #[inline]
    pub fn lateral_coverage(&self, c: Vec3, sigma: f32) -> f32 {
        let (nx, ny) = (self.nodes.width - 1, self.nodes.height - 1);
        lm::lateral_coverage_cells(&self.view, &self.cells, nx, ny, c, sigma)
    }
}
