//! The collector-area renderer (paper sections 6–8). This module will hold
//! the per-pixel kernel; the post-processing stages that follow the kernel
//! (aerial perspective, tone mapping) live in [`post`].

pub mod post;
