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
        .hypertexture
        .as_ref()
        .expect("cumulus.toml turns the hypertexture on");
    let march = cloud_march(&cloud).unwrap();
    let to_sun = scene.sun.to_sun();
    let set = LightMapSettings::from_scene(&scene).unwrap();
    assert_eq!((set.width, set.height), (96, 96));
    let ht = LightMaps::build_cloud(&cloud, to_sun, &set).unwrap();
    let plain = LightMaps::build_mesh(&cloud.mesh, to_sun, &set, NormalMode::Smooth, None).unwrap();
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
}

/// The march's cost on the shipped scene at 512² (full distance field):
/// density evaluations per covered texel, quoted in docs/performance.md.
/// `cargo test --release --test lightmaps_scene -- --ignored --nocapture`.
#[test]
#[ignore]
fn cumulus_512_hypertexture_march_cost() {
    use std::sync::atomic::{AtomicU64, Ordering};
    let scene = Scene::load(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cumulus.toml")).unwrap();
    let cloud = CloudGeometry::build(&scene).unwrap();
    let h = cloud.hypertexture.as_ref().unwrap();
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
        &cloud.mesh,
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
    // Same maps as the uncounted build.
    let plain = LightMaps::build_cloud(&cloud, scene.sun.to_sun(), &set).unwrap();
    assert_eq!(plain.pyramid().level(0), maps.pyramid().level(0));
}
