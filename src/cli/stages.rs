//! `frostbed bin | fit | frozen | regress`: the analysis stages (see `docs/stages.md`).
//! Each works on all complete runs, or on `--run ID`/`--set LABEL` (repeatable).

use clap::Args;
use frostbed::stages::{self, Selection};
use serde_json::Value;

use super::output::{emit, num, Format, Table};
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
    let store = a.select.store.open_existing()?;
    let runs = a.select.selection().resolve(&store)?;
    let mut t = Table::new(&[
        "run",
        "snapshots",
        "bins",
        "t_kin",
        "t_kin_err",
        "rows",
        "seconds",
        "key",
    ]);
    for e in &runs {
        let t0 = std::time::Instant::now();
        let b = stages::bin::bin_run(&store, e, &s)?;
        t.push(vec![
            Value::from(b.run.clone()),
            Value::from(b.estimate.snapshots),
            Value::from(b.estimate.bins.len()),
            num(b.estimate.t_kin),
            num(b.estimate.t_kin_err),
            Value::from(b.rows),
            num(t0.elapsed().as_secs_f64()),
            Value::from(b.key),
        ]);
    }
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
    /// EOS models to fit (comma-separated): luding (global), enskog (P4 only), ideal, henderson.
    #[arg(long, value_delimiter = ',', default_value = "luding,enskog,ideal")]
    pub model: Vec<frostbed::eos::Model>,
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
            models: self.model.clone(),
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
            ..Default::default()
        };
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
    let store = a.select.store.open_existing()?;
    let runs = a.select.selection().resolve(&store)?;
    let mut t = Table::new(&[
        "run",
        "model",
        "window",
        "t_fit",
        "t_fit_err",
        "t_fit_err_jk4",
        "t_kin",
        "t_ratio",
        "chi2",
        "redchi",
        "n_points",
        "window_lo",
        "window_hi",
        "evals",
        "converged",
        "ms",
    ]);
    let mut failed = 0;
    let mut run_errors = RunErrors::default();
    for e in &runs {
        let Some(fits) = run_errors.take(stages::fit::fit_run(&store, e, &s)) else {
            continue;
        };
        for f in fits {
            let r = &f.result;
            if a.report {
                diag!(
                    "== run {} · profile {} · fit {}",
                    f.run,
                    f.profile_key,
                    f.key
                );
                diag!("{}", frostbed::analysis::report::report(r, 0.1));
            }
            if let Some(w) = f.not_converged() {
                failed += 1;
                diag!("{w}");
            }
            for w in f.thin_window().into_iter().chain(f.error_too_small()) {
                diag!("{w}");
            }
            t.push(vec![
                Value::from(f.run.clone()),
                Value::from(r.eos_model.name()),
                Value::from(s.window.name()),
                num(r.temperature),
                r.temperature_err.map_or(Value::Null, num),
                f.t_err_jk.quarters.map_or(Value::Null, num),
                num(f.t_kin.0),
                num(r.temperature / f.t_kin.0),
                num(r.chi_square),
                num(r.reduced_chi_square),
                Value::from(r.n_points),
                num(f.z_window.0),
                num(f.z_window.1),
                Value::from(r.n_evals),
                Value::from(r.converged),
                num(1e3 * r.wall_time),
            ]);
        }
    }
    if run_errors.all_failed() {
        return run_errors.finish("fitted");
    }
    emit(
        a.select.format,
        &[
            ("table", Value::from(stages::fit::TABLE)),
            ("not_converged", Value::from(failed)),
        ],
        Some(("fits", &t)),
    );
    run_errors.finish("fitted")
}

/// Per-run failures of a stage over several runs: each is reported and the other runs go
/// on; the command fails at the end, naming how many runs failed.
#[derive(Default)]
struct RunErrors {
    n: usize,
    ok: usize,
}

