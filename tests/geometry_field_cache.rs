//! The distance-field cache (`geometry::field_cache`): a hit is the built
//! field bit for bit, a damaged or foreign file is rebuilt, an unwritable
//! directory is reported and harmless, concurrent writers leave one valid
//! file.

use std::path::Path;

use cloudref::geometry::field_cache::{self, CacheUse};
use cloudref::geometry::CloudGeometry;
use cloudref::render::{render_with, Assets, RenderSettings};
use cloudref::scene::Scene;

fn cumulus() -> Scene {
    Scene::load_with_overrides(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cumulus.toml"),
        &[
            ("render.distance_field_resolution", "48"),
            ("render.lightmap_resolution", "64"),
        ],
    )
    .unwrap()
}

fn field_bytes(c: &CloudGeometry) -> Vec<u8> {
    c.hypertexture().unwrap().field().to_bytes()
}

fn build(s: &Scene, dir: &Path) -> (CloudGeometry, CacheUse) {
    CloudGeometry::build_at_cached(s, s.time, Some(dir)).unwrap()
}

fn cache_files(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

#[test]
fn a_cached_field_is_the_built_field_bit_for_bit() {
    let s = cumulus();
    let dir = tempfile::tempdir().unwrap();
    let plain = CloudGeometry::build(&s).unwrap();
    let (first, u1) = build(&s, dir.path());
    let (second, u2) = build(&s, dir.path());
    assert_eq!(u1, CacheUse::Miss);
    assert_eq!(u2, CacheUse::Hit);
    assert_eq!(field_bytes(&plain), field_bytes(&first));
    assert_eq!(field_bytes(&plain), field_bytes(&second));
    assert_eq!(
        cache_files(dir.path()).len(),
        1,
        "one file, no temporary left"
    );
    // and the render through it: the same bits, the cache reported
    let assets = Assets::prepare(&s, None).unwrap();
    let st = |cache: bool| RenderSettings {
        width: Some(24),
        height: Some(18),
        cache_dir: cache.then(|| dir.path().to_path_buf()),
        ..RenderSettings::default()
    };
    let a = render_with(&s, &st(false), &assets).unwrap();
    let b = render_with(&s, &st(true), &assets).unwrap();
    assert_eq!(a.stats.cloud_cache, CacheUse::Off);
    assert_eq!(b.stats.cloud_cache, CacheUse::Hit);
    for l in a.film.layers() {
        let m = b.film.layer_by_name(l.name()).unwrap();
        assert!(
            l.data()
                .iter()
                .zip(m.data())
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "layer {:?}",
            l.name()
        );
    }
}

#[test]
fn a_damaged_or_foreign_cache_file_is_rebuilt() {
    let s = cumulus();
    let dir = tempfile::tempdir().unwrap();
    let (good, _) = build(&s, dir.path());
    let file = cache_files(dir.path()).remove(0);
    let bytes = std::fs::read(&file).unwrap();
    let damaged: Vec<(&str, Vec<u8>)> = vec![
        ("a flipped payload byte", {
            let mut b = bytes.clone();
            let k = b.len() / 2;
            b[k] ^= 0x40;
            b
        }),
        ("a truncated file", bytes[..bytes.len() - 7].to_vec()),
        ("an empty file", Vec::new()),
        ("another version", {
            let mut b = bytes.clone();
            b[4] ^= 1;
            b
        }),
        ("another key", {
            let mut b = bytes.clone();
            b[9] ^= 1;
            b
        }),
    ];
    for (what, b) in damaged {
        std::fs::write(&file, &b).unwrap();
        let (c, used) = build(&s, dir.path());
        assert_eq!(used, CacheUse::Miss, "{what}");
        assert_eq!(field_bytes(&c), field_bytes(&good), "{what}");
        // the file is whole again
        assert_eq!(build(&s, dir.path()).1, CacheUse::Hit, "{what}");
    }
    // bytes that are no field at all never parse (and never panic)
    let mut rng = cloudref::rng::Rng::new(3);
    for n in [0usize, 1, 40, 95, 96, 97, 1000] {
        let junk: Vec<u8> = (0..n).map(|_| rng.below(256) as u8).collect();
        assert!(cloudref::geometry::distance::DistanceField::from_bytes(&junk).is_none());
    }
}

#[test]
fn an_unwritable_cache_directory_is_reported_and_harmless() {
    let s = cumulus();
    let tmp = tempfile::tempdir().unwrap();
    let blocker = tmp.path().join("a-file");
    std::fs::write(&blocker, b"not a directory").unwrap();
    let (c, used) = build(&s, &blocker.join("cache"));
    assert!(
        matches!(&used, CacheUse::Unwritable(why) if why.contains("cache")),
        "{used:?}"
    );
    assert_eq!(
        field_bytes(&c),
        field_bytes(&CloudGeometry::build(&s).unwrap())
    );
}

#[test]
fn concurrent_writers_of_one_key_leave_one_valid_file() {
    let s = cumulus();
    let dir = tempfile::tempdir().unwrap();
    let uses: Vec<CacheUse> = std::thread::scope(|sc| {
        let hs: Vec<_> = (0..4)
            .map(|_| sc.spawn(|| build(&s, dir.path()).1))
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert!(
        uses.iter()
            .all(|u| matches!(u, CacheUse::Miss | CacheUse::Hit)),
        "{uses:?}"
    );
    assert_eq!(cache_files(dir.path()).len(), 1);
    let k = field_cache::key(
        CloudGeometry::build(&s).unwrap().mesh(),
        s.cloud.hypertexture.depth_m,
        s.render.distance_field_resolution,
    );
    assert!(field_cache::read(&cache_files(dir.path())[0], k).is_some());
    assert_eq!(build(&s, dir.path()).1, CacheUse::Hit);
}
