//! The eye-ray march's light-map query and the density paths it and the
//! light-map build use, against their reference formulas, bit for bit.

use cloudref::geometry::noise::FbmCache;
use cloudref::lightmaps::{LightFrame, LightMaps};
use cloudref::rng::Rng;
use glam::Vec3;

/// `l(x)` by the full path the query shortcuts: the 8-channel bilinear
/// fetch of level 0, the resolve, the covered test.
fn sun_distance_reference(m: &LightMaps, p: Vec3) -> f32 {
    let f = m.frame();
    let l = f.to_light(p);
    let t = cloudref::lightmaps::sampler::bilinear(m.pyramid().level(0), f.uv(l));
    let s = m.resolve(&t);
    if s.covered() {
        (l.z - s.z_min).max(0.0)
    } else {
        0.0
    }
}

/// Synthetic maps whose texels mix every case of the resolve: empty,
/// full, partial coverage, coverage below `MIN_COVERAGE`, and depths far
/// from and near the query points.
fn synthetic_maps(seed: u64) -> LightMaps {
    let pts = [
        Vec3::new(-500.0, 0.0, -400.0),
        Vec3::new(600.0, 900.0, 500.0),
    ];
    let frame = LightFrame::fit(&pts, Vec3::new(0.3, 0.8, -0.2), 37, 29).unwrap();
    let mut rng = Rng::new(seed);
    let texels = (0..frame.width * frame.height)
        .map(|_| {
            let a = match rng.below(5) {
                0 => 0.0,
                1 => 1.0,
                2 => rng.f32(),
                3 => 1e-7,
                _ => 1.0 / 65536.0,
            };
            let z0 = rng.f32() * 2000.0;
            let z1 = z0 + rng.f32() * 500.0;
            [a * z0, a * z1, a * 2.0, a, 0.0, a, 0.0, a]
        })
        .collect();
    LightMaps::from_level0(frame, texels, Vec::new()).unwrap()
}

#[test]
fn sun_distance_is_the_full_fetch_and_resolve_bit_for_bit() {
    for seed in 0..4 {
        let m = synthetic_maps(seed);
        let mut rng = Rng::new(100 + seed);
        let (mut covered, mut empty) = (0, 0);
        for k in 0..20_000 {
            // Inside the frame, on texel centres and outside it (clamp-to-edge).
            let p = match k % 3 {
                0 => Vec3::new(
                    rng.f32() * 1100.0 - 500.0,
                    rng.f32() * 900.0,
                    rng.f32() * 900.0 - 400.0,
                ),
                1 => {
                    let f = m.frame();
                    let (i, j) = (
                        rng.below(f.width as u64) as usize,
                        rng.below(f.height as u64) as usize,
                    );
                    f.texel_ray_origin(i, j) + f.z_axis * (rng.f32() * 2500.0)
                }
                _ => Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5) * 1e5,
            };
            let (a, b) = (m.sun_distance(p), sun_distance_reference(&m, p));
            assert_eq!(a.to_bits(), b.to_bits(), "at {p}: {a} vs {b}");
            if a > 0.0 {
                covered += 1;
            } else {
                empty += 1;
            }
        }
        assert!(covered > 2000 && empty > 2000, "{covered} {empty}");
    }
}

/// The eye march's `density_cached` with one cache per segment, along the
/// kernel's exponentially spaced samples through the shipped cumulus (small
/// distance field), is `density` bit for bit, noise on and off.
#[test]
fn cached_density_along_eye_rays_is_density_bit_for_bit() {
    use cloudref::geometry::CloudGeometry;
    use cloudref::scene::Scene;
    for amplitude in ["1.0", "0.0"] {
        let scene = Scene::load_with_overrides(
            format!("{}/scenes/cumulus.toml", env!("CARGO_MANIFEST_DIR")),
            &[
                ("render.distance_field_resolution", "64"),
                ("cloud.hypertexture.amplitude", amplitude),
            ],
        )
        .unwrap();
        let cloud = CloudGeometry::build(&scene).unwrap();
        let h = cloud.hypertexture().unwrap();
        let (lo, hi) = cloud.mesh().bounds();
        let mut rng = Rng::new(7);
        let mut layer = 0;
        for _ in 0..300 {
            let o = lo + (hi - lo) * Vec3::new(rng.f32(), rng.f32(), rng.f32());
            let dir =
                Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize_or(Vec3::X);
            let mut cache = FbmCache::default();
            for i in 0..=64 {
                // x(u) = δ(e^{u ln(1 + L/δ)} − 1), δ = 20 m, L = 3000 m.
                let x = 20.0 * ((i as f32 / 64.0) * (1.0f32 + 150.0).ln()).exp_m1();
                let p = o + dir * (x - 1500.0);
                let exact = h.density(p);
                if exact > 0.0 && exact < 1.0 {
                    layer += 1;
                }
                assert_eq!(h.density_cached(p, &mut cache).to_bits(), exact.to_bits());
            }
        }
        assert!(layer > 200, "{layer} samples in the layer");
    }
}
