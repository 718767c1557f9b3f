//! Determinism and durability through the binary: `render`,
//! `reference` (fixed spp) and `precompute` write byte-identical files for
//! 1, 2 and 4 threads (the library tests compare 1 and 2 threads in memory;
//! these add 4 threads and the file writers), and a precompute killed with
//! SIGKILL after a checkpoint resumes to the same bytes as an uninterrupted
//! run. (`reference` has no checkpoints: a run is one call.)

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "cloudref-determinism-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cloudref"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn ok(args: &[&dyn AsRef<std::ffi::OsStr>]) {
    let out = bin().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{:?}: {}",
        args.iter()
            .map(|a| a.as_ref().to_owned())
            .collect::<Vec<_>>(),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A scene that exercises every light (sun, sky, ground light, ground plane,
/// aerial perspective) with a precomputed optics table, so each run skips
/// the seconds of Mie.
fn scene(d: &Path) -> PathBuf {
    let cot = d.join("rgb.cot");
    ok(&[&"optics", &"dsd", &"-o", &cot]);
    let s = d.join("s.toml");
    std::fs::write(
        &s,
        "[camera]\nposition = [0.0, 1500.0, -2500.0]\nlook_at = [0.0, 1500.0, 0.0]\nfov_deg = 30.0\n\
         [sun]\nelevation_deg = 35.0\nazimuth_deg = 20.0\n\
         [ground]\nenabled = true\nheight = 900.0\n\
         [render]\nlightmap_resolution = 32\niterations = 4\n\
         [cloud]\nshape = \"sphere\"\noptics_table = \"rgb.cot\"\n\
         [cloud.sphere]\ncenter = [0.0, 1500.0, 0.0]\nradius = 500.0\nsubdivisions = 3\n",
    )
    .unwrap();
    s
}

#[test]
fn render_reference_and_precompute_files_are_identical_for_1_2_4_threads() {
    let d = dir("threads");
    let s = scene(&d);
    let mut renders = Vec::new();
    let mut refs = Vec::new();
    let mut tables = Vec::new();
    for t in ["1", "2", "4"] {
        let (exr, png) = (d.join(format!("r{t}.exr")), d.join(format!("r{t}.png")));
        ok(&[
            &"--threads",
            &t,
            &"render",
            &s,
            &"--exr",
            &exr,
            &"-o",
            &png,
            &"--width",
            &"12",
            &"--height",
            &"8",
        ]);
        renders.push((read(&exr), read(&png)));
        let r = d.join(format!("ref{t}.exr"));
        ok(&[
            &"--threads",
            &t,
            &"reference",
            &s,
            &"--spp",
            &"3",
            &"--jitter",
            &"-o",
            &r,
            &"--width",
            &"6",
            &"--height",
            &"4",
            &"--set",
            &"atmosphere.aerial_perspective=false",
        ]);
        refs.push(read(&r));
        let c = d.join(format!("ci{t}.ctt"));
        ok(&[&"--threads", &t, &"precompute", &"--grid", &"ci", &"-o", &c]);
        tables.push(read(&c));
    }
    for i in 1..3 {
        assert!(
            renders[i].0 == renders[0].0,
            "render EXR differs for thread count #{i}"
        );
        assert!(
            renders[i].1 == renders[0].1,
            "render PNG differs for thread count #{i}"
        );
        assert!(
            refs[i] == refs[0],
            "reference EXR differs for thread count #{i}"
        );
        assert!(
            tables[i] == tables[0],
            "precompute table differs for thread count #{i}"
        );
    }
    // The outputs are not trivially equal: the image has signal.
    let film = cloudref::film::read_exr(d.join("r1.exr")).unwrap();
    let main = film.layer_by_name("").unwrap();
    assert!(main.data().iter().any(|v| *v > 0.0));
}

/// A grid that takes a second or two (fixed path budget per cell), so a
/// kill lands between checkpoints.
const SLOW_GRID: &str = "phase = \"hg:0.85\"\nn_phi_v = 3\nn_psi = 3\nn_phi_l = 3\nn_d = 3\n\
    n_t = 2\nt_min = 0.5\nt_max = 8.0\nmax_paths = 40000\nmin_paths = 40000\ntarget_rel_ci = 0.05\n";

#[test]
fn precompute_killed_after_a_checkpoint_resumes_to_the_same_bytes() {
    let d = dir("resume");
    let grid = d.join("grid.toml");
    std::fs::write(&grid, SLOW_GRID).unwrap();
    let full = d.join("full.ctt");
    ok(&[
        &"--threads",
        &"1",
        &"precompute",
        &"--grid",
        &grid,
        &"-o",
        &full,
    ]);
    let full_bytes = read(&full);
    let cut = d.join("cut.ctt");
    // Kill (SIGKILL: no cleanup) as soon as the first checkpoint exists; a
    // checkpoint is written after every batch of 4 cells with
    // --checkpoint-every-s 0. Retry if the machine was fast enough to finish.
    let mut interrupted = false;
    for _ in 0..3 {
        let _ = std::fs::remove_file(&cut);
        let mut child = bin()
            .args([
                "--threads",
                "1",
                "precompute",
                "--checkpoint-every-s",
                "0",
                "-o",
            ])
            .arg(&cut)
            .arg("--grid")
            .arg(&grid)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        while !cut.exists() && t0.elapsed() < Duration::from_secs(60) {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        let still_running = child.try_wait().unwrap().is_none();
        child.kill().unwrap_or(());
        child.wait().unwrap();
        if still_running && cut.exists() {
            interrupted = true;
            break;
        }
    }
    assert!(interrupted, "could not interrupt the precompute");
    // The checkpoint is a complete, valid file (atomic write) holding a
    // partial table.
    let ck = cloudref::transport::TransportTable::load_any(&cut).unwrap();
    let done = ck.cells().iter().filter(|c| c.done).count();
    assert!(done > 0 && done < ck.cells().len(), "{done} cells done");
    // No temporary left next to it that a resume could trip on, or it is
    // harmless: resume and compare.
    let out = bin()
        .args(["--threads", "2", "precompute", "--resume", "--json", "-o"])
        .arg(&cut)
        .arg("--grid")
        .arg(&grid)
        .output()
        .unwrap();
    let v = crate::cli_util::json_of(&out);
    assert_eq!(v["cells_resumed"].as_u64().unwrap() as usize, done, "{v}");
    assert_eq!(
        v["cells_computed"].as_u64().unwrap() as usize,
        ck.cells().len() - done
    );
    assert!(
        read(&cut) == full_bytes,
        "resumed table differs from the uninterrupted run"
    );
    // Resuming a finished table computes nothing and keeps the bytes.
    ok(&[&"precompute", &"--resume", &"-o", &cut, &"--grid", &grid]);
    assert!(read(&cut) == full_bytes);
}
