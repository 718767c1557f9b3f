//! Physics of the slab simulator: the adjoint estimator against closed forms
//! and against the forward simulator, energy, symmetry, reciprocity and
//! determinism. All checks are within 3 (combined) standard errors unless said.

use cloudref::transport::*;
use std::f64::consts::PI;

fn opts(n: u64, seed: u64, stream: u64) -> ViewOptions {
    ViewOptions {
        max_paths: n,
        min_paths: n,
        seed,
        stream,
        ..Default::default()
    }
}

fn within(name: &str, a: f64, b: f64, se: f64) {
    println!(
        "{name}: {a:.6} vs {b:.6} (se {se:.2e}, {:.2} se)",
        (a - b).abs() / se
    );
    assert!((a - b).abs() <= 3.0 * se, "{name}: {a} vs {b}, se {se}");
}

/// Closed-form single scattering: T1 = p(−s·u) e^{−d/μ_L} (1 − e^{−a ℓ})/a,
/// a = 1 + μ_V/μ_L, ℓ the path length from p back to the boundary along −u.
fn single_scattering(g: f64, tau: f64, d: f64, mu_v: f64, psi: f64, mu_l: f64) -> f64 {
    let sin_v = (1.0 - mu_v * mu_v).sqrt();
    let sin_l = (1.0 - mu_l * mu_l).sqrt();
    // u and s in the sun frame
    let u = [sin_v * psi.sin(), mu_v, sin_v * psi.cos()];
    let s = [0.0, mu_l, sin_l];
    let cos_t = -(u[0] * s[0] + u[1] * s[1] + u[2] * s[2]);
    let p = (1.0 - g * g) / (4.0 * PI * (1.0 + g * g - 2.0 * g * cos_t).powf(1.5));
    let l = if mu_v > 0.0 {
        (tau - d) / mu_v
    } else {
        d / -mu_v
    };
    let a = 1.0 + mu_v / mu_l;
    p * (-d / mu_l).exp() * (-(a * l)).exp_m1() / -a
}

#[test]
fn order_one_matches_closed_form() {
    let m = Medium::henyey_greenstein(0.75).unwrap();
    for (i, (mu_v, psi_deg)) in [(0.3, 40.0), (-0.8, 120.0), (0.9, 0.0)]
        .into_iter()
        .enumerate()
    {
        let psi = f64::to_radians(psi_deg);
        let req = ViewRequest {
            tau: 2.0,
            depth: 0.7,
            mu_v,
            configs: vec![ViewConfig { psi, mu_l: 0.6 }],
        };
        let r = simulate_view(&m, &req, &opts(400_000, 3, i as u64)).unwrap();
        let e = r.groups[0][0];
        let want = single_scattering(0.75, 2.0, 0.7, mu_v, psi, 0.6);
        within(
            &format!("order 1, μ_V={mu_v} ψ={psi_deg}°"),
            e.t,
            want,
            e.t_se,
        );
        assert!(3.0 * e.t_se < 0.01 * want, "test resolves 1 %");
    }
}

/// Gauss–Legendre nodes and weights on [0, 1].
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for i in 0..n {
        let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        out.push(((x + 1.0) / 2.0, w / 2.0));
    }
    out
}

#[test]
fn adjoint_fluxes_match_forward_and_conserve_energy() {
    // Thin anisotropic slab under an oblique sun: R and T_dif from the adjoint
    // view estimator integrated over the hemispheres (16 Gauss nodes in μ,
    // 24 azimuths per cell) against the forward photon simulator, and
    // R + T_dif + T_dir = 1.
    let m = Medium::henyey_greenstein(0.75).unwrap();
    let (tau, mu0) = (1.0, 0.6);
    let psis: Vec<ViewConfig> = (0..24)
        .map(|j| ViewConfig {
            psi: 2.0 * PI * (j as f64 + 0.5) / 24.0,
            mu_l: mu0,
        })
        .collect();
    let mut flux = [(0.0, 0.0); 2];
    for (side, (depth, sign)) in [(0.0, 1.0), (tau, -1.0)].into_iter().enumerate() {
        for (i, (mu, w)) in gauss_legendre(16).into_iter().enumerate() {
            let req = ViewRequest {
                tau,
                depth,
                mu_v: sign * mu,
                configs: psis.clone(),
            };
            let r = simulate_view(&m, &req, &opts(40_000, 5, (side * 100 + i) as u64)).unwrap();
            let mean = r.total.iter().map(|e| e.t).sum::<f64>() / 24.0;
            // se of a mean of correlated estimates ≤ mean of their se
            let se = r.total.iter().map(|e| e.t_se).sum::<f64>() / 24.0;
            let k = 2.0 * PI * w * mu / mu0;
            flux[side].0 += k * mean;
            flux[side].1 += (k * se).powi(2);
        }
    }
    let (r_adj, r_se) = (flux[0].0, flux[0].1.sqrt());
    let (t_adj, t_se) = (flux[1].0, flux[1].1.sqrt());
    let fwd = simulate_fluxes(
        &m,
        tau,
        mu0,
        &FluxOptions {
            max_photons: 2_000_000,
            min_photons: 2_000_000,
            ..Default::default()
        },
    )
    .unwrap();
    within(
        "R adjoint vs forward",
        r_adj,
        fwd.r_total.0,
        (r_se.powi(2) + fwd.r_total.1.powi(2)).sqrt(),
    );
    within(
        "T adjoint vs forward",
        t_adj,
        fwd.t_total.0,
        (t_se.powi(2) + fwd.t_total.1.powi(2)).sqrt(),
    );
    let t_dir = (-tau / mu0).exp();
    within(
        "R + T + T_dir (adjoint)",
        r_adj + t_adj + t_dir,
        1.0,
        (r_se * r_se + t_se * t_se).sqrt(),
    );
    // the forward groups sum to the totals and energy closes within noise
    let sum_r: f64 = fwd.r.iter().sum();
    assert!((sum_r - fwd.r_total.0).abs() < 1e-12);
    within(
        "R + T + T_dir (forward, T_dir exact)",
        fwd.r_total.0 + fwd.t_total.0 + fwd.t_direct,
        1.0,
        ((t_dir * (1.0 - t_dir)) / fwd.photons as f64).sqrt(),
    );
}

