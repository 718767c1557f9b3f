//! Inputs found by the fuzz targets of `tests/fuzz/` (docs/robustness.md),
//! kept as regression tests: each must give a clear error, not a crash or an
//! out-of-memory abort.

use cloudref::film::{read_image, PngDomain};

/// `image` target, 15 202 executions: a 3.6 kB EXR whose data window is
/// 67 108 870 × 4 made the decoder allocate 16 GB before any size check
/// (libFuzzer out-of-memory). The declared size is now checked from the
/// header first.
#[test]
fn exr_with_a_huge_data_window_is_rejected_before_decoding() {
    let bytes = include_bytes!("fuzz/regressions/image-oom-huge-data-window.exr");
    let p = std::env::temp_dir().join(format!("cloudref-fuzz-reg-{}.exr", std::process::id()));
    std::fs::write(&p, bytes).unwrap();
    let e = read_image(&p, PngDomain::Code).unwrap_err().to_string();
    let _ = std::fs::remove_file(&p);
    assert!(e.contains("dataWindow") && e.contains("67108870x4"), "{e}");
}
