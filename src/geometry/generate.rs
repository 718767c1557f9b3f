//! Procedural cloud meshes, deterministic from their parameters and seed
//! (same parameters → same bytes, on any machine and thread count: every
//! random number comes from `Rng::for_item(seed, ..)` and every loop runs in a
//! fixed order on one thread).
//!
//! World frame: **+y is up**; the ground is the plane y = const. Lengths in
//! metres. Every generator returns a closed, consistently wound mesh with
//! outward normals (checked by the tests through [`Mesh::validate`]).
//!
//! - [`icosphere`]: a subdivided icosahedron (20·4ⁿ triangles), the analytic test shape.
//! - [`box_mesh`]: a closed box (12 triangles), the paper's canonical slab when wide and flat.
//! - [`stratocumulus`]: a layer whose top and bottom are displaced by fBm noise,
//!   with time as the noise's third coordinate for animation (§9: 130 000 triangles).
//! - [`cumulus`]: a smooth union of seeded spheres cut by a flat base, turned into a
//!   mesh by marching tetrahedra (§9: about 5 000 triangles); with
//!   [`CumulusParams::turrets`] > 0, cauliflower turrets at up to three scales
//!   sprout from the upper surface ([`cumulus_turret_spheres`]).

use std::collections::HashMap;

use glam::Vec3;

use super::mesh::Mesh;
use super::noise::Perlin;
use crate::rng::Rng;

/// An icosphere of `subdivisions` levels (20·4ⁿ triangles) of radius `radius`
/// centred on `center`. Vertices lie exactly on the sphere (up to f32 rounding).
pub fn icosphere(center: Vec3, radius: f32, subdivisions: u32) -> Mesh {
    let t = (1.0 + 5.0f64.sqrt()) / 2.0;
    let mut pos: Vec<glam::DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| glam::DVec3::new(x, y, z).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut next = Vec::with_capacity(tris.len() * 4);
        let mut midpoint = |a: u32, b: u32, pos: &mut Vec<glam::DVec3>| -> u32 {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                let p = ((pos[a as usize] + pos[b as usize]) * 0.5).normalize();
                pos.push(p);
                (pos.len() - 1) as u32
            })
        };
        for &[a, b, c] in &tris {
            let ab = midpoint(a, b, &mut pos);
            let bc = midpoint(b, c, &mut pos);
            let ca = midpoint(c, a, &mut pos);
            next.push([a, ab, ca]);
            next.push([b, bc, ab]);
            next.push([c, ca, bc]);
            next.push([ab, bc, ca]);
        }
        tris = next;
    }
    let positions = pos
        .iter()
        .map(|p| (center.as_dvec3() + *p * radius as f64).as_vec3())
        .collect();
    Mesh::new(positions, tris)
}

/// A closed axis-aligned box from `min` to `max` (12 triangles, outward normals).
pub fn box_mesh(min: Vec3, max: Vec3) -> Mesh {
    let p = |i: u32| {
        Vec3::new(
            if i & 1 != 0 { max.x } else { min.x },
            if i & 2 != 0 { max.y } else { min.y },
            if i & 4 != 0 { max.z } else { min.z },
        )
    };
    let positions = (0..8).map(p).collect();
    // Corner i has bits (x, y, z). Each face is a quad wound counter-clockwise
    // seen from outside.
    let quads: [[u32; 4]; 6] = [
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
    ];
    let mut tris = Vec::with_capacity(12);
    for q in quads {
        tris.push([q[0], q[1], q[2]]);
        tris.push([q[0], q[2], q[3]]);
    }
    Mesh::new(positions, tris)
}

