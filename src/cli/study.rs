//! `frostbed study convergence SCENE`: error of the fitted temperature against simulated
//! time and wall time, from repeated seeds.
//!
//! The scene is simulated with `--seeds` different seeds (child `frostbed simulate`
//! processes, `--jobs` at once, into `--store`; runs already there are reused). Each run
//! is binned and fitted (global EOS, default settings) on prefixes of its production,
//! `tau = T_prod / 2^k`. At each `tau` the relative errors `T_fit(tau)/T_kin - 1` over the
//! seeds give the bias (their mean, with its standard error), the scatter (their SD) and
//! the accuracy of one run (their RMS; [`frostbed::analysis::convergence`]). `T_kin` is the
//! kinetic temperature of the whole production, itself an estimate: its mean relative
//! block error is printed as `t_kin_rel_err` (an elastic bed conserves kinetic plus
//! potential energy, not kinetic energy). Fits that do not converge are left out and
//! counted. `mean_sigma` is the mean error the fit reports; `mean_sigma_jk` and
//! `mean_sigma_jk4` are the mean jackknife errors over blocks and over quarters
//! ([`frostbed::stages::fit::jackknife_t`]). Whether the reported error matches the scatter:
//! `pull_sd`, the SD over the seeds of `(T_fit − T_kin)/sqrt(t_fit_err² + t_kin_err²)`
//! (`T_kin`'s own block error counted), and `scatter_ratio ± scatter_ratio_se`, the SD of
//! `T_fit/T_kin` over its mean combined error
//! ([`frostbed::analysis::convergence::scatter_ratio`]; 1.02 expected for 16-block errors).
//!
//! `frostbed study calibration` checks the same on particle-level synthetic runs, where the
//! temperature is known: trials of independent snapshots drawn from the exact global-EOS
//! profile at 1.5 `T_c`, `T_c` and 0.3 `T_c`, appended, binned and fitted
//! ([`frostbed::stages::calibration`]), with the mean pull, pull SD, coverage and scatter
//! ratio per temperature (docs/stages.md, "Error bars").
//!
//! Wall time is each simulation's own wall time (start to exit of its child, with `--jobs`
//! sharing the cores; kept in `<store>/.study/<run>.wall.json`, so a later study of the
//! same runs has it too), averaged over the runs, scaled to `equilibration + tau`, plus the
//! stages' own time per run. The `tau` for 1% is interpolated between the measured lengths
//! that bracket it, or else extrapolated with the fitted slope of the scatter and any
//! significant bias as a floor; the slope is printed with its error, and the method with
//! the answer ([`frostbed::analysis::convergence::tau_for`]). `--svg FILE` writes the
//! log-log plot.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use frostbed::analysis::convergence::{scatter_ratio, tau_for, LevelStats};
use frostbed::eos::Model;
use frostbed::sim::Scene;
use frostbed::stages::bin::{estimate, BinSettings};
use frostbed::stages::fit::FitSettings;
use serde_json::Value;

use super::output::{emit, num, Format, Table};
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
pub fn run(c: StudyCmd) -> Result<()> {
    match c.what {
        StudyWhat::Convergence(a) => convergence(a),
        StudyWhat::Calibration(a) => calibration(a),
    }
}

