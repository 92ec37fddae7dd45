//! What a study says while it runs: the [`Observer`] trait, called by [`super::Study::run`]
//! and by the executors, and the progress protocol of a simulation child process.
//!
//! A pipeline run has [`STAGES`] stages: simulate, bin, fit, compare, frozen, regress and
//! report. Each stage is announced with [`Observer::begin`]; its items then finish with
//! [`Observer::item`] (naming the item when it was computed now, not found up to date).
//! The simulation stage reports a weighted fraction instead ([`Observer::fraction`]: each
//! scene counts `N (t_eq + t_prod)`), and each running simulation its own state
//! ([`Observer::sim_started`], [`Observer::sim_progress`], [`Observer::sim_finished`]).
//! Notes and warnings come through [`Observer::note`], never on stderr directly: the
//! library does not print. Every method has an empty default, so an observer implements
//! only what it shows (the CLI draws bars or lines; `examples/study.rs` counts).
//!
//! Child processes (`frostbed simulate --progress-lines`) report on stderr as
//! `frostbed-progress T T_END [EVENTS_PER_S]` ([`parse_report`]).

/// Number of pipeline stages: simulate, bin, fit, compare, frozen, regress, report.
pub const STAGES: usize = 7;

/// The state of one running simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimStatus {
    /// Simulated time reached, in `sqrt(D/g)`.
    pub t: f64,
    /// Simulated time at which the run ends, in `sqrt(D/g)`.
    pub t_end: f64,
    /// Collision and other engine events per wall second since the process started the
    /// run (1/s), when the child reports it.
    pub events_per_s: Option<f64>,
}

impl SimStatus {
    /// Fraction of the run's simulated time reached, in [0, 1].
    pub fn fraction(&self) -> f64 {
        if self.t_end > 0.0 {
            (self.t / self.t_end).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

/// Receives a study's progress and notes. Every method defaults to doing nothing.
#[allow(unused_variables)]
pub trait Observer {
    /// Stage `stage` (1-based, of [`STAGES`]) named `name` begins, with `total` items of
    /// `unit` (e.g. "runs").
    fn begin(&mut self, stage: usize, name: &'static str, total: usize, unit: &'static str) {}
    /// Item `index` (1-based) of the stage is being computed now; `what` names it.
    fn starting(&mut self, index: usize, what: &str) {}
    /// `done` items of the stage are finished; `computed` names the item if it was
    /// computed now (not found up to date).
    fn item(&mut self, done: usize, computed: Option<&str>) {}
    /// The stage's fraction done, in [0, 1], with `done` items complete (the simulation
    /// stage: by simulated time, each scene weighted by `N (t_eq + t_prod)`).
    fn fraction(&mut self, done: usize, fraction: f64) {}
    /// Simulation slot `slot` (0-based, one per scene to simulate) started run `run`.
    fn sim_started(&mut self, slot: usize, run: &str) {}
    /// The simulation in slot `slot` reached `status`.
    fn sim_progress(&mut self, slot: usize, status: &SimStatus) {}
    /// The simulation in slot `slot` ended (`ok`: its process succeeded).
    fn sim_finished(&mut self, slot: usize, ok: bool) {}
    /// A note or a warning (warnings begin with `warning: `).
    fn note(&mut self, line: &str) {}
    /// The study is over (successfully or not): complete the display.
    fn finish(&mut self) {}
}

/// An observer that shows nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;

impl Observer for Silent {}

/// The prefix of a `frostbed simulate --progress-lines` report.
pub const REPORT_PREFIX: &str = "frostbed-progress";

/// The report line a simulation child writes: `frostbed-progress T T_END EVENTS_PER_S`.
pub fn report_line(status: &SimStatus) -> String {
    match status.events_per_s {
        Some(r) => format!("{REPORT_PREFIX} {} {} {r}", status.t, status.t_end),
        None => format!("{REPORT_PREFIX} {} {}", status.t, status.t_end),
    }
}

/// One progress report line of a simulation child: `frostbed-progress T T_END`, both in
/// `sqrt(D/g)`, optionally followed by the events per second. `None` for any other line.
pub fn parse_report(line: &str) -> Option<SimStatus> {
    let mut w = line.split_whitespace();
    if w.next()? != REPORT_PREFIX {
        return None;
    }
    let t: f64 = w.next()?.parse().ok()?;
    let t_end: f64 = w.next()?.parse().ok()?;
    let events_per_s = match w.next() {
        Some(r) => Some(
            r.parse::<f64>()
                .ok()
                .filter(|r| r.is_finite() && *r >= 0.0)?,
        ),
        None => None,
    };
    (t.is_finite() && t_end.is_finite() && t_end > 0.0).then_some(SimStatus {
        t,
        t_end,
        events_per_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_parse_and_other_lines_do_not() {
        let s = parse_report("frostbed-progress 12.5 100").unwrap();
        assert_eq!((s.t, s.t_end, s.events_per_s), (12.5, 100.0, None));
        let s = parse_report("frostbed-progress 12.5 100 2500000").unwrap();
        assert_eq!(s.events_per_s, Some(2.5e6));
        assert_eq!(parse_report(&report_line(&s)), Some(s));
        assert_eq!(parse_report("frostbed-progress 1 0"), None);
        assert_eq!(parse_report("frostbed-progress x 1"), None);
        assert_eq!(parse_report("frostbed-progress 1 2 fast"), None);
        assert_eq!(parse_report("error: disk full"), None);
        assert_eq!(parse_report(""), None);
    }

    #[test]
    fn a_status_fraction_is_clamped() {
        let s = |t, t_end| SimStatus {
            t,
            t_end,
            events_per_s: None,
        };
        let f = [s(50.0, 100.0), s(150.0, 100.0), s(1.0, 0.0)].map(|x| x.fraction());
        assert!(
            f.iter()
                .zip([0.5, 1.0, 0.0])
                .all(|(a, b)| (a - b).abs() < 1e-15),
            "{f:?}"
        );
    }
}
