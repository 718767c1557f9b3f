//! The lane-parallel (lockstep) code of the per-pixel kernel against its
//! scalar reference, bit for bit: `TransportTable::lookup_lanes` against
//! `TransportTable::lookup` per lane, and `collector_search_groups` (8 groups
//! in lockstep, the renderer's path) against `collector_search` per group
//! (the path `cloudref converge` observes), over random and extreme inputs:
//! uncovered texels, σ₀ = 0, grazing and horizontal light, the iteration cap
//! at 1, 2 and 10, the table and a model seen only through the trait.

use std::path::Path;
use std::sync::OnceLock;

use cloudref::geometry::CloudGeometry;
use cloudref::lightmaps::{LightMapSettings, LightMaps};
use cloudref::render::kernel::{
    collector_search, collector_search_groups, CollectorResult, KernelParams,
};
use cloudref::render::{Frame, RenderSettings};
use cloudref::scene::Scene;
use cloudref::transport::table::LookupArgs;
use cloudref::transport::{Canonical, CanonicalModel, TransportTable, N_GROUPS};
use glam::Vec3;
use proptest::prelude::*;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn table() -> &'static TransportTable {
    static T: OnceLock<TransportTable> = OnceLock::new();
    T.get_or_init(|| TransportTable::load(&root().join("data/transport.ctt")).unwrap())
}

/// The table seen only through the trait (no `as_table`): the kernel's
/// generic path for models that are not the raw table.
struct Opaque(&'static TransportTable);

impl CanonicalModel for Opaque {
    fn lookup(&self, g: usize, mu_v: f32, psi_v: f32, mu_l: f32, d: f32, t: f32) -> Canonical {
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
            group,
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
                group: 1 + l % N_GROUPS,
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
    for (g, r) in lanes.iter().enumerate() {
        let want = collector_search(model, m, *to_light, g, p, u, prm);
        assert_eq!(
            result_bits(r),
            result_bits(&want),
            "{} light {k}, group {g}, p {p}, u {u}, {prm:?}: {r:?} vs {want:?}",
            model.name()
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
    ) {
        let b = cumulus().0.bvh.bounds();
        let p = b.0 + (b.1 - b.0) * Vec3::from(f);
        let u = unit(Vec3::from(v));
        let prm = params(iterations, sigma0, tolerance);
        check_search(table(), k, p, u, &prm);
        check_search(&Opaque(table()), k, p, u, &prm);
    }
}

#[test]
fn lockstep_search_on_the_surface_and_outside_the_cloud() {
    // The scene's own uniforms (10 iterations, its σ₀ and tolerance).
    let (cloud, prm, maps) = cumulus();
    let b = cloud.bvh.bounds();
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
            }
        }
        check_search(table(), k, b.1 + Vec3::splat(5000.0), Vec3::Z, prm);
    }
}
