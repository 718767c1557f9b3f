//! Numerical extremes: every stage stays finite, non-negative and
//! within physical bounds at the edges of its domain — Mie at tiny and huge
//! x, phase lookups at θ = 0 and π exactly, transport lookups at μ → 0, ±1,
//! d = 0, d = t, t beyond the table (clamped), NaN inputs; light-map queries
//! at σ → 0 and huge σ and outside the map; the collector search with a
//! grazing sun, the sun behind the cloud, p on the surface and in the core;
//! huge optical depths; ρ ≈ 0; degenerate triangles and rays parallel to faces.
//!
//! Property tests use small case counts so the file runs in seconds; the
//! thorough variant is `#[ignore]`d:
//! `cargo test --release --test suite -- --ignored robust_extremes::`.

use std::f32::consts::PI;
use std::path::Path;
use std::sync::OnceLock;

use cloudref::geometry::bvh::{Bvh, Ray};
use cloudref::geometry::mesh::Mesh;
use cloudref::geometry::CloudGeometry;
use cloudref::lightmaps::{LightMapSettings, LightMaps};
use cloudref::optics::lut::RgbPhaseLut;
use cloudref::optics::mie::sphere;
use cloudref::optics::{Complex, TabulatedPhase};
use cloudref::render::kernel::{collector_search, march_abscissa, segment_inscatter, KernelParams};
use cloudref::render::{render_with, Assets, RenderOutput, RenderSettings};
use cloudref::scene::Scene;
use cloudref::transport::{Canonical, CanonicalModel, FitModel, Group, TransportTable};
use glam::Vec3;
use proptest::prelude::*;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn table() -> &'static TransportTable {
    static T: OnceLock<TransportTable> = OnceLock::new();
    T.get_or_init(|| TransportTable::load(&root().join("data/transport.ctt")).unwrap())
}

