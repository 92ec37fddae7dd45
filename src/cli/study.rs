//! `frostbed study convergence SCENE` and `frostbed study calibration`: the flags of
//! the studies and their printing; the studies themselves are in the library,
//! [`frostbed::study::convergence`] and [`frostbed::study::calibration`] (whose docs say
//! what each computes and how).

use std::path::PathBuf;

use clap::{Args, Subcommand};
use frostbed::study::calibration::{calibration as calibrate, CalibrationOptions};
use frostbed::study::convergence::ConvergenceStudy;

use super::output::{emit, Format};
use super::store_args::StoreArgs;

/// Studies.
#[derive(Debug, Args)]
pub struct StudyCmd {
    #[command(subcommand)]
    pub what: StudyWhat,
}

/// Which study.
#[derive(Debug, Subcommand)]
pub enum StudyWhat {
    /// T_fit error against simulated time and wall time, from repeated seeds.
    Convergence(ConvergenceArgs),
    /// Whether fit's error bars match their scatter, on particle-level synthetic runs.
    Calibration(CalibrationArgs),
}

/// `study calibration`.
#[derive(Debug, Args)]
pub struct CalibrationArgs {
    /// Trials per temperature.
    #[arg(long, default_value_t = 200)]
    pub trials: usize,
    /// Disks per snapshot.
    #[arg(long, default_value_t = 400)]
    pub n: usize,
    /// Layers mu = N D / L.
    #[arg(long, default_value_t = 20.0)]
    pub mu: f64,
    /// Snapshots per run (independent draws).
    #[arg(long, default_value_t = 64)]
    pub snapshots: usize,
    /// Time blocks of the errors (bin --blocks).
    #[arg(long, default_value_t = 16)]
    pub blocks: usize,
    /// Seed of the first trial.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Scratch directory for the trials' stores (each removed after its fit);
    /// default: a directory in the system's temporary directory.
    #[arg(long)]
    pub scratch: Option<PathBuf>,
    /// Calibrate the temperature-field fits (luding-tz-linear's t0 and slope, luding-tz's
    /// model check) on beds drawn in linear temperature fields, instead of the isothermal fit.
    #[arg(long)]
    pub field: bool,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// `study convergence`.
#[derive(Debug, Args)]
pub struct ConvergenceArgs {
    /// Scene file (elastic: its kinetic temperature is the reference).
    pub scene: PathBuf,
    /// Seeds (runs).
    #[arg(long, default_value_t = 6)]
    pub seeds: u64,
    /// Prefixes: tau = T_prod / 2^k for k = 0..levels-1.
    #[arg(long, default_value_t = 6)]
    pub levels: u32,
    /// Simulations at once.
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Write the log-log plot (SVG) here.
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    #[command(flatten)]
    pub store: StoreArgs,
}

/// Run `study`.
pub fn run(c: StudyCmd) -> anyhow::Result<()> {
    match c.what {
        StudyWhat::Convergence(a) => convergence(a),
        StudyWhat::Calibration(a) => calibration(a),
    }
}

fn calibration(a: CalibrationArgs) -> anyhow::Result<()> {
    let o = CalibrationOptions {
        trials: a.trials,
        n: a.n,
        mu: a.mu,
        snapshots: a.snapshots,
        blocks: a.blocks,
        seed: a.seed,
        scratch: a.scratch,
        field: a.field,
    };
    let table = calibrate(&o, &mut |m| diag!("{m}"))?;
    emit(
        a.format,
        &o.summary(),
        Some((if o.field { "fields" } else { "temperatures" }, &table)),
    );
    Ok(())
}

fn convergence(a: ConvergenceArgs) -> anyhow::Result<()> {
    // The scene is checked before the store is opened: a refused study writes nothing.
    let study = ConvergenceStudy::new(&a.scene, a.seeds, a.levels)?;
    let store = a.store.open()?;
    let exe = std::env::current_exe()?;
    let r = study.run(&store, &exe, a.jobs, a.svg.as_deref(), &mut |m| {
        diag!("{m}")
    })?;
    emit(a.format, &r.summary(), Some(("prefixes", &r.prefixes)));
    Ok(())
}
