//! Progress of `frostbed run`: one status line with a bar for the whole pipeline and one
//! for the current stage, redrawn in place on a terminal; plain lines elsewhere.
//!
//! - **Bar** (stderr is a terminal, or `FROSTBED_PROGRESS=bar`): one line, redrawn at most
//!   10 times a second, e.g.
//!   `[1/7 simulate] ########------------  41%  3/8 scenes  ETA 52 s | pipeline ###------- 7%`.
//!   Warnings and notes are printed above it.
//! - **Lines** (logs, CI; `FROSTBED_PROGRESS=lines`): one line per computed item, as
//!   `run: [2/7 bin 3/40] RUN`.
//! - **None** (`FROSTBED_PROGRESS=none`): notes and warnings only.
//!
//! The pipeline bar counts stages: stage `k` of 7 at fraction `f` is `(k - 1 + f) / 7`.
//! Stages are not weighted by cost (a simulation stage dwarfs the others, and how much
//! depends on the scenes), so the ETA is given for the current stage only. The simulation
//! stage's fraction is the simulated time of every scene to simulate, weighted by its
//! number of disks times its total time (`N (t_eq + t_prod)`), read from the children's
//! `frostbed simulate --progress-lines` reports.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// Number of pipeline stages: simulate, bin, fit, compare, frozen, regress, report.
pub const STAGES: usize = 7;

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// One status line redrawn in place.
    Bar,
    /// One line per computed item.
    Lines,
    /// Notes and warnings only.
    None,
}

impl Mode {
    /// `FROSTBED_PROGRESS` (`bar`, `lines`, `none`), else a bar on a terminal and lines
    /// elsewhere. Any other value is an error that names it.
    pub fn from_env() -> Result<Mode, String> {
        let v = std::env::var_os("FROSTBED_PROGRESS");
        let v = v.as_ref().map(|s| s.to_string_lossy());
        Mode::parse(v.as_deref(), std::io::stderr().is_terminal())
    }

    /// The mode for a `FROSTBED_PROGRESS` value (`None`: unset) and whether stderr is a
    /// terminal.
    pub fn parse(value: Option<&str>, terminal: bool) -> Result<Mode, String> {
        match value {
            Some("bar") => Ok(Mode::Bar),
            Some("lines") => Ok(Mode::Lines),
            Some("none") => Ok(Mode::None),
            Some(other) => Err(format!(
                "environment variable FROSTBED_PROGRESS: unknown value {other:?} (expected bar, lines or none)"
            )),
            None if terminal => Ok(Mode::Bar),
            None => Ok(Mode::Lines),
        }
    }
}

/// The status of one pipeline run, drawn on stderr.
#[derive(Debug)]
pub struct Progress {
    mode: Mode,
    stage: usize,
    name: &'static str,
    unit: &'static str,
    total: usize,
    done: usize,
    fraction: f64,
    started: Instant,
    last_draw: Option<Instant>,
    drawn: bool,
}

impl Progress {
    /// A display in `mode`, before the first stage.
    pub fn new(mode: Mode) -> Progress {
        Progress {
            mode,
            stage: 0,
            name: "",
            unit: "",
            total: 0,
            done: 0,
            fraction: 0.0,
            started: Instant::now(),
            last_draw: None,
            drawn: false,
        }
    }

    /// Start stage `stage` (1-based) of [`STAGES`], with `total` items of `unit`.
    pub fn begin(&mut self, stage: usize, name: &'static str, total: usize, unit: &'static str) {
        self.stage = stage;
        self.name = name;
        self.unit = unit;
        self.total = total;
        self.done = 0;
        self.fraction = 0.0;
        self.started = Instant::now();
        self.draw(true);
    }

