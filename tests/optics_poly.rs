//! Polydisperse cloud optics: normalisation, published cloud C.1 moments,
//! cloudbow and glory, convergence of the r-integration, truncation, sampler.

use cloudref::optics::tabulated::theta_to_mu;
use cloudref::optics::*;
use cloudref::rng::Rng;
use std::f64::consts::PI;
use std::sync::OnceLock;

/// The default cloud (r_e = 6 µm, γ = 2, N0 = 4e8) at 650/550/450 nm, truncated at 5°.
fn rgb() -> &'static Vec<PolyOptics> {
    static T: OnceLock<Vec<PolyOptics>> = OnceLock::new();
    T.get_or_init(|| {
        [650.0, 550.0, 450.0]
            .iter()
            .map(|&wl| water_cloud(&Dsd::default(), wl, 5.0, &Settings::default()).unwrap())
            .collect()
    })
}

fn c1() -> &'static TabulatedPhase {
    static T: OnceLock<TabulatedPhase> = OnceLock::new();
    T.get_or_init(|| cloud_c1_phase_0p7um().unwrap())
}

/// 2π ∫ p(cos θ) sin θ dθ by composite Simpson in θ, independent of the table's own sums.
fn integral_over_sphere(p: &dyn PhaseFunction) -> f64 {
    let n = 400_000;
    let h = PI / n as f64;
    let mut s = 0.0;
    for i in 0..=n {
        let t = i as f64 * h;
        let w = if i == 0 || i == n {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        s += w * p.eval(theta_to_mu(t)) * t.sin();
    }
    2.0 * PI * s * h / 3.0
}

#[test]
fn every_table_is_normalised() {
    let mut tables: Vec<&TabulatedPhase> = vec![c1()];
    for o in rgb() {
        tables.push(&o.phase);
        tables.push(&o.phase_full);
        // the Mie intensities themselves integrate to 1 on the angular grid to 1e-4:
        // the grid resolves the forward peak.
        assert!(
            (o.grid_integral - 1.0).abs() < 1e-4,
            "{}: {}",
            o.wavelength_nm,
            o.grid_integral
        );
    }
    for t in tables {
        let i = integral_over_sphere(t);
        assert!((i - 1.0).abs() < 1e-6, "∫ p dΩ = {i}");
        assert!((t.legendre_moments(0)[0] - 1.0).abs() < 1e-12);
    }
}

#[test]
fn garcia_siewert_cloud_c1_legendre_moments() {
    // (2l+1)χ_l of Deirmendjian's cloud C.1, λ = 0.7 µm, m = 1.33: Garcia & Siewert (1985),
    // as hard-coded in DISORT's disotest.f (GETMOM) — docs/references.md §2.
    let published = [
        2.544, 3.883, 4.568, 5.235, 5.887, 6.457, 7.177, 7.859, 8.494, 9.286, 9.856, 10.615,
        11.229, 11.851, 12.503, 13.058, 13.626, 14.209, 14.660, 15.231,
    ];
    let m = c1().legendre_moments(20);
    for (l, want) in published.iter().enumerate().map(|(i, w)| (i + 1, w)) {
        let got = (2 * l + 1) as f64 * m[l];
        println!(
            "l = {l:2}: (2l+1)χ_l = {got:.4}, published {want:.3}, difference {:+.4}",
            got - want
        );
        assert!(
            (got - want).abs() <= 0.002,
            "l = {l}: (2l+1)χ_l = {got:.4}, published {want}"
        );
    }
}

#[test]
fn cloudbow_and_glory_at_the_right_angles() {
    for o in rgb() {
        let p = &o.phase_full;
        let at = |deg: f64| p.eval_theta(deg.to_radians());
        // Cloudbow (fogbow): the maximum of p over 120–160° lies near the geometric
        // rainbow angle of water (138°), pushed outward for 6 µm drops (Airy theory).
        let (mut best, mut best_deg) = (0.0, 0.0);
        for i in 0..=400 {
            let d = 120.0 + 0.1 * i as f64;
            if at(d) > best {
                best = at(d);
                best_deg = d;
            }
        }
        assert!(
            (136.0..=150.0).contains(&best_deg),
            "{} nm: cloudbow at {best_deg}°",
            o.wavelength_nm
        );
        assert!(
            best > 3.0 * at(120.0) && best > 1.3 * at(160.0),
            "{} nm: weak cloudbow",
            o.wavelength_nm
        );
        // Glory: p rises towards exact backscatter and peaks at 180°.
        let back = at(180.0);
        for i in 0..1000 {
            let d = 170.0 + 0.01 * i as f64;
            assert!(at(d) <= back, "{} nm: p({d}°) > p(180°)", o.wavelength_nm);
        }
        assert!(back > 2.5 * at(165.0), "{} nm: no glory", o.wavelength_nm);
        // forward peak: orders of magnitude above the side lobe
        assert!(at(0.0) > 1e4 * at(90.0));
    }
}

#[test]
fn r_integration_converges_monotonically() {
    // RMS relative difference of p over the grid against a fine reference decreases
    // monotonically as the size-parameter step is halved (650 nm, default cloud).
    let run = |dx: f64| {
        water_cloud(
            &Dsd::default(),
            650.0,
            0.0,
            &Settings {
                dx,
                ..Settings::default()
            },
        )
        .unwrap()
    };
    let reference = run(0.025);
    let rv = reference.phase.values().to_vec();
    let mut last = f64::INFINITY;
    for dx in [0.8, 0.4, 0.2, 0.1] {
        let o = run(dx);
        let v = o.phase.values();
        assert_eq!(v.len(), rv.len());
        let rms = (v
            .iter()
            .zip(&rv)
            .map(|(a, b)| ((a - b) / b).powi(2))
            .sum::<f64>()
            / v.len() as f64)
            .sqrt();
        println!(
            "dx = {dx}: {} radii, rms relative difference to dx = 0.025: {rms:.3e}",
            o.n_radii
        );
        assert!(
            rms < last,
            "dx = {dx}: rms {rms} did not decrease (previous {last})"
        );
        last = rms;
    }
    assert!(last < 0.01, "dx = 0.1: rms {last}");
}

#[test]
fn extinction_eq4_and_exact_mie() {
    let d = Dsd::default();
    for o in rgb() {
        // eq. 4: κ = N0 π r_e² exactly
        assert!((o.extinction_eq4_per_m - 4e8 * PI * 36e-12).abs() < 1e-15);
        // exact: N0 ⟨Q_ext π r²⟩ with Q_ext ≈ 2 (+ edge corrections) for x ≈ 60
        let geometric = 1e-12 * d.n0_per_m3() * PI * d.moment_um(2.0);
        let q = o.extinction_mie_per_m / geometric;
        assert!(q > 2.0 && q < 2.2, "{} nm: ⟨Q_ext⟩ = {q}", o.wavelength_nm);
        // water at visible wavelengths barely absorbs
        assert!(o.scattering_mie_per_m <= o.extinction_mie_per_m && 1.0 - o.albedo < 1e-5);
        // g of the table agrees with the Mie-series g
        assert!((o.phase_full.asymmetry() - o.g_mie).abs() < 2e-4);
    }
}

#[test]
fn truncation_preserves_what_it_should() {
    for o in rgb() {
        let (full, tr, f) = (&o.phase_full, &o.phase, o.truncated_fraction);
        let tc = 5f64.to_radians();
        assert!(f > 0.2 && f < 0.6 && f < o.forward_fraction, "f = {f}");
        // shape outside the cone: exactly p/(1 − f)
        for deg in [5.0, 5.5, 10.0, 40.0, 90.0, 140.0, 180.0] {
            let th = f64::to_radians(deg);
            let want = full.eval_theta(th) / (1.0 - f);
            assert!((tr.eval_theta(th) - want).abs() <= 1e-9 * want, "{deg}°");
        }
        // flat top inside the cone, continuous at the edge
        assert!((tr.eval(1.0) - tr.eval_theta(tc)).abs() <= 1e-12 * tr.eval(1.0));
        // absorption coefficient κ(1 − ω) is preserved exactly ...
        let (k, w) = (
            o.extinction_mie_per_m,
            o.scattering_mie_per_m / o.extinction_mie_per_m,
        );
        let (k2, w2) = (o.extinction_per_m, o.albedo);
        assert!((k2 * (1.0 - w2) - k * (1.0 - w)).abs() <= 1e-9 * k * (1.0 - w));
        // ... and the diffusion (similarity) parameter κω(1 − g) within f(1 − cos θc)/(1 − g).
        let before = k * w * (1.0 - full.asymmetry());
        let after = k2 * w2 * (1.0 - tr.asymmetry());
        let bound = f * (1.0 - tc.cos()) / (1.0 - full.asymmetry());
        assert!(
            ((after - before) / before).abs() <= bound,
            "{after} vs {before}"
        );
    }
}

#[test]
fn sampler_matches_the_table_chi2() {
    let t = &rgb()[1].phase_full;
    // bin edges in θ (degrees), dense where the function varies
    let edges = [
        0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0, 20.0, 40.0, 60.0, 90.0, 120.0, 135.0, 140.0,
        145.0, 150.0, 170.0, 178.0, 180.0,
    ];
    // expected bin probabilities by Simpson integration of eval (not the sampler's CDF)
    let prob = |a: f64, b: f64| {
        let n = 20_000;
        let (ta, tb) = (a.to_radians(), b.to_radians());
        let h = (tb - ta) / n as f64;
        let mut s = 0.0;
        for i in 0..=n {
            let th = ta + i as f64 * h;
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            s += w * t.eval(theta_to_mu(th)) * th.sin();
        }
        2.0 * PI * s * h / 3.0
    };
    let n = 400_000u64;
    let mut counts = vec![0u64; edges.len() - 1];
    for i in 0..n {
        let mut r = Rng::for_item(42, &[i]);
        let th = t.sample_cos(r.f64()).clamp(-1.0, 1.0).acos().to_degrees();
        let b = edges
            .partition_point(|&e| e <= th)
            .clamp(1, edges.len() - 1)
            - 1;
        counts[b] += 1;
    }
    let mut chi2 = 0.0;
    for (b, &c) in counts.iter().enumerate() {
        let e = n as f64 * prob(edges[b], edges[b + 1]);
        assert!(e > 20.0, "bin {b} too small");
        chi2 += (c as f64 - e).powi(2) / e;
    }
    // 19 degrees of freedom: P(χ² > 43.82) = 0.001
    assert!(chi2 < 43.82, "χ² = {chi2}, counts {counts:?}");
    // pdf == value: the sampler's density is exactly 2π p (finite difference of the CDF)
    for mu in [-0.99, -0.5, 0.0, 0.7, 0.99, 0.99999] {
        let h = 1e-7;
        let d = (t.cdf(mu + h) - t.cdf(mu - h)) / (2.0 * h);
        assert!((d - 2.0 * PI * t.eval(mu)).abs() < 1e-4 * d, "μ = {mu}");
        let u = t.cdf(mu);
        assert!((t.sample_cos(u) - mu).abs() < 1e-9);
    }
}

#[test]
fn deterministic_for_any_thread_count() {
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                water_cloud(
                    &Dsd::cloud_c1(),
                    650.0,
                    0.0,
                    &Settings {
                        dx: 0.4,
                        ..Settings::default()
                    },
                )
                .unwrap()
            })
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a.phase.values(), b.phase.values());
    assert_eq!(
        a.extinction_mie_per_m.to_bits(),
        b.extinction_mie_per_m.to_bits()
    );
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let s = Settings::default();
    let bad = Dsd::ModifiedGamma {
        re_um: 0.0,
        gamma: 2.0,
        n0_per_m3: 4e8,
    };
    assert!(water_cloud(&bad, 550.0, 0.0, &s).is_err());
    assert!(polydisperse(&Dsd::default(), -1.0, Complex::new(1.33, 0.0), 0.0, &s).is_err());
    assert!(polydisperse(&Dsd::default(), 550.0, Complex::new(1.33, 0.1), 0.0, &s).is_err());
    assert!(polydisperse(&Dsd::default(), 550.0, Complex::new(1.33, 0.0), 120.0, &s).is_err());
    assert!(water_cloud(&Dsd::default(), 150.0, 0.0, &s).is_err());
}

