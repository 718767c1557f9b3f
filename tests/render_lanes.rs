//! The lane-parallel (lockstep) code of the per-pixel kernel against its
//! scalar reference, bit for bit: `TransportTable::lookup_lanes` against
//! `TransportTable::lookup` per lane, and `collector_search_groups` (8 groups
//! in lockstep, the renderer's path) against `collector_search` per group
//! (the path `cloudref converge` observes) — and its masked form
//! (`render.ms_stride`) on the lanes it searches —, over random and extreme inputs:
//! uncovered texels, σ₀ = 0, grazing and horizontal light, the iteration cap
//! at 1, 2 and 10, the table and a model seen only through the trait.

use std::path::Path;
use std::sync::OnceLock;

use cloudref::geometry::CloudGeometry;
use cloudref::lightmaps::{LightMapSettings, LightMaps};
use cloudref::render::kernel::{
    collector_search, collector_search_groups, collector_search_groups_masked, CollectorResult,
    KernelParams,
};
use cloudref::render::{Frame, RenderSettings};
use cloudref::scene::Scene;
use cloudref::transport::table::LookupArgs;
use cloudref::transport::{Canonical, CanonicalModel, Group, TransportTable};
use glam::Vec3;
use proptest::prelude::*;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn table() -> &'static TransportTable {
    static T: OnceLock<TransportTable> = OnceLock::new();
    T.get_or_init(|| TransportTable::load(&root().join("data/transport.ctt")).unwrap())
}

