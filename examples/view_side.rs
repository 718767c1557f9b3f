//! Which side of its tangent slab the eye sees the shading point from,
//! measured against the reference (`docs/validation.md`, *The terminator*).
//!
//! The kernel reads the canonical table with μ_V = u·N, u toward the eye and
//! N the lit face's normal: μ_V > 0 puts the eye on the lit side of the slab.
//! Where the shading point p lies on the slab's far face (d = t: the eye
//! looks at the side of the cloud that the light leaves), the table's
//! radiance toward such an eye is the slab's upward radiance at its lower
//! boundary, zero by the boundary condition. On a side-lit cloud that is
//! most of its shadowed half: the eye sees the surface there head-on while
//! the slab, built along the light, puts it below. The rules below read the
//! table with the eye mirrored through the slab's plane (μ_V → −μ_V, the
//! same ψ_V: the radiance that leaves the far face) where:
//! - `paper`: never (the kernel's image, to check the reproduction);
//! - `far`: p is on or beyond the far face (d ≥ t) and μ_V > 0;
//! - `nearer`: p is nearer the far face than the lit one (t − d < d) and
//!   μ_V > 0.
//!
//! The mirrored lookup also gives the collector's offset, so the search
//! moves with it. Each rule renders the scene at the reference's size with
//! the table wrapped (`CanonicalModel`, the kernel's own code otherwise)
//! and prints, as one JSON line, the per-group ratios Σ render / Σ
//! reference over the pixels where the reference's opacity exceeds 0.01
//! (`validate::groups::group_bias`, as `cloudref tradeoff` and
//! `scripts/finite_study.sh` count them); with `bands=N` also per band of
//! N equal column ranges of the image (the reference's share of the light
//! in each).
//!
//! `cargo run --release --example view_side -- SCENE.toml REFERENCE.exr [RULES] [bands=N] [key=value]…`
//! (the reference of the same scene, size and overrides, `--truncated`;
//! default rules `paper,far,nearer`; each `key=value` as `--set` takes it).
//! `STUDY_VIEW=RULES scripts/finite_study.sh` runs it on every case of the
//! finite model's table.

mod common;

use std::sync::Arc;

use cloudref::film::{Film, DEFAULT_LAYER};
use cloudref::geometry::CloudGeometry;
use cloudref::render::{render_cloud, Assets, RenderSettings};
use cloudref::scene::Scene;
use cloudref::transport::{Canonical, CanonicalModel, Group};
use cloudref::validate::groups::group_bias;
use cloudref::{Error, Result};

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

/// Where the eye is mirrored through the slab's plane.
#[derive(Clone, Copy, PartialEq)]
enum Rule {
    Paper,
    Far,
    Nearer,
}

impl Rule {
    fn parse(v: &str) -> Option<Rule> {
        match v {
            "paper" => Some(Rule::Paper),
            "far" => Some(Rule::Far),
            "nearer" => Some(Rule::Nearer),
            _ => None,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Rule::Paper => "paper",
            Rule::Far => "far",
            Rule::Nearer => "nearer",
        }
    }

    /// Whether the eye at `mu_v` is mirrored at depth `d` of a slab `t`
    /// thick (optical depths).
    fn mirrors(self, mu_v: f32, d: f32, t: f32) -> bool {
        mu_v > 0.0
            && match self {
                Rule::Paper => false,
                Rule::Far => d >= t && t > 0.0,
                Rule::Nearer => t - d < d,
            }
    }
}

/// The table seen through a rule.
struct Mirrored {
    inner: Arc<dyn CanonicalModel>,
    rule: Rule,
}

impl CanonicalModel for Mirrored {
    fn lookup(
        &self,
        group: Group,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> Canonical {
        let mu = if self.rule.mirrors(mu_v, d_tau, t_tau) {
            -mu_v
        } else {
            mu_v
        };
        self.inner.lookup(group, mu, psi_v, mu_l, d_tau, t_tau)
    }

    fn name(&self) -> &str {
        self.rule.name()
    }
}

/// `reference` with its opacity zeroed outside columns `[x0, x1)`.
fn band(reference: &Film, x0: usize, x1: usize) -> Result<Film> {
    let mut r = reference.clone();
    let id = r
        .layer_id(DEFAULT_LAYER)
        .ok_or_else(|| Error::arg("reference", "has no main layer", "pass a reference EXR"))?;
    let layer = r.layer_mut(id);
    let a = layer
        .channel_index("A")
        .ok_or_else(|| Error::arg("reference", "has no opacity", "pass a reference EXR"))?;
    for y in 0..reference.height() {
        for x in (0..x0).chain(x1..reference.width()) {
            layer.set(x, y, a, 0.0);
        }
    }
    Ok(r)
}

fn run() -> Result<()> {
    let usage = "SCENE.toml REFERENCE.exr [paper,far,nearer] [bands=N] [key=value]…";
    let args = common::scene_and_reference_args(usage)?;
    let mut bands = 0usize;
    let mut overrides: Vec<(&str, &str)> = Vec::new();
    let mut rest = Vec::new();
    for a in &args[3..] {
        match a.split_once('=') {
            Some(("bands", n)) => {
                bands = n
                    .parse()
                    .ok()
                    .filter(|n| *n > 0)
                    .ok_or_else(|| Error::arg("bands", n.to_string(), "a positive count"))?;
            }
            Some(kv) => overrides.push(kv),
            None => rest.push(a),
        }
    }
    if rest.len() > 1 {
        return Err(Error::arg("arguments", format!("{rest:?}"), usage));
    }
    let rules: Vec<Rule> = match rest.first() {
        Some(s) => s
            .split(',')
            .map(|v| Rule::parse(v.trim()))
            .collect::<Option<_>>()
            .ok_or_else(|| Error::arg("rules", s.to_string(), "e.g. paper,far,nearer"))?,
        None => vec![Rule::Paper, Rule::Far, Rule::Nearer],
    };
    let scene = Scene::load_with_overrides(&args[1], &overrides)?;
    let reference = cloudref::film::read_exr(&args[2])?;
    let settings = RenderSettings {
        width: Some(reference.width() as u32),
        height: Some(reference.height() as u32),
        ..RenderSettings::default()
    };
    let cloud = CloudGeometry::build(&scene)?;
    let plain = Assets::prepare(&scene, None)?;
    let w = reference.width();
    let bounds: Vec<(usize, usize)> = (0..bands)
        .map(|b| (b * w / bands, (b + 1) * w / bands))
        .collect();
    let total = group_bias(&reference, &reference, 0.01)?;
    let all = total.group("total").map_or(0.0, |g| g.reference);
    for rule in rules {
        let assets = Assets {
            model: Arc::new(Mirrored {
                inner: plain.model.clone(),
                rule,
            }),
            phase: plain.phase.clone(),
        };
        let film = render_cloud(&scene, &settings, &assets, &cloud)?.film;
        let rep = group_bias(&film, &reference, 0.01)?;
        let mut per_band = Vec::new();
        for &(x0, x1) in &bounds {
            let r = band(&reference, x0, x1)?;
            let b = group_bias(&film, &r, 0.01)?;
            let share = b.group("total").map_or(0.0, |g| g.reference) / all;
            per_band.push(serde_json::json!({
                "columns": [x0, x1], "pixels": b.pixels, "reference_share": share,
                "groups": common::groups_json(&b),
            }));
        }
        println!(
            "{}",
            serde_json::json!({"rule": rule.name(), "pixels": rep.pixels,
                "groups": common::groups_json(&rep), "bands": per_band})
        );
    }
    Ok(())
}
