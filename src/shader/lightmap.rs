//! The light-map queries of the per-pixel kernel, written once over
//! [`Lane`]: the light-view transform, the texel layout and its resolve into
//! a surface sample, and the tangent slab of the collector search (paper
//! §6.1, figure 9, step 2). The scalar `LightMaps::tangent_slab` is the
//! 1-lane instance, the lockstep search's 8-lane query the 8-lane one.

use super::lane::{Lane, Mask};
use super::texture::{lod, trilinear, Level};
use super::vec3::V3;
use glam::Vec3;

/// Channel layout of a light-map texel: two RGBA32F textures side by side.
///
/// Texture 0 = `(A·Zmin, A·Zmax, A·crossings, A)`,
/// texture 1 = `(A·Nx, A·Ny, A·Nz, A)`. `A` is the coverage (1 where the
/// light ray meets the cloud, 0 elsewhere at level 0). Depths are metres
/// along the light from the near plane; `N` is the unit outward world-space
/// normal at the Zmin point; `crossings` is the number of surface crossings
/// of the texel's ray (2 for a convex shape).
pub mod channel {
    /// `A·Zmin`.
    pub const AZ_MIN: usize = 0;
    /// `A·Zmax`.
    pub const AZ_MAX: usize = 1;
    /// `A·crossings`.
    pub const A_CROSSINGS: usize = 2;
    /// `A` (texture 0 alpha).
    pub const A: usize = 3;
    /// `A·Nx`.
    pub const AN_X: usize = 4;
    /// `A·Ny`.
    pub const AN_Y: usize = 5;
    /// `A·Nz`.
    pub const AN_Z: usize = 6;
    /// `A` again (texture 1 alpha; equal to channel 3 at every level).
    pub const A_N: usize = 7;
    /// Channels per texel.
    pub const COUNT: usize = 8;
}

/// Filtered coverage below which a sample counts as "no cloud"
/// (`2⁻¹⁶`, far above f32 denormals, which GPUs may flush to zero).
pub const MIN_COVERAGE: f32 = 1.0 / 65536.0;

/// The uniforms of one light's maps: the orthographic light camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightView {
    /// World position of light-space `(0, 0, 0)`.
    pub origin: Vec3,
    /// Map columns (light-space x).
    pub x_axis: Vec3,
    /// Map rows (light-space y).
    pub y_axis: Vec3,
    /// Propagation direction (depth axis), `−to_sun`.
    pub z_axis: Vec3,
    /// Unit vector toward the light.
    pub to_sun: Vec3,
    /// `1 / (width · texel)`.
    pub inv_extent_x: f32,
    /// `1 / (height · texel)`.
    pub inv_extent_y: f32,
    /// `1 / texel` (level 0).
    pub inv_texel: f32,
}

impl LightView {
    /// World point → light space `(x, y, depth)`: `q = p − origin`,
    /// `(dot(q, X), dot(q, Y), dot(q, Z))`.
    #[inline(always)]
    pub fn to_light<L: Lane>(&self, p: V3<L>) -> V3<L> {
        let q = p - V3::splat(self.origin);
        V3::new(
            q.dot(V3::splat(self.x_axis)),
            q.dot(V3::splat(self.y_axis)),
            q.dot(V3::splat(self.z_axis)),
        )
    }

    /// Light space → world point: `((origin + X·x) + Y·y) + Z·z`.
    #[inline(always)]
    pub fn to_world<L: Lane>(&self, l: V3<L>) -> V3<L> {
        V3::splat(self.origin)
            + V3::splat(self.x_axis) * l.x
            + V3::splat(self.y_axis) * l.y
            + V3::splat(self.z_axis) * l.z
    }

    /// Normalised texture coordinates `(x / extent_x, y / extent_y)`.
    #[inline(always)]
    pub fn uv<L: Lane>(&self, l: V3<L>) -> (L, L) {
        (l.x * self.inv_extent_x, l.y * self.inv_extent_y)
    }
}

/// A filtered texel resolved into the surface it describes.
#[derive(Clone, Copy, Debug)]
pub struct Surface<L: Lane> {
    /// Filtered coverage `A` (`max(A, 0)` when empty).
    pub coverage: L,
    /// `A·Zmin / A` (0 when empty).
    pub z_min: L,
    /// `A·Zmax / A` (0 when empty).
    pub z_max: L,
    /// Unit outward normal (`to_sun` when empty or when the normals cancel).
    pub normal: V3<L>,
    /// `A·crossings / A` (0 when empty).
    pub crossings: L,
    /// `A ≥ MIN_COVERAGE` (false for NaN).
    pub covered: L::M,
}

