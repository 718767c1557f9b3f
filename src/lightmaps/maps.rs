//! The light maps: build over a [`LightCaster`] and the queries the renderer
//! makes (filtered Zmin, Zmax, N at a scale σ; d, t and l(x)).

use super::caster::{CastResult, Hypertexture, LightCaster};
use super::frame::{dot3, LightFrame};
use super::mesh_caster::NormalMode;
use super::pyramid::{Level, Pyramid};
use super::sampler;
use super::texel::resolve_texel;
use crate::geometry::noise::FbmCache;
use crate::geometry::Mesh;
use crate::shader::lightmap::{self as lm, LightView, Slab};
use crate::shader::{Lane, V3};
use glam::{Vec2, Vec3};

pub use super::texel::Texel;
pub use crate::shader::lightmap::{channel, MIN_COVERAGE};

/// Light-map resolution (the build's only setting besides the Hypertexture).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LightMapSettings {
    /// Texels along light-space x (default 512; any value in
    /// `[MIN_RESOLUTION, MAX_RESOLUTION]`, power of two or not).
    pub width: usize,
    /// Texels along light-space y (default 512).
    pub height: usize,
}

impl Default for LightMapSettings {
    fn default() -> Self {
        LightMapSettings {
            width: 512,
            height: 512,
        }
    }
}

/// The cloud surface seen from the light, filtered at some scale.
///
/// When `coverage < MIN_COVERAGE` (no cloud along this light ray at this
/// scale) the sample is *empty*: `z_min = z_max = 0`, `crossings = 0`,
/// `normal = to_sun`. Callers must test [`SurfaceSample::covered`] before
/// using the depths (a point under an empty sample is lit directly).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceSample {
    /// Filtered coverage `A ∈ [0, 1]`.
    pub coverage: f32,
    /// Filtered first-entry depth `Z^λ_min / A^λ` (metres along the light).
    pub z_min: f32,
    /// Filtered last-exit depth `Z^λ_max / A^λ`.
    pub z_max: f32,
    /// `normalize(N^λ)`: unit, world space, outward (toward the sun side).
    pub normal: Vec3,
    /// Filtered mean number of surface crossings (> 2: non-convex).
    pub crossings: f32,
}

impl SurfaceSample {
    /// Whether the sample holds cloud (`coverage ≥ MIN_COVERAGE`).
    #[inline]
    pub fn covered(&self) -> bool {
        self.coverage >= MIN_COVERAGE
    }

    /// Thickness along the light, `t = z_max − z_min` (0 when empty).
    #[inline]
    pub fn thickness(&self) -> f32 {
        self.z_max - self.z_min
    }
}

/// Texel counts of a build, for reports and AOV captions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct LightMapStats {
    /// Level-0 texels with coverage 1.
    pub covered: usize,
    /// Covered texels whose ray crosses the surface more than twice (where
    /// the first-entry/last-exit assumption adds empty space as matter).
    pub non_convex: usize,
    /// Texels whose ray met the mesh but whose Hypertexture march found no
    /// ρ > ρ0 (left empty).
    pub tenuous: usize,
}

/// Light-view depth and normal maps with their MIP pyramid.
#[derive(Clone, Debug)]
pub struct LightMaps {
    frame: LightFrame,
    pyramid: Pyramid<{ channel::COUNT }>,
    crossings: Vec<u32>,
    stats: LightMapStats,
    inv_texel: f32,
    view: LightView,
}

/// Texel counts, in index order (deterministic). A texel with ≥ 2 crossings
/// but no coverage is one the Hypertexture left empty.
fn stats_of(texels: &[Texel], crossings: &[u32]) -> LightMapStats {
    let mut stats = LightMapStats::default();
    for (k, t) in texels.iter().enumerate() {
        let n = crossings.get(k).copied().unwrap_or(0);
        if t[channel::A] > 0.0 {
            stats.covered += 1;
            if n > 2 {
                stats.non_convex += 1;
            }
        } else if n >= 2 {
            stats.tenuous += 1;
        }
    }
    stats
}