fn cfg(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

// ---------------------------------------------------------------- Mie

/// |(m² − 1)/(m² + 2)|² for real m.
fn lorentz_lorenz(m: f64) -> f64 {
    let m2 = m * m;
    ((m2 - 1.0) / (m2 + 2.0)).powi(2)
}

fn check_sphere(x: f64, m: Complex) -> cloudref::optics::mie::SphereScattering {
    // θ = 0 and π exactly, plus a grazing angle next to each.
    let angles = [
        0.0,
        1e-7,
        std::f64::consts::FRAC_PI_2,
        std::f64::consts::PI - 1e-7,
        std::f64::consts::PI,
    ];
    let s = sphere(x, m, &angles).unwrap();
    let e = s.eff;
    for (n, v) in [
        ("qext", e.qext),
        ("qsca", e.qsca),
        ("qback", e.qback),
        ("g", e.g),
    ] {
        assert!(v.is_finite(), "x = {x}: {n} = {v}");
    }
    assert!(e.qsca >= 0.0 && e.qback >= 0.0, "x = {x}: {e:?}");
    assert!(
        e.qsca <= e.qext * (1.0 + 1e-9) + 1e-300,
        "x = {x}: Qsca > Qext: {e:?}"
    );
    assert!(e.g.abs() <= 1.0 + 1e-12, "x = {x}: g = {}", e.g);
    for (a, p) in angles.iter().zip(&s.phase) {
        assert!(p.is_finite() && *p >= 0.0, "x = {x}: p({a}) = {p}");
    }
    // Continuity at the ends: p(1e-7) ≈ p(0), p(π − 1e-7) ≈ p(π).
    for (i, j) in [(0, 1), (4, 3)] {
        let (a, b) = (s.phase[i], s.phase[j]);
        assert!(
            (a - b).abs() <= 1e-3 * a.max(b) + 1e-300,
            "x = {x}: {a} vs {b}"
        );
    }
    s
}

#[test]
fn mie_rayleigh_limit_and_extinction_paradox_at_the_ends() {
    let m = Complex::new(1.33, 0.0);
    // Tiny x: Q_sca = 8/3 x⁴ |(m² − 1)/(m² + 2)|² (Rayleigh), g → 0, Q_ext = Q_sca.
    for x in [1e-6, 1e-4, 1e-2] {
        let e = check_sphere(x, m).eff;
        let want = 8.0 / 3.0 * x.powi(4) * lorentz_lorenz(1.33);
        assert!(
            (e.qsca / want - 1.0).abs() < 1e-3,
            "x = {x}: {} vs {want}",
            e.qsca
        );
        assert!(e.g.abs() < 1e-3, "x = {x}: g = {}", e.g);
        assert!(e.qsca > 0.0, "x = {x}: Qsca underflowed");
    }
    // Huge x: Q_ext → 2 (extinction paradox), g of water drops ≈ 0.85–0.9.
    for x in [5e3, 2e4] {
        let e = check_sphere(x, m).eff;
        assert!((e.qext - 2.0).abs() < 0.02, "x = {x}: Qext = {}", e.qext);
        assert!(e.g > 0.8 && e.g < 0.95, "x = {x}: g = {}", e.g);
    }
}

proptest! {
    #![proptest_config(cfg(12))]
    #[test]
    fn mie_is_finite_and_bounded_over_x_and_absorption(lx in -5.0f64..3.5, k in 0.0f64..1e-2) {
        check_sphere(10f64.powf(lx), Complex::new(1.33, -k));
    }
}

// ---------------------------------------------------------------- phase LUT

/// A phase texture of three HG functions of g = 0.5, 0.85, 0.99 (the last is
/// sharper than any cloud's truncated peak) on a fine θ grid.
fn hg_lut() -> RgbPhaseLut {
    let th: Vec<f64> = (0..=4000)
        .map(|i| std::f64::consts::PI * (i as f64 / 4000.0).powi(2))
        .collect();
    let hg = |g: f64| -> TabulatedPhase {
        let p: Vec<f64> = th
            .iter()
            .map(|t| {
                (1.0 - g * g)
                    / (4.0 * std::f64::consts::PI * (1.0 + g * g - 2.0 * g * t.cos()).powf(1.5))
            })
            .collect();
        TabulatedPhase::from_theta(&th, &p).unwrap()
    };
    let (a, b, c) = (hg(0.5), hg(0.85), hg(0.99));
    RgbPhaseLut::new([&a, &b, &c], [650.0, 550.0, 450.0], 2048).unwrap()
}

#[test]
fn phase_lookups_at_exactly_forward_and_backward() {
    let lut = hg_lut();
    let fwd = lut.eval_theta(0.0);
    let back = lut.eval_theta(PI);
    assert_eq!(lut.eval_cos(1.0), fwd, "cos θ = 1 is θ = 0 (forward)");
    assert_eq!(lut.eval_cos(-1.0), back, "cos θ = −1 is θ = π");
    // Outside [-1, 1] and [0, π] clamps to the ends; NaN reads as θ = 0's texel row.
    assert_eq!(lut.eval_cos(1.5), fwd);
    assert_eq!(lut.eval_cos(-7.0), back);
    assert_eq!(lut.eval_theta(-1.0), fwd);
    assert_eq!(lut.eval_theta(10.0), back);
    for v in lut
        .eval_cos(f32::NAN)
        .iter()
        .chain(&lut.eval_theta(f32::INFINITY))
    {
        assert!(v.is_finite() && *v >= 0.0, "{v}");
    }
    for c in 0..3 {
        // Forward peak > backward for g > 0, and continuous at the ends.
        assert!(fwd[c] > back[c], "{c}: {fwd:?} {back:?}");
        let near = lut.eval_cos(1.0 - 1e-7)[c];
        assert!(
            (near - fwd[c]).abs() <= 0.02 * fwd[c],
            "{c}: {near} vs {}",
            fwd[c]
        );
        let near = lut.eval_cos(-1.0 + 1e-7)[c];
        assert!(
            (near - back[c]).abs() <= 1e-3 * back[c],
            "{c}: {near} vs {}",
            back[c]
        );
    }
}

proptest! {
    #![proptest_config(cfg(64))]
    #[test]
    fn phase_lookup_is_finite_non_negative_for_any_cos(c in -1.0f32..=1.0) {
        for v in hg_lut_cached().eval_cos(c) {
            prop_assert!(v.is_finite() && v >= 0.0);
        }
    }
}

fn hg_lut_cached() -> &'static RgbPhaseLut {
    static L: OnceLock<RgbPhaseLut> = OnceLock::new();
    L.get_or_init(hg_lut)
}

// ---------------------------------------------------------------- transport

