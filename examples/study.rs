//! A study through the library, without the `frostbed` binary: the quickstart pipeline
//! planned, simulated on threads of this process ([`ThreadExecutor`]), analysed and
//! summarised, with a custom [`Observer`] that counts what it is told.
//!
//! ```sh
//! cargo run --release --example study                    # pipelines/quickstart.toml → ./example-data
//! cargo run --release --example study -- PIPELINE STORE  # any pipeline, any store
//! ```
//!
//! A second run finds everything up to date (no simulation, no stage computed). The
//! example exits non-zero if the counts disagree with the summary (CI runs it).

use std::collections::BTreeMap;
use std::path::PathBuf;

use frostbed::store::Store;
use frostbed::study::{Observer, Outcome, RunOptions, SimStatus, Study, ThreadExecutor};

/// Counts every call by kind, and the simulation reports and their highest event rate.
#[derive(Debug, Default)]
struct Counter {
    calls: BTreeMap<&'static str, usize>,
    computed: usize,
    max_events_per_s: f64,
}

impl Counter {
    fn count(&mut self, what: &'static str) {
        *self.calls.entry(what).or_default() += 1;
    }
}

impl Observer for Counter {
    fn begin(&mut self, stage: usize, name: &'static str, total: usize, unit: &'static str) {
        self.count("begin");
        println!("stage {stage}: {name}, {total} {unit}");
    }
    fn item(&mut self, _done: usize, computed: Option<&str>) {
        self.count("item");
        self.computed += usize::from(computed.is_some());
    }
    fn sim_started(&mut self, _slot: usize, run: &str) {
        self.count("sim_started");
        println!("  simulating {run}");
    }
    fn sim_progress(&mut self, _slot: usize, s: &SimStatus) {
        self.count("sim_progress");
        self.max_events_per_s = self.max_events_per_s.max(s.events_per_s.unwrap_or(0.0));
    }
    fn sim_finished(&mut self, _slot: usize, _ok: bool) {
        self.count("sim_finished");
    }
    fn note(&mut self, line: &str) {
        self.count("note");
        println!("  note: {line}");
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let pipeline = PathBuf::from(args.next().unwrap_or("pipelines/quickstart.toml".into()));
    let store = Store::open(args.next().unwrap_or("example-data".into()))?;
    let study = Study::open(&pipeline, store)?;
    let plan = study.plan()?;
    study.check_resumable(&plan)?;
    let mut exec = ThreadExecutor { jobs: 2 };
    let mut counter = Counter::default();
    let summary = match study.run(&plan, &mut exec, &RunOptions::default(), &mut counter)? {
        Outcome::Done(s) => *s,
        Outcome::Submitted(_) => unreachable!("threads run here"),
    };
    println!("observer calls: {:?}", counter.calls);
    println!(
        "items computed: {}; highest rate {:.2} M events/s",
        counter.computed,
        counter.max_events_per_s / 1e6
    );
    println!(
        "summary: pipeline {}, work done {}, failed {}, settings {}",
        summary.pipeline,
        summary.work_done,
        summary.n_failed(),
        summary.settings_id
    );
    for (stage, (done, up)) in &summary.counts {
        println!("  {stage:<9} computed {done:>3}  up to date {up:>3}");
    }
    if let Some(t) = &summary.result {
        print!("{}", t.to_text());
    }
    // What the observer saw must agree with the summary.
    let n = |k| counter.calls.get(k).copied().unwrap_or(0);
    let simulated = summary.counts.get("simulate").map_or(0, |c| c.0);
    let ok = n("sim_started") == n("sim_finished")
        && n("sim_started") == simulated + summary.failed.get("simulate").copied().unwrap_or(0)
        && (simulated == 0 || n("sim_progress") > 0)
        && n("begin") == frostbed::study::STAGES
        && summary.n_failed() == 0;
    if !ok {
        return Err("the observer's counts disagree with the summary".into());
    }
    Ok(())
}
