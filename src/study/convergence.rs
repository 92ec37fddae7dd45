//! # Convergence: error of the fitted temperature against simulated time and wall time
//!
//! What `frostbed study convergence SCENE` computes. The scene is simulated with `seeds`
//! different seeds (child `frostbed simulate` processes of the executable given to
//! [`ConvergenceStudy::run`], `jobs` at once, into the store; runs already there are
//! reused). Each run is binned and fitted (global EOS, default settings) on prefixes of
//! its production, `tau = T_prod / 2^k`. At each `tau` the relative errors
//! `T_fit(tau)/T_kin - 1` over the seeds give the bias (their mean, with its standard
//! error), the scatter (their SD) and the accuracy of one run (their RMS;
//! [`crate::analysis::convergence`]). `T_kin` is the kinetic temperature of the whole
//! production, itself an estimate: its mean relative block error is reported as
//! `t_kin_rel_err` (an elastic bed conserves kinetic plus potential energy, not kinetic
//! energy). Fits that do not converge are left out and counted. `mean_sigma` is the mean
//! error the fit reports; `mean_sigma_jk` and `mean_sigma_jk4` are the mean jackknife
//! errors over blocks and over quarters ([`crate::stages::fit::jackknife_t`]). Whether the
//! reported error matches the scatter: `pull_sd`, the SD over the seeds of
//! `(T_fit − T_kin)/sqrt(t_fit_err² + t_kin_err²)` (`T_kin`'s own block error counted), and
//! `scatter_ratio ± scatter_ratio_se`, the SD of `T_fit/T_kin` over its mean combined error
//! ([`crate::analysis::convergence::scatter_ratio`]; 1.02 expected for 16-block errors).
//!
//! Wall time is each simulation's own wall time (start to exit of its child, with `jobs`
//! sharing the cores; kept in `<store>/.study/<run>.wall.json`, so a later study of the
//! same runs has it too), averaged over the runs, scaled to `equilibration + tau`, plus the
//! stages' own time per run. The `tau` for 1% is interpolated between the measured lengths
//! that bracket it, or else extrapolated with the fitted slope of the scatter and any
//! significant bias as a floor; the slope is reported with its error, and the method with
//! the answer ([`crate::analysis::convergence::tau_for`]). An SVG file of the log-log plot
//! can be written too.
//!
//! Units: times in `sqrt(D/g)` (reduced), wall times in seconds, errors relative (1).

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::analysis::convergence::{tau_for, LevelStats, TauFor};
use crate::sim::scene::Sides;
use crate::sim::{Scene, SceneError, SimParams};
use crate::stages::bin::{estimate, BinSettings};
use crate::stages::StageError;
use crate::store::{Store, StoreError};
use crate::table::{num, Table};

mod level;
mod runs;
mod svg;

use level::{mean_or_nan, COLUMNS};

