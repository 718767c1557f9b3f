//! Pyramid and sampler: the GPU texture rules against independent f64
//! implementations, and the premultiplied-alpha properties the renderer
//! relies on.

use cloudref::lightmaps::pyramid::{footprint, level_count, next_size};
use cloudref::lightmaps::sampler::{axis_taps, bilinear, lod, trilinear};
use cloudref::lightmaps::{channel, Level, LightFrame, LightMaps, Pyramid, Texel};
use cloudref::rng::Rng;
use glam::{Vec2, Vec3};

const EPS: f64 = 1.0 / 16_777_216.0; // 2^-24, f32 unit roundoff

fn random_level<const C: usize>(rng: &mut Rng, w: usize, h: usize) -> Level<C> {
    let texels = (0..w * h)
        .map(|_| {
            let mut t = [0.0f32; C];
            for v in &mut t {
                *v = (rng.f64() * 200.0 - 50.0) as f32;
            }
            t
        })
        .collect();
    Level {
        width: w,
        height: h,
        texels,
    }
}

/// Independent f64 bilinear: clamp the continuous coordinate into
/// [0, n − 1] (equivalent to clamp-to-edge), weights as products.
fn bilinear64<const C: usize>(level: &Level<C>, uv: (f64, f64)) -> [f64; C] {
    let ax = |u: f64, n: usize| {
        let x = (u * n as f64 - 0.5).clamp(0.0, (n - 1) as f64);
        let i0 = x.floor() as usize;
        let i1 = (i0 + 1).min(n - 1);
        (i0, i1, x - i0 as f64)
    };
    let (i0, i1, fx) = ax(uv.0, level.width);
    let (j0, j1, fy) = ax(uv.1, level.height);
    let mut out = [0.0f64; C];
    for (c, o) in out.iter_mut().enumerate() {
        let t = |i: usize, j: usize| level.at(i, j)[c] as f64;
        *o = (1.0 - fx) * (1.0 - fy) * t(i0, j0)
            + fx * (1.0 - fy) * t(i1, j0)
            + (1.0 - fx) * fy * t(i0, j1)
            + fx * fy * t(i1, j1);
    }
    out
}

fn max_abs<const C: usize>(level: &Level<C>) -> f64 {
    level
        .texels
        .iter()
        .flat_map(|t| t.iter())
        .fold(0.0f64, |m, &v| m.max((v as f64).abs()))
}

#[test]
fn bilinear_matches_f64_rule_including_edges_and_npot() {
    let mut rng = Rng::new(11);
    for &(w, h) in &[
        (1, 1),
        (1, 7),
        (8, 8),
        (13, 5),
        (64, 64),
        (100, 37),
        (512, 3),
    ] {
        let level: Level<2> = random_level(&mut rng, w, h);
        let m = max_abs(&level);
        // Coordinate rounding moves x by ≤ 2ε·n texels; each lerp adds ≤ 3εM.
        let tol = EPS * m * (16.0 + 8.0 * w.max(h) as f64);
        for _ in 0..2000 {
            let uv = Vec2::new(
                (rng.f64() * 1.4 - 0.2) as f32,
                (rng.f64() * 1.4 - 0.2) as f32,
            );
            let got = bilinear(&level, uv);
            let want = bilinear64(&level, (uv.x as f64, uv.y as f64));
            for c in 0..2 {
                assert!(
                    (got[c] as f64 - want[c]).abs() <= tol,
                    "{w}×{h} uv {uv}: {} vs {} (tol {tol})",
                    got[c],
                    want[c]
                );
            }
        }
    }
}

#[test]
fn texel_centres_return_the_texel_exactly() {
    let mut rng = Rng::new(5);
    let level: Level<1> = random_level(&mut rng, 16, 9);
    for j in 0..9 {
        for i in 0..16 {
            let uv = Vec2::new((i as f32 + 0.5) / 16.0, (j as f32 + 0.5) / 9.0);
            assert_eq!(bilinear(&level, uv)[0], level.at(i, j)[0], "texel {i},{j}");
        }
    }
}

