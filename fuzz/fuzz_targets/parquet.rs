//! The PARQUET reader of `append`, through pass 1 (resolve, parse, validate, hash):
//! whatever the bytes, a result or a clear error, never a panic.
#![no_main]

#[path = "common.rs"]
mod common;

use frostbed::store::ingest::{Input, RunMeta};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = common::input_file("input.parquet", data);
    let meta = RunMeta {
        width: Some(20.0),
        check_overlap: Some(true),
        ..RunMeta::default()
    };
    if let Ok(input) = Input::resolve(&path, &meta) {
        let _ = input.validate();
    }
});
