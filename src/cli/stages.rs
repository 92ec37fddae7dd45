//! `frostbed bin | fit | frozen | regress`: the analysis stages (see `docs/stages.md`).
//! Each works on all complete runs, or on `--run ID`/`--set LABEL` (repeatable); the
//! stage over the runs and its rows are [`frostbed::stages::batch`]'s, this file parses
//! the flags and prints.

use clap::Args;
use frostbed::stages::{self, batch, Selection};
use frostbed::store::{RunEntry, Store};
use serde_json::Value;

use super::output::{emit, Format};
use super::store_args::StoreArgs;

/// Which runs (shared by every stage).
#[derive(Debug, Clone, Args)]
pub struct SelectArgs {
    /// Only this run (repeatable).
    #[arg(long = "run", value_name = "ID")]
    pub runs: Vec<String>,
    /// Only the runs of this parameter set (repeatable).
    #[arg(long = "set", value_name = "LABEL")]
    pub sets: Vec<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    #[command(flatten)]
    pub store: StoreArgs,
}

impl SelectArgs {
    fn selection(&self) -> Selection {
        Selection {
            runs: self.runs.clone(),
            sets: self.sets.clone(),
        }
    }

    /// The store, which must exist, and the selected runs.
    fn open(&self) -> anyhow::Result<(Store, Vec<RunEntry>)> {
        let store = self.store.open_existing()?;
        let runs = self.selection().resolve(&store)?;
        Ok((store, runs))
    }
}

/// Bin snapshot heights into density profiles (table `profiles`).
#[derive(Debug, Args)]
pub struct BinArgs {
    /// Bin width (D).
    #[arg(long, default_value_t = 0.5, value_name = "D")]
    pub bin_width: f64,
    /// Lower edge of the lowest bin (D); the floor is at 0.
    #[arg(long, default_value_t = 0.0, value_name = "D")]
    pub z_origin: f64,
    /// Equilibration cut: skip snapshots with t below this (sqrt(D/g)).
    #[arg(long, value_name = "T")]
    pub t_min: Option<f64>,
    /// Use only snapshots with t up to this (sqrt(D/g)).
    #[arg(long, value_name = "T")]
    pub t_max: Option<f64>,
    /// Blocks of the block-averaged standard errors.
    #[arg(long, default_value_t = 16)]
    pub blocks: usize,
    /// Also compute the exact area fraction of the disk slices in each bin.
    #[arg(long)]
    pub area: bool,
    /// Engine of the histogram pass (same result): a Rust kernel over Parquet row groups, or one polars lazy group-by.
    #[arg(long, value_enum, default_value_t = EngineArg::Kernel)]
    pub engine: EngineArg,
    #[command(flatten)]
    pub select: SelectArgs,
}

/// `--engine` of `bin`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EngineArg {
    /// Rust kernel over Parquet row groups, all cores.
    Kernel,
    /// One polars lazy group-by (streaming engine).
    Polars,
}

impl EngineArg {
    /// The library's engine.
    pub fn engine(self) -> stages::bin::HistogramEngine {
        match self {
            EngineArg::Kernel => stages::bin::HistogramEngine::Kernel,
            EngineArg::Polars => stages::bin::HistogramEngine::Polars,
        }
    }
}

impl BinArgs {
    /// The stage settings.
    pub fn settings(&self) -> stages::bin::BinSettings {
        stages::bin::BinSettings {
            width: self.bin_width,
            z_origin: self.z_origin,
            t_min: self.t_min,
            t_max: self.t_max,
            blocks: self.blocks,
            area: self.area,
            engine: self.engine.engine(),
        }
    }
}

/// Run `bin`.
pub fn run_bin(a: BinArgs) -> anyhow::Result<()> {
    let s = a.settings();
    s.check()?;
    let (store, runs) = a.select.open()?;
    let t = batch::bin_runs(&store, &runs, &s)?;
    emit(
        a.select.format,
        &[
            ("table", Value::from(stages::bin::TABLE)),
            ("settings", s.to_json()),
        ],
        Some(("runs", &t)),
    );
    Ok(())
}

/// Fit the temperature of each profile with each EOS model (table `fits`).
#[derive(Debug, Args)]
pub struct FitArgs {
    /// Models to compare (comma-separated): the EOS fitted isothermally, luding (global), enskog (P4 only), ideal, henderson; luding-tz, the global EOS in the measured t_kin_bin field (no free parameter); luding-tz-linear, the global EOS in a fitted linear field t0 + slope (z - z_base).
    #[arg(long, value_delimiter = ',', default_value = "luding,enskog,ideal")]
    pub model: Vec<stages::fit::FitModel>,
    /// Automatic window: `fluid` (above the crystal: the temperature) or `bed` (the whole bed above --floor-exclusion on slice areas: the model comparison; implies --area).
    #[arg(long, default_value = "fluid", value_parser = parse_window)]
    pub window: stages::fit::FitWindow,
    /// Lower edge of the fit window (D) [default: automatic, see --floor-exclusion, --ordered-nu].
    #[arg(long, value_name = "D")]
    pub z_lo: Option<f64>,
    /// Upper edge of the fit window (D) [default: automatic, see --min-count].
    #[arg(long, value_name = "D")]
    pub z_hi: Option<f64>,
    /// Automatic window: exclude this height above the floor (wall layering) (D).
    #[arg(long, default_value_t = 3.0, value_name = "D")]
    pub floor_exclusion: f64,
    /// Automatic window: start above the ordered region where the 2 D-averaged nu reaches this (>= 1 disables).
    #[arg(long, default_value_t = 0.70)]
    pub ordered_nu: f64,
    /// Automatic window: also exclude this height above the ordered region (layering at the crystal surface) (D).
    #[arg(long, default_value_t = 5.0, value_name = "D")]
    pub interface_exclusion: f64,
    /// Automatic window: stop below the first bin with fewer centres per block than this.
    #[arg(long, default_value_t = 5.0)]
    pub min_count: f64,
    /// Also fit the base height z0.
    #[arg(long)]
    pub free_z0: bool,
    /// Range of a free z0 around the window base (D).
    #[arg(long, default_value_t = 1.0, value_name = "D")]
    pub z0_range: f64,
    /// Fit the exact slice-area fractions of the profiles binned with `bin --area` (without it: the centre counts of those binned without `--area`).
    #[arg(long)]
    pub area: bool,
    /// Maximum Nelder–Mead iterations.
    #[arg(long, default_value_t = 1000)]
    pub max_iters: u64,
    /// luding-tz: width of the running mean of the measured t_kin_bin (D; 0 keeps it raw).
    #[arg(long, default_value_t = 2.5, value_name = "D")]
    pub field_smooth: f64,
    /// Print an lmfit-style report of every fit.
    #[arg(long)]
    pub report: bool,
    #[command(flatten)]
    pub select: SelectArgs,
}

