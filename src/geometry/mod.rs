//! Cloud geometry: meshes (OBJ and procedural), the BVH ray queries, the
//! narrow-band distance field and the hypertexture density ρ(p) (paper §8).
//!
//! World frame: metres, **+y up**. Meshes are closed, counter-clockwise seen
//! from outside (outward normals). The hot path (ray tests, field sampling,
//! noise, density) is f32, as the paper's GPU shader computes it.

pub mod bvh;
pub mod generate;
pub mod mesh;
pub mod noise;

pub use bvh::{Bvh, Crossing, Hit, Ray};
pub use mesh::{Mesh, MeshReport};
