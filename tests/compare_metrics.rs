//! `compare` on synthetic images with known differences: exact counts,
//! thresholds, percentiles, PSNR, ULPs, non-finite values, masks, and the
//! z-test's false-positive rate and power.

use cloudref::film::Layer;
use cloudref::rng::Rng;
use cloudref::validate::compare::{compare, CompareInputs, CompareOptions, FlipMode};

fn rgb(w: usize, h: usize, f: impl Fn(usize, usize, usize) -> f32) -> Layer {
    let mut l = Layer::new("", &["R", "G", "B"], w, h).unwrap();
    for c in 0..3 {
        for y in 0..h {
            for x in 0..w {
                l.set(x, y, c, f(x, y, c));
            }
        }
    }
    l
}

fn opts() -> CompareOptions {
    CompareOptions {
        flip: FlipMode::Off,
        ..CompareOptions::default()
    }
}

fn gauss(r: &mut Rng) -> f64 {
    // Box–Muller, one of the pair.
    let (u, v) = (r.f64_open0(), r.f64());
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

#[test]
fn known_differences_give_exact_counts_and_the_or_rule() {
    // B = 0.5 everywhere; A differs by 0.125 in R at 7 pixels, by 1/256 in
    // G at 3 other pixels (all exact in f32).
    let b = rgb(10, 10, |_, _, _| 0.5);
    let a = rgb(10, 10, |x, y, c| {
        let k = y * 10 + x;
        match (c, k) {
            (0, 0..=6) => 0.625,
            (1, 50..=52) => 0.5 + 1.0 / 256.0,
            _ => 0.5,
        }
    });
    let run = |o: CompareOptions| compare(&CompareInputs::new(&a, &b), &o).unwrap().report;

    let exact = run(opts());
    assert_eq!(exact.tolerance.failing_pixels, 10);
    assert!(!exact.pass);
    assert_eq!(exact.channels[0].failing, 7);
    assert_eq!(exact.channels[1].failing, 3);
    assert_eq!(exact.channels[2].failing, 0);

    let r = run(CompareOptions {
        abs: Some(0.01),
        ..opts()
    });
    assert_eq!(r.tolerance.failing_pixels, 7);
    // rel 0.01 · |b| = 0.005 > 1/256: G passes by rel, R fails both.
    let r = run(CompareOptions {
        rel: Some(0.01),
        ..opts()
    });
    assert_eq!(r.tolerance.failing_pixels, 7);
    // A pair fails only if it fails every tolerance given.
    let r = run(CompareOptions {
        abs: Some(0.2),
        rel: Some(0.001),
        ..opts()
    });
    assert_eq!(r.tolerance.failing_pixels, 0);
    assert!(r.pass);
    // Exactly at the tolerance passes (≤).
    let r = run(CompareOptions {
        abs: Some(0.125),
        ..opts()
    });
    assert_eq!(r.tolerance.failing_pixels, 0);
    // max_failing_pixels is inclusive.
    let r = run(CompareOptions {
        abs: Some(0.01),
        max_failing_pixels: 7,
        ..opts()
    });
    assert!(r.pass);
    let r = run(CompareOptions {
        abs: Some(0.01),
        max_failing_pixels: 6,
        ..opts()
    });
    assert!(
        !r.pass && r.reasons[0].contains("7 pixels"),
        "{:?}",
        r.reasons
    );

    // Statistics of R: 7 errors of 0.125 among 100.
    let s = exact.channels[0].abs.as_ref().unwrap();
    assert_eq!(s.max, 0.125);
    assert!((s.mean - 7.0 * 0.125 / 100.0).abs() < 1e-15);
    assert_eq!(s.at(95.0), Some(0.125)); // rank 95 of 100: the 7 largest are 94..100
    assert_eq!(s.at(50.0), Some(0.0));
    let rel = exact.channels[0].rel.as_ref().unwrap();
    assert_eq!(rel.max, 0.25);
}

#[test]
fn percentiles_are_nearest_rank_over_known_errors() {
    // |a − b| at pixel i is i/128 (exact), for i in 0..100.
    let b = Layer::from_planes("", &["Y"], 100, 1, vec![0.0; 100]).unwrap();
    let a = Layer::from_planes(
        "",
        &["Y"],
        100,
        1,
        (0..100).map(|i| i as f32 / 128.0).collect(),
    )
    .unwrap();
    let o = CompareOptions {
        percentiles: vec![0.0, 50.0, 95.0, 99.0, 99.5, 100.0],
        ..opts()
    };
    let r = compare(&CompareInputs::new(&a, &b), &o).unwrap().report;
    let s = r.channels[0].abs.as_ref().unwrap();
    let k = |i: u32| i as f64 / 128.0;
    assert_eq!(s.at(0.0), Some(k(0)));
    assert_eq!(s.at(50.0), Some(k(49)));
    assert_eq!(s.at(95.0), Some(k(94)));
    assert_eq!(s.at(99.0), Some(k(98)));
    assert_eq!(s.at(99.5), Some(k(99)));
    assert_eq!(s.at(100.0), Some(k(99)));
    assert_eq!(s.max, k(99));
    assert!((s.mean - 99.0 / 2.0 / 128.0).abs() < 1e-15);
    // rel error with b = 0 uses the floor: |a − b| / 1e-3.
    let rel = r.channels[0].rel.as_ref().unwrap();
    assert!((rel.max - k(99) / 1e-3).abs() < 1e-9);
}

#[test]
fn psnr_of_known_noise() {
    // Exact ±1/8 noise: MSE = 1/64, peak 1: PSNR = 10 log10(64) dB.
    let b = rgb(16, 16, |_, _, _| 0.5);
    let a = rgb(
        16,
        16,
        |x, y, _| if (x + y) % 2 == 0 { 0.625 } else { 0.375 },
    );
    let o = CompareOptions {
        psnr_peak: Some(1.0),
        ..opts()
    };
    let r = compare(&CompareInputs::new(&a, &b), &o).unwrap().report;
    for c in &r.channels {
        assert_eq!(c.mse, Some(1.0 / 64.0));
        assert!((c.psnr_db.unwrap() - 64f64.log10() * 10.0).abs() < 1e-12);
    }
    // Default peak: max |b| = 0.5 → 10 log10(0.25 · 64).
    let r = compare(&CompareInputs::new(&a, &b), &opts())
        .unwrap()
        .report;
    assert!((r.channels[0].psnr_db.unwrap() - 16f64.log10() * 10.0).abs() < 1e-12);
    // Gaussian noise σ = 0.01 on 196 608 values: PSNR = −20 log10 σ = 40 dB
    // within ±0.1 dB (the MSE's relative sd is √(2/n) = 0.32 %, i.e. 0.014 dB).
    let mut rng = Rng::new(11);
    let b = rgb(256, 256, |_, _, _| 0.5);
    let noise: Vec<f32> = (0..3 * 256 * 256)
        .map(|_| (0.01 * gauss(&mut rng)) as f32)
        .collect();
    let a = rgb(256, 256, |x, y, c| 0.5 + noise[(c * 256 + y) * 256 + x]);
    let r = compare(&CompareInputs::new(&a, &b), &o).unwrap().report;
    for c in &r.channels {
        let p = c.psnr_db.unwrap();
        assert!((p - 40.0).abs() < 0.1, "{p}");
    }
    // Identical images: PSNR is infinite, reported as None.
    let r = compare(&CompareInputs::new(&b, &b), &o).unwrap().report;
    assert_eq!(r.channels[0].psnr_db, None);
    assert!(r.pass);
}

#[test]
fn ulp_tolerance_and_distance_across_zero() {
    let b = Layer::from_planes("", &["Y"], 4, 1, vec![1.0, 0.0, f32::from_bits(1), 3.0]).unwrap();
    let next = f32::from_bits(1.0f32.to_bits() + 1);
    let a =
        Layer::from_planes("", &["Y"], 4, 1, vec![next, -0.0, -f32::from_bits(1), 3.0]).unwrap();
    let run = |o: CompareOptions| compare(&CompareInputs::new(&a, &b), &o).unwrap().report;
    let r = run(opts());
    assert_eq!(r.channels[0].max_ulps, Some(2));
    assert_eq!(
        r.tolerance.failing_pixels, 2,
        "±0 are equal; 1 ulp and 2 ulps differ"
    );
    assert_eq!(
        run(CompareOptions {
            ulps: Some(1),
            ..opts()
        })
        .tolerance
        .failing_pixels,
        1
    );
    assert!(
        run(CompareOptions {
            ulps: Some(2),
            ..opts()
        })
        .pass
    );
}

#[test]
fn nan_and_infinity_rules() {
    let nan = f32::NAN;
    let inf = f32::INFINITY;
    let b = Layer::from_planes("", &["Y"], 6, 1, vec![nan, nan, inf, inf, 1.0, 2.0]).unwrap();
    let a = Layer::from_planes("", &["Y"], 6, 1, vec![nan, 1.0, inf, 1.0, 1.0, 2.5]).unwrap();
    let o = CompareOptions {
        abs: Some(1e30),
        ..opts()
    };
    let c = compare(&CompareInputs::new(&a, &b), &o).unwrap();
    let ch = &c.report.channels[0];
    assert_eq!(ch.nonfinite_matched, 2);
    assert_eq!(ch.nan_mismatch, 1);
    assert_eq!(ch.inf_mismatch, 1);
    assert_eq!(ch.finite_pairs, 2);
    assert_eq!(ch.abs.as_ref().unwrap().max, 0.5);
    assert_eq!(
        c.report.tolerance.failing_pixels, 2,
        "mismatches fail at any tolerance"
    );
    assert_eq!(c.maps.abs.plane(0)[1], f32::INFINITY);
    assert!(
        c.maps.abs.data().iter().all(|v| !v.is_nan()),
        "no NaN in the maps"
    );
}

#[test]
fn mask_excludes_pixels_from_everything() {
    let b = rgb(8, 8, |_, _, _| 0.25);
    let a = rgb(8, 8, |x, _, _| if x < 4 { 0.25 } else { 1.0 });
    let mut m = Layer::new("", &["Y"], 8, 8).unwrap();
    for y in 0..8 {
        for x in 0..4 {
            m.set(x, y, 0, 1.0);
        }
    }
    m.set(5, 5, 0, 0.5); // not > 0.5: excluded
    let c = compare(&CompareInputs::new(&a, &b).mask(&m), &opts()).unwrap();
    assert!(c.report.pass);
    assert_eq!(c.report.included_pixels, 32);
    assert_eq!(c.report.channels[0].finite_pairs, 32);
    assert_eq!(c.report.channels[0].abs.as_ref().unwrap().max, 0.0);
    m.set(6, 6, 0, 0.51);
    let c = compare(&CompareInputs::new(&a, &b).mask(&m), &opts()).unwrap();
    assert_eq!(c.report.tolerance.failing_pixels, 1);
    assert_eq!(c.maps.fail.plane(0)[6 * 8 + 6], 1.0);
    assert_eq!(c.maps.fail.data().iter().sum::<f32>(), 1.0);
    let small = Layer::new("", &["Y"], 4, 8).unwrap();
    let e = compare(&CompareInputs::new(&a, &b).mask(&small), &opts()).unwrap_err();
    assert!(
        e.to_string().contains("MASK") && e.to_string().contains("4x8"),
        "{e}"
    );
}

#[test]
fn mismatched_inputs_are_errors_naming_them() {
    let b = rgb(8, 8, |_, _, _| 0.0);
    let a = rgb(8, 9, |_, _, _| 0.0);
    let e = compare(&CompareInputs::new(&a, &b), &opts())
        .unwrap_err()
        .to_string();
    assert!(e.contains("8x9") && e.contains("8x8"), "{e}");
    let y = Layer::new("", &["Y"], 8, 8).unwrap();
    let e = compare(&CompareInputs::new(&y, &b), &opts())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("channel \"R\"") && e.contains("--channels"),
        "{e}"
    );
    let mut v = rgb(8, 8, |_, _, _| 1.0);
    v.set(3, 2, 1, -1.0);
    let e = compare(&CompareInputs::new(&b, &b).var(&v), &opts())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("VAR") && e.contains("G pixel (3, 2)") && e.contains("-1"),
        "{e}"
    );
    let bad = CompareOptions {
        alpha: 1.5,
        ..opts()
    };
    let e = compare(&CompareInputs::new(&b, &b), &bad)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--alpha"), "{e}");
}