/// The table seen only through the trait's required methods (the default
/// `lookup_lanes`): the kernel's path for models other than the raw table.
struct Opaque(&'static TransportTable);

impl CanonicalModel for Opaque {
    fn lookup(&self, g: Group, mu_v: f32, psi_v: f32, mu_l: f32, d: f32, t: f32) -> Canonical {
        self.0.lookup(g, mu_v, psi_v, mu_l, d, t)
    }
    fn name(&self) -> &str {
        "opaque table"
    }
}

fn cfg(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

fn canon_bits(c: &Canonical) -> [u32; 4] {
    [c.t, c.cx, c.cz, c.sigma].map(f32::to_bits)
}

fn result_bits(r: &CollectorResult) -> Vec<u32> {
    let f = [r.t, r.step, r.c.x, r.c.y, r.c.z, r.sigma, r.d_tau, r.t_tau];
    let mut v: Vec<u32> = f.iter().map(|x| x.to_bits()).collect();
    v.push(r.iterations);
    v.push(r.converged as u32);
    v
}

fn check_lanes(args: &[LookupArgs; 8], active: u32) {
    let t = table();
    let lanes = t.lookup_lanes(args, active);
    for (l, a) in args.iter().enumerate() {
        let want = if active & (1 << l) != 0 {
            t.lookup(a.group, a.mu_v, a.psi_v, a.mu_l, a.d_tau, a.t_tau)
        } else {
            Canonical::default()
        };
        assert_eq!(
            canon_bits(&lanes[l]),
            canon_bits(&want),
            "lane {l} of {args:?} (active {active:#b}): {:?} vs {want:?}",
            lanes[l]
        );
    }
}

fn lookup_args() -> impl Strategy<Value = LookupArgs> {
    (
        0usize..=10,
        -1.5f32..1.5,
        prop_oneof![-3.2f32..3.2, -40.0f32..40.0],
        -0.5f32..1.5,
        prop_oneof![Just(0.0f32), -5.0f32..300.0],
        prop_oneof![Just(0.0f32), -1.0f32..1e4],
    )
        .prop_map(|(group, mu_v, psi_v, mu_l, d_tau, t_tau)| LookupArgs {
            group: Group::new(group),
            mu_v,
            psi_v,
            mu_l,
            d_tau,
            t_tau,
        })
}

proptest! {
    #![proptest_config(cfg(400))]
    #[test]
    fn lookup_lanes_equal_scalar_lookups_bit_for_bit(
        args in proptest::array::uniform8(lookup_args()),
        active in 0u32..256,
    ) {
        check_lanes(&args, active);
    }
}

#[test]
fn lookup_lanes_at_axis_ends_and_non_finite_inputs() {
    let specials = [
        0.0f32,
        -0.0,
        1.0,
        -1.0,
        std::f32::consts::PI,
        -std::f32::consts::PI,
        1e-30,
        1e30,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
    ];
    for (i, &x) in specials.iter().enumerate() {
        let mut args = [LookupArgs::default(); 8];
        for (l, a) in args.iter_mut().enumerate() {
            let y = specials[(i + l) % specials.len()];
            *a = LookupArgs {
                group: Group::multiple(l),
                mu_v: x,
                psi_v: y,
                mu_l: x,
                d_tau: y.abs(),
                t_tau: x.abs(),
            };
        }
        check_lanes(&args, 0xff);
        check_lanes(&args, 0b1010_0101);
    }
}

/// The cumulus (Hypertexture: a noisy surface, uncovered texels inside the
/// mesh's shadow) with maps toward its sun, overhead, grazing and horizontal,
/// and the scene's kernel uniforms (taken from `Frame::prepare`, so a field
/// added to `KernelParams` keeps this file compiling).
type Fixture = (CloudGeometry, KernelParams, Vec<(Vec3, LightMaps)>);

fn cumulus() -> &'static Fixture {
    static C: OnceLock<Fixture> = OnceLock::new();
    C.get_or_init(|| {
        let s = Scene::load(root().join("scenes/cumulus.toml")).unwrap();
        let cloud = CloudGeometry::build(&s).unwrap();
        let settings = RenderSettings {
            width: Some(8),
            height: Some(6),
            ..RenderSettings::default()
        };
        let frame = Frame::prepare(&s, &settings, &cloud).unwrap();
        let lm = LightMapSettings::from_scene(&s).unwrap();
        let mut maps = vec![(frame.sun.1, frame.sun.0.clone())];
        maps.extend(frame.sky.as_ref().map(|(m, _)| (Vec3::Y, m.clone())));
        for d in [Vec3::new(1.0, 1e-4, 0.0).normalize(), Vec3::X] {
            maps.push((d, LightMaps::build_cloud(&cloud, d, &lm).unwrap()));
        }
        assert_eq!(maps.len(), 4, "the cumulus has its sky light on");
        (cloud, frame.params, maps)
    })
}

fn params(iterations: u32, sigma0: f32, tolerance: f32) -> KernelParams {
    let mut prm = cumulus().1;
    prm.iterations = iterations;
    prm.sigma0 = sigma0;
    prm.tolerance = tolerance;
    prm
}

fn check_search(model: &dyn CanonicalModel, k: usize, p: Vec3, u: Vec3, prm: &KernelParams) {
    let (_, _, maps) = cumulus();
    let (to_light, m) = &maps[k];
    let lanes = collector_search_groups(model, m, *to_light, p, u, prm);
    // `render.ms_stride`'s masked search: a mask from the inputs' bits
    let mask = (p.x.to_bits() ^ p.z.to_bits().rotate_left(7) ^ u.y.to_bits()) & 0xff;
    let masked = collector_search_groups_masked(model, m, *to_light, p, u, prm, mask);
    for (g, r) in lanes.iter().enumerate() {
        let want = collector_search(model, m, *to_light, Group::multiple(g), p, u, prm);
        assert_eq!(
            result_bits(r),
            result_bits(&want),
            "{} light {k}, group {g}, p {p}, u {u}, {prm:?}: {r:?} vs {want:?}",
            model.name()
        );
        // a searched lane is the full search's; the others did not run
        let want = if mask & (1 << g) != 0 {
            want
        } else {
            CollectorResult::default()
        };
        assert_eq!(
            result_bits(&masked[g]),
            result_bits(&want),
            "masked {mask:#b}: light {k}, group {g}, p {p}, u {u}, {prm:?}"
        );
    }
}

fn unit(v: Vec3) -> Vec3 {
    let u = v.normalize_or_zero();
    if u == Vec3::ZERO {
        Vec3::Z
    } else {
        u
    }
}

proptest! {
    #![proptest_config(cfg(48))]
    #[test]
    fn lockstep_search_equals_the_per_group_search_bit_for_bit(
        k in 0usize..4,
        f in proptest::array::uniform3(-0.1f32..1.1),
        v in proptest::array::uniform3(-1.0f32..1.0),
        iterations in prop_oneof![Just(1u32), Just(2u32), Just(10u32), 3u32..16],
        sigma0 in prop_oneof![Just(0.0f32), 1.0f32..3000.0],
        tolerance in prop_oneof![Just(0.0f32), Just(0.1f32), 0.01f32..1.0],
        anderson in proptest::bool::ANY,
    ) {
        let b = cumulus().0.bvh().bounds();
        let p = b.0 + (b.1 - b.0) * Vec3::from(f);
        let u = unit(Vec3::from(v));
        let mut prm = params(iterations, sigma0, tolerance);
        prm.anderson = anderson;
        check_search(table(), k, p, u, &prm);
        check_search(&Opaque(table()), k, p, u, &prm);
    }
}

#[test]
fn lockstep_search_on_the_surface_and_outside_the_cloud() {
    // The scene's own uniforms (10 iterations, its σ₀ and tolerance).
    let (cloud, prm, maps) = cumulus();
    let b = cloud.bvh().bounds();
    let centre = (b.0 + b.1) * 0.5;
    for (k, (to_light, _)) in maps.iter().enumerate() {
        let to_light = *to_light;
        // Points along the light through the centre: above the lit surface,
        // through it, in the core, beyond the dark side; and far outside.
        for i in -4..=12 {
            let p = centre + to_light * (i as f32 * 250.0);
            for u in [
                Vec3::Y,
                -Vec3::Y,
                to_light,
                -to_light,
                unit(Vec3::new(1.0, -0.3, 0.5)),
            ] {
                check_search(table(), k, p, u, prm);
                // render.search = "anderson": its 8 lanes are its per-group
                // searches too
                let mut a = *prm;
                a.anderson = true;
                check_search(table(), k, p, u, &a);
            }
        }
        check_search(table(), k, b.1 + Vec3::splat(5000.0), Vec3::Z, prm);
    }
}

// ---------------------------------------------------------------------------
// The struct-of-arrays stages of the lockstep search against their scalar
// references, bit for bit: the 8-lane tangent-slab query (light-space
// transform, LOD, taps, trilinear gathers, resolve, μ_L, slab), the 8-lane
// LOD and atan2, on the cumulus maps and on a synthetic map built to hit the
// edges (no cover, partial cover, normals that cancel, μ_L = 0, clamped
// texture coordinates, the LOD at 0, at integers and at the top level).

use cloudref::lightmaps::{sampler, LightFrame, TangentSlab, Texel};
use cloudref::render::kernel::atan2_f32;
use cloudref::shader::lightmap::Slab;
use cloudref::shader::{Lanes, V3};

/// The renderer's 8 lanes (one per order group).
type L8 = Lanes<8>;

fn slab_bits(s: &TangentSlab) -> [u32; 8] {
    [
        s.point.x,
        s.point.y,
        s.point.z,
        s.normal.x,
        s.normal.y,
        s.normal.z,
        s.mu_l,
        s.thickness,
    ]
    .map(f32::to_bits)
}

fn lane_bits(s: &Slab<L8>, l: usize) -> [u32; 8] {
    [
        s.point.x.0[l],
        s.point.y.0[l],
        s.point.z.0[l],
        s.normal.x.0[l],
        s.normal.y.0[l],
        s.normal.z.0[l],
        s.mu_l.0[l],
        s.thickness.0[l],
    ]
    .map(f32::to_bits)
}

/// The 8-lane `tangent_slabs` against the scalar `tangent_slab` per lane;
/// returns how many active lanes were covered (so callers can assert both
/// cases occur).
fn check_slab_lanes(m: &LightMaps, c: &[Vec3; 8], sigma: &[f32; 8], active: u32) -> usize {
    let cl = V3::new(
        Lanes(c.map(|v| v.x)),
        Lanes(c.map(|v| v.y)),
        Lanes(c.map(|v| v.z)),
    );
    let lanes = m.tangent_slabs::<L8>(cl, Lanes(*sigma), active);
    let mut covered = 0;
    for l in 0..8 {
        if active & (1 << l) == 0 {
            assert_eq!(
                lanes.covered & (1 << l),
                0,
                "inactive lane {l} reported covered"
            );
            continue;
        }
        let want = m.tangent_slab(c[l], sigma[l]);
        match want {
            Some(s) => {
                covered += 1;
                assert_ne!(
                    lanes.covered & (1 << l),
                    0,
                    "lane {l}: c {} σ {}",
                    c[l],
                    sigma[l]
                );
                assert_eq!(
                    lane_bits(&lanes, l),
                    slab_bits(&s),
                    "lane {l}: c {} σ {}: {lanes:?} vs {s:?}",
                    c[l],
                    sigma[l]
                );
            }
            None => assert_eq!(
                lanes.covered & (1 << l),
                0,
                "lane {l}: c {} σ {} is uncovered in the scalar query",
                c[l],
                sigma[l]
            ),
        }
    }
    covered
}

/// σ values spanning every level: 0, tiny, exact powers of two of the texel
/// (integer LOD: the single-level path), between them, the top level and
/// beyond, ∞ and NaN (caller errors that must still read a valid level).
fn sigmas(texel: f32) -> Vec<f32> {
    let mut v = vec![
        0.0,
        -1.0,
        1e-30,
        f32::MIN_POSITIVE,
        1e30,
        f32::INFINITY,
        f32::NAN,
    ];
    for k in 0..12 {
        let s = texel * (1u32 << k) as f32;
        v.extend([s, s * 1.37, s * 0.999_999]);
    }
    v
}

#[test]
fn tangent_slab_lanes_equal_the_scalar_query_on_the_cumulus_maps() {
    let (cloud, _, maps) = cumulus();
    let b = cloud.bvh().bounds();
    let ext = b.1 - b.0;
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 40) as f32 / (1u64 << 24) as f32
    };
    let (mut covered, mut total) = (0, 0);
    for (_, m) in maps {
        let sig = sigmas(m.frame().texel);
        for k in 0..160 {
            // Inside the bounds, and (every 4th batch) far outside: the
            // texture coordinates clamp to the empty border.
            let spread = if k % 4 == 3 { 3.0 } else { 1.0 };
            let c: [Vec3; 8] = std::array::from_fn(|_| {
                let f = Vec3::new(next(), next(), next()) * (1.0 + 2.0 * spread) - spread;
                b.0 + ext * f
            });
            let sigma: [f32; 8] =
                std::array::from_fn(|_| sig[(next() * sig.len() as f32) as usize]);
            let active = if k % 5 == 0 {
                (next() * 256.0) as u32
            } else {
                0xff
            };
            covered += check_slab_lanes(m, &c, &sigma, active);
            total += active.count_ones() as usize;
        }
    }
    assert!(
        covered > total / 10 && covered < total,
        "{covered} of {total} covered"
    );
}

