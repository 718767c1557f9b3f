//! Scene-file loading: defaults, overrides, and the error for every kind of bad input.

use cloudref::scene::{Scene, Shape, ToneMap, Transport};

fn err(text: &str) -> String {
    let e = Scene::from_toml_str(text, "test.toml").expect_err("should fail");
    let s = e.to_string();
    assert!(s.starts_with("test.toml: "), "{s}");
    s
}

#[test]
fn empty_file_gives_documented_defaults() {
    let s = Scene::from_toml_str("", "x/test.toml").unwrap();
    assert_eq!(s.camera.fov_deg, 40.0);
    assert_eq!((s.camera.width, s.camera.height), (800, 600));
    assert_eq!(s.render.iterations, 10);
    assert_eq!(s.render.lightmap_resolution, 512);
    assert_eq!(s.render.transport, Transport::Table);
    assert!(s.render.groups);
    assert_eq!(s.cloud.shape, Shape::Cumulus);
    assert!(!s.cloud.hypertexture.enabled);
    assert!(!s.ground.enabled);
    assert!(s.sky.enabled);
    assert_eq!(s.output.tone_map, ToneMap::Reinhard);
    assert_eq!(s.time, 0.0);
    assert_eq!(s.base_dir, std::path::Path::new("x"));
    // Default sun: elevation 40°, azimuth 30°, unit length, above the horizon.
    let to_sun = s.sun.to_sun();
    assert!((to_sun.length() - 1.0).abs() < 1e-6);
    assert!((to_sun.y - 40f32.to_radians().sin()).abs() < 1e-6);
    assert_eq!(s.sun.propagation(), -to_sun);
    // κ = N0 π r_e² = 4e8 · π · 36e-12.
    let k = s.cloud.droplets().extinction();
    assert!((k - 0.045_239).abs() < 1e-5, "{k}");
}

#[test]
fn unknown_keys_name_the_key_and_suggest_the_closest() {
    let s = err("[camera]\nfovdeg = 30\n");
    assert!(s.contains("camera.fovdeg (line 2)"), "{s}");
    assert!(s.contains("unknown key `fovdeg`"), "{s}");
    assert!(s.contains("did you mean `fov_deg`?"), "{s}");
    let s = err("[rendr]\niterations = 3\n");
    assert!(s.contains("did you mean `render`?"), "{s}");
    let s = err("[render]\ntransport = \"tabel\"\n");
    assert!(
        s.contains("unknown value `tabel`") && s.contains("did you mean `table`?"),
        "{s}"
    );
    let s = err("[cloud.hypertexture]\ndepht_m = 3\n");
    assert!(
        s.contains("line 2") && s.contains("did you mean `depth_m`?"),
        "{s}"
    );
}

#[test]
fn syntax_errors_give_the_line() {
    let s = err("[camera]\nfov_deg = 40\nwidth = = 3\n");
    assert!(s.contains("line 3") && s.contains("syntax"), "{s}");
}

#[test]
fn wrong_types_name_the_field() {
    let s = err("[camera]\n\nwidth = \"wide\"\n");
    assert!(
        s.contains("camera.width (line 3)") && s.contains("invalid type"),
        "{s}"
    );
    let s = err("[camera]\nposition = [1, 2]\n");
    assert!(s.contains("camera.position (line 2)"), "{s}");
}

#[test]
fn out_of_range_values_are_rejected_with_line_and_fix() {
    for (text, field) in [
        ("[camera]\nfov_deg = 180\n", "camera.fov_deg (line 2)"),
        ("[camera]\nfov_deg = nan\n", "camera.fov_deg (line 2)"),
        ("[camera]\nwidth = 0\n", "camera.width (line 2)"),
        (
            "[camera]\nlook_at = [0, 1500, -5000]\n",
            "camera.look_at (line 2)",
        ),
        (
            "[render]\nlightmap_resolution = 0\n",
            "render.lightmap_resolution (line 2)",
        ),
        ("[render]\niterations = 0\n", "render.iterations (line 2)"),
        (
            "[render]\ndiffuse_iterations = 0\n",
            "render.diffuse_iterations (line 2)",
        ),
        (
            "[render]\ndiffuse_lightmap_resolution = 0\n",
            "render.diffuse_lightmap_resolution (line 2)",
        ),
        ("[render]\nms_stride = 9\n", "render.ms_stride (line 2)"),
        (
            "[render]\nshading_depth = 0\n",
            "render.shading_depth (line 2)",
        ),
        (
            "[render]\nshading_depth = -1.5\n",
            "render.shading_depth (line 2)",
        ),
        (
            "[render]\nms_tolerance = 0\n",
            "render.ms_tolerance (line 2)",
        ),
        (
            "[cloud]\nshape = \"sphere\"\n[cloud.sphere]\nradius = -3\n",
            "cloud.sphere.radius (line 4)",
        ),
        (
            "[cloud.hypertexture]\ndepth_m = -1\n",
            "cloud.hypertexture.depth_m (line 2)",
        ),
        ("[cloud]\niso_level = 1.5\n", "cloud.iso_level (line 2)"),
        ("[sun]\nelevation_deg = 95\n", "sun.elevation_deg (line 2)"),
        (
            "[sun]\nirradiance = [1, -1, 1]\n",
            "sun.irradiance (line 2)",
        ),
        ("time = inf\n", "time (line 1)"),
        ("[ground]\nalbedo = [2, 0, 0]\n", "ground.albedo (line 2)"),
    ] {
        let s = err(text);
        assert!(s.contains(field), "{text}: {s}");
        assert!(s.contains("(fix: "), "{text}: {s}");
    }
}

