//! The study as a library (`frostbed::study`): a pipeline run in-process, on threads
//! (`ThreadExecutor`), gives the runs and fits of `frostbed run` (child processes), and the
//! observer hears of every simulation and stage.

use std::collections::BTreeMap;

use frostbed::store::Store;
use frostbed::study::{Observer, Outcome, RunOptions, SimStatus, Study, ThreadExecutor};

use crate::pipeline::one_scene_pipeline;

#[derive(Default)]
struct Count {
    calls: BTreeMap<&'static str, usize>,
    computed: Vec<String>,
}

impl Observer for Count {
    fn begin(&mut self, _: usize, _: &'static str, _: usize, _: &'static str) {
        *self.calls.entry("begin").or_default() += 1;
    }
    fn item(&mut self, _: usize, computed: Option<&str>) {
        self.computed.extend(computed.map(String::from));
    }
    fn sim_started(&mut self, _: usize, _: &str) {
        *self.calls.entry("sim_started").or_default() += 1;
    }
    fn sim_progress(&mut self, _: usize, s: &SimStatus) {
        assert!(s.events_per_s.is_some_and(|r| r >= 0.0), "{s:?}");
        *self.calls.entry("sim_progress").or_default() += 1;
    }
    fn sim_finished(&mut self, _: usize, ok: bool) {
        assert!(ok);
        *self.calls.entry("sim_finished").or_default() += 1;
    }
}

/// `(run, content hash)` of the store's runs and `(run, model, t_fit)` of its fits.
fn runs_and_fits(store: &Store) -> (Vec<(String, Option<String>)>, Vec<String>) {
    let mut runs: Vec<(String, Option<String>)> = store
        .runs()
        .unwrap()
        .into_iter()
        .map(|e| (e.run, e.content_hash))
        .collect();
    runs.sort();
    let df = store
        .query("SELECT run, model, t_fit FROM fits ORDER BY run, model")
        .unwrap();
    let fits = format!("{df:?}").lines().map(String::from).collect();
    (runs, fits)
}

#[test]
fn a_study_on_threads_equals_frostbed_run() {
    let dir = std::env::temp_dir().join(format!("frostbed-study-lib-{}", std::process::id()));
    let pipe = one_scene_pipeline(&dir, "production = 400.0");
    // The binary, child processes.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_frostbed"))
        .args(["run", &pipe, "--jobs", "1", "--no-report", "--store"])
        .arg(dir.join("cli"))
        .env("FROSTBED_PROGRESS", "none")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The library, threads of this process.
    let study = Study::open(pipe.as_ref(), Store::open(dir.join("lib")).unwrap()).unwrap();
    let plan = study.plan().unwrap();
    let mut count = Count::default();
    let mut exec = ThreadExecutor { jobs: 2 };
    let Outcome::Done(s) = study
        .run(&plan, &mut exec, &RunOptions::default(), &mut count)
        .unwrap()
    else {
        panic!("threads run here")
    };
    assert_eq!(s.n_failed(), 0);
    assert_eq!(count.calls["begin"], frostbed::study::STAGES);
    assert_eq!(count.calls["sim_started"], 1);
    assert_eq!(count.calls["sim_finished"], 1);
    assert!(count.calls["sim_progress"] > 0, "{:?}", count.calls);
    assert!(
        count.computed.iter().any(|c| c.contains("model(s)")),
        "{:?}",
        count.computed
    );
    let cli = Store::open(dir.join("cli")).unwrap();
    let (a, b) = (runs_and_fits(&cli), runs_and_fits(&study.store));
    assert_eq!(a.0.len(), 1);
    assert!(a.0[0].1.is_some());
    assert_eq!(a, b, "the library's runs and fits differ from the binary's");
    // Again: everything is up to date.
    let plan = study.plan().unwrap();
    let Outcome::Done(again) = study
        .run(
            &plan,
            &mut exec,
            &RunOptions::default(),
            &mut Count::default(),
        )
        .unwrap()
    else {
        panic!("threads run here")
    };
    assert_eq!(again.work_done, 0, "{:?}", again.counts);
    assert_eq!(again.settings_id, s.settings_id);
    std::fs::remove_dir_all(&dir).ok();
}
