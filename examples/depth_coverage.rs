//! A depth-aware coverage for the finite-extent model (`render.model =
//! "finite"`), measured against the reference (`docs/validation.md`, *A
//! depth-aware coverage, measured*).
//!
//! The finite model scales each group's T by the share C of its collector
//! (a Gaussian of RMS radius σ around c) that lies on the cloud as the light
//! sees it: a texel counts fully wherever its light ray meets the cloud. A
//! cloud that curves away below its lit surface (a sphere, a cumulus) is
//! covered in the light's view by columns that get shallower toward the
//! edge. The variant tried here counts a texel in proportion to the depth
//! its column holds: A_L(x) = A(x)·min(1, H(x)/L), H the column's thickness
//! along the light (the level-0 maps' Zmax − Zmin), one L per group and
//! light, from summed-area tables of A_L at L = 12.5·2^(e/4) m, e = 0 … 39.
//! Rules (comma-separated):
//! - `0`: the kernel's coverage (its image, to check the reproduction);
//! - `hK`: L = K·H_c, H_c the thickness along the light of the slab the
//!   group's lookup read (the maps filtered at σ, at c), from the table of
//!   the largest L ≤ K·H_c (a layer of uniform thickness keeps C exactly);
//! - `sK`: L = K·σ, interpolated linearly in log₂ L between the two tables
//!   around it;
//! - `mK`: no table: the coverage A of the light maps' trilinear fetch at
//!   (c, K·σ), the MIP pyramid's filter instead of the Gaussian;
//! - `vK`, `xK`, `aK`: the eye's side too. C_e is the coverage of the
//!   Gaussian of RMS σ around the shading point p in an orthographic map of
//!   the cloud along the camera's axis (built as a light's, 512²), the
//!   reciprocal of the light's collector; `vK`: C_l^(1−K)·C_e^K; `xK`:
//!   C_l·C_e^K; `aK`: C_l·C_e^w with w = K·min(1, 1 − cos θ), θ the angle
//!   at p between the light and the eye (w = 0 where the eye looks along
//!   the light, whose map then sees what the eye's does).
//!
//! For every pixel whose eye ray crosses the mesh once, per light and group,
//! the kernel's search gives (T, c, σ) and the factor of a rule is
//! Σ_l E_l T_l C′_l / Σ_l E_l T_l C_l per channel (C the kernel's own
//! coverage; the segment's weight cancels); pixels whose eye ray crosses the
//! mesh more than once keep the kernel's value. Per rule, the per-group
//! ratios Σ render / Σ reference over the pixels where the reference's
//! opacity exceeds 0.01 (`validate::groups::group_bias`; "total" includes
//! order 1, which the coverage does not touch) are printed as JSON lines.
//!
//! `cargo run --release --example depth_coverage -- SCENE.toml REFERENCE.exr [RULES] [key=value]…`
//! (the reference of the same scene, size and overrides, `--truncated`; the
//! scene with `render.model = "finite"`; default rules `0,s1,h1`; each
//! `key=value` as `--set` takes it). `STUDY_DEPTH=RULES
//! scripts/finite_study.sh` runs it on every case of the finite model's
//! table.

mod common;

use glam::Vec3;
use rayon::prelude::*;

use cloudref::lightmaps::{CoverageSat, LightMaps};
use cloudref::render::kernel::{self, MS_GROUPS};
use cloudref::scene::Scene;
use cloudref::shader::lightmap::channel;
use cloudref::transport::Group;
use cloudref::{Error, Result};

/// The depths L of the tables: 12.5·2^(e/4) m, e = 0 … 39 (12.5 m to
/// 10.8 km).
const DEPTHS: usize = 40;
const L0: f32 = 12.5;
const PER_OCTAVE: f32 = 4.0;

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

/// A rule for the depth L.
#[derive(Clone, Copy)]
enum Depth {
    /// The kernel's coverage (no depth).
    Kernel,
    /// L = K·σ_g.
    Sigma(f32),
    /// L = K·H_c, H_c the column thickness along the light of the slab the
    /// group's last lookup read (the maps filtered at σ, at c).
    Column(f32),
    /// No depth: the coverage A of the light maps' trilinear fetch at
    /// (c, K·σ), the MIP pyramid's filter instead of the Gaussian.
    Mip(f32),
    /// The eye's side too: C_l^(1−K) · C_e^K, C_e the coverage of the
    /// Gaussian of RMS σ around the shading point p in an orthographic map
    /// of the cloud along the camera's axis (reciprocity: the eye's own
    /// collector).
    Eye(f32),
    /// C_l · C_e^K.
    EyeProduct(f32),
    /// C_l · C_e^w, w = K·min(1, 1 − cos θ), θ between the light and the
    /// eye as seen from p (0 when the eye looks along the light: the two
    /// projections are then the same).
    EyeAngle(f32),
}

