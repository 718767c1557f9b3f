//! Narrow-band signed distance field D(p) under the cloud surface (paper §8),
//! stored sparsely in bricks and sampled trilinearly with the GPU's rules.
//!
//! ## What is stored
//! A regular grid of cubic voxels (edge `voxel`) covers the mesh bounds plus
//! two voxels on every side; the longest axis has `resolution` texels. Texel
//! (i, j, k) holds, at its centre `origin + (i + ½, j + ½, k + ½)·voxel`,
//!
//! ```text
//! D = clamp(s · dist(p, surface), −2·voxel, h)     s = +1 inside, −1 outside
//! ```
//!
//! so D = 0 on the surface, grows inside up to the layer depth `h` (the
//! homogeneous core stores exactly `h`), and goes slightly negative outside
//! (two voxels, enough for trilinear interpolation to put the zero crossing on
//! the surface). Distances are exact Euclidean distances to the triangles
//! (closest-point queries in the BVH, evaluated in f64); inside/outside comes
//! from one crossing ray per texel row along +x (the repaired crossings of
//! [`Bvh::crossings`]), so it is exact for a closed mesh.
//!
//! ## Sparse bricks
//! Texels are grouped in bricks of 8³. A brick farther than `h + 2·voxel` from
//! every triangle, or whose texels all came out equal, is not stored: the
//! brick table points at one of two shared constant bricks (all `h` for
//! core, all `−2·voxel` for outside: data slots 0 and 1). Only the band
//! bricks hold their own 8³ f32 (2 KiB). The build also keeps a dense
//! inside/outside bitset while it runs (1 bit per texel: 16 MiB at 512³).
//!
//! ## Sampling (GPU texture rules)
//! `x = (p − origin)/voxel − ½`, `i0 = floor(x)`, `f = x − i0`, the eight texels
//! `clamp(i0 + {0,1}, 0, n − 1)` per axis (clamp-to-edge), trilinear weights
//! `(1 − f, f)`. A shader port stores the same texels in a 3D texture (or a
//! brick atlas with the same lookup) and gets the same values.

use glam::{UVec3, Vec3, Vec4};
use rayon::prelude::*;

use super::bvh::{Bvh, Ray};
use super::mesh::Mesh;
use crate::{Error, Result};

/// Brick edge, texels.
pub const BRICK: u32 = 8;
const BRICK_TEXELS: usize = (BRICK * BRICK * BRICK) as usize;
/// Brick-table entry (and data slot) of the uniform core: slot 0 of the
/// data holds a brick of `h` texels, slot 1 one of `−2·voxel`, so a table
/// entry is always a data slot (the trilinear fetch needs no branch per
/// corner) and the two constants still mark uniform bricks.
const CORE: u32 = 0;
/// Above this many candidate triangles per brick, per-texel BVH queries
/// beat scanning the brick's sorted candidate list.
const MAX_SCAN: usize = 96;
/// Brick-table entry (and data slot) of the uniform outside (see [`CORE`]).
const OUTSIDE: u32 = 1;

/// One computed brick: index, texels unless uniform, and whether uniform core.
type BrickResult = (u32, Option<Box<[f32]>>, bool);

/// Build statistics of a [`DistanceField`].
#[derive(Clone, Debug, PartialEq)]
pub struct DistanceFieldStats {
    /// Texels per axis.
    pub dims: UVec3,
    /// Bricks per axis.
    pub bricks: UVec3,
    /// Bricks stored (the narrow band).
    pub stored_bricks: usize,
    /// Bricks whose texels were computed (candidates near the surface).
    pub computed_bricks: usize,
    /// Bytes held after the build (brick table + stored bricks).
    pub bytes: usize,
    /// Peak bytes during the build (adds the inside/outside bitset and the
    /// brick data held twice while it is packed).
    pub peak_bytes: usize,
    /// The pre-allocation estimate checked against the memory limit (an
    /// upper bound: it counts every candidate brick as stored).
    pub estimated_bytes: usize,
}

