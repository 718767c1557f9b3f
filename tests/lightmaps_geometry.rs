//! Light maps over the geometry module's mesh BVH: the icosphere against the
//! analytic sphere, and the cumulus against independent BVH queries.

use cloudref::geometry::generate::{cumulus, icosphere, CumulusParams};
use cloudref::geometry::{Bvh, Ray};
use cloudref::lightmaps::analytic::Sphere;
use cloudref::lightmaps::{channel, LightMapSettings, LightMaps, MeshCaster, NormalMode};
use cloudref::rng::Rng;
use glam::Vec3;

fn to_sun() -> Vec3 {
    Vec3::new(0.35, 0.8, -0.25).normalize()
}

#[test]
fn icosphere_maps_match_the_analytic_sphere() {
    let s = Sphere {
        center: Vec3::new(100.0, 1500.0, -200.0),
        radius: 500.0,
    };
    // 4 subdivisions: 5120 triangles.
    let mesh = icosphere(s.center, s.radius, 4);
    let bvh = Bvh::build(&mesh);
    let set = LightMapSettings {
        width: 128,
        height: 128,
    };
    let pts = s.enclosing_points(to_sun());
    let exact = LightMaps::build(&s, &pts, to_sun(), &set, None).unwrap();
    // Largest gap between the sphere and a triangle's plane (radially).
    let sag = (0..mesh.triangle_count())
        .map(|t| {
            let [a, b, c] = mesh.corners(t);
            let n = (b - a).cross(c - a).normalize();
            s.radius - (a - s.center).dot(n)
        })
        .fold(0.0f32, f32::max);
    assert!(sag > 0.0 && sag < 2e-3 * s.radius, "{sag}");
    for (mode, n_tol) in [(NormalMode::Smooth, 0.01f32), (NormalMode::Flat, 0.06)] {
        let caster = MeshCaster::new(&bvh, &mesh, mode);
        let maps = LightMaps::build(&caster, &pts, to_sun(), &set, None).unwrap();
        let (a, b) = (maps.pyramid().level(0), exact.pyramid().level(0));
        let f = exact.frame();
        let mut compared = 0;
        let mut coverage_mismatch = 0;
        for k in 0..a.texels.len() {
            let (ta, tb) = (&a.texels[k], &b.texels[k]);
            if ta[channel::A] != tb[channel::A] {
                coverage_mismatch += 1;
                continue;
            }
            if tb[channel::A] == 0.0 {
                continue;
            }
            let nb = Vec3::new(tb[channel::AN_X], tb[channel::AN_Y], tb[channel::AN_Z]);
            let mu = nb.dot(f.to_sun);
            if mu < 0.3 {
                continue;
            }
            // The polygon lies between the spheres of radius R − sag and R:
            // its entry (exit) is at most h − h′ deeper (shallower), with h, h′
            // the half-chords of the two spheres on this ray.
            let (r, r_in) = (s.radius as f64, (s.radius - sag) as f64);
            let h = 0.5 * (tb[channel::AZ_MAX] - tb[channel::AZ_MIN]) as f64;
            let b2 = r * r - h * h;
            let slack = if r_in * r_in > b2 {
                h - (r_in * r_in - b2).sqrt()
            } else {
                h
            };
            let eps = 2e-3;
            let dz_in = (ta[channel::AZ_MIN] - tb[channel::AZ_MIN]) as f64;
            let dz_out = (tb[channel::AZ_MAX] - ta[channel::AZ_MAX]) as f64;
            assert!(
                dz_in >= -eps && dz_in <= slack + eps,
                "{mode:?} texel {k}: entry {dz_in} vs [0, {slack}]"
            );
            assert!(
                dz_out >= -eps && dz_out <= slack + eps,
                "{mode:?} texel {k}: exit {dz_out} vs [0, {slack}]"
            );
            let na = Vec3::new(ta[channel::AN_X], ta[channel::AN_Y], ta[channel::AN_Z]);
            assert!((na - nb).length() <= n_tol, "{mode:?}: {na} vs {nb}");
            assert_eq!(maps.crossings()[k], 2);
            compared += 1;
        }
        assert!(compared > 5000, "{compared}");
        // Only the rim can differ (polygon vs circle): ≲ the perimeter in texels.
        let perimeter = std::f32::consts::TAU * s.radius / f.texel;
        assert!(
            (coverage_mismatch as f32) < 0.5 * perimeter,
            "{coverage_mismatch} vs {perimeter}"
        );
    }
}

