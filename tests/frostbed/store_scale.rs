//! Store at scale: the content-hash index (rebuilt when missing or damaged), the compacted
//! catalog (checkpoint plus entries, read the same beside or after a compaction, killed
//! or not), and a store written before either existed.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::store_support::*;
use frostbed::store::Store;

/// Append `k`'s small run (distinct content) as `--run r<k>`, with `env` set.
fn append_run(d: &TempDir, store: &Path, k: u64, env: &[(&str, &str)]) {
    let f = d.join(&format!("r{k}.csv"));
    std::fs::write(&f, csv_text(&make_data(2, 20, 500 + k, 0.0), true)).unwrap();
    let mut c = frostbed();
    c.args(["append", f.to_str().unwrap(), "--width", "20", "--run"])
        .arg(format!("r{k}"))
        .arg("--store")
        .arg(store);
    for (k, v) in env {
        c.env(k, v);
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The catalog's entry files (not the checkpoint).
fn entry_files(store: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(store.join("runs"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".parquet") && !n.starts_with('.') && n != "0-checkpoint.parquet")
        .collect();
    v.sort();
    v
}

fn checkpoint(store: &Path) -> PathBuf {
    store.join("runs").join("0-checkpoint.parquet")
}

/// `(run, n_rows)` of every catalog row, by run, from the three readers: SQL (`runs`
/// table), the library's full read, and one lookup per run.
fn catalog_views(store: &Path) -> Vec<(String, i64)> {
    let sql: Vec<(String, i64)> = query(store, "SELECT run, n_rows FROM runs ORDER BY run")
        .iter()
        .map(|r| {
            (
                r["run"].as_str().unwrap().to_string(),
                r["n_rows"].as_i64().unwrap(),
            )
        })
        .collect();
    let s = Store::open(store).unwrap();
    let mut lib: Vec<(String, i64)> = s
        .runs()
        .unwrap()
        .into_iter()
        .map(|e| (e.run, e.n_rows as i64))
        .collect();
    lib.sort();
    assert_eq!(sql, lib, "SQL and the library read different catalogs");
    for (run, n) in &lib {
        assert_eq!(s.run(run).unwrap().n_rows as i64, *n, "lookup of {run}");
    }
    sql
}

#[test]
fn compaction_folds_entries_and_the_catalog_reads_the_same() {
    let d = TempDir::new("compact");
    let store = d.join("store");
    // Compacting at 4 entry files: several compactions happen while appending.
    for k in 0..10 {
        append_run(&d, &store, k, &[("FROSTBED_TEST_COMPACT_AT", "4")]);
    }
    assert!(checkpoint(&store).is_file());
    let left = entry_files(&store);
    assert!(left.len() < 4, "{left:?}");
    let expected: Vec<(String, i64)> = (0..10).map(|k| (format!("r{k}"), 40)).collect();
    let mut sorted = expected.clone();
    sorted.sort();
    assert_eq!(catalog_views(&store), sorted);
    let out = ok(&store, &["runs", "compact"]);
    assert!(out.contains("folded"), "{out}");
    assert!(entry_files(&store).is_empty());
    assert_eq!(catalog_views(&store), sorted);
    assert_eq!(scalar_i64(&store, "SELECT count(*) FROM snapshots"), 400);
    // A run in the checkpoint is found by content (the index) and by id.
    let again = append_ok(&store, &d.join("r3.csv"), &[]);
    assert!(
        again.contains("already present") && again.contains("r3"),
        "{again}"
    );
    let fresh = d.join("fresh.csv");
    std::fs::write(&fresh, csv_text(&make_data(2, 20, 4242, 0.0), true)).unwrap();
    let o = run(
        &store,
        &[
            "append",
            fresh.to_str().unwrap(),
            "--width",
            "20",
            "--run",
            "r3",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("r3"),
        "a run id in the checkpoint was reused: {err}"
    );
    // Rewriting a folded run's entry (a new parameter set) supersedes its row.
    let s = Store::open(&store).unwrap();
    let mut e = s.run("r5").unwrap();
    e.param_set = Some("moved".into());
    s.put_run(&e).unwrap();
    assert_eq!(
        scalar_i64(
            &store,
            "SELECT count(*) FROM runs WHERE param_set = 'moved'"
        ),
        1
    );
    assert_eq!(scalar_i64(&store, "SELECT count(*) FROM runs"), 10);
    ok(&store, &["runs", "compact"]);
    assert_eq!(
        Store::open(&store)
            .unwrap()
            .run("r5")
            .unwrap()
            .param_set
            .as_deref(),
        Some("moved")
    );
    assert!(leftovers(&store).is_empty(), "{:?}", leftovers(&store));
}

#[test]
fn content_index_is_rebuilt_when_missing_or_damaged() {
    let d = TempDir::new("index");
    let store = d.join("store");
    let files: Vec<PathBuf> = (0..3)
        .map(|k| {
            let f = d.join(&format!("c{k}.csv"));
            std::fs::write(&f, csv_text(&make_data(2, 20, 900 + k, 0.0), true)).unwrap();
            append_ok(&store, &f, &[]);
            f
        })
        .collect();
    let index = store.join(".index").join("content");
    let buckets: Vec<PathBuf> = std::fs::read_dir(&index)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "idx"))
        .collect();
    assert!(!buckets.is_empty());
    let tables = || tree_hash(&store.join("runs")) + &tree_hash(&store.join("snapshots"));
    let before = tables();
    // Damaged: every bucket garbled. The duplicate is still found.
    for b in &buckets {
        std::fs::write(b, "not an index\n").unwrap();
    }
    let out = append_ok(&store, &files[0], &[]);
    assert!(out.contains("already present"), "{out}");
    assert_eq!(tables(), before);
    // Missing: the whole index removed.
    std::fs::remove_dir_all(store.join(".index")).unwrap();
    let out = append_ok(&store, &files[1], &[]);
    assert!(out.contains("already present"), "{out}");
    assert_eq!(tables(), before);
    assert!(index.join("VERSION").is_file(), "the index was not rebuilt");
    // A truncated bucket (a checksum mismatch) is damaged too.
    for b in std::fs::read_dir(&index).unwrap().flatten() {
        let p = b.path();
        if p.extension().is_some_and(|x| x == "idx") {
            let t = std::fs::read_to_string(&p).unwrap();
            std::fs::write(&p, &t[..t.len() / 2]).unwrap();
        }
    }
    let out = append_ok(&store, &files[2], &[]);
    assert!(out.contains("already present"), "{out}");
    assert_eq!(tables(), before);
    assert_eq!(scalar_i64(&store, "SELECT count(*) FROM runs"), 3);
}

fn compact_cmd(store: &Path, delay_ms: &str) -> std::process::Command {
    let mut c = frostbed();
    c.args(["runs", "compact", "--store"])
        .arg(store)
        .env("FROSTBED_TEST_COMPACT_DELAY_MS", delay_ms)
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    c
}

#[test]
fn sigkill_during_compaction_loses_nothing_and_shows_nothing_twice() {
    let d = TempDir::new("killcompact");
    let store = d.join("store");
    // An old checkpoint plus 3 entries: the compaction merges both.
    let mut next = 0;
    for _ in 0..6 {
        append_run(&d, &store, next, &[]);
        next += 1;
    }
    ok(&store, &["runs", "compact"]);
    let top_up = |next: &mut u64| {
        while entry_files(&store).len() < 3 {
            append_run(&d, &store, *next, &[]);
            *next += 1;
        }
    };
    top_up(&mut next);
    // 50 ms before the rename and after each of the 3 removals.
    let probe = d.join("probe");
    copy_dir(&store, &probe);
    let t0 = Instant::now();
    assert!(compact_cmd(&probe, "50").status().unwrap().success());
    let full = t0.elapsed().as_secs_f64();
    let mut rng = Lcg(11);
    let (mut before_rename, mut during_removal) = (0, 0);
    for k in 0..16 {
        top_up(&mut next);
        let expected = catalog_views(&store);
        assert_eq!(expected.len(), next as usize);
        let entries = entry_files(&store).len();
        let ck_before = std::fs::read(checkpoint(&store)).unwrap();
        let mut child = compact_cmd(&store, "50").spawn().unwrap();
        let at = Duration::from_secs_f64(rng.unit() * full);
        std::thread::sleep(at);
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        let ck_after = std::fs::read(checkpoint(&store)).unwrap();
        let left = entry_files(&store).len();
        if ck_after == ck_before && !leftovers(&store).is_empty() {
            before_rename += 1;
        }
        if ck_after != ck_before && left > 0 && left < entries {
            during_removal += 1;
        }
        // Every reader, after the kill: the same runs, each once, the same rows.
        assert_eq!(catalog_views(&store), expected, "kill {k} at {at:?}");
        assert_eq!(
            scalar_i64(&store, "SELECT count(*) - count(DISTINCT run) FROM runs"),
            0
        );
        assert!(
            leftovers(&store).is_empty(),
            "kill {k}: {:?}",
            leftovers(&store)
        );
    }
    eprintln!(
        "compaction kills: {before_rename} before the rename, {during_removal} while removing entries (full compaction {full:.2} s)"
    );
    assert!(
        before_rename >= 2,
        "too few kills before the rename: {before_rename}"
    );
    assert!(
        during_removal >= 2,
        "too few kills while removing entries: {during_removal}"
    );
    assert_eq!(
        scalar_i64(&store, "SELECT count(*) FROM snapshots"),
        next as i64 * 40
    );
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        let t = to.join(e.file_name());
        if p.is_dir() {
            copy_dir(&p, &t);
        } else {
            std::fs::copy(&p, &t).unwrap();
        }
    }
}