fn calibration(a: CalibrationArgs) -> Result<()> {
    use frostbed::stages::calibration::{calibrate, default_cases, student_sd, CalibrationSpec};
    if a.trials < 2 {
        bail!("--trials must be at least 2");
    }
    if a.n == 0 {
        bail!("--n must be at least 1 disk");
    }
    if !(a.mu.is_finite() && a.mu > 0.0) {
        bail!("--mu = {}: must be finite and > 0 layers", a.mu);
    }
    if a.snapshots < a.blocks {
        bail!(
            "--snapshots = {}: needs at least one snapshot per block (--blocks {})",
            a.snapshots,
            a.blocks
        );
    }
    let spec = CalibrationSpec {
        n: a.n,
        mu: a.mu,
        snapshots: a.snapshots,
        trials: a.trials,
        seed: a.seed,
        bin: BinSettings {
            blocks: a.blocks,
            ..Default::default()
        },
    };
    spec.bin.check()?;
    let scratch = a.scratch.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("frostbed-calibration-{}", std::process::id()))
    });
    let fit = FitSettings {
        models: vec![Model::Luding],
        ..Default::default()
    };
    let eos = frostbed::eos::Eos::with_model(Model::Luding);
    let mut table = Table::new(&[
        "t_over_tc",
        "t",
        "window",
        "fitted",
        "mean_pull",
        "mean_pull_se",
        "pull_sd",
        "student_sd",
        "within_1sigma",
        "within_2sigma",
        "scatter_ratio",
        "scatter_ratio_se",
        "bias_pct",
        "median_bins",
    ]);
    for case in default_cases(&fit) {
        let row = calibrate(&scratch, &spec, &case, &eos, |k| {
            if (k + 1) % 50 == 0 {
                diag!(
                    "study: T = {} T_c: {} of {} trials",
                    case.t_over_tc,
                    k + 1,
                    a.trials
                );
            }
        })?;
        if let Some(f) = &row.first_failure {
            diag!(
                "study: T = {} T_c: {} of {} trials without a fit; the first: {f}",
                case.t_over_tc,
                row.trials - row.fitted,
                row.trials
            );
        }
        table.push(vec![
            num(row.t_over_tc),
            num(row.t),
            Value::from(case.window),
            Value::from(format!("{}/{}", row.fitted, row.trials)),
            num(row.mean_pull.0),
            num(row.mean_pull.1),
            num(row.pull_sd),
            num(row.err_dof.map_or(f64::NAN, student_sd)),
            num(row.coverage.0),
            num(row.coverage.1),
            num(row.scatter_ratio.0),
            num(row.scatter_ratio.1),
            num(100.0 * row.bias),
            Value::from(row.median_bins),
        ]);
    }
    let _ = std::fs::remove_dir_all(&scratch);
    emit(
        a.format,
        &[
            ("n", Value::from(a.n)),
            ("mu", num(a.mu)),
            ("snapshots", Value::from(a.snapshots)),
            ("blocks", Value::from(a.blocks)),
            ("trials", Value::from(a.trials)),
            ("seed", Value::from(a.seed)),
        ],
        Some(("temperatures", &table)),
    );
    Ok(())
}

