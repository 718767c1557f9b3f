//! The collector renderer against the Monte-Carlo reference, order group by
//! order group, on controlled scenes (`scenes/thick-box.toml`: a 1 km thick
//! box lit from the camera's side, seen from above through a 6° field of
//! view). These pin down where the renderer's bias lives
//! (`docs/validation.md`, *Where the bias lives*):
//!
//! - on an infinite slab every multiple-scattering group agrees with the
//!   truncated-Mie reference (the table, d, t, μ_L, κ and the opacity weight
//!   are consistent); `single` is order 1 of the truncated medium by
//!   default (`render.order1 = "truncated"`) and of the *physical* medium
//!   with the paper's eq. 1;
//! - narrowing the box at a fixed thickness leaves orders ≤ 12 unchanged but
//!   makes the render's group 31+ too bright (the infinite tangent slab keeps
//!   light that a finite cloud loses through its sides), while a box 4× as
//!   wide as thick is already an infinite slab for both;
//! - a cylinder and a sphere of the same light-view coverage get nearly the
//!   same finite-model render, while the sphere's reference is darker in the
//!   high orders: the coverage cannot see a surface that curves away below
//!   the collector;
//! - seen from below (transmission), the low orders agree: the table
//!   interpolates ln T between its ln t nodes (exponentially small values);
//! - the reference's order 1 is the single-scattering integral of a
//!   homogeneous sphere to 0.1 %.
//!
//! 8×6 pixels, 128–256 samples per pixel: ≈ 10 s in release on 2 cores.

use std::path::Path;
use std::sync::OnceLock;

use cloudref::film::Film;
use cloudref::geometry::CloudGeometry;
use cloudref::reference::{render_reference_with, Media, ReferenceSettings, Stop, Walks};
use cloudref::render::{render_with, Assets, RenderSettings};
use cloudref::scene::Scene;
use cloudref::validate::groups::{group_bias, GroupBias, GroupReport};

fn scene(extra: &[(&str, &str)]) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/thick-box.toml");
    let mut sets = vec![("camera.width", "8"), ("camera.height", "6")];
    sets.extend_from_slice(extra);
    Scene::load_with_overrides(path, &sets).unwrap()
}

/// The box's Mie media (they depend only on κ and the droplets, the same for
/// every variant of the scene): index 0 full, 1 truncated.
fn media(truncated: bool) -> &'static Media {
    static M: OnceLock<[Media; 2]> = OnceLock::new();
    let m = M.get_or_init(|| {
        let s = scene(&[]);
        let g = CloudGeometry::build(&s).unwrap();
        [
            Media::from_scene(&s, &g, false).unwrap(),
            Media::from_scene(&s, &g, true).unwrap(),
        ]
    });
    &m[truncated as usize]
}

fn assets() -> &'static Assets {
    static A: OnceLock<Assets> = OnceLock::new();
    A.get_or_init(|| Assets::prepare(&scene(&[]), None).unwrap())
}

fn reference(s: &Scene, spp: u64, truncated: bool) -> Film {
    let g = CloudGeometry::build(s).unwrap();
    // Channel-summed figures (the group sums below add R, G and B): one
    // walk per channel makes the three channels' noise independent, so a
    // sum's standard error per sample is √3 smaller than with one walk for
    // all three (whose channels are nearly fully correlated); the
    // tolerances here are sized on it.
    let set = ReferenceSettings {
        stop: Stop::Spp(spp),
        truncated,
        walks: Walks::PerChannel,
        ..Default::default()
    };
    render_reference_with(s, &g, media(truncated), &set)
        .unwrap()
        .film
}

fn report(extra: &[(&str, &str)], spp: u64, truncated: bool) -> GroupReport {
    let s = scene(extra);
    let r = render_with(&s, &RenderSettings::default(), assets()).unwrap();
    let m = reference(&s, spp, truncated);
    let rep = group_bias(&r.film, &m, 0.01).unwrap();
    println!(
        "{extra:?} ({spp} spp, truncated {truncated}): {} pixels",
        rep.pixels
    );
    for g in &rep.groups {
        println!(
            "  {:>6} render {:10.5} reference {:10.5} ± {:8.5} ratio {:.3}",
            g.group, g.render, g.reference, g.reference_se, g.ratio
        );
    }
    rep
}

