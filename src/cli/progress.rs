//! Progress of `frostbed run`: the CLI's [`Observer`] of the library's study.
//!
//! - **Bar** (stderr is a terminal, or `FROSTBED_PROGRESS=bar`): an indicatif
//!   `MultiProgress`, redrawn at most 10 times a second: one bar per running simulation
//!   (simulated time, events per second, ETA), one for the current stage and one for the
//!   pipeline, e.g.
//!   `  set1-T0.90-s1-3f… ######-------------- t = 812/6000  2.31 M events/s  ETA 3 min`,
//!   `[1/7 simulate] ########------------  41%  3/8 scenes  ETA 52 s`,
//!   `pipeline ###-------   7%`. Warnings and notes are printed above the bars.
//! - **Lines** (logs, CI; `FROSTBED_PROGRESS=lines`): one line per computed item, as
//!   `run: [2/7 bin 3/40] RUN`.
//! - **None** (`FROSTBED_PROGRESS=none`): notes and warnings only.
//!
//! The pipeline bar counts stages: stage `k` of 7 at fraction `f` is `(k - 1 + f) / 7`.
//! Stages are not weighted by cost (a simulation stage dwarfs the others, and how much
//! depends on the scenes), so the ETA is given for the current stage only. The simulation
//! stage's fraction is the simulated time of every scene to simulate, weighted by its
//! number of disks times its total time (`N (t_eq + t_prod)`).

use std::io::{IsTerminal, Write};
use std::time::Instant;

use frostbed::study::{Observer, SimStatus, STAGES};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle, TermLike};

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Bars redrawn in place.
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

/// The observer for `mode`.
pub fn observer(mode: Mode) -> Box<dyn Observer> {
    match mode {
        Mode::Bar => Box::new(Bars::new()),
        Mode::Lines => Box::new(Lines::default()),
        Mode::None => Box::new(Notes),
    }
}

/// Notes and warnings only.
struct Notes;

impl Observer for Notes {
    fn note(&mut self, line: &str) {
        diag!("{line}");
    }
}

/// One line per computed item: `run: [STAGE/7 NAME INDEX/TOTAL] WHAT`.
#[derive(Default)]
struct Lines {
    stage: usize,
    name: &'static str,
    total: usize,
}

impl Observer for Lines {
    fn begin(&mut self, stage: usize, name: &'static str, total: usize, _unit: &'static str) {
        (self.stage, self.name, self.total) = (stage, name, total);
    }
    fn starting(&mut self, index: usize, what: &str) {
        diag!(
            "run: [{}/{STAGES} {} {index}/{}] {what}",
            self.stage,
            self.name,
            self.total
        );
    }
    fn item(&mut self, done: usize, computed: Option<&str>) {
        if let Some(what) = computed {
            self.starting(done, what);
        }
    }
    fn note(&mut self, line: &str) {
        diag!("{line}");
    }
}

/// Scale of the bars' positions: a fraction `f` is position `f * SCALE`.
const SCALE: u64 = 1000;

/// stderr as indicatif's terminal when `FROSTBED_PROGRESS=bar` forces bars off a terminal
/// (write errors are dropped, as for every diagnostic). As on a terminal of [`WIDTH`]
/// columns, indicatif pads each line with spaces to the width instead of a newline.
#[derive(Debug)]
struct Stderr;

/// The width of [`Stderr`], in columns.
const WIDTH: u16 = 200;

impl Stderr {
    /// Move the cursor `n` cells in direction `code` (`A` up … `D` left); none for 0
    /// (terminals read `ESC[0A` as one).
    fn move_cursor(&self, n: usize, code: char) -> std::io::Result<()> {
        if n == 0 {
            return Ok(());
        }
        self.write_str(&format!("\x1b[{n}{code}"))
    }
}

impl TermLike for Stderr {
    fn width(&self) -> u16 {
        WIDTH
    }
    fn move_cursor_up(&self, n: usize) -> std::io::Result<()> {
        self.move_cursor(n, 'A')
    }
    fn move_cursor_down(&self, n: usize) -> std::io::Result<()> {
        self.move_cursor(n, 'B')
    }
    fn move_cursor_right(&self, n: usize) -> std::io::Result<()> {
        self.move_cursor(n, 'C')
    }
    fn move_cursor_left(&self, n: usize) -> std::io::Result<()> {
        self.move_cursor(n, 'D')
    }
    fn write_line(&self, s: &str) -> std::io::Result<()> {
        self.write_str(&format!("{s}\n"))
    }
    fn write_str(&self, s: &str) -> std::io::Result<()> {
        let _ = std::io::stderr().lock().write_all(s.as_bytes());
        Ok(())
    }
    fn clear_line(&self) -> std::io::Result<()> {
        self.write_str("\r\x1b[2K")
    }
    fn flush(&self) -> std::io::Result<()> {
        let _ = std::io::stderr().flush();
        Ok(())
    }
}

/// The bars: simulations, the stage and the pipeline.
struct Bars {
    multi: MultiProgress,
    stage_bar: ProgressBar,
    pipeline: ProgressBar,
    sims: Vec<Option<ProgressBar>>,
    stage: usize,
    unit: &'static str,
    total: usize,
    started: Instant,
}

fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template)
        .expect("a valid template")
        .progress_chars("##-")
}

