//! Edge cases of the EDMD engine that used to hang or lose data: restitutions too small
//! for the clock to resolve the next flight, a lid with no room above the floor, the last
//! sample of a run whose end time the sample grid only reaches within rounding, and the
//! warning for driven periodic beds whose centre of mass drifts.

use frostbed::sim::{Engine, NullObserver, SimError};

use super::sim::{run_recorded, scene};

/// A run that would spin forever at one instant (every restitution zero: the floor bounce
/// leaves a flight of 1e-300 and the pair impulse leaves a relative velocity of
/// round-off) ends with [`SimError::Stalled`], naming the instant and the event, instead of
/// hanging. (Both scenes hung before: the floor one at t = 0.0134, the pairs at 0.0044.)
#[test]
fn a_clock_that_cannot_advance_is_an_error_not_a_hang() {
    let floor = "seed = 1\n[system]\nn = 4\nwidth = 10\n[boundary]\nsides = \"walls\"\n\
                 floor_restitution = 0\n[particles]\ntc = 0.01\n[initial]\ntemperature = 1\n\
                 [run]\nproduction = 10\nsample_interval = 1\n";
    let pairs = "seed = 1\n[system]\nn = 200\nmu = 10\n[particles]\nrestitution = 0\n\
                 tc = 0.01\n[initial]\ntemperature = 2\n[run]\nproduction = 5\n\
                 sample_interval = 1\n";
    for (text, kind) in [(floor, "Floor"), (pairs, "")] {
        let mut e = Engine::new(&scene(text)).unwrap();
        match e.run(&mut NullObserver) {
            Err(err @ SimError::Stalled { .. }) => {
                let msg = err.to_string();
                assert!(
                    msg.contains("the clock stopped") && msg.contains(kind),
                    "{msg}"
                );
                assert!(e.time() < 5.0 && !e.finished(), "{msg}");
            }
            other => panic!("expected a stall, got {other:?}"),
        }
    }
}

/// A lid at exactly 1 D leaves no room: refused, naming the key (it used to hang at t = 0).
#[test]
fn a_lid_at_one_diameter_is_refused() {
    let lid = |h: f64| {
        format!(
            "seed = 1\n[system]\nn = 3\nwidth = 10\n[boundary]\nsides = \"walls\"\n\
             ceiling = {{ height = {h} }}\n[run]\nproduction = 1\nsample_interval = 0.5\n"
        )
    };
    let err = Engine::new(&scene(&lid(1.0))).unwrap_err().to_string();
    assert!(
        err.contains("`boundary.ceiling.height`") && err.contains("exceed 1 D"),
        "{err}"
    );
    let (e, rec) = run_recorded(&scene(&lid(1.2)));
    assert!(e.finished() && rec.summaries.len() == 3);
}

/// Every sample the run counts is delivered, the last at the end time, also when
/// `start + k * interval` rounds to just above it (0.1 * 3 > 0.3 in binary).
#[test]
fn the_last_sample_at_the_end_time_is_delivered() {
    for production in ["0.3", "0.7", "2.9"] {
        let text = format!(
            "seed = 1\n[system]\nn = 20\nmu = 2\n[run]\nproduction = {production}\n\
             sample_interval = 0.1\n"
        );
        let (e, rec) = run_recorded(&scene(&text));
        let p: f64 = production.parse().unwrap();
        let expect = (p * 10.0).round() as usize + 1;
        assert_eq!(rec.summaries.len(), expect, "production {production}");
        assert_eq!(e.n_samples() as usize, expect);
        let last = rec.summaries.last().unwrap().t;
        assert!(
            (last - p).abs() <= 1e-12 * p,
            "{production}: last sample at {last}"
        );
    }
}

/// `simulate` warns (and still runs) when driven disks in a periodic bed have a smooth
/// floor: nothing removes the kicks' horizontal momentum. With side walls it does not.
#[test]
fn a_driven_periodic_bed_with_a_smooth_floor_is_warned_about() {
    let dir = crate::store_support::TempDir::new("drift");
    let store = dir.join("store");
    for (sides, warned) in [("periodic", true), ("walls", false)] {
        let path = dir.join(&format!("{sides}.toml"));
        std::fs::write(
            &path,
            format!(
                "seed = 1\n[system]\nn = 50\nmu = 5\n[boundary]\nsides = \"{sides}\"\n\
                 [particles]\nrestitution = 0.9\ntc = 1e-4\n[driving]\nkick_interval = 0.1\n\
                 kick_width = 0.3\n[run]\nproduction = 2\nsample_interval = 1\n"
            ),
        )
        .unwrap();
        let out = crate::store_support::run(&store, &["simulate", path.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        assert_eq!(
            err.contains("centre of mass drifts"),
            warned,
            "{sides}: {err}"
        );
    }
}

/// A run whose clock stops is marked `failed` in the catalog, with the reason; `simulate`
/// exits non-zero, `--resume` refuses it (it would stop the same way) and changes nothing,
/// and a stage asked for it names the run and the reason.
#[test]
fn a_stalled_run_is_marked_failed_and_not_resumed() {
    use crate::store_support::{ok, run, TempDir};
    let dir = TempDir::new("stalled");
    let store = dir.join("store");
    let path = dir.join("floor.toml");
    std::fs::write(
        &path,
        "seed = 1\n[system]\nn = 4\nwidth = 10\n[boundary]\nsides = \"walls\"\n\
         floor_restitution = 0\n[particles]\ntc = 0.01\n[initial]\ntemperature = 1\n\
         [run]\nproduction = 10\nsample_interval = 1\n",
    )
    .unwrap();
    let out = run(
        &store,
        &[
            "simulate",
            path.to_str().unwrap(),
            "--run",
            "floor0",
            "--quiet",
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("the clock stopped") && err.contains("marked `failed`"),
        "{err}"
    );
    let show = ok(&store, &["runs", "show", "floor0", "--format", "json"]);
    let e: serde_json::Value = serde_json::from_str(&show).unwrap();
    assert_eq!(e["status"], "failed", "{show}");
    assert!(
        e["failure"].as_str().unwrap().contains("the clock stopped"),
        "{show}"
    );
    assert!(e["content_hash"].is_null(), "{show}");
    // The catalog column says so too.
    let list = ok(&store, &["runs", "--format", "csv"]);
    assert!(
        list.lines().any(|l| l.starts_with("floor0,failed,")),
        "{list}"
    );
    let entry = store.join("runs").join("floor0.parquet");
    let before = std::fs::read(&entry).unwrap();
    let out = run(&store, &["simulate", "--resume", "floor0", "--quiet"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("--resume floor0: the run failed") && err.contains("the clock stopped"),
        "{err}"
    );
    assert_eq!(std::fs::read(&entry).unwrap(), before, "the entry changed");
    let out = run(&store, &["bin", "--run", "floor0"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("floor0") && err.contains("the run failed"),
        "{err}"
    );
}
