//! Several collectors per group (the paper's figure 12(b) and its proposed
//! remedy, "chercher plusieurs collecteurs par groupe d'ordres de dispersion,
//! avec différentes valeurs initiales"), measured against the reference.
//!
//! For every pixel whose eye ray crosses the mesh once, per light and order
//! group: the kernel's search (seed 1: c₀ = p, σ₀ = `render.sigma0_m`) and a
//! second search from another initial value (seed 2: c₀ = p, σ₀ = SIGMA0_2
//! metres: a search that starts local instead of from the whole lit
//! surface). Their transports T₁, T₂ are combined by each rule:
//! - `one`: T₁ (the kernel's image, the check that this reproduces it);
//! - `max`: max(T₁, T₂);
//! - `sum`: T₁ + T₂ where the two collectors are distinct
//!   (‖c₁ − c₂‖ > σ₁ + σ₂, two lit regions), else T₁ — the paper's reading:
//!   one collector misses the light of the other region;
//! - `mean`: (T₁ + T₂)/2 where distinct, else T₁.
//!
//! A group's radiance for a rule is the kernel's times
//! Σ_l E_l comb_l / Σ_l E_l T₁,l per channel (the segment's weight cancels).
//! Pixels whose eye ray crosses the mesh more than once keep the kernel's
//! value under every rule. Per rule the per-group ratios Σ render / Σ
//! reference over the pixels where the reference's opacity exceeds 0.5
//! (`validate::groups::group_bias`) and the share of pixel-groups whose two
//! collectors are distinct are printed as JSON lines; the time of the second
//! searches goes to stderr.
//!
//! `cargo run --release --example two_collectors -- SCENE.toml REFERENCE.exr [SIGMA0_2]`
//! (the reference of the same scene and size, `--truncated`, aerial
//! perspective off; `render.model = "paper"`).

mod common;

use glam::Vec3;
use rayon::prelude::*;

use cloudref::render::kernel::{self, MS_GROUPS};
use cloudref::scene::Scene;
use cloudref::transport::Group;
use cloudref::{Error, Result};

const RULES: [&str; 4] = ["one", "max", "sum", "mean"];

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

/// Per pixel and group: the kernel's radiance and the factor of each rule.
struct PixelGroups {
    factor: [[Vec3; MS_GROUPS]; RULES.len()],
    distinct: [bool; MS_GROUPS],
    ms: bool,
}

fn run() -> Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 3 && a.len() != 4 {
        return Err(Error::arg(
            "arguments",
            format!("{} given", a.len().saturating_sub(1)),
            "SCENE.toml REFERENCE.exr [SIGMA0_2]",
        ));
    }
    let scene = Scene::load(&a[1])?;
    let reference = cloudref::film::read_exr(&a[2])?;
    let sigma2: f32 = match a.get(3) {
        Some(s) => s
            .parse()
            .ok()
            .filter(|v: &f32| v.is_finite() && *v > 0.0)
            .ok_or_else(|| Error::arg("SIGMA0_2", s.clone(), "a size in metres, e.g. 100"))?,
        None => 100.0,
    };
    let prep = common::prepare(&scene, &reference)?;
    let (w, h) = (prep.frame.width, prep.frame.height);
    let t0 = std::time::Instant::now();
    let px: Vec<PixelGroups> = prep.frame.with_kernel(&prep.cloud, &prep.assets, |k| {
        let mut prm2 = k.params;
        prm2.sigma0 = sigma2;
        (0..w * h)
            .into_par_iter()
            .map(|i| pixel(k, &prm2, i % w, i / w))
            .collect()
    });
    eprintln!(
        "second searches: {:.2} s ({}×{}, σ0 of seed 2 = {sigma2} m)",
        t0.elapsed().as_secs_f64(),
        w,
        h
    );
    let ms: Vec<&PixelGroups> = px.iter().filter(|p| p.ms).collect();
    for (r, rule) in RULES.iter().enumerate() {
        let rep = common::rescaled_bias(&prep.film, &reference, 0.5, |i| px[i].factor[r])?;
        let groups: Vec<serde_json::Value> = rep
            .groups
            .iter()
            .map(|g| serde_json::json!({"group": g.group, "ratio": g.ratio, "reference_se": g.reference_se / g.reference.max(1e-30)}))
            .collect();
        let distinct: Vec<f64> = (0..MS_GROUPS)
            .map(|g| ms.iter().filter(|p| p.distinct[g]).count() as f64 / ms.len().max(1) as f64)
            .collect();
        println!(
            "{}",
            serde_json::json!({"rule": rule, "sigma0_2": sigma2, "pixels": rep.pixels, "groups": groups, "distinct_share": distinct})
        );
    }
    Ok(())
}

fn pixel(k: &kernel::Kernel, prm2: &kernel::KernelParams, x: u32, y: u32) -> PixelGroups {
    let mut pg = PixelGroups {
        factor: [[Vec3::ONE; MS_GROUPS]; RULES.len()],
        distinct: [false; MS_GROUPS],
        ms: false,
    };
    let Some((p, u)) = common::single_segment_ms(k, x, y) else {
        return pg;
    };
    pg.ms = true;
    for (g, d) in pg.distinct.iter_mut().enumerate() {
        let mut num = [Vec3::ZERO; RULES.len()];
        let mut den = Vec3::ZERO;
        for light in k.lights {
            let search = |prm: &kernel::KernelParams| {
                kernel::collector_search(
                    k.model,
                    light.maps,
                    light.to_light,
                    Group::multiple(g),
                    p,
                    u,
                    prm,
                )
            };
            let mut prm1 = k.params;
            prm1.iterations = light.iterations;
            let mut prm2 = *prm2;
            prm2.iterations = light.iterations;
            let (r1, r2) = (search(&prm1), search(&prm2));
            let apart = r1.t > 0.0 && r2.t > 0.0 && r1.c.distance(r2.c) > r1.sigma + r2.sigma;
            if light.single {
                *d |= apart;
            }
            let comb = [
                r1.t,
                r1.t.max(r2.t),
                if apart { r1.t + r2.t } else { r1.t },
                if apart { 0.5 * (r1.t + r2.t) } else { r1.t },
            ];
            for (n, c) in num.iter_mut().zip(comb) {
                *n += light.irradiance * c;
            }
            den += light.irradiance * r1.t;
        }
        for (r, n) in num.iter().enumerate() {
            pg.factor[r][g] = Vec3::select(den.cmpgt(Vec3::ZERO), *n / den, Vec3::ONE);
        }
    }
    pg
}