#[test]
fn readers_beside_a_slow_compaction_see_the_same_catalog() {
    let d = TempDir::new("readcompact");
    let store = d.join("store");
    for k in 0..4 {
        append_run(&d, &store, k, &[]);
    }
    ok(&store, &["runs", "compact"]);
    for k in 4..8 {
        append_run(&d, &store, k, &[]);
    }
    let expected = catalog_views(&store);
    // 150 ms before the rename and after each of the 4 removals.
    let mut child = compact_cmd(&store, "150").spawn().unwrap();
    let mut reads = 0;
    while child.try_wait().unwrap().is_none() {
        assert_eq!(catalog_views(&store), expected, "read {reads}");
        reads += 1;
    }
    assert!(child.wait().unwrap().success());
    assert!(entry_files(&store).is_empty());
    assert_eq!(catalog_views(&store), expected);
    assert!(reads >= 3, "only {reads} reads beside the compaction");
}

/// A store written by the build before checkpoints and the index
/// (`tests/data/store-before-checkpoints`, made by `frostbed append` of the CSV files
/// beside it): it opens, dedups against its runs, and compacts into the new layout.
#[test]
fn a_store_written_before_checkpoints_opens_and_upgrades() {
    let fixture = crate::common::repo().join("tests/data/store-before-checkpoints");
    let d = TempDir::new("oldstore");
    let store = d.join("store");
    copy_dir(&fixture.join("store"), &store);
    assert!(!checkpoint(&store).exists() && !store.join(".index").exists());
    let old = catalog_views(&store);
    assert_eq!(old.len(), 2, "{old:?}");
    let listed = ok(&store, &["runs", "--format", "json"]);
    let listed: Vec<serde_json::Value> = serde_json::from_str(&listed).unwrap();
    assert_eq!(listed.len(), 2);
    // Appending its content again: found by the index built from its catalog.
    let out = append_ok(&store, &fixture.join("a.csv"), &[]);
    assert!(out.contains("already present"), "{out}");
    assert!(store.join(".index/content/VERSION").is_file());
    // A new run, then the upgrade: every old entry is folded into the checkpoint.
    std::fs::write(
        d.join("new.csv"),
        csv_text(&make_data(2, 20, 77, 0.0), true),
    )
    .unwrap();
    append_ok(&store, &d.join("new.csv"), &["--run", "new"]);
    ok(&store, &["runs", "compact"]);
    assert!(checkpoint(&store).is_file() && entry_files(&store).is_empty());
    let now = catalog_views(&store);
    assert_eq!(now.len(), 3);
    assert!(old.iter().all(|r| now.contains(r)), "{old:?} -> {now:?}");
    let out = append_ok(&store, &fixture.join("b.csv"), &[]);
    assert!(out.contains("already present"), "{out}");
}

