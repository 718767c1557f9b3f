//! Distance field and hypertexture: against the analytic sphere, continuity,
//! determinism across thread counts, memory refusal.

use cloudref::geometry::generate::icosphere;
use cloudref::geometry::noise::FbmCache;
use cloudref::geometry::{Bvh, CloudGeometry, DistanceField, Hypertexture, HypertextureParams};
use cloudref::rng::Rng;
use cloudref::scene::Scene;
use glam::Vec3;

const C: Vec3 = Vec3::new(5.0, 300.0, -20.0);
const R: f32 = 100.0;
const H: f32 = 30.0;

fn sphere_field(resolution: u32) -> DistanceField {
    let mesh = icosphere(C, R, 5);
    let bvh = Bvh::build(&mesh);
    DistanceField::build(&mesh, &bvh, H, resolution, u64::MAX).unwrap()
}

fn ball(rng: &mut Rng, radius: f32) -> Vec3 {
    loop {
        let p = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 2.0 - Vec3::ONE;
        if p.length_squared() <= 1.0 {
            return C + p * radius;
        }
    }
}

#[test]
fn sphere_distance_field_matches_analytic_distance() {
    let df = sphere_field(64);
    let v = df.voxel();
    assert!((v - 200.0 / 60.0).abs() < 1e-4);
    assert_eq!(df.outside_value(), -2.0 * v);
    // The icosphere (5 subdivisions) is inscribed: its faces sag up to ~0.012 R.
    let sag = 0.0125 * R;
    let mut rng = Rng::new(4);
    let mut checked = 0;
    for _ in 0..20_000 {
        let p = ball(&mut rng, R + 3.0 * v);
        let exact = R - (p - C).length();
        let d = df.sample(p);
        assert!(d >= -2.0 * v - 1e-4 && d <= H + 1e-4, "{d}");
        if exact > -v && exact < H - v {
            assert!(
                (d - exact).abs() < sag + 0.05 * v,
                "D = {d}, analytic {exact} at {p}"
            );
            checked += 1;
        } else if exact > H + 2.0 * v {
            assert_eq!(d, H, "core");
        } else if exact < -3.0 * v {
            assert_eq!(d, -2.0 * v, "outside");
        }
    }
    assert!(checked > 2000);
    // Far outside the grid: clamp-to-edge repeats the edge texels, which lie
    // 1.5–2 voxels outside the mesh bounds.
    let far = df.sample(C + Vec3::new(1e4, 0.0, 0.0));
    assert!((-2.0 * v..=-1.4 * v).contains(&far), "{far}");
    // Sparse: only the band is stored.
    let st = df.stats();
    let total = (st.bricks.x * st.bricks.y * st.bricks.z) as usize;
    assert!(st.stored_bricks > 0 && st.stored_bricks < total);
    assert!(st.bytes < (st.dims.x * st.dims.y * st.dims.z) as usize * 4);
}

#[test]
fn distance_field_is_identical_for_any_thread_count() {
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let three = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let a = one.install(|| sphere_field(48));
    let b = three.install(|| sphere_field(48));
    assert_eq!(a.stats(), b.stats());
    let mut rng = Rng::new(8);
    for _ in 0..5000 {
        let p = ball(&mut rng, R + 10.0);
        assert_eq!(a.sample(p).to_bits(), b.sample(p).to_bits());
    }
}

fn hypertexture(amplitude: f32) -> Hypertexture {
    Hypertexture::new(
        sphere_field(64),
        HypertextureParams {
            depth: H,
            frequency: 0.05,
            octaves: 4,
            amplitude,
            sharpness: 6.0,
            seed: 3,
            offset: Vec3::ZERO,
        },
    )
}

