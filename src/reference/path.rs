//! One random walk: the eye ray, scattering events in the cloud with
//! next-event estimation toward every light, bounces on the Lambertian
//! ground, escape into the environment.
//!
//! Directions are propagation directions (cos θ = 1 forward). The walk runs
//! from the eye (adjoint): at a vertex reached along `d`, light propagating
//! along ℓ scatters toward the eye (along −d) with cos θ = −ℓ·d; the next
//! direction d′ is drawn with cos(d, d′) from the phase function.
//!
//! Estimator (unbiased): free paths by delta tracking (density κ e^{−τ},
//! analog: albedo 1, no weights), directions from the phase function (the
//! sampled density is the phase function), so the throughput stays 1 in the
//! cloud. At each vertex x_k (order k) every light adds
//! E · p(cos θ) · T(x_k → light) (T by ratio tracking) to order group k. The
//! ground (opaque plane, albedo a) adds a/π · E · max(0, ω_l·n) · T per light
//! and continues with a cosine-weighted direction (weight × a); Russian
//! roulette runs only there, when the throughput falls below ½, with survival
//! probability equal to the throughput (survivors divided by it): unbiased.
//! A walk that escapes adds its throughput × the environment radiance. No
//! depth limit: in the cloud a walk ends only by leaving it.

use glam::DVec3;
use std::f64::consts::{PI, TAU};

use super::tracker::{Scratch, Tracker};
use super::Media;
use crate::rng::Rng;
use crate::transport::{group_of, walk::rotate};

/// Number of accumulated radiance layers: 0 = order 0 (no scattering in the
/// cloud: ground and environment seen directly or through it), 1..=9 = the
/// order groups of [`crate::transport::ORDER_GROUPS`].
pub const N_ORDER_LAYERS: usize = GROUP_LAYERS + crate::transport::N_GROUPS;

/// The layer of the first order group: the order groups follow layer 0.
pub const GROUP_LAYERS: usize = 1;

/// The layer of scattering order `k` (module docs of [`N_ORDER_LAYERS`]).
#[inline]
pub fn order_layer(k: u32) -> usize {
    if k == 0 {
        0
    } else {
        GROUP_LAYERS + group_of(k)
    }
}

/// A directional light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Unit vector toward the light (−propagation).
    pub to_light: DVec3,
    /// Irradiance on a plane perpendicular to the beam, RGB.
    pub irradiance: [f64; 3],
    /// Whether the ground plane casts a shadow for it (false for the ground
    /// light, which stands for light coming from the ground itself).
    pub shadowed_by_ground: bool,
}

/// The ground plane y = `height`, Lambertian.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ground {
    /// Height of the plane, m.
    pub height: f64,
    /// Albedo, RGB in [0, 1].
    pub albedo: [f64; 3],
}

/// Everything a walk needs, shared by all threads.
pub struct World<'a> {
    /// Extinction field.
    pub tracker: Tracker<'a>,
    /// Channel media.
    pub media: &'a Media,
    /// Directional lights.
    pub lights: Vec<Light>,
    /// Ground plane, when on.
    pub ground: Option<Ground>,
    /// Radiance of escaped walks (RGB); zero is a black background.
    pub environment: [f64; 3],
}

/// The direction at angle acos(`cos_t`) from `v`, azimuth `phi` about it
/// (`cos_t` = 1 gives `v`: forward).
#[inline]
pub fn scatter_direction(v: DVec3, cos_t: f64, phi: f64) -> DVec3 {
    rotate(v, cos_t, phi)
}

