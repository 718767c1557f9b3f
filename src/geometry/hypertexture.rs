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
use super::noise::Perlin;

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
}

#[inline(always)]
fn logistic(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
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
            field,
            params,
        }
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
}