fn convergence(a: ConvergenceArgs) -> Result<()> {
    let text =
        std::fs::read_to_string(&a.scene).with_context(|| format!("{}", a.scene.display()))?;
    let scene = Scene::from_toml(&text).with_context(|| format!("{}", a.scene.display()))?;
    let params = scene
        .to_params()
        .with_context(|| format!("{}", a.scene.display()))?;
    // Every restitution is at most 1 (validated): below 1 anywhere, energy is lost.
    let walls = params.sides == frostbed::sim::scene::Sides::Walls;
    let lossy = [
        ("particles.restitution", Some(params.restitution)),
        ("boundary.floor_restitution", Some(params.floor_restitution)),
        (
            "boundary.wall_restitution",
            walls.then_some(params.wall_restitution),
        ),
        ("boundary.ceiling.restitution", params.ceiling.map(|c| c.1)),
        (
            "particles.tangential_restitution",
            params.beta.map(f64::abs),
        ),
        (
            "boundary.tangential_restitution",
            params.boundary_beta.map(f64::abs),
        ),
    ]
    .into_iter()
    .find(|(_, e)| e.is_some_and(|e| e < 1.0));
    if let Some((key, e)) = lossy {
        bail!(
            "{}: {key} = {}: the convergence study needs an elastic, undriven scene (T_kin is its reference)",
            a.scene.display(),
            e.unwrap_or(f64::NAN)
        );
    }
    if params.driving.is_some() {
        bail!(
            "{}: [driving]: the convergence study needs an elastic, undriven scene (T_kin is its reference)",
            a.scene.display()
        );
    }
    if a.seeds < 2 || a.levels < 2 {
        bail!("--seeds and --levels must be at least 2");
    }
    // The shortest prefix must hold a snapshot per block of the error estimate.
    let blocks = BinSettings::default().blocks;
    let shortest = params.production / 2f64.powi(a.levels as i32 - 1);
    let per_prefix = (shortest / params.sample_interval).floor() + 1.0;
    if per_prefix < blocks as f64 {
        bail!(
            "{}: the shortest prefix ({shortest} sqrt(D/g) of run.production with --levels {}) \
             holds {per_prefix} snapshots, fewer than the {blocks} blocks of the error estimate: \
             lower --levels, or lengthen run.production or shorten run.sample_interval",
            a.scene.display(),
            a.levels
        );
    }
    let store = a.store.open()?;
    let exe = std::env::current_exe()?;
    let dir = store.root().join(".study");
    std::fs::create_dir_all(&dir).with_context(|| format!("{}", dir.display()))?;
    let base: toml::Table = toml::from_str(&text)?;
    let stem = scene
        .name
        .clone()
        .unwrap_or_else(|| "scene".into())
        .replace(|c: char| !c.is_ascii_alphanumeric() && c != '-', "-");
    // Simulate the seeds (reuse complete runs).
    let mut runs = Vec::new();
    let mut pending: Vec<(String, PathBuf)> = Vec::new();
    for k in 0..a.seeds {
        let seed = scene.seed.wrapping_add(1000 + k);
        let id = format!("study-{stem}-seed{seed}");
        let mut t = base.clone();
        t.insert("seed".into(), toml::Value::Integer(seed as i64));
        let f = dir.join(format!("{id}.toml"));
        std::fs::write(&f, toml::to_string(&t)?)?;
        runs.push(id.clone());
        match store.run(&id) {
            Ok(e) if e.status == frostbed::store::RunStatus::Complete => {}
            Ok(_) => bail!("run {id} exists but is not complete; resume it with `frostbed simulate --resume {id}`"),
            Err(_) => pending.push((id, f)),
        }
    }
    // Each child's own wall time, from its start to its exit (`--jobs` of them share the
    // cores), kept beside its scene so that a later study of the same runs has it too.
    let wall_file = |id: &str| dir.join(format!("{id}.wall.json"));
    // At most `--jobs` children at once; a new one starts as soon as one exits.
    let mut children = Vec::new();
    let mut pending = pending.into_iter();
    loop {
        while children.len() < a.jobs.max(1) {
            let Some((id, f)) = pending.next() else { break };
            diag!("study: simulate {id}");
            let child = std::process::Command::new(&exe)
                .arg("simulate")
                .arg(&f)
                .args(["--run", &id, "--quiet", "--store"])
                .arg(store.root())
                .stdout(std::process::Stdio::null())
                .spawn()?;
            children.push((id, child, Instant::now()));
        }
        if children.is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
        let mut k = 0;
        while k < children.len() {
            let Some(status) = children[k].1.try_wait()? else {
                k += 1;
                continue;
            };
            let (id, _, t0) = children.swap_remove(k);
            if !status.success() {
                bail!("the simulation of {id} failed ({status})");
            }
            let w = serde_json::json!({"wall_s": t0.elapsed().as_secs_f64(), "jobs": a.jobs});
            let path = wall_file(&id);
            std::fs::write(&path, w.to_string()).with_context(|| format!("{}", path.display()))?;
        }
    }
    let walls: Vec<f64> = runs
        .iter()
        .filter_map(|id| {
            let text = std::fs::read_to_string(wall_file(id)).ok()?;
            let v: Value = serde_json::from_str(&text).ok()?;
            v["wall_s"].as_f64().filter(|w| w.is_finite() && *w > 0.0)
        })
        .collect();
    let sim_wall = mean_or_nan(&walls);
    let (t_eq, t_prod) = (params.equilibration, params.production);
    let fit = FitSettings {
        models: vec![Model::Luding],
        ..Default::default()
    };
    // T_kin of each whole run: the reference, computed once per run, with its own
    // block error (it is an estimate too: only kinetic plus potential energy is conserved).
    let mut t_full = Vec::with_capacity(runs.len());
    let mut t_kin_rel = Vec::with_capacity(runs.len());
    for id in &runs {
        let e = store.run(id)?;
        let est = estimate(
            &store,
            &e,
            &BinSettings {
                t_min: Some(t_eq),
                ..Default::default()
            },
        )?
        .0;
        if est.t_kin_err.is_finite() && est.t_kin > 0.0 {
            t_kin_rel.push(est.t_kin_err / est.t_kin);
        }
        t_full.push((e.clone(), est.t_kin, est.t_kin_err));
    }
    let mut table = Table::new(&[
        "tau",
        "snapshots",
        "n",
        "not_converged",
        "mean_error",
        "mean_error_se",
        "sd_error",
        "rms_error",
        "mean_sigma",
        "mean_sigma_jk",
        "mean_sigma_jk4",
        "pull_sd",
        "scatter_ratio",
        "scatter_ratio_se",
        "wall_s",
        "stage_s",
    ]);
    let mut pts = Vec::new();
    let mut levels = Vec::new();
    for level in 0..a.levels {
        let tau = t_prod / 2f64.powi(level as i32);
        let mut errs = Vec::new();
        let mut sig = Vec::new();
        let (mut sig_jk, mut sig_jk4) = (Vec::new(), Vec::new());
        let (mut stage_s, mut fitted) = (0.0, 0usize);
        let mut not_converged = 0usize;
        let mut snaps = 0;
        // Pulls of T_fit against T_kin and the combined relative error of their ratio,
        // counting T_kin's own block error.
        let (mut pulls, mut ratios, mut ratio_errs) = (Vec::new(), Vec::new(), Vec::new());
        for (e, t_kin, t_kin_err) in &t_full {
            let id = &e.run;
            let s = BinSettings {
                // Production only, also when the scene records its equilibration.
                t_min: Some(t_eq),
                t_max: Some(t_eq + tau + 1e-9),
                ..Default::default()
            };
            let t0 = Instant::now();
            let (est, _) = match estimate(&store, e, &s) {
                Ok(x) => x,
                Err(err) => {
                    diag!("study: {id} at tau = {tau}: {err}");
                    continue;
                }
            };
            snaps = est.snapshots;
            let o = frostbed::stages::fit::fit_estimate(&est, &fit, Model::Luding, id)?;
            let (r, jk) = (o.result, o.jackknife);
            stage_s += t0.elapsed().as_secs_f64();
            fitted += 1;
            if !r.converged {
                // Its temperature is where Nelder-Mead stopped, not an estimate.
                diag!("study: {id} at tau = {tau}: the fit did not converge; left out");
                not_converged += 1;
                continue;
            }
            errs.push(r.temperature / t_kin - 1.0);
            sig.extend(r.temperature_err.map(|e| e / r.temperature));
            if let Some(sf) = r
                .temperature_err
                .filter(|s| *s > 0.0 && t_kin_err.is_finite())
            {
                pulls.push((r.temperature - t_kin) / sf.hypot(*t_kin_err));
                let q = r.temperature / t_kin;
                ratios.push(q - 1.0);
                ratio_errs.push(q * (sf / r.temperature).hypot(t_kin_err / t_kin));
            }
            sig_jk.extend(jk.blocks.map(|e| e / r.temperature));
            sig_jk4.extend(jk.quarters.map(|e| e / r.temperature));
        }
        let Some(st) = LevelStats::of(&errs) else {
            continue;
        };
        let pull_sd = LevelStats::of(&pulls).map_or(f64::NAN, |p| p.sd);
        let (ratio, ratio_se) = scatter_ratio(&ratios, &ratio_errs).unwrap_or((f64::NAN, f64::NAN));
        let stage = stage_s / fitted.max(1) as f64;
        let w = sim_wall * (t_eq + tau) / (t_eq + t_prod) + stage;
        pts.push((tau, st.rms, w));
        levels.push((tau, st, stage));
        table.push(vec![
            num(tau),
            Value::from(snaps),
            Value::from(st.n),
            Value::from(not_converged),
            num(st.mean),
            num(st.mean_se),
            num(st.sd),
            num(st.rms),
            num(mean_or_nan(&sig)),
            num(mean_or_nan(&sig_jk)),
            num(mean_or_nan(&sig_jk4)),
            num(pull_sd),
            num(ratio),
            num(ratio_se),
            num(w),
            num(stage),
        ]);
    }
    let stats: Vec<(f64, LevelStats)> = levels.iter().map(|&(t, s, _)| (t, s)).collect();
    let one = tau_for(&stats, 0.01);
    // Wall time at that length: the simulation scaled to it, and the analysis of the
    // longest prefix scaled by length (binning and fitting are linear in the snapshots).
    let stage_long = levels.first().map_or(0.0, |&(t, _, s)| s / t);
    let wall_1 = one.tau.map_or(f64::NAN, |t| {
        sim_wall * (t_eq + t) / (t_eq + t_prod) + stage_long * t
    });
    if let Some(path) = &a.svg {
        std::fs::write(path, svg(&pts)).with_context(|| format!("{}", path.display()))?;
    }
    let mean_kin = mean_or_nan(&t_kin_rel);
    emit(
        a.format,
        &[
            ("scene", Value::from(a.scene.display().to_string())),
            ("seeds", Value::from(a.seeds)),
            ("equilibration", num(t_eq)),
            ("production", num(t_prod)),
            ("simulation_wall_s", num(sim_wall)),
            ("timed_runs", Value::from(walls.len())),
            ("t_kin_rel_err", num(mean_kin)),
            ("sd_slope", num(one.slope.map_or(f64::NAN, |s| s.0))),
            (
                "sd_slope_err",
                num(one.slope.and_then(|s| s.1).unwrap_or(f64::NAN)),
            ),
            ("tau_for_1pct", num(one.tau.unwrap_or(f64::NAN))),
            ("tau_for_1pct_method", Value::from(one.method.describe())),
            ("wall_s_for_1pct", num(wall_1)),
        ],
        Some(("prefixes", &table)),
    );
    Ok(())
}

