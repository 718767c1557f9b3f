//! The orthographic light camera: an orthonormal light frame fitted to the
//! cloud's bounds along the sun direction.
//!
//! # Axes (all unit vectors in world space)
//! - `z_axis = −to_sun`: the light's **propagation** direction. Depth `z`
//!   is measured along it, in metres, from the *near plane* `z = 0`, which
//!   lies one level-0 texel before the first corner of the cloud's bounding
//!   box; depths inside the cloud are therefore ≥ one texel.
//! - `x_axis`, `y_axis`: the map's columns and rows, from the branch-free
//!   orthonormal basis of Duff et al. (2017, "Building an orthonormal basis,
//!   revisited", JCGT 6(1)) applied to `n = z_axis`, in f32:
//!   ```text
//!   s = (n.z >= 0) ? 1 : -1;
//!   a = -1 / (s + n.z);
//!   b = n.x * n.y * a;
//!   x_axis = (1 + s * n.x * n.x * a, s * b, -s * n.x);
//!   y_axis = (b, s + n.y * n.y * a, -n.y);
//!   ```
//!   `(x_axis, y_axis, z_axis)` is right-handed.
//!
//! # Light space
//! For a world point `p`, with `q = p − origin`:
//! `light = (q·x_axis, q·y_axis, q·z_axis)` in metres (each dot product
//! computed `((qx·ax + qy·ay) + qz·az)` in f32), and the texture coordinate
//! is `uv = (light.x / (width·texel), light.y / (height·texel))` (multiplied
//! by the stored reciprocals). The inverse is `origin + x·x_axis + y·y_axis +
//! z·z_axis`. Level-0 texel `(i, j)` covers `x ∈ [i·texel, (i+1)·texel)`,
//! `y ∈ [j·texel, (j+1)·texel)`; its ray starts at light `((i + 0.5)·texel,
//! (j + 0.5)·texel, 0)` and travels along `z_axis`.
//!
//! # Fit
//! The points to enclose — the mesh vertices (tightest: the mesh lies in
//! their convex hull), or the 8 corners of a bounding box
//! ([`box_corners`]) — are projected (in f64) onto the axes; only their
//! extents along each axis are used.
//! Texels are square: `texel = max(extent_x / (width − 2), extent_y /
//! (height − 2))`, so the points' shadow fits inside the map with at least
//! one empty texel on every side (clamp-to-edge then reads "no cloud"
//! outside the map). The window is centred on the projected extent. Any `width, height
//! ≥ 4` works, power of two or not (see the pyramid docs for what
//! non-power-of-two sizes do to coarse levels); the default is 512².

use crate::shader::V3;
use glam::{Vec2, Vec3};

/// Smallest accepted map size along either axis.
pub const MIN_RESOLUTION: usize = 4;
/// Largest accepted map size along either axis.
pub const MAX_RESOLUTION: usize = 16384;

/// An orthographic light camera (module docs for every convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightFrame {
    /// Unit vector toward the sun (the opposite of propagation).
    pub to_sun: Vec3,
    /// Map columns (light-space x).
    pub x_axis: Vec3,
    /// Map rows (light-space y).
    pub y_axis: Vec3,
    /// Propagation direction, `−to_sun`; depth axis.
    pub z_axis: Vec3,
    /// World position of light-space `(0, 0, 0)`: the map corner on the near plane.
    pub origin: Vec3,
    /// Level-0 texel size in metres (square texels).
    pub texel: f32,
    /// Level-0 texels along x.
    pub width: usize,
    /// Level-0 texels along y.
    pub height: usize,
    /// `1 / (width · texel)`.
    pub inv_extent_x: f32,
    /// `1 / (height · texel)`.
    pub inv_extent_y: f32,
}

/// The orthonormal pair `(x, y)` completing unit `n` into a right-handed
/// frame `(x, y, n)`, by the f32 formula of the module docs.
#[inline]
pub fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let (x, y) = crate::shader::vec3::orthonormal_basis(V3::from(n));
    (x.vec3(), y.vec3())
}

/// The 8 corners of the box `[lo, hi]` (corner `k` takes `hi` on axis `a`
/// where bit `a` of `k` is set).
pub fn box_corners(lo: Vec3, hi: Vec3) -> [Vec3; 8] {
    std::array::from_fn(|k| {
        Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        )
    })
}

/// `((a.x·b.x + a.y·b.y) + a.z·b.z)` in f32, the dot product order of the docs.
#[inline(always)]
pub fn dot3(a: Vec3, b: Vec3) -> f32 {
    V3::from(a).dot(V3::from(b))
}

