//! Three-vectors over [`Lane`] with glam's exact operation order
//! (`glam::Vec3` is the 1-lane instance's counterpart: [`V3::from`] and
//! [`V3::vec3`] convert, bit for bit):
//!
//! ```text
//! dot(a, b)       = (a.x*b.x + a.y*b.y) + a.z*b.z
//! cross(a, b)     = (a.y*b.z - b.y*a.z, a.z*b.x - b.z*a.x, a.x*b.y - b.x*a.y)
//! length(a)       = sqrt(dot(a, a))
//! normalize(a)    = a * (1 / length(a))
//! ```

use super::lane::Lane;
use glam::Vec3;
use std::ops::{Add, Mul, Sub};

/// A 3-vector per lane (struct of arrays for [`super::Lanes`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V3<L> {
    /// x per lane.
    pub x: L,
    /// y per lane.
    pub y: L,
    /// z per lane.
    pub z: L,
}

impl<L: Lane> V3<L> {
    /// From the components.
    #[inline(always)]
    pub fn new(x: L, y: L, z: L) -> Self {
        V3 { x, y, z }
    }
    /// `v` in every lane.
    #[inline(always)]
    pub fn splat(v: Vec3) -> Self {
        V3::new(L::splat(v.x), L::splat(v.y), L::splat(v.z))
    }
    /// Lane `l` as a `Vec3`.
    #[inline(always)]
    pub fn lane(self, l: usize) -> Vec3 {
        Vec3::new(self.x.lane(l), self.y.lane(l), self.z.lane(l))
    }
    /// `(a.x·b.x + a.y·b.y) + a.z·b.z`.
    #[inline(always)]
    pub fn dot(self, b: Self) -> L {
        self.x * b.x + self.y * b.y + self.z * b.z
    }
    /// glam's cross product order (module docs).
    #[inline(always)]
    pub fn cross(self, b: Self) -> Self {
        V3::new(
            self.y * b.z - b.y * self.z,
            self.z * b.x - b.z * self.x,
            self.x * b.y - b.x * self.y,
        )
    }
    /// `sqrt(dot(a, a))`.
    #[inline(always)]
    pub fn length(self) -> L {
        self.dot(self).sqrt()
    }
    /// `a · (1 / length(a))` (glam's `normalize`, no check).
    #[inline(always)]
    pub fn normalize(self) -> Self {
        self * (L::splat(1.0) / self.length())
    }
    /// `if m { a } else { b }` per lane.
    #[inline(always)]
    pub fn select(m: L::M, a: Self, b: Self) -> Self {
        V3::new(
            L::select(m, a.x, b.x),
            L::select(m, a.y, b.y),
            L::select(m, a.z, b.z),
        )
    }
}

impl V3<f32> {
    /// As a `glam::Vec3`.
    #[inline(always)]
    pub fn vec3(self) -> Vec3 {
        Vec3::new(self.x, self.y, self.z)
    }
}

impl From<Vec3> for V3<f32> {
    #[inline(always)]
    fn from(v: Vec3) -> Self {
        V3::new(v.x, v.y, v.z)
    }
}

impl<L: Lane> Add for V3<L> {
    type Output = Self;
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        V3::new(self.x + b.x, self.y + b.y, self.z + b.z)
    }
}

impl<L: Lane> Sub for V3<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        V3::new(self.x - b.x, self.y - b.y, self.z - b.z)
    }
}

impl<L: Lane> Mul<L> for V3<L> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: L) -> Self {
        V3::new(self.x * s, self.y * s, self.z * s)
    }
}

/// The orthonormal pair `(x, y)` completing unit `n` into a right-handed
/// frame `(x, y, n)` (Duff et al. 2017, "Building an orthonormal basis,
/// revisited"):
///
/// ```text
/// s = (n.z >= 0) ? 1 : -1;  a = -1 / (s + n.z);  b = n.x * n.y * a;
/// x = (1 + s * n.x * n.x * a, s * b, -s * n.x);
/// y = (b, s + n.y * n.y * a, -n.y);
/// ```
#[inline(always)]
pub fn orthonormal_basis<L: Lane>(n: V3<L>) -> (V3<L>, V3<L>) {
    let s = L::select(n.z.ge(L::splat(0.0)), L::splat(1.0), L::splat(-1.0));
    let a = L::splat(-1.0) / (s + n.z);
    let b = n.x * n.y * a;
    let x = V3::new(L::splat(1.0) + s * n.x * n.x * a, s * b, -s * n.x);
    let y = V3::new(b, s + n.y * n.y * a, -n.y);
    (x, y)
}
