//! Film buffers and their files: EXR round trips (bit-identical f32),
//! channel naming that other tools read, PNG encoding, bad files.

use cloudref::film::{
    read_exr, read_exr_layer, read_image, read_image_layer, read_png, srgb_eotf, srgb_oetf,
    write_exr, write_png_srgb8, Film, ImageFormat, Layer, LayerId, PngDomain, DEFAULT_LAYER,
};
use cloudref::rng::Rng;
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cloudref-film-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A film with the renderer's kind of layers and awkward values.
fn sample_film(w: usize, h: usize) -> Film {
    let mut f = Film::new(w, h).unwrap();
    let rgba = f.add_layer(DEFAULT_LAYER, &["R", "G", "B", "A"]).unwrap();
    let single = f.add_layer("single", &["R", "G", "B"]).unwrap();
    let g2 = f.add_layer("group.2", &["R", "G", "B"]).unwrap();
    let it: Vec<String> = (0..12).map(|i| i.to_string()).collect();
    let itr: Vec<&str> = it.iter().map(|s| s.as_str()).collect();
    let iters = f.add_layer("iters", &itr).unwrap();
    let d = f.add_layer("d", &["Y"]).unwrap();
    let mut r = Rng::new(5);
    let special = [
        0.0f32,
        -0.0,
        f32::from_bits(1),
        -f32::from_bits(1),
        f32::MIN_POSITIVE,
        f32::MAX,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        1.0 + f32::EPSILON,
    ];
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            let v = |r: &mut Rng| f32::from_bits(r.next_u64() as u32);
            let s = special[k % special.len()];
            f.set(rgba, x, y, &[s, v(&mut r), r.f32(), 1.0]);
            f.set(single, x, y, &[v(&mut r), v(&mut r), v(&mut r)]);
            f.set(g2, x, y, &[x as f32, y as f32, -(k as f32)]);
            let vals: Vec<f32> = (0..12).map(|i| (i * 1000 + k) as f32).collect();
            f.set(iters, x, y, &vals);
            f.set(d, x, y, &[r.f32() * 1e4]);
        }
    }
    f.set_attribute("scene", "cumulus.toml");
    f.set_attribute("settings", "{\"spp\": 16, \"note\": \"σ ≥ 0 — ünïcode\"}");
    f
}

fn bits(l: &Layer) -> Vec<u32> {
    l.data().iter().map(|v| v.to_bits()).collect()
}