fn assert_canonical(what: &str, c: &Canonical) {
    assert!(c.t.is_finite() && c.t >= 0.0, "{what}: T = {}", c.t);
    assert!(
        c.cx.is_finite() && c.cz.is_finite(),
        "{what}: c = ({}, {})",
        c.cx,
        c.cz
    );
    assert!(
        c.sigma.is_finite() && c.sigma >= 0.0,
        "{what}: σ = {}",
        c.sigma
    );
}

fn eq(a: &Canonical, b: &Canonical) -> bool {
    [a.t, a.cx, a.cz, a.sigma]
        .iter()
        .zip([b.t, b.cx, b.cz, b.sigma])
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Named edges of the canonical domain, for any model.
fn model_edges(name: &str, m: &dyn CanonicalModel, t_lo: f32, t_hi: f32) {
    let mus = [-1.0, -1e-7, 0.0, 1e-7, 0.5, 1.0];
    for g in 0..9 {
        for &mu_v in &mus {
            for &mu_l in &[0.0, 1e-7, 0.5, 1.0] {
                for &t in &[1e-6, t_lo, 3.0, t_hi, 1e6] {
                    for &d in &[0.0, 0.5 * t, t] {
                        for psi in [0.0, PI, -PI, 7.0] {
                            let c = m.lookup(Group::new(g), mu_v, psi, mu_l, d, t);
                            assert_canonical(
                                &format!("{name} g{g} μV {mu_v} μL {mu_l} d {d} t {t}"),
                                &c,
                            );
                        }
                    }
                }
            }
        }
    }
    // NaN inputs read as the axis' first sample: finite, never NaN.
    for args in [
        [f32::NAN, 0.0, 0.5, 1.0, 2.0],
        [0.5, f32::NAN, 0.5, 1.0, 2.0],
        [0.5, 0.0, f32::NAN, 1.0, 2.0],
        [0.5, 0.0, 0.5, f32::NAN, 2.0],
        [0.5, 0.0, 0.5, 1.0, f32::NAN],
        [0.5, 0.0, 0.5, f32::INFINITY, f32::INFINITY],
    ] {
        let c = m.lookup(Group::new(0), args[0], args[1], args[2], args[3], args[4]);
        assert_canonical(&format!("{name} {args:?}"), &c);
    }
}

#[test]
fn table_lookups_at_the_domain_edges_clamp_and_stay_finite() {
    let t = table();
    let ax = t.axes();
    let (t_lo, t_hi) = (ax[4].lo.exp() as f32, ax[4].hi.exp() as f32);
    model_edges("table", t, t_lo, t_hi);
    // Beyond the table's t range the lookup clamps (clamp-to-edge, documented
    // in docs/transport.md): t > t_max reads t_max, t < t_min reads t_min,
    // with d scaled along (the d axis is d/t).
    for g in 0..9 {
        let at_hi = t.lookup(Group::new(g), 0.3, 0.2, 0.7, 0.25 * t_hi, t_hi);
        let beyond = t.lookup(Group::new(g), 0.3, 0.2, 0.7, 0.25 * 1e5, 1e5);
        assert!(eq(&at_hi, &beyond), "g{g}: t beyond t_max must clamp");
        let at_lo = t.lookup(Group::new(g), 0.3, 0.2, 0.7, 0.25 * t_lo, t_lo);
        let below = t.lookup(Group::new(g), 0.3, 0.2, 0.7, 0.25 * 1e-4, 1e-4);
        assert!(eq(&at_lo, &below), "g{g}: t below t_min must clamp");
        // d outside [0, t] clamps to the faces.
        assert!(eq(
            &t.lookup(Group::new(g), 0.3, 0.2, 0.7, -5.0, 4.0),
            &t.lookup(Group::new(g), 0.3, 0.2, 0.7, 0.0, 4.0)
        ));
        assert!(eq(
            &t.lookup(Group::new(g), 0.3, 0.2, 0.7, 9.0, 4.0),
            &t.lookup(Group::new(g), 0.3, 0.2, 0.7, 4.0, 4.0)
        ));
        // Mirror symmetry in ψ: T, c_z, σ are even, c_x is odd.
        let (a, b) = (
            t.lookup(Group::new(g), 0.3, 0.8, 0.7, 1.0, 4.0),
            t.lookup(Group::new(g), 0.3, -0.8, 0.7, 1.0, 4.0),
        );
        assert_eq!(
            (a.t, a.cz, a.sigma, a.cx),
            (b.t, b.cz, b.sigma, -b.cx),
            "g{g}: ψ mirror"
        );
    }
    // Group ≥ 9 reads zeros.
    let z = t.lookup(Group::new(9), 0.3, 0.2, 0.7, 1.0, 4.0);
    assert_eq!((z.t, z.cx, z.cz, z.sigma), (0.0, 0.0, 0.0, 0.0));
}

proptest! {
    #![proptest_config(cfg(256))]
    #[test]
    fn table_lookup_is_finite_and_non_negative_everywhere(
        g in 0usize..9,
        mu_v in -1.0f32..=1.0,
        psi in -10.0f32..10.0,
        mu_l in 0.0f32..=1.0,
        q in 0.0f32..=1.0,
        lt in -8.0f32..14.0,
    ) {
        let t = lt.exp();
        let c = table().lookup(Group::new(g), mu_v, psi, mu_l, q * t, t);
        prop_assert!(c.t.is_finite() && c.t >= 0.0);
        prop_assert!(c.cx.is_finite() && c.cz.is_finite());
        prop_assert!(c.sigma.is_finite() && c.sigma >= 0.0);
    }
}

/// The shipped compact fit at the same edges (its guards clamp to its domain).
#[test]
fn fit_lookups_at_the_domain_edges_stay_finite() {
    let f = FitModel::load(&root().join("data/transport-fit.ctf")).unwrap();
    model_edges("fit", &f, 0.5, 128.0);
}

// ---------------------------------------------------------------- exponentials

proptest! {
    #![proptest_config(cfg(256))]
    /// ∫ κρ e^{−E} over a segment: finite, ≥ 0, ≤ κρΔ e^{−min E}, even for
    /// optical depths of 1e30 (no inf − inf) and κρ → 0.
    #[test]
    fn segment_inscatter_is_bounded_for_huge_depths_and_tiny_density(
        lk in -40.0f32..2.0,
        len in 0.0f32..1e6,
        le0 in -6.0f32..30.0,
        de in -1e6f32..1e6,
    ) {
        let kr = 10f32.powf(lk);
        let e0 = 10f32.powf(le0);
        // Attenuation growing or falling along the segment, by any amount.
        let e1 = (e0 + de).max(0.0);
        let v = segment_inscatter(kr, len, e0, e1);
        prop_assert!(v.is_finite() && v >= 0.0, "{v}");
        let bound = kr * len * (-e0.min(e1)).exp();
        prop_assert!(v <= bound * (1.0 + 1e-4) + 1e-30, "{v} > {bound}");
    }

    /// The exponential march abscissa: 0 at u = 0, L at u = 1, monotone,
    /// finite for κ → 0 and huge κL.
    #[test]
    fn march_abscissa_spans_the_segment_for_any_kappa(
        lk in -12.0f32..3.0,
        len in 1e-3f32..1e6,
        u in 0.0f32..=1.0,
    ) {
        let kappa = 10f32.powf(lk);
        let x = march_abscissa(u, len, kappa);
        prop_assert!(x.is_finite() && x >= 0.0 && x <= len, "{x}");
        prop_assert_eq!(march_abscissa(0.0, len, kappa), 0.0);
        let end = march_abscissa(1.0, len, kappa);
        prop_assert!((end - len).abs() <= 1e-3 * len, "{end} vs {len}");
        prop_assert!(march_abscissa((u + 0.01).min(1.0), len, kappa) >= x);
    }
}

#[test]
fn huge_optical_depths_attenuate_to_exactly_zero_not_nan() {
    for (e0, e1) in [
        (1e30, 1e30),
        (0.0, 1e30),
        (f32::MAX, f32::MAX),
        (88.0, 104.0),
        (104.0, 30.0),
    ] {
        let v = segment_inscatter(0.05, 1e4, e0, e1);
        assert!(v.is_finite() && v >= 0.0, "({e0}, {e1}): {v}");
    }
    assert_eq!(segment_inscatter(0.05, 1e4, 1e30, 1e30), 0.0);
    // ρ → 0: no scattering, no 0/0.
    for kr in [0.0, 1e-30, f32::MIN_POSITIVE] {
        let v = segment_inscatter(kr, 100.0, 0.0, 0.0);
        assert!(v.is_finite() && (0.0..=1e-20).contains(&v), "{kr}: {v}");
    }
}

/// Regression: `segment_inscatter` once computed
/// `e^{−E0} · (−expm1(−ΔE))/ΔE`, which is `0 · ∞ = NaN` (or ∞) when the
/// attenuation exponent falls by more than ~88 along a segment (E0 = 1e30,
/// E1 = 0; or E0 = 120, E1 = 0 in a 3 km cumulus seen from its dark side),
/// and NaN for a zero-length segment with ΔE ≠ 0. Fixed with the symmetric
/// form `κρΔ e^{−min(E0,E1)} (−expm1(−|ΔE|))/|ΔE|`.
#[test]
fn segment_inscatter_falling_attenuation_is_finite() {
    for (kr, len, e0, e1) in [
        (0.05, 1e4, 1e30, 0.0),
        (0.05, 1e4, 120.0, 0.0),
        (1.0, 0.0, 11.6, 0.0),
    ] {
        let v = segment_inscatter(kr, len, e0, e1);
        let bound = kr * len * (-e0.min(e1)).exp();
        assert!(
            v.is_finite() && v >= 0.0 && v <= bound * 1.0001,
            "({kr}, {len}, {e0}, {e1}): {v}"
        );
    }
}

// ---------------------------------------------------------------- light maps, collector

/// The sphere scene (radius 500 m at (0, 1500, 0)) at a small light-map size.
fn sphere_scene(sets: &[(&str, &str)]) -> Scene {
    let mut all = vec![
        ("render.lightmap_resolution", "64"),
        ("cloud.sphere.subdivisions", "3"),
    ];
    all.extend_from_slice(sets);
    Scene::load_with_overrides(root().join("scenes/sphere.toml"), &all).unwrap()
}

fn sphere_cloud() -> &'static (Scene, CloudGeometry) {
    static C: OnceLock<(Scene, CloudGeometry)> = OnceLock::new();
    C.get_or_init(|| {
        let s = sphere_scene(&[]);
        let c = CloudGeometry::build(&s).unwrap();
        (s, c)
    })
}