impl Depth {
    fn parse(v: &str) -> Option<Depth> {
        let k = |t: &str| t.parse().ok().filter(|k: &f32| k.is_finite() && *k > 0.0);
        match v {
            "0" => Some(Depth::Kernel),
            _ if v.starts_with('s') => k(&v[1..]).map(Depth::Sigma),
            _ if v.starts_with('h') => k(&v[1..]).map(Depth::Column),
            _ if v.starts_with('m') => k(&v[1..]).map(Depth::Mip),
            _ if v.starts_with('v') => k(&v[1..]).map(Depth::Eye),
            _ if v.starts_with('x') => k(&v[1..]).map(Depth::EyeProduct),
            _ if v.starts_with('a') => k(&v[1..]).map(Depth::EyeAngle),
            _ => None,
        }
    }

    fn name(self) -> String {
        match self {
            Depth::Kernel => "kernel".into(),
            Depth::Sigma(k) => format!("{k}·σ"),
            Depth::Column(k) => format!("{k}·H_c"),
            Depth::Mip(k) => format!("MIP at {k}·σ"),
            Depth::Eye(k) => format!("C_l^(1-{k}) C_e^{k}"),
            Depth::EyeProduct(k) => format!("C_l C_e^{k}"),
            Depth::EyeAngle(k) => format!("C_l C_e^({k} min(1, 1-cos))"),
        }
    }
}

/// A light's depth-aware tables, one per L.
struct DepthTables(Vec<CoverageSat>);

impl DepthTables {
    fn build(maps: &LightMaps) -> DepthTables {
        let l0 = &maps.pyramid().levels()[0];
        DepthTables(
            (0..DEPTHS)
                .map(|e| {
                    let l = L0 * (e as f32 / PER_OCTAVE).exp2();
                    CoverageSat::from_coverage(maps.frame().view(), l0.width, l0.height, |i, j| {
                        let t = l0.at(i, j);
                        let a = t[channel::A];
                        if a > 0.0 {
                            let h = (t[channel::AZ_MAX] - t[channel::AZ_MIN]) / a;
                            a * (h / l).clamp(0.0, 1.0)
                        } else {
                            0.0
                        }
                    })
                })
                .collect(),
        )
    }

    /// C_L at (c, σ) from the table of the largest L ≤ `l` (the first
    /// below 12.5 m): a column as thick as `l` counts fully.
    fn coverage_floor(&self, l: f32, c: Vec3, sigma: f32) -> f32 {
        let x = ((l / L0).max(1.0).log2() * PER_OCTAVE).min((DEPTHS - 1) as f32);
        self.0[x.floor() as usize].lateral_coverage(c, sigma)
    }

    /// C_L at (c, σ): log-linear in L between the tables around `l`.
    fn coverage(&self, l: f32, c: Vec3, sigma: f32) -> f32 {
        let x = ((l / L0).max(1.0).log2() * PER_OCTAVE).min((DEPTHS - 1) as f32);
        let i = (x.floor() as usize).min(DEPTHS - 2);
        let f = x - i as f32;
        let (a, b) = (
            self.0[i].lateral_coverage(c, sigma),
            self.0[i + 1].lateral_coverage(c, sigma),
        );
        a + f * (b - a)
    }
}

