//! # Pipeline files: a study as scenes × stage settings
//!
//! A pipeline (`pipelines/*.toml`, see `docs/pipelines.md`) names a base scene, parameter
//! sets, a sweep (temperatures × seeds, plus optional driven inelastic runs) and the
//! settings of every stage. [`Pipeline::parse`] validates it — errors name the line (for
//! TOML syntax and types) or the key (for values) — and [`Pipeline::scenes`] expands it into
//! concrete scenes in reduced units, each with the hash of its reduced form
//! ([`crate::sim::scene::SimParams`]): scenes identical in reduced units (the seed's sets
//! 1–4) share one simulation.
//!
//! Temperatures are given as `T/T_c` with `T_c` of the global EOS at the set's `mu` and
//! threshold `pi/4` ([`crate::theory::Critical`]). Reduced units throughout.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Deserialize;
use sha2::{Digest, Sha256};

use crate::analysis::fit::FitOptions;
use crate::eos::{Eos, Model};
use crate::sim::scene::Scene;
use crate::stages::bin::BinSettings;
use crate::stages::fit::{FitModel, FitSettings};
use crate::stages::frozen::FrozenSettings;
use crate::theory::{Critical, NU_TH_DEFAULT};

/// Errors of pipeline files.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// Reading a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax or type error (the message names line and column).
    #[error("{path}: {message}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// The parser's message, with line and key.
        message: String,
    },
    /// A value is invalid.
    #[error("{path}: key `{key}`: {reason}")]
    Value {
        /// The file.
        path: PathBuf,
        /// The dotted key.
        key: String,
        /// Why.
        reason: String,
    },
}

/// A parameter set.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetSpec {
    /// Label (catalog `param_set`), letters, digits, `_.-`.
    pub label: String,
    /// Disks.
    pub n: usize,
    /// Layers.
    pub mu: f64,
    /// Disk mass (kg), optional (all three SI scales or none).
    pub mass: Option<f64>,
    /// Gravity (m/s²).
    pub gravity: Option<f64>,
    /// Diameter (m).
    pub diameter: Option<f64>,
}

/// Driven inelastic runs.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrivenSpec {
    /// Sets to run them for.
    pub sets: Vec<String>,
    /// Particle (and wall, floor) restitution.
    pub restitution: f64,
    /// TC duration (`sqrt(D/g)`).
    #[serde(default = "default_tc")]
    pub tc: f64,
    /// Kick interval (`sqrt(D/g)`).
    pub kick_interval: f64,
    /// Kick widths (`sqrt(g D)`), one run each.
    pub kick_widths: Vec<f64>,
    /// Side walls instead of periodic sides.
    #[serde(default)]
    pub walls: bool,
}

fn default_tc() -> f64 {
    1e-4
}

/// The sweep.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Elastic runs at these `T/T_c`.
    #[serde(default)]
    pub t_over_tc: Vec<f64>,
    /// Seeds (each temperature once per seed).
    #[serde(default = "default_seeds")]
    pub seeds: Vec<u64>,
    /// Driven inelastic runs.
    #[serde(default)]
    pub driven: Vec<DrivenSpec>,
    /// Production times other than the scene's for some elastic points.
    #[serde(default)]
    pub production: Vec<ProductionSpec>,
}

/// Another production time for some elastic points of the sweep (`[[sweep.production]]`):
/// where the fluid above the crystal is thin, `T_fit` needs far longer runs for the same
/// accuracy (docs/convergence.md).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProductionSpec {
    /// Sets it applies to (labels of `[[set]]`).
    pub sets: Vec<String>,
    /// The points it applies to: values of `sweep.t_over_tc`.
    pub t_over_tc: Vec<f64>,
    /// Production time of those runs (`sqrt(D/g)`), > 0.
    pub production: f64,
}

