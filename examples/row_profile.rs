//! Per-row profile of a render against a reference: for each image row, the
//! mean green value of the main layer over the pixels opaque (A > 0.9) in
//! both, side by side. Used in `docs/validation.md` (*Dark patches on the
//! lower silhouette*) to show how the light falls off toward a cloud's base.
//!
//! `cargo run --release --example row_profile -- RENDER.exr REFERENCE.exr`

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn run() -> cloudref::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 3 {
        return Err(cloudref::Error::arg(
            "arguments",
            format!("{} given", a.len().saturating_sub(1)),
            "RENDER.exr REFERENCE.exr",
        ));
    }
    let render = cloudref::film::read_exr(&a[1])?;
    let reference = cloudref::film::read_exr(&a[2])?;
    let main = |f: &cloudref::film::Film, what: &str| {
        f.layer_by_name("").cloned().ok_or_else(|| {
            cloudref::Error::arg(
                what,
                "no main layer",
                "pass EXRs written by render/reference",
            )
        })
    };
    let (r, f) = (main(&render, "render")?, main(&reference, "reference")?);
    if (r.width(), r.height()) != (f.width(), f.height())
        || r.channel_count() < 4
        || f.channel_count() < 4
    {
        return Err(cloudref::Error::arg(
            "images",
            "sizes or channels differ",
            "render and reference the same view at the same size",
        ));
    }
    println!("row,pixels,render_g,reference_g,ratio");
    for y in 0..r.height() {
        let (mut sr, mut sf, mut n) = (0.0f64, 0.0f64, 0u32);
        for x in 0..r.width() {
            if r.get(x, y, 3) > 0.9 && f.get(x, y, 3) > 0.9 {
                sr += r.get(x, y, 1) as f64;
                sf += f.get(x, y, 1) as f64;
                n += 1;
            }
        }
        if n > 0 {
            let (mr, mf) = (sr / n as f64, sf / n as f64);
            println!(
                "{y},{n},{mr:.4},{mf:.4},{:.2}",
                if mf > 0.0 { mr / mf } else { 0.0 }
            );
        }
    }
    Ok(())
}
