//! Scene TOML (`frostbed simulate SCENE.toml`): parse, then validation and reduction to
//! the engine's parameters.
#![no_main]

use frostbed::sim::Scene;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(scene) = Scene::from_toml(text) {
        let _ = scene.to_params();
    }
});
