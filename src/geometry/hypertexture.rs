//! The hypertexture density ρ(p) = S(D(p) + noise(p)) of paper §8: a
//! procedural layer of depth h under the mesh surface over a homogeneous core.
//!
//! Precisely (all f32, D in metres from [`DistanceField::sample`]):
//!
//! ```text
//! s    = D(p) / h                               depth fraction: 0 on the surface, 1 at the core
//! ρ(p) = 0                                      if s ≤ 0   (outside the mesh)
//! ρ(p) = 1                                      if s ≥ 1   (homogeneous core; no noise evaluated)
//! n    = fbm((p − wind·time) · frequency, octaves)   ∈ [−1, 1], see `noise` module
//! u    = s − ½ + a · (1 − s) · n                dimensionless; a = amplitude
//! ρ(p) = clamp((L(k u) − L(−k/2)) / (L(k/2) − L(−k/2)), 0, 1),   L(x) = 1/(1 + e^(−x)),  k = sharpness
//! ```
//!
//! Why this form: the paper gives only `S(D + noise)`. Measuring D in units of
//! the layer depth makes the parameters independent of the cloud's size; the
//! sigmoid S is a logistic of sharpness k normalised so that S(−½) = 0 and
//! S(½) = 1 exactly, so without noise ρ rises from 0 at the surface to exactly
//! 1 at depth h (k → 0 gives the linear ramp s, large k a step at h/2). The
//! noise term is tapered by (1 − s) so that it vanishes at the core boundary:
//! ρ → 1 continuously as D → h from any direction, and the core needs no
//! noise evaluation (the §9 cost driver). Positive noise pushes matter toward
//! the surface, negative noise carves it deeper; at the surface the density
//! can jump from 0 (outside) to S(−½ + a·n), which is the mesh silhouette the
//! paper's representation implies.

use glam::Vec3;

use super::distance::DistanceField;
use super::noise::{fbm_norm, FbmCache, Perlin};

/// Parameters of the density formula (module docs), in the units given there.
#[derive(Clone, Debug, PartialEq)]
pub struct HypertextureParams {
    /// Layer depth h, m.
    pub depth: f32,
    /// Noise frequency, cycles per metre.
    pub frequency: f32,
    /// fBm octaves.
    pub octaves: u32,
    /// Noise amplitude a, in units of the layer depth.
    pub amplitude: f32,
    /// Sigmoid sharpness k.
    pub sharpness: f32,
    /// Noise seed.
    pub seed: u64,
    /// Noise displacement `wind · time`, m.
    pub offset: Vec3,
}

/// ρ(p) over a distance field (module docs).
#[derive(Clone, Debug)]
pub struct Hypertexture {
    field: DistanceField,
    noise: Perlin,
    params: HypertextureParams,
    inv_depth: f32,
    s_lo: f32,
    inv_range: f32,
    /// `1 / fbm_norm(octaves)` (1 for no octaves), for the lazy bound.
    inv_norm: f32,
    /// `fbm_norm(octaves)`, the fBm loop's initial remaining weight.
    norm: f32,
}

#[inline(always)]
fn logistic(x: f32) -> f32 {
    1.0 / (1.0 + crate::shader::math::exp_f32(-x))
}

impl Hypertexture {
    /// The density over `field` (built with the same depth as `params.depth`).
    pub fn new(field: DistanceField, params: HypertextureParams) -> Self {
        let k = params.sharpness;
        let s_lo = logistic(-0.5 * k);
        let s_hi = logistic(0.5 * k);
        Hypertexture {
            noise: Perlin::new(params.seed),
            inv_depth: 1.0 / params.depth,
            s_lo,
            inv_range: 1.0 / (s_hi - s_lo),
            inv_norm: 1.0 / fbm_norm(params.octaves).max(1.0),
            norm: fbm_norm(params.octaves),
            field,
            params,
        }
    }

