//! §8.1 Pixel: the eye ray of a pixel, the ground plane, the cloud segments
//! front to back, aerial perspective and the composite over the background.

use glam::Vec3;

use super::lights::shade_ground;
use super::march::{shade_ms, shade_segment, MsRequest};
use super::{Kernel, PixelOut, MAX_SEGMENTS, MIN_TRANSMITTANCE};
use crate::geometry::bvh::Ray;
use crate::render::post::aerial_perspective;

/// A pinhole camera: pixel (x, y) (origin top left) maps to a ray.
#[derive(Clone, Copy, Debug)]
pub struct CameraRig {
    /// Eye position.
    pub origin: Vec3,
    /// Unit forward axis.
    pub forward: Vec3,
    /// Unit right axis.
    pub right: Vec3,
    /// Unit up axis (orthogonal to forward and right).
    pub up: Vec3,
    /// tan(fov_y / 2).
    pub tan_half_fov: f32,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl CameraRig {
    /// The rig of a camera at `position` looking at `look_at`; `None` when the
    /// axes are degenerate (look_at = position, or up parallel to the view).
    pub fn new(
        position: Vec3,
        look_at: Vec3,
        up: Vec3,
        fov_deg: f32,
        width: u32,
        height: u32,
    ) -> Option<CameraRig> {
        let forward = (look_at - position).normalize_or_zero();
        let right = forward.cross(up).normalize_or_zero();
        if forward == Vec3::ZERO || right == Vec3::ZERO || width == 0 || height == 0 {
            return None;
        }
        let up = right.cross(forward);
        Some(CameraRig {
            origin: position,
            forward,
            right,
            up,
            tan_half_fov: (fov_deg.to_radians() * 0.5).tan(),
            width,
            height,
        })
    }
}

/// Unit eye-ray direction through the centre of pixel (x, y): NDC
/// `sx = (2(x + ½)/W − 1)·aspect·tan(fov/2)`, `sy = (1 − 2(y + ½)/H)·tan(fov/2)`.
#[inline]
pub fn camera_ray(cam: &CameraRig, x: u32, y: u32) -> Vec3 {
    let aspect = cam.width as f32 / cam.height as f32;
    let sx = (2.0 * (x as f32 + 0.5) / cam.width as f32 - 1.0) * aspect * cam.tan_half_fov;
    let sy = (1.0 - 2.0 * (y as f32 + 0.5) / cam.height as f32) * cam.tan_half_fov;
    (cam.forward + cam.right * sx + cam.up * sy).normalize()
}

/// Distance along the eye ray `o + t·dir` to the ground plane, `∞` when
/// there is none or the ray does not reach it (`t ≤ 0`).
#[inline]
pub fn ground_distance(k: &Kernel, o: Vec3, dir: Vec3) -> f32 {
    match k.params.ground {
        Some((h, _)) if dir.y != 0.0 => {
            let t = (h - o.y) / dir.y;
            if t > 0.0 {
                t
            } else {
                f32::INFINITY
            }
        }
        _ => f32::INFINITY,
    }
}

/// The eye ray's segments through the mesh, front to back: up to
/// [`MAX_SEGMENTS`] `(t_in, t_out)` pairs, each ended at `t_ground`. `visit`
/// receives each pair and returns whether the walk goes on (the kernel stops
/// at its transmittance cut-off; the GPU's input builder takes them all).
///
/// A segment starts at an entering crossing and ends at an exiting one; the
/// next entry is searched from just past the exit ([`reentry_gap`]), since
/// the ray may leave one lobe of the mesh and enter the next within a
/// centimetre. A ray through an edge or vertex of the silhouette (a graze)
/// hits an entering and an exiting triangle at one `t`, and the closest hit
/// is either: an
/// exit met while looking for an entry is stepped over, and an entry met
/// while looking for an exit replaces the segment's start (the ray was
/// outside after the graze). Without this one graze would swap inside and
/// outside for the rest of the ray, and a pixel in front of a thick body
/// would see through it. At most [`MAX_GRAZES`] are corrected per ray; then
/// the hit is taken as it comes.
#[inline]
pub fn eye_segments(
    k: &Kernel,
    o: Vec3,
    dir: Vec3,
    t_ground: f32,
    mut visit: impl FnMut(f32, f32) -> bool,
) {
    let bvh = k.cloud.bvh();
    let mut t = 0.0f32;
    let mut inside = k.params.camera_inside;
    let mut grazes = 0usize;
    'segments: for _ in 0..MAX_SEGMENTS {
        let mut t_in = if inside {
            t
        } else {
            loop {
                let ray = Ray::new(o + dir * t, dir);
                match bvh.closest_hit(&ray, f32::INFINITY) {
                    Some(h) if h.entering || grazes == MAX_GRAZES => break t + h.t,
                    Some(h) => {
                        grazes += 1;
                        let t_hit = t + h.t;
                        t = t_hit + reentry_gap(t_hit);
                    }
                    None => break 'segments,
                }
            }
        };
        let t_out = loop {
            if t_in >= t_ground {
                break 'segments;
            }
            let eps = 1e-2 + 1e-5 * t_in;
            let ray = Ray::new(o + dir * (t_in + eps), dir);
            match bvh.closest_hit(&ray, f32::INFINITY) {
                Some(h) if !h.entering || grazes == MAX_GRAZES => {
                    break (t_in + eps + h.t).min(t_ground)
                }
                Some(h) => {
                    grazes += 1;
                    t_in = t_in + eps + h.t;
                }
                None => break (t_in + eps).min(t_ground),
            }
        };
        if !visit(t_in, t_out) {
            break;
        }
        t = t_out + reentry_gap(t_out);
        inside = false;
    }
}