impl World<'_> {
    /// Distance along the ray to the ground plane (∞ when none or not hit).
    #[inline]
    fn ground_t(&self, o: DVec3, d: DVec3) -> f64 {
        match &self.ground {
            Some(g) if d.y < 0.0 && o.y > g.height => (g.height - o.y) / d.y,
            _ => f64::INFINITY,
        }
    }

    /// Transmittance from `x` toward light `l` (0 when the ground blocks it).
    #[inline]
    fn light_transmittance(
        &self,
        x: DVec3,
        l: &Light,
        kappa: f64,
        rng: &mut Rng,
        s: &mut Scratch,
    ) -> f64 {
        let tg = if l.shadowed_by_ground {
            self.ground_t(x, l.to_light)
        } else {
            f64::INFINITY
        };
        if tg.is_finite() {
            return 0.0;
        }
        self.tracker
            .transmittance(x, l.to_light, f64::INFINITY, kappa, rng, s)
    }

    /// The three channels' transmittances from `x` toward light `l` (0 when
    /// the ground blocks it), from one ray.
    #[inline]
    fn light_transmittance_rgb(
        &self,
        x: DVec3,
        l: &Light,
        kappa: [f64; 3],
        rng: &mut Rng,
        s: &mut Scratch,
    ) -> [f64; 3] {
        if l.shadowed_by_ground && self.ground_t(x, l.to_light).is_finite() {
            return [0.0; 3];
        }
        self.tracker
            .transmittance_rgb(x, l.to_light, f64::INFINITY, kappa, rng, s)
    }

    /// Next-event estimation at ground point `x` (weights `w`): every light
    /// above the plane adds a/π · E · cos · T per channel into `acc`, with
    /// `transmittance(light)` the channels' T toward it.
    #[inline]
    fn ground_nee(
        &self,
        w: &[f64; 3],
        g: &Ground,
        acc: &mut [f64; 3],
        mut transmittance: impl FnMut(&Light) -> [f64; 3],
    ) {
        for l in &self.lights {
            let cos = l.to_light.y;
            if cos <= 0.0 {
                continue;
            }
            let tr = transmittance(l);
            for c in 0..3 {
                if tr[c] > 0.0 {
                    acc[c] += w[c] * g.albedo[c] / PI * l.irradiance[c] * cos * tr[c];
                }
            }
        }
    }

    /// Traces one walk for all three channels from `o` along unit `d`
    /// (module docs of [`super::tracker`], *Three channels on one walk*),
    /// adding each channel's radiance into `acc[layer][c]`. Free flights by
    /// spectral tracking; a direction from the phase function of a channel
    /// drawn with probability w_c / Σ w, each weight then multiplied by
    /// p_c(cos θ) / Σ_j (w_j / Σ w) p_j(cos θ) (the one-sample balance
    /// heuristic, which also leaves Σ w unchanged); next-event estimation
    /// with each channel's phase and transmittance. Unbiased per channel;
    /// with one medium for all channels, every weight stays 1.
    pub fn trace_rgb(
        &self,
        o: DVec3,
        d: DVec3,
        rng: &mut Rng,
        s: &mut Scratch,
        acc: &mut [[f64; 3]; N_ORDER_LAYERS],
    ) {
        let media = &self.media.media;
        let ch = self.media.channel;
        let kappa = ch.map(|m| media[m].extinction);
        // the physical κ: above the truncated media's κ(1 − f_c)
        let kbar = self.media.extinction_full;
        let shared = ch[0] == ch[1] && ch[1] == ch[2];
        let mut w = [1.0f64; 3];
        let (mut x, mut d) = (o, d);
        let mut k = 0u32;
        s.set_origin_inside(false);
        loop {
            let tg = self.ground_t(x, d);
            let flight = self
                .tracker
                .free_flight_rgb(x, d, tg, kappa, kbar, &mut w, rng, s);
            let wsum = w[0] + w[1] + w[2];
            if wsum.is_nan() || wsum <= 0.0 {
                return;
            }
            match flight {
                Some(t) => {
                    x += d * t;
                    k += 1;
                    // the shadow rays and the next flight start inside
                    s.set_origin_inside(true);
                    let layer = order_layer(k);
                    for l in &self.lights {
                        let cos = l.to_light.dot(d).clamp(-1.0, 1.0); // = −ℓ·d
                        let p = phases(media, ch, cos);
                        if p.iter().all(|&v| v <= 0.0) {
                            continue;
                        }
                        let tr = self.light_transmittance_rgb(x, l, kappa, rng, s);
                        for c in 0..3 {
                            if tr[c] > 0.0 && p[c] > 0.0 {
                                acc[layer][c] += w[c] * l.irradiance[c] * p[c] * tr[c];
                            }
                        }
                    }
                    // the channel whose phase function draws the direction
                    let u = rng.f64() * wsum;
                    let j = if u < w[0] {
                        0
                    } else if u < w[0] + w[1] || w[2] <= 0.0 {
                        1
                    } else {
                        2
                    };
                    let ct = media[ch[j]].phase.sample_cos(rng.f64());
                    if !shared {
                        let p = phases(media, ch, ct);
                        let q = (w[0] * p[0] + w[1] * p[1] + w[2] * p[2]) / wsum;
                        if q.is_nan() || q <= 0.0 {
                            return;
                        }
                        for c in 0..3 {
                            w[c] *= p[c] / q;
                        }
                    }
                    d = scatter_direction(d, ct, TAU * rng.f64());
                }
                None if tg.is_finite() => {
                    let Some(g) = self.ground else { return };
                    s.set_origin_inside(false);
                    x += d * tg;
                    x.y = g.height;
                    self.ground_nee(&w, &g, &mut acc[order_layer(k)], |l| {
                        self.light_transmittance_rgb(x, l, kappa, rng, s)
                    });
                    match ground_bounce(&mut w, g.albedo, rng) {
                        Some(nd) => d = nd,
                        None => return,
                    }
                }
                None => return self.escape(&w, &mut acc[order_layer(k)]),
            }
        }
    }

    /// An escaped walk: its weights times the environment's radiance into
    /// its order's layer.
    #[inline]
    fn escape(&self, w: &[f64; 3], layer: &mut [f64; 3]) {
        for c in 0..3 {
            layer[c] += w[c] * self.environment[c];
        }
    }

    /// Traces the walk of medium `m` from `o` along unit `d`, adding the
    /// radiance of the channels that use medium `m` into `acc[layer][c]`.
    pub fn trace(
        &self,
        m: usize,
        o: DVec3,
        d: DVec3,
        rng: &mut Rng,
        s: &mut Scratch,
        acc: &mut [[f64; 3]; N_ORDER_LAYERS],
    ) {
        let med = &self.media.media[m];
        let kappa = med.extinction;
        let mut w = self
            .media
            .channel
            .map(|ch| if ch == m { 1.0f64 } else { 0.0 });
        let (mut x, mut d) = (o, d);
        let mut k = 0u32;
        s.set_origin_inside(false);
        loop {
            let tg = self.ground_t(x, d);
            match self.tracker.free_flight(x, d, tg, kappa, rng, s) {
                Some(t) => {
                    x += d * t;
                    k += 1;
                    // the shadow rays and the next flight start inside
                    s.set_origin_inside(true);
                    let layer = order_layer(k);
                    for l in &self.lights {
                        let cos = l.to_light.dot(d); // = −ℓ·d
                        let p = med.phase.eval(cos.clamp(-1.0, 1.0));
                        if p <= 0.0 {
                            continue;
                        }
                        let tr = self.light_transmittance(x, l, kappa, rng, s);
                        if tr > 0.0 {
                            for c in 0..3 {
                                acc[layer][c] += w[c] * l.irradiance[c] * p * tr;
                            }
                        }
                    }
                    let ct = med.phase.sample_cos(rng.f64());
                    d = scatter_direction(d, ct, TAU * rng.f64());
                }
                None if tg.is_finite() => {
                    // the ground (tg finite implies Some(ground))
                    let Some(g) = self.ground else { return };
                    s.set_origin_inside(false);
                    x += d * tg;
                    x.y = g.height;
                    self.ground_nee(&w, &g, &mut acc[order_layer(k)], |l| {
                        [self.light_transmittance(x, l, kappa, rng, s); 3]
                    });
                    match ground_bounce(&mut w, g.albedo, rng) {
                        Some(nd) => d = nd,
                        None => return,
                    }
                }
                None => return self.escape(&w, &mut acc[order_layer(k)]),
            }
        }
    }
}