#[test]
fn edges_clamp_and_extreme_coordinates_stay_finite() {
    let mut rng = Rng::new(6);
    let level: Level<1> = random_level(&mut rng, 10, 6);
    // Beyond the outer half texel the edge texel is returned exactly.
    for &u in &[-5.0f32, -0.01, 0.0, 0.04, f32::NEG_INFINITY, f32::MIN] {
        let v = 0.5 / 6.0;
        assert_eq!(bilinear(&level, Vec2::new(u, v))[0], level.at(0, 0)[0]);
    }
    for &u in &[0.96f32, 1.0, 3.0, f32::INFINITY, f32::MAX] {
        let v = 5.5 / 6.0;
        assert_eq!(bilinear(&level, Vec2::new(u, v))[0], level.at(9, 5)[0]);
    }
    // NaN is a caller error but must not produce NaN or a panic.
    assert!(bilinear(&level, Vec2::new(f32::NAN, f32::NAN))[0].is_finite());
    for u in [f32::NAN, f32::INFINITY, -1e30, 1e30] {
        let (i0, i1, f) = axis_taps(u, 10);
        assert!(i0 < 10 && i1 < 10 && (0.0..1.0).contains(&f));
    }
}

#[test]
fn lod_is_monotone_clamped_and_finite() {
    let levels = 10;
    let inv_texel = 1.0 / 3.7f32;
    assert_eq!(lod(0.0, inv_texel, levels), 0.0);
    assert_eq!(lod(-1.0, inv_texel, levels), 0.0);
    assert_eq!(lod(f32::NAN, inv_texel, levels), 0.0);
    assert_eq!(lod(f32::MIN_POSITIVE, inv_texel, levels), 0.0);
    assert_eq!(lod(f32::INFINITY, inv_texel, levels), 9.0);
    assert_eq!(lod(f32::MAX, inv_texel, levels), 9.0);
    // Exact at powers of two of the texel size (a texel of level λ is σ wide).
    assert_eq!(lod(16.0, 0.25, levels), 2.0);
    assert_eq!(lod(4.0, 0.25, levels), 0.0);
    let mut prev = 0.0f32;
    let mut sigma = 1e-3f32;
    while sigma < 1e7 {
        let l = lod(sigma, inv_texel, levels);
        assert!(
            l >= prev && (0.0..=9.0).contains(&l),
            "σ {sigma}: {l} < {prev}"
        );
        let want = ((sigma as f64 * inv_texel as f64).max(1.0)).log2().min(9.0);
        assert!((l as f64 - want).abs() < 1e-6, "σ {sigma}: {l} vs {want}");
        prev = l;
        sigma *= 1.0007;
    }
}

