//! Ray queries on a closed triangle mesh: closest hit, occlusion, every
//! crossing along a ray with entry/exit classification, point containment
//! and closest-point distance.
//!
//! The hierarchy is an obvhs BVH2 (PLOC build, no spatial splits so every
//! triangle sits in exactly one leaf and is reported at most once per ray; the
//! obvhs build is single-threaded here, hence deterministic). Triangles are
//! copied in leaf order for cache locality.
//!
//! ## Watertightness and crossing repair
//! obvhs's own Möller–Trumbore test is not watertight: a ray through a shared
//! edge can miss both triangles. We use instead the watertight test of Woop,
//! Benthin & Wald (JCGT 2013) in f32, with an f64 fallback when an edge
//! function is exactly zero. It never lets a ray slip between two triangles,
//! but a ray through an edge or vertex hits *every* triangle sharing it. So
//! [`Bvh::crossings`]:
//! 1. classifies each hit by the sign of `dir · n` against the outward normal
//!    (`entering` when negative), never by parity, so one bad hit cannot flip
//!    the classification of the hits after it;
//! 2. sorts by `t` and merges consecutive hits of the same kind closer than
//!    `1e-6 ×` the mesh's bounding diagonal (edge/vertex double hits);
//! 3. enforces alternation: of two consecutive entries the first is kept (it
//!    bounds the medium from the near side), of two consecutive exits the
//!    last is kept (the far side); a trailing entry, which on a closed mesh
//!    means a missed exit, is dropped. A leading exit is legitimate: the ray
//!    starts inside.
//!
//! The number of hits so repaired (beyond the expected edge doubles) is
//! returned, so callers can map where the mesh or the arithmetic misbehaves.

use glam::{DVec3, Vec3, Vec3A};
use obvhs::bvh2::Bvh2;
use obvhs::BvhBuildParams;

use super::mesh::Mesh;

/// A ray: `origin + t · dir`, `t ≥ 0`. `dir` need not be unit length; `t`
/// is then in units of `|dir|` (use a unit `dir` for metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin, metres.
    pub origin: Vec3,
    /// Direction of propagation.
    pub dir: Vec3,
}

impl Ray {
    /// A ray from `origin` along `dir`.
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Ray { origin, dir }
    }

    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}

/// The closest intersection of a ray with the mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Unit outward geometric normal of the hit triangle.
    pub normal: Vec3,
    /// Index of the triangle in the original [`Mesh`].
    pub triangle: u32,
    /// True when the ray enters the volume there (`dir · normal < 0`).
    pub entering: bool,
}

/// One crossing of the mesh surface along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// Ray parameter of the crossing.
    pub t: f32,
    /// True when the ray enters the volume, false when it leaves.
    pub entering: bool,
    /// Index of the crossed triangle in the original [`Mesh`].
    pub triangle: u32,
}

