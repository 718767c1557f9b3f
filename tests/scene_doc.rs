//! docs/scene-format.md's complete example is exactly the defaults (plus the
//! hypertexture switch and the explicit optional tables), so the page and the
//! code cannot drift apart.

use cloudref::scene::{CumulusShape, Droplets, Scene};

#[test]
fn the_documented_example_equals_the_defaults() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/scene-format.md"))
        .unwrap();
    let start = doc.find("## Complete example").unwrap();
    let block = &doc[start..];
    let open = block.find("```toml\n").unwrap() + "```toml\n".len();
    let close = block[open..].find("```").unwrap();
    let text = &block[open..open + close];
    let parsed =
        Scene::from_toml_str(text, "docs/scene-format.md").unwrap_or_else(|e| panic!("{e}"));
    let mut expected = Scene {
        source: parsed.source.clone(),
        base_dir: parsed.base_dir.clone(),
        ..Default::default()
    };
    expected.sun.elevation_deg = Some(40.0);
    expected.sun.azimuth_deg = Some(30.0);
    expected.cloud.cumulus = Some(CumulusShape::default());
    expected.cloud.droplets = Some(Droplets::default());
    expected.cloud.hypertexture.enabled = true;
    assert_eq!(parsed, expected);
    // The defaults of Sun's optional angles are the documented ones.
    assert_eq!(parsed.sun.to_sun(), Scene::default().sun.to_sun());
}
