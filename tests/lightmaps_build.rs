//! Light-map build over analytic casters: the sphere against its closed
//! forms, the tilted slab for d and t (along the light and along the slab
//! normal), two spheres for the non-convex bias, the Hypertexture march,
//! determinism across thread counts, and input errors.

use cloudref::lightmaps::analytic::{OrientedBox, Sphere};
use cloudref::lightmaps::frame::orthonormal_basis;
use cloudref::lightmaps::{
    along_light_to_normal, box_corners, channel, mu_light, normal_to_along_light, Hypertexture,
    LightFrame, LightMapSettings, LightMaps,
};
use cloudref::rng::Rng;
use glam::{DVec3, Vec3};

fn sun() -> Vec3 {
    Vec3::new(0.3, -0.2, 0.9).normalize()
}

fn sphere() -> Sphere {
    Sphere {
        center: Vec3::new(10.0, -20.0, 1500.0),
        radius: 400.0,
    }
}

fn build_sphere(w: usize, h: usize) -> LightMaps {
    let s = sphere();
    LightMaps::build(
        &s,
        &s.enclosing_points(sun()),
        sun(),
        &LightMapSettings {
            width: w,
            height: h,
        },
        None,
    )
    .unwrap()
}

/// A random point on the sphere whose outward normal has cosine `mu` with
/// `dir_ref` in `[mu_lo, 1]`.
fn point_on_sphere(rng: &mut Rng, s: &Sphere, dir_ref: Vec3, mu_lo: f64) -> (Vec3, Vec3) {
    let (x, y) = orthonormal_basis(dir_ref);
    let mu = mu_lo + (1.0 - mu_lo) * rng.f64();
    let phi = std::f64::consts::TAU * rng.f64();
    let st = (1.0 - mu * mu).sqrt();
    let n = (x.as_dvec3() * (st * phi.cos())
        + y.as_dvec3() * (st * phi.sin())
        + dir_ref.as_dvec3() * mu)
        .normalize();
    let p = s.center.as_dvec3() + n * s.radius as f64;
    (p.as_vec3(), n.as_vec3())
}

#[test]
fn sphere_level0_matches_the_analytic_surface_within_the_texel_bound() {
    let s = sphere();
    let maps = build_sphere(160, 120);
    let f = *maps.frame();
    let texel = f.texel as f64;
    let r = s.radius as f64;
    let mut rng = Rng::new(1);
    let mut worst_frac = 0.0f64;
    for k in 0..4000 {
        // Lit side (normal toward the sun) for Zmin and N, far side for Zmax.
        let lit = k % 2 == 0;
        let refd = if lit { f.to_sun } else { -f.to_sun };
        let (p, n) = point_on_sphere(&mut rng, &s, refd, 0.3);
        let mu = n.dot(refd) as f64;
        let smp = maps.surface(p, 0.0);
        assert!(
            smp.covered() && smp.coverage == 1.0,
            "inside the disk: {smp:?}"
        );
        let z = f.to_light(p).z as f64;
        let got = if lit { smp.z_min } else { smp.z_max } as f64;
        // Bilinear error of z = −√(R² − r²): ≤ h²/8 · |∇²z| ≲ h² / (R μ³),
        // plus f32 rounding of depths ~2 km.
        let bound = texel * texel / (r * mu.powi(3)) + 2e-3;
        assert!(
            (got - z).abs() <= bound,
            "μ {mu}: {got} vs {z} (bound {bound})"
        );
        if mu >= 0.5 {
            assert!((got - z).abs() <= texel);
        }
        worst_frac = worst_frac.max((got - z).abs() / bound);
        if lit {
            let err = (smp.normal - n).length() as f64;
            assert!(
                err <= texel / (r * mu) + 1e-5,
                "normal {} vs {n}",
                smp.normal
            );
            assert!((smp.normal.length() - 1.0).abs() < 1e-6);
        }
    }
    assert!(
        worst_frac > 0.01,
        "the bound must be meaningful: {worst_frac}"
    );
    // Coverage: 1 well inside the disk, 0 well outside, nothing else.
    let centre = f.to_light(s.center);
    for k in 0..2000 {
        let a = std::f32::consts::TAU * k as f32 / 2000.0;
        for (rad, want) in [
            (s.radius - 1.5 * f.texel, 1.0),
            (s.radius + 1.5 * f.texel, 0.0),
        ] {
            let l = centre + Vec3::new(a.cos() * rad, a.sin() * rad, 0.0);
            let smp = maps.sample_uv(f.uv(l), 0.0);
            assert_eq!(smp.coverage, want, "radius {rad}");
        }
    }
    // Exact texel values at texel centres.
    let lv = maps.pyramid().level(0);
    for (j, i) in [(60usize, 80usize), (30, 70), (90, 100)] {
        let o = f.texel_ray_origin(i, j).as_dvec3() - s.center.as_dvec3();
        let d = f.z_axis.as_dvec3();
        let b = o.dot(d);
        let disc = b * b - (o.dot(o) - r * r);
        assert!(disc > 0.0);
        let t = lv.at(i, j);
        assert_eq!(t[channel::AZ_MIN], (-b - disc.sqrt()) as f32);
        assert_eq!(t[channel::AZ_MAX], (-b + disc.sqrt()) as f32);
        assert_eq!(maps.crossings()[j * 160 + i], 2);
    }
}