fn default_seeds() -> Vec<u64> {
    vec![1]
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct BinToml {
    width: Option<f64>,
    t_min: Option<f64>,
    blocks: Option<usize>,
    area: Option<bool>,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FitToml {
    models: Option<Vec<String>>,
    floor_exclusion: Option<f64>,
    ordered_nu: Option<f64>,
    interface_exclusion: Option<f64>,
    min_count: Option<f64>,
    max_iters: Option<u64>,
    field_smooth: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct CompareToml {
    width: Option<f64>,
    models: Option<Vec<String>>,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FrozenToml {
    model: Option<String>,
    window: Option<f64>,
    threshold: Option<f64>,
    nu_th: Option<f64>,
    smooth: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct PipelineToml {
    name: String,
    #[serde(default)]
    description: Option<String>,
    base: String,
    #[serde(default)]
    scene: Option<toml::Table>,
    #[serde(rename = "set")]
    sets: Vec<SetSpec>,
    sweep: SweepSpec,
    #[serde(default)]
    bin: BinToml,
    #[serde(default)]
    fit: FitToml,
    #[serde(default)]
    compare: Option<CompareToml>,
    #[serde(default)]
    frozen: FrozenToml,
}

/// The model comparison over the whole bed (`[compare]`): a second binning, of
/// slice-area fractions in wide bins, fitted in the bed window
/// ([`crate::stages::fit::FitWindow::Bed`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Compare {
    /// Its binning (slice areas; equilibration cut and blocks as `[bin]`).
    pub bin: BinSettings,
    /// Its fits.
    pub fit: FitSettings,
}

/// Default bin width of the model comparison (`D`): several crystal rows (spacing
/// ≈ 0.94 D), so that slab-averaged slice areas smooth them out.
pub const COMPARE_WIDTH: f64 = 4.0;

/// A validated pipeline.
#[derive(Debug, Clone)]
pub struct Pipeline {
    /// Its file.
    pub path: PathBuf,
    /// Name.
    pub name: String,
    /// Free text.
    pub description: Option<String>,
    /// The base scene, with the pipeline's overrides merged in.
    pub base: toml::Table,
    /// Parameter sets.
    pub sets: Vec<SetSpec>,
    /// Sweep.
    pub sweep: SweepSpec,
    /// Stage settings.
    pub bin: BinSettings,
    /// Stage settings.
    pub fit: FitSettings,
    /// The model comparison, when the file has a `[compare]` table.
    pub compare: Option<Compare>,
    /// Stage settings.
    pub frozen: FrozenSettings,
}

/// One scene of a pipeline.
#[derive(Debug, Clone)]
pub struct PlannedScene {
    /// Parameter-set label of the run in the catalog: the set's label, with `-driven`
    /// appended for driven inelastic runs (regressed separately).
    pub set: String,
    /// The `[[set]]` it comes from (its SI scales).
    pub base_set: String,
    /// Human label, e.g. `T0.50-s1` or `driven-w0.30-s1`.
    pub label: String,
    /// The scene (reduced units).
    pub scene: Scene,
    /// The TOML table of its (set, temperature) or (set, kick width), shared by the
    /// sweep's seeds; [`PlannedScene::text`] renders it with this scene's seed and name,
    /// only for the scenes that are written out.
    table: Arc<toml::Table>,
    /// SHA-256 (hex, 16) of the reduced parameters: equal for scenes identical in
    /// reduced units.
    pub sim_hash: String,
    /// Nominal `T/T_c` (elastic runs).
    pub t_over_tc: Option<f64>,
}

impl PlannedScene {
    /// The run id of this scene in its set: `<set>-<label>-<sim_hash>`.
    pub fn run_id(&self) -> String {
        format!("{}-{}-{}", self.set, self.label, &self.sim_hash[..12])
    }

    /// Its scene file's TOML text: the table [`PlannedScene::scene`] was read from.
    pub fn text(&self) -> String {
        let mut t = (*self.table).clone();
        set(
            &mut t,
            &["seed"],
            toml::Value::Integer(self.scene.seed as i64),
        );
        if let Some(name) = &self.scene.name {
            set(&mut t, &["name"], toml::Value::String(name.clone()));
        }
        toml::to_string(&t).expect("a TOML table renders as TOML")
    }
}

fn merge(into: &mut toml::Table, from: &toml::Table) {
    for (k, v) in from {
        match (into.get_mut(k), v) {
            (Some(toml::Value::Table(a)), toml::Value::Table(b)) => merge(a, b),
            _ => {
                into.insert(k.clone(), v.clone());
            }
        }
    }
}

fn label_ok(s: &str) -> bool {
    !s.is_empty()
        && s.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_.-".contains(c))
}

impl Pipeline {
    /// Read and validate a pipeline file.
    pub fn parse(path: &Path) -> Result<Pipeline, PipelineError> {
        let text = std::fs::read_to_string(path).map_err(|e| PipelineError::Io {
            path: path.into(),
            source: e,
        })?;
        let raw: PipelineToml = toml::from_str(&text).map_err(|e| PipelineError::Toml {
            path: path.into(),
            message: e.to_string(),
        })?;
        let bad = |key: &str, reason: String| PipelineError::Value {
            path: path.into(),
            key: key.into(),
            reason,
        };
        if !label_ok(&raw.name) {
            return Err(bad(
                "name",
                "letters, digits, `_.-`, starting with a letter".into(),
            ));
        }
        let base_path = path.parent().unwrap_or(Path::new(".")).join(&raw.base);
        let base_text = std::fs::read_to_string(&base_path).map_err(|e| PipelineError::Io {
            path: base_path.clone(),
            source: e,
        })?;
        let mut base: toml::Table =
            toml::from_str(&base_text).map_err(|e| PipelineError::Toml {
                path: base_path.clone(),
                message: e.to_string(),
            })?;
        if let Some(o) = &raw.scene {
            merge(&mut base, o);
        }
        if raw.sets.is_empty() {
            return Err(bad("set", "give at least one [[set]]".into()));
        }
        for (i, s) in raw.sets.iter().enumerate() {
            let k = |f: &str| format!("set[{i}].{f}");
            if !label_ok(&s.label) {
                return Err(bad(
                    &k("label"),
                    format!(
                        "`{}`: letters, digits, `_.-`, starting with a letter",
                        s.label
                    ),
                ));
            }
            if raw.sets[..i].iter().any(|o| o.label == s.label) {
                return Err(bad(&k("label"), format!("`{}` appears twice", s.label)));
            }
            if s.n == 0 {
                return Err(bad(&k("n"), "must be >= 1".into()));
            }
            if !(s.mu.is_finite() && s.mu > 0.0) {
                return Err(bad(&k("mu"), format!("must be > 0, got {}", s.mu)));
            }
            let si = [s.mass, s.gravity, s.diameter];
            if si.iter().any(|v| v.is_some())
                && !si
                    .iter()
                    .all(|v| v.is_some_and(|x| x.is_finite() && x > 0.0))
            {
                return Err(bad(
                    &k("mass"),
                    "give mass, gravity and diameter together, all > 0".into(),
                ));
            }
        }
        for (i, f) in raw.sweep.t_over_tc.iter().enumerate() {
            if !(f.is_finite() && *f > 0.0) {
                return Err(bad(
                    &format!("sweep.t_over_tc[{i}]"),
                    format!("must be > 0, got {f}"),
                ));
            }
        }
        if raw.sweep.seeds.is_empty() {
            return Err(bad("sweep.seeds", "give at least one seed".into()));
        }
        for (i, d) in raw.sweep.driven.iter().enumerate() {
            let k = |f: &str| format!("sweep.driven[{i}].{f}");
            for s in &d.sets {
                if !raw.sets.iter().any(|x| &x.label == s) {
                    return Err(bad(&k("sets"), format!("no [[set]] with label `{s}`")));
                }
            }
            if !(d.restitution > 0.0 && d.restitution <= 1.0) {
                return Err(bad(
                    &k("restitution"),
                    format!("must be in (0, 1], got {}", d.restitution),
                ));
            }
            if d.kick_widths.is_empty()
                || d.kick_widths.iter().any(|w| !(w.is_finite() && *w > 0.0))
            {
                return Err(bad(&k("kick_widths"), "give widths > 0".into()));
            }
        }
        let mut covered: Vec<(&str, f64)> = Vec::new();
        for (i, p) in raw.sweep.production.iter().enumerate() {
            let k = |f: &str| format!("sweep.production[{i}].{f}");
            if !(p.production.is_finite() && p.production > 0.0) {
                return Err(bad(
                    &k("production"),
                    format!("must be > 0, got {}", p.production),
                ));
            }
            if p.sets.is_empty() || p.t_over_tc.is_empty() {
                return Err(bad(&k("sets"), "give sets and t_over_tc".into()));
            }
            for s in &p.sets {
                if !raw.sets.iter().any(|x| &x.label == s) {
                    return Err(bad(&k("sets"), format!("no [[set]] with label `{s}`")));
                }
            }
            for (j, f) in p.t_over_tc.iter().enumerate() {
                if !raw.sweep.t_over_tc.contains(f) {
                    return Err(bad(
                        &format!("sweep.production[{i}].t_over_tc[{j}]"),
                        format!("{f} is not one of sweep.t_over_tc"),
                    ));
                }
                for s in &p.sets {
                    if covered.contains(&(s.as_str(), *f)) {
                        return Err(bad(
                            &k("t_over_tc"),
                            format!("set `{s}` at {f} T_c is given a production twice"),
                        ));
                    }
                    covered.push((s.as_str(), *f));
                }
            }
        }
        if raw.sweep.t_over_tc.is_empty() && raw.sweep.driven.is_empty() {
            return Err(bad("sweep", "no runs: give t_over_tc or driven".into()));
        }
        // A stage's setting error names its CLI flag (`bin-width`); in a pipeline file the
        // key is `table.field` (`bin.width`).
        let setting = |table: &str, e: crate::stages::StageError| match e {
            crate::stages::StageError::Setting { setting, reason } => {
                let flag_table = if table == "compare" { "bin" } else { table };
                let field = setting
                    .strip_prefix(&format!("{flag_table}-"))
                    .unwrap_or(&setting)
                    .replace('-', "_");
                bad(&format!("{table}.{field}"), reason)
            }
            other => bad(table, other.to_string()),
        };
        let mut bin = BinSettings::default();
        let b = &raw.bin;
        bin.width = b.width.unwrap_or(bin.width);
        bin.t_min = b.t_min.or(bin.t_min);
        bin.blocks = b.blocks.unwrap_or(bin.blocks);
        bin.area = b.area.unwrap_or(bin.area);
        bin.check().map_err(|e| setting("bin", e))?;
        let mut fit = FitSettings::default();
        let f = &raw.fit;
        // A list of model names, or an error naming `key` and the bad name.
        let models = |key: &str, ms: &[String]| -> Result<Vec<Model>, PipelineError> {
            ms.iter()
                .map(|m| {
                    m.parse::<Model>()
                        .map_err(|e| bad(key, format!("`{m}`: {e}")))
                })
                .collect()
        };
        if let Some(ms) = &f.models {
            let parsed: Vec<FitModel> = ms
                .iter()
                .map(|m| {
                    m.parse::<FitModel>()
                        .map_err(|e| bad("fit.models", format!("`{m}`: {e}")))
                })
                .collect::<Result<_, _>>()?;
            fit.set_models(&parsed);
        }
        fit.floor_exclusion = f.floor_exclusion.unwrap_or(fit.floor_exclusion);
        fit.ordered_nu = f.ordered_nu.unwrap_or(fit.ordered_nu);
        fit.interface_exclusion = f.interface_exclusion.unwrap_or(fit.interface_exclusion);
        fit.min_count = f.min_count.unwrap_or(fit.min_count);
        fit.field_smooth = f.field_smooth.unwrap_or(fit.field_smooth);
        fit.options = FitOptions {
            max_iters: f.max_iters.unwrap_or(fit.options.max_iters),
            ..fit.options
        };
        fit.check().map_err(|e| setting("fit", e))?;
        let compare = match &raw.compare {
            None => None,
            Some(c) => {
                let models = match &c.models {
                    None => fit.models.clone(),
                    Some(ms) => models("compare.models", ms)?,
                };
                let cmp = Compare {
                    bin: BinSettings {
                        width: c.width.unwrap_or(COMPARE_WIDTH),
                        area: true,
                        ..bin.clone()
                    },
                    fit: FitSettings {
                        floor_exclusion: fit.floor_exclusion,
                        min_count: fit.min_count,
                        options: fit.options,
                        ..FitSettings::bed(models)
                    },
                };
                cmp.bin.check().map_err(|e| setting("compare", e))?;
                cmp.fit.check().map_err(|e| setting("compare", e))?;
                Some(cmp)
            }
        };
        let mut frozen = FrozenSettings::default();
        let z = &raw.frozen;
        frozen.window = z.window.unwrap_or(frozen.window);
        frozen.threshold = z.threshold.unwrap_or(frozen.threshold);
        frozen.nu_th = z.nu_th.unwrap_or(frozen.nu_th);
        frozen.smooth = z.smooth.unwrap_or(frozen.smooth);
        frozen.check().map_err(|e| setting("frozen", e))?;
        if let Some(m) = &z.model {
            frozen.model = models("frozen.model", std::slice::from_ref(m))?[0];
        }
        if !fit.models.contains(&frozen.model) {
            let (key, names) = if z.model.is_some() {
                ("frozen.model", "is not among `fit.models`")
            } else {
                (
                    "fit.models",
                    "leaves out `luding`, the default `frozen.model`",
                )
            };
            return Err(bad(
                key,
                format!(
                    "{names}: `frozen` and `regress` use the fits of model `{}`",
                    frozen.model.name()
                ),
            ));
        }
        let p = Pipeline {
            path: path.into(),
            name: raw.name,
            description: raw.description,
            base,
            sets: raw.sets,
            sweep: raw.sweep,
            bin,
            fit,
            compare,
            frozen,
        };
        // Expand once, with the first seed, so that scene errors surface here, naming the
        // key: seeds change nothing but the seed and the name.
        p.expand(&p.sweep.seeds[..1])?;
        Ok(p)
    }

    /// The scenes of the sweep, in a stable order (set, then elastic temperatures ×
    /// seeds, then driven runs).
    pub fn scenes(&self) -> Result<Vec<PlannedScene>, PipelineError> {
        self.expand(&self.sweep.seeds)
    }

    /// The scenes for `seeds`. Each (set, temperature) or (set, kick width) is one scene
    /// table, read once; its seeds differ only in `seed` and `name`, so each is that scene
    /// with the two set (what reading each seed's table would give, tested), which keeps
    /// planning a sweep of 100 000 seeds to its hashing.
    fn expand(&self, seeds: &[u64]) -> Result<Vec<PlannedScene>, PipelineError> {
        let mut out = Vec::new();
        let eos = Eos::with_model(Model::Luding);
        for s in &self.sets {
            let tc = Critical::new(&eos, s.mu, NU_TH_DEFAULT)
                .map_err(|e| self.bad(&format!("set `{}`.mu", s.label), e.to_string()))?
                .tc_reduced;
            for &f in &self.sweep.t_over_tc {
                let mut t = self.base_for(s, seeds[0]);
                set(
                    &mut t,
                    &["initial", "temperature"],
                    toml::Value::Float(f * tc),
                );
                if let Some(toml::Value::Table(th)) = t.get_mut("thermostat") {
                    th.insert("temperature".into(), toml::Value::Float(f * tc));
                }
                t.remove("driving");
                if let Some(p) = self.production_for(&s.label, f) {
                    set(&mut t, &["run", "production"], toml::Value::Float(p));
                }
                let template = Template::new(t);
                for &seed in seeds {
                    let label = format!("T{f:.2}-s{seed}");
                    out.push(self.planned(s, &label, &template, seed, Some(f))?);
                }
            }
            for d in self
                .sweep
                .driven
                .iter()
                .filter(|d| d.sets.contains(&s.label))
            {
                for &w in &d.kick_widths {
                    let mut t = self.base_for(s, seeds[0]);
                    t.remove("thermostat");
                    set(
                        &mut t,
                        &["particles", "restitution"],
                        toml::Value::Float(d.restitution),
                    );
                    set(&mut t, &["particles", "tc"], toml::Value::Float(d.tc));
                    set(
                        &mut t,
                        &["boundary", "floor_restitution"],
                        toml::Value::Float(d.restitution),
                    );
                    if d.walls {
                        set(
                            &mut t,
                            &["boundary", "sides"],
                            toml::Value::String("walls".into()),
                        );
                        set(
                            &mut t,
                            &["boundary", "wall_restitution"],
                            toml::Value::Float(d.restitution),
                        );
                    }
                    set(
                        &mut t,
                        &["driving", "kick_interval"],
                        toml::Value::Float(d.kick_interval),
                    );
                    set(&mut t, &["driving", "kick_width"], toml::Value::Float(w));
                    let template = Template::new(t);
                    for &seed in seeds {
                        let label = format!("e{}-w{w:.3}-s{seed}", d.restitution);
                        let mut ps = self.planned(s, &label, &template, seed, None)?;
                        ps.set = format!("{}-driven", s.label);
                        out.push(ps);
                    }
                }
            }
        }
        Ok(out)
    }

    /// The catalog labels of the pipeline's runs: every set, plus `<set>-driven` for sets
    /// with driven runs.
    pub fn labels(&self) -> Vec<String> {
        let mut v: Vec<String> = self.sets.iter().map(|s| s.label.clone()).collect();
        for d in &self.sweep.driven {
            for s in &d.sets {
                let l = format!("{s}-driven");
                if !v.contains(&l) {
                    v.push(l);
                }
            }
        }
        v
    }

    /// The production time `[[sweep.production]]` gives set `label` at `f T_c`, if any.
    fn production_for(&self, label: &str, f: f64) -> Option<f64> {
        self.sweep
            .production
            .iter()
            .find(|p| p.t_over_tc.contains(&f) && p.sets.iter().any(|s| s == label))
            .map(|p| p.production)
    }

    /// The base scene for set `s` and `seed`: its `N`, `mu` (the width follows) and seed.
    fn base_for(&self, s: &SetSpec, seed: u64) -> toml::Table {
        let mut t = self.base.clone();
        if let Some(toml::Value::Table(sys)) = t.get_mut("system") {
            sys.remove("width");
        }
        set(&mut t, &["system", "n"], toml::Value::Integer(s.n as i64));
        set(&mut t, &["system", "mu"], toml::Value::Float(s.mu));
        set(&mut t, &["seed"], toml::Value::Integer(seed as i64));
        t
    }

    fn bad(&self, key: &str, reason: String) -> PipelineError {
        PipelineError::Value {
            path: self.path.clone(),
            key: key.into(),
            reason,
        }
    }

    fn planned(
        &self,
        s: &SetSpec,
        label: &str,
        template: &Template,
        seed: u64,
        f: Option<f64>,
    ) -> Result<PlannedScene, PipelineError> {
        let mut scene = match &template.scene {
            Ok(scene) => scene.clone(),
            Err(e) => return Err(self.bad("scene", e.clone())),
        };
        scene.seed = seed;
        scene.name = Some(format!("{}-{}-{label}", self.name, s.label));
        let params = scene.to_params().map_err(|e| {
            self.bad(
                &format!("scene of set `{}` ({label})", s.label),
                e.to_string(),
            )
        })?;
        let json = serde_json::to_string(&params).map_err(|e| self.bad("scene", e.to_string()))?;
        let mut h = Sha256::new();
        h.update(json.as_bytes());
        let hex: String = h
            .finalize()
            .iter()
            .take(8)
            .map(|b| format!("{b:02x}"))
            .collect();
        Ok(PlannedScene {
            set: s.label.clone(),
            base_set: s.label.clone(),
            label: label.into(),
            scene,
            table: template.table.clone(),
            sim_hash: hex,
            t_over_tc: f,
        })
    }
}

/// One scene table of a sweep, shared by its seeds, and the scene read from it.
struct Template {
    table: Arc<toml::Table>,
    scene: Result<Scene, String>,
}

impl Template {
    fn new(t: toml::Table) -> Template {
        // Read from the table itself: the deserializer and checks of a scene file's text,
        // without formatting and lexing it.
        let scene = toml::Value::Table(t.clone())
            .try_into::<Scene>()
            .map_err(|e| e.to_string());
        Template {
            table: Arc::new(t),
            scene,
        }
    }
}

fn set(t: &mut toml::Table, path: &[&str], v: toml::Value) {
    let (last, dirs) = path.split_last().expect("non-empty path");
    let mut cur = t;
    for d in dirs {
        let e = cur
            .entry(d.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if !e.is_table() {
            *e = toml::Value::Table(toml::Table::new());
        }
        cur = e.as_table_mut().expect("a table");
    }
    cur.insert(last.to_string(), v);
}
