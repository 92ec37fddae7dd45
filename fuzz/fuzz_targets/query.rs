//! `frostbed query "SQL"`: polars SQL over a small store (two imported runs), built once
//! per process. A query may fail, never panic, and never changes the store.
#![no_main]

#[path = "common.rs"]
mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use frostbed::store::ingest::{append, RunMeta};
use frostbed::store::{Store, WriterOptions};
use libfuzzer_sys::fuzz_target;

fn csv(seed: u64) -> String {
    let mut s = String::from("t,id,x,z,vx,vz\n");
    for k in 0..3 {
        for i in 0..10u64 {
            let u = ((i * 7 + seed * 13 + k) % 10) as f64 / 10.0;
            s.push_str(&format!(
                "{},{i},{},{},{},{}\n",
                0.5 * k as f64,
                1.0 + 2.0 * i as f64,
                0.5 + u,
                u - 0.5,
                0.25 - u
            ));
        }
    }
    s
}

/// Sizes and contents of every file under `dir`, in path order.
fn tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).expect("read store").flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else {
                let bytes = std::fs::read(&p).expect("read store file");
                out.push((p, bytes));
            }
        }
    }
    out.sort();
    out
}

fn store() -> &'static (Store, Vec<(PathBuf, Vec<u8>)>) {
    static STORE: OnceLock<(Store, Vec<(PathBuf, Vec<u8>)>)> = OnceLock::new();
    STORE.get_or_init(|| {
        let root = common::scratch("store");
        let _ = std::fs::remove_dir_all(&root);
        let store = Store::open(&root).expect("open store");
        let files: Vec<PathBuf> = (1..=2)
            .map(|k| common::input_file(&format!("run{k}.csv"), csv(k).as_bytes()))
            .collect();
        let meta = RunMeta {
            width: Some(20.0),
            param_set: Some("fuzz".into()),
            ..RunMeta::default()
        };
        append(&store, &files, &meta, WriterOptions::default()).expect("append");
        let before = tree(&root);
        (store, before)
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(sql) = std::str::from_utf8(data) else {
        return;
    };
    let (store, before) = store();
    let _ = store.query(sql);
    assert!(tree(store.root()) == *before, "the query changed the store");
});