/// A 16 × 16 map over the unit square seen from straight above (+y), with
/// texels chosen to hit every branch of the resolve: empty, partially
/// covered (A = ½ premultiplied), normals along the sun, normals
/// perpendicular to it (μ_L = 0), normals pointing away (μ_L < 0 → 0),
/// opposite neighbours whose filtered normal cancels (the `to_sun` fallback),
/// and Zmax < Zmin (negative thickness).
fn synthetic_maps(to_sun: Vec3) -> LightMaps {
    let pts = [Vec3::ZERO, Vec3::new(1.0, 1.0, 1.0)];
    let frame = LightFrame::fit(&pts, to_sun, 16, 16).unwrap();
    let texels: Vec<Texel> = (0..256)
        .map(|k| {
            let (i, j) = (k % 16, k / 16);
            let z0 = 0.1 + 0.01 * i as f32;
            let z1 = z0 + 0.05 * j as f32 - 0.2;
            let (a, n) = match (i + 3 * j) % 7 {
                0 => return [0.0; 8],
                1 => (0.5, Vec3::new(0.3, 0.8, 0.1).normalize()),
                2 => (1.0, Vec3::X),
                3 => (1.0, -Vec3::X),
                4 => (1.0, -to_sun),
                5 => (1.0, to_sun),
                _ => (1.0, Vec3::new(-0.2, 0.5, 0.9).normalize()),
            };
            [a * z0, a * z1, 2.0 * a, a, a * n.x, a * n.y, a * n.z, a]
        })
        .collect();
    LightMaps::from_level0(frame, texels, Vec::new()).unwrap()
}

