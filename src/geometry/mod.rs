//! Cloud geometry: meshes (OBJ and procedural), the BVH ray queries, the
//! narrow-band distance field and the hypertexture density ρ(p) (paper §8).
//!
//! World frame: metres, **+y up**. Meshes are closed, counter-clockwise seen
//! from outside (outward normals). The hot path (ray tests, field sampling,
//! noise, density) is f32, as the paper's GPU shader computes it.
//!
//! The entry point is [`CloudGeometry::build`] (scene → mesh + BVH +
//! optional hypertexture at the scene's time, in `crate::scene`: geometry
//! itself knows no scene). Formulas and conventions are
//! written out in `docs/geometry.md`.

#![warn(missing_docs)]

pub mod bvh;
pub mod cloud;
pub mod distance;
pub mod field_cache;
pub mod generate;
pub mod grid;
pub mod hypertexture;
pub mod mesh;
pub mod noise;

pub use bvh::{Bvh, Crossing, Hit, Ray};
pub use cloud::CloudGeometry;
pub use distance::{DistanceField, DistanceFieldStats};
pub use grid::{CrossingGrid, GridWalk};
pub use hypertexture::{Hypertexture, HypertextureParams};
pub use mesh::{Mesh, MeshReport};
pub use noise::Perlin;
