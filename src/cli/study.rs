//! `frostbed study convergence SCENE`: error of the fitted temperature against simulated
//! time and wall time, from repeated seeds.
//!
//! The scene is simulated with `--seeds` different seeds (child `frostbed simulate`
//! processes, `--jobs` at once, into `--store`; runs already there are reused). Each run
//! is binned and fitted (global EOS, default settings) on prefixes of its production,
//! `tau = T_prod / 2^k`; the error at `tau` is the RMS over seeds of
//! `T_fit(tau)/T_kin - 1`, with `T_kin` the kinetic temperature of the whole run (exact for
//! elastic runs, whose kinetic energy is conserved after equilibration). Wall time is the
//! simulation's measured wall time scaled to `equilibration + tau`, plus the stages' own
//! time. `mean_sigma` is the mean error the fit reports; `mean_sigma_jk` and
//! `mean_sigma_jk4` are the mean jackknife errors over blocks and over quarters
//! ([`frostbed::stages::fit::jackknife_t`]). The `tau` for 1% follows from
//! `err ∝ tau^(-1/2)` fitted through the longest prefixes. `--svg FILE` writes the log-log
//! plot.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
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
    }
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
    let mut wall = Vec::new();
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
    let mut i = 0;
    while i < pending.len() {
        let batch: Vec<_> = pending[i..(i + a.jobs.max(1)).min(pending.len())].to_vec();
        let t0 = Instant::now();
        let mut children = Vec::new();
        for (id, f) in &batch {
            diag!("study: simulate {id}");
            children.push(
                std::process::Command::new(&exe)
                    .arg("simulate")
                    .arg(f)
                    .args(["--run", id, "--quiet", "--store"])
                    .arg(store.root())
                    .stdout(std::process::Stdio::null())
                    .spawn()?,
            );
        }
        for mut c in children {
            if !c.wait()?.success() {
                bail!("a simulation failed");
            }
        }
        // The children run side by side, one per core: each took the batch's wall time.
        wall.push(t0.elapsed().as_secs_f64());
        i += batch.len();
    }
    let sim_wall = if wall.is_empty() {
        f64::NAN
    } else {
        wall.iter().sum::<f64>() / wall.len() as f64
    };
    let (t_eq, t_prod) = (params.equilibration, params.production);
    let fit = FitSettings {
        models: vec![Model::Luding],
        ..Default::default()
    };
    // T_kin of each whole run: the reference, computed once per run.
    let mut t_full = Vec::with_capacity(runs.len());
    for id in &runs {
        let e = store.run(id)?;
        t_full.push((
            e.clone(),
            estimate(
                &store,
                &e,
                &BinSettings {
                    t_min: Some(t_eq),
                    ..Default::default()
                },
            )?
            .0
            .t_kin,
        ));
    }
    let mut table = Table::new(&[
        "tau",
        "snapshots",
        "rms_error",
        "mean_sigma",
        "mean_sigma_jk",
        "mean_sigma_jk4",
        "wall_s",
        "stage_s",
        "n",
    ]);
    let mut pts = Vec::new();
    for level in 0..a.levels {
        let tau = t_prod / 2f64.powi(level as i32);
        let mut errs = Vec::new();
        let mut sig = Vec::new();
        let (mut sig_jk, mut sig_jk4) = (Vec::new(), Vec::new());
        let mut stage_s = 0.0;
        let mut snaps = 0;
        for (e, t_kin) in &t_full {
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
            let (r, jk) = frostbed::stages::fit::fit_estimate(&est, &fit, Model::Luding, id)?;
            stage_s += t0.elapsed().as_secs_f64();
            errs.push(r.temperature / t_kin - 1.0);
            sig.push(r.temperature_err.unwrap_or(f64::NAN) / r.temperature);
            sig_jk.extend(jk.blocks.map(|e| e / r.temperature));
            sig_jk4.extend(jk.quarters.map(|e| e / r.temperature));
        }
        if errs.len() < 2 {
            continue;
        }
        let rms = (errs.iter().map(|x| x * x).sum::<f64>() / errs.len() as f64).sqrt();
        let mean = |v: &[f64]| {
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        let ms = mean(&sig);
        let w = sim_wall * (t_eq + tau) / (t_eq + t_prod) + stage_s / errs.len() as f64;
        pts.push((tau, rms, w));
        table.push(vec![
            num(tau),
            Value::from(snaps),
            num(rms),
            num(ms),
            num(mean(&sig_jk)),
            num(mean(&sig_jk4)),
            num(w),
            num(stage_s / errs.len() as f64),
            Value::from(errs.len()),
        ]);
    }
    // err ∝ tau^(-1/2) through the two longest prefixes: tau_1% = tau (err/0.01)^2.
    let tau_1 = pts
        .iter()
        .take(2)
        .map(|&(t, e, _)| t * (e / 0.01).powi(2))
        .sum::<f64>()
        / pts.len().min(2) as f64;
    let wall_1 = sim_wall * (t_eq + tau_1) / (t_eq + t_prod);
    if let Some(path) = &a.svg {
        std::fs::write(path, svg(&pts)).with_context(|| format!("{}", path.display()))?;
    }
    emit(
        a.format,
        &[
            ("scene", Value::from(a.scene.display().to_string())),
            ("seeds", Value::from(a.seeds)),
            ("equilibration", num(t_eq)),
            ("production", num(t_prod)),
            ("simulation_wall_s", num(sim_wall)),
            ("tau_for_1pct", num(tau_1)),
            ("wall_s_for_1pct", num(wall_1)),
        ],
        Some(("prefixes", &table)),
    );
    Ok(())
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