#[test]
fn density_is_one_in_the_core_zero_outside_and_continuous_at_the_core() {
    let ht = hypertexture(1.0);
    assert_eq!(ht.sigmoid(-0.5), 0.0);
    assert_eq!(ht.sigmoid(0.5), 1.0);
    assert!(ht.sigmoid(0.0) > 0.49 && ht.sigmoid(0.0) < 0.51);
    let mut rng = Rng::new(12);
    for _ in 0..20 {
        let dir = (ball(&mut rng, 1.0) - C).normalize_or(Vec3::X);
        // March radially from 0.5 h below the core boundary to 0.5 h into the core.
        let r_core = R - H;
        let step = 0.01;
        let mut prev: Option<f32> = None;
        let mut r = r_core + 0.5 * H;
        while r > r_core - 0.5 * H {
            let p = C + dir * r;
            let rho = ht.density(p);
            assert!((0.0..=1.0).contains(&rho));
            let d = ht.field().sample(p);
            if d >= H {
                assert_eq!(rho, 1.0);
            }
            if let Some(q) = prev {
                // Lipschitz across the boundary: the noise term is tapered to 0 at s = 1.
                assert!((rho - q).abs() < 0.01, "jump {q} → {rho} at r = {r}");
            }
            prev = Some(rho);
            r -= step;
        }
    }
    // Outside the mesh the density is exactly 0, deep inside exactly 1.
    for _ in 0..2000 {
        let p = ball(&mut rng, 3.0 * R);
        let dist = (p - C).length();
        if dist > R + 1.0 {
            assert_eq!(ht.density(p), 0.0);
        } else if dist < R - H - 5.0 {
            assert_eq!(ht.density(p), 1.0);
        }
    }
}

#[test]
fn without_noise_the_density_is_the_sigmoid_of_depth() {
    let ht = hypertexture(0.0);
    // ρ increases monotonically with depth through the layer.
    let dir = Vec3::new(0.3, 0.8, -0.52).normalize();
    let mut last = 0.0;
    for i in 0..200 {
        let r = R - 2.0 + -(i as f32) * 0.2;
        let rho = ht.density(C + dir * r);
        assert!(rho >= last - 1e-6, "{rho} < {last}");
        last = rho;
    }
    assert_eq!(last, 1.0);
    // Mid-layer (D = h/2) with zero noise: S(0) = ½.
    let p = C + dir * (R - 0.5 * H);
    let d = ht.field().sample(p);
    let rho = ht.density_from_distance(p, 0.5 * H);
    assert!((rho - 0.5).abs() < 1e-6);
    assert!((d - 0.5 * H).abs() < 1.5);
}

#[test]
fn memory_limit_refuses_before_allocating() {
    let mesh = icosphere(C, R, 3);
    let bvh = Bvh::build(&mesh);
    let e = DistanceField::build(&mesh, &bvh, H, 4096, 1 << 20)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("render.distance_field_resolution") && e.contains("GiB"),
        "{e}"
    );
    assert!(DistanceField::build(&mesh, &bvh, H, 4, u64::MAX).is_err());
    assert!(DistanceField::build(&mesh, &bvh, -1.0, 64, u64::MAX).is_err());
}

#[test]
fn cloud_geometry_pays_only_for_what_the_scene_names() {
    let text = "[cloud]\nshape = \"sphere\"\n[cloud.sphere]\ncenter = [0, 500, 0]\nradius = 200\nsubdivisions = 4\n[render]\ndistance_field_resolution = 48\n";
    let s = Scene::from_toml_str(text, "t.toml").unwrap();
    let g = CloudGeometry::build(&s).unwrap();
    assert!(g.hypertexture().is_none());
    assert_eq!(g.density(Vec3::new(0.0, 500.0, 0.0)), 1.0);
    assert_eq!(g.density(Vec3::new(0.0, 800.0, 0.0)), 0.0);
    assert_eq!(g.density_inside(Vec3::new(0.0, 500.0, 0.0)), 1.0);
    assert_eq!(g.mesh().triangle_count(), 20 * 256);
    assert!((g.extinction() - 0.045_239).abs() < 1e-5);
    let text = format!("{text}[cloud.hypertexture]\nenabled = true\ndepth_m = 40\n");
    let s = Scene::from_toml_str(&text, "t.toml").unwrap();
    let g = CloudGeometry::build(&s).unwrap();
    let ht = g.hypertexture().unwrap();
    assert_eq!(ht.field().depth(), 40.0);
    assert_eq!(g.density(Vec3::new(0.0, 500.0, 0.0)), 1.0);
    assert_eq!(g.density(Vec3::new(0.0, 800.0, 0.0)), 0.0);
}