fn get<'a>(r: &'a GroupReport, g: &str) -> &'a GroupBias {
    r.group(g).unwrap()
}

/// |ratio − 1| within `tol` plus 3 standard errors of the reference.
fn assert_agrees(g: &GroupBias, tol: f64, what: &str) {
    let se = g.reference_se / g.reference;
    assert!(
        (g.ratio - 1.0).abs() <= tol + 3.0 * se,
        "{what}: group {} ratio {:.4} (reference rel. se {:.4}, tolerance {tol})",
        g.group,
        g.ratio,
        se
    );
}

const MS: [&str; 8] = ["2", "3-4", "5-6", "7-8", "9-12", "13-18", "19-30", "31+"];

fn ms_sums(r: &GroupReport) -> (f64, f64) {
    MS.iter().fold((0.0, 0.0), |(a, b), g| {
        let e = get(r, g);
        (a + e.render, b + e.reference)
    })
}

#[test]
fn infinite_slab_groups_match_the_truncated_reference() {
    let r = report(&[], 256, true);
    assert_eq!(r.pixels, 48, "the whole image is the box's top face");
    for g in MS {
        assert_agrees(get(&r, g), 0.08, "100 km box");
    }
    let (a, b) = ms_sums(&r);
    // Measured 0.990 (16×12, 128 spp: 0.986). A convention error on the
    // path from the table to the pixel (μ_L applied twice: ×0.77; d or t
    // along the light instead of the normal; κ of the truncated medium)
    // moves this sum by ≥ 10 %.
    assert!((a / b - 1.0).abs() < 0.05, "groups 2..31+: {a} vs {b}");
}

/// The render's total (single + groups) over the reference's.
fn total_ratio(r: &GroupReport) -> (f64, f64) {
    let t = get(r, "total");
    (t.ratio, t.reference_se / t.reference)
}

#[test]
fn truncated_order_one_completes_the_decomposition() {
    // `render.order1 = "truncated"` (the default): `single` is order 1 of
    // the tables' truncated medium (plus the forward cone, which this view
    // does not contain), so single + groups count every order once.
    // Measured on the 1 km box: order 1 1.004, total 1.003 (0.970 with
    // the paper's eq. 1); the 500 m slab seen from above: total 0.99.
    let r = report(&[], 128, true);
    assert_agrees(get(&r, "1"), 0.02, "single vs truncated order 1");
    let (t, se) = total_ratio(&r);
    assert!(
        (t - 1.0).abs() < 0.015,
        "1 km box total {t:.4} (rel. se {se:.4})"
    );
    let slab = report(&[("cloud.box.max", "[50000,1500,50000]")], 128, true);
    assert_agrees(
        get(&slab, "1"),
        0.02,
        "500 m slab, single vs truncated order 1",
    );
    let (t, se) = total_ratio(&slab);
    assert!(
        (t - 1.0).abs() < 0.015,
        "500 m slab total {t:.4} (rel. se {se:.4})"
    );
}

#[test]
fn all_lights_single_scattered_complete_order_one() {
    // The sky (toward +y) and ground (toward −y) lights are directional
    // lights of the reference like the sun, so its order 1 holds theirs too.
    // `render.order1_lights = "all"` single-scatters each of them through
    // its own light maps; `"sun"` (the default, paper §8.1) leaves theirs
    // out. Seen from above, the sky's order 1 is backscattering of light
    // from the zenith (the sky is white here, as bright as the sun): measured
    // 1.001 of the reference's order 1 with "all" (total 0.991), 0.479 with
    // "sun" (total 0.968).
    let lights = [
        ("sky.enabled", "true"),
        ("sky.color", "[1.0, 1.0, 1.0]"),
        ("ground_light.enabled", "true"),
        ("ground_light.color", "[0.5, 0.5, 0.5]"),
    ];
    let mut all_lights = lights.to_vec();
    all_lights.push(("render.order1_lights", "\"all\""));
    let all = report(&all_lights, 128, true);
    assert_agrees(get(&all, "1"), 0.02, "all lights, single vs order 1");
    let sun = report(&lights, 128, true);
    let (a, s) = (get(&all, "1"), get(&sun, "1"));
    // the two renders differ by the sky's share alone: the multiple
    // scattering is the same bits
    assert_eq!(get(&all, "31+").render, get(&sun, "31+").render);
    assert!(
        s.ratio < a.ratio - 0.1,
        "sun only {:.3} against all lights {:.3}",
        s.ratio,
        a.ratio
    );
}