impl LightMaps {
    /// Builds the maps of a closed mesh by **rasterising** it from the light
    /// (the fast path, [`super::raster`]: the paper's GPU approach, ~25×
    /// faster than one BVH ray per texel, same rule up to 1/256-texel vertex
    /// snapping). The frame is fitted to the mesh vertices. Errors for an
    /// empty mesh, non-finite vertices, out-of-range triangle indices, and
    /// everything [`LightMaps::build`] rejects.
    pub fn build_mesh(
        mesh: &Mesh,
        to_sun: Vec3,
        settings: &LightMapSettings,
        normals: NormalMode,
        hypertexture: Option<&Hypertexture<'_>>,
    ) -> crate::Result<Self> {
        if let Some(h) = hypertexture {
            h.validate()?;
        }
        let n = mesh.positions.len();
        if let Some((t, _)) = mesh
            .triangles
            .iter()
            .enumerate()
            .find(|(_, tri)| tri.iter().any(|&k| k as usize >= n))
        {
            return Err(crate::Error::arg(
                "cloud mesh",
                format!("triangle {t} indexes a vertex ≥ the {n} vertices"),
                "validate the mesh (Mesh::validate) before building light maps",
            ));
        }
        let frame = LightFrame::fit(&mesh.positions, to_sun, settings.width, settings.height)?;
        let (texels, crossings) = super::raster::rasterize(mesh, &frame, normals, hypertexture);
        Self::from_level0(frame, texels, crossings)
    }

    /// Builds Zmin, Zmax, N, A and the crossings map by casting one ray per
    /// level-0 texel along the light (rows in parallel), then the pyramid.
    ///
    /// - `caster`: the cloud surface; `enclose`: points whose extents along
    ///   the light axes bound the cloud's (its mesh vertices — tightest — or
    ///   [`super::frame::box_corners`] of its bounds), used to fit the
    ///   [`LightFrame`]; `to_sun`: direction toward the sun (any non-zero length).
    /// - Per texel: crossings with non-finite `t` are dropped, the rest sorted
    ///   by `t`. Fewer than 2 crossings → empty texel. Otherwise
    ///   `Zmin` = first crossing (or the Hypertexture depth, see
    ///   [`Hypertexture`]), `Zmax` = last crossing, `N` = the normal there,
    ///   flipped if needed to face the sun and normalised (`to_sun` if it
    ///   is zero), `A = 1`, `crossings` = their number.
    ///
    /// The result is bit-identical for any thread count (no reduction; each
    /// texel depends only on its own ray).
    pub fn build<C: LightCaster + ?Sized>(
        caster: &C,
        enclose: &[Vec3],
        to_sun: Vec3,
        settings: &LightMapSettings,
        hypertexture: Option<&Hypertexture<'_>>,
    ) -> crate::Result<Self> {
        use rayon::prelude::*;
        if let Some(h) = hypertexture {
            h.validate()?;
        }
        let frame = LightFrame::fit(enclose, to_sun, settings.width, settings.height)?;
        let (w, h) = (frame.width, frame.height);
        let mut texels = vec![[0.0f32; channel::COUNT]; w * h];
        let mut crossings = vec![0u32; w * h];
        let hyper = hypertexture.map(|m| (m, m.density.iso_bound(m.rho0)));
        texels
            .par_chunks_mut(w)
            .zip(crossings.par_chunks_mut(w))
            .enumerate()
            .for_each_init(
                || (CastResult::default(), FbmCache::default()),
                |(buf, cache), (j, (row, xrow))| {
                    for i in 0..w {
                        let origin = frame.texel_ray_origin(i, j);
                        buf.crossings.clear();
                        caster.cast(origin, frame.z_axis, buf);
                        buf.crossings.retain(|c| c.t.is_finite());
                        buf.crossings.sort_by(|a, b| a.t.total_cmp(&b.t));
                        row[i] = resolve_texel(
                            origin,
                            frame.z_axis,
                            frame.to_sun,
                            &buf.crossings,
                            hyper,
                            cache,
                        );
                        xrow[i] = buf.crossings.len() as u32;
                    }
                },
            );
        Self::from_level0(frame, texels, crossings)
    }