    /// `done` items of the stage finished; `computed` names the item if it was computed
    /// now (not up to date). The stage fraction is `done / total`.
    pub fn item(&mut self, done: usize, computed: Option<&str>) {
        self.done = done;
        self.fraction = if self.total == 0 {
            1.0
        } else {
            done as f64 / self.total as f64
        };
        if let Some(what) = computed {
            self.line(done, what);
        }
        self.draw(false);
    }

    /// Lines mode: `run: [STAGE/7 NAME INDEX/TOTAL] WHAT`.
    fn line(&self, index: usize, what: &str) {
        if self.mode == Mode::Lines {
            diag!(
                "run: [{}/{STAGES} {} {}/{}] {what}",
                self.stage,
                self.name,
                index,
                self.total
            );
        }
    }

    /// Announce an item being started (lines mode: one line; bar: a redraw).
    pub fn starting(&mut self, index: usize, what: &str) {
        self.line(index, what);
        self.draw(false);
    }

    /// Set the stage fraction directly (simulation: by simulated time), with `done` items
    /// complete.
    pub fn fraction(&mut self, done: usize, fraction: f64) {
        self.done = done;
        self.fraction = fraction.clamp(0.0, 1.0);
        self.draw(false);
    }

    /// A note or warning: printed on its own line, above the bar.
    pub fn note(&mut self, line: &str) {
        self.clear();
        diag!("{line}");
        self.draw(true);
    }

    /// End the display: the bar's line is left complete.
    pub fn finish(&mut self) {
        if self.mode == Mode::Bar && self.drawn {
            self.fraction = 1.0;
            self.done = self.total;
            self.draw(true);
            diag!();
            self.drawn = false;
        }
    }

    fn clear(&mut self) {
        if self.mode == Mode::Bar && self.drawn {
            let mut e = std::io::stderr().lock();
            let _ = write!(e, "\r\x1b[2K");
            let _ = e.flush();
        }
    }

    fn draw(&mut self, force: bool) {
        if self.mode != Mode::Bar || self.stage == 0 {
            return;
        }
        let now = Instant::now();
        if !force
            && self.fraction < 1.0
            && self
                .last_draw
                .is_some_and(|t| now.duration_since(t) < Duration::from_millis(100))
        {
            return;
        }
        self.last_draw = Some(now);
        let line = render(&Status {
            stage: self.stage,
            name: self.name,
            fraction: self.fraction,
            done: self.done,
            total: self.total,
            unit: self.unit,
            elapsed: self.started.elapsed().as_secs_f64(),
        });
        let mut e = std::io::stderr().lock();
        let _ = write!(e, "\r\x1b[2K{line}");
        let _ = e.flush();
        self.drawn = true;
    }
}

/// What one status line shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Status<'a> {
    /// Stage, 1-based.
    pub stage: usize,
    /// Stage name.
    pub name: &'a str,
    /// Fraction of the stage done, in [0, 1].
    pub fraction: f64,
    /// Items done.
    pub done: usize,
    /// Items in the stage.
    pub total: usize,
    /// What the items are.
    pub unit: &'a str,
    /// Wall time of the stage so far (s).
    pub elapsed: f64,
}

