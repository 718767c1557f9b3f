//! cloudref — a pure-CPU reference renderer for realistic clouds, built on the
//! collector-area method of Bouthors, Neyret, Max, Bruneton and Crassin
//! (AFIG 2007 / I3D 2008).
//!
//! Data flows one way: a module uses only modules on the lines above its own
//! (`docs/algorithm.md` is the renderer's specification).
//!
//! ```text
//! 0  error  rng  progress  plot  util (atomic, checksum)  data  shader   utilities; data = the shipped tables; shader = the kernel's f32 math
//! 1  optics  geometry  film
//! 2  transport (optics, shader, util)    scene (geometry, optics)
//! 3  lightmaps (geometry, scene, shader)    reference (film, geometry, optics, scene, transport)
//!    export (film, optics, transport)
//! 4  render (film, geometry, lightmaps, optics, scene, shader, transport, util)
//!    gpu (render's GPU backend: the kernel's inputs and types, wgpu)
//! 5  validate (film, geometry, reference, render, scene, transport)
//! ```
//!
//! The library is the product; the `cloudref` binary is a thin front over it.

pub mod data;
pub mod error;
pub mod export;
pub mod film;
pub mod geometry;
pub mod gpu;
pub mod lightmaps;
pub mod optics;
pub mod plot;
pub mod progress;
pub mod reference;
pub mod render;
pub mod rng;
pub mod scene;
pub mod shader;
pub mod transport;
pub mod util;
pub mod validate;

pub use error::{Error, Result};
/// The atomic-file functions under their first path (`cloudref::atomic`); they
/// live in [`util::atomic`].
pub use util::atomic;
