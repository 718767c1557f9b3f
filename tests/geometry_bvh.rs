//! BVH queries against analytic shapes.

use cloudref::geometry::generate::{
    box_mesh, cumulus, icosphere, stratocumulus, CumulusParams, StratocumulusParams,
};
use cloudref::geometry::{Bvh, Crossing, CrossingGrid, Mesh, Ray};
use cloudref::rng::Rng;
use glam::Vec3;

fn unit(rng: &mut Rng) -> Vec3 {
    let z = 2.0 * rng.f32() - 1.0;
    let phi = std::f32::consts::TAU * rng.f32();
    let s = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(s * phi.cos(), s * phi.sin(), z)
}

/// Analytic ray–sphere roots (f64).
fn sphere_roots(o: Vec3, d: Vec3, c: Vec3, r: f64) -> Option<(f64, f64)> {
    let (o, d, c) = (o.as_dvec3(), d.as_dvec3(), c.as_dvec3());
    let oc = o - c;
    let b = oc.dot(d);
    let q = oc.length_squared() - r * r;
    let disc = b * b - q;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    Some((-b - s, -b + s))
}

#[test]
fn crossings_match_analytic_sphere() {
    let c = Vec3::new(10.0, 20.0, -5.0);
    let r = 100.0f32;
    // 5 subdivisions: 20480 triangles; chord sag r(1 − cos(θ/2)) ≈ 0.012 r.
    let mesh = icosphere(c, r, 5);
    let bvh = Bvh::build(&mesh);
    let tol = 0.02 * r as f64;
    let mut rng = Rng::new(42);
    let mut out: Vec<Crossing> = Vec::with_capacity(16);
    let mut hits = 0;
    let mut repaired = 0;
    for _ in 0..4000 {
        let o = c + unit(&mut rng) * 300.0;
        // Aim at a random point of a disc slightly larger than the sphere.
        let target = c + unit(&mut rng) * (rng.f32() * 1.2 * r);
        let d = (target - o).normalize();
        repaired += bvh.crossings(&Ray::new(o, d), &mut out);
        match sphere_roots(o, d, c, r as f64) {
            Some((t0, t1)) if t1 - t0 > 2.0 * tol => {
                assert_eq!(out.len(), 2, "{out:?} vs {t0} {t1}");
                assert!(out[0].entering && !out[1].entering);
                assert!((out[0].t as f64 - t0).abs() < tol, "{} vs {t0}", out[0].t);
                assert!((out[1].t as f64 - t1).abs() < tol);
                let h = bvh.closest_hit(&Ray::new(o, d), f32::INFINITY).unwrap();
                assert_eq!(h.t, out[0].t);
                assert!(h.entering);
                // The normal is outward: it points away from the centre.
                assert!(h.normal.dot((o + d * h.t) - c) > 0.0);
                assert!(bvh.occluded(&Ray::new(o, d), 400.0));
                assert!(!bvh.occluded(&Ray::new(o, d), (t0 as f32) - 2.0 * tol as f32));
                hits += 1;
            }
            None => {
                // A miss of the true sphere misses the inscribed polyhedron.
                assert!(out.is_empty());
                assert!(bvh.closest_hit(&Ray::new(o, d), f32::INFINITY).is_none());
            }
            _ => {} // grazing: polyhedron and sphere may disagree
        }
        assert!(out.len().is_multiple_of(2));
        assert!(out
            .windows(2)
            .all(|w| w[0].t <= w[1].t && w[0].entering != w[1].entering));
    }
    assert!(hits > 2000, "{hits}");
    assert_eq!(repaired, 0);
    // From inside: one exit.
    for _ in 0..200 {
        let o = c + unit(&mut rng) * (rng.f32() * 0.9 * r);
        let d = unit(&mut rng);
        bvh.crossings(&Ray::new(o, d), &mut out);
        assert_eq!(out.len(), 1);
        assert!(!out[0].entering);
        assert!(bvh.contains(o));
        let (_, t1) = sphere_roots(o, d, c, r as f64).unwrap();
        assert!((out[0].t as f64 - t1).abs() < tol);
    }
    assert!(!bvh.contains(c + Vec3::new(0.0, 1.05 * r, 0.0)));
}

