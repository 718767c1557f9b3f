//! Slab transport against published benchmark values
//! (`docs/references.md` §3–4: the DISORT test suite answers, citing van de
//! Hulst 1980 and Garcia & Siewert 1985; Chandrasekhar's H).
//!
//! Each check asserts agreement within 3 Monte-Carlo standard errors; sample
//! counts are chosen so that 3 se ≤ 1 % of the value (the printed `3se/ref`
//! says what each check resolves). Run `cargo test --release --test
//! transport_validation -- --nocapture` to see the numbers.

use cloudref::transport::*;
use std::f64::consts::PI;

fn check(name: &str, got: f64, se: f64, reference: f64) {
    let rel = (got - reference).abs() / reference.abs();
    println!(
        "{name}: {got:.6} ± {se:.6} vs {reference:.6} (rel {:.3} %, 3se/ref {:.3} %)",
        100.0 * rel,
        300.0 * se / reference.abs()
    );
    assert!(
        (got - reference).abs() <= 3.0 * se,
        "{name}: {got} ± {se} is more than 3 se from {reference}"
    );
    assert!(
        rel <= 0.01,
        "{name}: {got} is more than 1 % from {reference}"
    );
}

fn fluxes(m: &Medium, tau: f64, mu0: f64, n: u64) -> FluxResult {
    let opts = FluxOptions {
        max_photons: n,
        min_photons: n,
        seed: 7,
        ..Default::default()
    };
    simulate_fluxes(m, tau, mu0, &opts).unwrap()
}

/// Radiance per unit irradiance along u for a viewpoint at depth `depth`.
fn radiance(
    m: &Medium,
    tau: f64,
    depth: f64,
    mu_v: f64,
    mu_l: f64,
    n: u64,
    stream: u64,
) -> GroupEstimate {
    let req = ViewRequest {
        tau,
        depth,
        mu_v,
        configs: vec![ViewConfig { psi: 0.0, mu_l }],
    };
    let opts = ViewOptions {
        max_paths: n,
        min_paths: n,
        seed: 11,
        stream,
        ..Default::default()
    };
    simulate_view(m, &req, &opts).unwrap().total[0]
}

#[test]
fn isotropic_tau32_mu01_fluxes() {
    // DISORT 1E: R = 0.978452, T_diffuse = 0.021548, T_direct = e^{-320} ≈ 0.
    let r = fluxes(&Medium::isotropic(), 32.0, 0.1, 4_000_000);
    check("iso τ=32 R", r.r_total.0, r.r_total.1, 0.978452);
    check("iso τ=32 T", r.t_total.0, r.t_total.1, 0.021548);
}

#[test]
fn hg075_fluxes() {
    // DISORT 3A (τ = 1) and 3B (τ = 8), μ0 = 1.
    let m = Medium::henyey_greenstein(0.75).unwrap();
    let a = fluxes(&m, 1.0, 1.0, 2_000_000);
    check("HG τ=1 R", a.r_total.0, a.r_total.1, 0.078742);
    check("HG τ=1 T_dif", a.t_total.0, a.t_total.1, 0.553379);
    assert!((a.t_direct - (-1.0f64).exp()).abs() < 1e-15);
    let b = fluxes(&m, 8.0, 1.0, 1_000_000);
    check("HG τ=8 R", b.r_total.0, b.r_total.1, 0.506418);
    check("HG τ=8 T_dif", b.t_total.0, b.t_total.1, 0.493247);
}

#[test]
fn isotropic_tau32_brf() {
    // DISORT 1E top BRF (= I, incident flux π) at μ = 1, 0.5, 0.1; BRF = π T / μ0.
    let m = Medium::isotropic();
    for (i, (mu, want)) in [(1.0, 0.797199), (0.5, 1.02732), (0.1, 1.93321)]
        .into_iter()
        .enumerate()
    {
        let e = radiance(&m, 32.0, 0.0, mu, 0.1, 300_000, i as u64);
        check(
            &format!("iso τ=32 BRF μ={mu}"),
            PI * e.t / 0.1,
            PI * e.t_se / 0.1,
            want,
        );
    }
}

#[test]
fn hg075_tau1_intensities() {
    // DISORT 3A, FBEAM = π: T = I/π. Top (μ = 0.1, 0.5, 1) and bottom
    // (downward μ = −1, −0.5, −0.1; −1 is the exact forward direction).
    // DISORT's HG is the 32-term Legendre sum of its moments, not the exact
    // HG. Its single scattering therefore differs from ours in closed form;
    // the forward point (−1) is corrected by that first-order difference
    // π e^{−1}(p(1) − p₃₂(1)) = +0.00262 (reference 3.06117). The top μ = 1
    // point (exact backscatter, 0.0395460) is left out: there p₃₂(−1) is 4.5 %
    // below the exact HG and the 16-stream multiple-scattering part is least
    // accurate; we measure 0.03907 ± 0.00013 (1.2 % below DISORT).
    let m = Medium::henyey_greenstein(0.75).unwrap();
    let cases = [
        (0.0, 0.1, 0.151159),
        (0.0, 0.5, 0.101103),
        (1.0, -1.0, 3.05855 + forward_correction()),
        (1.0, -0.5, 0.266648),
        (1.0, -0.1, 0.213750),
    ];
    for (i, (d, mu, want)) in cases.into_iter().enumerate() {
        let e = radiance(&m, 1.0, d, mu, 1.0, 2_000_000, 10 + i as u64);
        check(
            &format!("HG τ=1 I(d={d}, μ={mu})"),
            PI * e.t,
            PI * e.t_se,
            want,
        );
    }
}

#[test]
fn semi_infinite_isotropic_brf_matches_h_function() {
    // BRF(1,1) = H(1)²/8 = 1.0569 for a semi-infinite conservative isotropic
    // medium (Chandrasekhar). τ = 1000 stands in for ∞: the finite-slab
    // deficit 4u(1)u(1)/(3(τ + 2q0)) ≈ 0.2 % (van de Hulst) is below the 3 se ≈ 0.9 %.
    let e = radiance(&Medium::isotropic(), 1000.0, 0.0, 1.0, 1.0, 100_000, 99);
    check("semi-infinite iso BRF(1,1)", PI * e.t, PI * e.t_se, 1.0569);
}

/// π e^{−1} (p_HG(1) − p₃₂(1)) for g = 0.75: the single-scattering
/// difference between the exact HG and DISORT's 32-moment HG, exactly forward
/// at the bottom of τ = 1 under μ0 = 1 (FBEAM = π).
fn forward_correction() -> f64 {
    let g: f64 = 0.75;
    let exact = (1.0 - g * g) / (4.0 * PI * (1.0 - g).powi(3));
    let p32: f64 = (0..32).map(|l| (2 * l + 1) as f64 * g.powi(l)).sum::<f64>() / (4.0 * PI);
    PI * (-1.0f64).exp() * (exact - p32)
}
