//! Light maps of the shipped cumulus scene with its Hypertexture: Zmin is
//! the first point where ρ > ρ0 below the mesh entry, Zmax and N stay the
//! mesh's, and the scene's resolution setting is checked.

use cloudref::geometry::CloudGeometry;
use cloudref::lightmaps::{channel, cloud_march, LightMapSettings, LightMaps, NormalMode};
use cloudref::scene::Scene;
use glam::Vec3;

#[test]
fn cumulus_scene_hypertexture_zmin_is_the_iso_surface_below_the_mesh() {
    // A coarse distance field keeps the test fast; the rule does not depend on it.
    let scene = Scene::load_with_overrides(
        concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cumulus.toml"),
        &[
            ("render.distance_field_resolution", "64"),
            ("render.lightmap_resolution", "96"),
        ],
    )
    .unwrap();
    let cloud = CloudGeometry::build(&scene).unwrap();
    let h = cloud
        .hypertexture()
        .expect("cumulus.toml turns the hypertexture on");
    let march = cloud_march(&cloud).unwrap();
    let to_sun = scene.sun.to_sun();
    let set = LightMapSettings::from_scene(&scene).unwrap();
    assert_eq!((set.width, set.height), (96, 96));
    let ht = LightMaps::build_cloud(&cloud, to_sun, &set).unwrap();
    // The build's march skips samples known to be ≤ ρ0; the plain march (a
    // closure density: every sample evaluated) gives the same bits.
    let every = |p: Vec3| h.density(p);
    let naive = cloudref::lightmaps::Hypertexture {
        density: &every,
        ..march
    };
    let reference =
        LightMaps::build_mesh(cloud.mesh(), to_sun, &set, NormalMode::Smooth, Some(&naive))
            .unwrap();
    assert_eq!(ht.crossings(), reference.crossings());
    assert_eq!(ht.stats(), reference.stats());
    let bits = |m: &LightMaps| -> Vec<u32> {
        m.pyramid()
            .level(0)
            .texels
            .iter()
            .flat_map(|t| t.map(f32::to_bits))
            .collect()
    };
    assert!(bits(&ht) == bits(&reference), "fast march ≠ plain march");
    let plain =
        LightMaps::build_mesh(cloud.mesh(), to_sun, &set, NormalMode::Smooth, None).unwrap();
    assert_eq!(ht.frame(), plain.frame());
    let f = *ht.frame();
    let (a, b) = (ht.pyramid().level(0), plain.pyramid().level(0));
    let (mut deeper, mut checked, mut violations) = (0, 0, 0);
    for k in 0..a.texels.len() {
        let (th, tp) = (&a.texels[k], &b.texels[k]);
        if th[channel::A] == 0.0 {
            continue;
        }
        assert_eq!(tp[channel::A], 1.0, "hypertexture coverage ⊆ mesh coverage");
        let entry = tp[channel::AZ_MIN];
        let z = th[channel::AZ_MIN];
        // Within reach of the first entry, or (non-convex: the first interval
        // was tenuous) in a later interval, never beyond the last exit.
        assert!(
            z >= entry && z <= th[channel::AZ_MAX],
            "texel {k}: {z} vs entry {entry}"
        );
        if ht.crossings()[k] == 2 {
            assert!(
                z <= entry + march.max_distance + 1e-3,
                "texel {k}: {z} vs entry {entry}"
            );
        }
        assert_eq!(
            th[channel::AZ_MAX],
            tp[channel::AZ_MAX],
            "Zmax stays the mesh exit"
        );
        let nh = Vec3::new(th[channel::AN_X], th[channel::AN_Y], th[channel::AN_Z]);
        assert!((nh.length() - 1.0).abs() < 1e-5 && nh.dot(f.z_axis) < 0.0);
        if z > entry && z < entry + march.max_distance && ht.crossings()[k] == 2 {
            // The march's samples before Zmin are ≤ ρ0, the one after is > ρ0.
            deeper += 1;
            let origin = f.texel_ray_origin(k % f.width, k / f.width);
            let p0 = origin + f.z_axis * entry;
            let kk = ((z - entry) / march.step).ceil() as u32;
            let rho = |k: u32| h.density(p0 + f.z_axis * (k as f32 * march.step));
            if kk >= 1 && !(rho(kk - 1) <= march.rho0 && rho(kk) > march.rho0) {
                violations += 1;
            }
            checked += 1;
        }
    }
    assert!(
        deeper > 500,
        "the hypertexture moves Zmin below the mesh: {deeper}"
    );
    // ceil() at an exact sample position may pick the neighbour: a handful.
    assert!(violations * 100 <= checked, "{violations} of {checked}");
    // The scene's resolution is validated with the scene's field name.
    let mut bad = scene.clone();
    bad.render.lightmap_resolution = 2;
    let e = LightMapSettings::from_scene(&bad).unwrap_err().to_string();
    assert!(
        e.contains("render.lightmap_resolution") && e.contains("cumulus.toml"),
        "{e}"
    );
    // and the sky and ground lights' own size with its own (the sun's
    // settings untouched by it)
    let mut bad = scene.clone();
    bad.render.diffuse_lightmap_resolution = Some(3);
    let e = LightMapSettings::diffuse_from_scene(&bad)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("render.diffuse_lightmap_resolution") && e.contains("cumulus.toml"),
        "{e}"
    );
    assert!(LightMapSettings::from_scene(&bad).is_ok());
    bad.render.diffuse_lightmap_resolution = None;
    let (a, b) = (
        LightMapSettings::from_scene(&bad).unwrap(),
        LightMapSettings::diffuse_from_scene(&bad).unwrap(),
    );
    assert_eq!((a.width, a.height), (b.width, b.height));
}