#[test]
fn log2_is_accurate_exact_at_powers_of_two_and_monotone_across_the_split() {
    use cloudref::lightmaps::sampler::log2_ge1;
    for k in 0..40 {
        assert_eq!(log2_ge1((2.0f64).powi(k) as f32), k as f32);
    }
    let mut rng0 = Rng::new(16);
    for _ in 0..100_000 {
        let x = rng0.f32() * 20000.0 - 1.0;
        assert_eq!(
            cloudref::lightmaps::sampler::floor_small(x),
            x.floor(),
            "{x}"
        );
    }
    for x in [-1.0f32, -0.5, -1e-30, -0.0, 0.0, 0.99999994, 1.0, 16383.999] {
        assert_eq!(
            cloudref::lightmaps::sampler::floor_small(x),
            x.floor(),
            "{x}"
        );
    }
    assert_eq!(log2_ge1(f32::INFINITY), f32::INFINITY);
    assert_eq!(log2_ge1(f32::MAX), 128.0f32.min(log2_ge1(f32::MAX)));
    let mut rng = Rng::new(15);
    for _ in 0..100_000 {
        let r = (2.0f64).powf(rng.f64() * 30.0) as f32;
        let want = (r as f64).log2();
        let got = log2_ge1(r) as f64;
        // 2·10⁻⁷ + 1 ULP of the result.
        let ulp = (want.abs().max(1.0) * EPS * 2.0).max(1e-45);
        assert!(
            (got - want).abs() <= 2e-7 + ulp,
            "log2({r}) = {got} vs {want}"
        );
    }
    // Adjacent floats around the mantissa split √2·2^k never step backward.
    for k in 0..20 {
        let c = std::f32::consts::SQRT_2 * (1u32 << k) as f32;
        let mut x = f32::from_bits(c.to_bits() - 3000);
        let mut prev = log2_ge1(x);
        for _ in 0..6000 {
            x = f32::from_bits(x.to_bits() + 1);
            let l = log2_ge1(x);
            assert!(l >= prev, "log2 steps back at {x}: {l} < {prev}");
            prev = l;
        }
    }
}

/// Independent f64 pyramid for power-of-two sizes: block means of level 0.
fn block_mean(base: &Level<1>, l: usize, i: usize, j: usize) -> f64 {
    let b = 1usize << l;
    let mut s = 0.0f64;
    for y in j * b..(j + 1) * b {
        for x in i * b..(i + 1) * b {
            s += base.at(x, y)[0] as f64;
        }
    }
    s / (b * b) as f64
}

#[test]
fn power_of_two_levels_are_exact_block_means() {
    let mut rng = Rng::new(7);
    let base: Level<1> = random_level(&mut rng, 64, 32);
    let m = max_abs(&base);
    let p = Pyramid::from_base(base.clone()).unwrap();
    assert_eq!(p.len(), 7);
    for l in 0..p.len() {
        let lv = p.level(l);
        assert_eq!((lv.width, lv.height), ((64 >> l).max(1), (32 >> l).max(1)));
        if 32 >> l == 0 {
            continue; // the y axis has collapsed: not a square block any more
        }
        for j in 0..lv.height {
            for i in 0..lv.width {
                let want = block_mean(&base, l, i, j);
                // ≤ 4 roundings per level (3 adds, 1 multiply by a power of 2).
                assert!((lv.at(i, j)[0] as f64 - want).abs() <= 8.0 * (l as f64 + 1.0) * EPS * m);
            }
        }
    }
}

#[test]
fn npot_sizes_follow_the_floor_rule_and_fold_the_last_row() {
    assert_eq!(level_count(600, 300), 10);
    assert_eq!(level_count(1, 1), 1);
    assert_eq!(level_count(512, 512), 10);
    let mut sizes = vec![];
    let (mut w, mut h) = (600usize, 300usize);
    for _ in 0..10 {
        sizes.push((w, h));
        w = next_size(w);
        h = next_size(h);
    }
    assert_eq!(sizes[3], (75, 37));
    assert_eq!(sizes[6], (9, 4));
    assert_eq!(sizes[9], (1, 1));
    assert_eq!(footprint(0, 5), (0, 2));
    assert_eq!(footprint(1, 5), (2, 3));
    assert_eq!(footprint(0, 1), (0, 1));
    assert_eq!(footprint(0, 3), (0, 3));
    // 5×3 → 2×1: texel (0,0) averages columns 0–1 × rows 0–2 (6 texels),
    // texel (1,0) columns 2–4 × rows 0–2 (9 texels).
    let texels: Vec<[f32; 1]> = (0..15).map(|k| [k as f32]).collect();
    let p = Pyramid::from_base(Level {
        width: 5,
        height: 3,
        texels,
    })
    .unwrap();
    let l1 = p.level(1);
    assert_eq!((l1.width, l1.height), (2, 1));
    let a: f32 = [0.0f32, 1.0, 5.0, 6.0, 10.0, 11.0].iter().sum::<f32>() * (1.0 / 6.0);
    let b: f32 = [2.0f32, 3.0, 4.0, 7.0, 8.0, 9.0, 12.0, 13.0, 14.0]
        .iter()
        .sum::<f32>()
        * (1.0 / 9.0);
    assert_eq!(l1.at(0, 0)[0], a);
    assert_eq!(l1.at(1, 0)[0], b);
    assert_eq!(p.level(2).at(0, 0)[0], (a + b) * 0.5);
    // Every fine texel counts exactly once: Σ value·count is conserved.
    let mut rng = Rng::new(8);
    let base: Level<1> = random_level(&mut rng, 37, 23);
    let fine_sum: f64 = base.texels.iter().map(|t| t[0] as f64).sum();
    let l1 = &Pyramid::from_base(base).unwrap().level(1).clone();
    let mut coarse_sum = 0.0f64;
    for j in 0..l1.height {
        for i in 0..l1.width {
            let n = footprint(i, 37).1 * footprint(j, 23).1;
            coarse_sum += l1.at(i, j)[0] as f64 * n as f64;
        }
    }
    assert!(
        (fine_sum - coarse_sum).abs() < 1e-3,
        "{fine_sum} vs {coarse_sum}"
    );
}