#[test]
fn update_time_moves_only_the_noise_of_a_static_cloud() {
    let text = "[cloud]\nshape = \"sphere\"\n[cloud.sphere]\ncenter = [0, 500, 0]\nradius = 200\nsubdivisions = 4\n[cloud.hypertexture]\nenabled = true\ndepth_m = 60\nwind = [10, 0, 0]\n[render]\ndistance_field_resolution = 48\n";
    let s = Scene::from_toml_str(text, "t.toml").unwrap();
    let mut g = CloudGeometry::build(&s).unwrap();
    let p = Vec3::new(0.0, 500.0 + 200.0 - 25.0, 0.0);
    let before = g.density(p);
    let field_before = g.hypertexture().unwrap().field().sample(p);
    g.update_time(&s, 7.0).unwrap();
    let ht = g.hypertexture().unwrap();
    assert_eq!(ht.params().offset, Vec3::new(70.0, 0.0, 0.0));
    assert_eq!(ht.field().sample(p), field_before);
    // Same as a fresh build at that time.
    let fresh = CloudGeometry::build_at(&s, 7.0).unwrap();
    assert_eq!(g.density(p), fresh.density(p));
    assert_ne!(g.density(p), before);
    assert!(!CloudGeometry::mesh_is_animated(&s));
}

/// `DistanceField::sample` (with its one-brick fast path) against the GPU
/// rule written out over `texel()`: texel centres at i + ½, clamp-to-edge,
/// trilinear x then y then z, bit for bit, including points that straddle
/// bricks, the grid's edges and far outside it.
#[test]
fn distance_sample_is_the_texel_rule_bit_for_bit() {
    let df = sphere_field(64);
    let (o, v, n) = (df.origin(), df.voxel(), df.dims().as_ivec3());
    let rule = |p: Vec3| -> f32 {
        let x = ((p - o) / v - Vec3::splat(0.5)).clamp(Vec3::splat(-2.0), n.as_vec3() + 1.0);
        let i0 = x.floor().as_ivec3();
        let f = x - i0.as_vec3();
        let c = |i: glam::IVec3| i.clamp(glam::IVec3::ZERO, n - 1).as_uvec3();
        let (a, b) = (c(i0), c(i0 + 1));
        let t = |i: u32, j: u32, k: u32| df.texel(i, j, k);
        let l = |p: f32, q: f32, w: f32| p + (q - p) * w;
        let c00 = l(t(a.x, a.y, a.z), t(b.x, a.y, a.z), f.x);
        let c10 = l(t(a.x, b.y, a.z), t(b.x, b.y, a.z), f.x);
        let c01 = l(t(a.x, a.y, b.z), t(b.x, a.y, b.z), f.x);
        let c11 = l(t(a.x, b.y, b.z), t(b.x, b.y, b.z), f.x);
        l(l(c00, c10, f.y), l(c01, c11, f.y), f.z)
    };
    let mut rng = Rng::new(21);
    let (mut one_brick, mut straddle) = (0, 0);
    for k in 0..40_000 {
        let p = if k % 2 == 0 {
            ball(&mut rng, R + 8.0 * v)
        } else {
            // On brick faces (texel centre planes 7.5, 15.5, … voxels from the origin).
            let q = ball(&mut rng, R + 8.0 * v);
            let g = ((q - o) / (8.0 * v)).round() * (8.0 * v) + o - Vec3::splat(0.5 * v);
            Vec3::new(g.x + rng.f32() * 1e-3 * v, q.y, q.z)
        };
        let x = (p - o) / v - Vec3::splat(0.5);
        if (x.floor().as_ivec3() / 8) == ((x.floor().as_ivec3() + 1) / 8) {
            one_brick += 1;
        } else {
            straddle += 1;
        }
        assert_eq!(df.sample(p).to_bits(), rule(p).to_bits(), "at {p}");
    }
    for p in [
        Vec3::splat(-1e6),
        Vec3::splat(1e6),
        o,
        o + df.dims().as_vec3() * v,
    ] {
        assert_eq!(df.sample(p).to_bits(), rule(p).to_bits(), "at {p}");
    }
    assert!(
        one_brick > 1000 && straddle > 1000,
        "{one_brick} {straddle}"
    );
}