impl FitArgs {
    /// The stage settings.
    pub fn settings(&self) -> stages::fit::FitSettings {
        let mut s = stages::fit::FitSettings {
            window: self.window,
            z_lo: self.z_lo,
            z_hi: self.z_hi,
            floor_exclusion: self.floor_exclusion,
            ordered_nu: self.ordered_nu,
            interface_exclusion: self.interface_exclusion,
            min_count: self.min_count,
            free_z0: self.free_z0,
            z0_range: self.z0_range,
            area: self.area || self.window == stages::fit::FitWindow::Bed,
            field_smooth: self.field_smooth,
            ..Default::default()
        };
        s.set_models(&self.model);
        s.options.max_iters = self.max_iters;
        s
    }
}

fn parse_window(s: &str) -> Result<stages::fit::FitWindow, String> {
    s.parse()
}

/// Run `fit`.
pub fn run_fit(a: FitArgs) -> anyhow::Result<()> {
    let s = a.settings();
    s.check()?;
    let (store, runs) = a.select.open()?;
    let (b, failed) = batch::fit_runs(&store, &runs, &s, a.report, &mut |m| diag!("{m}"));
    b.errors.some_done("fitted")?;
    emit(
        a.select.format,
        &[
            ("table", Value::from(stages::fit::TABLE)),
            ("not_converged", Value::from(failed)),
        ],
        Some(("fits", &b.rows)),
    );
    Ok(b.errors.finish("fitted")?)
}

/// Count frozen layers by mobility and density, beside theory (table `frozen`).
#[derive(Debug, Args)]
pub struct FrozenArgs {
    /// Observation window of the cage test (sqrt(D/g)).
    #[arg(long, default_value_t = frostbed::analysis::frozen::DEFAULT_WINDOW)]
    pub window: f64,
    /// Cage threshold: frozen if the displacement stays below this over the window (D).
    #[arg(long, default_value_t = frostbed::analysis::frozen::DEFAULT_THRESHOLD, value_name = "D")]
    pub threshold: f64,
    /// Density threshold nu_th (also that of T_c) [default: pi/4].
    #[arg(long)]
    pub nu_th: Option<f64>,
    /// Running-mean width of the density method (D).
    #[arg(long, default_value_t = frostbed::analysis::frozen::DEFAULT_SMOOTH, value_name = "D")]
    pub smooth: f64,
    /// The EOS model whose fit gives T_fit (and whose T_c is used).
    #[arg(long, default_value = "luding")]
    pub model: frostbed::eos::Model,
    #[command(flatten)]
    pub select: SelectArgs,
}

impl FrozenArgs {
    /// The stage settings.
    pub fn settings(&self) -> stages::frozen::FrozenSettings {
        stages::frozen::FrozenSettings {
            window: self.window,
            threshold: self.threshold,
            nu_th: self.nu_th.unwrap_or(frostbed::theory::NU_TH_DEFAULT),
            smooth: self.smooth,
            model: self.model,
        }
    }
}

/// Run `frozen`.
pub fn run_frozen(a: FrozenArgs) -> anyhow::Result<()> {
    let s = a.settings();
    s.check()?;
    let (store, runs) = a.select.open()?;
    let b = batch::frozen_runs(&store, &runs, &s, &mut |m| diag!("{m}"));
    b.errors.some_done("counted")?;
    emit(
        a.select.format,
        &[
            ("table", Value::from(stages::frozen::TABLE)),
            ("settings", s.to_json()),
        ],
        Some(("frozen", &b.rows)),
    );
    Ok(b.errors.finish("counted")?)
}

/// Regress frozen layers against temperature per parameter set (table `regressions`).
#[derive(Debug, Args)]
pub struct RegressArgs {
    #[command(flatten)]
    pub select: SelectArgs,
}

/// Run `regress`.
pub fn run_regress(a: RegressArgs) -> anyhow::Result<()> {
    let store = a.select.store.open_existing()?;
    let rs = stages::regress::regress(&store, &a.select.selection())?;
    // Rows without a line (fewer than two runs below T_c) are written, but said.
    for w in batch::regress_warnings(&rs) {
        diag!("{w}");
    }
    emit(
        a.select.format,
        &[("table", Value::from(stages::regress::TABLE))],
        Some(("regressions", &batch::regress_table(&rs))),
    );
    Ok(())
}
