//! The image reader (OpenEXR or PNG into a Film), both PNG domains.
#![no_main]
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let p = common::scratch("img");
    if std::fs::write(&p, data).is_err() {
        return;
    }
    let _ = cloudref::film::read_image(&p, cloudref::film::PngDomain::Code);
    let _ = cloudref::film::read_image_layer(&p, "group.2", cloudref::film::PngDomain::Linear);
});