#[test]
fn paper_order_one_is_order_one_of_the_physical_medium() {
    // `render.order1 = "paper"`: eq. 1, order 1 of the physical medium
    // (full Mie, full κ) ...
    let paper = [("render.order1", "\"paper\"")];
    let full = report(&paper, 128, false);
    assert_agrees(get(&full, "1"), 0.02, "single vs full-Mie order 1");
    // ... so against the truncated medium's order 1 it is short by the
    // light that crossed forward-cone events before its one wide-angle
    // scattering (measured 0.61 of it), which no table group holds either
    // (groups are truncated orders ≥ 2).
    let trunc = report(&paper, 128, true);
    let g1 = get(&trunc, "1");
    assert!(
        g1.ratio < 0.75 && g1.ratio > 0.5,
        "single / truncated order 1 = {}",
        g1.ratio
    );
}

/// The paper's model and `render.model = "finite"` against one reference
/// of the scene `s`.
fn reports_of(s: &Scene, spp: u64) -> (GroupReport, GroupReport) {
    let m = reference(s, spp, true);
    let mut f = s.clone();
    f.render.model = cloudref::scene::Model::Finite;
    let out = |s: &Scene, name: &str| {
        let r = render_with(s, &RenderSettings::default(), assets()).unwrap();
        let rep = group_bias(&r.film, &m, 0.01).unwrap();
        for g in &rep.groups {
            println!(
                "  {name:>6} {:>6} render {:10.5} reference {:10.5} ± {:8.5} ratio {:.3}",
                g.group, g.render, g.reference, g.reference_se, g.ratio
            );
        }
        rep
    };
    (out(s, "paper"), out(&f, "finite"))
}

#[test]
fn finite_box_bias_is_in_the_high_orders() {
    // 1 km wide, 1 km thick: the reference loses group 31+ light through
    // the sides, the render's infinite tangent slab does not; the finite
    // model removes the light that would have entered beyond the sides.
    let s = scene(&[
        ("cloud.box.min", "[-500,1000,-500]"),
        ("cloud.box.max", "[500,2000,500]"),
    ]);
    let (narrow, finite) = reports_of(&s, 128);
    for g in ["2", "3-4", "5-6", "7-8", "9-12"] {
        assert_agrees(get(&narrow, g), 0.10, "1 km box");
        assert_agrees(get(&finite, g), 0.10, "1 km box, finite model");
    }
    let hi = get(&narrow, "31+");
    // Measured 2.13 at 16×12: more than twice the reference.
    assert!(hi.ratio > 1.6, "1 km box, group 31+ ratio {}", hi.ratio);
    // The finite model: group 31+ measured 1.15 and the total 1.05 at
    // 16×12 (docs/validation.md, *The finite-extent model*).
    let hi = get(&finite, "31+");
    assert!(
        hi.ratio < 1.3,
        "1 km box, finite model, group 31+ ratio {}",
        hi.ratio
    );
    let (t, se) = total_ratio(&finite);
    assert!(
        (t - 1.0).abs() < 0.10 + 3.0 * se,
        "1 km box, finite model, total {t}"
    );
    // 4 km wide: an infinite slab for both (measured 1.001 at 16×12).
    let s = scene(&[
        ("cloud.box.min", "[-2000,1000,-2000]"),
        ("cloud.box.max", "[2000,2000,2000]"),
    ]);
    let (wide, wide_finite) = reports_of(&s, 128);
    assert_agrees(get(&wide, "31+"), 0.05, "4 km box");
    assert_agrees(get(&wide_finite, "31+"), 0.05, "4 km box, finite model");
}