/// Parameters of the [`stratocumulus`] layer generator.
#[derive(Clone, Debug, PartialEq)]
pub struct StratocumulusParams {
    /// Horizontal size of the (square) layer, m.
    pub size: f32,
    /// Mean height of the bottom surface, m.
    pub base: f32,
    /// Mean thickness, m.
    pub thickness: f32,
    /// Displacement amplitude of the top surface, m (bottom: half of it).
    pub amplitude: f32,
    /// Noise frequency, cycles per metre (lattice units per metre).
    pub frequency: f32,
    /// fBm octaves.
    pub octaves: u32,
    /// Grid cells along each side (triangles = 4·n² + 8·n).
    pub cells: u32,
    /// Noise seed.
    pub seed: u64,
    /// Animation rate: noise lattice units per second along the noise's time axis.
    pub evolution: f32,
}

impl Default for StratocumulusParams {
    fn default() -> Self {
        StratocumulusParams {
            size: 8000.0,
            base: 1000.0,
            thickness: 300.0,
            amplitude: 150.0,
            frequency: 1.0 / 1500.0,
            octaves: 4,
            cells: 180,
            seed: 1,
            evolution: 0.01,
        }
    }
}

/// A stratocumulus layer at animation time `time` (s): a `cells × cells` grid
/// on top and bottom, displaced by fBm, joined by vertical side walls.
/// Top y = base + thickness + amplitude·fbm(x f, z f, e t); bottom y = base −
/// ½ amplitude·fbm(x f + 100, z f + 100, e t), and the thickness is kept ≥
/// 5 % of its mean so the layer never pinches.
pub fn stratocumulus(p: &StratocumulusParams, time: f32) -> Mesh {
    let n = p.cells.max(1);
    let noise = Perlin::new(p.seed);
    let row = n + 1;
    let verts_per_layer = (row * row) as usize;
    let mut positions = Vec::with_capacity(2 * verts_per_layer);
    let w = p.evolution * time;
    let mut tops = Vec::with_capacity(verts_per_layer);
    let mut bots = Vec::with_capacity(verts_per_layer);
    for j in 0..row {
        for i in 0..row {
            let x = (i as f32 / n as f32 - 0.5) * p.size;
            let z = (j as f32 / n as f32 - 0.5) * p.size;
            let top = p.base
                + p.thickness
                + p.amplitude
                    * noise.fbm(Vec3::new(x * p.frequency, z * p.frequency, w), p.octaves);
            let mut bot = p.base
                - 0.5
                    * p.amplitude
                    * noise.fbm(
                        Vec3::new(x * p.frequency + 100.0, z * p.frequency + 100.0, w),
                        p.octaves,
                    );
            bot = bot.min(top - 0.05 * p.thickness);
            tops.push(Vec3::new(x, top, z));
            bots.push(Vec3::new(x, bot, z));
        }
    }
    positions.extend(tops);
    positions.extend(bots);
    let top = |i: u32, j: u32| j * row + i;
    let bot = |i: u32, j: u32| verts_per_layer as u32 + j * row + i;
    let mut tris = Vec::with_capacity((4 * n * n + 8 * n) as usize);
    for j in 0..n {
        for i in 0..n {
            // Top: normal +y. With x = i, z = j, (x,z) order (i,j)→(i,j+1)→(i+1,j+1)
            // is counter-clockwise seen from +y.
            let (a, b, c, d) = (top(i, j), top(i + 1, j), top(i + 1, j + 1), top(i, j + 1));
            tris.push([a, d, c]);
            tris.push([a, c, b]);
            let (a, b, c, d) = (bot(i, j), bot(i + 1, j), bot(i + 1, j + 1), bot(i, j + 1));
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    // Side walls: walk the boundary of the top grid counter-clockwise seen
    // from +y; each boundary edge (u → v) of the top is joined to the bottom.
    let mut boundary = Vec::with_capacity(4 * n as usize);
    for i in 0..n {
        boundary.push((i, 0));
    }
    for j in 0..n {
        boundary.push((n, j));
    }
    for i in (1..=n).rev() {
        boundary.push((i, n));
    }
    for j in (1..=n).rev() {
        boundary.push((0, j));
    }
    for k in 0..boundary.len() {
        let (i0, j0) = boundary[k];
        let (i1, j1) = boundary[(k + 1) % boundary.len()];
        let (tu, tv, bu, bv) = (top(i0, j0), top(i1, j1), bot(i0, j0), bot(i1, j1));
        tris.push([tu, tv, bv]);
        tris.push([tu, bv, bu]);
    }
    let mut m = Mesh::new(positions, tris);
    // The walk direction above fixes the walls' winding relative to the top;
    // make sure the whole mesh faces outward (cheap, exact for a closed mesh).
    if m.signed_volume() < 0.0 {
        m.flip();
    }
    m
}

/// Parameters of the [`cumulus`] generator.
#[derive(Clone, Debug, PartialEq)]
pub struct CumulusParams {
    /// Overall radius of the cloud, m (the height is about 1.4× this).
    pub radius: f32,
    /// Height of the flat base, m.
    pub base: f32,
    /// Number of spheres around the central one.
    pub spheres: u32,
    /// Marching-tetrahedra cells along the largest axis (sets the triangle count).
    pub cells: u32,
    /// Seed of the sphere placement.
    pub seed: u64,
    /// Levels of cauliflower turrets, 0..=3 (0: the smooth union of
    /// [`cumulus_spheres`] alone, the shape of every version before turrets).
    pub turrets: u32,
}

impl Default for CumulusParams {
    fn default() -> Self {
        CumulusParams {
            radius: 1000.0,
            base: 1000.0,
            spheres: 14,
            cells: 18,
            seed: 1,
            turrets: 0,
        }
    }
}

/// Vertical stretch of the [`cumulus_spheres`] under turrets: their centres'
/// heights above the base are multiplied by it (a taller, narrower tower).
pub const TOWER: f32 = 1.3;
/// Children per parent sphere at each turret level.
pub const TURRET_CHILDREN: u32 = 3;
/// Radius of a turret relative to its parent: `TURRET_RATIO + 0.15·u`, u ∈ [0, 1).
pub const TURRET_RATIO: f32 = 0.45;

/// The spheres (centre, radius, blend width) of a cumulus with turrets: the
/// [`cumulus_spheres`] with their heights above the base stretched by
/// [`TOWER`] (level 0, blend 0.15·radius) and `turrets` levels of
/// smaller spheres. At level l each sphere of level l − 1 carries
/// [`TURRET_CHILDREN`] turrets of radius r_c = r_p·(TURRET_RATIO + 0.15 u).
/// A turret's direction d is drawn on the upper cap (d_y = 0.3 … 1, uniform
/// in azimuth: turrets grow up and out, never down); walking from the
/// parent's centre along d to where the cloud built so far ends (the first
/// zero of [`cumulus_turret_field`], found in steps of r_c/4 and refined by
/// 8 bisections) gives the surface point s, and the turret's centre is
/// s − 0.3 r_c·d: it stands 0.7 r_c proud of the cloud's surface, not of its
/// parent's (which may be buried). Turrets with no surface within 3 r_p or
/// whose centre falls below the base are dropped. Each turret's blend width
/// is 0.2 r_c, so it meets the cloud in a crease, as the florets of a
/// cauliflower do. Every draw comes from `Rng::for_item(seed, [level,
/// parent, child])` and the spheres are placed one at a time in that order:
/// the same parameters give the same spheres.
pub fn cumulus_turret_spheres(p: &CumulusParams) -> Vec<(Vec3, f32, f32)> {
    let mut all: Vec<(Vec3, f32, f32)> = cumulus_spheres(p)
        .into_iter()
        .map(|(c, r)| {
            let lift = Vec3::new(c.x, p.base + TOWER * (c.y - p.base), c.z);
            (lift, r, 0.15 * p.radius)
        })
        .collect();
    let mut parents: Vec<(Vec3, f32)> = all.iter().map(|&(c, r, _)| (c, r)).collect();
    for level in 1..=p.turrets.min(3) {
        let mut next = Vec::with_capacity(parents.len() * TURRET_CHILDREN as usize);
        for (k, &(cp, rp)) in parents.iter().enumerate() {
            for j in 0..TURRET_CHILDREN {
                let mut rng =
                    Rng::for_item(p.seed, &[0x5455_5252, level as u64, k as u64, j as u64]);
                let az = rng.f32() * std::f32::consts::TAU;
                let dy = 0.3 + 0.7 * rng.f32();
                let horiz = (1.0 - dy * dy).max(0.0).sqrt();
                let d = Vec3::new(horiz * az.cos(), dy, horiz * az.sin());
                let rc = rp * (TURRET_RATIO + 0.15 * rng.f32());
                let Some(t) = surface_along(&all, p.base, cp, d, 0.25 * rc, 3.0 * rp) else {
                    continue;
                };
                let c = cp + d * (t - 0.3 * rc);
                if c.y > p.base {
                    next.push((c, rc));
                    all.push((c, rc, 0.2 * rc));
                }
            }
        }
        parents = next;
    }
    all
}

/// The distance t ∈ (0, reach] along `d` from `o` (inside the cloud) to the
/// first zero of [`cumulus_turret_field`], or `None` when the walk in steps
/// of `step` finds none (or starts outside).
fn surface_along(
    spheres: &[(Vec3, f32, f32)],
    base: f32,
    o: Vec3,
    d: Vec3,
    step: f32,
    reach: f32,
) -> Option<f32> {
    let f = |t: f32| cumulus_turret_field(spheres, base, o + d * t);
    if f(0.0) <= 0.0 {
        return None;
    }
    let mut t0 = 0.0f32;
    while t0 < reach {
        let t1 = t0 + step;
        if f(t1) <= 0.0 {
            let (mut a, mut b) = (t0, t1);
            for _ in 0..8 {
                let m = 0.5 * (a + b);
                if f(m) > 0.0 {
                    a = m;
                } else {
                    b = m;
                }
            }
            return Some(0.5 * (a + b));
        }
        t0 = t1;
    }
    None
}

/// The implicit function of a cumulus with turrets (positive inside,
/// metres): the polynomial smooth maximum of the spheres' signed distances
/// in their order, each with its own blend width, intersected with the
/// half-space above the base. With one blend width for every sphere this is
/// [`cumulus_field`].
pub fn cumulus_turret_field(spheres: &[(Vec3, f32, f32)], base: f32, q: Vec3) -> f32 {
    let mut f = f32::NEG_INFINITY;
    for &(c, r, blend) in spheres {
        let d = r - (q - c).length();
        f = if f == f32::NEG_INFINITY {
            d
        } else {
            let h = (blend - (f - d).abs()).max(0.0) / blend;
            f.max(d) + h * h * blend * 0.25
        };
    }
    f.min(q.y - base)
}

/// The spheres (centre, radius) of a [`cumulus`]: one central sphere and
/// `spheres` satellites, larger near the base, stacked toward the top.
pub fn cumulus_spheres(p: &CumulusParams) -> Vec<(Vec3, f32)> {
    let r = p.radius;
    let mut s = vec![(Vec3::new(0.0, p.base + 0.45 * r, 0.0), 0.7 * r)];
    for k in 0..p.spheres {
        let mut rng = Rng::for_item(p.seed, &[0x4355_4d55, k as u64]);
        let az = rng.f32() * std::f32::consts::TAU;
        let h = rng.f32(); // 0 = base ring, 1 = top
        let ring = (1.0 - 0.6 * h) * 0.75 * r;
        let c = Vec3::new(
            ring * az.cos(),
            p.base + (0.15 + 0.95 * h) * r,
            ring * az.sin(),
        );
        let rad = r * (0.28 + 0.22 * rng.f32()) * (1.0 - 0.35 * h);
        s.push((c, rad));
    }
    s
}

/// The cumulus's implicit function (positive inside, metres): a smooth
/// union of [`cumulus_spheres`] (polynomial smooth maximum, blend width
/// 0.15·radius) intersected with the half-space above the base.
pub fn cumulus_field(spheres: &[(Vec3, f32)], blend: f32, base: f32, q: Vec3) -> f32 {
    let mut f = f32::NEG_INFINITY;
    for &(c, r) in spheres {
        let d = r - (q - c).length();
        f = if f == f32::NEG_INFINITY {
            d
        } else {
            let h = (blend - (f - d).abs()).max(0.0) / blend;
            f.max(d) + h * h * blend * 0.25
        };
    }
    f.min(q.y - base)
}

/// A cumulus: the iso-surface f = 0 of [`cumulus_field`], meshed by marching
/// tetrahedra on a regular grid (6 Kuhn tetrahedra per cube, so neighbouring
/// cubes split shared faces identically and the mesh is watertight; vertices
/// on a grid edge are shared through an edge map). Each triangle is oriented
/// from the inside corners toward the outside ones (outward normals).
pub fn cumulus(p: &CumulusParams) -> Mesh {
    if p.turrets > 0 {
        return cumulus_with_turrets(p);
    }
    let spheres = cumulus_spheres(p);
    let blend = 0.15 * p.radius;
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for &(c, r) in &spheres {
        lo = lo.min(c - Vec3::splat(r + blend));
        hi = hi.max(c + Vec3::splat(r + blend));
    }
    lo.y = lo.y.max(p.base - 0.01 * p.radius);
    let field = |q: Vec3| cumulus_field(&spheres, blend, p.base, q);
    marching_tetrahedra(&field, lo, hi, p.cells.max(2))
}

/// The iso-surface f = 0 of [`cumulus_turret_field`] over
/// [`cumulus_turret_spheres`], meshed as [`cumulus`] is.
fn cumulus_with_turrets(p: &CumulusParams) -> Mesh {
    let spheres = cumulus_turret_spheres(p);
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for &(c, r, blend) in &spheres {
        lo = lo.min(c - Vec3::splat(r + blend));
        hi = hi.max(c + Vec3::splat(r + blend));
    }
    lo.y = lo.y.max(p.base - 0.01 * p.radius);
    let field = |q: Vec3| cumulus_turret_field(&spheres, p.base, q);
    marching_tetrahedra(&field, lo, hi, p.cells.max(2))
}

/// Meshes {f > 0} inside the box [lo, hi] (which must enclose it, with f < 0
/// on its boundary) by marching tetrahedra with `cells` cubes along the
/// largest axis.
pub fn marching_tetrahedra(f: &dyn Fn(Vec3) -> f32, lo: Vec3, hi: Vec3, cells: u32) -> Mesh {
    let ext = hi - lo;
    let h = ext.max_element() / cells as f32;
    // One cell of margin on every side so the surface never touches the grid boundary.
    let origin = lo - Vec3::splat(h);
    let n = [
        (ext.x / h).ceil() as u32 + 2,
        (ext.y / h).ceil() as u32 + 2,
        (ext.z / h).ceil() as u32 + 2,
    ];
    let (nx, ny) = (n[0] + 1, n[1] + 1);
    let gid = |x: u32, y: u32, z: u32| x + nx * (y + ny * z);
    let point = |x: u32, y: u32, z: u32| origin + Vec3::new(x as f32, y as f32, z as f32) * h;
    let mut values = Vec::with_capacity(((n[0] + 1) * (n[1] + 1) * (n[2] + 1)) as usize);
    for z in 0..=n[2] {
        for y in 0..=n[1] {
            for x in 0..=n[0] {
                values.push(f(point(x, y, z)));
            }
        }
    }
    // Kuhn decomposition: the 6 monotone paths 0 → 7 through the cube corners
    // (corner bit 0 = +x, bit 1 = +y, bit 2 = +z).
    const TETS: [[usize; 4]; 6] = [
        [0, 1, 3, 7],
        [0, 1, 5, 7],
        [0, 2, 3, 7],
        [0, 2, 6, 7],
        [0, 4, 5, 7],
        [0, 4, 6, 7],
    ];
    let mut positions: Vec<Vec3> = Vec::new();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let mut edge_vertex: HashMap<(u32, u32), u32> = HashMap::new();
    for z in 0..n[2] {
        for y in 0..n[1] {
            for x in 0..n[0] {
                let mut ids = [0u32; 8];
                let mut ps = [Vec3::ZERO; 8];
                let mut vs = [0f32; 8];
                for c in 0..8u32 {
                    let (cx, cy, cz) = (x + (c & 1), y + ((c >> 1) & 1), z + ((c >> 2) & 1));
                    ids[c as usize] = gid(cx, cy, cz);
                    ps[c as usize] = point(cx, cy, cz);
                    vs[c as usize] = values[ids[c as usize] as usize];
                }
                for tet in TETS {
                    let inside: Vec<usize> = tet.iter().copied().filter(|&c| vs[c] > 0.0).collect();
                    if inside.is_empty() || inside.len() == 4 {
                        continue;
                    }
                    let outside: Vec<usize> =
                        tet.iter().copied().filter(|&c| vs[c] <= 0.0).collect();
                    let mut vert = |a: usize, b: usize| -> u32 {
                        // a inside, b outside.
                        let key = (ids[a].min(ids[b]), ids[a].max(ids[b]));
                        *edge_vertex.entry(key).or_insert_with(|| {
                            let t = (vs[a] / (vs[a] - vs[b])).clamp(0.001, 0.999);
                            positions.push(ps[a] + (ps[b] - ps[a]) * t);
                            (positions.len() - 1) as u32
                        })
                    };
                    let poly: Vec<u32> = match inside.len() {
                        1 => outside.iter().map(|&o| vert(inside[0], o)).collect(),
                        3 => inside.iter().map(|&i| vert(i, outside[0])).collect(),
                        _ => vec![
                            vert(inside[0], outside[0]),
                            vert(inside[0], outside[1]),
                            vert(inside[1], outside[1]),
                            vert(inside[1], outside[0]),
                        ],
                    };
                    let ci = inside.iter().map(|&c| ps[c]).sum::<Vec3>() / inside.len() as f32;
                    let co = outside.iter().map(|&c| ps[c]).sum::<Vec3>() / outside.len() as f32;
                    let dir = co - ci;
                    let mut normal = Vec3::ZERO;
                    for k in 1..poly.len() - 1 {
                        let (a, b, c) = (
                            positions[poly[0] as usize],
                            positions[poly[k] as usize],
                            positions[poly[k + 1] as usize],
                        );
                        normal += (b - a).cross(c - a);
                    }
                    let flip = normal.dot(dir) < 0.0;
                    for k in 1..poly.len() - 1 {
                        if flip {
                            tris.push([poly[0], poly[k + 1], poly[k]]);
                        } else {
                            tris.push([poly[0], poly[k], poly[k + 1]]);
                        }
                    }
                }
            }
        }
    }
    Mesh::new(positions, tris)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_closed(m: &Mesh) {
        let r = m.validate();
        assert!(r.is_closed_and_consistent(), "{r:?}");
        assert!(r.signed_volume > 0.0, "{r:?}");
    }

    #[test]
    fn icosphere_is_closed_and_round() {
        let m = icosphere(Vec3::new(1.0, 2.0, 3.0), 5.0, 3);
        assert_eq!(m.triangle_count(), 20 * 64);
        assert_closed(&m);
        for p in &m.positions {
            assert!(((*p - Vec3::new(1.0, 2.0, 3.0)).length() - 5.0).abs() < 1e-5);
        }
        let v = m.validate().signed_volume;
        let exact = 4.0 / 3.0 * std::f64::consts::PI * 125.0;
        assert!(v < exact && v > 0.97 * exact, "{v} vs {exact}");
    }

    #[test]
    fn box_is_closed_with_exact_volume() {
        let m = box_mesh(Vec3::new(-1.0, 0.0, -2.0), Vec3::new(3.0, 1.0, 2.0));
        assert_closed(&m);
        assert!((m.validate().signed_volume - 16.0).abs() < 1e-9);
    }

    #[test]
    fn stratocumulus_is_closed_and_animates() {
        let p = StratocumulusParams {
            cells: 20,
            ..Default::default()
        };
        let a = stratocumulus(&p, 0.0);
        assert_eq!(a.triangle_count(), 4 * 400 + 8 * 20);
        assert_closed(&a);
        let b = stratocumulus(&p, 100.0);
        assert_closed(&b);
        assert_ne!(a.to_bytes(), b.to_bytes());
        assert_eq!(a.to_bytes(), stratocumulus(&p, 0.0).to_bytes());
        let full = stratocumulus(&StratocumulusParams::default(), 0.0);
        assert!((125_000..135_000).contains(&full.triangle_count()));
        // the winding test reads the signed volume: positive (the normals
        // face outward), and on a closed mesh the same as the divergence
        // theorem's other form, Σ ((b − a) × (c − a)) · (a + b + c) / 18
        for m in [&a, &b, &full] {
            let v = m.signed_volume();
            let other: f64 = m
                .triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| m.positions[i as usize].as_dvec3());
                    (b - a).cross(c - a).dot(a + b + c) / 18.0
                })
                .sum();
            assert!(v > 0.0 && ((v - other) / v).abs() < 1e-9, "{v} vs {other}");
        }
        let mut flipped = a.clone();
        flipped.flip();
        assert_eq!(flipped.signed_volume(), -a.signed_volume());
    }

    #[test]
    fn cumulus_is_closed_and_deterministic() {
        let p = CumulusParams::default();
        let a = cumulus(&p);
        assert_closed(&a);
        let n = a.triangle_count();
        assert!((4_000..6_000).contains(&n), "{n} triangles");
        assert_eq!(a.to_bytes(), cumulus(&p).to_bytes());
        let b = cumulus(&CumulusParams { seed: 2, ..p });
        assert_ne!(a.to_bytes(), b.to_bytes());
        // The base is flat at p.base (within a grid cell).
        let (lo, _) = a.bounds();
        assert!((lo.y - 1000.0).abs() < 100.0, "{lo}");
    }

    #[test]
    fn cumulus_turrets_are_closed_deterministic_taller_and_keep_the_flat_base() {
        let smooth = CumulusParams::default();
        let p = CumulusParams {
            turrets: 2,
            cells: 16,
            ..smooth.clone()
        };
        let a = cumulus(&p);
        assert_closed(&a);
        let n = a.triangle_count();
        assert!((4_500..6_000).contains(&n), "{n} triangles");
        assert_eq!(a.to_bytes(), cumulus(&p).to_bytes());
        assert_ne!(
            a.to_bytes(),
            cumulus(&CumulusParams {
                seed: 2,
                ..p.clone()
            })
            .to_bytes()
        );
        let (lo, hi) = a.bounds();
        let (_, hi0) = cumulus(&smooth).bounds();
        assert!((lo.y - 1000.0).abs() < 100.0, "{lo}");
        assert!(hi.y > hi0.y + 200.0, "a tower: top {} vs {}", hi.y, hi0.y);
        // Every level adds spheres, each smaller than its parent level's.
        let s1 = cumulus_turret_spheres(&CumulusParams {
            turrets: 1,
            ..p.clone()
        });
        let s2 = cumulus_turret_spheres(&p);
        let base = cumulus_spheres(&p).len();
        assert!(
            s1.len() > base && s2.len() > s1.len(),
            "{base} {} {}",
            s1.len(),
            s2.len()
        );
        let max_r = |s: &[(Vec3, f32, f32)]| s.iter().map(|t| t.1).fold(0.0, f32::max);
        assert!(max_r(&s2[s1.len()..]) < max_r(&s1[base..]));
        assert!(max_r(&s1[base..]) < max_r(&s1[..base]));
        // Turrets stand proud of the cloud: each adds volume outside the
        // cloud built before it (its centre is 0.3 r inside that surface).
        for (i, &(c, r, _)) in s2.iter().enumerate().skip(base) {
            let before = cumulus_turret_field(&s2[..i], p.base, c);
            assert!(
                before > 0.0 && before < r,
                "turret {i}: field {before}, r {r}"
            );
        }
    }
}