#[test]
fn cumulus_maps_agree_with_independent_bvh_queries() {
    let mesh = cumulus(&CumulusParams::default());
    let bvh = Bvh::build(&mesh);
    let caster = MeshCaster::new(&bvh, &mesh, NormalMode::Smooth);
    let set = LightMapSettings {
        width: 120,
        height: 100,
    };
    let build = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                LightMaps::build(&caster, caster.enclosing_points(), to_sun(), &set, None).unwrap()
            })
    };
    let maps = build(2);
    let f = *maps.frame();
    let lv = maps.pyramid().level(0);
    let mut covered = 0;
    for (k, t) in lv.texels.iter().enumerate() {
        assert!(t.iter().all(|v| v.is_finite()));
        let n = maps.crossings()[k];
        if t[channel::A] == 0.0 {
            assert!(t.iter().all(|&v| v == 0.0) && n == 0, "texel {k}");
            continue;
        }
        covered += 1;
        assert_eq!(t[channel::A], 1.0);
        assert!(n >= 2 && n % 2 == 0, "repaired crossings alternate: {n}");
        assert!(t[channel::AZ_MIN] >= f.texel * 0.999 && t[channel::AZ_MIN] <= t[channel::AZ_MAX]);
        let nrm = Vec3::new(t[channel::AN_X], t[channel::AN_Y], t[channel::AN_Z]);
        assert!((nrm.length() - 1.0).abs() < 1e-5 && nrm.dot(f.z_axis) < 0.0);
    }
    assert!(covered > 2000, "{covered}");
    // Independent queries: the closest hit from the near plane is Zmin, the
    // closest hit from beyond the cloud looking back is Zmax.
    let mut rng = Rng::new(21);
    // Start the back rays just beyond the deepest vertex (f32 keeps ~1e-4 m there).
    let far = mesh
        .positions
        .iter()
        .map(|&p| f.to_light(p).z)
        .fold(0.0f32, f32::max)
        + 10.0;
    let mut checked = 0;
    while checked < 300 {
        let (i, j) = (rng.below(120) as usize, rng.below(100) as usize);
        let t = lv.at(i, j);
        let o = f.texel_ray_origin(i, j);
        let hit = bvh.closest_hit(&Ray::new(o, f.z_axis), f32::INFINITY);
        if t[channel::A] == 0.0 {
            assert!(hit.is_none());
            continue;
        }
        let hit = hit.unwrap();
        assert!(
            (hit.t - t[channel::AZ_MIN]).abs() < 1e-3,
            "{} vs {}",
            hit.t,
            t[channel::AZ_MIN]
        );
        let back = bvh
            .closest_hit(&Ray::new(o + f.z_axis * far, -f.z_axis), f32::INFINITY)
            .unwrap();
        assert!(
            (far - back.t - t[channel::AZ_MAX]).abs() < 0.02,
            "{} vs {}",
            far - back.t,
            t[channel::AZ_MAX]
        );
        checked += 1;
    }
    // The mesh caster keeps per-thread scratch buffers: still bit-identical.
    let one = build(1);
    assert_eq!(one.crossings(), maps.crossings());
    for l in 0..maps.pyramid().len() {
        let (a, b) = (
            &one.pyramid().level(l).texels,
            &maps.pyramid().level(l).texels,
        );
        assert!(a
            .iter()
            .zip(b)
            .all(|(x, y)| x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits())));
    }
    let st = maps.stats();
    assert_eq!(st.covered, covered);
    assert_eq!(
        st.non_convex,
        maps.crossings().iter().filter(|&&n| n > 2).count()
    );
}