#[test]
fn bad_base_level_is_an_error() {
    let e = Pyramid::<1>::from_base(Level {
        width: 3,
        height: 3,
        texels: vec![[0.0]; 8],
    })
    .unwrap_err();
    assert!(e.to_string().contains("pyramid base level"), "{e}");
}

/// A synthetic light frame over [0, w]×[0, h] texels of size 1 m.
fn frame(w: usize, h: usize) -> LightFrame {
    let mut f = LightFrame::fit(&[Vec3::splat(-1.0), Vec3::splat(1.0)], Vec3::Z, w, h).unwrap();
    f.texel = 1.0;
    f.inv_extent_x = 1.0 / w as f32;
    f.inv_extent_y = 1.0 / h as f32;
    f
}

fn texel(a: f32, z_min: f32, z_max: f32, n: Vec3) -> Texel {
    [
        a * z_min,
        a * z_max,
        a * 2.0,
        a,
        a * n.x,
        a * n.y,
        a * n.z,
        a,
    ]
}

#[test]
fn constant_depth_square_keeps_its_depth_at_every_level() {
    let (w, h) = (64usize, 64usize);
    let z0 = 1234.567f32;
    let z1 = 1500.25f32;
    let mut tx = vec![[0.0f32; 8]; w * h];
    for j in 20..36 {
        for i in 9..30 {
            tx[j * w + i] = texel(1.0, z0, z1, Vec3::new(0.0, 0.0, -1.0));
        }
    }
    let maps = LightMaps::from_level0(frame(w, h), tx, vec![]).unwrap();
    let levels = maps.pyramid().len();
    // Relative budget: ≤ 10 roundings per level (9 adds + 1 multiply) on both
    // A·Z and A, plus 3 lerps and the division.
    let budget = (20.0 * levels as f64 + 16.0) * EPS;
    let mut rng = Rng::new(9);
    let mut covered = 0;
    for l in 0..levels {
        for t in &maps.pyramid().level(l).texels {
            let s = maps.resolve(t);
            if s.covered() {
                assert!(
                    ((s.z_min - z0) as f64).abs() <= budget * z0 as f64,
                    "level {l}: {}",
                    s.z_min
                );
                assert!(((s.z_max - z1) as f64).abs() <= budget * z1 as f64);
            } else {
                assert_eq!((s.z_min, s.z_max), (0.0, 0.0));
            }
        }
    }
    for _ in 0..20_000 {
        let uv = Vec2::new(rng.f32() * 1.2 - 0.1, rng.f32() * 1.2 - 0.1);
        let lambda = rng.f32() * (levels as f32 + 1.0) - 0.5;
        let s = maps.sample_uv(uv, lambda);
        if s.covered() {
            covered += 1;
            // Lerps of premultiplied values cancel where coverage is small:
            // the relative error of (A·Z)/A grows like ε/A near the silhouette.
            let b = budget / s.coverage as f64;
            assert!(
                ((s.z_min - z0) as f64).abs() <= b * z0 as f64,
                "{uv} λ {lambda} A {}: {}",
                s.coverage,
                s.z_min
            );
            assert!(((s.thickness() - (z1 - z0)) as f64).abs() <= 2.0 * b * z1 as f64);
            assert!((s.normal - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6);
        }
    }
    assert!(covered > 5000, "the test must sample the square: {covered}");
}

#[test]
fn infinite_plane_is_exact_at_every_level() {
    // z = a + b·x + c·y in level-0 texel units, full coverage, 2^k sizes.
    let (w, h) = (128usize, 64usize);
    let plane = |x: f64, y: f64| 800.0 + 1.25 * x - 0.75 * y;
    let mut tx = vec![[0.0f32; 8]; w * h];
    for j in 0..h {
        for i in 0..w {
            let z = plane(i as f64 + 0.5, j as f64 + 0.5) as f32;
            tx[j * w + i] = texel(1.0, z, z + 10.0, Vec3::new(0.6, 0.0, -0.8));
        }
    }
    let maps = LightMaps::from_level0(frame(w, h), tx, vec![]).unwrap();
    let levels = maps.pyramid().len();
    let zmax = 1000.0;
    for l in 0..levels {
        let lv = maps.pyramid().level(l);
        let s = (1usize << l) as f64;
        let (sx, sy) = (w as f64 / lv.width as f64, h as f64 / lv.height as f64);
        for j in 0..lv.height {
            for i in 0..lv.width {
                let z = maps.resolve(lv.at(i, j)).z_min as f64;
                let want = plane((i as f64 + 0.5) * sx, (j as f64 + 0.5) * sy);
                assert!(
                    (z - want).abs() <= 16.0 * (l as f64 + 1.0) * EPS * zmax,
                    "level {l} ({s}): {z} vs {want}"
                );
            }
        }
    }
    // Trilinear samples away from the clamped border (half a texel of the
    // coarser level read) lie on the plane.
    let mut rng = Rng::new(10);
    for _ in 0..20_000 {
        let lambda = rng.f32() * 4.0; // levels up to 16×8
        let margin = 0.5 * (1 << (lambda.floor() as usize + 1)) as f32;
        let x = margin + rng.f32() * (w as f32 - 2.0 * margin);
        let y = margin + rng.f32() * (h as f32 - 2.0 * margin);
        let uv = Vec2::new(x / w as f32, y / h as f32);
        let s = maps.sample_uv(uv, lambda);
        let want = plane(uv.x as f64 * w as f64, uv.y as f64 * h as f64);
        assert!(
            ((s.z_min as f64) - want).abs() <= 400.0 * EPS * zmax,
            "{uv} λ {lambda}: {} vs {want}",
            s.z_min
        );
        assert!((s.normal - Vec3::new(0.6, 0.0, -0.8)).length() < 1e-6);
    }
}

#[test]
fn filtered_depths_are_convex_combinations_of_covered_texels() {
    // Random silhouettes: premultiplied alpha must never pull a depth
    // outside [min, max] of the covered depths (toward the empty value 0).
    let mut rng = Rng::new(12);
    let (w, h) = (48usize, 40usize);
    let mut tx = vec![[0.0f32; 8]; w * h];
    for t in tx.iter_mut() {
        if rng.f64() < 0.3 {
            let z = 500.0 + rng.f32() * 100.0;
            *t = texel(1.0, z, z + 50.0, Vec3::new(0.0, 0.0, -1.0));
        }
    }
    let maps = LightMaps::from_level0(frame(w, h), tx, vec![]).unwrap();
    for _ in 0..20_000 {
        let uv = Vec2::new(rng.f32(), rng.f32());
        let s = maps.sample_uv(uv, rng.f32() * 6.0);
        if s.covered() {
            assert!((499.99..=600.01).contains(&s.z_min), "{}", s.z_min);
        }
    }
}

#[test]
fn normals_are_unit_at_every_scale_and_cancelling_normals_fall_back_to_the_sun() {
    let mut rng = Rng::new(13);
    let (w, h) = (40usize, 24usize);
    let mut tx = vec![[0.0f32; 8]; w * h];
    for t in tx.iter_mut() {
        if rng.f64() < 0.7 {
            // Random outward normals facing the sun (−z propagation: n.z < 0).
            let n = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, -rng.f32() - 0.01).normalize();
            *t = texel(1.0, 100.0, 200.0, n);
        }
    }
    let maps = LightMaps::from_level0(frame(w, h), tx, vec![]).unwrap();
    let mut seen = 0;
    for _ in 0..20_000 {
        let uv = Vec2::new(rng.f32() * 1.1 - 0.05, rng.f32() * 1.1 - 0.05);
        let s = maps.sample_uv(uv, rng.f32() * 7.0);
        assert!((s.normal.length() - 1.0).abs() < 1e-6, "{}", s.normal);
        if s.covered() {
            seen += 1;
            assert!(s.normal.z < 0.0);
        }
    }
    assert!(seen > 10_000);
    // Two opposite grazing normals average to zero: the sample is defined.
    let mut tx = vec![[0.0f32; 8]; 16];
    tx[5] = texel(1.0, 10.0, 20.0, Vec3::X);
    tx[6] = texel(1.0, 10.0, 20.0, -Vec3::X);
    let maps = LightMaps::from_level0(frame(4, 4), tx, vec![]).unwrap();
    let s = maps.sample_uv(Vec2::new(0.5, 1.5 / 4.0), 0.0);
    assert!(s.covered());
    assert_eq!(s.normal, maps.frame().to_sun);
    assert!(s.z_min == 10.0 && s.thickness() == 10.0);
}

