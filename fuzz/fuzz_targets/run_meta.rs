//! Run metadata (`append --run-meta META.toml`): TOML, then every check `append` makes
//! of it before reading data (fields, units, box), and its scene JSON.
#![no_main]

use std::path::Path;

use frostbed::store::ingest::RunMeta;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(meta) = toml::from_str::<RunMeta>(text) else {
        return;
    };
    let file = Path::new("input.csv");
    if meta.check(file).is_ok() {
        let _ = meta.convert();
        let _ = meta.box_spec();
        let _ = meta.scene_json();
    }
});