impl LightFrame {
    /// Fits the light camera around `points` (mesh vertices or
    /// [`box_corners`]) for a sun toward `to_sun` (any non-zero length) at
    /// `width × height` texels.
    ///
    /// Errors (naming the parameter and the fix) for a zero or non-finite
    /// sun direction, no points or a non-finite one, points whose shadow is a
    /// point, or a size outside `[MIN_RESOLUTION, MAX_RESOLUTION]`.
    pub fn fit(points: &[Vec3], to_sun: Vec3, width: usize, height: usize) -> crate::Result<Self> {
        use crate::Error;
        for (name, n) in [("light map width", width), ("light map height", height)] {
            if !(MIN_RESOLUTION..=MAX_RESOLUTION).contains(&n) {
                return Err(Error::arg(
                    name,
                    format!("{n} texels is outside [{MIN_RESOLUTION}, {MAX_RESOLUTION}]"),
                    "use e.g. 512 (any size in range, power of two or not)",
                ));
            }
        }
        let len = to_sun.length();
        if !len.is_finite() || len < 1e-12 || !to_sun.is_finite() {
            return Err(Error::arg(
                "sun direction",
                format!("{to_sun} is not a finite non-zero vector"),
                "give the direction toward the sun, e.g. (0.3, 0.5, 0.8)",
            ));
        }
        if points.is_empty() {
            return Err(Error::arg(
                "cloud bounds",
                "no points to enclose",
                "pass the mesh vertices or the 8 corners of its bounding box",
            ));
        }
        if let Some(p) = points.iter().find(|p| !p.is_finite()) {
            return Err(Error::arg(
                "cloud bounds",
                format!("point {p} is not finite"),
                "pass finite mesh vertices or bounding-box corners",
            ));
        }
        let to_sun = to_sun / len;
        let z_axis = -to_sun;
        let (x_axis, y_axis) = orthonormal_basis(z_axis);
        let axes = [x_axis, y_axis, z_axis];
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            let c = [p.x as f64, p.y as f64, p.z as f64];
            for (a, axis) in axes.iter().enumerate() {
                let d = c[0] * axis.x as f64 + c[1] * axis.y as f64 + c[2] * axis.z as f64;
                lo[a] = lo[a].min(d);
                hi[a] = hi[a].max(d);
            }
        }
        let ex = hi[0] - lo[0];
        let ey = hi[1] - lo[1];
        let texel = (ex / (width - 2) as f64).max(ey / (height - 2) as f64);
        if !(texel.is_finite() && texel > 0.0) {
            return Err(Error::arg(
                "cloud bounds",
                "the points seen from the sun cover no area",
                "pass the vertices or bounds of a cloud with non-zero extent",
            ));
        }
        let x0 = 0.5 * (lo[0] + hi[0]) - 0.5 * width as f64 * texel;
        let y0 = 0.5 * (lo[1] + hi[1]) - 0.5 * height as f64 * texel;
        let z0 = lo[2] - texel;
        let origin = Vec3::new(
            (x_axis.x as f64 * x0 + y_axis.x as f64 * y0 + z_axis.x as f64 * z0) as f32,
            (x_axis.y as f64 * x0 + y_axis.y as f64 * y0 + z_axis.y as f64 * z0) as f32,
            (x_axis.z as f64 * x0 + y_axis.z as f64 * y0 + z_axis.z as f64 * z0) as f32,
        );
        let texel = texel as f32;
        Ok(LightFrame {
            to_sun,
            x_axis,
            y_axis,
            z_axis,
            origin,
            texel,
            width,
            height,
            inv_extent_x: 1.0 / (width as f32 * texel),
            inv_extent_y: 1.0 / (height as f32 * texel),
        })
    }

    /// World point → light space `(x, y, depth)` in metres (module docs).
    #[inline]
    pub fn to_light(&self, p: Vec3) -> Vec3 {
        let q = p - self.origin;
        Vec3::new(
            dot3(q, self.x_axis),
            dot3(q, self.y_axis),
            dot3(q, self.z_axis),
        )
    }

    /// Light space `(x, y, depth)` → world point (module docs).
    #[inline]
    pub fn to_world(&self, l: Vec3) -> Vec3 {
        self.origin + self.x_axis * l.x + self.y_axis * l.y + self.z_axis * l.z
    }

    /// Normalised texture coordinate of a light-space point.
    #[inline]
    pub fn uv(&self, l: Vec3) -> Vec2 {
        Vec2::new(l.x * self.inv_extent_x, l.y * self.inv_extent_y)
    }

    /// Start point (on the near plane) of the ray of level-0 texel `(i, j)`;
    /// the ray travels along `z_axis`.
    #[inline]
    pub fn texel_ray_origin(&self, i: usize, j: usize) -> Vec3 {
        let x = (i as f32 + 0.5) * self.texel;
        let y = (j as f32 + 0.5) * self.texel;
        self.to_world(Vec3::new(x, y, 0.0))
    }

    /// The uniforms the shader's light-map queries read
    /// ([`crate::shader::lightmap::LightView`]).
    pub fn view(&self) -> crate::shader::lightmap::LightView {
        crate::shader::lightmap::LightView {
            origin: self.origin,
            x_axis: self.x_axis,
            y_axis: self.y_axis,
            z_axis: self.z_axis,
            to_sun: self.to_sun,
            inv_extent_x: self.inv_extent_x,
            inv_extent_y: self.inv_extent_y,
            inv_texel: self.inv_texel(),
        }
    }

    /// `1 / texel`, the factor the level of detail uses.
    #[inline]
    pub fn inv_texel(&self) -> f32 {
        1.0 / self.texel
    }
}
