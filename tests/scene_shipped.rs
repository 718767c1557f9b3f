//! Every shipped scene loads, and its mesh is watertight and consistently wound.

use cloudref::geometry::CloudGeometry;
use cloudref::scene::scene_mesh;
use cloudref::scene::{Scene, Shape};

fn shipped() -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut v: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_scene_has_a_closed_consistent_mesh() {
    let files = shipped();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for want in [
        "cumulus.toml",
        "slab.toml",
        "sphere.toml",
        "stratocumulus.toml",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} missing from scenes/"
        );
    }
    for f in &files {
        let s = Scene::load(f).unwrap_or_else(|e| panic!("{e}"));
        let (mesh, warnings) = scene_mesh(&s, s.time).unwrap_or_else(|e| panic!("{e}"));
        let r = mesh.validate();
        assert!(r.is_closed_and_consistent(), "{}: {r:?}", f.display());
        assert!(
            r.signed_volume > 0.0,
            "{}: normals must point outward",
            f.display()
        );
        assert!(warnings.is_empty(), "{}: {warnings:?}", f.display());
        let n = mesh.triangle_count();
        let file = f.file_name().unwrap().to_string_lossy();
        match s.cloud.shape {
            // The paper's 130 000-triangle layer (§9); other layers are
            // smaller grids of the same generator (4n² + 8n triangles).
            Shape::Stratocumulus if file == "stratocumulus.toml" => {
                assert!((125_000..=135_000).contains(&n), "{n}")
            }
            Shape::Stratocumulus => {
                let c = s.cloud.stratocumulus.as_ref().map_or(180, |st| st.cells) as usize;
                assert_eq!(n, 4 * c * c + 8 * c, "{file}")
            }
            Shape::Cumulus => assert!((4_000..=6_000).contains(&n), "{n}"),
            _ => assert!(n >= 12),
        }
    }
}

#[test]
fn the_default_scene_is_a_cumulus_with_hypertexture_and_stratocumulus_animates() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let s = Scene::load_with_overrides(
        dir.join("cumulus.toml"),
        &[("render.distance_field_resolution", "64")],
    )
    .unwrap();
    assert_eq!(s.cloud.shape, Shape::Cumulus);
    assert!(s.cloud.hypertexture.enabled);
    let g = CloudGeometry::build(&s).unwrap();
    assert!(g.hypertexture().is_some());
    let st = Scene::load(dir.join("stratocumulus.toml")).unwrap();
    assert!(!st.cloud.hypertexture.enabled);
    let a = scene_mesh(&st, 0.0).unwrap().0;
    let b = scene_mesh(&st, 30.0).unwrap().0;
    assert_eq!(a.triangles, b.triangles);
    assert_ne!(a.positions, b.positions);
}

/// The default cumulus renders with the finite-extent model, the shading
/// depth cap, and the sky and ground lights' maps at half the sun's
/// resolution and their searches capped at 2 lookups, the searches on every
/// second pixel (`render.ms_stride = 2`); `cumulus-paper.toml`
/// is the same cloud, view and lights with
/// the paper's method as published (the file a port of the paper validates
/// against). Nothing else may drift apart between the two.
#[test]
fn the_default_cumulus_and_its_paper_twin_differ_only_in_the_model_the_cap_the_diffuse_lights_and_the_stride(
) {
    use cloudref::scene::Model;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let default = Scene::load(dir.join("cumulus.toml")).unwrap();
    let mut paper = Scene::load(dir.join("cumulus-paper.toml")).unwrap();
    assert_eq!(default.render.model, Model::Finite);
    assert_eq!(default.render.shading_depth, Some(1.0));
    assert_eq!(paper.render.model, Model::Paper);
    assert_eq!(paper.render.shading_depth, None);
    assert_eq!(default.render.diffuse_lightmap_resolution, Some(256));
    assert_eq!(paper.render.diffuse_lightmap_resolution, None);
    assert_eq!(default.render.diffuse_iterations, Some(2));
    assert_eq!(paper.render.diffuse_iterations, None);
    assert_eq!(paper.render.lightmap_resolution, 512);
    assert_eq!(default.render.ms_stride, 2);
    assert_eq!(paper.render.ms_stride, 1);
    paper.render.model = default.render.model;
    paper.render.ms_stride = default.render.ms_stride;
    paper.render.shading_depth = default.render.shading_depth;
    paper.render.diffuse_lightmap_resolution = default.render.diffuse_lightmap_resolution;
    paper.render.diffuse_iterations = default.render.diffuse_iterations;
    paper.source = default.source.clone();
    assert_eq!(paper, default);
}