/// The sparse narrow-band distance field of a closed mesh.
#[derive(Clone, Debug)]
pub struct DistanceField {
    origin: Vec3,
    voxel: f32,
    dims: UVec3,
    bdims: UVec3,
    table: Vec<u32>,
    data: Vec<f32>,
    depth: f32,
    outside: f32,
    /// `dims.as_vec3() + 1`, the upper clamp of [`DistanceField::sample`].
    clamp_hi: Vec3,
    stats: DistanceFieldStats,
}

impl DistanceField {
    /// Builds the field of `mesh` (with its `bvh`) for a layer of depth
    /// `depth` metres, `resolution` texels along the longest axis (≥ 8).
    /// Refuses, before allocating, a build whose buffers would exceed
    /// `memory_limit` bytes (pass `u64::MAX` for no limit).
    pub fn build(
        mesh: &Mesh,
        bvh: &Bvh,
        depth: f32,
        resolution: u32,
        memory_limit: u64,
    ) -> Result<DistanceField> {
        let name = "render.distance_field_resolution";
        if resolution < 8 {
            return Err(Error::arg(
                name,
                format!("must be ≥ 8, got {resolution}"),
                "use e.g. 256",
            ));
        }
        if !(depth > 0.0 && depth.is_finite()) {
            return Err(Error::arg(
                "cloud.hypertexture.depth_m",
                format!("must be > 0, got {depth}"),
                "e.g. 100",
            ));
        }
        let (lo, hi) = mesh.bounds();
        let ext = hi - lo;
        if !ext.is_finite() || ext.max_element() <= 0.0 {
            return Err(Error::arg(
                "mesh",
                "the mesh has no extent",
                "give a closed mesh around a volume",
            ));
        }
        let voxel = ext.max_element() / (resolution - 4) as f32;
        let origin = lo - Vec3::splat(2.0 * voxel);
        let dims =
            ((ext / voxel).ceil().as_uvec3() + UVec3::splat(4)).min(UVec3::splat(resolution));
        let bdims = (dims + UVec3::splat(BRICK - 1)) / BRICK;
        let nbricks = (bdims.x * bdims.y * bdims.z) as usize;
        let row_words = dims.x.div_ceil(64) as usize;
        let rows = (dims.y * dims.z) as usize;
        let bitset_bytes = (rows * row_words * 8) as u64;
        let table_bytes = (nbricks * 4) as u64;
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        if bitset_bytes + table_bytes > memory_limit {
            return Err(Error::arg(
                name,
                format!(
                    "{resolution} needs {:.2} GiB before the band, over the {:.2} GiB limit",
                    gib(bitset_bytes + table_bytes),
                    gib(memory_limit)
                ),
                "lower render.distance_field_resolution",
            ));
        }
        let outside = -2.0 * voxel;
        let centre = |i: u32, j: u32, k: u32| {
            origin + (Vec3::new(i as f32, j as f32, k as f32) + Vec3::splat(0.5)) * voxel
        };

        // 1. Inside/outside per texel: one crossing ray per row along +x.
        let mut bits = vec![0u64; rows * row_words];
        bits.par_chunks_mut(row_words).enumerate().for_each_init(
            || Vec::with_capacity(32),
            |buf, (row, words)| {
                let (j, k) = (row as u32 % dims.y, row as u32 / dims.y);
                let c = centre(0, j, k);
                let start = Vec3::new(origin.x - voxel, c.y, c.z);
                bvh.crossings(&Ray::new(start, Vec3::X), buf);
                // Rows start outside the bounds, so the repaired crossings
                // come in (entry, exit) pairs.
                let mut inside_from = None;
                for cr in buf.iter() {
                    if cr.entering {
                        inside_from = Some(cr.t);
                    } else if let Some(t0) = inside_from.take() {
                        fill_row(words, t0, cr.t, start.x, origin.x, voxel, dims.x);
                    }
                }
            },
        );
        let inside = |i: u32, j: u32, k: u32| -> bool {
            let w = bits[(k * dims.y + j) as usize * row_words + (i / 64) as usize];
            (w >> (i % 64)) & 1 == 1
        };

        // 2. Candidate bricks: those within h + 2·voxel of a triangle.
        let mut mark = vec![0u8; nbricks];
        let bsize = BRICK as f32 * voxel;
        let bidx = |b: UVec3| (b.x + bdims.x * (b.y + bdims.y * b.z)) as usize;
        for t in 0..mesh.triangle_count() {
            let [a, b, c] = mesh.corners(t);
            let tlo = a.min(b).min(c) - Vec3::splat(2.0 * voxel) - origin;
            let thi = a.max(b).max(c) + Vec3::splat(2.0 * voxel) - origin;
            let b0 = (tlo / bsize)
                .floor()
                .max(Vec3::ZERO)
                .as_uvec3()
                .min(bdims - 1);
            let b1 = (thi / bsize)
                .floor()
                .max(Vec3::ZERO)
                .as_uvec3()
                .min(bdims - 1);
            for z in b0.z..=b1.z {
                for y in b0.y..=b1.y {
                    for x in b0.x..=b1.x {
                        mark[bidx(UVec3::new(x, y, z))] = 1;
                    }
                }
            }
        }
        let rings = ((depth + 2.0 * voxel) / bsize).ceil() as u32;
        dilate(&mut mark, bdims, rings);
        let candidates: Vec<u32> = (0..nbricks as u32)
            .filter(|&b| mark[b as usize] != 0)
            .collect();
        let data_bytes = (candidates.len() * BRICK_TEXELS * 4) as u64;
        let peak = bitset_bytes + table_bytes + 2 * data_bytes;
        if peak > memory_limit {
            return Err(Error::arg(
                name,
                format!(
                    "{resolution} needs about {:.2} GiB for the band, over the {:.2} GiB limit",
                    gib(peak),
                    gib(memory_limit)
                ),
                "lower render.distance_field_resolution or cloud.hypertexture.depth_m",
            ));
        }

        // 3. Texel values of the candidate bricks (in parallel, collected in order).
        // The skip margin of the per-texel box test (see `CandidateList`).
        let skip_margin = BOX_SKIP_MARGIN * voxel;
        let computed: Vec<BrickResult> = candidates
            .par_iter()
            .map_init(
                || (Vec::new(), CandidateList::default()),
                |(cands, list), &b| {
                    let bx = b % bdims.x;
                    let by = (b / bdims.x) % bdims.y;
                    let bz = b / (bdims.x * bdims.y);
                    // Whole-brick early out: a brick whose centre is farther from
                    // the surface than its half-diagonal plus the band is uniform.
                    let half = 0.5 * bsize * 3f32.sqrt();
                    let bc = origin
                        + (Vec3::new(bx as f32, by as f32, bz as f32) + Vec3::splat(0.5)) * bsize;
                    let ci =
                        (UVec3::new(bx, by, bz) * BRICK + UVec3::splat(BRICK / 2)).min(dims - 1);
                    let centre_inside = inside(ci.x, ci.y, ci.z);
                    let reach = if centre_inside { depth } else { -outside } + half;
                    let Some((dc, cslot)) = bvh.closest_slot(bc, reach, u32::MAX) else {
                        return (b, None, centre_inside);
                    };
                    // Every triangle that can be the nearest (within the clamp) to a
                    // texel of this brick lies within min(band, dc + half) + half of
                    // its centre: gather them once, sorted by centre distance e_t.
                    // For a texel at r from the centre, d(p, t) ≥ e_t − r, so the
                    // scan stops as soon as e_t − r reaches the best distance.
                    let mut hint = cslot;
                    let band = depth.max(-outside);
                    bvh.slots_within(bc, band.min(dc + half) + half, cands);
                    let scan = cands.len() <= MAX_SCAN;
                    if scan {
                        list.fill(bvh, cands);
                    }
                    // The previous texel's nearest triangle (scan order: x
                    // fastest, so usually the neighbour's), `MAX` for none.
                    let mut seed = u32::MAX;
                    let mut vals = vec![0f32; BRICK_TEXELS].into_boxed_slice();
                    for lz in 0..BRICK {
                        for ly in 0..BRICK {
                            for lx in 0..BRICK {
                                let (i, j, k) = (bx * BRICK + lx, by * BRICK + ly, bz * BRICK + lz);
                                let v = if i >= dims.x || j >= dims.y || k >= dims.z {
                                    outside
                                } else {
                                    let p = centre(i, j, k);
                                    let ins = inside(i, j, k);
                                    let clamp = if ins { depth } else { -outside };
                                    // Triangle inequality on the unsigned distance:
                                    // dc − r ≤ d(p) ≤ dc + r with r = |p − bc|.
                                    let r = (p - bc).length();
                                    let d = if dc - r >= clamp {
                                        clamp
                                    } else if !scan {
                                        // Fine mesh (many triangles per brick): a BVH
                                        // query per texel, seeded with the last answer.
                                        let bound = clamp.min(dc + r + 1e-3 * voxel);
                                        match bvh.closest_slot(p, bound, hint) {
                                            Some((d, slot)) => {
                                                hint = slot;
                                                d.min(clamp)
                                            }
                                            None => clamp,
                                        }
                                    } else {
                                        let (d2, slot) =
                                            list.scan(bvh, p, r, clamp * clamp, skip_margin, seed);
                                        seed = slot;
                                        d2.sqrt().min(clamp)
                                    };
                                    if ins {
                                        d
                                    } else {
                                        -d
                                    }
                                };
                                vals[((lz * BRICK + ly) * BRICK + lx) as usize] = v;
                            }
                        }
                    }
                    if vals.iter().all(|&v| v == depth) {
                        (b, None, true)
                    } else if vals.iter().all(|&v| v == outside) {
                        (b, None, false)
                    } else {
                        (b, Some(vals), false)
                    }
                },
            )
            .collect();

        // 4. The brick table: stored bricks, and constants elsewhere.
        let mut table: Vec<u32> = (0..nbricks as u32)
            .map(|b| {
                let c = UVec3::new(
                    b % bdims.x,
                    (b / bdims.x) % bdims.y,
                    b / (bdims.x * bdims.y),
                ) * BRICK
                    + UVec3::splat(BRICK / 2);
                let c = c.min(dims - 1);
                if inside(c.x, c.y, c.z) {
                    CORE
                } else {
                    OUTSIDE
                }
            })
            .collect();
        // Slots 0 and 1: the uniform core and outside bricks (CORE, OUTSIDE).
        let mut data = vec![depth; BRICK_TEXELS];
        data.extend(std::iter::repeat_n(outside, BRICK_TEXELS));
        let mut stored = 0usize;
        for (b, vals, core) in &computed {
            table[*b as usize] = match vals {
                Some(v) => {
                    data.extend_from_slice(v);
                    stored += 1;
                    (stored + 1) as u32
                }
                None if *core => CORE,
                None => OUTSIDE,
            };
        }
        drop(bits);
        let bytes = table.len() * 4 + data.len() * 4;
        let peak_bytes = (bitset_bytes + table_bytes) as usize + 2 * data.len() * 4;
        Ok(DistanceField {
            origin,
            voxel,
            dims,
            bdims,
            table,
            data,
            depth,
            outside,
            clamp_hi: dims.as_vec3() + 1.0,
            stats: DistanceFieldStats {
                dims,
                bricks: bdims,
                stored_bricks: stored,
                computed_bricks: candidates.len(),
                bytes,
                peak_bytes,
                estimated_bytes: peak as usize,
            },
        })
    }

