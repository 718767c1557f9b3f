//! Single-sphere Mie against published values: Wiscombe's MIEV0 test cases
//! (NCAR/TN-140, 1979) and Bohren & Huffman's BHMIE example (1983), as the
//! miepython test suite lists them; values and citations in
//! `docs/references.md` §1.

use cloudref::optics::mie::{mie_coefficients, sphere};
use cloudref::optics::Complex;

/// Tolerance for a published number written as `s`: 1e-5 relative, or half a
/// unit in its last printed digit when the table has fewer digits than that.
fn tol(s: &str) -> f64 {
    let v: f64 = s.parse().unwrap();
    let mant = s.split(['e', 'E']).next().unwrap();
    let exp: i32 = s
        .split(['e', 'E'])
        .nth(1)
        .map(|e| e.parse().unwrap())
        .unwrap_or(0);
    let decimals = mant.split('.').nth(1).map(|d| d.len() as i32).unwrap_or(0);
    let half_ulp = 0.5 * 10f64.powi(exp - decimals);
    (1e-5 * v.abs()).max(half_ulp)
}

fn check(name: &str, got: f64, published: &str) {
    let v: f64 = published.parse().unwrap();
    let t = tol(published);
    assert!(
        (got - v).abs() <= t,
        "{name}: got {got:.10e}, published {published} (tolerance {t:.1e})"
    );
}

struct Case {
    name: &'static str,
    m: (f64, f64),
    x: f64,
    qext: Option<&'static str>,
    qsca: Option<&'static str>,
    g: Option<&'static str>,
    qback: Option<&'static str>,
    s1_back: Option<(&'static str, &'static str)>,
}

const fn case(
    name: &'static str,
    m: (f64, f64),
    x: f64,
    qext: Option<&'static str>,
    qsca: Option<&'static str>,
    g: Option<&'static str>,
) -> Case {
    Case {
        name,
        m,
        x,
        qext,
        qsca,
        g,
        qback: None,
        s1_back: None,
    }
}

fn cases() -> Vec<Case> {
    let pc = (0.0, 0.0); // real part 0: perfect conductor (MIEV0 PERFCT)
    let w = (1.33, -1e-5);
    let a = (1.5, -1.0);
    let h = (10.0, -10.0);
    vec![
        case(
            "MIEV0 case 2",
            pc,
            0.101,
            Some("0.000348"),
            Some("0.000348"),
            Some("-0.397262"),
        ),
        case(
            "MIEV0 case 3",
            pc,
            100.0,
            None,
            Some("2.008102"),
            Some("0.500926"),
        ),
        case(
            "MIEV0 case 4",
            pc,
            10000.0,
            None,
            Some("2.000289"),
            Some("0.500070"),
        ),
        Case {
            s1_back: Some(("1.81756e-8", "-1.64810e-4")),
            ..case(
                "MIEV0 case 5",
                (0.75, 0.0),
                0.099,
                Some("7e-6"),
                Some("0.000007"),
                Some("0.001448"),
            )
        },
        Case {
            s1_back: Some(("2.04875e-8", "-1.74965e-4")),
            ..case(
                "MIEV0 case 6",
                (0.75, 0.0),
                0.101,
                None,
                Some("0.000008"),
                Some("0.001507"),
            )
        },
        Case {
            s1_back: Some(("-1.07857", "-3.60881e-2")),
            ..case(
                "MIEV0 case 7",
                (0.75, 0.0),
                10.0,
                None,
                Some("2.232265"),
                Some("0.896473"),
            )
        },
        Case {
            s1_back: Some(("17.0578", "484.251")),
            ..case(
                "MIEV0 case 8",
                (0.75, 0.0),
                1000.0,
                None,
                Some("1.997908"),
                Some("0.844944"),
            )
        },
        case(
            "MIEV0 case 9",
            w,
            1.0,
            None,
            Some("0.093923"),
            Some("0.184517"),
        ),
        case(
            "MIEV0 case 10",
            w,
            100.0,
            None,
            Some("2.096594"),
            Some("0.868959"),
        ),
        case(
            "MIEV0 case 11",
            w,
            10000.0,
            None,
            Some("1.723857"),
            Some("0.907840"),
        ),
        case(
            "MIEV0 case 12",
            a,
            0.055,
            Some("0.101491"),
            Some("0.000011"),
            Some("0.000491"),
        ),
        case(
            "MIEV0 case 13",
            a,
            0.056,
            Some("0.1033467"),
            Some("0.000012"),
            Some("0.000509"),
        ),
        case(
            "MIEV0 case 14",
            a,
            1.0,
            Some("2.336321"),
            Some("0.6634538"),
            Some("0.192136"),
        ),
        case(
            "MIEV0 case 15",
            a,
            100.0,
            Some("2.097502"),
            Some("1.283697"),
            Some("0.850252"),
        ),
        case(
            "MIEV0 case 16",
            a,
            10000.0,
            Some("2.004368"),
            Some("1.236575"),
            Some("0.846309"),
        ),
        case(
            "MIEV0 case 17",
            h,
            1.0,
            None,
            Some("2.049405"),
            Some("-0.110664"),
        ),
        case(
            "MIEV0 case 18",
            h,
            100.0,
            None,
            Some("1.836785"),
            Some("0.556215"),
        ),
        case(
            "MIEV0 case 19",
            h,
            10000.0,
            None,
            Some("1.795393"),
            Some("0.548194"),
        ),
        Case {
            s1_back: Some(("4.322", "4.868")),
            ..case(
                "old MIEV0 x=10",
                (1.5, 0.0),
                10.0,
                None,
                Some("2.8820"),
                None,
            )
        },
        Case {
            s1_back: Some(("40.77", "51.75")),
            ..case(
                "old MIEV0 x=100",
                (1.5, 0.0),
                100.0,
                None,
                Some("2.0944"),
                None,
            )
        },
        case(
            "old MIEV0 x=1000",
            (1.5, 0.0),
            1000.0,
            None,
            Some("2.0139"),
            None,
        ),
        case(
            "old MIEV0 x=5000",
            (1.5, 0.0),
            5000.0,
            None,
            Some("2.0086"),
            None,
        ),
        Case {
            qback: Some("2.92534"),
            ..case(
                "BHMIE example",
                (1.55, 0.0),
                2.0 * std::f64::consts::PI * 0.525 / 0.6328,
                Some("3.10543"),
                Some("3.10543"),
                Some("0.63314"),
            )
        },
        Case {
            qback: Some("0.20599534080"),
            ..case(
                "miepython misc 1",
                (1.55, -0.1),
                2.0 * std::f64::consts::PI * 0.525 / 0.6328,
                Some("2.86165188243"),
                Some("1.66424911991"),
                Some("0.80128972639"),
            )
        },
        Case {
            qback: Some("0.123586468179818"),
            ..case(
                "miepython misc 2",
                (1.5, -0.5),
                2.5,
                Some("2.562873497454734"),
                Some("1.097071819088392"),
                Some("0.748905978948507"),
            )
        },
    ]
}