#[test]
fn sphere_coarsest_level_is_the_disk_mean() {
    // Power-of-two map: the 1×1 level is the exact mean of all texels.
    let s = sphere();
    let maps = build_sphere(128, 128);
    let f = *maps.frame();
    let top = maps.pyramid().level(maps.pyramid().len() - 1);
    assert_eq!((top.width, top.height), (1, 1));
    let smp = maps.resolve(top.at(0, 0));
    let texel = f.texel as f64;
    let r = s.radius as f64;
    let area = std::f64::consts::PI * r * r / (128.0 * 128.0 * texel * texel);
    assert!((smp.coverage as f64 - area).abs() < 2.0 * (2.0 * r / texel) / (128.0 * 128.0));
    // Mean of √(R² − r²) over a disk is 2R/3: mean entry z_c − 2R/3, exit z_c + 2R/3.
    let zc = f.to_light(s.center).z as f64;
    assert!(
        (smp.z_min as f64 - (zc - 2.0 * r / 3.0)).abs() < 0.5 * texel,
        "{}",
        smp.z_min
    );
    assert!((smp.z_max as f64 - (zc + 2.0 * r / 3.0)).abs() < 0.5 * texel);
    assert!((smp.thickness() as f64 - 4.0 * r / 3.0).abs() < texel);
    // Mean outward normal of the lit hemisphere points at the sun.
    assert!((smp.normal - f.to_sun).length() < 1e-3, "{}", smp.normal);
    // σ → ∞ reads that level.
    let far = maps.surface(s.center, f32::INFINITY);
    assert_eq!(far, smp);
    assert_eq!(maps.stats().non_convex, 0);
    assert_eq!(
        maps.stats().covered,
        maps.crossings().iter().filter(|&&c| c == 2).count()
    );
}

#[test]
fn build_is_bit_identical_across_thread_counts() {
    let s = [
        sphere(),
        Sphere {
            center: Vec3::new(300.0, 200.0, 2600.0),
            radius: 250.0,
        },
    ];
    let lo = Vec3::new(-390.0, -420.0, 1100.0);
    let hi = Vec3::new(550.0, 450.0, 2850.0);
    let density = |p: Vec3| ((p.x * 0.05).sin() + (p.y * 0.07).cos()) * 0.5 + 0.6;
    let ht = Hypertexture {
        density: &density,
        rho0: 0.5,
        step: 7.0,
        max_distance: 60.0,
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                LightMaps::build(
                    &s[..],
                    &box_corners(lo, hi),
                    sun(),
                    &LightMapSettings {
                        width: 97,
                        height: 83,
                    },
                    Some(&ht),
                )
                .unwrap()
            })
    };
    let a = run(1);
    let b = run(3);
    assert!(a.stats().covered > 1000 && a.stats().non_convex > 0 && a.stats().tenuous > 0);
    assert_eq!(a.crossings(), b.crossings());
    assert_eq!(a.stats(), b.stats());
    for l in 0..a.pyramid().len() {
        let (ta, tb) = (&a.pyramid().level(l).texels, &b.pyramid().level(l).texels);
        assert!(
            ta.iter()
                .zip(tb)
                .all(|(x, y)| x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits())),
            "level {l}"
        );
    }
}

