//! What a second, coarser level of `render.ms_stride` would save: a
//! measurement, not a renderer setting.
//!
//! With `render.ms_stride = 2` every pixel of the lattice (even x and y)
//! runs each light's collector search; the other pixels take a light's
//! group radiance from their lattice corners where the corners agree
//! (`docs/algorithm.md`, *The multiple scattering's pixel stride*: one
//! multiple-scattering segment at the pixel and at every corner, the
//! pixel's distance to its shading point within one optical depth of the
//! corners', and `max − min ≤ ms_tolerance · max` of the corners' R + G + B
//! per light and group), and search the rest. A light's search is one
//! lockstep search of its 8 groups, so a (pixel, light) pair costs a search
//! as soon as one of its groups disagrees.
//!
//! This example shades the stride-2 lattice as the render does (each
//! lattice pixel's radiance per unit weight, per light and group), marches
//! every other pixel's eye ray, and counts the (pixel, light) searches:
//!
//! - `lattice`: the lattice's, one per light and multiple-scattering pixel;
//! - `others`: the other pixels' that the rule above leaves to a search;
//! - `level1_avoidable`: of the lattice's searches at the pixels that are
//!   not on the stride-4 lattice (x or y ≡ 2 mod 4), those whose stride-4
//!   corners (the same rule, corners 4 pixels apart) agree in all 8 groups:
//!   the searches a two-level lattice (stride 4, then the stride-2 pixels
//!   from it, then the rest as now) would not run there.
//!
//! It prints one JSON line with the counts, `others_by_disagreeing_groups`
//! (the `others` searches whose light had 1, 2, … 8 groups that disagree;
//! the rest of `others` are the pixels where the rule's segment, image or
//! distance conditions fail), `others_by_group` (per order group 2 … 31+,
//! the `others` searches in which that group disagreed),
//! `ms_interpolated_transports` (the (pixel,
//! light, group) transports the stride-2 render interpolates: the field of
//! `cloudref render --json` of the same scene at `render.ms_stride = 2`,
//! which checks that this count follows the render's rule) and
//! `saved_share`,
//! `level1_avoidable / (lattice + others)`: the share of the stride-2
//! render's searches that the second level would avoid (an upper bound of
//! its saving on the searches: the second level's interpolated lattice
//! values are blends, which the last level then blends again).
//!
//! `cargo run --release --example stride_levels -- SCENE.toml [key=value]…`
//! (each `key=value` as `--set` takes it; the scene's `render.ms_tolerance`
//! is the rule's tolerance).

use glam::Vec3;
use rayon::prelude::*;

use cloudref::geometry::CloudGeometry;
use cloudref::render::kernel::{self, Kernel, MAX_LIGHTS, MS_GROUPS};
use cloudref::render::{Assets, Frame, RenderSettings};
use cloudref::scene::Scene;
use cloudref::{Error, Result};

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

/// What the rule reads of one pixel.
#[derive(Clone, Copy, Default)]
struct Node {
    /// Radiance per unit weight, per light and group (lattice pixels only).
    unit: [[Vec3; MS_GROUPS]; MAX_LIGHTS],
    /// Distance from the eye to the shading point (one segment only).
    dist: Option<f32>,
    /// Multiple scattering was shaded.
    ms: bool,
}

fn run() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "SCENE.toml [key=value]…";
    let Some(path) = args.get(1) else {
        return Err(Error::arg("arguments", "no scene", usage));
    };
    let mut overrides: Vec<(&str, &str)> = Vec::new();
    for a in &args[2..] {
        match a.split_once('=') {
            Some(kv) => overrides.push(kv),
            None => return Err(Error::arg("arguments", a.clone(), usage)),
        }
    }
    let scene = Scene::load_with_overrides(path, &overrides)?;
    let settings = RenderSettings::default();
    let cloud = CloudGeometry::build(&scene)?;
    let assets = Assets::prepare(&scene, None)?;
    let frame = Frame::prepare(&scene, &settings, &cloud)?;
    let (w, h) = (frame.width, frame.height);
    let tol = scene.render.ms_tolerance;
    let counts = frame.with_kernel(&cloud, &assets, |k| {
        let nodes: Vec<Node> = (0..w * h)
            .into_par_iter()
            .map(|i| node(k, i % w, i / w))
            .collect();
        count(k, &nodes, w, h, tol)
    });
    let ([lattice, others, level1, level1_avoidable, interpolated], [disagreeing, by_group]) =
        counts;
    println!(
        "{}",
        serde_json::json!({
            "scene": path,
            "width": w,
            "height": h,
            "ms_tolerance": tol,
            "lattice": lattice,
            "others": others,
            "level1": level1,
            "level1_avoidable": level1_avoidable,
            "others_by_disagreeing_groups": disagreeing,
            "others_by_group": by_group,
            "ms_interpolated_transports": interpolated,
            "saved_share": level1_avoidable as f64 / (lattice + others).max(1) as f64,
        })
    );
    Ok(())
}

