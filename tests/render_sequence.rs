//! Animations: `--frames A..B` numbering, `--shard i/N` partition
//! (every frame exactly once), a frame of a sequence equals the same frame
//! rendered alone (bits), the shipped phase texture is exactly what the
//! optics compute, and the CLI writes the numbered files.

use std::path::{Path, PathBuf};
use std::process::Command;

use cloudref::render::phase_cache::{self, LutHeader, PhaseSource};
use cloudref::render::sequence::{frame_time, numbered_path, render_sequence, FrameRange, Shard};
use cloudref::render::{render_with, Assets, RenderOutput, RenderSettings};
use cloudref::scene::Scene;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn frame_numbering_pattern() {
    assert_eq!(
        numbered_path(Path::new("out.png"), 1),
        PathBuf::from("out.0001.png")
    );
    assert_eq!(
        numbered_path(Path::new("renders/c.exr"), 12),
        PathBuf::from("renders/c.0012.exr")
    );
    assert_eq!(
        numbered_path(Path::new("a.b.png"), 0),
        PathBuf::from("a.b.0000.png")
    );
    assert_eq!(
        numbered_path(Path::new("seq"), 12345),
        PathBuf::from("seq.12345")
    );
    assert_eq!(frame_time(12, 24.0), 0.5);
    assert_eq!(frame_time(0, 30.0), 0.0);
}

#[test]
fn frame_ranges_parse_inclusive_and_reject_bad_input() {
    assert_eq!(
        FrameRange::parse("1..24").unwrap(),
        FrameRange { first: 1, last: 24 }
    );
    assert_eq!(FrameRange::parse("1..24").unwrap().len(), 24);
    assert_eq!(FrameRange::parse("7").unwrap().len(), 1);
    assert_eq!(FrameRange::parse("3..=5").unwrap().len(), 3);
    for bad in ["5..2", "a..3", "-1..3", "1..", ""] {
        let e = FrameRange::parse(bad).unwrap_err().to_string();
        assert!(e.contains("--frames"), "{bad}: {e}");
    }
}

#[test]
fn shards_cover_every_frame_exactly_once() {
    for (first, last) in [(0u32, 0u32), (1, 24), (5, 104), (10, 12)] {
        let r = FrameRange { first, last };
        for n in [1usize, 2, 3, 7, 25, 200] {
            let mut count = vec![0u32; r.len() as usize];
            for i in 0..n {
                let fr = r.shard(Shard { index: i, count: n });
                assert!(fr.windows(2).all(|w| w[0] < w[1]), "ascending");
                for f in fr {
                    assert!((first..=last).contains(&f));
                    count[(f - first) as usize] += 1;
                }
            }
            assert!(count.iter().all(|c| *c == 1), "{first}..{last} in {n}");
        }
    }
    // Round robin: shard 1/3 of 1..9 is 2, 5, 8.
    let r = FrameRange { first: 1, last: 9 };
    assert_eq!(r.shard(Shard { index: 1, count: 3 }), vec![2, 5, 8]);
}

fn bits(o: &RenderOutput) -> Vec<Vec<u32>> {
    o.film
        .layers()
        .iter()
        .map(|l| l.data().iter().map(|v| v.to_bits()).collect())
        .collect()
}

#[test]
fn a_frame_of_a_sequence_equals_the_frame_rendered_alone() {
    // The cumulus with a wind: time moves the Hypertexture noise.
    let scene = Scene::load_with_overrides(
        root().join("scenes/cumulus.toml"),
        &[
            ("render.lightmap_resolution", "64"),
            ("render.distance_field_resolution", "32"),
            ("render.march_steps", "8"),
            ("cloud.hypertexture.wind", "[40.0, 0.0, 25.0]"),
        ],
    )
    .unwrap();
    let assets = Assets::prepare(&scene, None).unwrap();
    let st = RenderSettings {
        width: Some(16),
        height: Some(12),
        ..RenderSettings::default()
    };
    let fps = 2.0;
    let mut seq = Vec::new();
    render_sequence(&scene, &st, &assets, &[0, 3], fps, |f, o| {
        seq.push((f, o));
        Ok(())
    })
    .unwrap();
    assert_eq!(seq.iter().map(|(f, _)| *f).collect::<Vec<_>>(), vec![0, 3]);
    // the first frame builds the cloud (no cache asked for), the next reuses it
    use cloudref::geometry::field_cache::CacheUse;
    assert_eq!(seq[0].1.stats.cloud_cache, CacheUse::Off);
    assert_eq!(seq[1].1.stats.cloud_cache, CacheUse::Reused);
    let alone = render_with(
        &scene,
        &RenderSettings {
            time: Some(frame_time(3, fps)),
            ..st.clone()
        },
        &assets,
    )
    .unwrap();
    assert_eq!(bits(&seq[1].1), bits(&alone), "frame 3: sequence vs alone");
    // Time matters (so the comparison above can fail): frame 0 differs.
    assert_ne!(bits(&seq[0].1), bits(&seq[1].1), "the wind moves the noise");
}

