//! What the tests that run the `cloudref` binary check alike.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The JSON a `--json` command printed, after checking that it exited 0
/// (its stderr in the failure message).
pub fn json_of(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Runs `cloudref ARGS… --json FLAG DIR/NAME` from the repository root, in
/// a new scratch directory DIR (returned; the caller removes it), and
/// checks that it succeeds, that its JSON names the file under `key`, and
/// that the file is, byte for byte, the shipped data file `shipped` (a path
/// relative to the root): the command that regenerates a shipped file
/// reproduces it.
pub fn assert_writes_the_shipped_file(
    args: &[&str],
    flag: &str,
    key: &str,
    name: &str,
    shipped: &str,
) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("cloudref-{key}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(name);
    let out = Command::new(env!("CARGO_BIN_EXE_cloudref"))
        .current_dir(root)
        .args(args)
        .args(["--json", flag])
        .arg(&file)
        .output()
        .unwrap();
    let v = json_of(&out);
    let named = v[key].as_str().unwrap_or_default();
    assert!(named.ends_with(name), "{key}: {named:?}");
    let want = std::fs::read(root.join(shipped)).unwrap();
    assert!(
        std::fs::read(&file).unwrap() == want,
        "{} differs from {shipped}",
        file.display()
    );
    dir
}
