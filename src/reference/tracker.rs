//! Free-flight sampling (delta tracking) and transmittance (ratio tracking)
//! over exactly the renderer's density: κ(p) = κ·ρ(p) inside the mesh, 0
//! outside, ρ = [`CloudGeometry::density_inside`] (1 without the
//! hypertexture).
//!
//! **The majorant.** The hypertexture's ρ ≤ 1, so κ̄ = κ bounds κ(p) inside
//! the mesh, and κ̄ = 0 outside. The support of κ̄ is represented exactly by
//! the mesh crossings of the ray ([`crate::geometry::Bvh::crossings`], the
//! same repaired crossings the renderer marches between): the ray is split
//! into its inside intervals, and tracking runs only there. A voxel majorant
//! grid over the mesh bounds would hold κ in every voxel the mesh touches
//! (the bound ρ ≤ 1 cannot be tightened voxel by voxel for amplitudes ≥ ½)
//! and 0 elsewhere, i.e. the same majorant with a voxelised boundary; the
//! crossings skip the empty space exactly.
//!
//! **The crossing grid** ([`Tracker::with_safe_grid`], the reference's
//! tracker, on meshes of at least [`GRID_MIN_TRIANGLES`] triangles;
//! [`Tracker::with_crossing_grid`] chooses): the inside intervals come lazily, cell by cell, from a
//! [`CrossingGrid`]'s walk (`crate::geometry::grid`: the same intervals as
//! the crossings on a closed mesh), so a flight that collides after a few
//! metres or a shadow ray that ends early pays only for the cells it
//! reaches. The pieces of an interval in consecutive cells are tracked one
//! after the other, each with a fresh exponential (memoryless: the same law
//! as one flight over the interval). The transmittance is taken piece by
//! piece (exp(−κ len) without the hypertexture, ratio tracking with it), and
//! after each piece Russian roulette plays when the estimate is below
//! [`RR_TRANSMITTANCE`], as after the ball: a shadow ray deep in the cloud
//! ends after a few cells instead of walking to the surface. Unbiased; other
//! random numbers than the crossings' tracker
//! (`tests/reference_walks.rs`).
//!
//! **Three channels on one walk** ([`Tracker::free_flight_rgb`],
//! [`Tracker::transmittance_rgb`]): with per-channel extinctions κ_c the
//! majorant is κ̄ = max_c κ_c, and spectral tracking (Kutz et al. 2017,
//! "Spectral and decomposition tracking", history-aware probabilities)
//! carries a weight w_c per channel. At a tentative collision at p, with
//! σ_c = κ_c ρ(p), the collision is real with probability
//! P = Σ w_c σ_c / (κ̄ Σ w_c), and then w_c ← w_c σ_c / (κ̄ P), else null
//! and w_c ← w_c (κ̄ − σ_c) / (κ̄ (1 − P)). Unbiased for each channel, and
//! Σ_c w_c is unchanged by either update, so no weight exceeds the sum it
//! started with. Where every σ_c = κ̄ (homogeneous, one κ) every collision is
//! real and no weight changes: the one-channel walk. Ratio tracking against
//! κ̄ gives the three transmittances at once, Π (1 − σ_c/κ̄).
//!
//! **Safe balls** ([`Tracker::with_safe_grid`], the reference's tracker):
//! a ray from a point p deep in the cloud first crosses the ball of radius
//! r = [`SafeGrid::safe`](super::safe::SafeGrid::safe)(p) that is known to be
//! inside the mesh. A free flight tracks [0, r) against the same majorant
//! and only when it passes r queries the mesh's crossings, tracking on from
//! r (the exponential is memoryless: the same law as one flight over the
//! whole ray). A shadow ray takes the ball's part of its transmittance
//! (exp(−κ r), or ratio tracking with the Hypertexture), then plays Russian
//! roulette when that part is below [`RR_TRANSMITTANCE`], and queries the
//! crossings only if it survives: in a thick cloud most shadow rays from the
//! core end there, without a BVH query. Unbiased; other random numbers than
//! without the grid.
//!
//! Without the hypertexture the inside intervals are homogeneous: every
//! tentative collision is real (acceptance κ(p)/κ̄ = 1), and the
//! transmittance is exp(−κ L) exactly. With it, delta tracking accepts a
//! tentative collision with probability ρ(p), and ratio tracking multiplies
//! the transmittance estimate by (1 − ρ(p)) at each tentative collision;
//! both are unbiased for any majorant ≥ κ(p).