#[test]
fn tilted_slab_gives_d_and_t_along_the_light_and_along_the_normal() {
    // A slab 200 m thick whose lit face is tilted 50° from the sun.
    let to_sun = sun();
    let (ex, ey) = orthonormal_basis(to_sun);
    let phi_l = 50f64.to_radians();
    let n_lit = (to_sun.as_dvec3() * phi_l.cos() + ex.as_dvec3() * phi_l.sin()).normalize();
    let a1 = n_lit.cross(ey.as_dvec3()).normalize();
    let a2 = n_lit.cross(a1);
    let thickness = 200.0f64;
    let slab = OrientedBox {
        center: Vec3::new(0.0, 0.0, 3000.0),
        axes: [a1.as_vec3(), a2.as_vec3(), n_lit.as_vec3()],
        half: Vec3::new(4000.0, 4000.0, (thickness / 2.0) as f32),
    };
    let maps = LightMaps::build(
        &slab,
        &slab.corners(),
        to_sun,
        &LightMapSettings {
            width: 128,
            height: 128,
        },
        None,
    )
    .unwrap();
    let f = *maps.frame();
    let mu = phi_l.cos();
    let mut rng = Rng::new(3);
    for _ in 0..500 {
        // Points inside the slab near its centre, at normal depth D.
        let dn = thickness * rng.f64();
        let lat = (a1 * (rng.f64() - 0.5) + a2 * (rng.f64() - 0.5)) * 1500.0;
        let p = (slab.center.as_dvec3() + lat + n_lit * (thickness / 2.0 - dn)).as_vec3();
        for sigma in [0.0f32, 4.0 * f.texel, 16.0 * f.texel] {
            let (d_l, smp) = maps.depth_below_surface(p, sigma).unwrap();
            assert!(
                (smp.normal.as_dvec3() - n_lit).length() < 1e-5,
                "{}",
                smp.normal
            );
            let mu_got = mu_light(smp.normal, f.to_sun) as f64;
            assert!((mu_got - mu).abs() < 1e-5);
            // Along the light: d_L = D / μ_L, t_L = T / μ_L.
            let tol = 2e-3 * 3000.0 / 1000.0 + 1e-3;
            assert!(
                (d_l as f64 - dn / mu).abs() < tol,
                "σ {sigma}: d_L {d_l} vs {}",
                dn / mu
            );
            assert!((smp.thickness() as f64 - thickness / mu).abs() < tol);
            // Along the normal, both ways.
            let d_n = along_light_to_normal(d_l, mu_got as f32) as f64;
            let t_n = along_light_to_normal(smp.thickness(), mu_got as f32) as f64;
            assert!(
                (d_n - dn).abs() < tol && (t_n - thickness).abs() < tol,
                "{d_n} {t_n}"
            );
            let back = normal_to_along_light(dn as f32, mu_got as f32) as f64;
            assert!((back - d_l as f64).abs() < tol);
            // The general tangent-slab formula through the surface point c′.
            let c = maps.surface_point(p, &smp);
            let d_dot = (c - p).dot(smp.normal) as f64;
            assert!((d_dot - dn).abs() < 0.01, "{d_dot} vs {dn}");
            // The same through TangentSlab, also from a collector c whose
            // light ray is not p's (the slab is a plane: same depth).
            let ts = maps.tangent_slab(p, sigma).unwrap();
            assert!(
                (ts.depth(p) as f64 - dn).abs() < 0.01
                    && (ts.thickness as f64 - thickness).abs() < tol
            );
            assert!((ts.mu_l as f64 - mu).abs() < 1e-5);
            let other = maps
                .tangent_slab(p + (a1 * 300.0).as_vec3(), sigma)
                .unwrap();
            assert!(
                (other.depth(p) as f64 - dn).abs() < 0.02,
                "{} vs {dn}",
                other.depth(p)
            );
        }
    }
    // No cloud on the light ray: no slab.
    assert!(maps
        .tangent_slab(slab.center + (a1 * 20_000.0).as_vec3(), 0.0)
        .is_none());
    // Grazing and back-lit normals stay finite.
    assert_eq!(along_light_to_normal(10.0, -0.5), 0.0);
    assert!(normal_to_along_light(10.0, 0.0).is_finite());
    assert!(normal_to_along_light(10.0, f32::NAN).is_finite());
}

