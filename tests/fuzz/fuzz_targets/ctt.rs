//! The transport-table reader (.ctt), then lookups on what it accepted.
#![no_main]
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let b = common::with_checksum(data);
    let p = std::path::Path::new("fuzz.ctt");
    if let Ok(t) = cloudref::transport::TransportTable::from_bytes(&b, p) {
        for g in 0..9 {
            for (mu_v, mu_l, d, tt) in [(1.0, 1.0, 0.0, 1.0), (-1.0, 0.0, 5.0, 5.0), (0.3, 0.7, 1.0, 1e6)] {
                let _ = t.lookup(cloudref::transport::Group::new(g), mu_v, 0.5, mu_l, d, tt);
            }
        }
    }
});