#[test]
fn finite_model_brings_a_sphere_within_fifteen_percent() {
    // The 500 m sphere lit from behind the camera: the paper's model is
    // 1.6× the reference (its tangent slabs keep the high orders a sphere
    // loses through its sides), the finite model 1.09 (16×12).
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/sphere.toml");
    let s =
        Scene::load_with_overrides(path, &[("camera.width", "8"), ("camera.height", "6")]).unwrap();
    let (paper, finite) = reports_of(&s, 128);
    let (p, _) = total_ratio(&paper);
    assert!(p > 1.35, "paper's model: total {p}");
    let (f, se) = total_ratio(&finite);
    assert!((f - 1.0).abs() < 0.15 + 3.0 * se, "finite model: total {f}");
    for g in &MS[..7] {
        let r = get(&finite, g);
        let se = r.reference_se / r.reference;
        assert!(
            r.ratio < 1.5 * (1.0 + 3.0 * se) && r.ratio > (1.0 - 3.0 * se) / 1.5,
            "finite model, group {g}: ratio {} (se {se})",
            r.ratio
        );
    }
    // Group 31+ keeps part of its excess (measured 5.5× → 1.9× here,
    // 4.7× → 1.65× at 16×12): the sphere curves away below the collector,
    // which the light-view coverage does not see.
    let (hp, hf) = (get(&paper, "31+").ratio, get(&finite, "31+").ratio);
    assert!(
        hf < 2.2 && hf < 0.5 * hp,
        "group 31+: {hp} (paper) → {hf} (finite)"
    );
}

#[test]
fn finite_model_leaves_the_infinite_slab_unchanged() {
    // Every collector on the 100 km box lies deep inside the light's
    // coverage: the finite model's factor is 1 to rounding. Measured: the
    // largest change per pixel 1.4·10⁻⁴ (group 3-4, σ = 38 m, under a
    // texel of the light map, where the Gaussian's narrowest boxes are
    // fractions of a cell and round in f32), under 4·10⁻⁵ in the other
    // groups; a collector that reached the box's edge would lose ≥ 10⁻².
    let s = scene(&[]);
    let mut f = s.clone();
    f.render.model = cloudref::scene::Model::Finite;
    let a = render_with(&s, &RenderSettings::default(), assets()).unwrap();
    let b = render_with(&f, &RenderSettings::default(), assets()).unwrap();
    for g in MS {
        let name = format!("group.{g}");
        let la = a.film.layer_by_name(&name).unwrap().data();
        let lb = b.film.layer_by_name(&name).unwrap().data();
        let worst = la
            .iter()
            .zip(lb.iter())
            .map(|(x, y)| (x - y).abs() / x.abs().max(f32::MIN_POSITIVE))
            .fold(0.0f32, f32::max);
        println!("group {g}: largest relative change {worst:.3e}");
        assert!(
            worst <= 5e-4,
            "group {g}: finite changes a pixel by {worst:.3e}"
        );
    }
}

#[test]
fn thick_slab_in_transmission_gets_the_low_orders_right() {
    // The box cut to 500 m (22.6 optical depths, as scenes/slab.toml) seen
    // from 2 km below, the sun above: p on the far face (d = t). T of the
    // low orders falls by decades between t nodes, and the high orders
    // rise and fall again within a factor 2 of t; the lookup interpolates
    // ln T along ln t on 21 nodes a factor 1.32 apart (with the linear rule
    // on the old 6-node grid: group 2 ×309, 3-4 ×20, 5-6 ×15, 7-8 ×8.8,
    // 9-12 ×4.1; with ln T on 11 nodes a factor 1.74 apart 9-12 0.82, 13-18
    // 0.86, 19-30 0.90, total 0.917 against this reference).
    // Measured 1.00, 0.62, 0.79, 0.93, 0.99, 0.91, 0.96, 0.98 for 2 … 31+
    // (3-4 and 5-6 faint: 18 % and 7.5 % reference standard errors), total
    // 0.967 (docs/validation.md, *Transmission through thick slabs*).
    let r = report(
        &[
            ("cloud.box.max", "[50000,1500,50000]"),
            ("camera.position", "[0,-1000,-1500]"),
            ("camera.look_at", "[0,1000,0]"),
        ],
        2048,
        true,
    );
    for g in MS {
        assert_agrees(get(&r, g), 0.10, "500 m slab in transmission");
    }
    let (t, se) = total_ratio(&r);
    assert!(
        (t - 1.0).abs() < 0.05 + 3.0 * se,
        "transmitted total {t:.4} (rel. se {se:.4})"
    );
}