    /// Layer depth h, m (the value stored in the core).
    pub fn depth(&self) -> f32 {
        self.depth
    }

    /// Voxel edge, m.
    pub fn voxel(&self) -> f32 {
        self.voxel
    }

    /// World position of the grid's minimum corner (texel (0,0,0)'s corner).
    pub fn origin(&self) -> Vec3 {
        self.origin
    }

    /// Texels per axis.
    pub fn dims(&self) -> UVec3 {
        self.dims
    }

    /// The value stored outside the band (−2 voxels).
    pub fn outside_value(&self) -> f32 {
        self.outside
    }

    /// What a GPU port of [`DistanceField::sample`] reads: bricks per axis,
    /// the upper clamp (`dims + 1`), the brick table (a data slot per brick)
    /// and the data (`BRICK³` texels per slot, x fastest).
    #[cfg(feature = "gpu")]
    pub(crate) fn gpu_layout(&self) -> (UVec3, Vec3, &[u32], &[f32]) {
        (self.bdims, self.clamp_hi, &self.table, &self.data)
    }

    /// The field as little-endian bytes ([`DistanceField::from_bytes`] reads
    /// them back bit for bit): origin, voxel, depth, outside (f32), dims,
    /// brick dims (u32 ×3), the computed-brick and estimate counts (u64),
    /// then the table's and the data's lengths (u64) and words.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(96 + 4 * (self.table.len() + self.data.len()));
        for x in self.origin.to_array() {
            b.extend(x.to_le_bytes());
        }
        for x in [self.voxel, self.depth, self.outside] {
            b.extend(x.to_le_bytes());
        }
        for x in self
            .dims
            .to_array()
            .into_iter()
            .chain(self.bdims.to_array())
        {
            b.extend(x.to_le_bytes());
        }
        for x in [
            self.stats.computed_bricks as u64,
            self.stats.peak_bytes as u64,
            self.stats.estimated_bytes as u64,
            self.table.len() as u64,
            self.data.len() as u64,
        ] {
            b.extend(x.to_le_bytes());
        }
        for x in &self.table {
            b.extend(x.to_le_bytes());
        }
        for x in &self.data {
            b.extend(x.to_le_bytes());
        }
        b
    }

    /// Reads [`DistanceField::to_bytes`]; `None` when the bytes are not a
    /// consistent field (wrong length, a table slot past the data, sizes
    /// that do not match).
    pub fn from_bytes(b: &[u8]) -> Option<DistanceField> {
        let mut at = 0usize;
        let mut take = |n: usize| -> Option<&[u8]> {
            let s = b.get(at..at.checked_add(n)?)?;
            at += n;
            Some(s)
        };
        let mut f32s = [0f32; 6];
        for x in &mut f32s {
            *x = f32::from_le_bytes(take(4)?.try_into().ok()?);
        }
        let mut u32s = [0u32; 6];
        for x in &mut u32s {
            *x = u32::from_le_bytes(take(4)?.try_into().ok()?);
        }
        let mut u64s = [0u64; 5];
        for x in &mut u64s {
            *x = u64::from_le_bytes(take(8)?.try_into().ok()?);
        }
        let (nt, nd) = (
            usize::try_from(u64s[3]).ok()?,
            usize::try_from(u64s[4]).ok()?,
        );
        let table: Vec<u32> = take(nt.checked_mul(4)?)?
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let data: Vec<f32> = take(nd.checked_mul(4)?)?
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        if at != b.len() {
            return None;
        }
        let dims = UVec3::new(u32s[0], u32s[1], u32s[2]);
        let bdims = UVec3::new(u32s[3], u32s[4], u32s[5]);
        let bt = BRICK_TEXELS;
        let consistent = dims.min_element() > 0
            && bdims == (dims + UVec3::splat(BRICK - 1)) / BRICK
            && table.len() as u64 == bdims.x as u64 * bdims.y as u64 * bdims.z as u64
            && data.len().is_multiple_of(bt)
            && data.len() >= 2 * bt
            && table.iter().all(|&s| (s as usize) < data.len() / bt)
            && f32s.iter().all(|x| x.is_finite())
            && f32s[3] > 0.0;
        if !consistent {
            return None;
        }
        let stored = data.len() / bt - 2;
        Some(DistanceField {
            origin: Vec3::new(f32s[0], f32s[1], f32s[2]),
            voxel: f32s[3],
            dims,
            bdims,
            depth: f32s[4],
            outside: f32s[5],
            clamp_hi: dims.as_vec3() + 1.0,
            stats: DistanceFieldStats {
                dims,
                bricks: bdims,
                stored_bricks: stored,
                computed_bricks: u64s[0] as usize,
                bytes: table.len() * 4 + data.len() * 4,
                peak_bytes: u64s[1] as usize,
                estimated_bytes: u64s[2] as usize,
            },
            table,
            data,
        })
    }

    /// Build statistics (sizes, bricks, bytes).
    pub fn stats(&self) -> &DistanceFieldStats {
        &self.stats
    }

    /// The texel (i, j, k) (no bounds clamping: callers clamp).
    #[inline(always)]
    pub fn texel(&self, i: u32, j: u32, k: u32) -> f32 {
        let b = (i / BRICK) + self.bdims.x * ((j / BRICK) + self.bdims.y * (k / BRICK));
        // The uniform bricks' slots hold their constant: no match needed.
        let l = ((k % BRICK) * BRICK + (j % BRICK)) * BRICK + (i % BRICK);
        self.data[self.table[b as usize] as usize * BRICK_TEXELS + l as usize]
    }

    /// D(p), m: trilinear with texel centres at (i + ½)·voxel and
    /// clamp-to-edge (module docs). Positive inside up to h, 0 on the surface,
    /// down to −2 voxels outside.
    #[inline(always)]
    pub fn sample(&self, p: Vec3) -> f32 {
        let x = (p - self.origin) / self.voxel - Vec3::splat(0.5);
        // floor by truncation (no libm call), clamped far outside the grid
        // so the integer conversion cannot saturate.
        // (glam's max/min return the non-NaN operand, so a NaN coordinate
        // becomes −2: every component is finite and within [−2, dims + 1].)
        let x = x.max(Vec3::splat(-2.0)).min(self.clamp_hi);
        // floor and fraction of the three axes at once (SSE2 lanes, the
        // scalar truncate-and-step-down's bits: `noise::floor3`).
        let ([ix, iy, iz], f) = super::noise::floor3(x);
        // Per axis: the two texel indices (clamp-to-edge).
        let axis = |i: i32, n: u32| -> (u32, u32) {
            let n = n as i32 - 1;
            (i.max(0).min(n) as u32, (i + 1).max(0).min(n) as u32)
        };
        let (x0, x1) = axis(ix, self.dims.x);
        let (y0, y1) = axis(iy, self.dims.y);
        let (z0, z1) = axis(iz, self.dims.z);
        let (fx, fy, fz) = (f.x, f.y, f.z);
        /// The trilinear blend of the texels `t(a, b, c)`, corner (a, b, c)
        /// ∈ {0, 1}³, x first, then y, then z.
        #[inline(always)]
        fn blend(t: impl Fn(usize, usize, usize) -> f32, fx: f32, fy: f32, fz: f32) -> f32 {
            let lerp = |a: f32, b: f32, w: f32| a + (b - a) * w;
            let c00 = lerp(t(0, 0, 0), t(1, 0, 0), fx);
            let c10 = lerp(t(0, 1, 0), t(1, 1, 0), fx);
            let c01 = lerp(t(0, 0, 1), t(1, 0, 1), fx);
            let c11 = lerp(t(0, 1, 1), t(1, 1, 1), fx);
            lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz)
        }
        // Texel (i, j, k) lives in brick (i/8, j/8, k/8) at local offset
        // 64·(k%8) + 8·(j%8) + i%8: both split into per-axis terms.
        let (bdx, bdy) = (self.bdims.x, self.bdims.y);
        let bt = [
            [x0 / BRICK, x1 / BRICK],
            [bdx * (y0 / BRICK), bdx * (y1 / BRICK)],
            [bdx * bdy * (z0 / BRICK), bdx * bdy * (z1 / BRICK)],
        ];
        let lt = [
            [x0 % BRICK, x1 % BRICK],
            [BRICK * (y0 % BRICK), BRICK * (y1 % BRICK)],
            [BRICK * BRICK * (z0 % BRICK), BRICK * BRICK * (z1 % BRICK)],
        ];
        // Fast path (7 lookups in 8 per axis): all 8 texels in one brick, so
        // one brick-table read. A constant brick returns its value directly:
        // the trilinear blend of 8 equal values c is c bit for bit
        // (c + (c − c)·w = c + 0 = c for finite w and c ≠ 0), so both paths
        // give the same bits.
        if bt[0][0] == bt[0][1] && bt[1][0] == bt[1][1] && bt[2][0] == bt[2][1] {
            let b = bt[0][0] + bt[1][0] + bt[2][0];
            let slot = match self.table[b as usize] {
                CORE => return self.depth,
                OUTSIDE => return self.outside,
                s => s as usize * BRICK_TEXELS,
            };
            let data = &self.data[slot..slot + BRICK_TEXELS];
            return blend(
                |a, b, c| data[(lt[0][a] + lt[1][b] + lt[2][c]) as usize],
                fx,
                fy,
                fz,
            );
        }
        blend(
            // Every table entry is a data slot (the uniform bricks' slots
            // hold their constant), so each corner is two plain loads.
            |a, b, c| {
                let s = self.table[(bt[0][a] + bt[1][b] + bt[2][c]) as usize];
                self.data[s as usize * BRICK_TEXELS + (lt[0][a] + lt[1][b] + lt[2][c]) as usize]
            },
            fx,
            fy,
            fz,
        )
    }
}