/// Per-ray constants of the watertight test (Woop et al. 2013, §3).
#[derive(Clone, Copy)]
pub(super) struct WoopRay {
    org: Vec3,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl WoopRay {
    pub(super) fn new(r: &Ray) -> Self {
        let a = r.dir.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if r.dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        WoopRay {
            org: r.origin,
            kx,
            ky,
            kz,
            sx: r.dir[kx] / r.dir[kz],
            sy: r.dir[ky] / r.dir[kz],
            sz: 1.0 / r.dir[kz],
        }
    }

    /// Ray parameter of the hit with triangle (v0, v1, v2), or +∞.
    #[inline(always)]
    pub(super) fn intersect(&self, v: &[Vec3; 3]) -> f32 {
        let (kx, ky, kz) = (self.kx, self.ky, self.kz);
        let a = v[0] - self.org;
        let b = v[1] - self.org;
        let c = v[2] - self.org;
        let ax = a[kx] - self.sx * a[kz];
        let ay = a[ky] - self.sy * a[kz];
        let bx = b[kx] - self.sx * b[kz];
        let by = b[ky] - self.sy * b[kz];
        let cx = c[kx] - self.sx * c[kz];
        let cy = c[ky] - self.sy * c[kz];
        let mut u = cx * by - cy * bx;
        let mut vv = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || vv == 0.0 || w == 0.0 {
            // Exactly on an edge in f32: decide in f64 so shared edges agree.
            let (ax, ay, bx, by, cx, cy) = (
                ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64,
            );
            u = (cx * by - cy * bx) as f32;
            vv = (ax * cy - ay * cx) as f32;
            w = (bx * ay - by * ax) as f32;
        }
        if (u < 0.0 || vv < 0.0 || w < 0.0) && (u > 0.0 || vv > 0.0 || w > 0.0) {
            return f32::INFINITY;
        }
        let det = u + vv + w;
        if det == 0.0 {
            return f32::INFINITY;
        }
        let az = self.sz * a[kz];
        let bz = self.sz * b[kz];
        let cz = self.sz * c[kz];
        let t = (u * az + vv * bz + w * cz) / det;
        if t >= 0.0 && t.is_finite() {
            t
        } else {
            f32::INFINITY
        }
    }
}

/// A BVH over a closed mesh, with the queries the light maps and the renderer use.
#[derive(Clone)]
pub struct Bvh {
    bvh: Bvh2,
    /// Triangle corners in leaf order.
    pub(super) tris: Vec<[Vec3; 3]>,
    /// Unit outward normals in leaf order.
    pub(super) normals: Vec<Vec3>,
    /// Original triangle index per leaf-order slot.
    pub(super) ids: Vec<u32>,
    merge_eps: f32,
    lo: Vec3,
    hi: Vec3,
}

impl std::fmt::Debug for Bvh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bvh")
            .field("triangles", &self.tris.len())
            .field("nodes", &self.bvh.nodes.len())
            .field("bounds", &(self.lo, self.hi))
            .finish()
    }
}

impl Bvh {
    /// Builds the hierarchy over `mesh` (which should be closed and outward
    /// wound, see [`Mesh::validate_closed`]).
    pub fn build(mesh: &Mesh) -> Bvh {
        let tris: Vec<obvhs::triangle::Triangle> = (0..mesh.triangle_count())
            .map(|i| {
                let [a, b, c] = mesh.corners(i);
                obvhs::triangle::Triangle {
                    v0: a.into(),
                    v1: b.into(),
                    v2: c.into(),
                }
            })
            .collect();
        let bvh = if tris.is_empty() {
            Bvh2::default()
        } else {
            obvhs::bvh2::builder::build_bvh2_from_tris(
                &tris,
                BvhBuildParams::medium_build(),
                &mut std::time::Duration::default(),
            )
        };
        let ids: Vec<u32> = bvh.primitive_indices.clone();
        let corners: Vec<[Vec3; 3]> = ids.iter().map(|&i| mesh.corners(i as usize)).collect();
        let normals = corners
            .iter()
            .map(|[a, b, c]| (*b - *a).cross(*c - *a).normalize_or_zero())
            .collect();
        let (lo, hi) = mesh.bounds();
        Bvh {
            bvh,
            tris: corners,
            normals,
            ids,
            merge_eps: 1e-6 * (hi - lo).length().max(1e-3),
            lo,
            hi,
        }
    }

    /// Bounds of the mesh (min, max).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.lo, self.hi)
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    fn obvhs_ray(ray: &Ray, t_max: f32) -> obvhs::ray::Ray {
        obvhs::ray::Ray::new(Vec3A::from(ray.origin), Vec3A::from(ray.dir), 0.0, t_max)
    }

    /// The closest hit with `0 ≤ t < t_max`, if any.
    pub fn closest_hit(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        if self.tris.is_empty() || !ray.dir.is_finite() || ray.dir == Vec3::ZERO {
            return None;
        }
        let w = WoopRay::new(ray);
        let mut hit = obvhs::ray::RayHit::none();
        let r = Self::obvhs_ray(ray, t_max);
        if self
            .bvh
            .ray_traverse(r, &mut hit, |_, slot| w.intersect(&self.tris[slot]))
        {
            let slot = hit.primitive_id as usize;
            let n = self.normals[slot];
            Some(Hit {
                t: hit.t,
                normal: n,
                triangle: self.ids[slot],
                entering: ray.dir.dot(n) < 0.0,
            })
        } else {
            None
        }
    }