/// A reference with Gaussian noise of known variance around a true image,
/// and a test image equal to the true image plus `bias(x, y, c) · σ`.
fn noisy_pair(
    w: usize,
    h: usize,
    seed: u64,
    sigma: f64,
    bias: impl Fn(usize) -> f64,
) -> (Layer, Layer, Layer) {
    let mut r = Rng::new(seed);
    let n = 3 * w * h;
    let truth = |i: usize| 1.0 + 0.5 * ((i % 97) as f64 / 97.0);
    let b: Vec<f32> = (0..n)
        .map(|i| (truth(i) + sigma * gauss(&mut r)) as f32)
        .collect();
    // var holds σ² rounded to f32; the z uses the value in the file.
    let var = vec![(sigma * sigma) as f32; n];
    let a: Vec<f32> = (0..n)
        .map(|i| (truth(i) + bias(i) * sigma) as f32)
        .collect();
    let mk = |v: Vec<f32>| Layer::from_planes("", &["R", "G", "B"], w, h, v).unwrap();
    (mk(a), mk(b), mk(var))
}

#[test]
fn z_test_false_positive_rate_matches_its_level() {
    // Without the Šidák correction each of N = 750 000 pixel-channels fails
    // with probability α = 0.01 when A is the true image: failures ~
    // Binomial(N, α), mean 7 500, sd 86.2. Bound: ±5 sd (P ≈ 6e-7).
    let (a, b, v) = noisy_pair(500, 500, 1, 0.01, |_| 0.0);
    let o = CompareOptions {
        sidak: false,
        ..opts()
    };
    let r = compare(&CompareInputs::new(&a, &b).var(&v), &o)
        .unwrap()
        .report;
    let z = r.z_test.unwrap();
    assert_eq!(z.tested, 750_000);
    let fails = (z.tested - z.passed) as f64;
    eprintln!("z-test without Sidak: {fails} of 750000 fail (expected 7500)");
    assert!((fails - 7_500.0).abs() < 5.0 * 86.2, "{fails} failures");
    // The f32 rounding of b costs < 1e-4 σ here, far below the bound.
    let mean_z: f64 = r
        .channels
        .iter()
        .map(|c| c.z.as_ref().unwrap().mean_z)
        .sum::<f64>()
        / 3.0;
    assert!(mean_z.abs() < 5.0 / (750_000f64).sqrt(), "{mean_z}");
    // 98.99 % pass < 99.75 %: without Šidák the verdict would be FAIL.
    assert!(!z.pass);
}