#[test]
fn published_efficiencies_and_backscatter_amplitudes() {
    for c in cases() {
        let m = Complex::new(c.m.0, c.m.1);
        let coef = mie_coefficients(c.x, m).unwrap();
        let e = coef.efficiencies();
        for (what, got, want) in [
            ("Q_ext", e.qext, c.qext),
            ("Q_sca", e.qsca, c.qsca),
            ("g", e.g, c.g),
            ("Q_back", e.qback, c.qback),
        ] {
            if let Some(w) = want {
                check(&format!("{} {what}", c.name), got, w);
            }
        }
        if let Some((re, im)) = c.s1_back {
            let (s1, s2) = coef.amplitudes(-1.0);
            check(&format!("{} Re S1(180°)", c.name), s1.re, re);
            check(&format!("{} Im S1(180°)", c.name), s1.im, im);
            // At 180° S2 = −S1 exactly.
            assert!(
                (s1 + s2).abs() <= 1e-9 * s1.abs(),
                "{}: S2(180°) ≠ −S1",
                c.name
            );
        }
    }
}

#[test]
fn miev0_amplitudes_absorbing_sphere() {
    // m = 1.5 − 1i, x = 1 (MIEV0 convention), θ = 0, 30, …, 180°.
    let table = [
        (0.0f64, ("0.584080", "0.190515"), ("0.584080", "0.190515")),
        (30.0, ("0.565702", "0.187200"), ("0.500161", "0.145611")),
        (60.0, ("0.517525", "0.178443"), ("0.287964", "0.041054")),
        (90.0, ("0.456340", "0.167167"), ("0.0362285", "-0.0618265")),
        (120.0, ("0.400212", "0.156643"), ("-0.174875", "-0.122959")),
        (150.0, ("0.362157", "0.149391"), ("-0.305682", "-0.143846")),
        (180.0, ("0.348844", "0.146829"), ("-0.348844", "-0.146829")),
    ];
    let angles: Vec<f64> = table.iter().map(|t| t.0.to_radians()).collect();
    let r = sphere(1.0, Complex::new(1.5, -1.0), &angles).unwrap();
    for (i, (deg, s1, s2)) in table.iter().enumerate() {
        check(&format!("Re S1({deg}°)"), r.s1[i].re, s1.0);
        check(&format!("Im S1({deg}°)"), r.s1[i].im, s1.1);
        check(&format!("Re S2({deg}°)"), r.s2[i].re, s2.0);
        check(&format!("Im S2({deg}°)"), r.s2[i].im, s2.1);
    }
}