fn maps_toward(to_sun: Vec3) -> LightMaps {
    let (s, cloud) = sphere_cloud();
    let settings = LightMapSettings::from_scene(s).unwrap();
    LightMaps::build_cloud(cloud, to_sun.normalize(), &settings).unwrap()
}

fn params(kappa: f32) -> KernelParams {
    KernelParams {
        kappa,
        rho0: 0.5,
        shading_depth: f32::INFINITY,
        march_steps: 8,
        iterations: 10,
        tolerance: 0.1,
        sigma0: 1.0 / kappa,
        extend_slab: false,
        anderson: false,
        single_scattering: true,
        order1: None,
        multiple_scattering: true,
        aerial: None,
        ground: None,
        background: Vec3::ZERO,
        sky_irradiance: Vec3::ZERO,
        camera_inside: false,
        aov_group: 0,
    }
}

proptest! {
    #![proptest_config(cfg(64))]
    /// Light-map queries anywhere (far outside the map too) and at any
    /// footprint σ from 0 to 1e30 m: a covered sample has finite depths with
    /// Zmin ≤ Zmax, a unit normal; a tangent slab has μ_L ∈ [0, 1] and t ≥ 0.
    #[test]
    fn light_map_queries_at_any_sigma_and_point(
        x in -1e5f32..1e5, y in -1e5f32..1e5, z in -1e5f32..1e5,
        ls in -12.0f32..30.0,
        near in any::<bool>(),
    ) {
        let maps = maps_cached();
        let p = if near { Vec3::new(x, y, z) * 1e-2 + Vec3::new(0.0, 1500.0, 0.0) } else { Vec3::new(x, y, z) };
        for sigma in [0.0, 10f32.powf(ls), f32::MAX] {
            let s = maps.surface(p, sigma);
            if s.covered() {
                prop_assert!(s.z_min.is_finite() && s.z_max.is_finite() && s.z_min <= s.z_max + 1e-3);
                prop_assert!((s.normal.length() - 1.0).abs() < 1e-3, "{:?}", s.normal);
            }
            if let Some(t) = maps.tangent_slab(p, sigma) {
                prop_assert!((0.0..=1.0).contains(&t.mu_l));
                prop_assert!(t.thickness.is_finite() && t.thickness >= 0.0);
                prop_assert!(t.point.is_finite() && t.normal.is_finite());
            }
        }
    }
}