    /// Wraps an already-built level 0 (e.g. rasterised on a GPU, or
    /// synthetic in tests) with its frame; builds the pyramid. `crossings`
    /// may be empty (no debug map) or hold `width·height` counts.
    pub fn from_level0(
        frame: LightFrame,
        texels: Vec<Texel>,
        crossings: Vec<u32>,
    ) -> crate::Result<Self> {
        let n = frame.width * frame.height;
        if texels.len() != n || (!crossings.is_empty() && crossings.len() != n) {
            return Err(crate::Error::arg(
                "light map level 0",
                format!(
                    "{} texels and {} crossings for a {}×{} frame",
                    texels.len(),
                    crossings.len(),
                    frame.width,
                    frame.height
                ),
                "give width·height texels (and width·height crossings or none)",
            ));
        }
        let pyramid = Pyramid::from_base(Level {
            width: frame.width,
            height: frame.height,
            texels,
        })?;
        Self::from_pyramid(frame, pyramid, crossings)
    }

    /// Wraps a complete pyramid (e.g. built by a GPU) with its frame;
    /// `crossings` may be empty or hold `width·height` counts. Errors when
    /// the base level is not the frame's size.
    pub fn from_pyramid(
        frame: LightFrame,
        pyramid: Pyramid<{ channel::COUNT }>,
        crossings: Vec<u32>,
    ) -> crate::Result<Self> {
        let base = pyramid.level(0);
        let n = frame.width * frame.height;
        if base.width != frame.width
            || base.height != frame.height
            || (!crossings.is_empty() && crossings.len() != n)
        {
            return Err(crate::Error::arg(
                "light map pyramid",
                format!(
                    "a {}×{} base and {} crossings for a {}×{} frame",
                    base.width,
                    base.height,
                    crossings.len(),
                    frame.width,
                    frame.height
                ),
                "give the frame's size (and width·height crossings or none)",
            ));
        }
        let stats = stats_of(&base.texels, &crossings);
        Ok(LightMaps {
            inv_texel: frame.inv_texel(),
            view: frame.view(),
            frame,
            pyramid,
            crossings,
            stats,
        })
    }

    /// The light camera.
    #[inline]
    pub fn frame(&self) -> &LightFrame {
        &self.frame
    }

    /// The premultiplied pyramid (level 0 = the raw maps).
    #[inline]
    pub fn pyramid(&self) -> &Pyramid<{ channel::COUNT }> {
        &self.pyramid
    }

    /// Level-0 crossings-count debug map, row-major (`width·height`, or empty
    /// if built with [`LightMaps::from_level0`] without one). 0: the ray
    /// misses; 2: convex; 4, 6, …: the ray leaves and re-enters the cloud, and
    /// the gaps are counted as matter (paper figure 12a; see docs/lightmaps.md).
    #[inline]
    pub fn crossings(&self) -> &[u32] {
        &self.crossings
    }

    /// Texel counts of the build.
    #[inline]
    pub fn stats(&self) -> LightMapStats {
        self.stats
    }

    /// Level of detail for a footprint `sigma` (metres):
    /// `min(log2(max(σ / texel, 1)), levels − 1)`.
    #[inline]
    pub fn lod(&self, sigma: f32) -> f32 {
        sampler::lod(sigma, self.inv_texel, self.pyramid.len())
    }