use glam::DVec3;

use super::safe::SafeGrid;
use crate::geometry::{CloudGeometry, Crossing, CrossingGrid, Ray};
use crate::rng::Rng;

/// The estimate below which the three-channel ratio tracking plays
/// Russian roulette ([`Tracker::transmittance_rgb`]).
pub const RR_TRANSMITTANCE: f64 = 0.1;

/// [`Tracker::with_safe_grid`] walks the [`CrossingGrid`] on meshes of at
/// least this many triangles; on smaller ones the BVH's crossings of the
/// whole ray cost less (`docs/performance.md`, *The crossing grid*).
pub const GRID_MIN_TRIANGLES: usize = 10_000;

/// Scratch buffers of one thread (no allocation per ray once warmed up).
#[derive(Default)]
pub struct Scratch {
    crossings: Vec<Crossing>,
    intervals: Vec<(f64, f64)>,
    pieces: Vec<(f64, f64)>,
    hits: Vec<(f32, u32, bool)>,
    /// The origin of the next queries is a collision point, inside the
    /// mesh by construction ([`Scratch::set_origin_inside`]).
    origin_inside: bool,
}

impl Scratch {
    /// Says whether the origin of the next queries made with this scratch
    /// is known to be inside the mesh: a collision point of a walk, which
    /// lies inside the piece its free flight sampled it in. With the
    /// crossing grid the walks then start in the inside state instead of
    /// testing their origin (`CrossingGrid::contains`); the intervals are
    /// the same. Set it after each collision, clear it where a walk's point
    /// leaves the cloud (a ground bounce) and before a camera ray; it is
    /// false in a new scratch.
    #[inline]
    pub fn set_origin_inside(&mut self, inside: bool) {
        self.origin_inside = inside;
    }
}

/// The cloud's extinction field over a [`CloudGeometry`].
pub struct Tracker<'a> {
    geo: &'a CloudGeometry,
    homogeneous: bool,
    safe: Option<SafeGrid>,
    grid: Option<CrossingGrid>,
}

impl<'a> Tracker<'a> {
    /// A tracker over `geo` that queries the mesh's crossings for every ray.
    pub fn new(geo: &'a CloudGeometry) -> Self {
        Tracker {
            geo,
            homogeneous: geo.hypertexture().is_none(),
            safe: None,
            grid: None,
        }
    }

    /// A tracker over `geo` with a [`SafeGrid`] and, on a mesh of at least
    /// [`GRID_MIN_TRIANGLES`] triangles, a [`CrossingGrid`]: a ray that
    /// starts deep in the cloud tracks its ball of known interior first and
    /// queries the mesh (the grid's walk, or the crossings) only past it
    /// (module docs, *Safe balls*, *The crossing grid*). The same
    /// distributions as [`Tracker::new`]'s; other random numbers.
    pub fn with_safe_grid(geo: &'a CloudGeometry) -> Self {
        let tracker = Tracker {
            safe: SafeGrid::build(geo),
            ..Tracker::new(geo)
        };
        tracker.with_crossing_grid(geo.bvh().triangle_count() >= GRID_MIN_TRIANGLES)
    }

    /// This tracker with the [`CrossingGrid`] (`on`) or with the mesh's
    /// crossings for every ray (module docs, *The crossing grid*).
    pub fn with_crossing_grid(mut self, on: bool) -> Self {
        self.grid = if on {
            CrossingGrid::build(self.geo.bvh())
        } else {
            None
        };
        self
    }

    /// Calls `f(a, b)` on the inside pieces `[a, b)` of the ray clipped to
    /// `[r, t_max]`, in order, until it returns false: with the crossing
    /// grid, the pieces of its lazy walk, cell by cell (*The crossing
    /// grid*); without it, the intervals of the crossings.
    #[inline]
    fn pieces(
        &self,
        o: DVec3,
        dir: DVec3,
        t_max: f64,
        r: f64,
        s: &mut Scratch,
        mut f: impl FnMut(f64, f64) -> bool,
    ) {
        let Some(g) = &self.grid else {
            self.intervals_past(o, dir, t_max, r, s);
            for &(a, b) in &s.intervals {
                if !f(a, b) {
                    return;
                }
            }
            return;
        };
        // a ray from a ball of known interior, or from a collision point,
        // starts inside
        let known = (r > 0.0 || s.origin_inside).then_some(true);
        let mut wk = g.walk_from(self.geo.bvh(), o, dir, r, t_max, known);
        loop {
            s.pieces.clear();
            if !wk.advance(&mut s.pieces, &mut s.hits) {
                return;
            }
            for &(a, b) in &s.pieces {
                let a = a.max(r);
                if b > a && !f(a, b) {
                    return;
                }
            }
        }
    }

