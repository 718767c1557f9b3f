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

/// Compares the rasterised maps with the BVH ray-cast maps texel by texel.
/// Returns (compared texels, coverage mismatches, crossing mismatches,
/// texels whose flat normal names another facet).
fn compare_raster_with_rays(mesh: &cloudref::geometry::Mesh, w: usize, h: usize) -> [usize; 4] {
    let bvh = Bvh::build(mesh);
    let set = LightMapSettings {
        width: w,
        height: h,
    };
    let mut out = [0usize; 4];
    for mode in [NormalMode::Smooth, NormalMode::Flat] {
        let caster = MeshCaster::new(&bvh, mesh, mode);
        let rays = LightMaps::build(&caster, &mesh.positions, to_sun(), &set, None).unwrap();
        let rast = LightMaps::build_mesh(mesh, to_sun(), &set, mode, None).unwrap();
        assert_eq!(rays.frame(), rast.frame());
        let f = *rays.frame();
        let (a, b) = (rast.pyramid().level(0), rays.pyramid().level(0));
        for k in 0..a.texels.len() {
            let (ta, tb) = (&a.texels[k], &b.texels[k]);
            if ta[channel::A] != tb[channel::A] {
                out[1] += (mode == NormalMode::Smooth) as usize;
                continue;
            }
            if rast.crossings()[k] != rays.crossings()[k] {
                out[2] += (mode == NormalMode::Smooth) as usize;
                continue;
            }
            if tb[channel::A] == 0.0 {
                continue;
            }
            let na = Vec3::new(ta[channel::AN_X], ta[channel::AN_Y], ta[channel::AN_Z]);
            let nb = Vec3::new(tb[channel::AN_X], tb[channel::AN_Y], tb[channel::AN_Z]);
            let mu = nb.dot(f.to_sun);
            if mu < 0.2 {
                continue; // the grazing rim: snapping × a slope > 5
            }
            // Snapping moves vertices by ≤ 1/512 texel: depth by ≲ that times the slope.
            let tol = f.texel / 64.0 * (1.0 - mu * mu).sqrt() / mu + 2e-4 * ta[channel::AZ_MAX];
            let (dz0, dz1) = (
                (ta[channel::AZ_MIN] - tb[channel::AZ_MIN]).abs(),
                (ta[channel::AZ_MAX] - tb[channel::AZ_MAX]).abs(),
            );
            assert!(
                dz0 <= tol,
                "{mode:?} texel {k} ({}, {}): {} vs {} μ {mu}",
                k % w,
                k / w,
                ta[channel::AZ_MIN],
                tb[channel::AZ_MIN]
            );
            assert!(
                dz1 <= f.texel,
                "{mode:?} texel {k}: Zmax {} vs {}",
                ta[channel::AZ_MAX],
                tb[channel::AZ_MAX]
            );
            match mode {
                NormalMode::Smooth => {
                    assert!(
                        (na - nb).length() < 1e-2,
                        "{mode:?} texel {k}: {na} vs {nb}"
                    );
                    out[0] += 1;
                }
                NormalMode::Flat => out[3] += ((na - nb).length() > 1e-5) as usize,
            }
        }
    }
    out
}

#[test]
fn rasterised_maps_match_the_ray_cast_maps() {
    let s = icosphere(Vec3::new(0.0, 1500.0, 0.0), 500.0, 4);
    let [n, cov, cross, facet] = compare_raster_with_rays(&s, 96, 80);
    assert!(
        n > 3000 && cov <= 8 && cross <= 8 && facet <= 8,
        "icosphere: {n} {cov} {cross} {facet}"
    );
    let c = cumulus(&CumulusParams::default());
    let [n, cov, cross, facet] = compare_raster_with_rays(&c, 128, 100);
    assert!(
        n > 4000 && cov <= 16 && cross <= 16 && facet <= 16,
        "cumulus: {n} {cov} {cross} {facet}"
    );
    // A box: 12 large triangles, every texel edge case of the tie rule.
    let b = cloudref::geometry::generate::box_mesh(
        Vec3::new(-2000.0, 900.0, -1500.0),
        Vec3::new(2500.0, 1200.0, 1800.0),
    );
    let [n, cov, cross, facet] = compare_raster_with_rays(&b, 64, 64);
    assert!(
        n > 1500 && cov <= 4 && cross <= 4 && facet == 0,
        "box: {n} {cov} {cross} {facet}"
    );
}

