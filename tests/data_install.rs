//! An installed `cloudref` needs no source tree: the shipped tables are
//! built into the binary (`cloudref::data`), `CLOUDREF_DATA=<dir>` replaces
//! them, an explicit `--table` wins over both, and a `data/` directory in the
//! working directory is never read. Each case runs the built binary from a
//! temporary directory holding corrupt copies of the shipped files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh temporary directory with a `data/` of corrupt shipped files.
fn workdir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cloudref-data-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("data")).unwrap();
    for f in [
        "transport.ctt",
        "transport-fit.ctf",
        "phase-rgb-default.lut",
    ] {
        let mut b = std::fs::read(repo().join("data").join(f)).unwrap();
        let n = b.len();
        b[n / 2] ^= 0x40; // breaks the checksum
        std::fs::write(dir.join("data").join(f), b).unwrap();
    }
    dir
}

/// `cloudref render` of the shipped slab at 8×6 from `cwd`, EXR to `exr`.
fn render(cwd: &Path, data_env: Option<&Path>, extra: &[&str], exr: &Path) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cloudref"));
    c.current_dir(cwd).env_remove("CLOUDREF_DATA");
    if let Some(d) = data_env {
        c.env("CLOUDREF_DATA", d);
    }
    c.arg("render")
        .arg(repo().join("scenes/slab.toml"))
        .args(["--width", "8", "--height", "6"])
        .args(["--set", "render.lightmap_resolution=64"])
        .args(extra)
        .arg("--exr")
        .arg(exr)
        .output()
        .unwrap()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn failed_naming(o: &Output, what: &str) {
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains(what), "error should name {what}: {e}");
}

#[test]
fn a_stray_data_directory_does_not_take_over() {
    let dir = workdir("stray");
    let shipped_table = repo().join("data/transport.ctt");
    let shipped_table = shipped_table.to_str().unwrap();
    // The corrupt local table is really corrupt (so the next check can fail).
    let o = render(
        &dir,
        None,
        &["--table", "data/transport.ctt"],
        &dir.join("x.exr"),
    );
    failed_naming(&o, "data/transport.ctt");
    // Without flags the render uses the embedded table: it succeeds and gives
    // the bits of an explicit --table of the shipped file.
    let o = render(&dir, None, &[], &dir.join("embedded.exr"));
    ok(&o);
    ok(&render(
        &dir,
        None,
        &["--table", shipped_table],
        &dir.join("explicit.exr"),
    ));
    let a = std::fs::read(dir.join("embedded.exr")).unwrap();
    assert_eq!(a, std::fs::read(dir.join("explicit.exr")).unwrap());
    // The same for the compact fit.
    ok(&render(
        &dir,
        None,
        &["--set", "render.transport=\"fit\""],
        &dir.join("fit.exr"),
    ));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cloudref_data_replaces_the_embedded_files_and_an_explicit_path_wins() {
    let dir = workdir("env");
    let bad = dir.join("data");
    // A directory of corrupt files: the error names the file in it.
    let o = render(&dir, Some(&bad), &[], &dir.join("x.exr"));
    failed_naming(&o, &bad.join("transport.ctt").display().to_string());
    // A directory without the table: the error names the variable.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = render(&dir, Some(&empty), &[], &dir.join("x.exr"));
    failed_naming(&o, "CLOUDREF_DATA");
    assert!(!dir.join("x.exr").exists(), "nothing written on error");
    // A directory with a good table: the render reads it, and gives the
    // embedded table's bits (the phase texture, absent there, is computed).
    let good = dir.join("good");
    std::fs::create_dir_all(&good).unwrap();
    std::fs::copy(
        repo().join("data/transport.ctt"),
        good.join("transport.ctt"),
    )
    .unwrap();
    ok(&render(&dir, Some(&good), &[], &dir.join("env.exr")));
    ok(&render(&dir, None, &[], &dir.join("embedded.exr")));
    assert_eq!(
        std::fs::read(dir.join("env.exr")).unwrap(),
        std::fs::read(dir.join("embedded.exr")).unwrap()
    );
    // An explicit --table wins over CLOUDREF_DATA.
    let bad_table = dir.join("bad-table");
    std::fs::create_dir_all(&bad_table).unwrap();
    std::fs::copy(bad.join("transport.ctt"), bad_table.join("transport.ctt")).unwrap();
    failed_naming(
        &render(&dir, Some(&bad_table), &[], &dir.join("x.exr")),
        "checksum",
    );
    let shipped_table = repo().join("data/transport.ctt");
    ok(&render(
        &dir,
        Some(&bad_table),
        &["--table", shipped_table.to_str().unwrap()],
        &dir.join("explicit.exr"),
    ));
    std::fs::remove_dir_all(&dir).ok();
}