/// Resolves a filtered texel: `z = (A·Z)/A`, `N = (A·N)·(1/sqrt(|A·N|²))`
/// (the division by A cancels in the normalisation), empty when
/// `A < MIN_COVERAGE` or NaN; `N = to_sun` also when `|A·N|² ≤ (10⁻⁶·A)²`.
#[inline(always)]
pub fn resolve<L: Lane>(t: &[L; channel::COUNT], to_sun: Vec3) -> Surface<L> {
    let zero = L::splat(0.0);
    let a = t[channel::A];
    let covered = a.ge(L::splat(MIN_COVERAGE));
    let n = V3::new(t[channel::AN_X], t[channel::AN_Y], t[channel::AN_Z]);
    let len2 = n.dot(n);
    let floor = a * 1e-6;
    let keep = len2.gt(floor * floor);
    let sun = V3::splat(to_sun);
    let normal = V3::select(keep, n * (L::splat(1.0) / len2.sqrt()), sun);
    Surface {
        coverage: L::select(covered, a, a.max(zero)),
        z_min: L::select(covered, t[channel::AZ_MIN] / a, zero),
        z_max: L::select(covered, t[channel::AZ_MAX] / a, zero),
        normal: V3::select(covered, normal, sun),
        crossings: L::select(covered, t[channel::A_CROSSINGS] / a, zero),
        covered,
    }
}

/// A length along the light converted to the slab normal, `len · clamp(μ_L, 0, 1)`
/// (max then min: a NaN μ gives 0).
#[inline(always)]
pub fn along_light_to_normal<L: Lane>(len_along_light: L, mu_l: L) -> L {
    len_along_light * mu_l.max(L::splat(0.0)).min(L::splat(1.0))
}

/// The tangent slab at the light ray through a collector c (lanes).
#[derive(Clone, Copy, Debug, Default)]
pub struct Slab<L: Lane> {
    /// c′: the filtered surface point on the light ray (the lit face).
    pub point: V3<L>,
    /// Unit outward normal of the lit face.
    pub normal: V3<L>,
    /// `μ_L = clamp(N·to_sun, 0, 1)`.
    pub mu_l: L,
    /// `t_N = (Zmax − Zmin)·μ_L`.
    pub thickness: L,
    /// Bit `l`: lane `l` was active and its sample covered (the others'
    /// fields are meaningless).
    pub covered: u32,
}

/// The tangent slab of figure 9, step 2, for the lanes set in `active`:
/// the light ray through `c`, the surface filtered at `sigma` (trilinear
/// fetch at `lod(σ)`, [`resolve`]), c′ = the point at depth Zmin on that
/// ray, N, `μ_L = clamp(N·to_sun, 0, 1)`, `t_N = (Zmax − Zmin)·μ_L`.
#[inline(always)]
pub fn tangent_slab<L: Lane>(
    view: &LightView,
    levels: &[Level<{ channel::COUNT }>],
    c: V3<L>,
    sigma: L,
    active: u32,
) -> Slab<L> {
    let l = view.to_light(c);
    let (u, v) = view.uv(l);
    let lambda = lod(sigma, view.inv_texel, levels.len());
    let t = trilinear(levels, u, v, lambda, active);
    let s = resolve(&t, view.to_sun);
    let mu_l = super::math::clamp(
        s.normal.dot(V3::splat(view.to_sun)),
        L::splat(0.0),
        L::splat(1.0),
    );
    Slab {
        point: view.to_world(V3::new(l.x, l.y, s.z_min)),
        normal: s.normal,
        mu_l,
        thickness: along_light_to_normal(s.z_max - s.z_min, mu_l),
        covered: s.covered.bits() & active,
    }
}

/// The boxes whose mixture stands for a Gaussian along one axis in
/// [`lateral_coverage`]: (half-width in units of the standard deviation s,
/// weight), dyadic so that every parser reads them exactly: half-widths
/// 50/64, 95/64, 157/64, weights 4/16, 7/16, 5/16. Their half-plane
/// response is Φ(x/s) within 0.73 % everywhere
/// (`tests/lightmaps_coverage.rs`).
pub const COVERAGE_BOXES: [(f32, f32); 3] =
    [(0.78125, 0.25), (1.484375, 0.4375), (2.453125, 0.3125)];

/// The cell of a coordinate clamped to `[0, n]` (n ≥ 1 cells): `(i, x − i)`
/// with `i = min(floor(x), n − 1)`.
#[inline(always)]
fn sat_cell(x: f32, n: usize) -> (usize, f32) {
    let i = (super::math::floor_small(x) as usize).min(n - 1);
    (i, x - i as f32)
}