#[test]
fn two_spheres_along_the_light_expose_the_non_convex_bias() {
    let to_sun = sun();
    let a = Sphere {
        center: Vec3::new(0.0, 0.0, 2000.0),
        radius: 300.0,
    };
    let gap_centres = 1000.0f32;
    let b = Sphere {
        center: a.center - to_sun * gap_centres,
        radius: 300.0,
    };
    let lo = a.bounds().0.min(b.bounds().0);
    let hi = a.bounds().1.max(b.bounds().1);
    let maps = LightMaps::build(
        &[a, b][..],
        &box_corners(lo, hi),
        to_sun,
        &LightMapSettings {
            width: 96,
            height: 96,
        },
        None,
    )
    .unwrap();
    let f = *maps.frame();
    let st = maps.stats();
    let fours = maps.crossings().iter().filter(|&&c| c == 4).count();
    assert_eq!(st.non_convex, fours);
    // Both disks coincide from the sun: every covered texel crosses 4 times.
    assert!(
        fours as f64 > 0.9 * st.covered as f64,
        "{fours} of {}",
        st.covered
    );
    // At B's centre: l(x) counts the 400 m of empty space between the
    // spheres as matter (figure 12a) — the documented bias.
    let l = maps.sun_distance(b.center) as f64;
    let want = (gap_centres + 0.0) as f64 + a.radius as f64; // from A's entry
    assert!((l - want).abs() < 0.5, "{l} vs {want}");
    let smp = maps.surface(b.center, 0.0);
    assert!((smp.crossings - 4.0).abs() < 1e-6);
    assert!((smp.thickness() as f64 - (gap_centres as f64 + 600.0)).abs() < 0.5);
    let z_b = f.to_light(b.center).z;
    assert!((smp.z_max - (z_b + 300.0)).abs() < 0.5);
}