#[test]
fn f32_rgb_lookup_matches_the_f64_tables() {
    use cloudref::optics::lut::{texel_theta, RgbPhaseLut, LUT_SIZE};
    let o = rgb();
    let lut = RgbPhaseLut::from_optics(o, true, LUT_SIZE).unwrap();
    assert_eq!(lut.wavelengths_nm, [650.0, 550.0, 450.0]);
    assert!(RgbPhaseLut::from_optics(&o[..2], true, LUT_SIZE).is_err());
    assert_eq!(lut.len(), 2048);
    // texel spacing: ≤ 0.015° at 1°, ≤ 0.2° at 180°
    let spacing = |i: usize| (texel_theta(i + 1, LUT_SIZE) - texel_theta(i, LUT_SIZE)).to_degrees();
    let i1 = (0..LUT_SIZE)
        .find(|&i| texel_theta(i, LUT_SIZE).to_degrees() > 1.0)
        .unwrap();
    assert!(spacing(i1) < 0.015 && spacing(LUT_SIZE - 2) < 0.2);
    // between 0.05° and 180° the f32 lookup is within 2 % of the f64 table, everywhere
    let mut worst: f64 = 0.0;
    for i in 0..20000 {
        let deg = 0.05 + (180.0 - 0.05) * i as f64 / 19999.0;
        let th = deg.to_radians();
        let v = lut.eval_theta(th as f32);
        for c in 0..3 {
            let w = o[c].phase_full.eval_theta(th);
            worst = worst.max(((v[c] as f64) - w).abs() / w);
        }
    }
    assert!(worst < 0.02, "worst relative error {worst}");
    // and ∫ p dΩ of the lookup is 1 to 1e-3
    let n = 200_000;
    let mut s = [0.0f64; 3];
    for i in 0..n {
        let th = PI * (i as f64 + 0.5) / n as f64;
        let v = lut.eval_theta(th as f32);
        for c in 0..3 {
            s[c] += v[c] as f64 * th.sin() * PI / n as f64 * 2.0 * PI;
        }
    }
    for c in s {
        assert!((c - 1.0).abs() < 1e-3, "{c}");
    }
}

