//! Counts the pixels of a dark line along a silhouette in a PNG: in the
//! window `X0..=X1 × Y0..=Y1`, the pixels whose sRGB green is below LEVEL and
//! more than DROP levels below the brightest of their 8 neighbours. Used in
//! `docs/validation.md` (*The dark line on a turret's silhouette*).
//!
//! `cargo run --release --example dark_line -- IMAGE.png X0 X1 Y0 Y1 [LEVEL DROP]`
//! (LEVEL 100 and DROP 30 by default: the default view's sky is green 101).
//! Prints each line pixel, then the count.

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn run() -> cloudref::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let usage = "IMAGE.png X0 X1 Y0 Y1 [LEVEL DROP]";
    if a.len() != 6 && a.len() != 8 {
        return Err(cloudref::Error::arg(
            "arguments",
            format!("{} given", a.len().saturating_sub(1)),
            usage,
        ));
    }
    let num = |i: usize, name: &str| -> cloudref::Result<i64> {
        a[i].parse::<i64>()
            .map_err(|_| cloudref::Error::arg(name, format!("{:?} is not an integer", a[i]), usage))
    };
    let (x0, x1, y0, y1) = (num(2, "X0")?, num(3, "X1")?, num(4, "Y0")?, num(5, "Y1")?);
    let (level, drop) = if a.len() == 8 {
        (num(6, "LEVEL")?, num(7, "DROP")?)
    } else {
        (100, 30)
    };
    let img = image::open(&a[1])
        .map_err(|e| cloudref::Error::arg("IMAGE.png", format!("{}: {e}", a[1]), usage))?
        .to_rgb8();
    let (w, h) = (img.width() as i64, img.height() as i64);
    if x0 < 1 || y0 < 1 || x1 > w - 2 || y1 > h - 2 || x0 > x1 || y0 > y1 {
        return Err(cloudref::Error::arg(
            "window",
            format!("{x0}..={x1} × {y0}..={y1} in a {w}×{h} image"),
            "a window at least one pixel inside the image",
        ));
    }
    let g = |x: i64, y: i64| img.get_pixel(x as u32, y as u32)[1] as i64;
    let mut line = Vec::new();
    for y in y0..=y1 {
        for x in x0..=x1 {
            let v = g(x, y);
            let nb = (0..9)
                .map(|j| g(x + j % 3 - 1, y + j / 3 - 1))
                .max()
                .unwrap_or(v);
            if v < level && nb - v > drop {
                line.push((x, y, v, nb));
            }
        }
    }
    for (x, y, v, nb) in &line {
        println!("{x},{y}: green {v}, brightest neighbour {nb}");
    }
    println!("{} line pixels", line.len());
    Ok(())
}
