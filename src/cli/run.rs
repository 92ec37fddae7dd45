//! `frostbed run [PIPELINE]`: simulate → bin → fit → frozen → regress (→ report), computing
//! only what is missing or stale (see `docs/pipelines.md`). The work is the library's
//! [`frostbed::study`]; this file turns the arguments into a [`Study`], an executor and an
//! observer, and prints the plan, the submission or the summary.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use frostbed::study::{LocalExecutor, Outcome, RunOptions, SlurmExecutor, SlurmOptions, Study};
use serde_json::{json, Value};

use super::output::{emit, Format, Table};
use super::progress::{self, Mode};
use super::store_args::StoreArgs;

/// Run a pipeline.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Pipeline file.
    #[arg(default_value = "pipelines/quickstart.toml")]
    pub pipeline: PathBuf,
    /// Print the plan and do nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Simulations at once [default: the number of cores].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Where simulations run: child processes here, or Slurm job arrays.
    #[arg(long, value_enum, default_value_t = Executor::Local)]
    pub executor: Executor,
    #[command(flatten)]
    pub slurm: SlurmArgs,
    /// Show each scene as done, running, pending, failed or not submitted, and stop.
    #[arg(long)]
    pub status: bool,
    /// Directory of the report (index.html and figures).
    #[arg(long, default_value = "report", value_name = "DIR")]
    pub report_dir: PathBuf,
    /// Skip the report.
    #[arg(long)]
    pub no_report: bool,
    /// Output format of the summary.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    #[command(flatten)]
    pub store: StoreArgs,
}

/// Slurm options of `run`.
#[derive(Debug, Clone, clap::Args)]
pub struct SlurmArgs {
    /// Slurm partition (sbatch --partition).
    #[arg(long)]
    pub slurm_partition: Option<String>,
    /// Time limit per task (sbatch --time), e.g. 01:00:00.
    #[arg(long)]
    pub slurm_time: Option<String>,
    /// Any other sbatch arguments, split on whitespace (e.g. "--mem=2G --qos=short").
    #[arg(long, allow_hyphen_values = true)]
    pub slurm_extra: Option<String>,
    /// Tasks per job array at most [default: MaxArraySize of `scontrol show config`, else 1001].
    #[arg(long, value_name = "N", value_parser = super::args::at_least_one())]
    pub slurm_max_array: Option<usize>,
    /// Write the sbatch scripts here and do not submit them.
    #[arg(long, value_name = "DIR")]
    pub emit: Option<PathBuf>,
}

/// Where simulations run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Executor {
    /// `frostbed simulate` child processes on this machine, `--jobs` at once.
    Local,
    /// Slurm job arrays for the simulations (within MaxArraySize), then an analysis job (`afterok` on all of them).
    Slurm,
}

/// Run `run`.
pub fn run(a: RunArgs) -> Result<()> {
    // Checked before anything is read or written.
    let mode = Mode::from_env().map_err(anyhow::Error::msg)?;
    let study = Study::open(&a.pipeline, a.store.open()?)?;
    let plan = study.plan()?;
    for line in &plan.notes {
        diag!("run: {line}");
    }
    if a.dry_run {
        // What the stages will leave out (said again when they run).
        if let Some(line) = frostbed::study::plan::unplanned_note(&plan.unplanned) {
            diag!("run: {line}");
        }
    } else if !a.status {
        study.check_resumable(&plan)?;
    }
    if a.status {
        let (s, t) = frostbed::study::slurm::status(&study)?;
        emit(a.format, &s.fields, Some(("scenes", &t)));
        return Ok(());
    }
    if a.dry_run {
        let compare = study.pipeline.compare.as_ref().map_or("off".into(), |c| {
            format!("slice areas in {} D bins, bed window", c.bin.width)
        });
        let fields = [
            ("pipeline", Value::from(study.pipeline.name.clone())),
            ("dry_run", Value::from(true)),
            (
                "store",
                Value::from(study.store.root().display().to_string()),
            ),
            ("compare", Value::from(compare)),
        ];
        emit(
            a.format,
            &fields,
            Some(("scenes", &plan.table(&study.scenes))),
        );
        return Ok(());
    }
    let exe = std::env::current_exe()?;
    let report_dir = (!a.no_report).then(|| a.report_dir.clone());
    let mut exec: Box<dyn frostbed::study::Executor> = match a.executor {
        Executor::Local => Box::new(LocalExecutor::new(exe, a.jobs)),
        Executor::Slurm => Box::new(SlurmExecutor {
            opts: SlurmOptions {
                partition: a.slurm.slurm_partition.clone(),
                time: a.slurm.slurm_time.clone(),
                extra: a.slurm.slurm_extra.clone(),
                max_array: a.slurm.slurm_max_array,
                emit: a.slurm.emit.clone(),
            },
            exe,
            report: report_dir.clone(),
        }),
    };
    let mut obs = progress::observer(mode);
    let opts = RunOptions { report_dir };
    let summary = match study.run(&plan, exec.as_mut(), &opts, obs.as_mut())? {
        Outcome::Submitted(s) => {
            emit(a.format, &s.fields, None);
            return Ok(());
        }
        Outcome::Done(s) => *s,
    };
    if let Some(t) = &summary.result {
        diag!(
            "run: slopes of zeta_f against T in 1/(m g D), % from theory -mu/T_c (+ shallower), \
             n runs below T_c; T_c in m g D."
        );
        diag!(
            "run: mobility and density count the frozen layers; eq16 is the seed's procedure, \
             Eq. 16 at T_fit against T_kin (not a count):"
        );
        for l in t.to_text().lines() {
            diag!("run:   {l}");
        }
    }
    let mut ct = Table::new(&["stage", "computed", "up_to_date", "failed"]);
    for (k, (d, s)) in &summary.counts {
        let f = summary.failed.get(k).copied().unwrap_or(0);
        let row = [
            Value::from(*k),
            Value::from(*d),
            Value::from(*s),
            Value::from(f),
        ];
        ct.push(row.to_vec());
    }
    if summary.work_done == 0 {
        diag!(
            "run: nothing to do: every output of {} is up to date",
            summary.pipeline
        );
    }
    let n_failed = summary.n_failed();
    if n_failed > 0 {
        diag!(
            "run: {n_failed} step(s) failed (warnings above); their runs are left out downstream"
        );
    }
    let report = summary.report.as_ref().map(|r| r.display().to_string());
    let fields = [
        ("pipeline", Value::from(summary.pipeline.clone())),
        ("report", Value::from(report.unwrap_or_default())),
        ("failed", Value::from(n_failed)),
        ("store", Value::from(summary.store.display().to_string())),
        ("work_done", Value::from(summary.work_done)),
        ("shared_simulations", json!(summary.shared_simulations)),
        ("shared_passes", Value::from(summary.shared_passes)),
        ("settings_id", Value::from(summary.settings_id.clone())),
    ];
    emit(a.format, &fields, Some(("stages", &ct)));
    Ok(())
}
