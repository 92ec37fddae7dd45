//! Store: all-or-none commits when a move fails, per-run writer locks (`append`,
//! `simulate`), and orphaned data of a run id without a catalog entry.

use std::path::Path;

use frostbed::store::Store;

use crate::store_support::*;

/// A small scene: 20 disks, a few snapshots.
const SCENE: &str = r#"
name = "lock-test"
seed = 3
[system]
n = 20
mu = 2
[boundary]
sides = "periodic"
[initial]
placement = "random"
temperature = 4.0
[run]
equilibration = 1.0
production = 4.0
sample_interval = 1.0
checkpoint_interval = 2.0
[record]
snapshots = true
"#;

/// `frostbed append F --width 20 --run RUN --store STORE`, to be run.
fn append_cmd(store: &Path, f: &Path, run: &str) -> std::process::Command {
    let mut c = frostbed();
    c.args(["append", f.to_str().unwrap(), "--width", "20", "--run", run])
        .arg("--store")
        .arg(store);
    c
}

fn tables_hash(store: &Path) -> String {
    tree_hash(&store.join("runs")) + &tree_hash(&store.join("snapshots"))
}

fn rows_of(store: &Path, run: &str) -> i64 {
    scalar_i64(
        store,
        &format!("SELECT count(*) FROM snapshots WHERE run = '{run}'"),
    )
}

#[test]
fn a_failed_commit_rolls_back_and_already_present_means_catalog_and_data() {
    let d = TempDir::new("rollback");
    let store = d.join("store");
    let f0 = d.join("r0.csv");
    std::fs::write(&f0, csv_text(&make_data(2, 20, 5, 0.0), true)).unwrap();
    append_ok(&store, &f0, &[]);
    let f = d.join("r1.csv");
    std::fs::write(&f, csv_text(&make_data(3, 20, 6, 0.0), true)).unwrap();
    let before = tables_hash(&store);
    // Move 0 is the snapshot partition, move 1 the catalog entry (after the data moved).
    for k in ["0", "1"] {
        let o = append_cmd(&store, &f, "r1")
            .env("FROSTBED_TEST_FAIL_MOVE", k)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "move {k}: {err}");
        assert!(err.contains("injected failure"), "{err}");
        assert_eq!(
            tables_hash(&store),
            before,
            "move {k} left a partial append"
        );
        assert!(leftovers(&store).is_empty(), "{:?}", leftovers(&store));
    }
    let out = append_ok(&store, &f, &["--run", "r1"]);
    assert!(
        out.contains("appended") && !out.contains("already present"),
        "{out}"
    );
    assert_eq!(rows_of(&store, "r1"), 60);
    // Orphaned data of a run id without a catalog entry (e.g. left by an older build):
    // it is replaced, not taken for the file's data.
    let orphan = store.join("snapshots").join("run=r2");
    std::fs::create_dir_all(&orphan).unwrap();
    for p in std::fs::read_dir(store.join("snapshots").join("run=r1")).unwrap() {
        let p = p.unwrap().path();
        std::fs::copy(&p, orphan.join(p.file_name().unwrap())).unwrap();
    }
    let g = d.join("r2.csv");
    std::fs::write(&g, csv_text(&make_data(2, 20, 7, 0.0), true)).unwrap();
    let out = append_ok(&store, &g, &["--run", "r2"]);
    assert!(
        out.contains("appended") && !out.contains("already present"),
        "{out}"
    );
    assert_eq!(rows_of(&store, "r2"), 40);
    let again = append_ok(&store, &g, &["--run", "r2"]);
    assert!(again.contains("already present"), "{again}");
}