    /// True when some triangle lies on the ray with `0 ≤ t < t_max`
    /// (any-hit early exit: a shadow ray).
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        if self.tris.is_empty() || !ray.dir.is_finite() || ray.dir == Vec3::ZERO {
            return false;
        }
        let w = WoopRay::new(ray);
        !self
            .bvh
            .ray_traverse_miss(Self::obvhs_ray(ray, t_max), |_, slot| {
                w.intersect(&self.tris[slot])
            })
    }

    /// Every crossing with `t ≥ 0`, sorted by `t`, repaired so that entries
    /// and exits alternate (see the module docs). `out` is cleared first; no
    /// allocation happens when it already has capacity for the raw hits.
    /// Returns the number of hits dropped by the alternation repair (0 on a
    /// well-behaved ray; edge/vertex doubles merged in step 2 are not counted).
    pub fn crossings(&self, ray: &Ray, out: &mut Vec<Crossing>) -> u32 {
        out.clear();
        if self.tris.is_empty() || !ray.dir.is_finite() || ray.dir == Vec3::ZERO {
            return 0;
        }
        let w = WoopRay::new(ray);
        self.bvh
            .ray_traverse_anyhit(Self::obvhs_ray(ray, f32::INFINITY), |_, slot| {
                let t = w.intersect(&self.tris[slot]);
                if t.is_finite() {
                    let d = ray.dir.dot(self.normals[slot]);
                    if d != 0.0 {
                        out.push(Crossing {
                            t,
                            entering: d < 0.0,
                            triangle: self.ids[slot],
                        });
                    }
                }
            });
        // Sort by t, then by triangle id so ties are ordered deterministically.
        out.sort_unstable_by(|a, b| a.t.total_cmp(&b.t).then(a.triangle.cmp(&b.triangle)));
        let eps = self.merge_eps * ray.dir.length();
        let mut repaired = 0u32;
        let mut k = 0usize; // kept prefix length
        for i in 0..out.len() {
            let c = out[i];
            if k > 0 {
                let last = out[k - 1];
                if last.entering == c.entering {
                    if c.t - last.t > eps {
                        repaired += 1;
                    }
                    if !c.entering {
                        out[k - 1] = c; // of two exits keep the later
                    }
                    continue; // of two entries keep the earlier
                }
            }
            out[k] = c;
            k += 1;
        }
        out.truncate(k);
        if out.last().is_some_and(|c| c.entering) {
            out.pop();
            repaired += 1;
        }
        repaired
    }

    /// For each node `x0 + i·cell` (i < n) of the row of points
    /// `(x, y, z)` along +x, whether it is inside the mesh by the repaired
    /// crossings of one ray from `(x0 − cell, y, z)` along +x: the last
    /// crossing at or before the node is an entry (the inside bits of the
    /// reference's safe grid and of the crossing grid).
    pub fn inside_on_row(&self, x0: f64, y: f64, z: f64, cell: f64, n: usize) -> Vec<bool> {
        let start = x0 - cell;
        let mut cr = Vec::new();
        self.crossings(
            &Ray::new(DVec3::new(start, y, z).as_vec3(), Vec3::X),
            &mut cr,
        );
        (0..n)
            .map(|i| {
                let t = (x0 + i as f64 * cell - start) as f32;
                cr.iter()
                    .rev()
                    .find(|c| c.t <= t)
                    .is_some_and(|c| c.entering)
            })
            .collect()
    }

    /// True when `p` is inside the closed mesh: the majority vote of three
    /// crossing rays along fixed, non-axis-aligned directions (a ray starts
    /// inside when its first repaired crossing is an exit).
    pub fn contains(&self, p: Vec3) -> bool {
        if !(p.cmpge(self.lo).all() && p.cmple(self.hi).all()) {
            return false;
        }
        const DIRS: [Vec3; 3] = [
            Vec3::new(0.577_215_7, 0.618_034, 0.533_012_3),
            Vec3::new(-0.431_2, 0.271_828_2, -0.860_3),
            Vec3::new(0.141_421_4, -0.914_2, 0.379_4),
        ];
        let mut buf = Vec::with_capacity(16);
        let votes = DIRS
            .iter()
            .filter(|&&d| {
                self.crossings(&Ray::new(p, d), &mut buf);
                buf.first().is_some_and(|c| !c.entering)
            })
            .count();
        votes >= 2
    }

    /// The closest point of the surface to `p` within distance `max_dist`:
    /// `(distance, triangle)`, or `None` when every triangle is farther.
    /// Pruning starts from `max_dist`, so small bounds are fast.
    pub fn closest_point(&self, p: Vec3, max_dist: f32) -> Option<(f32, u32)> {
        self.closest_slot(p, max_dist, u32::MAX)
            .map(|(d, slot)| (d, self.ids[slot as usize]))
    }

    /// Every triangle within `radius` of `p`, as (distance, leaf-order
    /// slot), appended to `out` sorted by distance (ties by slot).
    pub(crate) fn slots_within(&self, p: Vec3, radius: f32, out: &mut Vec<(f32, u32)>) {
        out.clear();
        let nodes = &self.bvh.nodes;
        if nodes.is_empty() {
            return;
        }
        let r2 = radius * radius;
        let box_d2 = |n: &obvhs::bvh2::node::Bvh2Node| -> f32 {
            let a = n.aabb();
            let d = (Vec3::from(a.min) - p)
                .max(p - Vec3::from(a.max))
                .max(Vec3::ZERO);
            d.length_squared()
        };
        let mut stack = Vec::with_capacity(64);
        stack.push(0u32);
        while let Some(i) = stack.pop() {
            let node = &nodes[i as usize];
            if box_d2(node) > r2 {
                continue;
            }
            if node.is_leaf() {
                for slot in node.first_index..node.first_index + node.prim_count {
                    let d2 = point_triangle_d2(p, &self.tris[slot as usize]);
                    if d2 <= r2 {
                        out.push((d2.sqrt(), slot));
                    }
                }
            } else {
                stack.push(node.first_index);
                stack.push(node.first_index + 1);
            }
        }
        out.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    }

    /// The corners of the triangle in leaf-order `slot`.
    #[inline]
    pub(crate) fn slot_corners(&self, slot: u32) -> &[Vec3; 3] {
        &self.tris[slot as usize]
    }

    /// Squared distance from `p` to the triangle in leaf-order `slot`.
    #[inline]
    pub(crate) fn slot_d2(&self, p: Vec3, slot: u32) -> f32 {
        point_triangle_d2(p, &self.tris[slot as usize])
    }

    /// [`Bvh::closest_point`] returning the leaf-order slot, seeded with a
    /// `hint` slot (e.g. the previous query's answer, `u32::MAX` for none)
    /// whose distance tightens the initial bound: coherent queries prune
    /// most of the tree.
    pub(crate) fn closest_slot(&self, p: Vec3, max_dist: f32, hint: u32) -> Option<(f32, u32)> {
        let nodes = &self.bvh.nodes;
        if nodes.is_empty() {
            return None;
        }
        let mut best = max_dist * max_dist;
        let mut best_slot = u32::MAX;
        if (hint as usize) < self.tris.len() {
            let d2 = point_triangle_d2(p, &self.tris[hint as usize]);
            if d2 < best {
                best = d2;
                best_slot = hint;
            }
        }
        let box_d2 = |n: &obvhs::bvh2::node::Bvh2Node| -> f32 {
            let a = n.aabb();
            let lo = Vec3::from(a.min);
            let hi = Vec3::from(a.max);
            let d = (lo - p).max(p - hi).max(Vec3::ZERO);
            d.length_squared()
        };
        // The stack holds at most one entry per level; PLOC trees are shallow
        // (tens of levels), a deeper one gets a heap stack.
        let mut local = [0u32; 256];
        let mut heap = Vec::new();
        let stack: &mut [u32] = if self.bvh.max_depth + 2 <= local.len() {
            &mut local
        } else {
            heap.resize(self.bvh.max_depth + 2, 0);
            &mut heap
        };
        let mut sp = 0usize;
        stack[sp] = 0;
        sp += 1;
        while sp > 0 {
            sp -= 1;
            let node = &nodes[stack[sp] as usize];
            if box_d2(node) >= best {
                continue;
            }
            if node.is_leaf() {
                for slot in node.first_index..node.first_index + node.prim_count {
                    let d2 = point_triangle_d2(p, &self.tris[slot as usize]);
                    if d2 < best {
                        best = d2;
                        best_slot = slot;
                    }
                }
                continue;
            }
            let (l, r) = (node.first_index, node.first_index + 1);
            let (dl, dr) = (box_d2(&nodes[l as usize]), box_d2(&nodes[r as usize]));
            // Push the farther child first so the nearer one is visited next.
            let (near, far, dn, df) = if dl <= dr {
                (l, r, dl, dr)
            } else {
                (r, l, dr, dl)
            };
            if df < best && sp < stack.len() {
                stack[sp] = far;
                sp += 1;
            }
            if dn < best && sp < stack.len() {
                stack[sp] = near;
                sp += 1;
            }
        }
        if best_slot == u32::MAX {
            None
        } else {
            Some((best.sqrt(), best_slot))
        }
    }
}