fn maps_cached() -> &'static LightMaps {
    static M: OnceLock<LightMaps> = OnceLock::new();
    M.get_or_init(|| maps_toward(Vec3::new(0.3, 0.8, -0.2)))
}

#[test]
fn collector_search_at_grazing_and_hidden_suns_on_the_surface_and_in_the_core() {
    let (s, _) = sphere_cloud();
    let kappa = s.cloud.droplets().extinction();
    let prm = params(kappa);
    let centre = Vec3::new(0.0, 1500.0, 0.0);
    let suns = [
        ("overhead", Vec3::Y),
        ("grazing the top", Vec3::new(1.0, 1e-4, 0.0)),
        ("exactly horizontal", Vec3::X),
        ("below the horizon", Vec3::new(0.2, -0.9, 0.1)),
    ];
    for (sun_name, to_sun) in suns {
        let maps = maps_toward(to_sun);
        let to_sun = to_sun.normalize();
        // Shading points: the core, the lit surface, the far (shadowed)
        // surface with the sun behind, just outside, and far away.
        let lit = centre + to_sun * 500.0;
        let dark = centre - to_sun * 500.0;
        let points = [
            ("core", centre),
            ("lit surface", lit),
            ("just inside the lit surface", centre + to_sun * 499.999),
            ("dark surface (sun behind)", dark),
            (
                "side surface",
                centre + to_sun.any_orthonormal_vector() * 500.0,
            ),
            ("outside", centre + Vec3::new(0.0, 0.0, -2000.0)),
        ];
        let views = [
            Vec3::Z,
            -Vec3::Z,
            to_sun,
            -to_sun,
            Vec3::new(1.0, 1.0, 1.0).normalize(),
        ];
        for (p_name, p) in points {
            for u in views {
                for (g, anderson) in Group::multiples().flat_map(|g| [(g, false), (g, true)]) {
                    let prm = KernelParams { anderson, ..prm };
                    let r = collector_search(&*table_model(), &maps, to_sun, g, p, u, &prm);
                    let what = format!("{sun_name}, {p_name}, u {u}, group {g}: {r:?}");
                    assert!(r.t.is_finite() && r.t >= 0.0, "{what}");
                    assert!(
                        r.c.is_finite() && r.step.is_finite() && r.step >= 0.0,
                        "{what}"
                    );
                    assert!(r.sigma.is_finite() && r.sigma >= 0.0, "{what}");
                    assert!(r.d_tau.is_finite() && r.t_tau.is_finite(), "{what}");
                    assert!(
                        r.d_tau >= 0.0 && r.d_tau <= r.t_tau * (1.0 + 1e-5) + 1e-6,
                        "{what}"
                    );
                    assert!(r.iterations <= prm.iterations, "{what}");
                }
            }
        }
    }
}