#[test]
fn a_second_writer_of_a_run_is_refused_while_the_first_holds_its_lock() {
    let d = TempDir::new("locks");
    let store = d.join("store");
    let f = d.join("a.csv");
    std::fs::write(&f, csv_text(&make_data(2, 20, 8, 0.0), true)).unwrap();
    let scene = d.join("scene.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let other = d.join("other.csv");
    std::fs::write(&other, csv_text(&make_data(2, 20, 9, 0.0), true)).unwrap();
    append_ok(&store, &other, &["--run", "other"]);
    let before = tree_hash(&store.join("runs"));
    let lock = Store::open(&store).unwrap().lock_run("r1").unwrap();
    let o = append_cmd(&store, &f, "r1")
        .env("FROSTBED_TEST_LOCK_WAIT_MS", "200")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("`r1`") && err.contains("another process"),
        "{err}"
    );
    let sc = scene.to_str().unwrap();
    for args in [
        &["simulate", sc, "--run", "r1", "--quiet"][..],
        &["simulate", "--resume", "r1", "--quiet"][..],
    ] {
        let o = run(&store, args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} ran beside the lock holder");
        assert!(
            err.contains("`r1`") && err.contains("another process"),
            "{args:?}: {err}"
        );
    }
    assert_eq!(tree_hash(&store.join("runs")), before);
    assert!(!store.join("snapshots").join("run=r1").exists());
    // Readers ignore the locks.
    assert_eq!(scalar_i64(&store, "SELECT count(*) FROM runs"), 1);
    drop(lock);
    append_ok(&store, &f, &["--run", "r1"]);
    // A finished simulation has released its lock.
    ok(&store, &["simulate", sc, "--run", "s1", "--quiet"]);
    let _s1 = Store::open(&store).unwrap().lock_run("s1").unwrap();
}

#[test]
fn concurrent_appends_to_one_run_id_commit_one_file_consistently() {
    let d = TempDir::new("race");
    let store = d.join("store");
    let files: Vec<_> = (0..2)
        .map(|k| {
            let p = d.join(&format!("f{k}.parquet"));
            write_parquet(&p, &make_data(20, 200, 40 + k, 0.0));
            p
        })
        .collect();
    let children: Vec<_> = files
        .iter()
        .map(|f| spawn_slow(append_cmd(&store, f, "same"), "500"))
        .collect();
    let outs: Vec<_> = children
        .into_iter()
        .map(|c| c.wait_with_output().unwrap())
        .collect();
    let won: Vec<_> = outs.iter().filter(|o| o.status.success()).collect();
    assert_eq!(won.len(), 1, "exactly one append must win");
    let lost = outs.iter().find(|o| !o.status.success()).unwrap();
    let err = String::from_utf8_lossy(&lost.stderr);
    assert!(
        err.contains("`same`") && err.contains("different content"),
        "{err}"
    );
    let out = String::from_utf8_lossy(&won[0].stdout);
    assert!(out.contains("appended"), "{out}");
    let hash = query(&store, "SELECT content_hash FROM runs WHERE run = 'same'");
    let hash = hash[0]["content_hash"].as_str().unwrap().to_string();
    assert!(
        out.contains(&hash),
        "catalog hash {hash} is not the winner's: {out}"
    );
    assert_eq!(rows_of(&store, "same"), 20 * 200);
    let shown = ok(&store, &["runs", "show", "same"]);
    assert!(shown.contains(&hash), "{shown}");
}

#[test]
fn simulating_a_run_again_after_its_catalog_entry_is_deleted_replaces_its_data() {
    let d = TempDir::new("orphan-sim");
    let store = d.join("store");
    let scene = d.join("scene.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let sc = scene.to_str().unwrap();
    ok(&store, &["simulate", sc, "--run", "s1", "--quiet"]);
    let rows = rows_of(&store, "s1");
    assert!(rows > 0);
    let summary = scalar_i64(&store, "SELECT count(*) FROM summary WHERE run = 's1'");
    std::fs::remove_file(store.join("runs").join("s1.parquet")).unwrap();
    ok(&store, &["simulate", sc, "--run", "s1", "--quiet"]);
    assert_eq!(rows_of(&store, "s1"), rows, "the old part files were kept");
    assert_eq!(
        scalar_i64(&store, "SELECT count(*) FROM summary WHERE run = 's1'"),
        summary
    );
    let dup = scalar_i64(&store, "SELECT count(*) FROM (SELECT t, id, count(*) AS c FROM snapshots WHERE run = 's1' GROUP BY t, id) WHERE c > 1");
    assert_eq!(dup, 0);
}