#[test]
fn tangent_slab_lanes_equal_the_scalar_query_at_the_edges() {
    for to_sun in [Vec3::Y, Vec3::new(0.3, 0.9, -0.2).normalize(), Vec3::X] {
        let m = synthetic_maps(to_sun);
        let f = *m.frame();
        let sig = sigmas(f.texel);
        let (mut covered, mut total) = (0, 0);
        // Light-space points on a grid finer than the texels, from outside
        // the map on every side (clamped uv) through every texel centre
        // and edge.
        let n = 48;
        for jy in 0..n {
            for si in 0..sig.len() {
                let c: [Vec3; 8] = std::array::from_fn(|l| {
                    let ix = (jy * 8 + l) % n;
                    let x = (ix as f32 / (n - 1) as f32 * 1.5 - 0.25) * 16.0 * f.texel;
                    let y = (jy as f32 / (n - 1) as f32 * 1.5 - 0.25) * 16.0 * f.texel;
                    f.to_world(Vec3::new(x, y, 0.3))
                });
                let sigma: [f32; 8] = std::array::from_fn(|l| sig[(si + l) % sig.len()]);
                let active = if (jy + si) % 3 == 0 {
                    0b1011_0110
                } else {
                    0xff
                };
                covered += check_slab_lanes(&m, &c, &sigma, active);
                total += active.count_ones() as usize;
            }
        }
        assert!(
            covered > 0 && covered < total,
            "{covered} of {total} covered"
        );
    }
}