#[test]
fn negative_sizes_in_unsigned_fields_are_type_errors() {
    let s = err("[camera]\nwidth = -5\n");
    assert!(s.contains("camera.width (line 2)"), "{s}");
}

#[test]
fn inconsistent_choices_are_rejected() {
    let s = err("[sun]\ndirection = [0, -1, 0]\nelevation_deg = 30\n");
    assert!(s.contains("sun.direction"), "{s}");
    let s = err("[cloud]\nshape = \"cumulus\"\n[cloud.sphere]\nradius = 3\n");
    assert!(
        s.contains("cloud.sphere (line 3)") && s.contains("ignored"),
        "{s}"
    );
    let s = err("[cloud]\nshape = \"mesh\"\n");
    assert!(
        s.contains("cloud.mesh") && s.contains("needs a mesh file"),
        "{s}"
    );
}

#[test]
fn missing_mesh_files_are_named() {
    let s = err("[cloud]\nshape = \"mesh\"\nmesh = \"nope/cloud.obj\"\n");
    assert!(
        s.contains("cloud.mesh (line 3)")
            && s.contains("nope/cloud.obj")
            && s.contains("not found"),
        "{s}"
    );
}

#[test]
fn huge_buffers_are_refused_before_allocating() {
    let s = err("[camera]\nwidth = 65536\nheight = 65536\n");
    assert!(s.contains("render") && s.contains("GiB"), "{s}");
}

#[test]
fn overrides_are_applied_and_validated_like_the_file() {
    let dir = std::env::temp_dir().join(format!("cloudref-scene-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.toml");
    std::fs::write(&path, "[render]\niterations = 10\n[camera]\nfov_deg = 40\n").unwrap();
    let s = Scene::load_with_overrides(
        &path,
        &[
            ("render.iterations", "4"),
            ("cloud.shape", "sphere"),
            ("sun.irradiance", "[2, 2, 2]"),
        ],
    )
    .unwrap();
    assert_eq!(s.render.iterations, 4);
    assert_eq!(s.cloud.shape, Shape::Sphere);
    assert_eq!(s.sun.irradiance.x, 2.0);
    assert_eq!(s.camera.fov_deg, 40.0);
    let e = Scene::load_with_overrides(&path, &[("camera.fov_deg", "200")])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--set camera.fov_deg=200") && e.contains("(0, 180)"),
        "{e}"
    );
    let e = Scene::load_with_overrides(&path, &[("render.iteratons", "4")])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--set render.iteratons=4") && e.contains("did you mean `iterations`?"),
        "{e}"
    );
    let e = Scene::load_with_overrides(&path, &[("camera.width", "wide")])
        .unwrap_err()
        .to_string();
    assert!(e.contains("--set camera.width=wide"), "{e}");
    // Errors in the file still give the original line when overrides are present.
    std::fs::write(
        &path,
        "[render]\niterations = 10\n[camera]\nfov_deg = 190\n",
    )
    .unwrap();
    let e = Scene::load_with_overrides(&path, &[("render.iterations", "4")])
        .unwrap_err()
        .to_string();
    assert!(e.contains("camera.fov_deg (line 4)"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn resolved_scenes_round_trip_through_toml() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for name in [
        "cumulus.toml",
        "slab.toml",
        "sphere.toml",
        "stratocumulus.toml",
    ] {
        let s = Scene::load_with_overrides(dir.join(name), &[("render.iterations", "7")]).unwrap();
        let text = s.to_toml_string().unwrap();
        let back = Scene::from_toml_str(&text, dir.join(name))
            .unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
        assert_eq!(back, s, "{name}");
        assert_eq!(back.render.iterations, 7);
    }
}