/// The box test's safety margin, in voxels: a triangle is skipped only when
/// the distance from the texel to its bounding box exceeds the best distance
/// so far by this much (see [`CandidateList::scan`]).
const BOX_SKIP_MARGIN: f32 = 1e-3;

/// A brick's candidate triangles in scan order (sorted by distance to the
/// brick centre), with their bounding boxes by component, padded to a
/// multiple of 4 lanes: the per-texel scan tests 4 boxes at once (SSE2
/// `Vec4`) and evaluates the exact point–triangle distance only for the
/// triangles whose box can still beat the best distance.
#[derive(Default)]
struct CandidateList {
    /// Distance of each candidate from the brick centre (+∞ in the padding).
    e: Vec<f32>,
    slot: Vec<u32>,
    lo: [Vec<f32>; 3],
    hi: [Vec<f32>; 3],
}

impl CandidateList {
    fn fill(&mut self, bvh: &Bvh, cands: &[(f32, u32)]) {
        let n = cands.len().next_multiple_of(4);
        self.e.clear();
        self.slot.clear();
        for a in 0..3 {
            self.lo[a].clear();
            self.hi[a].clear();
        }
        for &(e, slot) in cands {
            let [a, b, c] = *bvh.slot_corners(slot);
            let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
            self.e.push(e);
            self.slot.push(slot);
            for k in 0..3 {
                self.lo[k].push(lo[k]);
                self.hi[k].push(hi[k]);
            }
        }
        // Padding: e = +∞ ends the scan before a padded lane is used.
        self.e.resize(n, f32::INFINITY);
        self.slot.resize(n, 0);
        for k in 0..3 {
            self.lo[k].resize(n, f32::INFINITY);
            self.hi[k].resize(n, f32::INFINITY);
        }
    }