    /// The radius, clipped to `t_max`, of the ball around `o` known to be
    /// inside the mesh (0 without a grid, outside or near the surface).
    #[inline]
    fn ball(&self, o: DVec3, t_max: f64) -> f64 {
        match &self.safe {
            Some(g) => g.safe(o).min(t_max),
            None => 0.0,
        }
    }

    /// The inside intervals `[a, b]` (ray parameters in metres, `dir` unit)
    /// of the ray clipped to `[0, t_max]`, in order, into `s.intervals`.
    pub fn intervals(&self, o: DVec3, dir: DVec3, t_max: f64, s: &mut Scratch) {
        s.intervals.clear();
        let ray = Ray::new(o.as_vec3(), dir.as_vec3());
        self.geo.bvh().crossings(&ray, &mut s.crossings);
        let mut start: Option<f64> = None;
        for (i, c) in s.crossings.iter().enumerate() {
            let t = c.t as f64;
            if c.entering {
                start = Some(t);
            } else {
                // a leading exit: the ray starts inside
                let a = if i == 0 { 0.0 } else { start.unwrap_or(t) };
                start = None;
                let (a, b) = (a.max(0.0), t.min(t_max));
                if b > a {
                    s.intervals.push((a, b));
                }
                if t >= t_max {
                    break;
                }
            }
        }
    }

    /// The inside intervals past `r` (a ball of known interior): the
    /// crossings' intervals clipped to `[r, t_max]`, into `s.intervals`.
    fn intervals_past(&self, o: DVec3, dir: DVec3, t_max: f64, r: f64, s: &mut Scratch) {
        self.intervals(o, dir, t_max, s);
        if r > 0.0 {
            s.intervals.retain_mut(|(a, b)| {
                *a = a.max(r);
                *b > *a
            });
        }
    }

    /// ρ at a point known to be inside the mesh.
    #[inline]
    fn rho(&self, p: DVec3) -> f64 {
        if self.homogeneous {
            1.0
        } else {
            self.geo.density_inside(p.as_vec3()) as f64
        }
    }

    /// Delta tracking along the ray from `o` (unit `dir`) up to `t_max`, with
    /// extinction `kappa`·ρ: the distance of the first real collision, or
    /// `None` when the ray passes `t_max` (or leaves the cloud) unscattered.
    /// The density of the returned distance is κ(t)·exp(−∫₀ᵗ κ).
    pub fn free_flight(
        &self,
        o: DVec3,
        dir: DVec3,
        t_max: f64,
        kappa: f64,
        rng: &mut Rng,
        s: &mut Scratch,
    ) -> Option<f64> {
        let r = self.ball(o, t_max);
        if r > 0.0 {
            let mut t = 0.0;
            loop {
                t += -rng.f64_open0().ln() / kappa;
                if t >= r {
                    break;
                }
                if self.homogeneous || rng.f64() < self.rho(o + dir * t) {
                    return Some(t);
                }
            }
        }
        // past the ball a fresh flight from r (the exponential is memoryless)
        let mut hit = None;
        self.pieces(o, dir, t_max, r, s, |a, b| {
            let mut t = a;
            loop {
                t += -rng.f64_open0().ln() / kappa;
                if t >= b {
                    return true;
                }
                if self.homogeneous || rng.f64() < self.rho(o + dir * t) {
                    hit = Some(t);
                    return false;
                }
            }
        });
        hit
    }

    /// One tentative collision of spectral tracking at `p` (module docs):
    /// true when real; the weights updated either way, `None` when every
    /// weight is zero.
    #[inline]
    fn spectral_collision(
        &self,
        p: DVec3,
        kappa: [f64; 3],
        kmax: f64,
        w: &mut [f64; 3],
        rng: &mut Rng,
    ) -> Option<bool> {
        let wsum = w[0] + w[1] + w[2];
        if wsum.is_nan() || wsum <= 0.0 {
            // every weight is zero: nothing left to carry
            return None;
        }
        let rho = self.rho(p);
        let sigma = kappa.map(|k| k * rho);
        let real = (w[0] * sigma[0] + w[1] * sigma[1] + w[2] * sigma[2]) / (kmax * wsum);
        if rng.f64() < real {
            for c in 0..3 {
                w[c] *= sigma[c] / (kmax * real);
            }
            return Some(true);
        }
        for c in 0..3 {
            w[c] *= (kmax - sigma[c]) / (kmax * (1.0 - real));
        }
        Some(false)
    }

