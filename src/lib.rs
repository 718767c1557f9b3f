//! cloudref — a pure-CPU reference renderer for realistic clouds, built on the
//! collector-area method of Bouthors, Neyret, Max, Bruneton and Crassin
//! (AFIG 2007 / I3D 2008).
//!
//! Data flows one way (see `docs/`):
//!
//! ```text
//! optics ─┐
//! transport ─┼─► render ─► film
//! scene ─► geometry ─► lightmaps ─┘      reference / validate
//! ```
//!
//! The library is the product; the `cloudref` binary is a thin front over it.

pub mod data;
pub mod error;
pub mod export;
pub mod film;
pub mod geometry;
pub mod lightmaps;
pub mod optics;
pub mod plot;
pub mod progress;
pub mod reference;
pub mod render;
pub mod rng;
pub mod scene;
pub mod transport;
pub mod util;
pub mod validate;

pub use error::{Error, Result};
/// The atomic-file helpers under their first path (`cloudref::atomic`); they
/// live in [`util::atomic`].
pub use util::atomic;
