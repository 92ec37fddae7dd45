//! `frostbed bench catalog`: how the store's bookkeeping grows with the number of runs.
//!
//! For each size in `--runs` (default 100 and 10 000), a fresh store is filled in this
//! process with that many small complete runs (100 disks, 5 snapshots, distinct content,
//! written through the store's own API: `begin_run`, the snapshot writer, `complete_run`),
//! whose ids are the scenes of a generated pipeline (one set, one temperature, one seed
//! per run). They are written without fsync ([`frostbed::store::atomic::set_durable`]),
//! then `sync` flushes them once. Then, each as a new `frostbed` process, as a user would
//! run it (with every fsync):
//!
//! - `append` of a small run (100 disks, 5 snapshots of CSV, distinct content), `--appends`
//!   times: median and slowest;
//! - `runs` (the catalog listing);
//! - `query` counting the rows of every run (`SELECT run, count(*) … GROUP BY run`);
//! - `run PIPELINE --dry-run`, whose pipeline names every run of the store.
//!
//! and, in this process, one compaction of the catalog (the cost that writers share once
//! per [`frostbed::store::compact::COMPACT_AT`]/2 entries or more). Each figure is the time
//! per operation; the last column is its ratio between the largest and the smallest size.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use anyhow::{ensure, Context};
use clap::Args;
use frostbed::pipeline::Pipeline;
use frostbed::store::{RunEntry, Scales, SourceKind, Store, WriterOptions};

/// Benchmark the catalog's growth.
#[derive(Debug, Args)]
pub struct BenchCatalogArgs {
    /// Store sizes, in runs (comma-separated).
    #[arg(long, value_delimiter = ',', default_values_t = [100usize, 10_000])]
    pub runs: Vec<usize>,
    /// Timed appends at each size.
    #[arg(long, default_value_t = 10, value_parser = super::args::at_least_one())]
    pub appends: usize,
    /// Repeats of `runs`, the query and `run --dry-run` at each size (the median is shown).
    #[arg(long, default_value_t = 3, value_parser = super::args::at_least_one())]
    pub repeats: usize,
    /// Base scene of the generated pipeline.
    #[arg(long, default_value = "data/scenes/elastic-mu40.toml")]
    pub scene: PathBuf,
    /// Keep the stores in this directory [default: a temporary directory, removed].
    #[arg(long, value_name = "DIR")]
    pub dir: Option<PathBuf>,
    /// Time again the stores a previous `--dir DIR` run kept, instead of making them (a
    /// store of 100 000 runs takes most of an hour to make here). A store is reused only
    /// when it holds every run of its pipeline.
    #[arg(long, requires = "dir")]
    pub reuse: bool,
}

/// Disks per generated run.
const N: usize = 100;
/// Snapshots per generated run.
const SNAPSHOTS: usize = 5;
/// Bed width of the generated runs, D (mu = 4).
const WIDTH: f64 = 25.0;

/// xorshift64: distinct, reproducible content per run.
struct Rng(u64);
impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One snapshot of `N` disks: `(x, z, vx, vz)` columns.
type Columns = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

fn snapshot(rng: &mut Rng) -> Columns {
    let mut c: Columns = Default::default();
    for i in 0..N {
        c.0.push(rng.unit() * WIDTH);
        c.1.push(0.5 + (i / 25) as f64 + 0.4 * rng.unit());
        c.2.push(rng.unit() - 0.5);
        c.3.push(rng.unit() - 0.5);
    }
    c
}

