//! `TransportTable::lookup_lanes` (the packed-lane lookups the collector
//! search makes, 8 groups per call) against the scalar
//! `TransportTable::lookup`, bit for bit: random inputs over and beyond the
//! axes, the axis ends and the edges the renderer reaches (μ at ±1 and 0, ψ
//! at ±π, d = 0 and d = t, t below the first and above the last node, NaN
//! and infinities), every active-lane mask, invalid groups, and lane counts
//! other than 8 (blocks of 8 lanes), on the shipped table and the CI table
//! (a different grid).

use cloudref::rng::Rng;
use cloudref::transport::table::LookupArgs;
use cloudref::transport::{Canonical, Group, TransportTable, N_GROUPS};
use std::path::Path;
use std::sync::OnceLock;

fn load(name: &str) -> TransportTable {
    TransportTable::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(name)).unwrap()
}

fn tables() -> &'static [TransportTable; 2] {
    static T: OnceLock<[TransportTable; 2]> = OnceLock::new();
    T.get_or_init(|| [load("data/transport.ctt"), load("data/transport-ci.ctt")])
}

fn bits(c: &Canonical) -> [u32; 4] {
    [c.t, c.cx, c.cz, c.sigma].map(f32::to_bits)
}

/// Lane l of `lookup_lanes` is `lookup(args[l])` where bit l of `active` is
/// set, zeros elsewhere; the count of checked live lanes is returned.
fn check<const L: usize>(t: &TransportTable, args: &[LookupArgs; L], active: u32) -> usize {
    let lanes = t.lookup_lanes(args, active);
    let mut live = 0;
    for (l, a) in args.iter().enumerate() {
        let want = if l < 32 && active & (1 << l) != 0 {
            live += 1;
            t.lookup(a.group, a.mu_v, a.psi_v, a.mu_l, a.d_tau, a.t_tau)
        } else {
            Canonical::default()
        };
        assert_eq!(
            bits(&lanes[l]),
            bits(&want),
            "lane {l} of {:?} (active {active:#b}): {:?} vs {want:?}",
            args[l],
            lanes[l]
        );
        assert!(
            [want.t, want.cx, want.cz, want.sigma]
                .iter()
                .all(|v| v.is_finite()),
            "non-finite lookup at {a:?}: {want:?}"
        );
    }
    live
}

/// A random lookup: inputs mostly inside the axes, some beyond them.
fn random_args(r: &mut Rng, group: Group) -> LookupArgs {
    let t_tau = if r.f64() < 0.1 {
        (r.f64() * 0.5) as f32 // below the first thickness node (0.5)
    } else if r.f64() < 0.1 {
        (128.0 + r.f64() * 1e4) as f32 // above the last one (128)
    } else {
        (0.5 * 256f64.powf(r.f64())) as f32
    };
    let d_tau = if r.f64() < 0.1 {
        0.0
    } else if r.f64() < 0.1 {
        t_tau
    } else {
        (r.f64() * 1.2) as f32 * t_tau
    };
    LookupArgs {
        group,
        mu_v: (r.f64() * 2.2 - 1.1) as f32,
        psi_v: ((r.f64() * 2.0 - 1.0) * if r.f64() < 0.1 { 12.0 } else { 3.2 }) as f32,
        mu_l: (r.f64() * 1.2 - 0.1) as f32,
        d_tau,
        t_tau,
    }
}

#[test]
fn random_lookups_equal_the_scalar_lookup_bit_for_bit() {
    for (ti, t) in tables().iter().enumerate() {
        let mut r = Rng::for_item(7, &[ti as u64]);
        let mut live = 0;
        for call in 0..4000u64 {
            let args: [LookupArgs; 8] = std::array::from_fn(|l| {
                // the renderer's lanes (multiple-scattering group l),
                // sometimes any group, valid or not
                let g = if call % 5 == 0 {
                    Group::new((r.f64() * 11.0) as usize)
                } else {
                    Group::multiple(l)
                };
                random_args(&mut r, g)
            });
            // every mask, so every count of live lanes 0..=8
            live += check(t, &args, (call % 256) as u32);
        }
        assert!(live > 10_000, "{live} live lanes checked");
    }
}