/// A bar of `width` cells, `#` for done and `-` for the rest.
pub fn bar(fraction: f64, width: usize) -> String {
    let f = if fraction.is_finite() {
        fraction.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let full = ((f * width as f64).round() as usize).min(width);
    format!("{}{}", "#".repeat(full), "-".repeat(width - full))
}

/// The stage's remaining time from its rate so far (s), if there is a rate.
pub fn eta(fraction: f64, elapsed: f64) -> Option<f64> {
    (fraction > 0.0 && fraction < 1.0 && elapsed > 0.0)
        .then(|| elapsed * (1.0 - fraction) / fraction)
}

/// The status line (no control characters).
pub fn render(s: &Status) -> String {
    let overall = ((s.stage.saturating_sub(1)) as f64 + s.fraction.clamp(0.0, 1.0)) / STAGES as f64;
    let eta = match eta(s.fraction, s.elapsed) {
        Some(t) if t >= 90.0 => format!("  ETA {:.0} min", t / 60.0),
        Some(t) => format!("  ETA {t:.0} s"),
        None => String::new(),
    };
    format!(
        "[{}/{STAGES} {}] {} {:3.0}%  {}/{} {}{eta} | pipeline {} {:3.0}%",
        s.stage,
        s.name,
        bar(s.fraction, 20),
        100.0 * s.fraction.clamp(0.0, 1.0),
        s.done,
        s.total,
        s.unit,
        bar(overall, 10),
        100.0 * overall
    )
}

/// The prefix of a `frostbed simulate --progress-lines` report.
pub const REPORT_PREFIX: &str = "frostbed-progress";

/// One progress report line of a simulation child: `frostbed-progress T T_END`, both in
/// `sqrt(D/g)`. `None` for any other line.
pub fn parse_report(line: &str) -> Option<(f64, f64)> {
    let mut w = line.split_whitespace();
    if w.next()? != REPORT_PREFIX {
        return None;
    }
    let t: f64 = w.next()?.parse().ok()?;
    let t_end: f64 = w.next()?.parse().ok()?;
    (t.is_finite() && t_end.is_finite() && t_end > 0.0).then_some((t, t_end))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_mode_from_its_variable() {
        assert_eq!(Mode::parse(Some("bar"), false), Ok(Mode::Bar));
        assert_eq!(Mode::parse(Some("lines"), true), Ok(Mode::Lines));
        assert_eq!(Mode::parse(Some("none"), true), Ok(Mode::None));
        assert_eq!(Mode::parse(None, true), Ok(Mode::Bar));
        assert_eq!(Mode::parse(None, false), Ok(Mode::Lines));
        let e = Mode::parse(Some("fancy"), true).unwrap_err();
        assert!(
            e.contains("FROSTBED_PROGRESS") && e.contains("\"fancy\""),
            "{e}"
        );
    }

    #[test]
    fn bars_are_clamped_and_rounded() {
        assert_eq!(bar(0.0, 4), "----");
        assert_eq!(bar(0.5, 4), "##--");
        assert_eq!(bar(1.0, 4), "####");
        assert_eq!(bar(2.0, 4), "####");
        assert_eq!(bar(-1.0, 4), "----");
        assert_eq!(bar(f64::NAN, 4), "----");
    }

    #[test]
    fn the_line_shows_stage_and_pipeline() {
        let s = Status {
            stage: 2,
            name: "bin",
            fraction: 0.5,
            done: 3,
            total: 6,
            unit: "runs",
            elapsed: 4.0,
        };
        let line = render(&s);
        // Stage 2 of 7 half done: (1 + 0.5) / 7 = 21% of the pipeline; ETA 4 s.
        assert!(
            line.starts_with("[2/7 bin] ##########----------  50%  3/6 runs  ETA 4 s"),
            "{line}"
        );
        assert!(line.ends_with("| pipeline ##--------  21%"), "{line}");
        let done = render(&Status {
            stage: 7,
            fraction: 1.0,
            ..s
        });
        assert!(done.ends_with("| pipeline ########## 100%"), "{done}");
        assert!(!done.contains("ETA"), "{done}");
    }

    #[test]
    fn eta_needs_a_rate() {
        assert_eq!(eta(0.0, 10.0), None);
        assert_eq!(eta(1.0, 10.0), None);
        assert_eq!(eta(0.25, 10.0), Some(30.0));
    }

    #[test]
    fn reports_parse_and_other_lines_do_not() {
        assert_eq!(
            parse_report("frostbed-progress 12.5 100"),
            Some((12.5, 100.0))
        );
        assert_eq!(parse_report("frostbed-progress 1 0"), None);
        assert_eq!(parse_report("frostbed-progress x 1"), None);
        assert_eq!(parse_report("error: disk full"), None);
        assert_eq!(parse_report(""), None);
    }
}
