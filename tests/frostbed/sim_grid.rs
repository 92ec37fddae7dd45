//! The cell grid grows when a driven bed heats far above the temperature it was sized
//! for (`frostbed::sim::SKY_LIMIT`): the sky empties, the physics' self-checks hold, and
//! the run stays exactly repeatable — resumed from a checkpoint before or after the
//! growth, sampled more sparsely, or run in pieces.

use frostbed::sim::{Engine, Observer, Recorder, SinkError, Summary, SKY_LIMIT};

use crate::sim::{run_recorded, scene};
use crate::sim_determinism::{
    assert_resume_identical, assert_sparse_matches_dense, digest, run_in_pieces,
};

/// 200 disks, `mu = 5`, kicked hard: T rises from 1 to ~100 `m g D` within a few time
/// units, far above the grid's design (1.5 mu + 8 T + 4 = 19.5 D).
fn hot(sample_interval: f64) -> String {
    format!(
        "seed = 11\n[system]\nn = 200\nmu = 5\n[boundary]\nsides = \"walls\"\n\
         [particles]\nrestitution = 0.9\ntc = 1e-4\n[initial]\ntemperature = 1.0\n\
         [driving]\nkick_interval = 0.1\nkick_width = 1.0\n\
         [run]\nproduction = 20\nsample_interval = {sample_interval}\ncheckpoint_interval = 5\n"
    )
}

/// Grid rows, sky and regrids at every sample.
#[derive(Default)]
struct Watch {
    at: Vec<(f64, u32, usize, u64)>,
}

impl Observer for Watch {
    fn summary(&mut self, _: &Summary) -> Result<(), SinkError> {
        Ok(())
    }
    fn checkpoint(&mut self, e: &Engine) -> Result<(), SinkError> {
        let (rows, sky) = e.grid_rows_and_sky();
        self.at.push((e.time(), rows, sky, e.counters().regrids));
        Ok(())
    }
}

#[test]
fn a_hot_driven_bed_grows_its_grid_and_stays_repeatable() {
    let sc = scene(&hot(0.5));
    let rows0 = Engine::new(&sc).unwrap().grid_rows_and_sky().0;
    let mut e = Engine::new(&sc).unwrap();
    let mut w = Watch::default();
    e.run(&mut w).unwrap();
    // Grown before the first checkpoint, and again later (the bed keeps heating).
    let (rows, sky) = e.grid_rows_and_sky();
    assert!(e.counters().regrids >= 2, "{:?}", e.counters());
    assert!(
        rows > 2 * rows0 && sky <= SKY_LIMIT,
        "{rows0} -> {rows}, sky {sky}"
    );
    let (first_t, first_rows, _, first_n) = w.at[0];
    assert!(
        (first_t - 5.0).abs() < 1e-12
            && first_rows > rows0
            && first_n >= 1
            && first_n < e.counters().regrids,
        "{:?}",
        w.at
    );
    // Every event leaves its disks filed in the cell that holds them, without overlap.
    let (_, watched) = crate::sim::watch(&sc);
    assert_eq!(watched.counters(), e.counters());
    // Resumed from a checkpoint after the first growth (it records the rows) that the
    // second growth follows, and from one before any growth: bit for bit.
    let mut at5 = Engine::new(&sc).unwrap();
    at5.run_until(5.0, &mut Recorder::default()).unwrap();
    assert!(at5.checkpoint().unwrap().grid_rows.is_some());
    assert_resume_identical(&sc, 5.0);
    let early = scene(&hot(0.5).replace("checkpoint_interval = 5", "checkpoint_interval = 0.5"));
    let mut at_half = Engine::new(&early).unwrap();
    at_half.run_until(0.5, &mut Recorder::default()).unwrap();
    assert!(at_half.checkpoint().unwrap().grid_rows.is_none());
    at_half.run(&mut Recorder::default()).unwrap();
    assert!(at_half.counters().regrids >= 1);
    assert_resume_identical(&early, 0.5);
    // Sampling ten times more sparsely, or running in pieces, does not move the growth.
    let (_, dense) = run_recorded(&sc);
    let (_, sparse) = run_recorded(&scene(&hot(5.0)));
    assert_sparse_matches_dense(&sparse, &dense);
    let rec = run_in_pieces(&sc);
    assert_eq!(
        digest(&dense.snapshots, &dense.summaries),
        digest(&rec.snapshots, &rec.summaries)
    );
}

/// A checkpoint whose grid rows the run could not have (fewer than its parameters give,
/// or beyond the cap of `GRID_CELLS_PER_DISK` cells a disk) is refused.
#[test]
fn a_checkpoint_with_impossible_grid_rows_is_refused() {
    let sc = scene(&hot(0.5));
    let mut e = Engine::new(&sc).unwrap();
    e.run_until(5.0, &mut Recorder::default()).unwrap();
    let cp = e.checkpoint().unwrap();
    let rows = cp.grid_rows.expect("grown by t = 5");
    assert!(Engine::from_checkpoint(cp.clone()).is_ok());
    let cap = frostbed::sim::GRID_CELLS_PER_DISK * 200;
    for bad in [1, 20, u32::try_from(cap).unwrap() + 1, u32::MAX] {
        let mut c = cp.clone();
        c.grid_rows = Some(bad);
        let err = Engine::from_checkpoint(c).unwrap_err().to_string();
        assert!(err.contains("grid_rows"), "{bad} (grown: {rows}): {err}");
    }
}