#[test]
fn hypertexture_march_finds_the_iso_surface() {
    let s = sphere();
    let band = 50.0f32;
    // ρ falls linearly from 1 at R − band to 0 at R: iso ρ0 = 0.5 at R − 25.
    let c = s.center;
    let density = move |p: Vec3| ((s.radius - (p - c).length()) / band).clamp(0.0, 1.0);
    let ht = Hypertexture {
        density: &density,
        rho0: 0.5,
        step: 5.0,
        max_distance: 2000.0,
    };
    let (lo, hi) = s.bounds();
    let maps = LightMaps::build(
        &s,
        &box_corners(lo, hi),
        sun(),
        &LightMapSettings {
            width: 96,
            height: 96,
        },
        Some(&ht),
    )
    .unwrap();
    let f = *maps.frame();
    let inner = s.radius as f64 - 25.0;
    let lv = maps.pyramid().level(0);
    let mut checked = 0;
    let mut thin = 0;
    for j in 0..96 {
        for i in 0..96 {
            let o = f.texel_ray_origin(i, j).as_dvec3() - c.as_dvec3();
            let d = f.z_axis.as_dvec3();
            let b = o.dot(d);
            let disc_in = b * b - (o.dot(o) - inner * inner);
            let disc_out = b * b - (o.dot(o) - (s.radius as f64).powi(2));
            let t = lv.at(i, j);
            if disc_in > (0.3 * inner).powi(2) {
                // μ ≥ 0.3 on the iso-sphere: secant error ≪ step.
                let want = -b - disc_in.sqrt();
                assert!(
                    (t[channel::AZ_MIN] as f64 - want).abs() < 0.3,
                    "{} vs {want}",
                    t[channel::AZ_MIN]
                );
                assert_eq!(
                    t[channel::AZ_MAX],
                    (-b + disc_out.sqrt()) as f32,
                    "Zmax stays the mesh exit"
                );
                // N is the mesh normal at the entry (the paper modulates Zmin only).
                let p_entry = o + d * (-b - disc_out.sqrt());
                let n = Vec3::new(t[channel::AN_X], t[channel::AN_Y], t[channel::AN_Z]);
                assert!((n.as_dvec3() - p_entry / s.radius as f64).length() < 1e-5);
                checked += 1;
            } else if disc_in < -(2.0 * f.texel as f64).powi(2) && disc_out > 0.0 {
                // Misses the iso-sphere but crosses the mesh: left empty.
                assert_eq!(t[channel::A], 0.0);
                thin += 1;
            }
        }
    }
    assert!(checked > 2000 && thin > 50, "{checked} {thin}");
    assert!(maps.stats().tenuous >= thin);
    // A band of zero density with a dense core deeper than max_distance:
    // Zmin = entry + max_distance (the core rule).
    let core = move |p: Vec3| {
        if (p - c).length() < s.radius - 100.0 {
            1.0
        } else {
            0.0
        }
    };
    let ht = Hypertexture {
        density: &core,
        rho0: 0.5,
        step: 3.0,
        max_distance: 30.0,
    };
    let maps = LightMaps::build(
        &s,
        &s.enclosing_points(sun()),
        sun(),
        &LightMapSettings {
            width: 32,
            height: 32,
        },
        Some(&ht),
    )
    .unwrap();
    let plain = build_sphere(32, 32);
    let (a, b) = (maps.pyramid().level(0), plain.pyramid().level(0));
    let mut n = 0;
    for k in 0..a.texels.len() {
        if b.texels[k][channel::A] > 0.0
            && b.texels[k][channel::AZ_MAX] - b.texels[k][channel::AZ_MIN] > 30.0
        {
            assert_eq!(
                a.texels[k][channel::AZ_MIN],
                b.texels[k][channel::AZ_MIN] + 30.0
            );
            n += 1;
        }
    }
    assert!(n > 300);
}

#[test]
fn frame_is_orthonormal_right_handed_and_round_trips() {
    let mut rng = Rng::new(4);
    let mut dirs: Vec<Vec3> = vec![
        Vec3::Z,
        -Vec3::Z,
        Vec3::X,
        -Vec3::Y,
        Vec3::new(1e-8, 0.0, -1.0),
    ];
    for _ in 0..200 {
        dirs.push(Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5));
    }
    let lo = Vec3::new(-500.0, 100.0, 800.0);
    let hi = Vec3::new(700.0, 900.0, 1400.0);
    for d in dirs {
        let f = LightFrame::fit(&box_corners(lo, hi), d, 200, 150).unwrap();
        let (x, y, z) = (f.x_axis, f.y_axis, f.z_axis);
        for (u, v) in [(x, y), (y, z), (x, z)] {
            assert!(u.dot(v).abs() < 1e-6);
        }
        for u in [x, y, z] {
            assert!((u.length() - 1.0).abs() < 1e-6);
        }
        assert!((x.cross(y) - z).length() < 1e-6, "right-handed");
        assert!(
            (z + d.normalize()).length() < 1e-6,
            "z is the propagation direction"
        );
        // Every corner lies inside the map with one empty texel around it,
        // and at depth ≥ one texel.
        let mut zmin = f32::INFINITY;
        for k in 0..8 {
            let c = Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            let l = f.to_light(c);
            let uv = f.uv(l);
            let tol = 1e-4;
            assert!(
                uv.x >= 1.0 / 200.0 - tol && uv.x <= 199.0 / 200.0 + tol,
                "{uv}"
            );
            assert!(
                uv.y >= 1.0 / 150.0 - tol && uv.y <= 149.0 / 150.0 + tol,
                "{uv}"
            );
            zmin = zmin.min(l.z);
            let back = f.to_world(l);
            assert!((back - c).length() < 1e-3, "{back} vs {c}");
        }
        assert!(
            (zmin - f.texel).abs() < 1e-3 * f.texel.max(1.0),
            "{zmin} vs {}",
            f.texel
        );
        // Texel ray origins sit at texel centres on the near plane.
        let l = f.to_light(f.texel_ray_origin(7, 3));
        assert!(
            (l.x / f.texel - 7.5).abs() < 1e-3
                && (l.y / f.texel - 3.5).abs() < 1e-3
                && l.z.abs() < 1e-3
        );
    }
    let _ = DVec3::ZERO;
}