/// `bench catalog` times its sizes, keeps its stores with `--dir`, and `--reuse` times the
/// kept stores again (new appends, numbered after the earlier ones); a size with no kept
/// store is refused, naming it.
#[test]
fn bench_catalog_reuses_the_stores_it_kept() {
    let d = TempDir::new("benchcat");
    let dir = d.join("bench");
    let scene = crate::common::repo().join("data/scenes/elastic-mu40.toml");
    let bench = |extra: &[&str]| {
        let mut c = frostbed();
        c.args([
            "bench",
            "catalog",
            "--runs",
            "3,5",
            "--appends",
            "2",
            "--repeats",
            "1",
        ])
        .arg("--scene")
        .arg(&scene)
        .arg("--dir")
        .arg(&dir)
        .args(extra);
        c.output().unwrap()
    };
    let first = bench(&[]);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let text = String::from_utf8_lossy(&first.stdout);
    assert!(text.contains("--- 5 runs (made in-process"), "{text}");
    assert!(text.contains("run --dry-run, naming every run"), "{text}");
    let again = bench(&["--reuse"]);
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let text = String::from_utf8_lossy(&again.stdout);
    assert!(
        text.contains("--- 5 runs (kept from an earlier run, with 2 appended runs)"),
        "{text}"
    );
    // Each store now holds its runs and the four appends, each once.
    let runs = Store::open(dir.join("store-5")).unwrap().runs().unwrap();
    assert_eq!(runs.len(), 5 + 4);
    let mut c = frostbed();
    c.args(["bench", "catalog", "--runs", "7", "--reuse", "--scene"])
        .arg(&scene)
        .arg("--dir")
        .arg(&dir);
    let o = c.output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no kept store of 7 runs"), "{err}");
}