/// The integral of the coverage over `[x0, x1] × [y0, y1]` (texel units,
/// inside the map) from the summed-area table `sat`, with the bilinear
/// interpolant of the nodes `S(x, y) = S_ij + fx·R_ij + fy·C_ij + fx·fy·A_ij`
/// (`R_ij = S_{i+1,j} − S_ij`, `C_ij = S_{i,j+1} − S_ij`, `A_ij` the texel)
/// regrouped so that every difference of node values is taken first (exact
/// for integer nodes) and only small terms are rounded:
///
/// ```text
/// whole = (S(i1,j1) - S(i0,j1)) - (S(i1,j0) - S(i0,j0));
/// dr_k  = R(i_k,j1) - R(i_k,j0);   dc_m = C(i1,j_m) - C(i0,j_m);
/// mass  = whole + ((fx1*dr1 - fx0*dr0) + (fy1*dc1 - fy0*dc0))
///       + (((fx1*fy1)*A(i1,j1) - (fx0*fy1)*A(i0,j1)) - ((fx1*fy0)*A(i1,j0) - (fx0*fy0)*A(i0,j0)))
/// ```
///
/// (R, C, A themselves are node differences in the order written above,
/// A = (S_{i+1,j+1} − S_{i,j+1}) − (S_{i+1,j} − S_ij)).
#[inline(always)]
pub fn sat_box(sat: &Level<1>, x0: f32, x1: f32, y0: f32, y1: f32) -> f32 {
    let (nx, ny) = (sat.width - 1, sat.height - 1);
    let (i0, fx0) = sat_cell(x0, nx);
    let (i1, fx1) = sat_cell(x1, nx);
    let (j0, fy0) = sat_cell(y0, ny);
    let (j1, fy1) = sat_cell(y1, ny);
    let q = |i: usize, j: usize| sat_cell_values(sat, i, j);
    box_mass(
        [&q(i0, j0), &q(i1, j0), &q(i0, j1), &q(i1, j1)],
        (fx0, fx1),
        (fy0, fy1),
    )
}

/// [`sat_box`]'s sum from the [`sat_cell_values`] `[S, R, C, A]` of its
/// four corner cells `[(i0, j0), (i1, j0), (i0, j1), (i1, j1)]` and the
/// corners' fractions `(fx0, fx1)`, `(fy0, fy1)`, in the order of the
/// formula above.
#[inline(always)]
fn box_mass(q: [&[f32; 4]; 4], (fx0, fx1): (f32, f32), (fy0, fy1): (f32, f32)) -> f32 {
    let [q00, q10, q01, q11] = q;
    let whole = (q11[0] - q01[0]) - (q10[0] - q00[0]);
    let dr1 = q11[1] - q10[1];
    let dr0 = q01[1] - q00[1];
    let dc1 = q11[2] - q01[2];
    let dc0 = q10[2] - q00[2];
    let edges = (fx1 * dr1 - fx0 * dr0) + (fy1 * dc1 - fy0 * dc0);
    let corners = ((fx1 * fy1) * q11[3] - (fx0 * fy1) * q01[3])
        - ((fx1 * fy0) * q10[3] - (fx0 * fy0) * q00[3]);
    whole + edges + corners
}

/// The four values [`sat_box`] reads at a node `(i, j)` of a summed-area
/// table, for one cell: `[S_ij, R_ij, C_ij, A_ij]` with `R_ij = S_{i+1,j} −
/// S_ij`, `C_ij = S_{i,j+1} − S_ij` and `A_ij = (S_{i+1,j+1} − S_{i,j+1}) −
/// (S_{i+1,j} − S_ij)`, the same f32 operations in the same order. A table of
/// these (one per cell, 16 bytes) lets [`lateral_coverage_cells`] read one
/// cache line per box corner instead of two rows of nodes.
#[inline]
pub fn sat_cell_values(sat: &Level<1>, i: usize, j: usize) -> [f32; 4] {
    let s = |i: usize, j: usize| sat.at(i, j)[0];
    [
        s(i, j),
        s(i + 1, j) - s(i, j),
        s(i, j + 1) - s(i, j),
        (s(i + 1, j + 1) - s(i, j + 1)) - (s(i + 1, j) - s(i, j)),
    ]
}

