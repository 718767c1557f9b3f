//! The OBJ loader, then the closed-mesh validation and the BVH build.
#![no_main]
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let p = common::scratch("obj");
    if std::fs::write(&p, data).is_err() {
        return;
    }
    if let Ok(mut m) = cloudref::geometry::mesh::Mesh::load_obj(&p) {
        if m.validate_closed(&p).is_ok() {
            let _ = cloudref::geometry::bvh::Bvh::build(&m);
        }
    }
});