    /// The smallest squared distance from `p` (at `r` from the brick
    /// centre) to the candidates, starting from `best2` (the squared clamp),
    /// and the slot that gave it (`seed` when none beat `best2`): the value
    /// of the plain scan
    ///
    /// ```text
    /// for (e, t) in candidates (sorted by e):
    ///     if e − r > 0 and (e − r)² ≥ best2: stop
    ///     best2 = min(best2, d²(p, t))
    /// ```
    ///
    /// with one saving: a triangle whose bounding box lies farther from `p`
    /// than `√min(best2, d²(p, seed)) + margin` is not evaluated (`seed`: the
    /// previous texel's nearest triangle, evaluated first). Its distance is
    /// at least the box's, so it is farther than the seed and than the
    /// plain scan's result, and the min does not change; the margin (10⁻³
    /// voxel) covers the f32 rounding of the two distances (both are
    /// computed relative to nearby points, errors ≲ 10⁻⁶ of the band).
    /// Skipping can only delay the stop (best2 stays larger), and a
    /// triangle past the plain scan's stop is farther than its result by
    /// the triangle inequality `d(p, t) ≥ e_t − r`, so the result is the
    /// plain scan's bits wherever that f32 lower bound holds (every texel
    /// of the shipped scenes: `cmp` of their rendered EXRs checks it).
    #[inline]
    fn scan(
        &self,
        bvh: &Bvh,
        p: Vec3,
        r: f32,
        mut best2: f32,
        margin: f32,
        seed: u32,
    ) -> (f32, u32) {
        let grow = |b2: f32| {
            let t = b2.sqrt() + margin;
            t * t
        };
        let mut best_slot = seed;
        let seed_d2 = if seed == u32::MAX {
            f32::INFINITY
        } else {
            bvh.slot_d2(p, seed)
        };
        let mut thr = grow(best2.min(seed_d2));
        let (px, py, pz) = (Vec4::splat(p.x), Vec4::splat(p.y), Vec4::splat(p.z));
        let rv = Vec4::splat(r);
        let load = |v: &[f32], k: usize| Vec4::from_slice(&v[k..k + 4]);
        for k in (0..self.e.len()).step_by(4) {
            let dx = (load(&self.lo[0], k) - px)
                .max(px - load(&self.hi[0], k))
                .max(Vec4::ZERO);
            let dy = (load(&self.lo[1], k) - py)
                .max(py - load(&self.hi[1], k))
                .max(Vec4::ZERO);
            let dz = (load(&self.lo[2], k) - pz)
                .max(pz - load(&self.hi[2], k))
                .max(Vec4::ZERO);
            let box_d2 = dx * dx + dy * dy + dz * dz;
            let pass = box_d2.cmple(Vec4::splat(thr)).bitmask();
            if pass == 0 {
                // No lane is evaluated, so best2 stays: stop at the first
                // lane whose lower bound stops the plain scan.
                let lb = load(&self.e, k) - rv;
                if (lb.cmpgt(Vec4::ZERO) & (lb * lb).cmpge(Vec4::splat(best2))).any() {
                    return (best2, best_slot);
                }
                continue;
            }
            for lane in 0..4 {
                let lb = self.e[k + lane] - r;
                if lb > 0.0 && lb * lb >= best2 {
                    return (best2, best_slot);
                }
                if pass & (1 << lane) != 0 {
                    let slot = self.slot[k + lane];
                    let d2 = if slot == seed {
                        seed_d2
                    } else {
                        bvh.slot_d2(p, slot)
                    };
                    if d2 < best2 {
                        best2 = d2;
                        best_slot = slot;
                        thr = grow(best2.min(seed_d2));
                    }
                }
            }
        }
        (best2, best_slot)
    }
}

