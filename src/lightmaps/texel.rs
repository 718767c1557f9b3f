//! The level-0 texel of the light maps and its build rule (shared by the
//! ray-cast build in [`super::maps`] and the rasteriser in [`super::raster`]).

use super::caster::{Crossing, Hypertexture};
use super::frame::dot3;
use crate::geometry::noise::FbmCache;
use crate::shader::lightmap::channel;
use glam::Vec3;

/// A texel: the 8 premultiplied channels of [`channel`].
pub type Texel = [f32; channel::COUNT];

/// Level-0 texel for one ray from its sorted crossings (the build rule).
pub(crate) fn resolve_texel(
    origin: Vec3,
    dir: Vec3,
    to_sun: Vec3,
    crossings: &[Crossing],
    hyper: Option<(&Hypertexture<'_>, f32)>,
    cache: &mut FbmCache,
) -> Texel {
    let n = crossings.len();
    if n < 2 {
        return [0.0; channel::COUNT];
    }
    let mut z_min = crossings[0].t;
    let mut normal_raw = crossings[0].normal;
    let z_max = crossings[n - 1].t;
    if let Some((h, key)) = hyper {
        let mut found = None;
        for pair in crossings.chunks_exact(2) {
            let entry = pair[0].t;
            let len = pair[1].t - entry;
            if let Some(z) =
                h.march_interval_cached(origin + dir * entry, entry, dir, len, key, cache)
            {
                found = Some((z, pair[0].normal));
                break;
            }
        }
        match found {
            Some((z, nrm)) => {
                z_min = z;
                normal_raw = nrm;
            }
            None => return [0.0; channel::COUNT],
        }
    }
    let mut nrm = normal_raw.normalize_or(to_sun);
    if dot3(nrm, dir) > 0.0 {
        nrm = -nrm;
    }
    [z_min, z_max, n as f32, 1.0, nrm.x, nrm.y, nrm.z, 1.0]
}