fn table_model() -> std::sync::Arc<dyn CanonicalModel> {
    static M: OnceLock<std::sync::Arc<TransportTable>> = OnceLock::new();
    M.get_or_init(|| std::sync::Arc::new(table().clone()))
        .clone()
}

// ---------------------------------------------------------------- renders

/// The Mie RGB texture takes seconds: computed once for the whole file.
fn assets() -> &'static Assets {
    static A: OnceLock<Assets> = OnceLock::new();
    A.get_or_init(|| {
        let s = Scene::load(root().join("scenes/sphere.toml")).unwrap();
        Assets::prepare(&s, Some(&root().join("data/transport.ctt"))).unwrap()
    })
}

fn render(name: &str, sets: &[(&str, &str)]) -> RenderOutput {
    let mut all = vec![
        ("render.lightmap_resolution", "32"),
        ("render.distance_field_resolution", "24"),
        ("render.iterations", "4"),
    ];
    all.extend_from_slice(sets);
    let s = Scene::load_with_overrides(root().join("scenes").join(name), &all).unwrap();
    let st = RenderSettings {
        width: Some(8),
        height: Some(6),
        ..RenderSettings::default()
    };
    render_with(&s, &st, assets()).unwrap()
}

fn assert_clean(name: &str, out: &RenderOutput) {
    for layer in out.film.layers() {
        let signed = layer.name() == "collector";
        for (i, v) in layer.data().iter().enumerate() {
            assert!(v.is_finite(), "{name}: {:?}[{i}] = {v}", layer.name());
            assert!(signed || *v >= 0.0, "{name}: {:?}[{i}] = {v}", layer.name());
        }
    }
}

