//! Store: concurrent appends and SIGKILL at random points during appends and
//! streaming writes.

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::store_support::*;

#[test]
fn concurrent_appends_keep_every_row_exactly_once() {
    let d = TempDir::new("conc");
    let store = d.join("store");
    let files: Vec<PathBuf> = (0..4)
        .map(|k| {
            let p = d.join(&format!("r{k}.parquet"));
            write_parquet(&p, &make_data(50, 200, 100 + k, k as f64 * 1000.0));
            p
        })
        .collect();
    for round in 0..3 {
        // Each file twice at once: identical concurrent appends must not duplicate.
        let children: Vec<_> = files
            .iter()
            .chain(files.iter())
            .map(|f| {
                let mut c = frostbed();
                c.args(["append", f.to_str().unwrap(), "--width", "20", "--store"])
                    .arg(&store);
                // Slow writes (10 row groups of 1000 rows, 20 ms each) so they overlap.
                spawn_slow(c, "1000")
            })
            .collect();
        for c in children {
            let o = c.wait_with_output().unwrap();
            assert!(
                o.status.success(),
                "round {round}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
    }
    assert_eq!(scalar_i64(&store, "SELECT count(*) FROM runs"), 4);
    assert_eq!(
        scalar_i64(&store, "SELECT count(*) FROM snapshots"),
        4 * 50 * 200
    );
    let dup = scalar_i64(&store, "SELECT count(*) FROM (SELECT run, t, id, count(*) AS c FROM snapshots GROUP BY run, t, id) WHERE c > 1");
    assert_eq!(dup, 0);
    let per_run = query(
        &store,
        "SELECT run, count(*) AS n FROM snapshots GROUP BY run",
    );
    assert!(per_run.iter().all(|r| r["n"] == 10_000), "{per_run:?}");
    assert!(leftovers(&store).is_empty(), "{:?}", leftovers(&store));
}

#[test]
fn sigkill_during_append_keeps_all_or_none() {
    let d = TempDir::new("killapp");
    let store = d.join("store");
    // A committed run that must survive every kill.
    let base = d.join("base.parquet");
    write_parquet(&base, &make_data(10, 200, 1, 0.0));
    ok(
        &store,
        &[
            "append",
            base.to_str().unwrap(),
            "--width",
            "20",
            "--run",
            "base",
        ],
    );
    let big_rows = 400 * 500;
    let append_cmd = |f: &Path, run: &str| {
        let mut c = frostbed();
        c.args([
            "append",
            f.to_str().unwrap(),
            "--width",
            "20",
            "--run",
            run,
            "--store",
        ])
        .arg(&store)
        .env("FROSTBED_TEST_ROW_GROUP_ROWS", "10000")
        .env("FROSTBED_TEST_ROW_GROUP_DELAY_MS", "15")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null());
        c
    };
    // Time one full append to choose kill points across validation, writing and commit.
    let f0 = d.join("big0.parquet");
    write_parquet(&f0, &make_data(400, 500, 1000, 0.0));
    let t0 = Instant::now();
    assert!(append_cmd(&f0, "big0").status().unwrap().success());
    let full = t0.elapsed().as_secs_f64();
    let mut rng = Lcg(42);
    let (mut none, mut all, mut mid_write) = (0, 0, 0);
    for k in 1..=22 {
        let f = d.join(&format!("big{k}.parquet"));
        write_parquet(&f, &make_data(400, 500, 1000 + k, 0.0));
        let run_id = format!("big{k}");
        let mut child = append_cmd(&f, &run_id).spawn().unwrap();
        let at = Duration::from_secs_f64(rng.unit() * full * 1.05);
        std::thread::sleep(at);
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        // Killed mid-write: a staging area or temporary file was left behind.
        if !leftovers(&store).is_empty() {
            mid_write += 1;
        }
        // The next command recovers and cleans up; the dataset reads cleanly.
        let rows = scalar_i64(
            &store,
            &format!("SELECT count(*) FROM snapshots WHERE run = '{run_id}'"),
        );
        let cat = scalar_i64(
            &store,
            &format!("SELECT count(*) FROM runs WHERE run = '{run_id}'"),
        );
        assert!(
            (rows == 0 && cat == 0) || (rows == big_rows && cat == 1),
            "kill {k} at {at:?}: {rows} rows, {cat} catalog entries"
        );
        if rows == 0 {
            none += 1
        } else {
            all += 1
        }
        assert_eq!(
            scalar_i64(&store, "SELECT count(*) FROM snapshots WHERE run = 'base'"),
            2000
        );
        assert_eq!(
            scalar_i64(&store, "SELECT count(*) FROM snapshots WHERE run = 'big0'"),
            big_rows
        );
        assert!(
            scalar_i64(
                &store,
                "SELECT count(*) FROM (SELECT sum(x) FROM snapshots)"
            ) == 1
        );
        assert!(
            leftovers(&store).is_empty(),
            "kill {k}: {:?}",
            leftovers(&store)
        );
        // Appending again after the kill completes the run (or is a no-op).
        let o = append_cmd(&f, &run_id).output().unwrap();
        assert!(o.status.success());
        assert_eq!(
            scalar_i64(
                &store,
                &format!("SELECT count(*) FROM snapshots WHERE run = '{run_id}'")
            ),
            big_rows
        );
    }
    eprintln!(
        "append kills: {none} left nothing, {all} left the whole append, {mid_write} interrupted a write (full append {full:.2} s)"
    );
    assert!(none >= 3, "too few kills landed before the commit: {none}");
    assert!(
        mid_write >= 3,
        "too few kills landed while files were being written: {mid_write}"
    );
}

#[test]
fn sigkill_during_streaming_write_loses_no_committed_row() {
    let d = TempDir::new("killstream");
    let store = d.join("store");
    let mut rng = Lcg(7);
    let (mut landed_mid, mut temp_left) = (0, 0);
    for k in 0..21 {
        let run_id = format!("stream{k}");
        let mut child = frostbed()
            .args([
                "bench",
                "store",
                "--rows",
                "400000",
                "--particles",
                "500",
                "--row-group-rows",
                "5000",
                "--commit-every",
                "20",
                "--no-read",
                "--run",
                &run_id,
                "--store",
            ])
            .arg(&store)
            .env("FROSTBED_TEST_ROW_GROUP_DELAY_MS", "5")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let reader = std::thread::spawn(move || {
            let mut last = 0i64;
            for line in std::io::BufReader::new(stdout)
                .lines()
                .map_while(Result::ok)
            {
                if let Some(n) = line.strip_prefix("committed ") {
                    last = n.trim().parse().unwrap();
                }
            }
            last
        });
        std::thread::sleep(Duration::from_secs_f64(0.05 + rng.unit() * 0.6));
        let _ = child.kill();
        let _ = child.wait();
        let committed = reader.join().unwrap();
        if !leftovers(&store).is_empty() {
            temp_left += 1; // killed with a part file half-written
        }
        let rows = scalar_i64(
            &store,
            &format!("SELECT count(*) FROM snapshots WHERE run = '{run_id}'"),
        );
        assert!(
            rows >= committed,
            "kill {k}: {rows} rows visible < {committed} committed"
        );
        assert_eq!(rows % 500, 0, "kill {k}: a partial snapshot is visible");
        assert_eq!(
            rows % (20 * 500),
            0,
            "kill {k}: a partial commit is visible"
        );
        if rows < 400_000 {
            landed_mid += 1;
        }
        let snaps = scalar_i64(
            &store,
            &format!("SELECT count(DISTINCT t) FROM snapshots WHERE run = '{run_id}'"),
        );
        assert_eq!(snaps * 500, rows);
        let cat = scalar_i64(
            &store,
            &format!("SELECT count(*) FROM runs WHERE run = '{run_id}'"),
        );
        assert!(
            cat == 1 || (rows == 0 && cat == 0),
            "kill {k}: {rows} rows but {cat} catalog entries"
        );
        assert!(
            leftovers(&store).is_empty(),
            "kill {k}: {:?}",
            leftovers(&store)
        );
    }
    eprintln!("stream kills: {landed_mid} before the run ended, {temp_left} with a part file half-written");
    assert!(landed_mid >= 10, "only {landed_mid} kills landed mid-run");
    assert!(
        temp_left >= 5,
        "only {temp_left} kills interrupted a part file"
    );
}