fn run() -> Result<()> {
    let usage = "SCENE.toml REFERENCE.exr [K,K,…] [key=value]…";
    let args = common::scene_and_reference_args(usage)?;
    let (sets, rest): (Vec<&String>, Vec<&String>) =
        args[3..].iter().partition(|s| s.contains('='));
    if rest.len() > 1 {
        return Err(Error::arg("arguments", format!("{rest:?}"), usage));
    }
    let overrides: Vec<(&str, &str)> = sets.iter().filter_map(|s| s.split_once('=')).collect();
    let scene = Scene::load_with_overrides(&args[1], &overrides)?;
    let reference = cloudref::film::read_exr(&args[2])?;
    let ks: Vec<Depth> = match rest.first() {
        Some(s) => s
            .split(',')
            .map(|v| Depth::parse(v.trim()))
            .collect::<Option<_>>()
            .ok_or_else(|| {
                Error::arg(
                    "rules",
                    s.to_string(),
                    "e.g. 0,s1,h1,m2,x1 (sK: L = K·σ, hK: L = K·H_c, mK: the MIP fetch at K·σ, vK/xK/aK: the eye's coverage)",
                )
            })?,
        None => vec![Depth::Kernel, Depth::Sigma(1.0), Depth::Column(1.0)],
    };
    let prep = common::prepare(&scene, &reference)?;
    let (w, h) = (prep.frame.width, prep.frame.height);
    let factors: Vec<Vec<[Vec3; MS_GROUPS]>> =
        prep.frame.with_kernel(&prep.cloud, &prep.assets, |k| {
            let tables: Vec<DepthTables> = k
                .lights
                .iter()
                .map(|l| DepthTables::build(l.maps))
                .collect();
            let eye_maps = LightMaps::build_cloud(
                &prep.cloud,
                -k.camera.forward,
                &cloudref::lightmaps::LightMapSettings::default(),
            )?;
            let eye = CoverageSat::build(&eye_maps);
            (0..w * h)
                .into_par_iter()
                .map(|i| pixel(k, &tables, &eye, &ks, i % w, i / w))
                .collect::<Result<_>>()
        })?;
    for (r, kf) in ks.iter().enumerate() {
        let rep = common::rescaled_bias(&prep.film, &reference, 0.01, |i| factors[i][r])?;
        println!(
            "{}",
            serde_json::json!({"rule": kf.name(), "pixels": rep.pixels, "groups": common::groups_json(&rep)})
        );
    }
    Ok(())
}

/// Per K and group, the factor on the kernel's group radiance.
fn pixel(
    k: &kernel::Kernel,
    tables: &[DepthTables],
    eye: &CoverageSat,
    ks: &[Depth],
    x: u32,
    y: u32,
) -> Result<Vec<[Vec3; MS_GROUPS]>> {
    let mut f = vec![[Vec3::ONE; MS_GROUPS]; ks.len()];
    let Some((p, u)) = common::single_segment_ms(k, x, y) else {
        return Ok(f);
    };
    for g in 0..MS_GROUPS {
        let mut num = vec![Vec3::ZERO; ks.len()];
        let mut den = Vec3::ZERO;
        for (light, tab) in k.lights.iter().zip(tables) {
            let Some(cov) = light.coverage else {
                return Err(Error::arg(
                    "render.model",
                    "not \"finite\"",
                    "measure a scene with render.model = \"finite\" (--set 'render.model=\"finite\"')",
                ));
            };
            let mut prm = k.params;
            prm.iterations = light.iterations;
            let r = kernel::collector_search(
                k.model,
                light.maps,
                light.to_light,
                Group::multiple(g),
                p,
                u,
                &prm,
            );
            if r.t <= 0.0 {
                continue;
            }
            den += light.irradiance * (r.t * cov.lateral_coverage(r.c, r.sigma));
            for (n, &kf) in num.iter_mut().zip(ks) {
                let c = match kf {
                    Depth::Kernel => cov.lateral_coverage(r.c, r.sigma),
                    Depth::Sigma(f) => tab.coverage(f * r.sigma, r.c, r.sigma),
                    Depth::Mip(f) => light.maps.surface(r.c, f * r.sigma).coverage,
                    Depth::Eye(f) => {
                        let (cl, ce) = (
                            cov.lateral_coverage(r.c, r.sigma),
                            eye.lateral_coverage(p, r.sigma),
                        );
                        cl.powf(1.0 - f) * ce.powf(f)
                    }
                    Depth::EyeAngle(f) => {
                        let cos = light.to_light.dot(u).clamp(-1.0, 1.0);
                        let w = f * (1.0 - cos).min(1.0);
                        cov.lateral_coverage(r.c, r.sigma)
                            * eye.lateral_coverage(p, r.sigma).powf(w)
                    }
                    Depth::EyeProduct(f) => {
                        cov.lateral_coverage(r.c, r.sigma)
                            * eye.lateral_coverage(p, r.sigma).powf(f)
                    }
                    Depth::Column(f) => {
                        let s = light.maps.surface(r.c, r.sigma);
                        if s.covered() {
                            tab.coverage_floor(f * (s.z_max - s.z_min), r.c, r.sigma)
                        } else {
                            cov.lateral_coverage(r.c, r.sigma)
                        }
                    }
                };
                *n += light.irradiance * (r.t * c);
            }
        }
        for (fr, n) in f.iter_mut().zip(&num) {
            fr[g] = Vec3::select(den.cmpgt(Vec3::ZERO), *n / den, Vec3::ONE);
        }
    }
    Ok(f)
}