#[test]
fn exr_round_trip_is_bit_identical_with_order_and_metadata() {
    let d = tmp("rt");
    let p = d.join("film.exr");
    let f = sample_film(37, 23);
    write_exr(&p, &f).unwrap();
    let g = read_exr(&p).unwrap();
    assert_eq!((g.width(), g.height()), (37, 23));
    let names: Vec<&str> = g.layers().iter().map(|l| l.name()).collect();
    assert_eq!(names, ["", "single", "group.2", "iters", "d"]);
    for (a, b) in f.layers().iter().zip(g.layers()) {
        assert_eq!(a.channels(), b.channels(), "layer {}", a.name());
        assert_eq!(bits(a), bits(b), "layer {}", a.name());
    }
    assert_eq!(f.attributes(), g.attributes());
    let one = read_exr_layer(&p, "group.2").unwrap();
    assert_eq!(one.get(5, 7, 1), 7.0);
    // The same film gives the same bytes.
    let q = d.join("again.exr");
    write_exr(&q, &f).unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), std::fs::read(&q).unwrap());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn exr_channel_names_follow_the_layer_dot_channel_convention() {
    use exr::prelude::*;
    let d = tmp("names");
    let p = d.join("film.exr");
    write_exr(&p, &sample_film(4, 3)).unwrap();
    let img = read_all_data_from_file(&p).unwrap();
    let mut names: Vec<String> = img.layer_data[0]
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    names.sort();
    for n in [
        "R",
        "G",
        "B",
        "A",
        "single.R",
        "group.2.B",
        "iters.11",
        "d.Y",
    ] {
        assert!(names.iter().any(|x| x == n), "{n} missing from {names:?}");
    }
    assert_eq!(names.len(), 4 + 3 + 3 + 12 + 1);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn foreign_exr_without_metadata_gets_rgba_order_and_f16_is_exact() {
    use exr::prelude::*;
    let d = tmp("foreign");
    let p = d.join("foreign.exr");
    let (w, h) = (3usize, 2usize);
    let half: Vec<f16> = (0..6)
        .map(|i| f16::from_f32(i as f32 * 0.25 + 0.1))
        .collect();
    let ch = |n: &str, v: f32| AnyChannel::new(n, FlatSamples::F32(vec![v; w * h]));
    let list = SmallVec::from_vec(vec![
        ch("B", 3.0),
        ch("A", 4.0),
        ch("R", 1.0),
        ch("G", 2.0),
        AnyChannel::new("diffuse.R", FlatSamples::F16(half.clone())),
        ch("diffuse.G", 6.0),
    ]);
    let img = Image::from_channels((w, h), AnyChannels::sort(list));
    img.write().to_file(&p).unwrap();
    let f = read_exr(&p).unwrap();
    let main = f.layer_by_name("").unwrap();
    assert_eq!(main.channels(), ["R", "G", "B", "A"]);
    assert_eq!(main.get(2, 1, 0), 1.0);
    assert_eq!(main.get(0, 0, 3), 4.0);
    let diff = f.layer_by_name("diffuse").unwrap();
    assert_eq!(diff.channels(), ["R", "G"]);
    for (i, v) in half.iter().enumerate() {
        assert_eq!(diff.plane(0)[i], v.to_f32());
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_files_give_errors_naming_file_and_field() {
    let d = tmp("bad");
    let p = d.join("film.exr");
    write_exr(&p, &sample_film(16, 16)).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    let t = d.join("truncated.exr");
    std::fs::write(&t, &bytes[..bytes.len() / 2]).unwrap();
    let e = read_exr(&t).unwrap_err().to_string();
    assert!(e.contains("truncated.exr") && e.contains("OpenEXR"), "{e}");

    let e = read_exr_layer(&p, "nope").unwrap_err().to_string();
    assert!(
        e.contains("film.exr") && e.contains("\"nope\"") && e.contains("\"single\""),
        "{e}"
    );

    let txt = d.join("notes.exr");
    std::fs::write(&txt, "hello, not an image").unwrap();
    let e = read_image(&txt, PngDomain::Code).unwrap_err().to_string();
    assert!(
        e.contains("notes.exr") && e.contains("neither OpenEXR nor PNG"),
        "{e}"
    );

    let e = read_image(d.join("missing.png"), PngDomain::Code)
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.png"), "{e}");

    let png = d.join("x.png");
    let l = Layer::from_interleaved("", &["Y"], 8, 8, &[0.5; 64]).unwrap();
    write_png_srgb8(&png, &l).unwrap();
    let b = std::fs::read(&png).unwrap();
    let tp = d.join("cut.png");
    std::fs::write(&tp, &b[..b.len() - 20]).unwrap();
    let e = read_png(&tp, PngDomain::Code).unwrap_err().to_string();
    assert!(e.contains("cut.png") && e.contains("PNG"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn png_srgb8_encoding_and_both_read_domains() {
    // Known OETF values (IEC 61966-2-1): 0.5 → 0.735357, 0.0031308 → 0.04045, 0.18 → 0.461356
    assert!((srgb_oetf(0.5) - 0.735_356_983).abs() < 1e-6);
    assert!((srgb_oetf(0.003_130_8) - 0.040_449_936).abs() < 1e-6);
    assert!((srgb_oetf(0.18) - 0.461_356_1).abs() < 1e-6);
    for i in 0..=100 {
        let v = i as f64 / 100.0;
        assert!((srgb_eotf(srgb_oetf(v)) - v).abs() < 1e-12);
    }
    let d = tmp("png");
    let p = d.join("rgba.png");
    let vals = [0.0f32, 0.5, 1.0, 0.5, 2.0, -1.0, 0.18, 0.25];
    let l = Layer::from_interleaved("", &["R", "G", "B", "A"], 2, 1, &vals).unwrap();
    write_png_srgb8(&p, &l).unwrap();
    let code = read_png(&p, PngDomain::Code).unwrap();
    assert_eq!(code.channels(), ["R", "G", "B", "A"]);
    // round(255 · oetf(v)) for colour, round(255 · a) for alpha.
    let expect = [0u32, 188, 255, 128, 255, 0, 118, 64];
    assert_eq!(code.to_interleaved(), expect.map(|c| c as f32 / 255.0));
    let lin = read_png(&p, PngDomain::Linear).unwrap();
    assert_eq!(lin.get(0, 0, 1), srgb_eotf(188.0 / 255.0) as f32);
    assert_eq!(lin.get(0, 0, 3), 128.0 / 255.0, "alpha stays linear");
    let (layer, fmt) = read_image_layer(&p, DEFAULT_LAYER, PngDomain::Code).unwrap();
    assert_eq!(fmt, ImageFormat::Png);
    assert_eq!(layer, code);

    // 16-bit grey PNG: code / 65535.
    let p16 = d.join("g16.png");
    let img = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(2, 1, vec![0u16, 40000]).unwrap();
    img.save(&p16).unwrap();
    let g = read_png(&p16, PngDomain::Code).unwrap();
    assert_eq!(g.channels(), ["Y"]);
    assert_eq!(g.plane(0), &[0.0, 40000.0 / 65535.0]);

    // Non-finite input is an error and leaves no file.
    let bad = d.join("nan.png");
    let l = Layer::from_interleaved("", &["Y"], 1, 1, &[f32::NAN]).unwrap();
    let e = write_png_srgb8(&bad, &l).unwrap_err().to_string();
    assert!(e.contains("NaN") && e.contains("nan.png"), "{e}");
    assert!(!bad.exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn layer_and_film_reject_bad_names_and_sizes() {
    assert!(Layer::new("x", &["R", "R"], 2, 2).is_err());
    assert!(Layer::new("x", &["a.b"], 2, 2).is_err());
    assert!(Layer::new("x", &[], 2, 2).is_err());
    assert!(Layer::new("bad name", &["R"], 2, 2).is_err());
    assert!(Layer::new("x", &["R"], 0, 2).is_err());
    let mut f = Film::new(4, 4).unwrap();
    f.add_layer("a", &["R"]).unwrap();
    assert!(f.add_layer("a", &["G"]).is_err());
    assert!(f
        .push_layer(Layer::new("b", &["R"], 3, 4).unwrap())
        .is_err());
    assert!(Film::new(1 << 15, 1 << 15).is_err());
    // Writing an empty film is an error, not an empty file.
    let d = tmp("empty");
    assert!(write_exr(d.join("e.exr"), &Film::new(2, 2).unwrap()).is_err());
    assert!(!d.join("e.exr").exists());
    assert!(write_exr("/nonexistent-cloudref-dir/x.exr", &sample_film(2, 2)).is_err());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn tiles_cover_the_film_once_and_render_the_same_for_any_thread_count() {
    let make = || {
        let mut f = Film::new(70, 45).unwrap();
        f.add_layer("", &["R", "G", "B"]).unwrap();
        f.add_layer("n", &["Y"]).unwrap();
        f
    };
    let shade = |t: &mut cloudref::film::Tile| {
        let px: Vec<(usize, usize)> = t.pixels().collect();
        for (x, y) in px {
            let mut r = Rng::for_item(9, &[x as u64, y as u64]);
            t.set(LayerId(0), x, y, &[x as f32, y as f32, r.f32()]);
            let mut acc = [0.0f32];
            t.pixel(LayerId(0), x, y, &mut acc);
            t.set(LayerId(1), x, y, &[acc[0] + 1.0]);
        }
    };
    let mut one = make();
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| one.render_tiles(16, shade));
    let mut many = make();
    rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap()
        .install(|| many.render_tiles(16, shade));
    assert_eq!(one, many);
    let l = one.layer(LayerId(0));
    for y in 0..45 {
        for x in 0..70 {
            assert_eq!((l.get(x, y, 0), l.get(x, y, 1)), (x as f32, y as f32));
            assert_eq!(one.layer(LayerId(1)).get(x, y, 0), x as f32 + 1.0);
        }
    }
    let rects = one.tile_rects(16);
    assert_eq!(
        rects.iter().map(|r| r.width * r.height).sum::<usize>(),
        70 * 45
    );
    assert_eq!(rects.len(), 5 * 3);
}