    /// Spectral tracking (module docs) along the ray from `o` (unit `dir`)
    /// up to `t_max` for channels of extinction `kappa[c]`·ρ, updating the
    /// channels' weights `w`: the distance of the first real collision, or
    /// `None` when the ray passes `t_max` (or leaves the cloud). For each
    /// channel, E[w_c · f(outcome)] is the expectation of f under channel
    /// c's own free-flight law.
    ///
    /// `kbar` is the majorant (raised to max κ_c when below it). A majorant
    /// above every κ_c keeps every channel's null-collision weight positive:
    /// the truncated media's κ(1 − f_c) under the physical κ make the weight
    /// factors f_c / f̄ (near 1) where max κ_c would zero the largest
    /// channel's weight at its first null collision in the core.
    #[allow(clippy::too_many_arguments)]
    pub fn free_flight_rgb(
        &self,
        o: DVec3,
        dir: DVec3,
        t_max: f64,
        kappa: [f64; 3],
        kbar: f64,
        w: &mut [f64; 3],
        rng: &mut Rng,
        s: &mut Scratch,
    ) -> Option<f64> {
        let kmax = kappa[0].max(kappa[1]).max(kappa[2]).max(kbar);
        let uniform = kappa[0] == kmax && kappa[1] == kmax && kappa[2] == kmax;
        let always = uniform && self.homogeneous;
        let r = self.ball(o, t_max);
        if r > 0.0 {
            let mut t = 0.0;
            loop {
                t += -rng.f64_open0().ln() / kmax;
                if t >= r {
                    break;
                }
                if always || self.spectral_collision(o + dir * t, kappa, kmax, w, rng)? {
                    return Some(t);
                }
            }
        }
        // `Some(None)`: every weight became zero
        let mut hit: Option<Option<f64>> = None;
        self.pieces(o, dir, t_max, r, s, |a, b| {
            let mut t = a;
            loop {
                t += -rng.f64_open0().ln() / kmax;
                if t >= b {
                    return true;
                }
                let real = always
                    || match self.spectral_collision(o + dir * t, kappa, kmax, w, rng) {
                        Some(real) => real,
                        None => {
                            hit = Some(None);
                            return false;
                        }
                    };
                if real {
                    hit = Some(Some(t));
                    return false;
                }
            }
        });
        hit.flatten()
    }

    /// Unbiased estimates of the three transmittances exp(−∫₀^t_max κ_c ρ)
    /// from `o` along unit `dir`, from one ray: exact without the
    /// hypertexture, ratio tracking against max κ_c with it, with Russian
    /// roulette once the largest estimate falls below
    /// [`RR_TRANSMITTANCE`] (survival probability max_c T_c / 0.1, survivors
    /// divided by it: unbiased, and the ray ends in the cloud's core).
    pub fn transmittance_rgb(
        &self,
        o: DVec3,
        dir: DVec3,
        t_max: f64,
        kappa: [f64; 3],
        rng: &mut Rng,
        s: &mut Scratch,
    ) -> [f64; 3] {
        let kmax = kappa[0].max(kappa[1]).max(kappa[2]);
        let mut tr = [1.0f64; 3];
        let r = self.ball(o, t_max);
        if r > 0.0 {
            if self.homogeneous {
                tr = kappa.map(|k| (-k * r).exp());
            } else if !ratio_rgb(self, o, dir, 0.0, r, kappa, kmax, &mut tr, rng) {
                return [0.0; 3];
            }
            if !roulette(&mut tr, rng) {
                return [0.0; 3];
            }
        }
        if self.homogeneous && self.grid.is_none() {
            self.intervals_past(o, dir, t_max, r, s);
            let len: f64 = s.intervals.iter().map(|(a, b)| b - a).sum();
            return [0, 1, 2].map(|c| tr[c] * (-kappa[c] * len).exp());
        }
        let mut alive = true;
        self.pieces(o, dir, t_max, r, s, |a, b| {
            alive = if self.homogeneous {
                // piece by piece, with the roulette once the estimates are low
                for c in 0..3 {
                    tr[c] *= (-kappa[c] * (b - a)).exp();
                }
                roulette(&mut tr, rng)
            } else {
                ratio_rgb(self, o, dir, a, b, kappa, kmax, &mut tr, rng)
            };
            alive
        });
        if !alive {
            return [0.0; 3];
        }
        tr.map(|x| x.max(0.0))
    }

