//! `frostbed simulate SCENE.toml`: run the EDMD engine and stream its output into the store
//! ([`frostbed::study::simulate`]: snapshots, summary, catalog entry, checkpoints with
//! their part files, `--resume`, the run's writer lock).
//!
//! A progress line on stderr shows simulated time, events per second and the ETA; with
//! `--progress-lines`, machine-readable reports for `frostbed run` instead
//! ([`frostbed::study::observer::report_line`]).

use super::store_args::StoreArgs;
use anyhow::{Context, Result};
use clap::Args;
use frostbed::study::observer::{report_line, SimStatus};
use frostbed::study::simulate::{self, RunProgress};
use std::io::Write;
use std::path::PathBuf;

/// Run a simulation scene into the store.
#[derive(Debug, Args)]
pub struct SimulateCmd {
    /// Scene file (TOML, see docs/scenes.md). Not needed with --resume.
    #[arg(required_unless_present = "resume")]
    pub scene: Option<PathBuf>,
    /// Run id [default: the scene name plus a unique token].
    #[arg(long)]
    pub run: Option<String>,
    /// Parameter-set label recorded in the catalog (e.g. table1-set5).
    #[arg(long = "param-set")]
    pub param_set: Option<String>,
    /// Continue a killed run from its last checkpoint.
    #[arg(long, conflicts_with_all = ["scene", "run"])]
    pub resume: Option<String>,
    /// No progress line on stderr.
    #[arg(long)]
    pub quiet: bool,
    /// Progress as machine-readable lines on stderr, `frostbed-progress T T_END` (times in
    /// sqrt(D/g)), instead of the progress bar (`frostbed run` reads them).
    #[arg(long, conflicts_with = "quiet")]
    pub progress_lines: bool,
    #[command(flatten)]
    pub store: StoreArgs,
}

/// How `simulate` shows its progress on stderr.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Show {
    Bar,
    Lines,
    Quiet,
}

/// Show progress `p` as `show` says. In lines mode `frostbed run` reads the reports: when
/// it is gone (killed), the pipe is broken, and the run stops here, resumable from its
/// last checkpoint, rather than write on as an orphan beside the next `run`'s writers.
fn show_progress(show: Show, p: &RunProgress) -> Result<(), String> {
    match show {
        Show::Quiet => Ok(()),
        Show::Lines => {
            let s = SimStatus {
                t: p.t,
                t_end: p.t_end,
                events_per_s: Some(p.events_per_s()),
            };
            match writeln!(std::io::stderr(), "{}", report_line(&s)) {
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(format!(
                    "the reader of --progress-lines is gone (broken pipe); stopped at t = {}, \
                     resumable with `frostbed simulate --resume`",
                    p.t
                )),
                _ => Ok(()),
            }
        }
        Show::Bar => {
            let mut err = std::io::stderr().lock();
            let _ = write!(
                err,
                "\r  t = {:.1}/{:.1}  {:5.1}%  {:.2} M events/s  ETA {:.0} s   ",
                p.t,
                p.t_end,
                100.0 * p.fraction(),
                p.events_per_s() / 1e6,
                p.eta_s()
            );
            let _ = err.flush();
            Ok(())
        }
    }
}

/// Run `simulate`.
pub fn run(cmd: SimulateCmd) -> Result<()> {
    let store = cmd.store.open()?;
    let prepared = match &cmd.resume {
        Some(run) => simulate::resume(&store, run)?,
        None => {
            let path = cmd.scene.as_ref().expect("clap requires a scene");
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("{}: cannot read scene", path.display()))?;
            let set = cmd.param_set.as_deref();
            simulate::start(&store, path, &text, cmd.run.as_deref(), set)?
        }
    };
    for n in &prepared.notes {
        diag!("{n}");
    }
    let run = prepared.run.clone();
    let show = if cmd.quiet {
        Show::Quiet
    } else if cmd.progress_lines {
        Show::Lines
    } else {
        Show::Bar
    };
    let e = simulate::simulate(&store, prepared, &mut |p| show_progress(show, p))?;
    if show == Show::Bar {
        diag!();
    }
    diag!("{}", simulate::done_line(&e));
    println!("{run}");
    Ok(())
}
