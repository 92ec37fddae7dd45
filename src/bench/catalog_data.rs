//! The generated data of [`super::catalog`]: its pipeline, its runs (written through the
//! store's API) and the CSV runs it appends.

use std::path::Path;

use super::{io, Result, XorShift};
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
pub(super) fn write_pipeline(path: &Path, scene: &Path, runs: usize) -> Result<()> {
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
pub(super) fn fill(store: &Store, pipeline: &Path) -> Result<usize> {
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