/// The mean of `v` (NaN if empty).
fn mean_or_nan(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// A minimal log-log SVG of the RMS error against simulated time.
fn svg(pts: &[(f64, f64, f64)]) -> String {
    let (w, h, m) = (560.0, 380.0, 60.0);
    let lx: Vec<f64> = pts.iter().map(|p| p.0.log10()).collect();
    let ly: Vec<f64> = pts.iter().map(|p| p.1.log10()).collect();
    let (x0, x1) = (
        lx.iter().cloned().fold(f64::INFINITY, f64::min).floor(),
        lx.iter().cloned().fold(f64::NEG_INFINITY, f64::max).ceil(),
    );
    let (y0, y1) = (
        (ly.iter().cloned().fold(f64::INFINITY, f64::min).min(-2.0)).floor(),
        ly.iter().cloned().fold(f64::NEG_INFINITY, f64::max).ceil(),
    );
    let px = |x: f64| m + (x - x0) / (x1 - x0).max(1e-9) * (w - 2.0 * m);
    let py = |y: f64| h - m - (y - y0) / (y1 - y0).max(1e-9) * (h - 2.0 * m);
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
    s += &format!("<line x1=\"{m}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/><line x1=\"{m}\" y1=\"{m}\" x2=\"{m}\" y2=\"{}\" stroke=\"black\"/>\n", h - m, w - m, h - m, h - m);
    for e in (x0 as i32)..=(x1 as i32) {
        s += &format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">1e{e}</text>\n",
            px(e as f64),
            h - m + 16.0
        );
    }
    for e in (y0 as i32)..=(y1 as i32) {
        s += &format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">1e{e}</text>\n",
            m - 6.0,
            py(e as f64) + 4.0
        );
    }
    s += &format!("<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">simulated production time tau (sqrt(D/g))</text>\n", w / 2.0, h - 16.0);
    s += &format!("<text x=\"16\" y=\"{:.1}\" transform=\"rotate(-90 16 {:.1})\" text-anchor=\"middle\">RMS |T_fit/T_kin - 1|</text>\n", h / 2.0, h / 2.0);
    let one = py(-2.0);
    s += &format!("<line x1=\"{m}\" y1=\"{one:.1}\" x2=\"{}\" y2=\"{one:.1}\" stroke=\"gray\" stroke-dasharray=\"4 3\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\" fill=\"gray\">1%</text>\n", w - m, w - m, one - 4.0);
    let path: Vec<String> = lx
        .iter()
        .zip(&ly)
        .map(|(x, y)| format!("{:.1},{:.1}", px(*x), py(*y)))
        .collect();
    s += &format!(
        "<polyline points=\"{}\" fill=\"none\" stroke=\"steelblue\" stroke-width=\"2\"/>\n",
        path.join(" ")
    );
    for (x, y) in lx.iter().zip(&ly) {
        s += &format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"steelblue\"/>\n",
            px(*x),
            py(*y)
        );
    }
    s += "</svg>\n";
    s
}