/// Sets the bits of texels whose centre x lies in [start + t0, start + t1).
fn fill_row(words: &mut [u64], t0: f32, t1: f32, start_x: f32, origin_x: f32, voxel: f32, n: u32) {
    // Centre of texel i: origin_x + (i + ½)·voxel. Inside when x0 ≤ centre < x1.
    let x0 = start_x + t0;
    let x1 = start_x + t1;
    let i0 = ((x0 - origin_x) / voxel - 0.5).ceil().max(0.0) as u32;
    let i1 = (((x1 - origin_x) / voxel - 0.5).ceil().max(0.0) as u32).min(n);
    for i in i0..i1 {
        words[(i / 64) as usize] |= 1u64 << (i % 64);
    }
}

/// Chebyshev dilation of a brick mask by `r` bricks (separable max filter).
fn dilate(mask: &mut [u8], d: UVec3, r: u32) {
    if r == 0 {
        return;
    }
    let idx = |x: u32, y: u32, z: u32| (x + d.x * (y + d.y * z)) as usize;
    for axis in 0..3 {
        let src = mask.to_vec();
        for z in 0..d.z {
            for y in 0..d.y {
                for x in 0..d.x {
                    let p = [x, y, z];
                    let c = p[axis];
                    let lo = c.saturating_sub(r);
                    let hi = (c + r).min(d[axis] - 1);
                    let mut any = 0u8;
                    for q in lo..=hi {
                        let mut pp = p;
                        pp[axis] = q;
                        any |= src[idx(pp[0], pp[1], pp[2])];
                    }
                    mask[idx(x, y, z)] = any;
                }
            }
        }
    }
}