    /// Resolves a filtered texel into a [`SurfaceSample`]:
    /// `z = (A·Z)/A`, `N = (A·N)·inversesqrt(|A·N|²)` (the division by A
    /// cancels in the normalisation), empty when `A < MIN_COVERAGE`;
    /// `normal = to_sun` also when `|A·N|² ≤ (10⁻⁶·A)²` (normals that cancel).
    #[inline]
    pub fn resolve(&self, t: &Texel) -> SurfaceSample {
        let r = lm::resolve(t, self.frame.to_sun);
        SurfaceSample {
            coverage: r.coverage,
            z_min: r.z_min,
            z_max: r.z_max,
            normal: r.normal.vec3(),
            crossings: r.crossings,
        }
    }

    /// The surface at texture coordinate `uv` and level of detail `lambda`
    /// (trilinear fetch, then [`LightMaps::resolve`]).
    #[inline]
    pub fn sample_uv(&self, uv: Vec2, lambda: f32) -> SurfaceSample {
        let t = sampler::trilinear(&self.pyramid, uv, lambda);
        self.resolve(&t)
    }

    /// The surface filtered at footprint `sigma` (metres) on the light ray
    /// through world point `p`.
    #[inline]
    pub fn surface(&self, p: Vec3, sigma: f32) -> SurfaceSample {
        let l = self.frame.to_light(p);
        self.sample_uv(self.frame.uv(l), self.lod(sigma))
    }

    /// `d` along the light: depth of world point `p` below the surface
    /// filtered at `sigma`, `z(p) − Zmin^σ` (negative above the surface,
    /// toward the sun), with the filtered sample; `None` when no cloud lies
    /// on `p`'s light ray at that scale. See [`along_light_to_normal`] for
    /// the tangent-slab depth.
    #[inline]
    pub fn depth_below_surface(&self, p: Vec3, sigma: f32) -> Option<(f32, SurfaceSample)> {
        let l = self.frame.to_light(p);
        let s = self.sample_uv(self.frame.uv(l), self.lod(sigma));
        s.covered().then_some((l.z - s.z_min, s))
    }

    /// `l(x)` for single scattering (paper eq. 1): distance from world point
    /// `p` to the lit surface toward the sun, `max(0, z(p) − Zmin)` read
    /// bilinearly at level 0; 0 when no cloud lies on the light ray.
    /// Non-convex shapes count the gaps as matter (figure 12a).
    ///
    /// Only the two channels it needs (`A·Zmin` and `A`) are filtered: the
    /// bilinear rule is per channel ([`sampler::bilinear`]: the same taps
    /// and `lerp`s) and the test and division are [`LightMaps::resolve`]'s,
    /// so the value is the full fetch-and-resolve's bit for bit (tested)
    /// without the other six channels, the normal's square root and the
    /// three other divisions (the eye-ray march calls it once per step).
    #[inline]
    pub fn sun_distance(&self, p: Vec3) -> f32 {
        let l = self.frame.to_light(p);
        let uv = self.frame.uv(l);
        let level = self.pyramid.level(0);
        let (i0, i1, fx) = sampler::axis_taps(uv.x, level.width);
        let (j0, j1, fy) = sampler::axis_taps(uv.y, level.height);
        let w = level.width;
        let (t00, t01) = (&level.texels[j0 * w + i0], &level.texels[j0 * w + i1]);
        let (t10, t11) = (&level.texels[j1 * w + i0], &level.texels[j1 * w + i1]);
        let filter = |c: usize| {
            let top = sampler::lerp(t00[c], t01[c], fx);
            let bot = sampler::lerp(t10[c], t11[c], fx);
            sampler::lerp(top, bot, fy)
        };
        let a = filter(channel::A);
        // `resolve`'s emptiness test (NaN or below MIN_COVERAGE: empty).
        if a.is_nan() || a < MIN_COVERAGE {
            return 0.0;
        }
        (l.z - filter(channel::AZ_MIN) / a).max(0.0)
    }

    /// World position of the filtered surface point on the light ray through
    /// `p`: `p` moved along the light to depth `sample.z_min` (the point
    /// c′ of the paper's figure 9, where the tangent slab touches).
    #[inline]
    pub fn surface_point(&self, p: Vec3, sample: &SurfaceSample) -> Vec3 {
        let l = self.frame.to_light(p);
        self.frame.to_world(Vec3::new(l.x, l.y, sample.z_min))
    }
}