/// Errors of the convergence study.
#[derive(Debug, thiserror::Error)]
pub enum ConvergenceError {
    /// The scene file cannot be read.
    #[error("{}", path.display())]
    Read {
        /// The scene file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The scene file is not a valid scene.
    #[error("{}", path.display())]
    Scene {
        /// The scene file.
        path: PathBuf,
        /// Why.
        #[source]
        source: SceneError,
    },
    /// The scene or the settings cannot be studied: the reason.
    #[error("{0}")]
    Refused(String),
    /// A seed's run could not be simulated, or is in the store but not complete.
    #[error("{0}")]
    Simulation(String),
    /// Writing a file of the study failed.
    #[error("{}", path.display())]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// An I/O error without a path (a child process, a seed's scene file).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The scene's TOML could not be reread or rewritten for a seed.
    #[error(transparent)]
    TomlRead(#[from] toml::de::Error),
    /// The scene's TOML could not be rewritten for a seed.
    #[error(transparent)]
    TomlWrite(#[from] toml::ser::Error),
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// Binning or fitting failed.
    #[error(transparent)]
    Stage(#[from] StageError),
}

/// Result of the convergence study.
pub type Result<T, E = ConvergenceError> = std::result::Result<T, E>;

/// A scene checked for the study: elastic and undriven, with prefixes long enough.
#[derive(Debug, Clone)]
pub struct ConvergenceStudy {
    path: PathBuf,
    text: String,
    scene: Scene,
    params: SimParams,
    seeds: u64,
    levels: u32,
}

/// The result of a study.
#[derive(Debug)]
pub struct ConvergenceReport {
    /// The scene file.
    pub scene: PathBuf,
    /// Seeds (runs).
    pub seeds: u64,
    /// The scene's equilibration (`sqrt(D/g)`).
    pub equilibration: f64,
    /// The scene's production (`sqrt(D/g)`).
    pub production: f64,
    /// Mean wall time of one simulation (s; NaN if none was timed).
    pub simulation_wall_s: f64,
    /// Runs with a recorded wall time.
    pub timed_runs: usize,
    /// Mean relative block error of the reference `T_kin` (1).
    pub t_kin_rel_err: f64,
    /// The production for an RMS error of 1%, how it was found, and the scatter's slope.
    pub one_pct: TauFor,
    /// Wall time of a run of that production, simulation and stages (s; NaN if none).
    pub wall_s_for_1pct: f64,
    /// One row per prefix: `tau`, snapshots, seeds, the error statistics, wall times.
    pub prefixes: Table,
}

impl ConvergenceReport {
    /// The key/value summary printed above the table of prefixes.
    pub fn summary(&self) -> Vec<(&'static str, Value)> {
        let one = &self.one_pct;
        vec![
            ("scene", Value::from(self.scene.display().to_string())),
            ("seeds", Value::from(self.seeds)),
            ("equilibration", num(self.equilibration)),
            ("production", num(self.production)),
            ("simulation_wall_s", num(self.simulation_wall_s)),
            ("timed_runs", Value::from(self.timed_runs)),
            ("t_kin_rel_err", num(self.t_kin_rel_err)),
            ("sd_slope", num(one.slope.map_or(f64::NAN, |s| s.0))),
            (
                "sd_slope_err",
                num(one.slope.and_then(|s| s.1).unwrap_or(f64::NAN)),
            ),
            ("tau_for_1pct", num(one.tau.unwrap_or(f64::NAN))),
            ("tau_for_1pct_method", Value::from(one.method.describe())),
            ("wall_s_for_1pct", num(self.wall_s_for_1pct)),
        ]
    }
}

impl ConvergenceStudy {
    /// Read the scene file `scene` and check that it can be studied with `seeds` runs and
    /// `levels` prefixes: elastic (every restitution 1), undriven, and its shortest prefix
    /// holding a snapshot per block of the error estimate. Nothing is written.
    pub fn new(scene: &Path, seeds: u64, levels: u32) -> Result<Self> {
        let path = scene.to_path_buf();
        let text = std::fs::read_to_string(scene).map_err(|source| ConvergenceError::Read {
            path: path.clone(),
            source,
        })?;
        let scene_err = |source| ConvergenceError::Scene {
            path: path.clone(),
            source,
        };
        let sc = Scene::from_toml(&text).map_err(scene_err)?;
        let params = sc.to_params().map_err(scene_err)?;
        let study = ConvergenceStudy {
            path,
            text,
            scene: sc,
            params,
            seeds,
            levels,
        };
        study.check()?;
        Ok(study)
    }

    fn check(&self) -> Result<()> {
        let (p, shown) = (&self.params, self.path.display());
        // Every restitution is at most 1 (validated): below 1 anywhere, energy is lost.
        let lossy = [
            ("particles.restitution", Some(p.restitution)),
            ("boundary.floor_restitution", Some(p.floor_restitution)),
            (
                "boundary.wall_restitution",
                (p.sides == Sides::Walls).then_some(p.wall_restitution),
            ),
            ("boundary.ceiling.restitution", p.ceiling.map(|c| c.1)),
            ("particles.tangential_restitution", p.beta.map(f64::abs)),
            (
                "boundary.tangential_restitution",
                p.boundary_beta.map(f64::abs),
            ),
        ]
        .into_iter()
        .find(|(_, e)| e.is_some_and(|e| e < 1.0));
        let needs =
            "the convergence study needs an elastic, undriven scene (T_kin is its reference)";
        let refuse = |m: String| Err(ConvergenceError::Refused(m));
        if let Some((key, e)) = lossy {
            return refuse(format!(
                "{shown}: {key} = {}: {needs}",
                e.unwrap_or(f64::NAN)
            ));
        }
        if p.driving.is_some() {
            return refuse(format!("{shown}: [driving]: {needs}"));
        }
        if self.seeds < 2 || self.levels < 2 {
            return refuse("--seeds and --levels must be at least 2".into());
        }
        // The shortest prefix must hold a snapshot per block of the error estimate.
        let blocks = BinSettings::default().blocks;
        let shortest = p.production / 2f64.powi(self.levels as i32 - 1);
        let per_prefix = (shortest / p.sample_interval).floor() + 1.0;
        if per_prefix < blocks as f64 {
            return refuse(format!(
                "{shown}: the shortest prefix ({shortest} sqrt(D/g) of run.production with --levels {}) \
                 holds {per_prefix} snapshots, fewer than the {blocks} blocks of the error estimate: \
                 lower --levels, or lengthen run.production or shorten run.sample_interval",
                self.levels
            ));
        }
        Ok(())
    }

    /// Simulate the seeds that `store` does not hold yet (children of the `frostbed`
    /// executable `exe`, `jobs` at once), fit every prefix of every run, and write the
    /// log-log plot to `svg` if given. `note` receives the progress and the runs left out,
    /// one line each (`study: …`).
    pub fn run(
        &self,
        store: &Store,
        exe: &Path,
        jobs: usize,
        svg: Option<&Path>,
        note: &mut dyn FnMut(&str),
    ) -> Result<ConvergenceReport> {
        let (runs, walls) = self.simulate(store, exe, jobs, note)?;
        let sim_wall = mean_or_nan(&walls);
        let (t_eq, t_prod) = (self.params.equilibration, self.params.production);
        // T_kin of each whole run: the reference, computed once per run, with its own
        // block error (it is an estimate too: only kinetic plus potential energy is conserved).
        let mut t_full = Vec::with_capacity(runs.len());
        let mut t_kin_rel = Vec::with_capacity(runs.len());
        for id in &runs {
            let e = store.run(id)?;
            let s = BinSettings {
                t_min: Some(t_eq),
                ..Default::default()
            };
            let est = estimate(store, &e, &s)?.0;
            if est.t_kin_err.is_finite() && est.t_kin > 0.0 {
                t_kin_rel.push(est.t_kin_err / est.t_kin);
            }
            t_full.push((e, est.t_kin, est.t_kin_err));
        }
        let mut prefixes = Table::new(&COLUMNS);
        let mut levels = Vec::new();
        for level in 0..self.levels {
            let tau = t_prod / 2f64.powi(level as i32);
            if let Some(l) = self.level(store, &t_full, tau, sim_wall, note)? {
                prefixes.push(l.row.clone());
                levels.push(l);
            }
        }
        let stats: Vec<(f64, LevelStats)> = levels.iter().map(|l| (l.tau, l.stats)).collect();
        let one_pct = tau_for(&stats, 0.01);
        // Wall time at that length: the simulation scaled to it, and the analysis of the
        // longest prefix scaled by length (binning and fitting are linear in the snapshots).
        let stage_long = levels.first().map_or(0.0, |l| l.stage_s / l.tau);
        let wall_s_for_1pct = one_pct.tau.map_or(f64::NAN, |t| {
            sim_wall * (t_eq + t) / (t_eq + t_prod) + stage_long * t
        });
        if let Some(path) = svg {
            let pts: Vec<(f64, f64)> = levels.iter().map(|l| (l.tau, l.stats.rms)).collect();
            std::fs::write(path, svg::plot(&pts)).map_err(|source| ConvergenceError::Write {
                path: path.to_path_buf(),
                source,
            })?;
        }
        Ok(ConvergenceReport {
            scene: self.path.clone(),
            seeds: self.seeds,
            equilibration: t_eq,
            production: t_prod,
            simulation_wall_s: sim_wall,
            timed_runs: walls.len(),
            t_kin_rel_err: mean_or_nan(&t_kin_rel),
            one_pct,
            wall_s_for_1pct,
            prefixes,
        })
    }
}
