//! The canonical inputs of one tangent slab (paper §6.1, figure 9, steps
//! 2–3; `docs/transport.md` §1 for the frame), written once over [`Lane`]:
//! the slab frame, the view angles (μ_V, ψ_V) and the depths d, t in
//! optical depths. μ_L comes with the slab ([`super::lightmap::tangent_slab`]).

use super::lane::Lane;
use super::lightmap::Slab;
use super::math::{atan2_f32, clamp};
use super::vec3::{orthonormal_basis, V3};

/// The slab frame: `n` the lit face's outward normal (+y), `z` the light's
/// azimuth in the tangent plane (+z, toward the light), `x = n × z`:
///
/// ```text
/// zt = to_light - n * dot(to_light, n);
/// z  = (dot(zt, zt) > 1e-10) ? normalize(zt) : orthonormal_basis(n).x;
/// x  = cross(n, z);
/// ```
///
/// (light along the normal: any unit tangent; T and c are azimuth-free there).
#[derive(Clone, Copy, Debug, Default)]
pub struct Frame<L> {
    /// `x = n × z`.
    pub x: V3<L>,
    /// The normal.
    pub n: V3<L>,
    /// The light's azimuth.
    pub z: V3<L>,
}

/// [`Frame`] of a normal and the direction toward the light.
#[inline(always)]
pub fn slab_frame<L: Lane>(normal: V3<L>, to_light: V3<L>) -> Frame<L> {
    let n = normal;
    let zt = to_light - n * to_light.dot(n);
    let l2 = zt.dot(zt);
    let z = V3::select(
        l2.gt(L::splat(1e-10)),
        zt.normalize(),
        orthonormal_basis(n).0,
    );
    Frame {
        x: n.cross(z),
        n,
        z,
    }
}

/// The canonical inputs (μ_V, ψ_V) of a radiance direction `u` in a slab
/// frame: `μ_V = clamp(u·n, −1, 1)`, `ψ_V = atan2_f32(u·x, u·z)`.
#[inline(always)]
pub fn view_angles<L: Lane>(u: V3<L>, f: &Frame<L>) -> (L, L) {
    let mu_v = clamp(u.dot(f.n), L::splat(-1.0), L::splat(1.0));
    (mu_v, atan2_f32(u.dot(f.x), u.dot(f.z)))
}

/// The canonical inputs of one tangent slab.
#[derive(Clone, Copy, Debug, Default)]
pub struct SlabInputs<L> {
    /// The slab frame.
    pub frame: Frame<L>,
    /// `d_N = (c′ − p)·N`, m (unclamped: the foot of p on the lit face uses it).
    pub depth: L,
    /// μ_V.
    pub mu_v: L,
    /// ψ_V, radians in [−π, π].
    pub psi_v: L,
    /// d, optical depths: `clamp(d_N, 0, t_N)·κ`.
    pub d_tau: L,
    /// t, optical depths: `t_N·κ` (`max(t_N, d_N)·κ` with `extend`).
    pub t_tau: L,
}

/// The inputs of the shading point `p` seen along `u` in `slab`:
///
/// ```text
/// d_N = dot(c' - p, N);  t_N' = max(t_N, 0);  t_m = extend ? max(t_N', d_N) : t_N';
/// d = clamp(d_N, 0, t_m) * kappa;  t = t_m * kappa;  (mu_V, psi_V) = view_angles(u, frame)
/// ```
#[inline(always)]
pub fn slab_inputs<L: Lane>(
    slab: &Slab<L>,
    to_light: V3<L>,
    p: V3<L>,
    u: V3<L>,
    kappa: f32,
    extend: bool,
) -> SlabInputs<L> {
    let frame = slab_frame(slab.normal, to_light);
    let depth = (slab.point - p).dot(slab.normal);
    let tk = slab.thickness.max(L::splat(0.0));
    let t_m = if extend { tk.max(depth) } else { tk };
    let d_m = clamp(depth, L::splat(0.0), t_m);
    let (mu_v, psi_v) = view_angles(u, &frame);
    SlabInputs {
        frame,
        depth,
        mu_v,
        psi_v,
        d_tau: d_m * kappa,
        t_tau: t_m * kappa,
    }
}