#[test]
fn axis_ends_and_edges_equal_the_scalar_lookup() {
    use std::f32::consts::PI;
    let mu = [-1.0f32, -0.0, 0.0, 1.0, -1.5, 1.5, 0.5, f32::NAN];
    let psi = [0.0f32, -0.0, PI, -PI, PI + 1e-6, -PI - 1e-6, 7.0, f32::NAN];
    let t_nodes = [
        0.5f32,
        128.0,
        0.1,
        1e4,
        1e-30,
        0.0,
        -1.0,
        f32::INFINITY,
        f32::NAN,
    ];
    for t in tables() {
        let mut cases = 0;
        for (i, &m) in mu.iter().enumerate() {
            for (j, &tt) in t_nodes.iter().enumerate() {
                // d = 0, d = t, d beyond t, negative d, NaN d across the lanes
                let ds = [0.0f32, tt, 2.0 * tt, -1.0, f32::NAN, 0.5 * tt, 1e30, tt];
                let args: [LookupArgs; 8] = std::array::from_fn(|l| LookupArgs {
                    group: Group::multiple((l + i) % (N_GROUPS - 1)),
                    mu_v: m,
                    psi_v: psi[(l + j) % psi.len()],
                    mu_l: mu[(l + i + j) % mu.len()],
                    d_tau: ds[l],
                    t_tau: tt,
                });
                for active in [0xffu32, 0b1010_0101, 0b1000_0000, 0b0000_0001, 0] {
                    cases += check(t, &args, active);
                }
            }
        }
        assert!(cases > 1000);
    }
}

#[test]
fn invalid_groups_and_other_lane_counts() {
    let t = &tables()[0];
    let mut r = Rng::for_item(8, &[]);
    // groups ≥ N_GROUPS give zeros even when active; group 0 (single
    // scattering) is a valid lane too
    let args: [LookupArgs; 8] = std::array::from_fn(|l| {
        random_args(&mut r, Group::new([0, 9, 1, 100, 8, 4, usize::MAX, 2][l]))
    });
    check(t, &args, 0xff);
    // 4 lanes, 16 lanes (two blocks of 8), 1 lane, 0 lanes
    for call in 0..300u64 {
        let a4: [LookupArgs; 4] = std::array::from_fn(|l| random_args(&mut r, Group::multiple(l)));
        check(t, &a4, (call % 16) as u32);
        let a16: [LookupArgs; 16] =
            std::array::from_fn(|l| random_args(&mut r, Group::new(l % N_GROUPS)));
        check(t, &a16, (call as u32).wrapping_mul(0x9e37_79b9) & 0xffff);
        let a1 = [random_args(&mut r, Group::new(3))];
        check(t, &a1, 1);
    }
    let none: [LookupArgs; 0] = [];
    check(t, &none, 0xff);
}

#[test]
fn lookup_all_equals_the_scalar_lookup_per_group() {
    use std::f32::consts::PI;
    for (ti, t) in tables().iter().enumerate() {
        let mut r = Rng::for_item(9, &[ti as u64]);
        let mut inputs: Vec<LookupArgs> = (0..2000)
            .map(|_| random_args(&mut r, Group::SINGLE))
            .collect();
        for (i, &m) in [-1.0f32, -0.0, 0.0, 1.0, 1.5, f32::NAN].iter().enumerate() {
            for (j, &tt) in [0.5f32, 128.0, 0.1, 1e4, 0.0, f32::INFINITY]
                .iter()
                .enumerate()
            {
                inputs.push(LookupArgs {
                    group: Group::SINGLE,
                    mu_v: m,
                    psi_v: [PI, -PI, 0.0, -0.0, 7.0, f32::NAN][(i + j) % 6],
                    mu_l: [0.0f32, 1.0, -0.0, 0.5, -1.0, f32::NAN][j],
                    d_tau: [0.0, tt, 2.0 * tt, -1.0, f32::NAN, 0.5 * tt][i],
                    t_tau: tt,
                });
            }
        }
        for a in &inputs {
            let all = t.lookup_all(a.mu_v, a.psi_v, a.mu_l, a.d_tau, a.t_tau);
            for (g, got) in all.iter().enumerate() {
                let want = t.lookup(Group::new(g), a.mu_v, a.psi_v, a.mu_l, a.d_tau, a.t_tau);
                assert_eq!(bits(got), bits(&want), "group {g} at {a:?}");
            }
        }
    }
}