#[test]
fn trilinear_matches_f64_rule() {
    let mut rng = Rng::new(14);
    let base: Level<2> = random_level(&mut rng, 32, 20);
    let p = Pyramid::from_base(base).unwrap();
    let m = max_abs(p.level(0));
    let tol = EPS * m * (40.0 + 8.0 * 32.0);
    for _ in 0..5000 {
        let uv = Vec2::new(rng.f32() * 1.2 - 0.1, rng.f32() * 1.2 - 0.1);
        let lambda = rng.f32() * 7.0 - 1.0;
        let got = trilinear(&p, uv, lambda);
        let lam = (lambda as f64).clamp(0.0, (p.len() - 1) as f64);
        let l0 = lam.floor() as usize;
        let l1 = (l0 + 1).min(p.len() - 1);
        let f = lam - l0 as f64;
        let a = bilinear64(p.level(l0), (uv.x as f64, uv.y as f64));
        let b = bilinear64(p.level(l1), (uv.x as f64, uv.y as f64));
        for c in 0..2 {
            let want = (1.0 - f) * a[c] + f * b[c];
            assert!(
                (got[c] as f64 - want).abs() <= tol,
                "{uv} λ {lambda}: {} vs {want}",
                got[c]
            );
        }
    }
    // Level 0 and the last level are reached exactly at the clamps.
    let uv = Vec2::new(0.3, 0.6);
    assert_eq!(trilinear(&p, uv, -3.0), bilinear(p.level(0), uv));
    assert_eq!(trilinear(&p, uv, 99.0), bilinear(p.level(p.len() - 1), uv));
    assert_eq!(trilinear(&p, uv, f32::NAN), bilinear(p.level(0), uv));
    let _ = channel::COUNT;
}