/// The march's cost on the shipped scene at 512² (full distance field):
/// density evaluations per covered texel of the plain march (every sample
/// evaluated), quoted in docs/performance.md, and the build's fast march
/// against it bit for bit for the three lights of a frame.
/// `cargo test --release --test suite -- --ignored --nocapture lightmaps_scene::`.
#[test]
#[ignore]
fn cumulus_512_hypertexture_march_cost() {
    use std::sync::atomic::{AtomicU64, Ordering};
    let scene = Scene::load(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cumulus.toml")).unwrap();
    let cloud = CloudGeometry::build(&scene).unwrap();
    let h = cloud.hypertexture().unwrap();
    let m = cloud_march(&cloud).unwrap();
    let evals = AtomicU64::new(0);
    let counted = |p: Vec3| {
        evals.fetch_add(1, Ordering::Relaxed);
        h.density(p)
    };
    let ht = cloudref::lightmaps::Hypertexture {
        density: &counted,
        ..m
    };
    let set = LightMapSettings::from_scene(&scene).unwrap();
    let maps = LightMaps::build_mesh(
        cloud.mesh(),
        scene.sun.to_sun(),
        &set,
        NormalMode::Smooth,
        Some(&ht),
    )
    .unwrap();
    let n = evals.load(Ordering::Relaxed);
    let st = maps.stats();
    println!(
        "cumulus.toml 512²: step {} m, reach {} m, ρ0 {}; {st:?}; {n} density evaluations, {:.1} per covered texel",
        m.step,
        m.max_distance,
        m.rho0,
        n as f64 / st.covered as f64
    );
    // The build's march (cheap test, cell cache) gives the plain march's
    // maps bit for bit, for the sun and the sky and ground lights.
    let fast = LightMaps::build_cloud(&cloud, scene.sun.to_sun(), &set).unwrap();
    let bits = |m: &LightMaps| -> Vec<u32> {
        m.pyramid()
            .level(0)
            .texels
            .iter()
            .flat_map(|t| t.map(f32::to_bits))
            .collect()
    };
    assert!(bits(&fast) == bits(&maps), "sun: fast march ≠ plain march");
    for dir in [Vec3::Y, -Vec3::Y] {
        let plain = LightMaps::build_mesh(cloud.mesh(), dir, &set, NormalMode::Smooth, Some(&ht));
        let fast = LightMaps::build_cloud(&cloud, dir, &set).unwrap();
        assert!(
            bits(&fast) == bits(&plain.unwrap()),
            "{dir}: fast march ≠ plain march"
        );
    }
}

/// `build_cloud_pair` gives exactly the two `build_cloud` calls of the sky
/// (+y) and ground (−y) lights: frames, crossings, stats and every pyramid
/// level bit for bit.
#[test]
fn sky_and_ground_pair_is_the_two_single_builds_bit_for_bit() {
    let scene = Scene::load_with_overrides(
        concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cumulus.toml"),
        &[
            ("render.distance_field_resolution", "64"),
            ("render.lightmap_resolution", "80"),
        ],
    )
    .unwrap();
    let cloud = CloudGeometry::build(&scene).unwrap();
    let set = LightMapSettings::from_scene(&scene).unwrap();
    let (sky, ground) = LightMaps::build_cloud_pair(&cloud, Vec3::Y, &set).unwrap();
    for (pair, dir) in [(&sky, Vec3::Y), (&ground, -Vec3::Y)] {
        let single = LightMaps::build_cloud(&cloud, dir, &set).unwrap();
        assert_eq!(pair.frame(), single.frame());
        assert_eq!(pair.frame().to_sun, dir);
        assert_eq!(pair.crossings(), single.crossings());
        assert_eq!(pair.stats(), single.stats());
        assert!(single.stats().covered > 1000, "{:?}", single.stats());
        assert_eq!(pair.pyramid().len(), single.pyramid().len());
        for l in 0..single.pyramid().len() {
            let bits = |m: &LightMaps| -> Vec<u32> {
                m.pyramid()
                    .level(l)
                    .texels
                    .iter()
                    .flat_map(|t| t.map(f32::to_bits))
                    .collect()
            };
            assert!(bits(pair) == bits(&single), "level {l} differs");
        }
    }
    // The two maps see the cloud from opposite sides: the sky's first entry
    // is the top, the ground's the flat base.
    assert_ne!(sky.frame().z_axis, ground.frame().z_axis);
}