/// The generated pipeline: one set of `N` disks, one temperature, seeds `1..=runs`.
fn write_pipeline(path: &Path, scene: &Path, runs: usize) -> anyhow::Result<()> {
    let scene = scene
        .canonicalize()
        .with_context(|| format!("--scene {}", scene.display()))?;
    let seeds: Vec<String> = (1..=runs).map(|s| s.to_string()).collect();
    let text = format!(
        "name = \"bench-catalog\"\n\
         description = \"frostbed bench catalog: one run per seed\"\n\
         base = {base:?}\n\n\
         [[set]]\nlabel = \"bench\"\nn = {N}\nmu = {mu}\n\n\
         [sweep]\nt_over_tc = [0.5]\nseeds = [{seeds}]\n",
        base = scene.display().to_string(),
        mu = N as f64 / WIDTH,
        seeds = seeds.join(", "),
    );
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// Fill `store` with one small complete run per scene of `pipeline`.
fn fill(store: &Store, pipeline: &Path) -> anyhow::Result<usize> {
    let p = Pipeline::parse(pipeline)?;
    let scenes = p.scenes()?;
    let ids: Vec<i64> = (0..N as i64).collect();
    for (k, s) in scenes.iter().enumerate() {
        let run = s.run_id();
        let mut e = RunEntry::new(
            &run,
            SourceKind::Simulated,
            "frostbed bench catalog",
            "frostbed-simulate",
            N as u64,
            WIDTH,
            "periodic",
            Scales::default(),
        );
        e.param_set = Some(s.set.clone());
        let lock = store.begin_run(&e)?;
        let mut w = store.snapshot_writer(&run, false, None, WriterOptions::default())?;
        let mut rng = Rng::new(k as u64 + 1);
        for j in 0..SNAPSHOTS {
            let (x, z, vx, vz) = snapshot(&mut rng);
            w.push_snapshot(j as f64, &ids, &x, &z, &vx, &vz, None)?;
        }
        w.finish()?;
        store.complete_run(&run)?;
        drop(lock);
    }
    Ok(scenes.len())
}

/// A small CSV run for `append` (content distinct by `seed`).
fn write_csv(path: &Path, seed: u64) -> anyhow::Result<()> {
    let mut rng = Rng::new(seed);
    let mut s = String::from("t,id,x,z,vx,vz\n");
    for j in 0..SNAPSHOTS {
        let (x, z, vx, vz) = snapshot(&mut rng);
        for i in 0..N {
            s.push_str(&format!("{j},{i},{},{},{},{}\n", x[i], z[i], vx[i], vz[i]));
        }
    }
    std::fs::write(path, s).with_context(|| format!("writing {}", path.display()))
}

/// Wall time of one `frostbed ARGS --store STORE` (which must succeed), s.
fn timed(exe: &Path, args: &[&str], store: &Path) -> anyhow::Result<f64> {
    let t0 = Instant::now();
    let o = Command::new(exe)
        .args(args)
        .arg("--store")
        .arg(store)
        .env_remove("FROSTBED_STORE")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()?;
    let s = t0.elapsed().as_secs_f64();
    ensure!(
        o.status.success(),
        "frostbed {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&o.stderr)
    );
    Ok(s)
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// One figure of a size.
type Figure = &'static dyn Fn(&Figures) -> f64;

/// The figures at one size, s per operation.
#[derive(Default)]
struct Figures {
    runs: usize,
    fill_s: f64,
    appends: Vec<f64>,
    list: Vec<f64>,
    query: Vec<f64>,
    dry_run: Vec<f64>,
    compact: f64,
    /// Appends made into this store by earlier timings (`--reuse`): this one's CSV runs
    /// are numbered after them, so that their content is new.
    first_append: usize,
}

/// A store of one size, made and compacted.
struct Sized {
    root: PathBuf,
    pipeline: String,
    figures: Figures,
}

fn make(a: &BenchCatalogArgs, dir: &Path, size: usize) -> anyhow::Result<Sized> {
    let root = dir.join(format!("store-{size}"));
    let pipeline = dir.join(format!("pipeline-{size}.toml"));
    if a.reuse {
        return reuse(root, pipeline, size);
    }
    let _ = std::fs::remove_dir_all(&root);
    write_pipeline(&pipeline, &a.scene, size)?;
    let store = Store::open(&root)?;
    let t0 = Instant::now();
    // Made without fsync (a throw-away store), then flushed to disk once, so the timed
    // commands do not share the disk with its write-back.
    frostbed::store::atomic::set_durable(false);
    let runs = fill(&store, &pipeline);
    frostbed::store::atomic::set_durable(true);
    let runs = runs?;
    let status = Command::new("sync").status().context("running `sync`")?;
    ensure!(status.success(), "`sync` failed");
    let fill_s = t0.elapsed().as_secs_f64();
    // Every size starts from a compacted catalog, so no timed command compacts.
    store.compact()?;
    Ok(Sized {
        root,
        pipeline: pipeline.to_string_lossy().into_owned(),
        figures: Figures {
            runs,
            fill_s,
            ..Figures::default()
        },
    })
}

/// A store of `size` runs kept by an earlier run, checked to hold every run of its
/// pipeline (and no more than the appends of earlier timings besides), then compacted.
fn reuse(root: PathBuf, pipeline: PathBuf, size: usize) -> anyhow::Result<Sized> {
    ensure!(
        root.is_dir() && pipeline.is_file(),
        "--reuse: no kept store of {size} runs ({} and {} are made by a run with --dir and without --reuse)",
        root.display(),
        pipeline.display()
    );
    let store = Store::open(&root)?;
    let have: std::collections::BTreeSet<String> =
        store.runs()?.into_iter().map(|e| e.run).collect();
    let scenes = Pipeline::parse(&pipeline)?.scenes()?;
    let missing = scenes
        .iter()
        .filter(|s| !have.contains(&s.run_id()))
        .count();
    ensure!(
        scenes.len() == size && missing == 0,
        "--reuse: {} lacks {missing} of the {} runs of {}",
        root.display(),
        scenes.len(),
        pipeline.display()
    );
    store.compact()?;
    Ok(Sized {
        root,
        pipeline: pipeline.to_string_lossy().into_owned(),
        figures: Figures {
            runs: size,
            fill_s: f64::NAN,
            first_append: have.len() - size,
            ..Figures::default()
        },
    })
}

/// Time every operation, the sizes taking turns at each repetition (so that they share
/// the machine's load alike), then one compaction of each.
fn measure(a: &BenchCatalogArgs, dir: &Path, sizes: &mut [Sized]) -> anyhow::Result<()> {
    let exe = std::env::current_exe()?;
    let sql = "SELECT run, count(*) AS n FROM snapshots GROUP BY run";
    for _ in 0..a.repeats {
        for s in sizes.iter_mut() {
            let f = &mut s.figures;
            f.list.push(timed(&exe, &["runs"], &s.root)?);
            f.query
                .push(timed(&exe, &["query", sql, "--format", "csv"], &s.root)?);
            f.dry_run
                .push(timed(&exe, &["run", &s.pipeline, "--dry-run"], &s.root)?);
        }
    }
    let w = format!("{WIDTH}");
    // Distinct content in every store, also after the appends of earlier timings.
    let after = sizes
        .iter()
        .map(|s| s.figures.first_append)
        .max()
        .unwrap_or(0);
    for k in 0..a.appends {
        let f = dir.join(format!("append-{}.csv", after + k));
        write_csv(&f, 1_000_000 + (after + k) as u64)?;
        let f = f.to_string_lossy().into_owned();
        for s in sizes.iter_mut() {
            let t = timed(&exe, &["append", &f, "--width", &w], &s.root)?;
            s.figures.appends.push(t);
        }
    }
    for s in sizes.iter_mut() {
        let store = Store::open(&s.root)?;
        let t0 = Instant::now();
        let c = store.compact()?;
        s.figures.compact = t0.elapsed().as_secs_f64();
        ensure!(
            c.is_some_and(|c| c.folded == a.appends),
            "the compaction after the appends folded {:?} entries, expected {}",
            c.map(|c| c.folded),
            a.appends
        );
    }
    Ok(())
}

/// Run `bench catalog`.
pub fn run(a: BenchCatalogArgs) -> anyhow::Result<()> {
    ensure!(!a.runs.is_empty(), "--runs: give at least one size");
    let (dir, keep) = match &a.dir {
        Some(d) => (d.clone(), true),
        None => (
            std::env::temp_dir().join(format!("frostbed-bench-catalog-{}", std::process::id())),
            false,
        ),
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    println!(
        "frostbed bench catalog: runs of {N} disks x {SNAPSHOTS} snapshots; each timed command a new process, the sizes taking turns"
    );
    let mut sizes = Vec::new();
    for &size in &a.runs {
        let s = make(&a, &dir, size)?;
        if a.reuse {
            println!(
                "--- {} runs (kept from an earlier run, with {} appended runs)",
                s.figures.runs, s.figures.first_append
            );
        } else {
            println!(
                "--- {} runs (made in-process in {:.1} s)",
                s.figures.runs, s.figures.fill_s
            );
        }
        sizes.push(s);
    }
    measure(&a, &dir, &mut sizes)?;
    if !keep {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let all: Vec<&Figures> = sizes.iter().map(|s| &s.figures).collect();
    let (first, last) = (all[0], all[all.len() - 1]);
    let mut head = format!("{:<44}", "operation (time per operation)");
    for f in &all {
        head.push_str(&format!("{:>14}", format!("{} runs", f.runs)));
    }
    head.push_str(&format!("{:>9}", "ratio"));
    println!("{head}");
    let rows: [(&str, Figure); 7] = [
        ("append, one small run (median)", &|f| median(&f.appends)),
        ("append, one small run (slowest)", &|f| {
            f.appends.iter().copied().fold(0.0, f64::max)
        }),
        ("runs (median)", &|f| median(&f.list)),
        ("query: rows of every run (median)", &|f| median(&f.query)),
        ("run --dry-run, naming every run (median)", &|f| {
            median(&f.dry_run)
        }),
        ("compaction of the catalog (in-process)", &|f| f.compact),
        ("making one run (in-process)", &|f| f.fill_s / f.runs as f64),
    ];
    for (name, get) in rows {
        let mut line = format!("{name:<44}");
        for f in &all {
            line.push_str(&format!("{:>14}", format_secs(get(f))));
        }
        let ratio = get(last) / get(first);
        if ratio.is_finite() {
            line.push_str(&format!("{ratio:>8.2}x"));
        } else {
            line.push_str(&format!("{:>9}", "-"));
        }
        println!("{line}");
    }
    Ok(())
}

/// `12.3 ms` or `1.23 s`.
fn format_secs(s: f64) -> String {
    if !s.is_finite() {
        "-".into()
    } else if s < 1.0 {
        format!("{:.1} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}
