//! The fast path for meshes: the level-0 maps by *rasterising* the mesh from
//! the light, as the paper's GPU does, instead of casting one BVH ray per
//! texel. Same per-texel rule (first entry, last exit, crossings, the
//! Hypertexture march), same results up to sub-texel snapping, ~25× faster
//! (docs/performance.md).
//!
//! # Rule (a GPU rasteriser's, written out)
//! - Vertices are projected on the light frame in f64; x and y, in level-0
//!   texels, are **snapped to 1/256 texel** (8 sub-texel bits, as GPUs do) and
//!   held as integers, so edge functions are exact.
//! - A triangle covers texel `(i, j)` when the texel centre
//!   `((i + ½)·256, (j + ½)·256)` is strictly inside it, or on an edge that
//!   passes the tie rule (`dy < 0`, or `dy = 0` and `dx > 0`, for the edge
//!   vector `d` of the triangle oriented counter-clockwise in light space):
//!   of two triangles sharing an edge from opposite sides exactly one owns
//!   the centres on it, so a closed mesh gives an even number of fragments
//!   per texel (watertight).
//! - A fragment's depth is the triangle's plane interpolated at the texel
//!   centre with the exact (integer) barycentric weights, in f64, rounded to
//!   f32. It *enters* the cloud when the triangle faces the sun (its
//!   light-space signed area is negative: the outward normal has
//!   `n·z_axis < 0`); edge-on triangles (zero area) give no fragment.
//! - Per texel, fragments are sorted by (depth, triangle index) and repaired
//!   exactly like [`crate::geometry::Bvh::crossings`]: of two consecutive
//!   entries the first is kept, of two exits the last, a trailing entry is
//!   dropped. The crossings then go through the same per-texel rule as the
//!   ray-cast build (`LightMaps::build`).
//! - Normals: [`NormalMode::Smooth`] interpolates the corner normals
//!   ([`super::mesh_caster::corner_normals`]) with the same barycentric weights (falling back to the face
//!   normal where it would face the wrong way); `Flat` uses face normals.
//!
//! Rows are processed in bands of 8 in parallel; each band sees its
//! triangles in index order and sorts with a total order, so the result is
//! bit-identical for any thread count.

use super::caster::{Crossing, Hypertexture};
use super::frame::LightFrame;
use super::mesh_caster::{corner_normals, smooth_normal, NormalMode};
use super::texel::{resolve_texel, Texel};
use crate::geometry::noise::FbmCache;
use crate::geometry::Mesh;
use glam::Vec3;

/// Sub-texel resolution of the snapped vertex coordinates.
pub const SUBTEXEL: i64 = 256;
/// Rows per parallel work item.
const BAND: usize = 8;

#[derive(Clone, Copy)]
struct Vert {
    x: i64,
    y: i64,
    z: f64,
}

#[derive(Clone, Copy)]
struct Frag {
    texel: u32,
    tri: u32,
    z: f32,
    entering: bool,
    /// Barycentric weights of the triangle's vertices in mesh order.
    bary: [f32; 3],
}

const EMPTY_FRAG: Frag = Frag {
    texel: 0,
    tri: 0,
    z: 0.0,
    entering: false,
    bary: [0.0; 3],
};

#[inline]
fn edge(a: Vert, b: Vert, px: i64, py: i64) -> i64 {
    (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x)
}

#[inline]
fn owns_zero(a: Vert, b: Vert) -> bool {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    dy < 0 || (dy == 0 && dx > 0)
}

#[inline]
fn inside(e: i64, a: Vert, b: Vert) -> bool {
    e > 0 || (e == 0 && owns_zero(a, b))
}

/// `ceil(n / d)` for `d > 0`.
#[inline]
fn ceil_div(n: i64, d: i64) -> i64 {
    -((-n).div_euclid(d))
}

/// The mesh vertices on `frame`: x and y in level-0 texels snapped to
/// 1/[`SUBTEXEL`] (as integers), the depth z along the light in f64 (the
/// module docs' first rule; the GPU's raster passes start from the same).
pub fn project(mesh: &Mesh, frame: &LightFrame) -> Vec<(i64, i64, f64)> {
    let o = frame.origin.as_dvec3();
    let (ax, ay, az) = (
        frame.x_axis.as_dvec3(),
        frame.y_axis.as_dvec3(),
        frame.z_axis.as_dvec3(),
    );
    let scale = SUBTEXEL as f64 / frame.texel as f64;
    mesh.positions
        .iter()
        .map(|p| {
            let q = p.as_dvec3() - o;
            (
                (q.dot(ax) * scale).round() as i64,
                (q.dot(ay) * scale).round() as i64,
                q.dot(az),
            )
        })
        .collect()
}