/// Pixel (x, y): its march, and on the stride-2 lattice its searches.
fn node(k: &Kernel, x: u32, y: u32) -> Node {
    let lattice = x.is_multiple_of(2) && y.is_multiple_of(2);
    let mut n = Node::default();
    kernel::shade_pixel_with(k, x, y, |reqs, dir, out| {
        n.ms = !reqs.is_empty();
        if let [r] = reqs {
            n.dist = Some(r.p.distance(k.camera.origin));
        }
        if lattice {
            for r in reqs {
                kernel::shade_ms(k, r, dir, out, Some(&mut n.unit));
            }
        }
    });
    n
}

/// Per light, the mask of the groups pixel (x, y) could not interpolate
/// from its corners `s` pixels apart (the rule of the module docs; 0: the
/// light runs no search); `None` where the segment, image or distance
/// conditions fail (every light searches).
fn agrees(
    k: &Kernel,
    nodes: &[Node],
    (w, h): (u32, u32),
    s: u32,
    tol: f32,
    x: u32,
    y: u32,
) -> Option<[u32; MAX_LIGHTS]> {
    let dist = nodes[(y * w + x) as usize].dist?;
    let (i0, j0) = (x / s * s, y / s * s);
    let (rx, ry) = (x % s, y % s);
    if (rx > 0 && i0 + s >= w) || (ry > 0 && j0 + s >= h) {
        return None;
    }
    let mut corners = Vec::with_capacity(4);
    for (dx, dy) in [(0, 0), (s, 0), (0, s), (s, s)] {
        if (dx > 0 && rx == 0) || (dy > 0 && ry == 0) {
            continue; // a weight-0 corner
        }
        corners.push(&nodes[((j0 + dy) * w + i0 + dx) as usize]);
    }
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for c in &corners {
        let d = c.dist?;
        lo = lo.min(d);
        hi = hi.max(d);
    }
    let slack = 1.0 / k.params.kappa;
    if !(dist >= lo - slack && dist <= hi + slack) {
        return None;
    }
    let mut out = [0u32; MAX_LIGHTS];
    for (l, o) in out.iter_mut().enumerate().take(k.lights.len()) {
        for g in 0..MS_GROUPS {
            let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
            for c in &corners {
                let v = c.unit[l][g];
                let m = v.x + v.y + v.z;
                lo = lo.min(m);
                hi = hi.max(m);
            }
            if hi - lo > tol * hi {
                *o |= 1 << g;
            }
        }
    }
    Some(out)
}

/// `[lattice, others, level1, level1_avoidable, interpolated transports]`
/// (module docs); per number n = 1 … 8 of disagreeing groups, the `others`
/// searches whose light had n (index n − 1); per group, the `others`
/// searches in which it disagreed (neither counts the searches where the
/// rule's other conditions failed).
fn count(
    k: &Kernel,
    nodes: &[Node],
    w: u32,
    h: u32,
    tol: f32,
) -> ([u64; 5], [[u64; MS_GROUPS]; 2]) {
    let nl = k.lights.len();
    let lights = nl as u64;
    let mut c = [0u64; 5];
    let mut hist = [0u64; MS_GROUPS];
    let mut by_group = [0u64; MS_GROUPS];
    for y in 0..h {
        for x in 0..w {
            let n = &nodes[(y * w + x) as usize];
            if !n.ms {
                continue;
            }
            let lattice = x.is_multiple_of(2) && y.is_multiple_of(2);
            if lattice {
                c[0] += lights;
                if !(x.is_multiple_of(4) && y.is_multiple_of(4)) {
                    c[2] += lights;
                    if let Some(a) = agrees(k, nodes, (w, h), 4, tol, x, y) {
                        c[3] += a[..nl].iter().filter(|&&m| m == 0).count() as u64;
                    }
                }
            } else {
                match agrees(k, nodes, (w, h), 2, tol, x, y) {
                    Some(a) => {
                        for &m in &a[..nl] {
                            let v = m.count_ones();
                            c[4] += (MS_GROUPS as u32 - v) as u64;
                            if v > 0 {
                                c[1] += 1;
                                hist[v as usize - 1] += 1;
                                for (g, n) in by_group.iter_mut().enumerate() {
                                    *n += (m >> g & 1) as u64;
                                }
                            }
                        }
                    }
                    None => c[1] += lights,
                }
            }
        }
    }
    (c, [hist, by_group])
}