/// The shipped compact fit against the table it was fitted to, on the lit
/// face of a 500 m slab (22.6 optical depths, as `scenes/slab.toml`: every
/// lookup at d = 0, between the t nodes 18.4 and 24.3), both against one
/// reference: the fit's bias within 2 points of the table's, and each
/// group's fit within 10 % of the table's (or 3 reference standard errors
/// of it where the group is faint). Measured with the shipped fit (the
/// far-face taper on groups 9-12 … 31+): bias −0.51 % against the table's
/// −0.91 %, fit/table 0.97–1.03 per group. The paper's form fitted
/// to the same table misses the first: −5.11 %, groups 19-30 and 31+ at
/// 0.929 and 0.923 of the table (its log-Gaussian depth profile is too
/// peaked to hold the lit face of the high orders, `docs/fit.md`).
#[test]
fn fit_keeps_the_table_s_bias_on_a_slab_s_lit_face() {
    let extra = [("cloud.box.max", "[50000,1500,50000]")];
    let s = scene(&extra);
    let m = reference(&s, 512, true);
    let table = group_bias(
        &render_with(&s, &RenderSettings::default(), assets())
            .unwrap()
            .film,
        &m,
        0.01,
    )
    .unwrap();
    let sf = scene(&[extra[0], ("render.transport", "\"fit\"")]);
    let fa = Assets::prepare(&sf, None).unwrap();
    assert!(fa.model.name().starts_with("fit:"), "{}", fa.model.name());
    let fit = group_bias(
        &render_with(&sf, &RenderSettings::default(), &fa)
            .unwrap()
            .film,
        &m,
        0.01,
    )
    .unwrap();
    assert_eq!(table.pixels, 48);
    for g in MS.iter().chain(&["total"]) {
        let (t, f) = (get(&table, g), get(&fit, g));
        println!(
            "  {g:>6} table {:.4} fit {:.4} (reference {:.5} ± {:.5}) fit/table {:.4}",
            t.ratio,
            f.ratio,
            t.reference,
            t.reference_se,
            f.render / t.render
        );
    }
    let (t, f) = (get(&table, "total"), get(&fit, "total"));
    assert!(
        (f.ratio - t.ratio).abs() <= 0.02,
        "lit face of the slab: fit bias {:+.4}, table {:+.4}",
        f.ratio - 1.0,
        t.ratio - 1.0
    );
    for g in MS {
        let (t, f) = (get(&table, g), get(&fit, g));
        let se = t.reference_se / t.render.max(1e-30);
        assert!(
            (f.render / t.render - 1.0).abs() <= 0.10_f64.max(3.0 * se),
            "group {g}: fit/table {:.4} (reference rel. se {:.4})",
            f.render / t.render,
            se
        );
    }
}

#[test]
fn extended_slab_changes_only_points_beyond_the_slab() {
    // On the infinite slab seen from above p is on the lit face (d = 0):
    // `render.slab_depth = "extend"` must give the same bits.
    let a = render_with(&scene(&[]), &RenderSettings::default(), assets()).unwrap();
    let b = render_with(
        &scene(&[("render.slab_depth", "\"extend\"")]),
        &RenderSettings::default(),
        assets(),
    )
    .unwrap();
    assert_eq!(a.film, b.film, "extend changed the slab seen from above");
    // A sphere seen with the sun at 90°: the searches of the terminator
    // reach collectors whose slab is thinner than p is deep, and there
    // the extended slab (p deeper in a thicker slab) gives less light.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/sphere.toml");
    let sets = |extra: &'static str| {
        let mut v = vec![
            ("camera.width", "16"),
            ("camera.height", "12"),
            ("sun.direction", "[1,0,0]"),
        ];
        if !extra.is_empty() {
            v.push(("render.slab_depth", extra));
        }
        Scene::load_with_overrides(&path, &v).unwrap()
    };
    let c = render_with(&sets(""), &RenderSettings::default(), assets()).unwrap();
    let e = render_with(&sets("\"extend\""), &RenderSettings::default(), assets()).unwrap();
    let sum = |f: &Film| -> f64 {
        cloudref::render::ms_group_names()
            .iter()
            .map(|n| {
                let l = f.layer_by_name(&format!("group.{n}")).unwrap();
                l.plane(1).iter().map(|v| *v as f64).sum::<f64>()
            })
            .sum()
    };
    let (sc, se) = (sum(&c.film), sum(&e.film));
    println!("sphere, sun at 90°: groups Σ G clamp {sc:.5}, extend {se:.5}");
    assert!(se <= sc, "extend brightened: {se} > {sc}");
}