impl RunErrors {
    /// The stage's rows of one run, or `None` after reporting its error.
    fn take<T>(&mut self, r: Result<T, stages::StageError>) -> Option<T> {
        match r {
            Ok(v) => {
                self.ok += 1;
                Some(v)
            }
            Err(e) => {
                diag!("error: {e}");
                self.n += 1;
                None
            }
        }
    }

    /// Whether every run failed (then nothing is printed on stdout).
    fn all_failed(&self) -> bool {
        self.n > 0 && self.ok == 0
    }

    /// `Ok` if no run failed.
    fn finish(self, what: &str) -> anyhow::Result<()> {
        if self.all_failed() {
            anyhow::bail!("no run could be {what} (errors above); nothing is written");
        }
        if self.n > 0 {
            anyhow::bail!(
                "{} run(s) could not be {what} (errors above); the other runs' rows are written",
                self.n
            );
        }
        Ok(())
    }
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
    let store = a.select.store.open_existing()?;
    let runs = a.select.selection().resolve(&store)?;
    let mut t = Table::new(&[
        "run",
        "t_fit",
        "tc",
        "zeta_mobility",
        "zeta_mobility_err",
        "zeta_density",
        "zeta_theory_fit",
        "zeta_theory_kin",
    ]);
    let mut run_errors = RunErrors::default();
    for e in &runs {
        let Some(rows) = run_errors.take(stages::frozen::frozen_run(&store, e, &s)) else {
            continue;
        };
        for r in rows {
            t.push(vec![
                Value::from(r.run.clone()),
                num(r.t_fit),
                num(r.tc),
                num(r.zeta_mobility.0),
                r.zeta_mobility.1.map_or(Value::Null, num),
                num(r.zeta_density),
                num(r.zeta_theory_fit.0),
                num(r.zeta_theory_kin.0),
            ]);
        }
    }
    if run_errors.all_failed() {
        return run_errors.finish("counted");
    }
    emit(
        a.select.format,
        &[
            ("table", Value::from(stages::frozen::TABLE)),
            ("settings", s.to_json()),
        ],
        Some(("frozen", &t)),
    );
    run_errors.finish("counted")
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
    let mut sets: Vec<&str> = rs.iter().map(|r| r.set.as_str()).collect();
    sets.dedup();
    for set in sets {
        let missing: Vec<String> = rs
            .iter()
            .filter(|r| r.set == set && r.line.is_none())
            .map(|r| format!("{}/{} (n {})", r.measure, r.t_source, r.runs.len()))
            .collect();
        if !missing.is_empty() {
            diag!(
                "warning: set {set}: no line for {}: a line needs at least 2 runs below T_c; \
                 these rows have no slope",
                missing.join(", ")
            );
        }
    }
    let mut t = Table::new(&[
        "set",
        "measure",
        "t_source",
        "n",
        "slope",
        "slope_err",
        "slope_theory",
        "pct_diff",
        "intercept",
        "r2",
        "tc_est",
        "tc_est_err",
        "tc",
        "p_f",
        "p_f_err",
        "nu_f_luding",
    ]);
    for r in &rs {
        let l = r.line.as_ref();
        let opt = |v: Option<f64>| v.map_or(Value::Null, num);
        t.push(vec![
            Value::from(r.set.clone()),
            Value::from(r.measure.clone()),
            Value::from(r.t_source.clone()),
            Value::from(l.map_or(r.runs.len(), |l| l.n)),
            opt(l.map(|l| l.slope)),
            opt(l.and_then(|l| l.slope_err)),
            num(r.slope_theory),
            opt(r.pct_diff()),
            opt(l.map(|l| l.intercept)),
            opt(l.map(|l| l.r2)),
            opt(l.map(|l| l.root)),
            opt(l.and_then(|l| l.root_err)),
            num(r.tc),
            opt(r.p_f().map(|p| p.0)),
            opt(r.p_f().and_then(|p| p.1)),
            opt(r.nu_f(frostbed::eos::Model::Luding)),
        ]);
    }
    emit(
        a.select.format,
        &[("table", Value::from(stages::regress::TABLE))],
        Some(("regressions", &t)),
    );
    Ok(())
}
