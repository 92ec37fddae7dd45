//! Pipeline TOML (`frostbed run PIPELINE`): parse, validate and expand into scenes.
//! The base scenes the seeds name (`base.toml`, `elastic.toml`) sit beside the input.
#![no_main]

#[path = "common.rs"]
mod common;

use std::sync::Once;

use frostbed::pipeline::Pipeline;
use libfuzzer_sys::fuzz_target;

const BASE: &str = include_str!("../../tests/data/tiny-pipeline/base.toml");
const ELASTIC: &str = include_str!("../../data/scenes/elastic-mu40.toml");

fuzz_target!(|data: &[u8]| {
    static BASES: Once = Once::new();
    BASES.call_once(|| {
        common::input_file("base.toml", BASE.as_bytes());
        common::input_file("elastic.toml", ELASTIC.as_bytes());
    });
    let path = common::input_file("pipeline.toml", data);
    let _ = Pipeline::parse(&path);
});