/// Order 1 of a homogeneous sphere lit by the sun, seen through the centre
/// of pixel (px, py): the single-scattering integral (eq. 1 of one
/// scattering, exact geometry)
///
///   L₁ = E ∫ κ p(u·s) e^{−κ (x − x_in)} e^{−κ l(x)} dx   over the chord,
///
/// u the eye ray's direction, s the unit vector toward the sun, l(x) the
/// distance from the point at x to the sphere's surface toward the sun; by
/// 64-point Gauss–Legendre quadrature on the chord (the integrand is smooth
/// there: the error is far below 10⁻⁶).
#[allow(clippy::too_many_arguments)]
fn sphere_order1(
    eye: glam::DVec3,
    u: glam::DVec3,
    centre: glam::DVec3,
    radius: f64,
    to_sun: glam::DVec3,
    kappa: f64,
    phase: &dyn cloudref::optics::PhaseFunction,
) -> f64 {
    // chord: |eye + x u − centre| = R
    let oc = eye - centre;
    let b = oc.dot(u);
    let disc = b * b - (oc.length_squared() - radius * radius);
    if disc <= 0.0 {
        return 0.0;
    }
    let (x0, x1) = (-b - disc.sqrt(), -b + disc.sqrt());
    let (nodes, weights) = gauss_legendre(64);
    let p = phase.eval(u.dot(to_sun));
    let mut sum = 0.0;
    for (z, w) in nodes.iter().zip(&weights) {
        let x = x0 + (x1 - x0) * 0.5 * (z + 1.0);
        let q = eye + u * x - centre;
        let bs = q.dot(to_sun);
        let l = -bs
            + (bs * bs - (q.length_squared() - radius * radius))
                .max(0.0)
                .sqrt();
        sum += w * kappa * p * (-kappa * (x - x0) - kappa * l).exp();
    }
    sum * 0.5 * (x1 - x0)
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on P_n).
fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (z * p1 - p0) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() < 1e-15 {
                break;
            }
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

#[test]
fn reference_order_one_matches_the_single_scattering_integral_of_a_sphere() {
    // A 500 m sphere of optical radius 1 (thin: the icosphere's facets,
    // ≤ 5·10⁻⁵ R inside the sphere, change the chords by < 10⁻⁴), the full
    // Mie phase of the default droplets, sun at 90° to the view (scattering
    // angles 82–98°: the side angles), pixel centres only (no jitter).
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/sphere.toml");
    let s = Scene::load_with_overrides(
        path,
        &[
            ("camera.width", "4"),
            ("camera.height", "3"),
            ("camera.fov_deg", "8"),
            ("cloud.sphere.subdivisions", "6"),
            ("sun.direction", "[1,0,0]"),
        ],
    )
    .unwrap();
    let g = CloudGeometry::build(&s).unwrap();
    let kappa = 0.002;
    let phase = cloudref::optics::default_cloud_550nm(0.0)
        .unwrap()
        .phase_full;
    let media = Media::uniform(std::sync::Arc::new(phase.clone()), kappa).unwrap();
    let set = ReferenceSettings {
        stop: Stop::Spp(1 << 17),
        ..Default::default()
    };
    let film = render_reference_with(&s, &g, &media, &set).unwrap().film;
    let cam = cloudref::reference::Camera::from_scene(&s);
    let sp = s.cloud.sphere.as_ref().unwrap();
    let (w, h) = (s.camera.width as usize, s.camera.height as usize);
    let to_sun = s.sun.to_sun().as_dvec3().normalize();
    let e = s.sun.irradiance.as_dvec3();
    let (mut want, mut got, mut var) = (0.0, 0.0, 0.0);
    let layer = film.layer_by_name("group.1").unwrap();
    let layer_var = film.layer_by_name("group.1.var").unwrap();
    for c in 0..3 {
        let (m, v) = (layer.plane(c), layer_var.plane(c));
        for y in 0..h {
            for x in 0..w {
                let u = cam.direction(x as f64 + 0.5, y as f64 + 0.5);
                let l1 = sphere_order1(
                    cam.position,
                    u,
                    sp.center.as_dvec3(),
                    sp.radius as f64,
                    to_sun,
                    kappa,
                    &phase,
                );
                want += e[c] * l1;
                got += m[y * w + x] as f64;
                var += v[y * w + x] as f64;
            }
        }
    }
    let se = var.sqrt() / want;
    println!(
        "sphere order 1: reference {got:.6e} ± {:.6e}, integral {want:.6e}, ratio {:.5} (rel. se {se:.2e})",
        var.sqrt(),
        got / want
    );
    assert!(se < 3e-4, "reference too noisy for the bound: rel. se {se}");
    assert!(
        (got / want - 1.0).abs() < 1e-3,
        "order 1 {got} vs the single-scattering integral {want}"
    );
}

