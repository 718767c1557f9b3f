//! Light-view depth maps, normal map and software MIP pyramids with
//! GPU-exact sampling (paper sections 7 and 8).
//!
//! Every frame the paper renders, from the sun, the depth of the first
//! entry into the cloud `Zmin_L`, of the last exit `Zmax_L`, and the surface
//! normal `N_L` at the first entry. MIP pyramids of these maps give the cloud
//! surface *filtered at a scale σ*: the collector search (section 6.1) reads
//! them to place the tangent slab, and single scattering reads `l(x)`, the
//! distance to the lit surface toward the sun.
//!
//! - [`LightFrame`]: the orthographic light camera (axes, depth origin,
//!   texel size, world ↔ light transforms).
//! - [`LightMaps::build`]: one ray per texel through a [`LightCaster`]
//!   (optionally marching a [`Hypertexture`] for Zmin), then the pyramid.
//! - [`Pyramid`]: premultiplied-alpha MIP levels and their reduction rule.
//! - [`sampler`]: the GPU texture rules (texel centres, clamp-to-edge,
//!   bilinear, trilinear, the LOD from σ), one shader function each.
//! - Queries: [`LightMaps::surface`], [`LightMaps::depth_below_surface`],
//!   [`LightMaps::sun_distance`], [`LightMaps::tangent_slab`] (the collector
//!   search's slab: c′, N, μ_L, t along N, and `d_N = (c′ − p)·N`), and the
//!   along-light ↔ slab-normal conversions [`along_light_to_normal`],
//!   [`normal_to_along_light`].
//!
//! Conventions: metres; depths along the light's propagation direction
//! (`z_axis = −to_sun`); normals are unit, world space, outward (facing the
//! sun side); everything on the query path is f32 in the documented order.
//! The full rule set, written for shader authors, is `docs/lightmaps.md`.
//!
//! Why premultiplied alpha: texels where the light misses the cloud hold
//! `(0, 0)`; averaging `(A·Z, A)` and dividing at the end gives the mean
//! depth of the *covered* texels only, so the silhouette never pulls the
//! filtered surface toward the near plane (paper section 7, after
//! Dachsbacher & Stamminger 2003).

pub mod analytic;
pub mod caster;
pub mod cloud;
pub mod coverage;
pub mod debug;
pub mod frame;
pub mod maps;
pub mod mesh_caster;
pub mod pyramid;
pub mod raster;
pub mod sampler;
pub mod tau;
pub mod texel;

pub use caster::{CastResult, Crossing, Density, Hypertexture, LightCaster};
pub use cloud::cloud_march;
pub use coverage::CoverageSat;
pub use frame::{box_corners, LightFrame};
pub use maps::{
    along_light_to_normal, channel, mu_light, normal_to_along_light, LightMapSettings,
    LightMapStats, LightMaps, SurfaceSample, TangentSlab, Texel, MIN_COVERAGE, MIN_MU,
};
pub use mesh_caster::{MeshCaster, NormalMode};
pub use pyramid::{Level, Pyramid};
pub use tau::OpticalDepthMap;