#[test]
fn sidak_family_wise_rate_matches_alpha() {
    // 1000 independent images of 16×16×3 pixel-channels: with the Šidák
    // level, each has at least one failing pixel-channel with probability
    // exactly α = 0.01. Count ~ Binomial(1000, 0.01): mean 10, sd 3.15;
    // accept 1..=25 (P(outside) ≈ 1e-4). Every image must pass the 99.75 %
    // rule (a failure would need ≥ 2 of 768 pixel-channels to fail).
    let mut any_fail = 0;
    for s in 0..1000 {
        let (a, b, v) = noisy_pair(16, 16, 1000 + s, 0.05, |_| 0.0);
        let r = compare(&CompareInputs::new(&a, &b).var(&v), &opts())
            .unwrap()
            .report;
        let z = r.z_test.unwrap();
        assert!(z.pass, "image {s} failed the z-test");
        assert!(r.pass, "tolerance test does not decide with --var alone");
        if z.passed < z.tested {
            any_fail += 1;
        }
    }
    eprintln!("Sidak: {any_fail} of 1000 images with a failing pixel-channel (expected 10)");
    assert!(
        (1..=25).contains(&any_fail),
        "{any_fail} of 1000 images had a failure"
    );
}

#[test]
fn z_test_detects_bias() {
    // 0.5 % of pixel-channels biased by 10 σ: each fails (|z| = 10 ± 1 ≫ 5.2,
    // the Šidák critical |z| for N = 30 000), so 99.5 % < 99.75 % pass → FAIL.
    let biased = |i: usize| if i.is_multiple_of(200) { 10.0 } else { 0.0 };
    let (a, b, v) = noisy_pair(100, 100, 7, 0.02, biased);
    let r = compare(&CompareInputs::new(&a, &b).var(&v), &opts())
        .unwrap()
        .report;
    let z = r.z_test.clone().unwrap();
    let n_biased = 30_000 / 200;
    assert!(z.z_critical > 5.0 && z.z_critical < 5.5, "{}", z.z_critical);
    let fails = z.tested - z.passed;
    assert!(fails >= n_biased && fails <= n_biased + 2, "{fails}");
    assert!(!z.pass && !r.pass);
    // 0.1 % biased: the z-test passes (99.9 % ≥ 99.75 %), yet reports them.
    let (a, b, v) = noisy_pair(100, 100, 7, 0.02, |i| {
        if i.is_multiple_of(1000) {
            10.0
        } else {
            0.0
        }
    });
    let z = compare(&CompareInputs::new(&a, &b).var(&v), &opts())
        .unwrap()
        .report
        .z_test
        .unwrap();
    assert!(z.pass && z.tested - z.passed >= 30);
    // A small global bias (0.1 σ) hides in the per-pixel test but not in the
    // mean z: its standard error is 1/√10 000 = 0.01 per channel.
    let (a, b, v) = noisy_pair(100, 100, 8, 0.02, |_| 0.1);
    let r = compare(&CompareInputs::new(&a, &b).var(&v), &opts())
        .unwrap()
        .report;
    assert!(r.z_test.unwrap().pass);
    for c in &r.channels {
        let m = c.z.as_ref().unwrap().mean_z;
        assert!((m - 0.1).abs() < 0.05, "mean z {m}");
    }
}