/// [`lateral_coverage`] from the table of [`sat_cell_values`] of every cell
/// (`nx × ny` cells, row-major, `nx + 1` and `ny + 1` the node counts): the
/// same arithmetic in the same order, hence the same bits
/// (`tests/lightmaps_coverage.rs`); the cells of the six box edges along
/// each axis are found once instead of once per box.
#[inline]
pub fn lateral_coverage_cells(
    view: &LightView,
    cells: &[[f32; 4]],
    nx: usize,
    ny: usize,
    c: Vec3,
    sigma: f32,
) -> f32 {
    debug_assert_eq!(cells.len(), nx * ny);
    let l = view.to_light(V3::from(c));
    let (x, y) = (l.x * view.inv_texel, l.y * view.inv_texel);
    let s = (sigma * std::f32::consts::FRAC_1_SQRT_2) * view.inv_texel;
    let (fnx, fny) = (nx as f32, ny as f32);
    let cl = |v: f32, n: f32| super::math::clamp(v, 0.0, n);
    // per box k along an axis: its half-width and its two edges' cells
    let box_edges = |centre: f32, n: f32, cells_n: usize| {
        COVERAGE_BOXES.map(|(k, _)| {
            let b = k * s;
            let (lo, hi) = (cl(centre - b, n), cl(centre + b, n));
            (b, sat_cell(lo, cells_n), sat_cell(hi, cells_n))
        })
    };
    let xs = box_edges(x, fnx, nx);
    let ys = box_edges(y, fny, ny);
    let at = |i: usize, j: usize| -> &[f32; 4] { &cells[j * nx + i] };
    let mut sum = 0.0f32;
    for (m, &(_, wm)) in COVERAGE_BOXES.iter().enumerate() {
        let (by, (j0, fy0), (j1, fy1)) = ys[m];
        for (kx, &(_, wk)) in COVERAGE_BOXES.iter().enumerate() {
            let (bx, (i0, fx0), (i1, fx1)) = xs[kx];
            let area = (2.0 * bx) * (2.0 * by);
            if area > 0.0 {
                let q = [at(i0, j0), at(i1, j0), at(i0, j1), at(i1, j1)];
                sum += (wk * wm) * (box_mass(q, (fx0, fx1), (fy0, fy1)) / area);
            }
        }
    }
    if sum > 0.0 {
        sum.min(1.0)
    } else {
        0.0
    }
}

/// The fraction of a collector's entry points that fall on the cloud
/// (`render.model = "finite"`, `docs/algorithm.md`, *The finite-extent
/// model*): the level-0 coverage `A` of the light maps (zero outside the
/// map) averaged over an isotropic Gaussian of per-axis standard deviation
/// `s = σ/√2` around `c` (σ the collector's RMS radius, metres). The
/// Gaussian is the product of the mixture [`COVERAGE_BOXES`] along each map
/// axis: 9 rectangles, each integrated exactly by [`sat_box`] from the
/// summed-area table `sat` of `A` (`(width + 1) × (height + 1)` nodes,
/// `S[j][i] = Σ_{j' < j, i' < i} A`):
///
/// ```text
/// x = to_light(c).x * inv_texel;  y = to_light(c).y * inv_texel;  s = (sigma * FRAC_1_SQRT_2) * inv_texel;
/// sum = 0;
/// for (km, wm) in BOXES { by = km * s; y0 = clamp(y - by, 0, n_y); y1 = clamp(y + by, 0, n_y);     // rows
///   for (kk, wk) in BOXES { bx = kk * s; x0 = clamp(x - bx, 0, n_x); x1 = clamp(x + bx, 0, n_x);   // columns
///     area = (2 bx) * (2 by);
///     if area > 0 { sum += (wk * wm) * (sat_box(x0, x1, y0, y1) / area) } } }
/// return sum > 0 ? min(sum, 1) : 0;                                           // NaN → 0
/// ```
///
/// With a 0/1 coverage the node values are integers below 2²⁴ (maps up to
/// 4096²), so the node differences are exact in f32 and only the
/// fractional terms round.
#[inline]
pub fn lateral_coverage(view: &LightView, sat: &Level<1>, c: Vec3, sigma: f32) -> f32 {
    let l = view.to_light(V3::from(c));
    let (x, y) = (l.x * view.inv_texel, l.y * view.inv_texel);
    let s = (sigma * std::f32::consts::FRAC_1_SQRT_2) * view.inv_texel;
    let (nx, ny) = ((sat.width - 1) as f32, (sat.height - 1) as f32);
    let cl = |v: f32, n: f32| super::math::clamp(v, 0.0, n);
    let mut sum = 0.0f32;
    for (km, wm) in COVERAGE_BOXES {
        let by = km * s;
        let (y0, y1) = (cl(y - by, ny), cl(y + by, ny));
        for (kk, wk) in COVERAGE_BOXES {
            let bx = kk * s;
            let (x0, x1) = (cl(x - bx, nx), cl(x + bx, nx));
            let area = (2.0 * bx) * (2.0 * by);
            if area > 0.0 {
                sum += (wk * wm) * (sat_box(sat, x0, x1, y0, y1) / area);
            }
        }
    }
    if sum > 0.0 {
        sum.min(1.0)
    } else {
        0.0
    }
}
