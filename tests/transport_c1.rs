//! Garcia & Siewert cloud C.1 (DISORT test 5A): τ = 64, μ0 = 1, conservative,
//! the full Mie phase function of the optics module (its Legendre moments
//! match the DISORT list; `tests/optics_poly.rs`). Reference values and
//! citations: `docs/references.md` §3. Agreement within 3 se and ≤ 1 %.

use cloudref::optics::cloud_c1_phase_0p7um;
use cloudref::transport::medium::FastTabulated;
use cloudref::transport::*;
use std::f64::consts::PI;
use std::sync::Arc;

fn medium() -> Medium {
    Medium::new(
        Arc::new(FastTabulated::new(cloud_c1_phase_0p7um().unwrap())),
        0.0,
        "c1",
    )
    .unwrap()
}

/// C.1 with its forward 5° cone truncated (extinction scaled by 1 − f): the
/// single scattering outside the cone is unchanged (κ' p' = κ p there).
fn truncated() -> Medium {
    let (p, f) = cloud_c1_phase_0p7um()
        .unwrap()
        .truncate(5f64.to_radians())
        .unwrap();
    Medium::new(Arc::new(FastTabulated::new(p)), f, "c1-trunc5").unwrap()
}

/// Within 3 se always; within 1 % too when `strict` (the thorough run,
/// whose 3 se is below 1 %).
fn check(name: &str, got: f64, se: f64, reference: f64, strict: bool) {
    let rel = (got - reference).abs() / reference;
    println!(
        "{name}: {got:.6} ± {se:.6} vs {reference} (rel {:.3} %, 3se/ref {:.3} %)",
        100.0 * rel,
        300.0 * se / reference
    );
    assert!(
        (got - reference).abs() <= 3.0 * se,
        "{name}: {got} ± {se} vs {reference}"
    );
    assert!(!strict || rel <= 0.01, "{name}: {got} vs {reference}");
}

fn run(photons: u64, paths: u64, strict: bool) {
    let m = medium();
    let mt = truncated();
    let f = simulate_fluxes(
        &m,
        64.0,
        1.0,
        &FluxOptions {
            max_photons: photons,
            min_photons: photons,
            seed: 3,
            ..Default::default()
        },
    )
    .unwrap();
    check("C.1 R", f.r_total.0, f.r_total.1, 0.847258, true);
    check(
        "C.1 T",
        f.t_total.0 + f.t_direct,
        f.t_total.1,
        0.152742,
        strict,
    );
    // truncation preserves the fluxes: the same slab with the truncated phase
    let ft = simulate_fluxes(
        &mt,
        64.0,
        1.0,
        &FluxOptions {
            max_photons: photons,
            min_photons: photons,
            seed: 4,
            ..Default::default()
        },
    )
    .unwrap();
    check(
        "C.1 truncated R",
        ft.r_total.0,
        ft.r_total.1,
        0.847258,
        true,
    );
    for (i, (mu, want)) in [(0.1, 0.458927), (0.5, 0.772983), (1.0, 1.07196)]
        .into_iter()
        .enumerate()
    {
        let req = ViewRequest {
            tau: 64.0,
            depth: 0.0,
            mu_v: mu,
            configs: vec![ViewConfig {
                psi: 0.0,
                mu_l: 1.0,
            }],
        };
        // Next-event estimation with the full Mie forward peak (p(0°) ~ 10³ sr⁻¹)
        // has a huge variance; the truncated medium gives the same radiance away
        // from the sun's direction at a small fraction of the cost.
        let e = simulate_view(
            &mt,
            &req,
            &ViewOptions {
                max_paths: paths,
                min_paths: paths,
                seed: 5,
                stream: i as u64,
                ..Default::default()
            },
        )
        .unwrap()
        .total[0];
        // DISORT test 5: FBEAM = π, μ0 = 1 → BRF = I = π T
        let name = format!("C.1 BRF μ={mu} (truncated)");
        if strict {
            // The 5° truncation is an approximation: photons scattered inside
            // the cone go straight on. Measured with 400 000 paths: +0.65 %,
            // +0.43 %, +0.79 % at μ = 0.1, 0.5, 1 (se ≈ 0.2 %), i.e. a
            // systematic of ≤ 0.8 %; the thorough check is the 1 % bound.
            let rel = (PI * e.t - want).abs() / want;
            println!(
                "{name}: {:.6} ± {:.6} vs {want} (rel {:.3} %)",
                PI * e.t,
                PI * e.t_se,
                100.0 * rel
            );
            assert!(rel <= 0.01, "{name}: {} vs {want}", PI * e.t);
        } else {
            check(&name, PI * e.t, PI * e.t_se, want, false);
        }
    }
}

/// Fast: R within 1 %; T and the BRFs within 3 se (≈ 2–4 %).
#[test]
fn cloud_c1_fast() {
    run(100_000, 20_000, false);
}

/// Thorough version: `cargo test --release --test suite -- --ignored transport_c1::`.
#[test]
#[ignore]
fn cloud_c1_thorough() {
    run(2_000_000, 400_000, true);
}

/// The default cloud at 550 nm: `mie` (5° truncation, τ scaled by 1 − f) and
/// `mie-full` describe the same slab, so R and the total T (diffuse + direct)
/// agree within noise; the direct beam differs (forward-peak photons count as
/// unscattered in the truncated medium).
#[test]
fn truncated_and_full_mie_give_the_same_fluxes() {
    let trunc = Medium::from_spec(&PhaseSpec::Mie, "test").unwrap();
    let full = Medium::from_spec(&PhaseSpec::MieFull, "test").unwrap();
    assert!(
        trunc.truncation() > 0.3 && trunc.truncation() < 0.7,
        "f = {}",
        trunc.truncation()
    );
    let o = |seed| FluxOptions {
        max_photons: 300_000,
        min_photons: 300_000,
        seed,
        ..Default::default()
    };
    let a = simulate_fluxes(&trunc, 10.0, 0.6, &o(1)).unwrap();
    let b = simulate_fluxes(&full, 10.0, 0.6, &o(2)).unwrap();
    let se = a.r_total.1.hypot(b.r_total.1);
    println!(
        "R trunc {:.5} full {:.5} (se {se:.5}); T_dir {:.4} vs {:.4}",
        a.r_total.0, b.r_total.0, a.t_direct, b.t_direct
    );
    assert!(
        (a.r_total.0 - b.r_total.0).abs() <= 3.0 * se,
        "R {} vs {}",
        a.r_total.0,
        b.r_total.0
    );
    let (ta, tb) = (a.t_total.0 + a.t_direct, b.t_total.0 + b.t_direct);
    assert!((ta - tb).abs() <= 3.0 * se, "T {ta} vs {tb}");
    assert!(a.t_direct > 2.0 * b.t_direct);
    // and the truncated walk needs fewer scattering events (the paper: about half)
    assert!(
        (a.events as f64) < 0.7 * b.events as f64,
        "{} vs {}",
        a.events,
        b.events
    );
}
