//! Speed of `compare` and of film I/O at the paper's 800×600.
//! Run: `cargo bench --bench compare -- --noplot` (numbers in
//! docs/validation.md and docs/film.md; `--noplot` because criterion's plot output fails
//! on this machine).

use cloudref::film::{read_exr, write_exr, write_exr_with, ExrCompression, Film, Layer};
use cloudref::rng::Rng;
use cloudref::validate::compare::{compare, CompareInputs, CompareOptions, FlipMode};
use criterion::{criterion_group, criterion_main, Criterion};

const W: usize = 800;
const H: usize = 600;

fn image(seed: u64, noise: f32) -> Layer {
    let mut r = Rng::new(seed);
    let mut l = Layer::new("", &["R", "G", "B", "A"], W, H).unwrap();
    for c in 0..4 {
        for y in 0..H {
            for x in 0..W {
                let v = 0.5 + 0.4 * ((x as f32 * 0.01).sin() * (y as f32 * 0.013).cos());
                l.set(x, y, c, v + noise * (r.f32() - 0.5));
            }
        }
    }
    l
}

fn bench(c: &mut Criterion) {
    let (a, b) = (image(1, 0.01), image(2, 0.0));
    let var = Layer::from_planes("", &["R", "G", "B", "A"], W, H, vec![1e-4; 4 * W * H]).unwrap();
    let mut g = c.benchmark_group("compare_800x600_rgba");
    g.sample_size(10);
    for (name, flip) in [
        ("stats_ztest", FlipMode::Off),
        ("with_ldr_flip", FlipMode::Ldr),
        ("with_hdr_flip", FlipMode::Hdr),
    ] {
        let o = CompareOptions {
            abs: Some(1e-3),
            flip,
            ..CompareOptions::default()
        };
        g.bench_function(name, |bch| {
            bch.iter(|| compare(&CompareInputs::new(&a, &b).var(&var), &o).unwrap())
        });
    }
    g.finish();

    // A renderer-like film: RGBA + single RGB + 8 groups RGB + iters/steps 8 + d, t.
    let mut film = Film::new(W, H).unwrap();
    film.push_layer(a.clone()).unwrap();
    // Smooth content (as rendered AOVs are), different per layer.
    let mut k = 0.0f32;
    let mut add = |f: &mut Film, name: &str, ch: &[&str]| {
        let id = f.add_layer(name, ch).unwrap();
        k += 1.0;
        for (i, v) in f.layer_mut(id).data_mut().iter_mut().enumerate() {
            let (x, y) = ((i % W) as f32, ((i / W) % H) as f32);
            *v = 0.5 + 0.5 * (x * 0.01 + k).sin() * (y * 0.013).cos();
        }
    };
    add(&mut film, "single", &["R", "G", "B"]);
    for k in 0..8 {
        add(&mut film, &format!("group.{k}"), &["R", "G", "B"]);
    }
    let eight = ["0", "1", "2", "3", "4", "5", "6", "7"];
    add(&mut film, "iters", &eight);
    add(&mut film, "step", &eight);
    add(&mut film, "d", &["Y"]);
    add(&mut film, "t", &["Y"]);
    let dir = std::env::temp_dir().join(format!("cloudref-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("film.exr");
    let mut g = c.benchmark_group("exr_800x600_49ch");
    g.sample_size(10);
    for (name, comp) in [
        ("write_none", ExrCompression::None),
        ("write_zips", ExrCompression::Zips),
        ("write_zip", ExrCompression::Zip),
    ] {
        write_exr_with(&p, &film, comp).unwrap();
        let mb = std::fs::metadata(&p).unwrap().len() as f64 / 1e6;
        eprintln!("exr_800x600_49ch/{name}: file size {mb:.1} MB");
        g.bench_function(name, |bch| {
            bch.iter(|| write_exr_with(&p, &film, comp).unwrap())
        });
    }
    write_exr(&p, &film).unwrap();
    g.bench_function("read", |bch| bch.iter(|| read_exr(&p).unwrap()));
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