#[test]
fn bad_inputs_are_errors_that_name_the_field() {
    let s = sphere();
    let (lo, hi) = s.bounds();
    let e = |r: cloudref::Result<LightMaps>| r.unwrap_err().to_string();
    let set = LightMapSettings::default();
    assert!(e(LightMaps::build(
        &s,
        &box_corners(lo, hi),
        Vec3::ZERO,
        &set,
        None
    ))
    .contains("sun direction"));
    assert!(e(LightMaps::build(
        &s,
        &box_corners(lo, hi),
        Vec3::new(f32::NAN, 0.0, 1.0),
        &set,
        None
    ))
    .contains("sun direction"));
    assert!(e(LightMaps::build(&s, &[], sun(), &set, None)).contains("cloud bounds"));
    assert!(e(LightMaps::build(&s, &[lo, Vec3::NAN], sun(), &set, None)).contains("cloud bounds"));
    assert!(e(LightMaps::build(&s, &[lo, lo], sun(), &set, None)).contains("cloud bounds"));
    assert!(e(LightMaps::build(
        &s,
        &box_corners(lo, hi),
        sun(),
        &LightMapSettings {
            width: 3,
            height: 512
        },
        None
    ))
    .contains("light map width"));
    assert!(e(LightMaps::build(
        &s,
        &box_corners(lo, hi),
        sun(),
        &LightMapSettings {
            width: 64,
            height: 100_000
        },
        None
    ))
    .contains("light map height"));
    let zero = |_: Vec3| 0.0f32;
    for (step, maxd, rho0, field) in [
        (0.0, 10.0, 0.5, "hypertexture.step"),
        (f32::NAN, 10.0, 0.5, "hypertexture.step"),
        (1.0, -1.0, 0.5, "hypertexture.max_distance"),
        (1.0, 10.0, f32::INFINITY, "hypertexture.rho0"),
        (1e-6, 1e3, 0.5, "hypertexture.step"),
    ] {
        let ht = Hypertexture {
            density: &zero,
            rho0,
            step,
            max_distance: maxd,
        };
        assert!(
            e(LightMaps::build(
                &s,
                &box_corners(lo, hi),
                sun(),
                &set,
                Some(&ht)
            ))
            .contains(field),
            "{field}"
        );
    }
    let f = LightFrame::fit(&box_corners(lo, hi), sun(), 8, 8).unwrap();
    assert!(LightMaps::from_level0(f, vec![[0.0; 8]; 63], vec![]).is_err());
    assert!(LightMaps::from_level0(f, vec![[0.0; 8]; 64], vec![0; 5]).is_err());
}

/// A sphere whose caster reports inward normals of length 3, in reverse order.
struct Inward(Sphere);

impl cloudref::lightmaps::LightCaster for Inward {
    fn cast(&self, origin: Vec3, dir: Vec3, out: &mut cloudref::lightmaps::CastResult) {
        self.0.cast(origin, dir, out);
        out.crossings.reverse();
        for c in &mut out.crossings {
            c.normal *= -3.0;
        }
    }
}

