//! Analytic casters: a sphere and an oriented box, exact up to the final
//! rounding to f32 (intersections in f64). They let the light maps (and the
//! renderer's slab and sphere tests) be checked against closed forms without
//! a mesh.

use super::caster::{CastResult, Crossing, LightCaster};
use glam::{DVec3, Vec3};

/// A solid sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre, world metres.
    pub center: Vec3,
    /// Radius, metres (> 0).
    pub radius: f32,
}

impl Sphere {
    /// Axis-aligned bounds `(min, max)`.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (
            self.center - Vec3::splat(self.radius),
            self.center + Vec3::splat(self.radius),
        )
    }

    /// Six points whose extents along the light-frame axes for `to_sun` are
    /// the sphere's (× 1.0001): the centre ± r along each axis. Passed to
    /// [`super::LightMaps::build`], they give the tightest fit around the disk.
    pub fn enclosing_points(&self, to_sun: Vec3) -> [Vec3; 6] {
        let z = -to_sun.normalize();
        let (x, y) = super::frame::orthonormal_basis(z);
        let r = self.radius * 1.0001;
        let c = self.center;
        [
            c + x * r,
            c - x * r,
            c + y * r,
            c - y * r,
            c + z * r,
            c - z * r,
        ]
    }
}

impl LightCaster for Sphere {
    fn cast(&self, origin: Vec3, dir: Vec3, out: &mut CastResult) {
        let o = origin.as_dvec3() - self.center.as_dvec3();
        let d = dir.as_dvec3();
        let r = self.radius as f64;
        // |o + t d|² = r², with |d| = 1: t = −b ± √(b² − c).
        let b = o.dot(d);
        let c = o.dot(o) - r * r;
        let disc = b * b - c;
        if disc.is_nan() || disc <= 0.0 {
            return;
        }
        let s = disc.sqrt();
        for t in [-b - s, -b + s] {
            if t > 0.0 {
                let n = (o + d * t) / r;
                out.crossings.push(Crossing {
                    t: t as f32,
                    normal: n.as_vec3(),
                });
            }
        }
    }
}

/// A solid box with orthonormal axes (a tilted slab when one half-extent is
/// much smaller than the others).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrientedBox {
    /// Centre, world metres.
    pub center: Vec3,
    /// Orthonormal box axes.
    pub axes: [Vec3; 3],
    /// Half-extents along `axes`, metres (> 0).
    pub half: Vec3,
}

impl OrientedBox {
    /// The 8 corners of the box (the tightest points to enclose).
    pub fn corners(&self) -> [Vec3; 8] {
        std::array::from_fn(|k| {
            let s = |b: usize| if k & b == 0 { -1.0f32 } else { 1.0 };
            self.center
                + self.axes[0] * (s(1) * self.half.x)
                + self.axes[1] * (s(2) * self.half.y)
                + self.axes[2] * (s(4) * self.half.z)
        })
    }
}

impl LightCaster for OrientedBox {
    fn cast(&self, origin: Vec3, dir: Vec3, out: &mut CastResult) {
        let o = origin.as_dvec3() - self.center.as_dvec3();
        let d = dir.as_dvec3();
        let h = self.half.as_dvec3();
        let mut t0 = f64::NEG_INFINITY;
        let mut t1 = f64::INFINITY;
        let mut n0 = DVec3::ZERO;
        let mut n1 = DVec3::ZERO;
        for k in 0..3 {
            let a = self.axes[k].as_dvec3();
            let ok = o.dot(a);
            let dk = d.dot(a);
            if dk.abs() < 1e-300 {
                if ok.abs() > h[k] {
                    return;
                }
                continue;
            }
            let mut ta = (-h[k] - ok) / dk;
            let mut tb = (h[k] - ok) / dk;
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            // Moving along +a (dk > 0) the ray enters through the −a face.
            let na = -a * dk.signum();
            if ta > t0 {
                t0 = ta;
                n0 = na;
            }
            if tb < t1 {
                t1 = tb;
                n1 = -na;
            }
        }
        if t0 < t1 {
            for (t, n) in [(t0, n0), (t1, n1)] {
                if t > 0.0 {
                    out.crossings.push(Crossing {
                        t: t as f32,
                        normal: n.as_vec3(),
                    });
                }
            }
        }
    }
}

/// Several *disjoint* shapes: the crossings of each are concatenated (the
/// build sorts them). Overlapping members would report interior crossings.
impl<T: LightCaster> LightCaster for [T] {
    fn cast(&self, origin: Vec3, dir: Vec3, out: &mut CastResult) {
        for s in self {
            s.cast(origin, dir, out);
        }
    }
}
