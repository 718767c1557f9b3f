//! The collector renderer against the Monte-Carlo reference, order group by
//! order group, on controlled scenes (`scenes/thick-box.toml`: a 1 km thick
//! box lit from the camera's side, seen from above through a 6° field of
//! view). These pin down where the renderer's bias lives
//! (`docs/validation.md`, *Where the bias lives*):
//!
//! - on an infinite slab every multiple-scattering group agrees with the
//!   truncated-Mie reference (the table, d, t, μ_L, κ and the opacity weight
//!   are consistent), and `single` is order 1 of the *physical* medium;
//! - narrowing the box at a fixed thickness leaves orders ≤ 12 unchanged but
//!   makes the render's group 31+ too bright (the infinite tangent slab keeps
//!   light that a finite cloud loses through its sides), while a box 4× as
//!   wide as thick is already an infinite slab for both;
//! - seen from below (transmission), the totals agree but the low orders are
//!   far too bright: the table's linear interpolation between its ln t
//!   nodes of exponentially small values.
//!
//! 8×6 pixels, 128–256 samples per pixel: ≈ 10 s in release on 2 cores.

use std::path::Path;
use std::sync::OnceLock;

use cloudref::film::Film;
use cloudref::geometry::CloudGeometry;
use cloudref::reference::{render_reference_with, Media, ReferenceSettings, Stop};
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
    let set = ReferenceSettings {
        stop: Stop::Spp(spp),
        truncated,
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

#[test]
fn single_scattering_is_order_one_of_the_physical_medium() {
    let full = report(&[], 128, false);
    assert_agrees(get(&full, "1"), 0.02, "single vs full-Mie order 1");
    // Against the truncated medium's order 1 the render's `single` is short
    // by the light that crossed forward-cone events before its one
    // wide-angle scattering (measured 0.61 of it): that light is in no
    // table group either (groups are truncated orders ≥ 2).
    let trunc = report(&[], 128, true);
    let g1 = get(&trunc, "1");
    assert!(
        g1.ratio < 0.75 && g1.ratio > 0.5,
        "single / truncated order 1 = {}",
        g1.ratio
    );
}

#[test]
fn finite_box_bias_is_in_the_high_orders() {
    // 1 km wide, 1 km thick: the reference loses group 31+ light through
    // the sides, the render's infinite tangent slab does not.
    let narrow = report(
        &[
            ("cloud.box.min", "[-500,1000,-500]"),
            ("cloud.box.max", "[500,2000,500]"),
        ],
        128,
        true,
    );
    for g in ["2", "3-4", "5-6", "7-8", "9-12"] {
        assert_agrees(get(&narrow, g), 0.10, "1 km box");
    }
    let hi = get(&narrow, "31+");
    // Measured 2.13 at 16×12: more than twice the reference.
    assert!(hi.ratio > 1.6, "1 km box, group 31+ ratio {}", hi.ratio);
    // 4 km wide: an infinite slab for both (measured 1.001 at 16×12).
    let wide = report(
        &[
            ("cloud.box.min", "[-2000,1000,-2000]"),
            ("cloud.box.max", "[2000,2000,2000]"),
        ],
        128,
        true,
    );
    assert_agrees(get(&wide, "31+"), 0.05, "4 km box");
}

#[test]
fn thick_slab_in_transmission_interpolates_low_orders_badly() {
    // The box cut to 500 m (22.6 optical depths, as scenes/slab.toml) seen
    // from 2 km below, the sun above: p on the far face (d = t). The
    // transmitted total is right, but the table's orders 2–8 (values that
    // fall by decades between its ln t nodes 13.9 and 42.2, interpolated
    // linearly) are far too bright.
    let r = report(
        &[
            ("cloud.box.max", "[50000,1500,50000]"),
            ("camera.position", "[0,-1000,-1500]"),
            ("camera.look_at", "[0,1000,0]"),
        ],
        128,
        true,
    );
    let (a, b) = ms_sums(&r);
    assert!((a / b - 1.0).abs() < 0.25, "transmitted total {a} vs {b}");
    let low = get(&r, "3-4");
    assert!(
        low.render > 10.0 * low.reference,
        "group 3-4 in transmission: {} vs {}",
        low.render,
        low.reference
    );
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