#[test]
fn lod_lanes_equal_the_scalar_lod() {
    let inv_texel = 1.0 / 3.7f32;
    let mut sig = sigmas(3.7);
    sig.extend([f32::NEG_INFINITY, 3.7 * 512.0, 3.7 * 1024.0, 3.7 * 1e6]);
    for levels in [1usize, 2, 9, 10] {
        for chunk in sig.chunks(8) {
            let mut s = [0.0f32; 8];
            s[..chunk.len()].copy_from_slice(chunk);
            let lanes = cloudref::shader::texture::lod(Lanes(s), inv_texel, levels).0;
            for l in 0..8 {
                let want = sampler::lod(s[l], inv_texel, levels);
                assert_eq!(
                    lanes[l].to_bits(),
                    want.to_bits(),
                    "σ {} levels {levels}",
                    s[l]
                );
            }
        }
    }
}

#[test]
fn atan2_lanes_equal_atan2_f32() {
    use std::f32::consts::PI;
    let specials = [
        0.0f32,
        -0.0,
        1.0,
        -1.0,
        0.414_213_57,
        -0.414_213_57,
        1e-38,
        -1e-45,
        1e30,
        -1e30,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        PI,
        0.5,
        -2.0,
    ];
    let mut ys = Vec::new();
    let mut xs = Vec::new();
    for &y in &specials {
        for &x in &specials {
            ys.push(y);
            xs.push(x);
        }
    }
    // A dense ring through every octant boundary.
    for k in 0..4096 {
        let a = k as f32 * (2.0 * PI / 4096.0) - PI;
        ys.push(a.sin() * 3.0);
        xs.push(a.cos() * 3.0);
    }
    for (yc, xc) in ys.chunks(8).zip(xs.chunks(8)) {
        let mut y = [0.0f32; 8];
        let mut x = [0.0f32; 8];
        y[..yc.len()].copy_from_slice(yc);
        x[..xc.len()].copy_from_slice(xc);
        let lanes = atan2_f32(Lanes(y), Lanes(x)).0;
        for l in 0..8 {
            let want = atan2_f32(y[l], x[l]);
            assert!(
                lanes[l].to_bits() == want.to_bits() || (lanes[l].is_nan() && want.is_nan()),
                "atan2({}, {}): {} vs {want}",
                y[l],
                x[l],
                lanes[l]
            );
        }
    }
}

