//! The compact-fit reader (.ctf).
#![no_main]
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let b = common::with_checksum(data);
    let _ = cloudref::transport::FitModel::from_bytes(&b, std::path::Path::new("fuzz.ctf"));
});