#[test]
fn normals_are_oriented_toward_the_sun_normalised_and_crossings_sorted() {
    let s = sphere();
    let set = LightMapSettings {
        width: 40,
        height: 40,
    };
    let a = LightMaps::build(&Inward(s), &s.enclosing_points(sun()), sun(), &set, None).unwrap();
    let b = build_sphere(40, 40);
    let (la, lb) = (a.pyramid().level(0), b.pyramid().level(0));
    for (ta, tb) in la.texels.iter().zip(&lb.texels) {
        assert!(
            ta[..4] == tb[..4],
            "depths, crossings and coverage are equal"
        );
        for c in 4..8 {
            assert!(
                (ta[c] - tb[c]).abs() < 1e-6,
                "normals agree after orientation"
            );
        }
    }
    assert!(b.stats().covered > 400, "{}", b.stats().covered);
}

#[test]
fn debug_images_show_coverage_depth_and_non_convex_texels() {
    use cloudref::lightmaps::debug::{debug_rgb, write_debug_png, DebugMap};
    let to_sun = sun();
    let a = Sphere {
        center: Vec3::new(0.0, 0.0, 2000.0),
        radius: 300.0,
    };
    let b = Sphere {
        center: a.center - to_sun * 1000.0 + Vec3::new(150.0, 0.0, 0.0),
        radius: 300.0,
    };
    let lo = a.bounds().0.min(b.bounds().0);
    let hi = a.bounds().1.max(b.bounds().1);
    let maps = LightMaps::build(
        &[a, b][..],
        &box_corners(lo, hi),
        to_sun,
        &LightMapSettings {
            width: 48,
            height: 40,
        },
        None,
    )
    .unwrap();
    let (w, h, rgb) = debug_rgb(&maps, DebugMap::Crossings, 0);
    assert_eq!((w, h, rgb.len()), (48, 40, 48 * 40 * 3));
    let px = |k: usize| [rgb[3 * k], rgb[3 * k + 1], rgb[3 * k + 2]];
    let count = |c: [u8; 3]| (0..w * h).filter(|&k| px(k) == c).count();
    // Image row 0 is map row h − 1: orange pixels are exactly the 4-crossing texels.
    let fours = maps.crossings().iter().filter(|&&n| n == 4).count();
    assert!(fours > 50);
    assert_eq!(count([255, 140, 0]), fours);
    assert_eq!(
        count([0, 0, 64]),
        maps.crossings().iter().filter(|&&n| n == 0).count()
    );
    let flipped = |i: usize, j: usize| px((h - 1 - j) * w + i);
    let k4 = maps.crossings().iter().position(|&n| n == 4).unwrap();
    assert_eq!(flipped(k4 % w, k4 / w), [255, 140, 0]);
    // Zmin: nearer is darker; coverage is white where covered.
    let (_, _, z) = debug_rgb(&maps, DebugMap::ZMin, 0);
    assert!(z.chunks(3).any(|p| p == [0, 0, 0]) && z.chunks(3).any(|p| p[0] > 200 && p[0] == p[2]));
    let dir = std::env::temp_dir().join(format!("cloudref_lightmaps_debug_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for m in DebugMap::ALL {
        let path = dir.join(format!("{}.png", m.name()));
        write_debug_png(&maps, m, 1, &path).unwrap();
        let img = image::open(&path).unwrap();
        assert_eq!(
            (img.width(), img.height()),
            (24, 20),
            "level 1 is half size"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn light_maps_are_shareable_across_render_threads() {
    fn shareable<T: Send + Sync>(_: &T) {}
    let maps = build_sphere(16, 16);
    shareable(&maps);
    // Concurrent queries give the single-threaded answers.
    let pts: Vec<Vec3> = (0..256)
        .map(|k| {
            sphere().center
                + Vec3::new(
                    (k % 16) as f32 * 40.0 - 300.0,
                    (k / 16) as f32 * 40.0 - 300.0,
                    0.0,
                )
        })
        .collect();
    let serial: Vec<_> = pts.iter().map(|&p| maps.surface(p, 50.0)).collect();
    use rayon::prelude::*;
    let parallel: Vec<_> = pts.par_iter().map(|&p| maps.surface(p, 50.0)).collect();
    assert_eq!(serial, parallel);
    assert!(serial.iter().any(|s| s.covered()));
}