/// The slab tangent to the surface filtered at σ where the light ray through
/// a point (the collector c of paper §6.1) meets it: the frame in which the
/// canonical function's `d` and `t` are measured (figure 7a).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TangentSlab {
    /// c′: the filtered surface point on the light ray (the lit face).
    pub point: Vec3,
    /// Unit outward normal of the lit face (the filtered N).
    pub normal: Vec3,
    /// `μ_L = N·to_sun`, clamped to `[0, 1]`.
    pub mu_l: f32,
    /// Thickness along the normal, `t_N = (Zmax − Zmin)·μ_L`.
    pub thickness: f32,
}

impl TangentSlab {
    /// Depth of world point `p` below the lit face along the normal,
    /// `d_N = (c′ − p)·N` (negative above the face). For `p` on the light
    /// ray of c′ this is `d_L·μ_L`.
    #[inline]
    pub fn depth(&self, p: Vec3) -> f32 {
        dot3(self.point - p, self.normal)
    }
}

impl LightMaps {
    /// The tangent slab at the light ray through `c`, surface filtered at
    /// `sigma`; `None` where no cloud lies on that ray at that scale (the
    /// 1-lane instance of [`LightMaps::tangent_slabs`]).
    #[inline(always)]
    pub fn tangent_slab(&self, c: Vec3, sigma: f32) -> Option<TangentSlab> {
        let s = self.tangent_slabs(V3::from(c), sigma, 1);
        (s.covered != 0).then(|| TangentSlab {
            point: s.point.vec3(),
            normal: s.normal.vec3(),
            mu_l: s.mu_l,
            thickness: s.thickness,
        })
    }

    /// The tangent slabs of the collectors `c` (one per lane) at the scales
    /// `sigma`, for the lanes set in `active`
    /// ([`crate::shader::lightmap::tangent_slab`] on these maps).
    #[inline(always)]
    pub fn tangent_slabs<L: Lane>(&self, c: V3<L>, sigma: L, active: u32) -> Slab<L> {
        lm::tangent_slab(&self.view, self.pyramid.levels(), c, sigma, active)
    }
}

/// Cosine between the tangent-slab normal and the sun, `μ_L = N·to_sun`.
#[inline]
pub fn mu_light(normal: Vec3, to_sun: Vec3) -> f32 {
    dot3(normal, to_sun)
}

/// A length measured along the light (depth `d` below the lit face, or
/// thickness `t`) converted to the tangent slab's normal: `len · μ_L`, with
/// `μ_L = N·to_sun` clamped to `[0, 1]`.
///
/// Derivation: the slab's lit face is the plane through the surface point c′
/// with unit normal N. A point `p = c′ + d_L·z_axis` (d_L along the light)
/// lies at `d_N = (c′ − p)·N = −d_L (z_axis·N) = d_L μ_L` below that plane;
/// a light ray crossing a slab of normal thickness `t_N` travels
/// `t_L = t_N / μ_L` inside it.
#[inline]
pub fn along_light_to_normal(len_along_light: f32, mu_l: f32) -> f32 {
    lm::along_light_to_normal(len_along_light, mu_l)
}

/// The inverse of [`along_light_to_normal`]: `len_N / μ_L`, with `μ_L`
/// clamped to `[MIN_MU, 1]` so grazing light gives a large finite length.
#[inline]
#[allow(clippy::manual_clamp)] // max/min map a NaN μ to MIN_MU; f32::clamp would return NaN
pub fn normal_to_along_light(len_along_normal: f32, mu_l: f32) -> f32 {
    len_along_normal / mu_l.max(MIN_MU).min(1.0)
}

/// Smallest `μ_L` used by [`normal_to_along_light`].
pub const MIN_MU: f32 = 1e-6;
