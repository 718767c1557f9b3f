//! The finite-extent model's coverage (`render.model = "finite"`,
//! `lightmaps::coverage`, `shader::lightmap::lateral_coverage`): the share
//! of a collector, an isotropic Gaussian of RMS radius σ, that falls on the
//! cloud as the light sees it, from a summed-area table of the level-0
//! coverage with zero outside the map.

use cloudref::geometry::generate::box_mesh;
use cloudref::lightmaps::{CoverageSat, LightMapSettings, LightMaps, NormalMode};
use cloudref::shader::lightmap::{LightView, COVERAGE_BOXES};
use glam::Vec3;

/// Φ(x), the standard normal CDF (erf by Abramowitz & Stegun 7.1.26,
/// |ε| ≤ 1.5·10⁻⁷).
fn phi(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.3275911 * z);
    let poly = t
        * (0.254829592
            + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
    let erf = 1.0 - poly * (-z * z).exp();
    if x >= 0.0 {
        0.5 * (1.0 + erf)
    } else {
        0.5 * (1.0 - erf)
    }
}

/// A map of `n × n` texels of 1 m seen along −z, with the coverage `a`.
fn synthetic(n: usize, a: impl Fn(usize, usize) -> f32) -> CoverageSat {
    let view = LightView {
        origin: Vec3::ZERO,
        x_axis: Vec3::X,
        y_axis: Vec3::Y,
        z_axis: -Vec3::Z,
        to_sun: Vec3::Z,
        inv_extent_x: 1.0 / n as f32,
        inv_extent_y: 1.0 / n as f32,
        inv_texel: 1.0,
    };
    CoverageSat::from_coverage(view, n, n, a)
}

#[test]
fn the_box_mixture_is_the_gaussian_edge_response() {
    let w: f32 = COVERAGE_BOXES.iter().map(|b| b.1).sum();
    assert_eq!(w, 1.0, "the weights sum to 1 exactly");
    // a half-plane at signed distance x (in units of s) from the centre
    let mut worst = 0.0f64;
    for k in -5000..=5000 {
        let x = k as f64 * 1e-3;
        let m: f64 = COVERAGE_BOXES
            .iter()
            .map(|&(b, w)| w as f64 * ((x + b as f64) / (2.0 * b as f64)).clamp(0.0, 1.0))
            .sum();
        worst = worst.max((m - phi(x)).abs());
    }
    assert!(worst < 0.0074, "edge response off Φ by {worst}");
}

#[test]
fn a_half_plane_gives_the_gaussian_share() {
    // covered for x < 256 m
    let sat = synthetic(512, |i, _| (i < 256) as u32 as f32);
    let sigma = 40.0f32;
    let s = sigma as f64 / std::f64::consts::SQRT_2;
    for d in [-90.0f32, -45.0, -20.0, -7.5, 0.0, 7.5, 20.0, 45.0, 90.0] {
        let c = Vec3::new(256.0 + d, 256.0, 3.0);
        let got = sat.lateral_coverage(c, sigma) as f64;
        let want = phi(-(d as f64) / s);
        assert!(
            (got - want).abs() < 0.0075,
            "{d} m from the edge: {got} against Φ = {want}"
        );
    }
    // on the edge every box is half covered
    let edge = sat.lateral_coverage(Vec3::new(256.0, 256.0, 0.0), sigma);
    assert!((edge - 0.5).abs() < 1e-6, "on the edge: {edge}");
}

#[test]
fn inside_outside_and_the_map_border() {
    let sat = synthetic(512, |_, _| 1.0);
    let c = Vec3::new(256.0, 256.0, 0.0);
    assert!((sat.lateral_coverage(c, 30.0) - 1.0).abs() < 1e-6);
    // the map holds the whole cloud: beyond it there is none
    assert_eq!(
        sat.lateral_coverage(Vec3::new(-400.0, 256.0, 0.0), 30.0),
        0.0
    );
    assert_eq!(
        sat.lateral_coverage(Vec3::new(256.0, 2000.0, 0.0), 30.0),
        0.0
    );
    // the map's corner: a quarter of every box
    let corner = sat.lateral_coverage(Vec3::new(0.0, 0.0, 0.0), 30.0);
    assert!((corner - 0.25).abs() < 1e-6, "corner {corner}");
    // a collector much wider than the map sees the map's share of it
    let wide = sat.lateral_coverage(c, 1e5);
    assert!(wide > 0.0 && wide < 1e-3, "σ = 100 km: {wide}");
}

