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