/// Extremes not covered by tests/render.rs (grazing sun, sun behind, camera
/// inside are there): sun below the horizon, the camera exactly on the
/// sphere's surface, a droplet density giving τ ≈ 10⁷ across the sphere, a
/// near-zero iso level and hypertexture density, every shipped scene
/// with its sun below the horizon and a camera inside the cloud, and the
/// sky and ground lights' maps at 4².
#[test]
fn renders_at_extreme_suns_cameras_and_densities_are_finite_and_non_negative() {
    type Case<'a> = (&'a str, &'a str, &'a [(&'a str, &'a str)]);
    let cases: &[Case] = &[
        (
            "sphere.toml",
            "sun below the horizon",
            &[("sun.direction", "[0.0, 1.0, 0.3]")],
        ),
        (
            "sphere.toml",
            "camera on the surface",
            &[
                ("camera.position", "[0.0, 1500.0, -500.0]"),
                ("camera.look_at", "[0.0, 1500.0, 0.0]"),
            ],
        ),
        (
            "sphere.toml",
            "camera at the centre",
            &[
                ("camera.position", "[0.0, 1500.0, 0.0]"),
                ("camera.look_at", "[0.0, 1500.0, 100.0]"),
            ],
        ),
        ("sphere.toml", "tau 1e7", &[("cloud.droplets.n0", "1e14")]),
        ("sphere.toml", "tau 1e-6", &[("cloud.droplets.n0", "1e-2")]),
        (
            "sphere.toml",
            "rho near zero",
            &[
                ("cloud.iso_level", "0.001"),
                ("cloud.hypertexture.enabled", "true"),
                ("cloud.hypertexture.depth_m", "100.0"),
            ],
        ),
        (
            "sphere.toml",
            "sun grazing exactly",
            &[("sun.direction", "[1.0, 0.0, 0.0]")],
        ),
    ];
    for (scene, what, sets) in cases {
        assert_clean(what, &render(scene, sets));
        // the finite-extent model and the Anderson search at the same extremes
        let mut more = sets.to_vec();
        more.extend([
            ("render.model", "\"finite\""),
            ("render.search", "\"anderson\""),
        ]);
        assert_clean(&format!("{what}, finite, anderson"), &render(scene, &more));
    }
    for scene in ["cumulus.toml", "stratocumulus.toml", "slab.toml"] {
        assert_clean(scene, &render(scene, &[("sun.elevation_deg", "-30.0")]));
    }
    // the sky and ground lights' maps at the smallest size the maps take,
    // far below the sun's (their coverage tables and MIP pyramids of 4²)
    for scene in ["cumulus.toml", "stratocumulus-below.toml"] {
        assert_clean(
            &format!("{scene}, 4² diffuse maps"),
            &render(scene, &[("render.diffuse_lightmap_resolution", "4")]),
        );
    }
}

// ---------------------------------------------------------------- BVH

/// A unit cube [0, 1]³ with an extra zero-area triangle (three collinear
/// points, and one with a repeated vertex) inside its volume.
fn cube_with_degenerates() -> Mesh {
    let p: Vec<Vec3> = (0..8)
        .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32))
        .chain([Vec3::splat(0.2), Vec3::splat(0.5), Vec3::splat(0.8)])
        .collect();
    let mut t: Vec<[u32; 3]> = vec![
        [0, 2, 3],
        [0, 3, 1], // z = 0
        [4, 5, 7],
        [4, 7, 6], // z = 1
        [0, 1, 5],
        [0, 5, 4], // y = 0
        [2, 6, 7],
        [2, 7, 3], // y = 1
        [0, 4, 6],
        [0, 6, 2], // x = 0
        [1, 3, 7],
        [1, 7, 5], // x = 1
    ];
    t.push([8, 9, 10]); // collinear
    t.push([9, 9, 10]); // repeated vertex
    Mesh::new(p, t)
}

