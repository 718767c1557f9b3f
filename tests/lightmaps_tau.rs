//! The optical-depth maps of `render.order1_attenuation = "density"`
//! (`lightmaps::tau`): τ from the light to a point is the integral of κρ
//! along the light ray, through a partial-density band and the full-density
//! core below it, and κ × the depth maps' distance when the density is 1.

use cloudref::geometry::generate::box_mesh;
use cloudref::lightmaps::{
    Density, Hypertexture, LightMapSettings, LightMaps, NormalMode, OpticalDepthMap,
};
use glam::Vec3;

const KAPPA: f32 = 0.05;

fn maps_and_tau(rho: &dyn Density) -> (LightMaps, OpticalDepthMap) {
    let mesh = box_mesh(
        Vec3::new(-500.0, 1000.0, -500.0),
        Vec3::new(500.0, 2000.0, 500.0),
    );
    let ht = Hypertexture {
        density: rho,
        rho0: 0.25,
        step: 10.0,
        max_distance: 200.0,
    };
    let set = LightMapSettings {
        width: 64,
        height: 64,
    };
    let maps = LightMaps::build_mesh(&mesh, Vec3::Y, &set, NormalMode::Smooth, Some(&ht)).unwrap();
    let tau = OpticalDepthMap::build(&mesh, maps.frame(), &ht, KAPPA).unwrap();
    (maps, tau)
}

#[test]
fn optical_depth_integrates_a_partial_band_and_the_full_core() {
    // ρ = ½ in the 200 m band below the top face, 1 below it (the core).
    let half = |_: Vec3| 0.5f32;
    let (_, tau) = maps_and_tau(&half);
    for d in [0.0f32, 5.0, 50.0, 150.0, 199.0, 205.0, 250.0, 600.0] {
        let p = Vec3::new(37.0, 2000.0 - d, -81.0);
        let want = KAPPA * 0.5 * d.min(200.0) + KAPPA * (d - 200.0).max(0.0);
        let got = tau.optical_depth(p);
        assert!(
            (got - want).abs() <= 1e-4 * want.max(1.0),
            "depth {d} m: τ {got} against {want}"
        );
    }
    // above the cloud, and beside it, the light arrives unattenuated
    assert_eq!(tau.optical_depth(Vec3::new(0.0, 2100.0, 0.0)), 0.0);
    assert_eq!(tau.optical_depth(Vec3::new(900.0, 1500.0, 0.0)), 0.0);
}

#[test]
fn full_density_gives_kappa_times_the_depth_below_the_surface() {
    let one = |_: Vec3| 1.0f32;
    let (maps, tau) = maps_and_tau(&one);
    for (x, d) in [
        (0.0f32, 3.0f32),
        (120.0, 40.0),
        (-310.0, 117.0),
        (433.0, 950.0),
    ] {
        let p = Vec3::new(x, 2000.0 - d, 0.5 * x);
        let (got, want) = (tau.optical_depth(p), KAPPA * maps.sun_distance(p));
        assert!(
            (got - want).abs() <= 2e-4 * want.max(1.0),
            "x {x}, depth {d}: τ {got} against κ l {want}"
        );
    }
}

#[test]
fn bad_extinction_is_refused() {
    let one = |_: Vec3| 1.0f32;
    let (maps, _) = maps_and_tau(&one);
    let mesh = box_mesh(
        Vec3::new(-500.0, 1000.0, -500.0),
        Vec3::new(500.0, 2000.0, 500.0),
    );
    let ht = Hypertexture {
        density: &one,
        rho0: 0.25,
        step: 10.0,
        max_distance: 200.0,
    };
    for k in [0.0, -1.0, f32::NAN] {
        let e = OpticalDepthMap::build(&mesh, maps.frame(), &ht, k).unwrap_err();
        assert!(e.to_string().contains("extinction"), "{e}");
    }
}

#[test]
fn extreme_densities_and_crossings_keep_the_levels_finite_and_ordered() {
    use cloudref::geometry::noise::FbmCache;
    use cloudref::lightmaps::tau::{tau_texel, TAU_CHANNELS};
    use cloudref::lightmaps::Crossing;
    let c = |t: f32| Crossing { t, normal: Vec3::Y };
    let nan = |_: Vec3| f32::NAN;
    let big = |_: Vec3| 1e30f32;
    let neg = |_: Vec3| -5.0f32;
    let densities: [&dyn Density; 3] = [&nan, &big, &neg];
    let rays: [Vec<Crossing>; 4] = [
        vec![c(10.0), c(10.0)],                    // a zero-length interval
        vec![c(10.0), c(20.0), c(20.0), c(900.0)], // touching intervals
        vec![c(0.0), c(1e6)],                      // a very long one
        vec![c(5.0)],                              // an unpaired crossing: empty
    ];
    for (di, d) in densities.iter().enumerate() {
        let ht = Hypertexture {
            density: *d,
            rho0: 0.5,
            step: 10.0,
            max_distance: 200.0,
        };
        for (ri, ray) in rays.iter().enumerate() {
            let t = tau_texel(
                Vec3::ZERO,
                -Vec3::Y,
                ray,
                &ht,
                KAPPA,
                &mut FbmCache::default(),
            );
            assert_eq!(t.len(), TAU_CHANNELS);
            assert!(
                t.iter().all(|v| v.is_finite()),
                "density {di}, ray {ri}: {t:?}"
            );
            if ray.len() < 2 {
                assert!(t.iter().all(|&v| v == 0.0), "{t:?}");
                continue;
            }
            assert_eq!(t[0], 1.0);
            assert!(
                t[1..].windows(2).all(|w| w[0] <= w[1]),
                "density {di}, ray {ri}: {t:?}"
            );
        }
    }
}

#[test]
fn optical_depth_map_is_the_same_for_any_thread_count() {
    let wavy = |p: Vec3| 0.5 + 0.5 * (p.x * 0.01).sin() * (p.z * 0.013).cos();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| maps_and_tau(&wavy).1)
    };
    let (a, b) = (run(1), run(3));
    assert!(a
        .texels()
        .iter()
        .flatten()
        .zip(b.texels().iter().flatten())
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(a.texels().iter().filter(|t| t[0] > 0.0).count() > 1000);
}
