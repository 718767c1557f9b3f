//! `cloudref reference --checkpoint/--resume`: a run stopped after 3 samples
//! and resumed to 7 writes the same EXR bytes as an uninterrupted 7-sample
//! run (and as 1 + 2 + 4 threads would: sums are per pixel in sample order);
//! a checkpoint from other settings, a corrupt one, or one holding more
//! samples than asked are clear errors (exit 2) that write nothing.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cloudref"))
}

const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/sphere.toml");

fn reference(
    threads: &str,
    spp: &str,
    seed: &str,
    out: &Path,
    ckpt: Option<&Path>,
) -> std::process::Output {
    let mut c = bin();
    c.args(["--threads", threads, "reference", SCENE, "--spp", spp])
        .args(["--width", "10", "--height", "8", "--seed", seed, "--jitter"])
        .args(["--set", "cloud.sphere.subdivisions=2", "-o"])
        .arg(out);
    if let Some(p) = ckpt {
        c.arg("--checkpoint")
            .arg(p)
            .args(["--checkpoint-every-s", "0", "--resume"]);
    }
    c.output().unwrap()
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("cloudref-ref-resume-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn resumed_run_is_bit_identical_and_bad_checkpoints_are_refused() {
    let d = dir();
    let full = d.join("full.exr");
    let st = reference("2", "7", "5", &full, None);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );

    // Interrupted after 3 samples (its checkpoint is the state at 3), then resumed to 7.
    let ck = d.join("run.ckpt");
    let part = d.join("part.exr");
    let st = reference("1", "3", "5", &part, Some(&ck));
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert!(ck.exists());
    let resumed = d.join("resumed.exr");
    let st = reference("4", "7", "5", &resumed, Some(&ck));
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let (a, b) = (
        std::fs::read(&full).unwrap(),
        std::fs::read(&resumed).unwrap(),
    );
    assert!(a == b, "resumed EXR differs from the uninterrupted run");
    // The 3-sample image differs from the 7-sample one (the test can fail).
    assert!(std::fs::read(&part).unwrap() != a);

    // Resuming a 7-sample checkpoint with --spp 5: refused, nothing written.
    let out = d.join("fewer.exr");
    let st = reference("2", "5", "5", &out, Some(&ck));
    assert_eq!(st.status.code(), Some(2));
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(err.contains("--spp") && err.contains('7'), "{err}");
    assert!(!out.exists());

    // Another seed: the fingerprint does not match.
    let out = d.join("other.exr");
    let st = reference("2", "9", "6", &out, Some(&ck));
    assert_eq!(st.status.code(), Some(2));
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("run.ckpt") && err.contains("fingerprint"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists());

    // The same run with the other walks: refused, naming the flag.
    let out = d.join("walks.exr");
    let st = bin()
        .args(["--threads", "2", "reference", SCENE, "--spp", "9"])
        .args(["--width", "10", "--height", "8", "--seed", "5", "--jitter"])
        .args([
            "--set",
            "cloud.sphere.subdivisions=2",
            "--walks",
            "per-channel",
            "-o",
        ])
        .arg(&out)
        .arg("--checkpoint")
        .arg(&ck)
        .arg("--resume")
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("fingerprint") && err.contains("--walks"),
        "{err}"
    );
    assert!(!out.exists());

    // A truncated checkpoint: checksum error naming the file.
    let bytes = std::fs::read(&ck).unwrap();
    std::fs::write(&ck, &bytes[..bytes.len() / 2]).unwrap();
    let st = reference("2", "9", "5", &out, Some(&ck));
    assert_eq!(st.status.code(), Some(2));
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("run.ckpt") && err.contains("checksum"),
        "{err}"
    );
    assert!(!out.exists());

    // --resume without --checkpoint is a flag error.
    let st = bin()
        .args(["reference", SCENE, "--resume", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    assert!(!out.exists());
    std::fs::remove_dir_all(&d).ok();
}