impl Bars {
    fn new() -> Bars {
        let target = if std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr_with_hz(10)
        } else {
            ProgressDrawTarget::term_like_with_hz(Box::new(Stderr), 10)
        };
        let multi = MultiProgress::with_draw_target(target);
        // Added to `multi` (and drawn) by the first `begin`, once they have their text.
        let hidden = |template| {
            ProgressBar::with_draw_target(Some(SCALE), ProgressDrawTarget::hidden())
                .with_style(style(template))
        };
        let stage_bar = hidden("[{prefix}] {bar:20} {msg}");
        let pipeline = hidden("pipeline {bar:10} {msg}");
        Bars {
            multi,
            stage_bar,
            pipeline,
            sims: Vec::new(),
            stage: 0,
            unit: "",
            total: 0,
            started: Instant::now(),
        }
    }

    /// Show the stage at `fraction` with `done` items.
    fn show(&mut self, done: usize, fraction: f64) {
        let f = if fraction.is_finite() {
            fraction.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let eta = match eta(f, self.started.elapsed().as_secs_f64()) {
            Some(t) => format!("  ETA {}", duration(t)),
            None => String::new(),
        };
        self.stage_bar
            .set_position((f * SCALE as f64).round() as u64);
        self.stage_bar.set_message(format!(
            "{:3.0}%  {done}/{} {}{eta}",
            100.0 * f,
            self.total,
            self.unit
        ));
        let overall = (self.stage.saturating_sub(1) as f64 + f) / STAGES as f64;
        self.pipeline
            .set_position((overall * SCALE as f64).round() as u64);
        self.pipeline
            .set_message(format!("{:3.0}%", 100.0 * overall));
    }
}

impl Observer for Bars {
    fn begin(&mut self, stage: usize, name: &'static str, total: usize, unit: &'static str) {
        (self.stage, self.unit, self.total) = (stage, unit, total);
        self.started = Instant::now();
        self.stage_bar
            .set_prefix(format!("{stage}/{STAGES} {name}"));
        self.show(0, 0.0);
        if self.stage_bar.is_hidden() {
            self.stage_bar = self.multi.add(self.stage_bar.clone());
            self.pipeline = self.multi.add(self.pipeline.clone());
        }
        // Drawn now, however soon the stage ends (a redraw is otherwise at most 10 a second).
        self.multi.suspend(|| ());
    }
    fn item(&mut self, done: usize, _computed: Option<&str>) {
        let f = if self.total == 0 {
            1.0
        } else {
            done as f64 / self.total as f64
        };
        self.show(done, f);
    }
    fn fraction(&mut self, done: usize, fraction: f64) {
        self.show(done, fraction);
    }
    fn sim_started(&mut self, slot: usize, run: &str) {
        let bar = ProgressBar::with_draw_target(Some(SCALE), ProgressDrawTarget::hidden())
            .with_style(style("  {prefix} {bar:20} {msg}"));
        bar.set_prefix(run.to_string());
        let bar = self.multi.insert_before(&self.stage_bar, bar);
        if self.sims.len() <= slot {
            self.sims.resize(slot + 1, None);
        }
        self.sims[slot] = Some(bar);
    }
    fn sim_progress(&mut self, slot: usize, s: &SimStatus) {
        let Some(Some(bar)) = self.sims.get(slot) else {
            return;
        };
        let f = s.fraction();
        bar.set_position((f * SCALE as f64).round() as u64);
        let rate = s
            .events_per_s
            .map_or(String::new(), |r| format!("  {:.2} M events/s", r / 1e6));
        let eta = match eta(f, bar.elapsed().as_secs_f64()) {
            Some(t) => format!("  ETA {}", duration(t)),
            None => String::new(),
        };
        bar.set_message(format!("t = {:.0}/{:.0}{rate}{eta}", s.t, s.t_end));
    }
    fn sim_finished(&mut self, slot: usize, _ok: bool) {
        if let Some(bar) = self.sims.get_mut(slot).and_then(Option::take) {
            bar.finish_and_clear();
            self.multi.remove(&bar);
        }
    }
    fn note(&mut self, line: &str) {
        // Above the bars (or plainly, if nothing is drawn).
        if self.multi.is_hidden() || self.multi.println(line).is_err() {
            diag!("{line}");
        }
    }
    fn finish(&mut self) {
        for bar in self.sims.iter_mut().filter_map(Option::take) {
            bar.finish_and_clear();
        }
        if self.stage > 0 {
            self.show(self.total, 1.0);
            self.stage_bar.finish();
            self.pipeline.finish();
        }
    }
}

/// A remaining time as `52 s` or, from 90 s, `3 min`.
pub fn duration(t: f64) -> String {
    if t >= 90.0 {
        format!("{:.0} min", t / 60.0)
    } else {
        format!("{t:.0} s")
    }
}

/// The remaining time from the rate so far (s), if there is a rate.
pub fn eta(fraction: f64, elapsed: f64) -> Option<f64> {
    (fraction > 0.0 && fraction < 1.0 && elapsed > 0.0)
        .then(|| elapsed * (1.0 - fraction) / fraction)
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
    fn eta_needs_a_rate() {
        assert_eq!(eta(0.0, 10.0), None);
        assert_eq!(eta(1.0, 10.0), None);
        assert_eq!(eta(0.25, 10.0), Some(30.0));
        assert_eq!(duration(52.4), "52 s");
        assert_eq!(duration(180.0), "3 min");
    }
}
