//! The per-frame build of the shipped scenes (mesh + BVH + distance field,
//! then the sun, sky and ground light maps): a digest of every output bit
//! and the time of each stage, for the A/B of docs/performance.md
//! ("Session 3"). Ignored (it builds the full 512² maps and the 256 field):
//! `cargo test --release --test frame_build -- --ignored --nocapture`
//! (add `RAYON_NUM_THREADS=1` for one thread's CPU time).

use cloudref::geometry::CloudGeometry;
use cloudref::lightmaps::{LightMapSettings, LightMaps};
use cloudref::scene::Scene;
use glam::Vec3;
use std::hash::{Hash, Hasher};
use std::time::Instant;

/// User CPU seconds of this process so far (`/proc/self/stat` field 14).
fn user_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            let rest = s.rsplit_once(')')?.1.to_string();
            rest.split_whitespace().nth(11)?.parse::<f64>().ok()
        })
        .map_or(0.0, |ticks| ticks / 100.0)
}

fn digest_maps(m: &LightMaps, h: &mut impl Hasher) {
    for level in m.pyramid().levels() {
        for t in &level.texels {
            for v in t {
                v.to_bits().hash(h);
            }
        }
    }
    m.crossings().hash(h);
}

fn run(scene_file: &str) {
    let scene = Scene::load(format!(
        "{}/scenes/{scene_file}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let set = LightMapSettings::from_scene(&scene).unwrap();
    let reps = 3;
    let (mut cloud_w, mut cloud_u, mut maps_w, mut maps_u) = (0.0, 0.0, 0.0, 0.0);
    let mut digest = (0u64, 0u64);
    for _ in 0..reps {
        let (u0, t0) = (user_cpu_s(), Instant::now());
        let cloud = CloudGeometry::build(&scene).unwrap();
        cloud_w += t0.elapsed().as_secs_f64();
        cloud_u += user_cpu_s() - u0;
        let (u0, t0) = (user_cpu_s(), Instant::now());
        let maps: Vec<LightMaps> = [scene.sun.to_sun(), Vec3::Y, -Vec3::Y]
            .iter()
            .map(|&d| LightMaps::build_cloud(&cloud, d, &set).unwrap())
            .collect();
        maps_w += t0.elapsed().as_secs_f64();
        maps_u += user_cpu_s() - u0;
        let mut hf = std::collections::hash_map::DefaultHasher::new();
        if let Some(ht) = &cloud.hypertexture {
            let f = ht.field();
            let d = f.dims();
            for k in 0..d.z {
                for j in 0..d.y {
                    for i in 0..d.x {
                        f.texel(i, j, k).to_bits().hash(&mut hf);
                    }
                }
            }
        }
        let mut hm = std::collections::hash_map::DefaultHasher::new();
        for m in &maps {
            digest_maps(m, &mut hm);
        }
        digest = (hf.finish(), hm.finish());
    }
    let r = reps as f64;
    println!(
        "{scene_file}: field digest {:016x}, maps digest {:016x}; per frame: cloud {:.3} s wall {:.3} s user, maps {:.3} s wall {:.3} s user",
        digest.0,
        digest.1,
        cloud_w / r,
        cloud_u / r,
        maps_w / r,
        maps_u / r
    );
}

#[test]
#[ignore]
fn cumulus_frame_build_digest_and_cost() {
    run("cumulus.toml");
}

#[test]
#[ignore]
fn stratocumulus_frame_build_digest_and_cost() {
    run("stratocumulus.toml");
}

/// The sphere scene (icosphere), for the digest with the Hypertexture
/// turned on: `FRAME_BUILD_SET="cloud.hypertexture.enabled=true"`.
#[test]
#[ignore]
fn sphere_frame_build_digest_and_cost() {
    run("sphere.toml");
}

/// The cloud stage of the cumulus frame split into its steps (mesh, BVH,
/// distance field), wall and user CPU per step, mean of 3 runs.
#[test]
#[ignore]
fn cumulus_cloud_stage_split() {
    use cloudref::geometry::{Bvh, DistanceField};
    use cloudref::scene::scene_mesh;
    let scene = Scene::load(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cumulus.toml")).unwrap();
    let ht = &scene.cloud.hypertexture;
    let reps = 3.0;
    let mut acc = [[0.0f64; 2]; 3];
    for _ in 0..reps as usize {
        let stage = |acc: &mut [f64; 2], u0: f64, t0: Instant| {
            acc[0] += t0.elapsed().as_secs_f64();
            acc[1] += user_cpu_s() - u0;
        };
        let (u0, t0) = (user_cpu_s(), Instant::now());
        let (mesh, _) = scene_mesh(&scene, scene.time).unwrap();
        stage(&mut acc[0], u0, t0);
        let (u0, t0) = (user_cpu_s(), Instant::now());
        let bvh = Bvh::build(&mesh);
        stage(&mut acc[1], u0, t0);
        let (u0, t0) = (user_cpu_s(), Instant::now());
        let f = DistanceField::build(
            &mesh,
            &bvh,
            ht.depth_m,
            scene.render.distance_field_resolution,
            u64::MAX,
        )
        .unwrap();
        stage(&mut acc[2], u0, t0);
        std::hint::black_box(f.stats());
    }
    for (name, a) in ["mesh", "bvh", "distance field"].iter().zip(acc) {
        println!(
            "{name}: {:.1} ms wall, {:.1} ms user",
            a[0] / reps * 1e3,
            a[1] / reps * 1e3
        );
    }
}