    /// The derived constants a GPU port of the density reads:
    /// `(1/h, s_lo, 1/(s_hi − s_lo))` and the noise.
    #[cfg(feature = "gpu")]
    pub(crate) fn gpu_constants(&self) -> ([f32; 3], &Perlin) {
        ([self.inv_depth, self.s_lo, self.inv_range], &self.noise)
    }

    /// The distance field D.
    pub fn field(&self) -> &DistanceField {
        &self.field
    }

    /// The parameters.
    pub fn params(&self) -> &HypertextureParams {
        &self.params
    }

    /// Moves the noise to a new `wind · time` displacement (m); the
    /// distance field is unchanged, so animating the noise costs nothing.
    pub fn set_offset(&mut self, offset: Vec3) {
        self.params.offset = offset;
    }

    /// The sigmoid S(u) (module docs): 0 at u = −½, 1 at u = ½, clamped.
    #[inline]
    pub fn sigmoid(&self, u: f32) -> f32 {
        if u >= 0.5 {
            return 1.0;
        }
        ((logistic(self.params.sharpness * u) - self.s_lo) * self.inv_range).clamp(0.0, 1.0)
    }

    /// The noise term n(p) ∈ [−1, 1] (fBm at the wind-displaced position).
    #[inline]
    pub fn noise(&self, p: Vec3) -> f32 {
        self.noise.fbm(
            (p - self.params.offset) * self.params.frequency,
            self.params.octaves,
        )
    }

    /// ρ(p) ∈ [0, 1] from a known distance `d = D(p)` (lets a caller that
    /// already sampled D avoid a second lookup).
    #[inline]
    pub fn density_from_distance(&self, p: Vec3, d: f32) -> f32 {
        let s = d * self.inv_depth;
        if s <= 0.0 {
            return 0.0;
        }
        if s >= 1.0 {
            return 1.0;
        }
        let u = s - 0.5 + self.params.amplitude * (1.0 - s) * self.noise(p);
        self.sigmoid(u)
    }

    /// ρ(p) ∈ [0, 1]: 0 outside the mesh, 1 in the core, S(·) in the layer.
    #[inline]
    pub fn density(&self, p: Vec3) -> f32 {
        self.density_from_distance(p, self.field.sample(p))
    }

    /// The bound `u_b` that [`Hypertexture::density_if_above`] tests against
    /// for the iso-value `rho0`: every `u < u_b` gives `ρ = S(u) ≤ ρ0`
    /// (module docs for u and S). Computed once per march.
    ///
    /// `u_b = S⁻¹(ρ0) − ISO_MARGIN` with `S⁻¹(ρ) = L⁻¹(L(−k/2) + ρ·(L(k/2) −
    /// L(−k/2))) / k`, `L⁻¹(y) = ln(y / (1 − y))`, in f64. The margin
    /// [`ISO_MARGIN`] (10⁻³ in u, the depth fraction: 0.1 m of D for h = 100 m)
    /// is orders of magnitude above the f32 rounding of u and of S (≲ 10⁻⁶),
    /// so the test never calls a sample below ρ0 that the f32 evaluation of
    /// [`Hypertexture::density`] would put above it. `ρ0 ≥ 1` gives +∞
    /// (ρ ≤ 1 ≤ ρ0 everywhere), `ρ0 < 0`, NaN or a sharpness that is not a
    /// positive finite number give −∞ (no test: every sample is evaluated).
    pub fn iso_bound(&self, rho0: f32) -> f32 {
        let k = self.params.sharpness as f64;
        if !(rho0 >= 0.0 && k > 0.0 && k.is_finite() && self.params.amplitude.is_finite()) {
            return f32::NEG_INFINITY;
        }
        if rho0 >= 1.0 {
            return f32::INFINITY;
        }
        let l = |x: f64| 1.0 / (1.0 + (-x).exp());
        let (lo, hi) = (l(-0.5 * k), l(0.5 * k));
        let y = lo + rho0 as f64 * (hi - lo);
        let u = (y / (1.0 - y)).ln() / k;
        if !u.is_finite() {
            return f32::NEG_INFINITY;
        }
        (u - ISO_MARGIN as f64) as f32
    }