#[test]
fn psi_symmetry_of_collector() {
    // c_x(−ψ) = −c_x(ψ), c_z and T even in ψ; independent streams for ±ψ.
    let m = Medium::henyey_greenstein(0.75).unwrap();
    let run = |psi: f64, stream| {
        let req = ViewRequest {
            tau: 4.0,
            depth: 1.0,
            mu_v: 0.5,
            configs: vec![ViewConfig { psi, mu_l: 0.5 }],
        };
        simulate_view(&m, &req, &opts(100_000, 19, stream))
            .unwrap()
            .total[0]
    };
    let a = run(1.0, 1);
    let b = run(-1.0, 2);
    assert!(
        a.cx.abs() > 10.0 * a.cx_se,
        "c_x must be resolved: {} ± {}",
        a.cx,
        a.cx_se
    );
    within("c_x(ψ) + c_x(−ψ)", a.cx + b.cx, 0.0, a.cx_se.hypot(b.cx_se));
    within("c_z(ψ) − c_z(−ψ)", a.cz - b.cz, 0.0, a.cz_se.hypot(b.cz_se));
    within("T(ψ) − T(−ψ)", a.t - b.t, 0.0, a.t_se.hypot(b.t_se));
}

#[test]
fn reflection_reciprocity() {
    // BRF(μ, μ0, ψ) = BRF(μ0, μ, ψ) ⇔ T(μ_V=a, μ_L=b)/b = T(μ_V=b, μ_L=a)/a at d = 0.
    let m = Medium::henyey_greenstein(0.75).unwrap();
    let (a, b, psi) = (0.3, 0.8, 1.0);
    let run = |mu_v: f64, mu_l: f64, stream| {
        let req = ViewRequest {
            tau: 2.0,
            depth: 0.0,
            mu_v,
            configs: vec![ViewConfig { psi, mu_l }],
        };
        simulate_view(&m, &req, &opts(300_000, 4, stream))
            .unwrap()
            .total[0]
    };
    let x = run(a, b, 1);
    let y = run(b, a, 2);
    within(
        "reciprocity",
        x.t / b,
        y.t / a,
        (x.t_se / b).hypot(y.t_se / a),
    );
}

#[test]
fn bit_identical_for_any_thread_count() {
    let m = Medium::henyey_greenstein(0.8).unwrap();
    let req = ViewRequest {
        tau: 5.0,
        depth: 2.0,
        mu_v: -0.3,
        configs: vec![
            ViewConfig {
                psi: 0.0,
                mu_l: 0.9,
            },
            ViewConfig {
                psi: 2.0,
                mu_l: 0.3,
            },
        ],
    };
    let o = opts(5_000, 1, 0);
    let fo = FluxOptions {
        max_photons: 50_000,
        min_photons: 50_000,
        ..Default::default()
    };
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let v = simulate_view(&m, &req, &o).unwrap();
                let f = simulate_fluxes(&m, 5.0, 0.4, &fo).unwrap();
                (v, f.r, f.t)
            })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a, b);
    assert!(a.0.total[0].t > 0.0);
}

#[test]
fn stopping_rule_reports_why() {
    let m = Medium::isotropic();
    let req = ViewRequest {
        tau: 1.0,
        depth: 0.0,
        mu_v: 0.7,
        configs: vec![ViewConfig {
            psi: 0.0,
            mu_l: 0.7,
        }],
    };
    let loose = ViewOptions {
        max_paths: 1 << 20,
        min_paths: 1024,
        ..Default::default()
    };
    let r = simulate_view(&m, &req, &loose).unwrap();
    assert_eq!(r.stop, StopReason::Converged);
    assert!(r.paths < 1 << 20);
    let e = r.total[0];
    assert!(1.96 * e.t_se <= 0.05 * e.t);
    let tight = ViewOptions {
        max_paths: 4096,
        min_paths: 1024,
        target_rel_ci: 1e-4,
        ..Default::default()
    };
    let r = simulate_view(&m, &req, &tight).unwrap();
    assert_eq!(r.stop, StopReason::Budget);
    assert_eq!(r.paths, 4096);
}

#[test]
fn bad_requests_are_errors_not_panics() {
    let m = Medium::isotropic();
    let mut req = ViewRequest {
        tau: 1.0,
        depth: 2.0,
        mu_v: 0.5,
        configs: vec![ViewConfig {
            psi: 0.0,
            mu_l: 0.5,
        }],
    };
    assert!(simulate_view(&m, &req, &ViewOptions::default()).is_err());
    req.depth = 0.5;
    req.configs[0].mu_l = 0.0;
    assert!(simulate_view(&m, &req, &ViewOptions::default()).is_err());
    assert!(simulate_fluxes(&m, f64::NAN, 0.5, &FluxOptions::default()).is_err());
    assert!(PhaseSpec::parse("hg:1.5", "--phase").is_err());
    assert!(PhaseSpec::parse("foo", "--phase").is_err());
    assert_eq!(
        PhaseSpec::parse("hg:0.5", "--phase").unwrap(),
        PhaseSpec::Hg(0.5)
    );
}