#[test]
fn shipped_phase_texture_is_exactly_the_computed_one() {
    // ~3 s of CPU: the guard that keeps data/phase-rgb-default.lut in step
    // with the optics code (regenerate with the command in phase_cache's docs).
    let scene = Scene::load(root().join("scenes/cumulus.toml")).unwrap();
    let d = scene.cloud.droplets();
    let (lut, src) = phase_cache::phase_lut(&d, None).unwrap();
    assert!(
        matches!(src, PhaseSource::Embedded(_)),
        "default droplets use the embedded shipped texture"
    );
    let fresh = phase_cache::compute(&d).unwrap();
    assert_eq!(lut.texels.len(), fresh.texels.len());
    for (a, b) in lut.texels.iter().zip(&fresh.texels) {
        for c in 0..3 {
            assert_eq!(a[c].to_bits(), b[c].to_bits());
        }
    }
    // Other droplets are computed, not read.
    let mut other = d.clone();
    other.r_e_um = 6.5;
    assert!(!LutHeader::for_droplets(&other).matches(&LutHeader::for_droplets(&d)));
}

#[test]
fn corrupt_phase_texture_is_a_clear_error() {
    let dir = std::env::temp_dir().join(format!("cloudref-lut-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.lut");
    let good = std::fs::read(root().join(phase_cache::DEFAULT_PHASE_LUT)).unwrap();
    let mut bad = good.clone();
    let n = bad.len();
    bad[n / 2] ^= 0x40;
    std::fs::write(&p, &bad).unwrap();
    let d = cloudref::scene::Droplets::default();
    let e = phase_cache::phase_lut(&d, Some(&p))
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.lut") && e.contains("checksum"), "{e}");
    std::fs::write(&p, &good[..20]).unwrap();
    assert!(phase_cache::phase_lut(&d, Some(&p)).is_err());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cli_writes_numbered_frames_of_its_shard() {
    let dir = std::env::temp_dir().join(format!("cloudref-seq-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_cloudref"))
        .current_dir(root())
        .args([
            "render",
            "scenes/sphere.toml",
            "--width",
            "8",
            "--height",
            "6",
        ])
        .args(["--set", "render.lightmap_resolution=32"])
        .args([
            "--frames", "3..7", "--fps", "10", "--shard", "1/2", "--json",
        ])
        .arg("-o")
        .arg(dir.join("f.png"))
        .output()
        .unwrap();
    let v = crate::cli_util::json_of(&out);
    let frames: Vec<u64> = v["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["frame"].as_u64().unwrap())
        .collect();
    assert_eq!(frames, vec![4, 6]);
    assert!(dir.join("f.0004.png").exists() && dir.join("f.0006.png").exists());
    assert!(!dir.join("f.0003.png").exists() && !dir.join("f.0005.png").exists());
    assert!((v["frames"][0]["time"].as_f64().unwrap() - 0.4).abs() < 1e-6);
    // Bad ranges / shards / fps: exit 2 naming the flag.
    for (flag, args) in [
        ("--frames", vec!["--frames", "9..2"]),
        ("--shard", vec!["--frames", "1..2", "--shard", "2/2"]),
        ("--fps", vec!["--frames", "1..2", "--fps", "0"]),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_cloudref"))
            .current_dir(root())
            .args(["render", "scenes/sphere.toml", "-o"])
            .arg(dir.join("g.png"))
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(flag),
            "{args:?}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cli_write_phase_lut_reproduces_the_shipped_file_byte_for_byte() {
    let dir = crate::cli_util::assert_writes_the_shipped_file(
        &["render", "scenes/cumulus.toml"],
        "--write-phase-lut",
        "phase_lut",
        "x.lut",
        phase_cache::DEFAULT_PHASE_LUT,
    );
    std::fs::remove_dir_all(&dir).ok();
}