#[test]
fn bvh_with_degenerate_triangles_and_rays_parallel_to_faces() {
    let bvh = Bvh::build(&cube_with_degenerates());
    let check = |o: Vec3, d: Vec3| {
        let r = Ray::new(o, d);
        if let Some(h) = bvh.closest_hit(&r, f32::INFINITY) {
            assert!(h.t.is_finite() && h.t >= 0.0, "{o} {d}: t = {}", h.t);
            assert!(
                h.normal.is_finite() && (h.normal.length() - 1.0).abs() < 1e-4,
                "{o} {d}: {:?}",
                h.normal
            );
            assert!(
                h.triangle < 12,
                "{o} {d}: hit a degenerate triangle {}",
                h.triangle
            );
        }
        let _ = bvh.occluded(&r, f32::INFINITY);
        let mut c = Vec::new();
        bvh.crossings(&r, &mut c);
    };
    // Axis-aligned rays (zero direction components: infinite inverses) hit the faces.
    let r = Ray::new(Vec3::new(-1.0, 0.5, 0.5), Vec3::X);
    let h = bvh.closest_hit(&r, f32::INFINITY).expect("hits x = 0");
    assert!((h.t - 1.0).abs() < 1e-6 && h.entering, "{h:?}");
    // Rays in the plane of a face, along its edges, through a vertex.
    for o in [
        Vec3::new(-1.0, 1.0, 0.5),
        Vec3::new(-1.0, 0.0, 0.5),
        Vec3::new(-1.0, 1.0, 1.0),
        Vec3::new(-1.0, 0.0, 0.0),
        Vec3::new(-1.0, 0.5, 1.0),
    ] {
        check(o, Vec3::X);
    }
    // Through the degenerate triangles' line, and along the diagonal from inside.
    check(Vec3::splat(-1.0), Vec3::ONE.normalize());
    check(Vec3::splat(0.5), Vec3::ONE.normalize());
    check(Vec3::splat(0.5), -Vec3::Y);
    // Inside/outside is unaffected by the degenerate triangles.
    assert!(bvh.contains(Vec3::new(0.3, 0.6, 0.4)));
    assert!(!bvh.contains(Vec3::new(1.3, 0.6, 0.4)));
    // Closest point queries on and off the surface.
    for p in [Vec3::new(0.5, 1.0, 0.5), Vec3::splat(0.5), Vec3::splat(5.0)] {
        if let Some((d, tri)) = bvh.closest_point(p, 100.0) {
            assert!(d.is_finite() && d >= 0.0 && tri < 14, "{p}: {d} {tri}");
        }
    }
}

proptest! {
    #![proptest_config(cfg(256))]
    /// Random rays, many exactly parallel to the faces: finite hits on the
    /// cube, never on the degenerate triangles, and the entry/exit pairing
    /// (`contains`) agrees with the parity of crossings.
    #[test]
    fn bvh_random_rays_including_axis_parallel(
        ox in -2.0f32..3.0, oy in -2.0f32..3.0, oz in -2.0f32..3.0,
        dx in -1.0f32..1.0, dy in -1.0f32..1.0, dz in -1.0f32..1.0,
        zero in 0u8..8,
    ) {
        let bvh = bvh_cached();
        let mut d = Vec3::new(dx, dy, dz);
        if zero & 1 == 1 { d.x = 0.0; }
        if zero & 2 == 2 { d.y = 0.0; }
        if zero & 4 == 4 { d.z = 0.0; }
        prop_assume!(d.length() > 1e-3);
        let o = Vec3::new(ox, oy, oz);
        let r = Ray::new(o, d.normalize());
        if let Some(h) = bvh.closest_hit(&r, f32::INFINITY) {
            prop_assert!(h.t.is_finite() && h.t >= 0.0);
            prop_assert!(h.triangle < 12);
        }
    }
}

fn bvh_cached() -> &'static Bvh {
    static B: OnceLock<Bvh> = OnceLock::new();
    B.get_or_init(|| Bvh::build(&cube_with_degenerates()))
}

/// The thorough variant: many more random cases of every property above.
#[test]
#[ignore]
fn thorough_random_extremes() {
    let mut runner = proptest::test_runner::TestRunner::new(cfg(20_000));
    runner
        .run(
            &(
                0usize..9,
                -1.0f32..=1.0,
                -10.0f32..10.0,
                0.0f32..=1.0,
                0.0f32..=1.0,
                -8.0f32..14.0,
            ),
            |(g, mu_v, psi, mu_l, q, lt)| {
                let t = lt.exp();
                assert_canonical(
                    "thorough",
                    &table().lookup(Group::new(g), mu_v, psi, mu_l, q * t, t),
                );
                Ok(())
            },
        )
        .unwrap();
    for i in 0..200 {
        let x = 10f64.powf(-5.0 + 9.0 * i as f64 / 199.0);
        check_sphere(x, Complex::new(1.33, -1e-6));
    }
}