/// Rasterises `mesh` into level-0 texels and the crossings map for `frame`
/// (see the module docs). `frame` should be fitted to the mesh vertices.
pub fn rasterize(
    mesh: &Mesh,
    frame: &LightFrame,
    mode: NormalMode,
    hypertexture: Option<&Hypertexture<'_>>,
) -> (Vec<Texel>, Vec<u32>) {
    let hyper = hypertexture.map(|m| (m, m.density.iso_bound(m.rho0)));
    raster_texels(mesh, frame, mode, [0.0f32; 8], &|origin, cross, cells| {
        resolve_texel(origin, frame.z_axis, frame.to_sun, cross, hyper, cells)
    })
}

/// The rasteriser's fragments, sorted and repaired into each covered
/// texel's crossings (the module docs), handed to `rule` per texel with the
/// texel ray's origin and a worker's noise-cell cache; texels no fragment
/// covers hold `empty`. Returns the texels and the crossing counts.
pub(crate) fn raster_texels<T: Copy + Send + Sync>(
    mesh: &Mesh,
    frame: &LightFrame,
    mode: NormalMode,
    empty: T,
    rule: &(dyn Fn(Vec3, &[Crossing], &mut FbmCache) -> T + Sync),
) -> (Vec<T>, Vec<u32>) {
    use rayon::prelude::*;
    let (w, h) = (frame.width, frame.height);
    let verts: Vec<Vert> = project(mesh, frame)
        .into_iter()
        .map(|(x, y, z)| Vert { x, y, z })
        .collect();
    let vn = match mode {
        NormalMode::Smooth => corner_normals(mesh),
        NormalMode::Flat => Vec::new(),
    };
    let half = SUBTEXEL / 2;
    // Bin triangles by the bands of rows whose texel centres they may cover.
    let bands = h.div_ceil(BAND);
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); bands];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let v = tri.map(|k| verts[k as usize]);
        let ymin = v[0].y.min(v[1].y).min(v[2].y);
        let ymax = v[0].y.max(v[1].y).max(v[2].y);
        let j0 = ceil_div(ymin - half, SUBTEXEL).max(0);
        let j1 = (ymax - half).div_euclid(SUBTEXEL).min(h as i64 - 1);
        if j0 > j1 {
            continue;
        }
        for bin in &mut bins[j0 as usize / BAND..=j1 as usize / BAND] {
            bin.push(t as u32);
        }
    }
    let mut texels = vec![empty; w * h];
    let mut crossings = vec![0u32; w * h];
    texels
        .par_chunks_mut(w * BAND)
        .zip(crossings.par_chunks_mut(w * BAND))
        .enumerate()
        .for_each_init(
            || {
                (
                    Vec::<Frag>::new(),
                    Vec::<Frag>::new(),
                    Vec::<u32>::new(),
                    Vec::<Frag>::new(),
                    Vec::<Crossing>::new(),
                    FbmCache::default(),
                )
            },
            |(frags, sorted, starts, run, cross, cells), (b, (trow, xrow))| {
                let row0 = b * BAND;
                let rows = trow.len() / w;
                frags.clear();
                for &t in &bins[b] {
                    let tri = mesh.triangles[t as usize];
                    let (va, mut vb, mut vc) = (
                        verts[tri[0] as usize],
                        verts[tri[1] as usize],
                        verts[tri[2] as usize],
                    );
                    let area = edge(va, vb, vc.x, vc.y);
                    if area == 0 {
                        continue;
                    }
                    // Orient counter-clockwise in light space; remember
                    // which mesh vertex each weight belongs to.
                    let entering = area < 0;
                    let (ib, ic) = if entering { (2usize, 1usize) } else { (1, 2) };
                    if entering {
                        std::mem::swap(&mut vb, &mut vc);
                    }
                    let area = area.abs();
                    let xmin = va.x.min(vb.x).min(vc.x);
                    let xmax = va.x.max(vb.x).max(vc.x);
                    let ymin = va.y.min(vb.y).min(vc.y);
                    let ymax = va.y.max(vb.y).max(vc.y);
                    let i0 = ceil_div(xmin - half, SUBTEXEL).max(0);
                    let i1 = (xmax - half).div_euclid(SUBTEXEL).min(w as i64 - 1);
                    let j0 = ceil_div(ymin - half, SUBTEXEL).max(row0 as i64);
                    let j1 = (ymax - half)
                        .div_euclid(SUBTEXEL)
                        .min((row0 + rows) as i64 - 1);
                    let inv_area = 1.0 / area as f64;
                    for j in j0..=j1 {
                        let py = j * SUBTEXEL + half;
                        for i in i0..=i1 {
                            let px = i * SUBTEXEL + half;
                            let e0 = edge(vb, vc, px, py); // weight of a
                            let e1 = edge(vc, va, px, py); // weight of b
                            let e2 = edge(va, vb, px, py); // weight of c
                            if !(inside(e0, vb, vc) && inside(e1, vc, va) && inside(e2, va, vb)) {
                                continue;
                            }
                            let (wa, wb, wc) = (
                                e0 as f64 * inv_area,
                                e1 as f64 * inv_area,
                                e2 as f64 * inv_area,
                            );
                            let z = wa * va.z + wb * vb.z + wc * vc.z;
                            let mut bary = [0.0f32; 3];
                            bary[0] = wa as f32;
                            bary[ib] = wb as f32;
                            bary[ic] = wc as f32;
                            frags.push(Frag {
                                texel: ((j as usize - row0) * w + i as usize) as u32,
                                tri: t,
                                z: z as f32,
                                entering,
                                bary,
                            });
                        }
                    }
                }
                // Counting sort by texel (stable: triangle order kept), then
                // each texel's few fragments by (depth, triangle).
                let n_tex = trow.len();
                starts.clear();
                starts.resize(n_tex + 1, 0);
                for f in frags.iter() {
                    starts[f.texel as usize + 1] += 1;
                }
                for t in 0..n_tex {
                    starts[t + 1] += starts[t];
                }
                sorted.clear();
                sorted.resize(frags.len(), frags.first().copied().unwrap_or(EMPTY_FRAG));
                {
                    let mut fill = starts[..n_tex].to_vec();
                    for f in frags.iter() {
                        let slot = &mut fill[f.texel as usize];
                        sorted[*slot as usize] = *f;
                        *slot += 1;
                    }
                }
                for texel in 0..n_tex {
                    let run_frags = &mut sorted[starts[texel] as usize..starts[texel + 1] as usize];
                    if run_frags.is_empty() {
                        continue;
                    }
                    run_frags.sort_unstable_by(|p, q| p.z.total_cmp(&q.z).then(p.tri.cmp(&q.tri)));
                    // The alternation repair of Bvh::crossings.
                    run.clear();
                    for f in run_frags.iter() {
                        if let Some(last) = run.last_mut() {
                            let last: &mut Frag = last;
                            if last.entering == f.entering {
                                if !f.entering {
                                    *last = *f;
                                }
                                continue;
                            }
                        }
                        run.push(*f);
                    }
                    if run.last().is_some_and(|f| f.entering) {
                        run.pop();
                    }
                    // Normals only where the per-texel rule can read them:
                    // entries (and a leading exit), never the other exits.
                    cross.clear();
                    for (k, f) in run.iter().enumerate() {
                        let normal = if f.entering || k == 0 {
                            match mode {
                                NormalMode::Smooth => smooth_normal(
                                    mesh,
                                    &vn,
                                    f.tri as usize,
                                    f.bary,
                                    frame.z_axis,
                                    f.entering,
                                ),
                                NormalMode::Flat => {
                                    let [a, b, c] = mesh.corners(f.tri as usize);
                                    (b - a).cross(c - a).normalize_or_zero()
                                }
                            }
                        } else {
                            Vec3::ZERO
                        };
                        cross.push(Crossing { t: f.z, normal });
                    }
                    let (i, j) = (texel % w, row0 + texel / w);
                    trow[texel] = rule(frame.texel_ray_origin(i, j), cross, cells);
                    xrow[texel] = cross.len() as u32;
                }
            },
        );
    (texels, crossings)
}
