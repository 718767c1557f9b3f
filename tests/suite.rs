//! Every integration test of cloudref, built as one test binary.
//!
//! One binary links the library once instead of once per file, which keeps a
//! cold `cargo test --release` within minutes on two cores. Each file of
//! tests/ is a module here under its own name, so a file's tests run with a
//! filter on that name, e.g. `cargo test --release --test suite render_lanes::`
//! (or one test: `cargo test --release --test suite render::slab_single`).
//! A new test file gets a `mod` line below (`Cargo.toml` sets
//! `autotests = false`, so a file not listed here is not built).
mod cli_outputs;
mod cli_util;
mod cluster_slurm;
mod compare_cli;
mod compare_layers;
mod compare_metrics;
mod converge;
mod data_install;
mod density_march;
mod export;
mod film_io;
mod fit;
mod geometry_bvh;
mod geometry_field;
mod geometry_field_cache;
mod geometry_mesh;
mod gpu;
mod kernel_math;
mod lightmaps_build;
mod lightmaps_coverage;
mod lightmaps_geometry;
mod lightmaps_sampler;
mod lightmaps_scene;
mod lightmaps_tau;
mod optics_cli;
mod optics_mie;
mod optics_poly;
mod physics_reference;
mod reference;
mod reference_cli;
mod reference_resume;
mod reference_walks;
mod render;
mod render_cli;
mod render_lanes;
mod render_sequence;
mod robust_bad_input;
mod robust_determinism;
mod robust_extremes;
mod robust_fuzz_regressions;
mod scene_cli;
mod scene_doc;
mod scene_errors;
mod scene_shipped;
mod scenes_gallery;
mod table_lanes;
mod tradeoff;
mod transport_c1;
mod transport_cli;
mod transport_physics;
mod transport_shipped;
mod transport_table;
mod transport_validation;