#[test]
fn table_file_round_trip_of_the_rgb_cloud() {
    use cloudref::optics::table_file::PhaseTableFile;
    let t = PhaseTableFile::from_optics(rgb()).unwrap();
    let b = t.to_bytes();
    let back = PhaseTableFile::from_bytes(&b, std::path::Path::new("mem")).unwrap();
    assert_eq!(back, t);
    let tab = back.tabulated(1).unwrap();
    for deg in [0.0, 0.37, 5.0, 140.0, 180.0] {
        let th = f64::to_radians(deg);
        let want = rgb()[1].phase.eval_theta(th);
        assert!((tab.eval_theta(th) - want).abs() <= 1e-12 * want, "{deg}°");
    }
}

/// Thorough variant (about a minute): the default dx = 0.05 against dx = 0.0125 at all three
/// RGB wavelengths. Run with `cargo test --release --test suite -- --ignored optics_poly::`.
#[test]
#[ignore]
fn thorough_default_dx_is_converged_at_every_wavelength() {
    for wl in [650.0, 550.0, 450.0] {
        let run = |dx: f64| {
            water_cloud(
                &Dsd::default(),
                wl,
                0.0,
                &Settings {
                    dx,
                    ..Settings::default()
                },
            )
            .unwrap()
        };
        let (a, b) = (run(0.05), run(0.0125));
        let (va, vb) = (a.phase.values(), b.phase.values());
        let rms = (va
            .iter()
            .zip(vb)
            .map(|(x, y)| ((x - y) / y).powi(2))
            .sum::<f64>()
            / va.len() as f64)
            .sqrt();
        println!("{wl} nm: rms relative difference dx 0.05 vs 0.0125 = {rms:.3e}");
        assert!(rms < 3e-3, "{wl} nm: {rms}");
        assert!(
            (a.g - b.g).abs() < 2e-4
                && (a.extinction_mie_per_m / b.extinction_mie_per_m - 1.0).abs() < 2e-4
        );
    }
}
