//! Closed triangle meshes: storage, OBJ loading and validation.
//!
//! A cloud mesh bounds a volume, so inside/outside must be well defined: the
//! mesh must be **closed** (every edge shared by exactly two triangles) and
//! **consistently wound** (the two triangles of an edge traverse it in opposite
//! directions). Triangles are counter-clockwise seen from outside, so the
//! geometric normal `(v1 − v0) × (v2 − v0)` points **outward**; a closed mesh
//! whose signed volume comes out negative is flipped on load so this holds.
//!
//! Validation ([`Mesh::validate`]) reports, with counts:
//! - non-finite coordinates (error: nothing downstream can use them),
//! - open (boundary) edges and non-manifold edges (error: inside is undefined),
//! - inconsistently wound edges (error: outward normals are undefined),
//! - degenerate (zero-area) triangles (warning `degenerate-triangles`: they are
//!   never hit by the ray tests and do not change inside/outside, so they are kept).

use std::collections::HashMap;
use std::path::Path;

use glam::Vec3;

use crate::{Error, Result};

/// An indexed triangle mesh in world space (metres).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions, metres.
    pub positions: Vec<Vec3>,
    /// Triangles as indices into `positions`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// What [`Mesh::validate`] found. Counts of zero mean "none".
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshReport {
    /// Vertices with a NaN or infinite coordinate.
    pub non_finite_vertices: usize,
    /// Triangles with an index past the vertex array.
    pub bad_indices: usize,
    /// Triangles of zero area (repeated or collinear vertices).
    pub degenerate_triangles: usize,
    /// Edges used by exactly one triangle (holes).
    pub open_edges: usize,
    /// Edges used by three or more triangles.
    pub non_manifold_edges: usize,
    /// Edges whose two triangles traverse them in the same direction.
    pub inconsistent_edges: usize,
    /// Signed enclosed volume, m³ (positive when normals point outward).
    pub signed_volume: f64,
}

impl MeshReport {
    /// True when the mesh bounds a volume with outward normals: no errors.
    pub fn is_closed_and_consistent(&self) -> bool {
        self.non_finite_vertices == 0
            && self.bad_indices == 0
            && self.open_edges == 0
            && self.non_manifold_edges == 0
            && self.inconsistent_edges == 0
    }

    /// Named warnings (not errors), e.g. `"degenerate-triangles: 3"`.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.degenerate_triangles > 0 {
            w.push(format!(
                "degenerate-triangles: {} zero-area triangles (kept; never hit)",
                self.degenerate_triangles
            ));
        }
        w
    }

    /// The error, if any, as one message with counts and the fix.
    fn error_message(&self) -> Option<(String, &'static str)> {
        if self.non_finite_vertices > 0 {
            return Some((
                format!(
                    "{} vertices have NaN or infinite coordinates",
                    self.non_finite_vertices
                ),
                "re-export the mesh; every coordinate must be a finite number of metres",
            ));
        }
        if self.bad_indices > 0 {
            return Some((
                format!("{} triangles index past the vertex list", self.bad_indices),
                "re-export the mesh",
            ));
        }
        if self.open_edges > 0 || self.non_manifold_edges > 0 {
            return Some((
                format!(
                    "mesh is not watertight: {} open edges, {} non-manifold edges; inside/outside is undefined",
                    self.open_edges, self.non_manifold_edges
                ),
                "close the holes (e.g. Blender: Select > All by Trait > Non Manifold, then Fill) and weld duplicate vertices",
            ));
        }
        if self.inconsistent_edges > 0 {
            return Some((
                format!(
                    "inconsistent winding: {} edges are traversed in the same direction by both of their triangles",
                    self.inconsistent_edges
                ),
                "recalculate normals outside (e.g. Blender: Mesh > Normals > Recalculate Outside)",
            ));
        }
        None
    }
}