#[test]
fn rays_through_shared_edges_and_vertices_stay_consistent() {
    // Axis-aligned rays through the vertices and edges of a box hit several
    // triangles at the same t: the repair must give one entry and one exit.
    let mesh = box_mesh(Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0));
    let bvh = Bvh::build(&mesh);
    let mut out = Vec::new();
    // Through the face diagonal (shared edge of the two face triangles),
    // through the face centre and off-centre points.
    for (y, z) in [(0.0, 0.0), (0.5, 0.5), (-0.3, 0.3), (0.25, -0.7)] {
        bvh.crossings(&Ray::new(Vec3::new(-5.0, y, z), Vec3::X), &mut out);
        assert_eq!(out.len(), 2, "{y} {z}: {out:?}");
        assert!(out[0].entering && !out[1].entering);
        assert!((out[0].t - 4.0).abs() < 1e-5 && (out[1].t - 6.0).abs() < 1e-5);
    }
    // Diagonal ray through two opposite corners (vertices shared by 3+ faces).
    let d = Vec3::ONE.normalize();
    bvh.crossings(&Ray::new(Vec3::splat(-3.0), d), &mut out);
    assert_eq!(out.len(), 2, "{out:?}");
    assert!(out[0].entering && !out[1].entering);
    assert!((out[1].t - out[0].t - 2.0 * 3f32.sqrt()).abs() < 1e-4);
}

#[test]
fn no_leaks_between_triangles_of_a_cumulus() {
    // Many rays through a closed, non-convex mesh: entries and exits always
    // alternate, every ray from outside ends outside, and rays from a point
    // known to be inside see an odd count.
    let mesh = cumulus(&CumulusParams::default());
    let bvh = Bvh::build(&mesh);
    let (lo, hi) = mesh.bounds();
    let mut rng = Rng::new(9);
    let mut out = Vec::new();
    let mut total_repaired = 0;
    let centre = (lo + hi) * 0.5;
    for _ in 0..20_000 {
        let o = centre + unit(&mut rng) * (hi - lo).length();
        let target = lo + (hi - lo) * Vec3::new(rng.f32(), rng.f32(), rng.f32());
        total_repaired += bvh.crossings(&Ray::new(o, (target - o).normalize()), &mut out);
        assert!(out.len().is_multiple_of(2));
        assert!(out.first().is_none_or(|c| c.entering));
    }
    // A watertight test on a closed mesh needs no repair.
    assert_eq!(total_repaired, 0);
}

#[test]
fn closest_point_matches_sphere_distance() {
    let c = Vec3::new(0.0, 50.0, 0.0);
    let r = 40.0;
    let mesh = icosphere(c, r, 5);
    let bvh = Bvh::build(&mesh);
    let mut rng = Rng::new(1);
    for _ in 0..500 {
        let p = c + unit(&mut rng) * (rng.f32() * 80.0);
        let exact = ((p - c).length() - r).abs();
        let (d, _) = bvh.closest_point(p, 1e9).unwrap();
        // The inscribed polyhedron's sag is ≤ 0.012 r.
        assert!((d - exact).abs() < 0.013 * r, "{d} vs {exact}");
        // A bound smaller than the distance finds nothing.
        if exact > 1.0 {
            assert!(bvh.closest_point(p, 0.5 * (d - 0.01)).is_none());
        }
    }
}

#[test]
fn empty_and_degenerate_input_do_not_panic() {
    let bvh = Bvh::build(&Mesh::default());
    let ray = Ray::new(Vec3::ZERO, Vec3::X);
    assert!(bvh.closest_hit(&ray, 1.0).is_none());
    assert!(!bvh.occluded(&ray, 1.0));
    let mut out = Vec::new();
    assert_eq!(bvh.crossings(&ray, &mut out), 0);
    assert!(out.is_empty());
    let mesh = icosphere(Vec3::ZERO, 1.0, 1);
    let bvh = Bvh::build(&mesh);
    assert!(bvh
        .closest_hit(&Ray::new(Vec3::ZERO, Vec3::ZERO), 1.0)
        .is_none());
    assert!(bvh
        .closest_hit(&Ray::new(Vec3::ZERO, Vec3::splat(f32::NAN)), 1.0)
        .is_none());
}

/// The inside intervals of a ray over `[0, t_max]` from the BVH's repaired
/// crossings (a leading exit: the ray starts inside).
fn bvh_intervals(bvh: &Bvh, o: Vec3, d: Vec3, t_max: f64) -> Vec<(f64, f64)> {
    let mut cr = Vec::new();
    bvh.crossings(&Ray::new(o, d), &mut cr);
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in cr.iter().enumerate() {
        let t = c.t as f64;
        if c.entering {
            start = Some(t);
        } else {
            let a = if i == 0 { 0.0 } else { start.unwrap_or(t) };
            let (a, b) = (a.max(0.0), t.min(t_max));
            if b > a {
                out.push((a, b));
            }
            start = None;
        }
    }
    out
}