#[test]
fn variance_of_a_is_added_and_zero_variance_falls_back_to_tolerance() {
    // Both images noisy with the same σ: z must use var_A + var_B. With B's
    // alone, z ~ N(0, 2) and far more than α fail.
    let w = 200;
    let mut r = Rng::new(3);
    let n = 3 * w * w;
    let s = 0.01f64;
    let a: Vec<f32> = (0..n).map(|_| (1.0 + s * gauss(&mut r)) as f32).collect();
    let b: Vec<f32> = (0..n).map(|_| (1.0 + s * gauss(&mut r)) as f32).collect();
    let mk = |v: Vec<f32>| Layer::from_planes("", &["R", "G", "B"], w, w, v).unwrap();
    let (a, b, v) = (mk(a), mk(b), mk(vec![(s * s) as f32; n]));
    let o = CompareOptions {
        sidak: false,
        ..opts()
    };
    let only_b = compare(&CompareInputs::new(&a, &b).var(&v), &o)
        .unwrap()
        .report;
    let mut both = CompareInputs::new(&a, &b).var(&v);
    both.var_a = Some(&v);
    let with_a = compare(&both, &o).unwrap().report;
    let rate = |r: &cloudref::validate::CompareReport| {
        let z = r.z_test.as_ref().unwrap();
        (z.tested - z.passed) as f64 / z.tested as f64
    };
    // N = 120 000: sd of the rate at α = 0.01 is 2.9e-4; P(|N(0,2)| > 2.576) = 0.0685.
    eprintln!(
        "rates: with var_A {}, B only {}",
        rate(&with_a),
        rate(&only_b)
    );
    assert!((rate(&with_a) - 0.01).abs() < 0.0015, "{}", rate(&with_a));
    assert!((rate(&only_b) - 0.0685).abs() < 0.005, "{}", rate(&only_b));
    assert!(with_a.z_test.unwrap().var_a);

    // Zero variance: exact comparison unless a tolerance is given.
    let b = Layer::from_planes("", &["Y"], 3, 1, vec![1.0, 1.0, 1.0]).unwrap();
    let a = Layer::from_planes("", &["Y"], 3, 1, vec![1.0, 1.001, 1.0]).unwrap();
    let v = Layer::from_planes("", &["Y"], 3, 1, vec![0.0; 3]).unwrap();
    let r = compare(&CompareInputs::new(&a, &b).var(&v), &opts())
        .unwrap()
        .report;
    let z = r.z_test.unwrap();
    assert_eq!((z.tested, z.passed), (3, 2));
    assert_eq!(r.channels[0].z.as_ref().unwrap().zero_variance, 1);
    let o = CompareOptions {
        abs: Some(0.01),
        ..opts()
    };
    let r = compare(&CompareInputs::new(&a, &b).var(&v), &o)
        .unwrap()
        .report;
    assert_eq!(r.z_test.unwrap().passed, 3);
}