/// `render.order1_attenuation = "density"`: through the Hypertexture the
/// light reaching a point is attenuated by the optical depth of the density
/// itself (an optical-depth map per light), not by κ × the distance below
/// the ρ0 iso-surface, which ignores the partial density above that surface
/// (and the gaps below it). On the cumulus (sun only, 40×30, 64 spp)
/// order 1 is measured 1.284 of the reference's with the depth maps' l,
/// 0.971 with the optical-depth map.
#[test]
fn order_one_through_the_hypertexture_density() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cumulus.toml");
    let base = [
        ("camera.width", "40"),
        ("camera.height", "30"),
        ("sky.enabled", "false"),
        ("ground_light.enabled", "false"),
    ];
    let s = Scene::load_with_overrides(&path, &base).unwrap();
    let g = CloudGeometry::build(&s).unwrap();
    let media = Media::from_scene(&s, &g, true).unwrap();
    let set = ReferenceSettings {
        stop: Stop::Spp(64),
        truncated: true,
        ..Default::default()
    };
    let m = render_reference_with(&s, &g, &media, &set).unwrap().film;
    let a = Assets::prepare(&s, None).unwrap();
    let order1 = |v: &str| {
        let mut sets = base.to_vec();
        sets.push(("render.order1_attenuation", v));
        let s = Scene::load_with_overrides(&path, &sets).unwrap();
        let r = render_with(&s, &RenderSettings::default(), &a).unwrap();
        let rep = group_bias(&r.film, &m, 0.01).unwrap();
        let g1 = get(&rep, "1").clone();
        println!(
            "{v}: order 1 render {:.4} reference {:.4} ± {:.4} ratio {:.3}",
            g1.render, g1.reference, g1.reference_se, g1.ratio
        );
        g1
    };
    let density = order1("\"density\"");
    assert_agrees(&density, 0.05, "order 1 through the density");
    let surface = order1("\"surface\"");
    assert!(
        surface.ratio > 1.15,
        "the depth maps' l should miss the band's partial density: {:.3}",
        surface.ratio
    );
}

/// `tests/data/<name>.toml` at 8×6.
fn data_scene(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(format!("{name}.toml"));
    Scene::load_with_overrides(path, &[("camera.width", "8"), ("camera.height", "6")]).unwrap()
}

#[test]
fn finite_model_cannot_see_a_sphere_curve_away_below_its_top() {
    // A 500 m cylinder and a 500 m sphere, the same disc seen from the
    // overhead sun, both seen from above at their top: the light-view
    // coverage the finite model reads is the same. Measured at 16×12
    // (docs/validation.md, *Where the bias lives*, §5): group 31+ 1.21
    // (cylinder) and 1.54 (sphere); references 101.7 and 90.1.
    let (_, cyl) = reports_of(&data_scene("cylinder"), 256);
    let (_, sph) = reports_of(&data_scene("sphere-top"), 256);
    let (c31, s31) = (get(&cyl, "31+"), get(&sph, "31+"));
    let se = |g: &GroupBias| g.reference_se / g.reference;
    assert!(
        c31.ratio < 1.35 * (1.0 + 3.0 * se(c31)),
        "cylinder, finite model, group 31+ ratio {}",
        c31.ratio
    );
    assert!(
        s31.ratio > 1.35 * (1.0 - 3.0 * se(s31)) && s31.ratio > 1.15 * c31.ratio,
        "sphere, finite model, group 31+ ratio {} (cylinder {})",
        s31.ratio,
        c31.ratio
    );
    // The sphere's reference is darker than the cylinder's, and the
    // render sees less of the difference.
    let (rc, mc) = ms_sums(&cyl);
    let (rs, ms) = ms_sums(&sph);
    assert!(ms < 0.95 * mc, "references: sphere {ms}, cylinder {mc}");
    assert!(
        rs / rc > ms / mc + 0.03,
        "render sphere/cylinder {} against the reference's {}",
        rs / rc,
        ms / mc
    );
}