/// The bounce on the ground: the weights times the albedo, Russian roulette
/// when the largest falls below ½ (survival probability the largest,
/// survivors divided by it), and a cosine-weighted direction about +y
/// (BRDF·cos/pdf = albedo, applied here); `None` when the walk ends.
#[inline]
fn ground_bounce(w: &mut [f64; 3], albedo: [f64; 3], rng: &mut Rng) -> Option<DVec3> {
    for (wc, a) in w.iter_mut().zip(albedo) {
        *wc *= a;
    }
    let q = w[0].max(w[1]).max(w[2]);
    if q <= 0.0 {
        return None;
    }
    if q < 0.5 {
        if rng.f64() >= q {
            return None;
        }
        for wc in w.iter_mut() {
            *wc /= q;
        }
    }
    let u1 = rng.f64();
    let ct = (1.0 - u1).sqrt();
    Some(scatter_direction(DVec3::Y, ct, TAU * rng.f64()))
}

/// Each channel's phase function at `cos` (each distinct medium evaluated
/// once).
#[inline]
fn phases(media: &[super::ChannelMedium], ch: [usize; 3], cos: f64) -> [f64; 3] {
    let p0 = media[ch[0]].phase.eval(cos);
    let p1 = if ch[1] == ch[0] {
        p0
    } else {
        media[ch[1]].phase.eval(cos)
    };
    let p2 = if ch[2] == ch[0] {
        p0
    } else if ch[2] == ch[1] {
        p1
    } else {
        media[ch[2]].phase.eval(cos)
    };
    [p0, p1, p2]
}
