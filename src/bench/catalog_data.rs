//! The stores of [`super::catalog`]: its generated pipeline and runs (written through the
//! store's API), a store made from them or kept by an earlier run, and the CSV runs it
//! appends.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use super::catalog::{CatalogOptions, Figures};
use super::{io, BenchError, Result, XorShift};
use crate::pipeline::Pipeline;
use crate::store::{RunEntry, Scales, SourceKind, Store, WriterOptions};

/// Disks per generated run.
pub(super) const N: usize = 100;
/// Snapshots per generated run.
pub(super) const SNAPSHOTS: usize = 5;
/// Bed width of the generated runs, D (mu = 4).
pub(super) const WIDTH: f64 = 25.0;

/// Distinct, reproducible content per seed.
fn rng(seed: u64) -> XorShift {
    XorShift(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
}

/// One snapshot of `N` disks: `(x, z, vx, vz)` columns.
type Columns = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

fn snapshot(rng: &mut XorShift) -> Columns {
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
fn write_pipeline(path: &Path, scene: &Path, runs: usize) -> Result<()> {
    let scene = scene.canonicalize().map_err(io("--scene", scene))?;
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
    std::fs::write(path, text).map_err(io("writing", path))
}

/// Fill `store` with one small complete run per scene of `pipeline`.
fn fill(store: &Store, pipeline: &Path) -> Result<usize> {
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
        let mut rng = rng(k as u64 + 1);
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
pub(super) fn write_csv(path: &Path, seed: u64) -> Result<()> {
    let mut rng = rng(seed);
    let mut s = String::from("t,id,x,z,vx,vz\n");
    for j in 0..SNAPSHOTS {
        let (x, z, vx, vz) = snapshot(&mut rng);
        for i in 0..N {
            s.push_str(&format!("{j},{i},{},{},{},{}\n", x[i], z[i], vx[i], vz[i]));
        }
    }
    std::fs::write(path, s).map_err(io("writing", path))
}

/// A store of one size, made and compacted.
pub(super) struct Sized {
    pub(super) root: PathBuf,
    pub(super) pipeline: String,
    pub(super) figures: Figures,
}

pub(super) fn make(a: &CatalogOptions, dir: &Path, size: usize) -> Result<Sized> {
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
    crate::store::atomic::set_durable(false);
    let runs = fill(&store, &pipeline);
    crate::store::atomic::set_durable(true);
    let runs = runs?;
    let status = Command::new("sync")
        .status()
        .map_err(|source| BenchError::Start {
            command: "`sync`".into(),
            source,
        })?;
    if !status.success() {
        return Err(BenchError::ChildFailed {
            command: "`sync`".into(),
            stderr: None,
        });
    }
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

fn refuse_reuse(reason: String) -> BenchError {
    BenchError::Setting {
        setting: "--reuse",
        reason,
    }
}

/// A store of `size` runs kept by an earlier run, checked to hold every run of its
/// pipeline (and no more than the appends of earlier timings besides), then compacted.
fn reuse(root: PathBuf, pipeline: PathBuf, size: usize) -> Result<Sized> {
    if !(root.is_dir() && pipeline.is_file()) {
        return Err(refuse_reuse(format!(
            "no kept store of {size} runs ({} and {} are made by a run with --dir and without --reuse)",
            root.display(),
            pipeline.display()
        )));
    }
    let store = Store::open(&root)?;
    let have: std::collections::BTreeSet<String> =
        store.runs()?.into_iter().map(|e| e.run).collect();
    let scenes = Pipeline::parse(&pipeline)?.scenes()?;
    let missing = scenes
        .iter()
        .filter(|s| !have.contains(&s.run_id()))
        .count();
    if !(scenes.len() == size && missing == 0) {
        return Err(refuse_reuse(format!(
            "{} lacks {missing} of the {} runs of {}",
            root.display(),
            scenes.len(),
            pipeline.display()
        )));
    }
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