#[test]
fn sub_texel_collectors_stay_exact_far_from_the_origin() {
    // 4096² covered texels: node values up to 2²⁴, still integers in f32;
    // a box of 0.01 texel near the far corner reads the texel's coverage
    let n = 4096;
    let sat = synthetic(n, |i, j| ((i / 7 + j / 5) % 2) as f32);
    for (x, y) in [
        (4000.5f32, 4090.5f32),
        (4001.5, 4090.5),
        (3.5, 2.5),
        (4095.9, 4095.9),
    ] {
        let want = ((x as usize / 7 + y as usize / 5) % 2) as f32;
        let got = sat.lateral_coverage(Vec3::new(x, y, 0.0), 0.01);
        assert!(
            (got - want).abs() < 2e-3,
            "({x}, {y}): {got} against {want}"
        );
    }
    let total = sat.nodes.texels.last().unwrap()[0];
    let count: usize = (0..n)
        .flat_map(|j| (0..n).map(move |i| (i / 7 + j / 5) % 2))
        .sum();
    assert_eq!(
        total, count as f32,
        "the last node counts every covered texel"
    );
}

#[test]
fn non_finite_and_extreme_inputs_stay_in_zero_one() {
    let sat = synthetic(64, |i, _| (i < 32) as u32 as f32);
    let c = Vec3::new(32.0, 32.0, 0.0);
    for sigma in [0.0f32, -5.0, 1e-30, 1e30, f32::INFINITY, f32::NAN] {
        let v = sat.lateral_coverage(c, sigma);
        assert!((0.0..=1.0).contains(&v), "σ = {sigma}: {v}");
    }
    for c in [
        Vec3::splat(f32::NAN),
        Vec3::new(f32::INFINITY, 0.0, 0.0),
        Vec3::new(f32::NEG_INFINITY, 1e30, 0.0),
    ] {
        let v = sat.lateral_coverage(c, 10.0);
        assert!((0.0..=1.0).contains(&v), "c = {c}: {v}");
    }
}

#[test]
fn a_box_one_kilometre_wide_keeps_the_gaussian_share_of_a_wide_collector() {
    // The 1 km box lit from overhead: its light-view coverage is the 1 km
    // square, so a collector of RMS radius σ at the centre keeps
    // erf(500 m / σ)² of its entry points (per axis s = σ/√2).
    let mesh = box_mesh(
        Vec3::new(-500.0, 1000.0, -500.0),
        Vec3::new(500.0, 2000.0, 500.0),
    );
    let set = LightMapSettings {
        width: 256,
        height: 256,
    };
    let maps = LightMaps::build_mesh(&mesh, Vec3::Y, &set, NormalMode::Smooth, None).unwrap();
    let sat = CoverageSat::build(&maps);
    let covered = maps.pyramid().levels()[0]
        .texels
        .iter()
        .map(|t| t[cloudref::shader::lightmap::channel::A] as f64)
        .sum::<f64>();
    assert_eq!(sat.nodes.texels.last().unwrap()[0] as f64, covered);
    for sigma in [100.0f32, 300.0, 822.0, 2000.0] {
        let got = sat.lateral_coverage(Vec3::new(0.0, 2000.0, 0.0), sigma) as f64;
        let s = sigma as f64 / std::f64::consts::SQRT_2;
        let axis = 2.0 * phi(500.0 / s) - 1.0;
        let want = axis * axis;
        assert!(
            (got - want).abs() < 0.015,
            "σ = {sigma} m: {got} against {want}"
        );
    }
}

/// The kernel's coverage reads the per-cell table (`CoverageSat::cells`,
/// one 16-byte entry per box corner) and gives the bits of the
/// specification's form, `lateral_coverage` over the nodes with `sat_box`
/// per box (the GPU kernel's): on 0/1 and fractional coverages, collectors
/// inside, across the edge and outside the map, and σ from below a texel to
/// beyond the map.
#[test]
fn the_cell_table_gives_the_bits_of_the_node_form() {
    use cloudref::shader::lightmap::lateral_coverage;
    type Field = Box<dyn Fn(usize, usize) -> f32>;
    let fields: [(&str, Field); 3] = [
        (
            "disc",
            Box::new(|i, j| {
                let (x, y) = (i as f32 - 70.0, j as f32 - 60.0);
                if x * x + y * y < 2500.0 {
                    1.0
                } else {
                    0.0
                }
            }),
        ),
        (
            "fractional",
            Box::new(|i, j| ((i * 7 + j * 13) % 17) as f32 / 16.0),
        ),
        ("stripes", Box::new(|i, _| (i / 9 % 2) as f32)),
    ];
    let mut n = 0;
    for (name, a) in fields {
        let sat = synthetic(128, a);
        let mut h = 0x9e37_79b9u32;
        let mut next = || {
            h ^= h << 13;
            h ^= h >> 17;
            h ^= h << 5;
            h as f32 / u32::MAX as f32
        };
        for _ in 0..4000 {
            let c = Vec3::new(-40.0 + 208.0 * next(), -40.0 + 208.0 * next(), 10.0);
            let sigma = 0.3 * (1000.0f32).powf(next());
            let spec = lateral_coverage(&sat.view, &sat.nodes, c, sigma);
            let got = sat.lateral_coverage(c, sigma);
            assert_eq!(
                spec.to_bits(),
                got.to_bits(),
                "{name} c {c} σ {sigma}: {spec} vs {got}"
            );
            n += (spec > 0.0 && spec < 1.0) as usize;
        }
    }
    assert!(n > 3000, "{n} partial coverages");
}
