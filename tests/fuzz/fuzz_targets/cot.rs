//! The optics phase-table reader (.cot), then the tabulated phase functions.
#![no_main]
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let b = common::with_checksum(data);
    let p = std::path::Path::new("fuzz.cot");
    if let Ok(t) = cloudref::optics::table_file::PhaseTableFile::from_bytes(&b, p) {
        for w in 0..t.wavelengths_nm.len() {
            let _ = t.tabulated(w);
        }
    }
});
