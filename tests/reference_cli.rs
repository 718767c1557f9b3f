//! `cloudref reference` end to end: two seeds of the same scene pass
//! `cloudref compare --var --var-a` (the layers and variance names are what
//! compare expects); bad flags exit 2 without writing anything.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cloudref"))
}

#[test]
fn two_seeds_pass_the_z_test_and_bad_flags_exit_2() {
    let dir = std::env::temp_dir().join(format!("cloudref-ref-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/sphere.toml");
    let mut outs = Vec::new();
    for seed in ["1", "2"] {
        let out = dir.join(format!("ref{seed}.exr"));
        let st = bin()
            .args([
                "--threads",
                "2",
                "reference",
                scene,
                "--spp",
                "8",
                "--width",
                "12",
            ])
            .args(["--height", "9", "--seed", seed, "--json", "-o"])
            .arg(&out)
            .args(["--set", "cloud.sphere.subdivisions=2"])
            .output()
            .unwrap();
        let j = crate::cli_util::json_of(&st);
        assert_eq!(j["spp"], 8);
        outs.push(out);
    }
    for layer in ["", "group.1", "group.3-4"] {
        let st = bin()
            .arg("compare")
            .arg(&outs[0])
            .arg(&outs[1])
            .arg("--var")
            .arg(&outs[1])
            .arg("--var-a")
            .arg(&outs[0])
            .args(["--layer", layer, "--channels", "R,G,B", "--flip", "off"])
            .output()
            .unwrap();
        assert_eq!(
            st.status.code(),
            Some(0),
            "layer {layer:?}: {}",
            String::from_utf8_lossy(&st.stdout)
        );
    }
    let bad = dir.join("bad.exr");
    let st = bin()
        .args(["reference", scene, "--spp", "1", "-o"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&st.stderr).contains("--spp"));
    assert!(!bad.exists());
    let st = bin()
        .args(["reference", scene, "--set", "camera.fov_deg=200", "-o"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}
