//! Determinism of the EDMD engine (`frostbed::sim`): a run resumed from a checkpoint, a
//! run cut into pieces and a run sampled more sparsely all give the uninterrupted run's
//! trajectory bit for bit; the same seed gives the same output, another seed does not.

use frostbed::sim::{
    Checkpoint, Engine, Observer, OwnedSnapshot, Recorder, Scene, SinkError, Summary,
};

use crate::sim::{run_recorded, scene};

/// FNV-1a over the bits of every sampled number.
pub(crate) fn digest(snaps: &[OwnedSnapshot], sums: &[Summary]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |v: u64| {
        for b in v.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for s in snaps {
        eat(s.t.to_bits());
        for v in s.x.iter().chain(&s.z).chain(&s.vx).chain(&s.vz) {
            eat(v.to_bits());
        }
        if let Some(w) = &s.omega {
            w.iter().for_each(|v| eat(v.to_bits()));
        }
    }
    for s in sums {
        eat(s.collisions);
        eat(s.kinetic_energy.to_bits());
        eat(s.potential_energy.to_bits());
    }
    h
}

/// Saves the checkpoint taken at time `at` as JSON.
struct SaveAt {
    at: f64,
    json: Option<String>,
    rec: Recorder,
}

impl Observer for SaveAt {
    fn snapshot(&mut self, s: &frostbed::sim::Snapshot<'_>) -> Result<(), SinkError> {
        self.rec.snapshot(s)
    }
    fn summary(&mut self, s: &Summary) -> Result<(), SinkError> {
        self.rec.summary(s)
    }
    fn checkpoint(&mut self, e: &Engine) -> Result<(), SinkError> {
        if (e.time() - self.at).abs() < 1e-9 {
            let cp = e.checkpoint()?;
            self.json = Some(serde_json::to_string(&cp)?);
        }
        Ok(())
    }
}

pub(crate) fn assert_resume_identical(sc: &Scene, at: f64) {
    let mut a = Engine::new(sc).unwrap();
    let mut save = SaveAt {
        at,
        json: None,
        rec: Recorder::default(),
    };
    a.run(&mut save).unwrap();
    let json = save.json.expect("a checkpoint was taken");
    let cp: Checkpoint = serde_json::from_str(&json).unwrap();
    let mut b = Engine::from_checkpoint(cp).unwrap();
    let mut rec = Recorder::default();
    b.run(&mut rec).unwrap();
    let after: Vec<&OwnedSnapshot> = save.rec.snapshots.iter().filter(|s| s.t > at).collect();
    assert!(after.len() > 3);
    assert_eq!(after.len(), rec.snapshots.len());
    for (x, y) in after.iter().zip(&rec.snapshots) {
        assert_eq!(x.t.to_bits(), y.t.to_bits());
        for (u, v) in [(&x.x, &y.x), (&x.z, &y.z), (&x.vx, &y.vx), (&x.vz, &y.vz)] {
            assert!(u
                .iter()
                .zip(v.iter())
                .all(|(p, q)| p.to_bits() == q.to_bits()));
        }
        assert_eq!(x.omega.is_some(), y.omega.is_some());
        if let (Some(u), Some(v)) = (&x.omega, &y.omega) {
            assert!(u
                .iter()
                .zip(v.iter())
                .all(|(p, q)| p.to_bits() == q.to_bits()));
        }
    }
    let sa: Vec<&Summary> = save.rec.summaries.iter().filter(|s| s.t > at).collect();
    assert_eq!(sa.len(), rec.summaries.len());
    for (x, y) in sa.iter().zip(&rec.summaries) {
        assert_eq!(x.collisions, y.collisions);
        assert_eq!(x.events, y.events);
        assert_eq!(x.kinetic_energy.to_bits(), y.kinetic_energy.to_bits());
    }
    assert_eq!(a.counters(), b.counters());
}

#[test]
fn resumed_run_is_bitwise_identical_driven_rough() {
    let sc = scene(
        r#"
seed = 8
[system]
n = 300
mu = 10
[particles]
restitution = 0.9
tc = 1e-4
tangential_restitution = 0.5
[initial]
temperature = 2.0
[driving]
kick_interval = 0.2
kick_width = 0.5
[run]
equilibration = 5
production = 20
sample_interval = 0.5
checkpoint_interval = 4
"#,
    );
    assert_resume_identical(&sc, 12.0);
}

#[test]
fn resumed_run_is_bitwise_identical_thermostat_during_equilibration() {
    let sc = scene(
        r#"
seed = 9
[system]
n = 400
mu = 20
[initial]
placement = "random"
[thermostat]
temperature = 2.0
interval = 1.5
[run]
equilibration = 10
production = 10
sample_interval = 0.5
checkpoint_interval = 3
[record]
equilibration = true
"#,
    );
    assert_resume_identical(&sc, 6.0);
}

#[test]
fn same_seed_same_output_and_sampling_does_not_perturb() {
    let text = |seed: u64, dt: f64| {
        format!(
            "seed = {seed}\n[system]\nn = 300\nmu = 15\n[initial]\ntemperature = 2.0\n\
             [driving]\nkick_interval = 0.3\nkick_width = 0.4\n[particles]\nrestitution = 0.95\ntc = 1e-4\n\
             [run]\nproduction = 20\nsample_interval = {dt}\ncheckpoint_interval = 100\n"
        )
    };
    let (_, a) = run_recorded(&scene(&text(1, 0.25)));
    let (_, b) = run_recorded(&scene(&text(1, 0.25)));
    let (_, c) = run_recorded(&scene(&text(2, 0.25)));
    let (_, d) = run_recorded(&scene(&text(1, 2.5)));
    let da = digest(&a.snapshots, &a.summaries);
    assert_eq!(da, digest(&b.snapshots, &b.summaries));
    assert_ne!(da, digest(&c.snapshots, &c.summaries));
    assert_sparse_matches_dense(&d, &a);
}

/// Every sample of the sparsely sampled run equals the dense run's at the same time, bit
/// for bit.
pub(crate) fn assert_sparse_matches_dense(sparse: &Recorder, dense: &Recorder) {
    assert!(!sparse.snapshots.is_empty());
    for s in &sparse.snapshots {
        let twin = dense
            .snapshots
            .iter()
            .find(|x| x.t.to_bits() == s.t.to_bits())
            .expect("common sample time");
        assert_eq!(
            digest(std::slice::from_ref(s), &[]),
            digest(std::slice::from_ref(twin), &[]),
            "t = {}",
            s.t
        );
    }
}

/// The run of `sc` in stops of 0.37 time units.
pub(crate) fn run_in_pieces(sc: &Scene) -> Recorder {
    let mut e = Engine::new(sc).unwrap();
    let mut rec = Recorder::default();
    let mut t = 0.0;
    while !e.finished() {
        t += 0.37;
        e.run_until(t, &mut rec).unwrap();
    }
    rec
}

#[test]
fn running_in_pieces_gives_the_same_trajectory() {
    let sc = scene(
        "seed = 5\n[system]\nn = 300\nmu = 15\n[initial]\ntemperature = 2.0\n\
         [driving]\nkick_interval = 0.3\nkick_width = 0.4\n[particles]\nrestitution = 0.95\ntc = 1e-4\n\
         [run]\nequilibration = 2\nproduction = 10\nsample_interval = 0.5\ncheckpoint_interval = 3\n",
    );
    let (_, whole) = run_recorded(&sc);
    let rec = run_in_pieces(&sc);
    assert_eq!(
        digest(&whole.snapshots, &whole.summaries),
        digest(&rec.snapshots, &rec.summaries)
    );
    assert_eq!(whole.snapshots.len(), rec.snapshots.len());
}

/// Two fixed scenes that between them take every kind of event: smooth elastic disks on
/// periodic sides with a thermostat, and rough inelastic disks (TC model) driven by kicks
/// between rough walls under a lid.
const GOLDEN_SCENES: [&str; 2] = [
    "seed = 3\n[system]\nn = 200\nmu = 10\n[initial]\nplacement = \"random\"\n\
     [thermostat]\ntemperature = 2.0\ninterval = 1.0\n\
     [run]\nequilibration = 3\nproduction = 6\nsample_interval = 1\ncheckpoint_interval = 100\n",
    "seed = 4\n[system]\nn = 200\nmu = 10\n[boundary]\nsides = \"walls\"\nwall_restitution = 0.9\n\
     tangential_restitution = 0.3\nceiling = { height = 13, restitution = 0.95 }\n\
     [particles]\nrestitution = 0.9\ntc = 1e-4\ntangential_restitution = 0.4\n\
     [initial]\ntemperature = 2.0\n[driving]\nkick_interval = 0.2\nkick_width = 0.5\n\
     [run]\nequilibration = 3\nproduction = 6\nsample_interval = 1\ncheckpoint_interval = 100\n",
];

/// The committed trajectories of [`GOLDEN_SCENES`]: (events, collisions, digest of every
/// sample). They change only when the engine's arithmetic or event order changes. If that
/// change is intended, replace them with the values the failure prints, and say why in the
/// commit.
const GOLDEN: [(u64, u64, u64); 2] = [
    (0x33af, 0x1b2c, 0x61cc_f614_c159_d3d1),
    (0xc24a, 0x6d0f, 0x895d_a250_ea09_7e04),
];

#[test]
fn fixed_scenes_give_the_committed_trajectories() {
    let now: Vec<(u64, u64, u64)> = GOLDEN_SCENES
        .iter()
        .enumerate()
        .map(|(k, text)| {
            let (e, rec) = run_recorded(&scene(text));
            let c = e.counters();
            assert!(c.collisions > 0 && c.floor > 0, "{c:?}");
            if k == 1 {
                assert!(c.walls > 0 && c.ceiling > 0 && c.kicks > 0, "{c:?}");
            }
            (
                c.events,
                c.collisions,
                digest(&rec.snapshots, &rec.summaries),
            )
        })
        .collect();
    assert_eq!(
        now, GOLDEN,
        "the engine's trajectories changed: new values {now:#x?}"
    );
}