#[test]
fn lockstep_search_at_extreme_scales_and_tolerances() {
    let (cloud, prm, maps) = cumulus();
    let b = cloud.bvh().bounds();
    let centre = (b.0 + b.1) * 0.5;
    for k in 0..maps.len() {
        for sigma0 in [1e-30f32, 0.0, 1e30, f32::INFINITY] {
            for tolerance in [0.0f32, 1e30] {
                for anderson in [false, true] {
                    let mut q = *prm;
                    q.sigma0 = sigma0;
                    q.tolerance = tolerance;
                    q.anderson = anderson;
                    for p in [centre, b.0, b.1, centre + Vec3::new(0.0, 1e6, 0.0)] {
                        for u in [Vec3::Y, unit(Vec3::new(-0.4, 0.2, 0.9))] {
                            check_search(table(), k, p, u, &q);
                            check_search(&Opaque(table()), k, p, u, &q);
                        }
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------
// `render.search = "anderson"`: the Anderson(1) step on maps whose fixed
// point is known.

use cloudref::shader::collector::{anderson_step, trust_region, Eval};

fn eval_of(x: Vec3, f: Vec3) -> Eval<f32> {
    Eval {
        x: V3::from(x),
        f: V3::from(f),
        sigma: 100.0,
        residual: (f - x).length(),
        t: 1.0,
        converged: false,
    }
}

#[test]
fn anderson_step_ends_a_two_cycle_and_extrapolates_a_contraction() {
    // F swaps a and b: the paper's iteration cycles, Anderson lands on the
    // midpoint, the map's fixed point.
    let (a, b) = (Vec3::new(10.0, 0.0, 4.0), Vec3::new(30.0, 0.0, -6.0));
    let q = anderson_step(&eval_of(b, a), V3::from(a), V3::from(b), 1e9);
    assert!((q.vec3() - (a + b) * 0.5).length() < 1e-4, "{:?}", q.vec3());
    // F(x) = c + 0.75 (x − c): linear, contraction 0.75; from two iterates
    // the step is the fixed point c (the paper's needs ~16 steps to 1 %).
    let c = Vec3::new(-3.0, 2.0, 7.0);
    let f = |x: Vec3| c + (x - c) * 0.75;
    let x0 = Vec3::new(50.0, 2.0, -20.0);
    let x1 = f(x0);
    let q = anderson_step(&eval_of(x1, f(x1)), V3::from(x0), V3::from(f(x0)), 1e9);
    assert!((q.vec3() - c).length() < 1e-3, "{:?}", q.vec3());
    // an expanding map (F′ = −2), two iterates on a line through its
    // fixed point: that fixed point too (Anderson(1) is a secant step)
    let g = |x: Vec3| c - (x - c) * 2.0;
    let x1 = c + (x0 - c) * 0.3;
    let q = anderson_step(&eval_of(x1, g(x1)), V3::from(x0), V3::from(g(x0)), 1e9);
    assert!((q.vec3() - c).length() < 1e-3, "{:?}", q.vec3());
    // no information (the same residual twice): the paper's step
    let q = anderson_step(&eval_of(x1, g(x1)), V3::from(x1), V3::from(g(x1)), 1e9);
    assert_eq!(q.vec3(), g(x1));
    // the trust region bounds the step to σ
    let q = anderson_step(&eval_of(x1, g(x1)), V3::from(x0), V3::from(g(x0)), 1.0);
    assert!(((q.vec3() - x1).length() - 1.0).abs() < 1e-5);
    let t = trust_region(V3::from(x1), V3::from(x1), 1.0f32);
    assert_eq!(t.vec3(), x1, "a zero step stays");
}
