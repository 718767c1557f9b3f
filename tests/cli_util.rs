//! What the tests that run the `cloudref` binary check alike.

use std::path::Path;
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

/// Runs `cloudref ARGS… --json FLAG FILE` from the repository root and
/// checks that it succeeds, that its JSON names `file` under `key`, and that
/// `file` is, byte for byte, the shipped data file `shipped` (a path
/// relative to the root): the command that regenerates a shipped file
/// reproduces it.
pub fn assert_writes_the_shipped_file(
    args: &[&str],
    flag: &str,
    key: &str,
    file: &Path,
    shipped: &str,
) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(env!("CARGO_BIN_EXE_cloudref"))
        .current_dir(root)
        .args(args)
        .args(["--json", flag])
        .arg(file)
        .output()
        .unwrap();
    let v = json_of(&out);
    let named = v[key].as_str().unwrap_or_default();
    assert!(
        named.ends_with(&*file.file_name().unwrap().to_string_lossy()),
        "{key}: {named:?}"
    );
    let want = std::fs::read(root.join(shipped)).unwrap();
    assert!(
        std::fs::read(file).unwrap() == want,
        "{} differs from {shipped}",
        file.display()
    );
}