/// The light-map march's cheap test: a `Some` is `density(p)` bit for bit, a
/// `None` only where `density(p) ≤ ρ0`, for iso-values across [0, 1] and
/// beyond, several amplitudes and sharpnesses; and it does skip work.
#[test]
fn lazy_density_test_is_exact_and_conservative() {
    let field = sphere_field(48);
    let mut rng = Rng::new(33);
    let pts: Vec<Vec3> = (0..4000)
        .map(|_| {
            // Mostly in the layer, where the noise is evaluated.
            let dir = (ball(&mut rng, 1.0) - C).normalize_or(Vec3::X);
            C + dir * (R + 2.0 - rng.f32() * (H + 6.0))
        })
        .collect();
    for (amplitude, sharpness, octaves) in
        [(1.0, 6.0, 4), (0.3, 6.0, 4), (2.0, 40.0, 6), (1.0, 0.5, 1)]
    {
        let ht = Hypertexture::new(
            field.clone(),
            HypertextureParams {
                depth: H,
                frequency: 0.05,
                octaves,
                amplitude,
                sharpness,
                seed: 5,
                offset: Vec3::new(3.0, -1.0, 2.0),
            },
        );
        for rho0 in [
            -0.1f32, 0.0, 1e-4, 0.05, 0.3, 0.5, 0.7, 0.95, 0.9999, 1.0, 1.5,
        ] {
            let key = ht.iso_bound(rho0);
            let mut skipped = 0;
            let mut cache = FbmCache::default();
            for &p in &pts {
                let exact = ht.density(p);
                let cached = ht.density_if_above_cached(p, key, &mut cache);
                assert_eq!(
                    cached.map(f32::to_bits),
                    ht.density_if_above(p, key).map(f32::to_bits)
                );
                match cached {
                    Some(v) => assert_eq!(v.to_bits(), exact.to_bits(), "{p} ρ0 {rho0}"),
                    None => {
                        assert!(exact <= rho0, "ρ(p) = {exact} > ρ0 = {rho0} at {p}");
                        skipped += 1;
                    }
                }
            }
            if rho0 < 0.0 {
                assert_eq!(skipped, 0);
            }
            if rho0 >= 1.0 {
                // Every layer point is skipped (no noise evaluated); outside
                // and core points return their exact 0 or 1.
                let layer = pts
                    .iter()
                    .filter(|&&p| {
                        let s = ht.field().sample(p) * (1.0 / H);
                        s > 0.0 && s < 1.0
                    })
                    .count();
                assert!(layer > pts.len() / 2);
                assert_eq!(skipped, layer);
            }
            if amplitude == 1.0 && sharpness == 6.0 && rho0 == 0.5 {
                assert!(skipped > pts.len() / 5, "skipped {skipped}");
            }
        }
    }
}

/// `density_cached` along marches (consecutive points share noise cells, so
/// the cache hits) and across rays (it misses): the bits of `density`.
#[test]
fn cached_density_along_rays_is_density_bit_for_bit() {
    let ht = hypertexture(1.0);
    let mut rng = Rng::new(44);
    let mut cache = FbmCache::default();
    let mut in_layer = 0;
    for _ in 0..60 {
        let dir = (ball(&mut rng, 1.0) - C).normalize_or(Vec3::X);
        let start = C - dir * (R + 5.0);
        for k in 0..400 {
            let p = start + dir * (k as f32 * 0.7);
            let exact = ht.density(p);
            if exact > 0.0 && exact < 1.0 {
                in_layer += 1;
            }
            assert_eq!(
                ht.density_cached(p, &mut cache).to_bits(),
                exact.to_bits(),
                "at {p}"
            );
        }
    }
    assert!(in_layer > 2000, "{in_layer}");
}