#[test]
#[allow(clippy::approx_constant)] // 0.785390 is a published S11 value, not π/4
fn bhmie_normalised_s11_and_polarisation() {
    // BHMIE example m = 1.55, x = 5.213: S11/S11(0) and POL = −S12/S11 every 9°.
    let s11 = [
        1.0, 0.785390, 0.356897, 0.0766119, 0.0355355, 0.0701845, 0.0574313, 0.0219660, 0.0125959,
        0.0173750, 0.0124601, 0.00679093, 0.00954239, 0.00863419, 0.00227421, 0.00543998,
        0.0160243, 0.0188852, 0.0195254, 0.0301676, 0.0383189,
    ];
    let pol = [
        0.0,
        -0.00459811,
        -0.0458541,
        -0.364744,
        -0.534997,
        0.00959953,
        0.0477927,
        -0.440604,
        -0.831996,
        0.0341670,
        0.230462,
        -0.713472,
        -0.756255,
        -0.281215,
        -0.239612,
        -0.850804,
        -0.706334,
        -0.891081,
        -0.783319,
        -0.196194,
        0.0,
    ];
    // BHMIE used x = 2π·0.525/0.6328 (it prints 5.213).
    let x = 2.0 * std::f64::consts::PI * 0.525 / 0.6328;
    let angles: Vec<f64> = (0..21).map(|i| (9.0 * i as f64).to_radians()).collect();
    let r = sphere(x, Complex::new(1.55, 0.0), &angles).unwrap();
    let f = |i: usize| 0.5 * (r.s1[i].norm_sqr() + r.s2[i].norm_sqr());
    let s0 = f(0);
    for i in 0..21 {
        let v = f(i) / s0;
        // printed with 6 significant digits: 1e-5 relative
        assert!(
            (v - s11[i]).abs() <= 1e-5 * s11[i] + 1e-9,
            "S11({}°) = {v} vs {}",
            9 * i,
            s11[i]
        );
        let s12 = 0.5 * (r.s2[i].norm_sqr() - r.s1[i].norm_sqr());
        let p = -s12 / f(i);
        assert!(
            (p - pol[i]).abs() <= 2e-5 * pol[i].abs().max(0.01),
            "POL({}°) = {p} vs {}",
            9 * i,
            pol[i]
        );
    }
}

#[test]
fn stable_over_the_whole_size_range() {
    // No NaN, no overflow from x = 0.01 to 20 000; optical theorem bounds hold.
    for &m in &[
        (1.33, 0.0),
        (1.33, -1e-8),
        (1.5, -1.0),
        (10.0, -10.0),
        (0.0, 0.0),
    ] {
        for &x in &[0.01, 0.1, 1.0, 10.0, 137.0, 1000.0, 5000.0, 20000.0] {
            let c = mie_coefficients(x, Complex::new(m.0, m.1)).unwrap();
            let e = c.efficiencies();
            assert!(
                e.qext.is_finite() && e.qsca.is_finite() && e.qback.is_finite() && e.g.is_finite()
            );
            assert!(
                e.qsca >= 0.0 && e.qsca <= e.qext * (1.0 + 1e-9) + 1e-300,
                "{m:?} x={x}: {e:?}"
            );
            assert!(e.g.abs() <= 1.0);
            for mu in [1.0, 0.5, 0.0, -0.5, -1.0] {
                let (s1, s2) = c.amplitudes(mu);
                assert!(s1.is_finite() && s2.is_finite());
            }
            // Optical theorem: Q_ext = 4/x² Re S(0).
            let (s0, _) = c.amplitudes(1.0);
            assert!((4.0 * s0.re / (x * x) - e.qext).abs() <= 1e-9 * e.qext.max(1e-12));
        }
    }
    // Large spheres approach the extinction paradox Q_ext → 2.
    let e = mie_coefficients(20000.0, Complex::new(1.33, 0.0))
        .unwrap()
        .efficiencies();
    assert!((e.qext - 2.0).abs() < 0.01, "{e:?}");
}

#[test]
fn single_sphere_phase_is_normalised() {
    let x = 30.0;
    let n = 20000;
    let angles: Vec<f64> = (0..=n)
        .map(|i| std::f64::consts::PI * i as f64 / n as f64)
        .collect();
    let r = sphere(x, Complex::new(1.33, 0.0), &angles).unwrap();
    // 2π ∫ p sinθ dθ by Simpson
    let h = std::f64::consts::PI / n as f64;
    let mut s = 0.0;
    for (i, (p, a)) in r.phase.iter().zip(&angles).enumerate() {
        let w = if i == 0 || i == n {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        s += w * p * a.sin();
    }
    let integral = 2.0 * std::f64::consts::PI * s * h / 3.0;
    assert!((integral - 1.0).abs() < 1e-6, "∫p dΩ = {integral}");
}