impl Mesh {
    /// Builds a mesh from positions and triangles (no validation).
    pub fn new(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Self {
        Mesh {
            positions,
            triangles,
        }
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The three corners of triangle `i`.
    #[inline]
    pub fn corners(&self, i: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[i];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Axis-aligned bounds (min, max); (0, 0) for an empty mesh.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        if self.positions.is_empty() {
            return (Vec3::ZERO, Vec3::ZERO);
        }
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for &p in &self.positions {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        (lo, hi)
    }

    /// Total surface area, m².
    pub fn area(&self) -> f64 {
        (0..self.triangles.len())
            .map(|i| {
                let [a, b, c] = self.corners(i);
                0.5 * (b - a).as_dvec3().cross((c - a).as_dvec3()).length()
            })
            .sum()
    }

    /// The signed enclosed volume (m³, positive when the normals point
    /// outward; [`MeshReport::signed_volume`]): Σ v0 · (v1 × v2) / 6 over
    /// the triangles whose indices are in range, without the edge checks of
    /// [`Mesh::validate`].
    pub fn signed_volume(&self) -> f64 {
        let n = self.positions.len() as u32;
        let mut vol = 0.0f64;
        for t in &self.triangles {
            if t.iter().any(|&i| i >= n) {
                continue;
            }
            let [a, b, c] = t.map(|i| self.positions[i as usize].as_dvec3());
            vol += a.dot(b.cross(c)) / 6.0;
        }
        vol
    }

    /// Checks the mesh and returns counts of every problem (see the module docs).
    pub fn validate(&self) -> MeshReport {
        let mut r = MeshReport {
            non_finite_vertices: self.positions.iter().filter(|p| !p.is_finite()).count(),
            ..Default::default()
        };
        let n = self.positions.len() as u32;
        // Directed-edge bookkeeping: every use of an undirected edge (lo, hi)
        // as `(lo·2³² + hi, d)` (d: traversed hi→lo), sorted so that each
        // edge's uses are adjacent (a sort is several times faster than a
        // hash map at 10⁵–10⁶ edges).
        let mut edges: Vec<(u64, bool)> = Vec::with_capacity(self.triangles.len() * 3);
        for t in &self.triangles {
            if t.iter().any(|&i| i >= n) {
                r.bad_indices += 1;
                continue;
            }
            let [a, b, c] = [
                self.positions[t[0] as usize].as_dvec3(),
                self.positions[t[1] as usize].as_dvec3(),
                self.positions[t[2] as usize].as_dvec3(),
            ];
            let cr = (b - a).cross(c - a);
            if cr.length_squared().is_nan()
                || cr.length_squared() <= 0.0
                || t[0] == t[1]
                || t[1] == t[2]
                || t[0] == t[2]
            {
                r.degenerate_triangles += 1;
            }
            for k in 0..3 {
                let (u, v) = (t[k], t[(k + 1) % 3]);
                if u == v {
                    continue;
                }
                let (lo, hi) = (u.min(v) as u64, u.max(v) as u64);
                edges.push(((lo << 32) | hi, u > v));
            }
        }
        edges.sort_unstable();
        for uses in edges.chunk_by(|a, b| a.0 == b.0) {
            let b = uses.iter().filter(|e| e.1).count();
            let f = uses.len() - b;
            match f + b {
                1 => r.open_edges += 1,
                2 => {
                    if f != 1 {
                        r.inconsistent_edges += 1;
                    }
                }
                _ => r.non_manifold_edges += 1,
            }
        }
        r.signed_volume = self.signed_volume();
        r
    }

    /// Validates and makes normals point outward: returns an error for
    /// non-finite, open, non-manifold or inconsistently wound meshes (naming
    /// `file`), flips the winding when the signed volume is negative, and
    /// returns the named warnings.
    pub fn validate_closed(&mut self, file: &Path) -> Result<Vec<String>> {
        if self.triangles.is_empty() {
            return Err(Error::input(
                file,
                "mesh",
                "the mesh has no triangles",
                "give a closed triangle mesh",
            ));
        }
        let r = self.validate();
        if let Some((msg, fix)) = r.error_message() {
            return Err(Error::input(file, "mesh", msg, fix));
        }
        if r.signed_volume.abs() <= 0.0 || !r.signed_volume.is_finite() {
            return Err(Error::input(
                file,
                "mesh",
                "the mesh encloses no volume",
                "give a closed mesh around a volume",
            ));
        }
        if r.signed_volume < 0.0 {
            self.flip();
        }
        Ok(r.warnings())
    }

    /// Reverses the winding of every triangle (normals flip).
    pub fn flip(&mut self) {
        for t in &mut self.triangles {
            t.swap(1, 2);
        }
    }

    /// Applies `p ↦ p · scale + offset` to every vertex.
    pub fn transform(&mut self, scale: Vec3, offset: Vec3) {
        for p in &mut self.positions {
            *p = *p * scale + offset;
        }
        if scale.x * scale.y * scale.z < 0.0 {
            self.flip();
        }
    }

    /// Loads every object of a Wavefront OBJ file into one mesh (polygons are
    /// triangulated, positions shared between faces are welded by index).
    /// The result is not validated; call [`Mesh::validate_closed`].
    pub fn load_obj(path: &Path) -> Result<Mesh> {
        if !path.is_file() {
            return Err(Error::input(
                path,
                "mesh",
                "mesh file not found",
                "check the path (relative paths are relative to the scene file)",
            ));
        }
        let opts = tobj::LoadOptions {
            triangulate: true,
            single_index: false,
            ignore_points: true,
            ignore_lines: true,
        };
        let (models, _materials) = tobj::load_obj(path, &opts).map_err(|e| {
            Error::input(
                path,
                "obj",
                format!("cannot read OBJ: {e}"),
                "give a valid Wavefront OBJ file",
            )
        })?;
        // Weld bit-identical positions (exporters often repeat a vertex per
        // object or per UV seam), so shared edges are recognised as shared.
        let mut mesh = Mesh::default();
        let mut weld: HashMap<[u32; 3], u32> = HashMap::new();
        for m in models {
            let p = &m.mesh.positions;
            let remap: Vec<u32> = p
                .chunks_exact(3)
                .map(|v| {
                    let key = [v[0].to_bits(), v[1].to_bits(), v[2].to_bits()];
                    *weld.entry(key).or_insert_with(|| {
                        mesh.positions.push(Vec3::new(v[0], v[1], v[2]));
                        (mesh.positions.len() - 1) as u32
                    })
                })
                .collect();
            for t in m.mesh.indices.chunks_exact(3) {
                let r = |i: u32| remap.get(i as usize).copied().unwrap_or(u32::MAX);
                mesh.triangles.push([r(t[0]), r(t[1]), r(t[2])]);
            }
        }
        Ok(mesh)
    }

    /// Writes the mesh as a Wavefront OBJ file (atomically).
    pub fn write_obj(&self, path: &Path) -> Result<()> {
        use std::fmt::Write;
        let mut s = String::with_capacity(self.positions.len() * 40 + self.triangles.len() * 24);
        // Writing into a String cannot fail.
        let _ = writeln!(s, "# cloudref mesh: {} triangles", self.triangles.len());
        for p in &self.positions {
            let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
        }
        for t in &self.triangles {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        crate::atomic::write_bytes_atomic(path, s.as_bytes())
    }

    /// A stable byte serialisation (little-endian f32 positions then u32
    /// indices), used to test that generators are deterministic.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.positions.len() * 12 + self.triangles.len() * 12);
        for p in &self.positions {
            for c in p.to_array() {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
        for t in &self.triangles {
            for i in t {
                out.extend_from_slice(&i.to_le_bytes());
            }
        }
        out
    }
}
