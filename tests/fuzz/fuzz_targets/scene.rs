//! The scene parser and validator on arbitrary text (plus one `--set`
//! override taken from the first line).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = cloudref::scene::Scene::from_toml_str(text, "fuzz.toml");
    // The first line as a KEY=VALUE override of the default scene.
    if let Some((k, v)) = text.lines().next().and_then(|l| l.split_once('=')) {
        let _ = cloudref::scene::Scene::from_toml_str_with_overrides("", "fuzz.toml", &[(k, v)]);
    }
});