#[test]
fn rasterised_build_is_bit_identical_across_thread_counts() {
    let mesh = cumulus(&CumulusParams::default());
    let set = LightMapSettings {
        width: 100,
        height: 90,
    };
    let density = |p: Vec3| 0.5 + 0.5 * (p.x * 0.01).sin() * (p.z * 0.013).cos();
    let ht = cloudref::lightmaps::Hypertexture {
        density: &density,
        rho0: 0.6,
        step: 10.0,
        max_distance: 150.0,
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                LightMaps::build_mesh(&mesh, to_sun(), &set, NormalMode::Smooth, Some(&ht)).unwrap()
            })
    };
    let (a, b) = (run(1), run(3));
    assert!(a.stats().covered > 1000, "{:?}", a.stats());
    assert_eq!(a.stats(), b.stats());
    assert_eq!(a.crossings(), b.crossings());
    for l in 0..a.pyramid().len() {
        let (x, y) = (&a.pyramid().level(l).texels, &b.pyramid().level(l).texels);
        assert!(x
            .iter()
            .zip(y)
            .all(|(p, q)| p.iter().zip(q).all(|(u, v)| u.to_bits() == v.to_bits())));
    }
    // Out-of-range indices are an error, not a panic.
    let mut bad = mesh.clone();
    bad.triangles[0][1] = 1_000_000;
    let e = LightMaps::build_mesh(&bad, to_sun(), &set, NormalMode::Smooth, None).unwrap_err();
    assert!(e.to_string().contains("cloud mesh"), "{e}");
}

#[test]
fn corner_normals_keep_sharp_edges_and_smooth_the_rest() {
    use cloudref::lightmaps::mesh_caster::corner_normals;
    let b = cloudref::geometry::generate::box_mesh(Vec3::splat(-1.0), Vec3::new(4.0, 0.5, 2.0));
    for (t, cn) in corner_normals(&b).iter().enumerate() {
        let [p, q, r] = b.corners(t);
        let face = (q - p).cross(r - p).normalize();
        assert!(
            cn.iter().all(|n| (*n - face).length() < 1e-6),
            "box corner normals are the face normal"
        );
    }
    let s = icosphere(Vec3::ZERO, 10.0, 3);
    for (t, cn) in corner_normals(&s).iter().enumerate() {
        let tri = s.triangles[t];
        for (k, n) in cn.iter().enumerate() {
            let radial = s.positions[tri[k] as usize].normalize();
            assert!(
                (*n - radial).length() < 1.5e-2,
                "icosphere corner normal ≈ radial: {n} vs {radial}"
            );
        }
    }
}

/// The thorough variant at the paper's 512²: every texel of the cumulus,
/// rasterised vs BVH rays. `cargo test --release --test suite --
/// --ignored --nocapture lightmaps_geometry::cumulus_512_raster_and_rays_agree` (a few seconds); prints the counts quoted in
/// docs/lightmaps.md.
#[test]
#[ignore]
fn cumulus_512_raster_and_rays_agree() {
    let c = cumulus(&CumulusParams::default());
    let [n, cov, cross, facet] = compare_raster_with_rays(&c, 512, 512);
    let bvh = Bvh::build(&c);
    let set = LightMapSettings::default();
    let caster = MeshCaster::new(&bvh, &c, NormalMode::Smooth);
    let rays = LightMaps::build(&caster, &c.positions, to_sun(), &set, None).unwrap();
    let rast = LightMaps::build_mesh(&c, to_sun(), &set, NormalMode::Smooth, None).unwrap();
    println!("cumulus 512²: rays {:?}", rays.stats());
    println!("cumulus 512²: raster {:?}", rast.stats());
    println!(
        "compared {n}, coverage mismatches {cov}, crossing mismatches {cross}, other facet {facet}"
    );
    assert!(cov <= 64 && cross <= 64 && facet <= 64);
}
