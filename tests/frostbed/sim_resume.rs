//! `frostbed simulate` killed with SIGKILL and resumed gives exactly the output of an
//! uninterrupted run: same rows (content hash) and same snapshot values.

use crate::common::frostbed;
use std::process::Command;
use std::time::{Duration, Instant};

const SCENE: &str = r#"
name = "resume-test"
seed = 11
[system]
n = 1000
mu = 40
[boundary]
sides = "periodic"
[initial]
placement = "random"
temperature = 4.0
[thermostat]
temperature = 3.0
interval = 5.0
[run]
equilibration = 40.0
production = 600.0
sample_interval = 2.0
checkpoint_interval = 40.0
[record]
snapshots = true
"#;

fn hash_of(store: &std::path::Path, run: &str) -> String {
    let out = frostbed(&[
        "runs",
        "show",
        run,
        "--store",
        store.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let h = v
        .get("content_hash")
        .or_else(|| v.pointer("/run/content_hash"))
        .cloned()
        .unwrap_or_default();
    assert_eq!(
        v["status"]
            .as_str()
            .or(v.pointer("/run/status").and_then(|s| s.as_str())),
        Some("complete"),
        "{v}"
    );
    // The catalog names the engine build that simulated the run.
    let code = v
        .get("engine_code")
        .or_else(|| v.pointer("/run/engine_code"));
    assert_eq!(
        code.and_then(|c| c.as_str()),
        Some(frostbed::version::ENGINE_CODE),
        "{v}"
    );
    h.as_str().unwrap().to_string()
}

fn rows(store: &std::path::Path, run: &str) -> String {
    let q = format!("select t, id, x, z, vx, vz from snapshots where run = '{run}' order by t, id");
    let out = frostbed(&[
        "query",
        &q,
        "--store",
        store.to_str().unwrap(),
        "--format",
        "csv",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn sigkill_then_resume_is_bit_identical_to_an_uninterrupted_run() {
    let dir = std::env::temp_dir().join(format!("frostbed-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let store = dir.join("store");
    let s = store.to_str().unwrap();
    let sc = scene.to_str().unwrap();
    let ok = frostbed(&["simulate", sc, "--store", s, "--run", "whole", "--quiet"]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );

    // Kill the second run at three different points, resuming each time.
    let cp = store
        .join(".checkpoints")
        .join("killed")
        .join("checkpoint.json");
    let mut kills = 0;
    let mut first = true;
    for delay_ms in [150u64, 400, 250] {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_frostbed"));
        if first {
            cmd.args(["simulate", sc, "--store", s, "--run", "killed", "--quiet"]);
        } else {
            cmd.args(["simulate", "--resume", "killed", "--store", s, "--quiet"]);
        }
        let before = std::fs::metadata(&cp).and_then(|m| m.modified()).ok();
        let mut child = cmd.spawn().unwrap();
        // Wait for a new checkpoint, then a little more, then SIGKILL mid-run.
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(60) {
            let now = std::fs::metadata(&cp).and_then(|m| m.modified()).ok();
            if now.is_some() && now != before {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        std::thread::sleep(Duration::from_millis(delay_ms));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        let _ = child.wait();
        first = false;
    }
    assert!(kills >= 2, "only {kills} kills landed mid-run");
    refuses_a_checkpoint_of_another_engine(&store, &cp);
    refuses_a_checkpoint_of_another_scene(&store, &cp);
    let res = frostbed(&["simulate", "--resume", "killed", "--store", s, "--quiet"]);
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(res.status.success(), "{err}");
    // It continued from a checkpoint, not from the start (which would also be deterministic).
    let t: f64 = err
        .split("from its checkpoint at t = ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no resume line: {err}"));
    assert!(t > 40.0, "resumed at t = {t}");

    assert_eq!(hash_of(&store, "whole"), hash_of(&store, "killed"));
    let (a, b) = (rows(&store, "whole"), rows(&store, "killed"));
    assert!(a.lines().count() > 300_000, "{} rows", a.lines().count());
    assert!(a == b, "snapshot rows differ after kill and resume");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A checkpoint written by another engine build is refused, with the file and field named,
/// and the run's files are left as they were; the genuine checkpoint still resumes.
fn refuses_a_checkpoint_of_another_engine(store: &std::path::Path, cp: &std::path::Path) {
    // Opening the store sweeps the killed process's temporaries, which are not part of
    // the dataset; then every byte of the store must survive the refused resume.
    frostbed::store::Store::open(store).unwrap();
    let err = refused_resume(store, cp, "another engine's", |v| {
        assert_eq!(
            v["engine_code"].as_str(),
            Some(frostbed::version::ENGINE_CODE)
        );
        v["engine_code"] = serde_json::Value::from("0123456789abcdef");
    });
    assert!(
        err.contains("checkpoint.json")
            && err.contains("engine_code")
            && err.contains("0123456789abcdef")
            && err.contains(frostbed::version::ENGINE_CODE),
        "{err}"
    );
}

/// A checkpoint whose parameters are not those of the run's saved scene (here another
/// seed) is refused with the file and field named, and changes nothing.
fn refuses_a_checkpoint_of_another_scene(store: &std::path::Path, cp: &std::path::Path) {
    let err = refused_resume(store, cp, "another scene's", |v| {
        let seed = v["engine"]["params"]["seed"].as_u64().expect("params.seed");
        v["engine"]["params"]["seed"] = serde_json::Value::from(seed + 1);
    });
    assert!(
        err.contains("checkpoint.json")
            && err.contains("engine.params")
            && err.contains("scene.toml"),
        "{err}"
    );
}

/// Rewrites checkpoint `cp` with `tamper`, asserts that `--resume` refuses it and leaves
/// every byte of the store as it was, restores the genuine checkpoint, and returns the
/// error text.
fn refused_resume(
    store: &std::path::Path,
    cp: &std::path::Path,
    what: &str,
    tamper: impl FnOnce(&mut serde_json::Value),
) -> String {
    let genuine = std::fs::read(cp).unwrap();
    let mut v: serde_json::Value = serde_json::from_slice(&genuine).unwrap();
    tamper(&mut v);
    std::fs::write(cp, serde_json::to_vec(&v).unwrap()).unwrap();
    let before = crate::store_support::tree_hash(store);
    let s = store.to_str().unwrap();
    let res = frostbed(&["simulate", "--resume", "killed", "--store", s, "--quiet"]);
    let err = String::from_utf8_lossy(&res.stderr).into_owned();
    assert!(!res.status.success(), "resumed {what} checkpoint");
    assert_eq!(
        before,
        crate::store_support::tree_hash(store),
        "the refused resume changed the store"
    );
    std::fs::write(cp, &genuine).unwrap();
    err
}

/// A `simulate --progress-lines` child whose reader is gone (its `frostbed run` killed)
/// stops at its next progress line, with the reason, instead of writing on as an orphan;
/// the run resumes from its checkpoint to the uninterrupted run's content.
#[test]
fn simulate_stops_when_its_progress_reader_is_gone() {
    use std::io::{BufRead, BufReader};
    let dir = std::env::temp_dir().join(format!("frostbed-orphan-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    // Long enough that it cannot end before the pipe is closed.
    std::fs::write(
        &scene,
        SCENE.replace("production = 600.0", "production = 1500.0"),
    )
    .unwrap();
    let store = dir.join("store");
    let (s, sc) = (store.to_str().unwrap(), scene.to_str().unwrap());
    let mut child = Command::new(env!("CARGO_BIN_EXE_frostbed"))
        .args([
            "simulate",
            sc,
            "--store",
            s,
            "--run",
            "orphan",
            "--progress-lines",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let first = lines.next().expect("a progress line").unwrap();
    assert!(first.starts_with("frostbed-progress "), "{first}");
    drop(lines); // the reader is gone
    let start = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "simulate writes on without a reader"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(!status.success());
    let res = frostbed(&["simulate", "--resume", "orphan", "--store", s, "--quiet"]);
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    let ok = frostbed(&["simulate", sc, "--store", s, "--run", "whole", "--quiet"]);
    assert!(ok.status.success());
    assert_eq!(hash_of(&store, "whole"), hash_of(&store, "orphan"));
    let _ = std::fs::remove_dir_all(&dir);
}