    /// An unbiased estimate of the transmittance exp(−∫₀^t_max κρ) from `o`
    /// along unit `dir` (`t_max` may be infinite): exact without the
    /// hypertexture, ratio tracking with it. In a ball of known interior
    /// (a tracker [`Tracker::with_safe_grid`]) the ball's part comes first,
    /// then Russian roulette as in [`Tracker::transmittance_rgb`] where it
    /// is below 0.1, and the crossings are queried only for the survivors.
    pub fn transmittance(
        &self,
        o: DVec3,
        dir: DVec3,
        t_max: f64,
        kappa: f64,
        rng: &mut Rng,
        s: &mut Scratch,
    ) -> f64 {
        let mut tr = 1.0f64;
        let r = self.ball(o, t_max);
        if r > 0.0 {
            if self.homogeneous {
                tr = (-kappa * r).exp();
            } else {
                let mut t = 0.0;
                loop {
                    t += -rng.f64_open0().ln() / kappa;
                    if t >= r {
                        break;
                    }
                    tr *= 1.0 - self.rho(o + dir * t);
                    if tr <= 0.0 {
                        return 0.0;
                    }
                }
            }
            let mut t3 = [tr; 3];
            if !roulette(&mut t3, rng) {
                return 0.0;
            }
            tr = t3[0];
        }
        if self.homogeneous && self.grid.is_none() {
            self.intervals_past(o, dir, t_max, r, s);
            let len: f64 = s.intervals.iter().map(|(a, b)| b - a).sum();
            return tr * (-kappa * len).exp();
        }
        self.pieces(o, dir, t_max, r, s, |a, b| {
            if self.homogeneous {
                // piece by piece, with the roulette once the estimate is low
                tr *= (-kappa * (b - a)).exp();
                let mut t3 = [tr; 3];
                let alive = roulette(&mut t3, rng);
                tr = t3[0];
                return alive;
            }
            let mut t = a;
            loop {
                t += -rng.f64_open0().ln() / kappa;
                if t >= b {
                    if self.grid.is_none() {
                        return true;
                    }
                    // the roulette once the estimate is low, piece by piece
                    let mut t3 = [tr; 3];
                    let alive = roulette(&mut t3, rng);
                    tr = t3[0];
                    return alive;
                }
                tr *= 1.0 - self.rho(o + dir * t);
                if tr <= 0.0 {
                    tr = 0.0;
                    return false;
                }
            }
        });
        tr
    }
}

/// Russian roulette on transmittance estimates once the largest is below
/// [`RR_TRANSMITTANCE`]: false when the ray ends (estimates 0), else the
/// survivors divided by the survival probability.
#[inline]
fn roulette(tr: &mut [f64; 3], rng: &mut Rng) -> bool {
    let m = tr[0].max(tr[1]).max(tr[2]);
    if m < RR_TRANSMITTANCE {
        let q = m / RR_TRANSMITTANCE;
        if rng.f64() >= q {
            *tr = [0.0; 3];
            return false;
        }
        *tr = tr.map(|x| x / q);
    }
    true
}

/// Three-channel ratio tracking over `[a, b]` (inside the mesh) against
/// `kmax`, with [`roulette`]: false when the ray ends.
#[allow(clippy::too_many_arguments)]
#[inline]
fn ratio_rgb(
    tk: &Tracker<'_>,
    o: DVec3,
    dir: DVec3,
    a: f64,
    b: f64,
    kappa: [f64; 3],
    kmax: f64,
    tr: &mut [f64; 3],
    rng: &mut Rng,
) -> bool {
    let mut t = a;
    loop {
        t += -rng.f64_open0().ln() / kmax;
        if t >= b {
            return true;
        }
        let rho = tk.rho(o + dir * t);
        for c in 0..3 {
            tr[c] *= 1.0 - kappa[c] * rho / kmax;
        }
        // the channels below max κ_c never reach 0 at a collision
        if !roulette(tr, rng) {
            return false;
        }
    }
}