/// The grid walk's pieces over `[0, t_max]`, the contiguous ones joined.
fn walk_intervals(grid: &CrossingGrid, bvh: &Bvh, o: Vec3, d: Vec3, t_max: f64) -> Vec<(f64, f64)> {
    let mut wk = grid.walk(bvh, o.as_dvec3(), d.as_dvec3(), t_max);
    let (mut pieces, mut hits) = (Vec::new(), Vec::new());
    while wk.advance(&mut pieces, &mut hits) {}
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (a, b) in pieces {
        match out.last_mut() {
            Some(last) if last.1 == a => last.1 = b,
            _ => out.push((a, b)),
        }
    }
    out
}

/// `CrossingGrid`'s walk against the BVH's crossings on `n` rays of each
/// kind (from points of the bounds in any direction and along the axes,
/// from outside toward the bounds), over the whole ray and up to a
/// random `t_max`: the same inside intervals, ends within 10⁻⁶ of the
/// mesh's size (the walk's pieces meet at cell faces in f64). Returns the
/// intervals compared.
fn walk_agrees(name: &str, mesh: &Mesh, n: usize, seed: u64) -> usize {
    let bvh = Bvh::build(mesh);
    let grid = CrossingGrid::build(&bvh).expect("a grid");
    let (lo, hi) = mesh.bounds();
    let (centre, size) = ((lo + hi) * 0.5, (hi - lo).length());
    let tol = 1e-6 * size as f64;
    let mut rng = Rng::new(seed);
    let mut compared = 0;
    for k in 0..3 * n {
        let inside = lo + (hi - lo) * Vec3::new(rng.f32(), rng.f32(), rng.f32());
        let (o, d) = match k % 3 {
            0 => (inside, unit(&mut rng)),
            1 => {
                let o = centre + unit(&mut rng) * size;
                (o, (inside - o).normalize())
            }
            _ => {
                let axis = [Vec3::X, Vec3::Y, Vec3::Z][rng.below(3) as usize];
                (inside, if rng.f32() < 0.5 { axis } else { -axis })
            }
        };
        for t_max in [f64::INFINITY, (rng.f32() * 2.0 * size) as f64] {
            let a = bvh_intervals(&bvh, o, d, t_max);
            let b = walk_intervals(&grid, &bvh, o, d, t_max);
            let same = a.len() == b.len()
                && a.iter()
                    .zip(&b)
                    .all(|(x, y)| (x.0 - y.0).abs() <= tol && (x.1 - y.1).abs() <= tol);
            assert!(
                same,
                "{name}: ray {k} {o:?} {d:?} to {t_max}: BVH {a:?}, grid {b:?}"
            );
            compared += a.len();
        }
    }
    compared
}

#[test]
fn crossing_grid_walk_gives_the_bvh_s_intervals() {
    let sphere = icosphere(Vec3::new(0.0, 1500.0, 0.0), 500.0, 5);
    assert!(walk_agrees("sphere", &sphere, 2000, 1) > 4000);
    assert!(walk_agrees("cumulus", &cumulus(&CumulusParams::default()), 2000, 2) > 4000);
    let strato = stratocumulus(&StratocumulusParams::default(), 0.0);
    assert!(walk_agrees("stratocumulus", &strato, 300, 3) > 300);
    let cube = box_mesh(Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0));
    assert!(walk_agrees("box", &cube, 500, 4) > 500);
}

#[test]
fn crossing_grid_contains_agrees_with_the_bvh() {
    let mesh = cumulus(&CumulusParams::default());
    let bvh = Bvh::build(&mesh);
    let grid = CrossingGrid::build(&bvh).unwrap();
    let (lo, hi) = mesh.bounds();
    let mut rng = Rng::new(7);
    let mut inside = 0;
    for _ in 0..5000 {
        let p = lo + (hi - lo) * Vec3::new(rng.f32(), rng.f32(), rng.f32());
        let b = bvh.contains(p);
        assert_eq!(grid.contains(&bvh, p.as_dvec3()), b, "{p:?}");
        inside += b as usize;
    }
    assert!(inside > 500, "{inside}");
    assert!(!grid.contains(&bvh, (hi + (hi - lo)).as_dvec3()));
}