/// Squared distance from `p` to the triangle `t` (Ericson, Real-Time
/// Collision Detection §5.1.5). Relative to the triangle's first corner, so
/// f32 keeps sub-millimetre precision at kilometre coordinates.
#[inline]
fn point_triangle_d2(p: Vec3, t: &[Vec3; 3]) -> f32 {
    let (a, b, c) = (t[0], t[1], t[2]);
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return ap.length_squared();
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return bp.length_squared();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (ap - ab * v).length_squared();
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return cp.length_squared();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (ap - ac * w).length_squared();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (bp - (c - b) * w).length_squared();
    }
    let denom = va + vb + vc;
    if denom > 0.0 && denom.is_finite() {
        let v = vb / denom;
        let w = vc / denom;
        return (ap - ab * v - ac * w).length_squared();
    }
    // Degenerate (zero-area) triangle: fall back to the f64 general routine.
    let q = closest_on_triangle(p.as_dvec3(), a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    (p.as_dvec3() - q).length_squared() as f32
}

fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return a + ab * v;
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return a + ac * w;
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return b + (c - b) * w;
    }
    let denom = va + vb + vc;
    if denom == 0.0 {
        // Degenerate (zero-area) triangle: its closest point is on an edge.
        let seg = |s: DVec3, e: DVec3| {
            let d = e - s;
            s + d * ((p - s).dot(d) / d.length_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0)
        };
        let cands = [seg(a, b), seg(b, c), seg(c, a)];
        return cands
            .into_iter()
            .min_by(|x, y| {
                (p - *x)
                    .length_squared()
                    .total_cmp(&(p - *y).length_squared())
            })
            .unwrap_or(a);
    }
    let v = vb / denom;
    let w = vc / denom;
    a + ab * v + ac * w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_point_triangle_distance_matches_f64() {
        let mut rng = crate::rng::Rng::new(2);
        let mut r = || (rng.f32() - 0.5) * 100.0;
        for _ in 0..10_000 {
            let t = [
                Vec3::new(r(), r(), r()) + Vec3::splat(1000.0),
                Vec3::new(r(), r(), r()) + Vec3::splat(1000.0),
                Vec3::new(r(), r(), r()) + Vec3::splat(1000.0),
            ];
            let p = Vec3::new(r(), r(), r()) * 2.0 + Vec3::splat(1000.0);
            let q = closest_on_triangle(
                p.as_dvec3(),
                t[0].as_dvec3(),
                t[1].as_dvec3(),
                t[2].as_dvec3(),
            );
            let exact = (p.as_dvec3() - q).length();
            let got = (point_triangle_d2(p, &t) as f64).sqrt();
            assert!(
                (got - exact).abs() < 1e-3 + 1e-5 * exact,
                "{got} vs {exact}"
            );
        }
    }

    #[test]
    fn closest_on_triangle_regions() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        assert!(
            (closest_on_triangle(DVec3::new(0.2, 0.2, 3.0), a, b, c) - DVec3::new(0.2, 0.2, 0.0))
                .length()
                < 1e-12
        );
        assert_eq!(closest_on_triangle(DVec3::new(-1.0, -1.0, 0.0), a, b, c), a);
        assert_eq!(
            closest_on_triangle(DVec3::new(0.5, -2.0, 0.0), a, b, c),
            DVec3::new(0.5, 0.0, 0.0)
        );
        let q = closest_on_triangle(DVec3::new(1.0, 1.0, 0.0), a, b, c);
        assert!((q - DVec3::new(0.5, 0.5, 0.0)).length() < 1e-12);
    }
}