    /// ρ(p) when it may exceed the iso-value whose [`Hypertexture::iso_bound`]
    /// is `u_bound`; `None` when `ρ(p) ≤ ρ0` is certain. A `Some` value is
    /// [`Hypertexture::density`]`(p)` bit for bit (it may be ≤ ρ0 too).
    ///
    /// Why it is cheaper: the fBm is summed octave by octave
    /// ([`Perlin::fbm_until`]) and stops as soon as even the largest value the
    /// remaining octaves could add (each octave is clamped to [−1, 1]) keeps
    /// u below `u_bound`: with the partial sum `P` and the remaining weight
    /// `R` (both divided by the fBm norm), `u ≤ s − ½ + c·P + |c|·R`,
    /// `c = a·(1 − s)`. Near the mesh surface (s small) one or two octaves
    /// usually settle it. This is the light-map Zmin march's test (it needs
    /// exact values only at the two samples around the crossing); the
    /// renderer, which needs ρ itself, calls [`Hypertexture::density`].
    #[inline]
    pub fn density_if_above(&self, p: Vec3, u_bound: f32) -> Option<f32> {
        self.density_test(p, u_bound, None)
    }

    /// [`Hypertexture::density_if_above`] remembering each octave's lattice
    /// cell in `cache` ([`FbmCache`]): a march with a step shorter than the
    /// noise's lattice spacing (the light-map march: 8 m steps, 100 m
    /// lattice for the first octave) re-reads the cell's gradients instead of
    /// hashing them again. Same bits; the cache may be reused for any points
    /// of this Hypertexture (not across Hypertextures with other seeds).
    #[inline]
    pub fn density_if_above_cached(
        &self,
        p: Vec3,
        u_bound: f32,
        cache: &mut FbmCache,
    ) -> Option<f32> {
        self.density_test(p, u_bound, Some(cache))
    }

    /// [`Hypertexture::density`] with the cell cache of
    /// [`Hypertexture::density_if_above_cached`]: same bits, cheaper when
    /// consecutive calls fall in the same lattice cells (a march along a
    /// ray). Keep one cache per ray or per thread and per Hypertexture.
    #[inline]
    pub fn density_cached(&self, p: Vec3, cache: &mut FbmCache) -> f32 {
        // u_bound = −∞: the test never fires, so the result is always Some.
        self.density_test(p, f32::NEG_INFINITY, Some(cache))
            .unwrap_or(0.0)
    }

    #[inline(always)]
    fn density_test(&self, p: Vec3, u_bound: f32, cache: Option<&mut FbmCache>) -> Option<f32> {
        let d = self.field.sample(p);
        let s = d * self.inv_depth;
        if s <= 0.0 {
            return Some(0.0);
        }
        if s >= 1.0 {
            return Some(1.0);
        }
        let base = s - 0.5;
        let c = self.params.amplitude * (1.0 - s);
        let c_norm = c * self.inv_norm;
        let c_abs_norm = c.abs() * self.inv_norm;
        let q = (p - self.params.offset) * self.params.frequency;
        let stop = |sum: f32, rest: f32| base + c_norm * sum + c_abs_norm * rest < u_bound;
        let n = self
            .noise
            .fbm_core(q, self.params.octaves, self.norm, stop, cache)?;
        // The expression of `density_from_distance`, operation for operation.
        let u = s - 0.5 + self.params.amplitude * (1.0 - s) * n;
        Some(self.sigmoid(u))
    }
}

/// The safety margin of [`Hypertexture::iso_bound`], in units of u.
pub const ISO_MARGIN: f32 = 1e-3;
