//! Shared utilities that are not part of any one stage of the renderer.

pub mod atomic;
pub mod checksum;
pub mod exact;
pub mod framed;
