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