/// Grazes of the silhouette (see [`eye_segments`]) corrected per eye ray.
pub const MAX_GRAZES: usize = 4;

/// How far past an exit (or a stepped-over graze) at `t` the search for the
/// next entry starts: about a dozen f32 steps of `t`, so that a surface the
/// ray re-enters a centimetre later (two lobes of the mesh almost touching)
/// is found. Hitting the exit's own triangle again is harmless: that hit
/// is an exit, stepped over as a graze.
#[inline]
fn reentry_gap(t: f32) -> f32 {
    1e-4 + 1e-6 * t
}

/// The whole pixel: eye ray, ground plane first, cloud segments, aerial
/// perspective, composite over the background.
pub fn shade_pixel(k: &Kernel, x: u32, y: u32) -> PixelOut {
    shade_pixel_with(k, x, y, |reqs, dir, out| {
        for r in reqs {
            shade_ms(k, r, dir, out, None);
        }
    })
}

/// The segments' multiple-scattering requests of one pixel, front to back
/// (at most [`MAX_SEGMENTS`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct MsRequests {
    reqs: [MsRequest; MAX_SEGMENTS],
    n: usize,
}

impl MsRequests {
    /// The requests, front to back.
    pub fn as_slice(&self) -> &[MsRequest] {
        &self.reqs[..self.n]
    }
}

/// [`shade_pixel`] with the multiple scattering left to `ms`: it receives
/// the segments' requests front to back, the eye-ray direction and the
/// pixel's output (single scattering done), and fills `groups`, `search`,
/// `has_ms` and `ms_point` before the composite. [`shade_pixel`]'s `ms`
/// runs [`shade_ms`] on each request in order; the order of the f32
/// operations on every output is that of a march that searched segment by
/// segment (a segment's searches read nothing the march writes).
pub fn shade_pixel_with(
    k: &Kernel,
    x: u32,
    y: u32,
    ms: impl FnOnce(&[MsRequest], Vec3, &mut PixelOut),
) -> PixelOut {
    let prm = &k.params;
    let o = k.camera.origin;
    let dir = camera_ray(&k.camera, x, y);
    let mut out = PixelOut::default();
    let t_ground = ground_distance(k, o, dir);
    let mut trans = 1.0f32;
    let mut t_first = f32::INFINITY;
    let mut reqs = MsRequests::default();
    eye_segments(k, o, dir, t_ground, |t_in, t_out| {
        t_first = t_first.min(t_in);
        if let Some(r) = shade_segment(k, o, dir, t_in, t_out, &mut trans, &mut out) {
            reqs.reqs[reqs.n] = r;
            reqs.n += 1;
        }
        trans >= MIN_TRANSMITTANCE
    });
    ms(reqs.as_slice(), dir, &mut out);
    out.alpha = 1.0 - trans;
    let cloud: Vec3 = out.single + out.groups.iter().copied().sum::<Vec3>();
    let (to_sun, e_sun) = k
        .lights
        .first()
        .map_or((Vec3::Y, Vec3::ZERO), |s| (s.to_light, s.irradiance));
    let aerial = |l: Vec3, dist: f32, a: f32| -> Vec3 {
        match &prm.aerial {
            Some(ap) => {
                let lin = aerial_perspective(Vec3::ZERO, dist, dir, to_sun, e_sun, ap);
                let fex = aerial_perspective(Vec3::ONE, dist, dir, to_sun, e_sun, ap) - lin;
                l * fex + lin * a
            }
            None => l,
        }
    };
    let behind = match prm.ground {
        Some((_, albedo)) if t_ground.is_finite() => {
            aerial(shade_ground(k, o + dir * t_ground, albedo), t_ground, 1.0)
        }
        _ => prm.background,
    };
    let front = if t_first.is_finite() {
        aerial(cloud, t_first, out.alpha)
    } else {
        Vec3::ZERO
    };
    let rgb = front + behind * trans;
    out.rgb = if rgb.is_finite() {
        rgb.max(Vec3::ZERO)
    } else {
        Vec3::ZERO
    };
    out
}