#[test]
fn flip_is_zero_for_identical_images_and_grows_with_the_error() {
    let b = rgb(48, 32, |x, y, c| {
        ((x * 5 + y * 3 + c * 40) % 256) as f32 / 255.0
    });
    let a1 = rgb(48, 32, |x, y, c| (b.get(x, y, c) + 0.02).min(1.0));
    let a2 = rgb(48, 32, |x, y, c| (b.get(x, y, c) + 0.2).min(1.0));
    for mode in [FlipMode::Ldr, FlipMode::Hdr] {
        let o = CompareOptions {
            flip: mode,
            ..opts()
        };
        let f0 = compare(&CompareInputs::new(&b, &b), &o)
            .unwrap()
            .report
            .flip
            .unwrap();
        let f1 = compare(&CompareInputs::new(&a1, &b), &o)
            .unwrap()
            .report
            .flip
            .unwrap();
        let f2 = compare(&CompareInputs::new(&a2, &b), &o)
            .unwrap()
            .report
            .flip
            .unwrap();
        assert_eq!(f0.mean, 0.0, "{mode:?}");
        assert!(
            f1.mean > 0.0 && f2.mean > f1.mean && f2.max <= 1.0,
            "{mode:?} {f1:?} {f2:?}"
        );
        assert_eq!(f1.exposures.is_some(), mode == FlipMode::Hdr);
    }
    // FLIP needs colour: a 2-channel layer gets a note, not an error.
    let u = Layer::new("", &["U", "V"], 8, 8).unwrap();
    let r = compare(&CompareInputs::new(&u, &u), &CompareOptions::default())
        .unwrap()
        .report;
    assert!(
        r.flip.is_none() && r.notes[0].contains("FLIP skipped"),
        "{:?}",
        r.notes
    );
}

#[test]
fn compare_is_deterministic_across_thread_counts() {
    let (a, b, v) = noisy_pair(64, 48, 21, 0.03, |i| (i % 7) as f64 * 0.3);
    let run = |t: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap()
            .install(|| {
                let o = CompareOptions::default();
                compare(&CompareInputs::new(&a, &b).var(&v), &o)
                    .unwrap()
                    .report
            })
    };
    assert_eq!(run(1), run(3));
}
