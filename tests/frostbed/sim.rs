//! Integration tests of the EDMD engine (`frostbed::sim`): conservation, no overlap,
//! equilibrium statistics, driven steady states and checkpoint validation (determinism:
//! `sim_determinism`).
//!
//! Every tolerance is stated with its reason; statistical ones are several standard errors
//! wide, with the standard error estimated from the data or from Gaussian theory.

use frostbed::sim::{
    Engine, EventInfo, EventKind, NullObserver, Observer, Recorder, Scene, SinkError, Summary,
};

pub(crate) fn scene(text: &str) -> Scene {
    Scene::from_toml(text).expect("test scene parses")
}

/// A scene of one disk in a periodic bed 3 D wide, with these `[boundary]`, `[particles]`
/// and `[run]` lines.
fn one_disk(boundary: &str, particles: &str, run: &str) -> Scene {
    scene(&format!(
        "seed = 1\n[system]\nn = 1\nwidth = 3\n[boundary]\n{boundary}\n[particles]\n{particles}\n\
         [run]\n{run}\n"
    ))
}

pub(crate) fn run_recorded(sc: &Scene) -> (Engine, Recorder) {
    let mut e = Engine::new(sc).expect("engine builds");
    let mut rec = Recorder::default();
    e.run(&mut rec).expect("run succeeds");
    (e, rec)
}

fn total_energy(s: &Summary) -> f64 {
    s.kinetic_energy + s.rotational_energy + s.potential_energy
}

/// Largest relative drift of the total energy from the first sample.
fn max_energy_drift(sums: &[Summary]) -> f64 {
    let e0 = total_energy(&sums[0]);
    sums.iter()
        .map(|s| ((total_energy(s) - e0) / e0).abs())
        .fold(0.0, f64::max)
}

#[test]
fn elastic_run_conserves_energy_over_a_million_collisions() {
    let sc = scene(
        r#"
seed = 11
[system]
n = 1000
mu = 40
[initial]
temperature = 2.6
[run]
production = 75
sample_interval = 0.5
checkpoint_interval = 20
"#,
    );
    let (e, rec) = run_recorded(&sc);
    assert!(
        e.counters().collisions >= 1_000_000,
        "only {} collisions",
        e.counters().collisions
    );
    let worst = max_energy_drift(&rec.summaries);
    assert!(worst <= 1e-10, "relative energy drift {worst:e}");
    // Kinetic energy really moved between samples (the test is not vacuous).
    let ke: Vec<f64> = rec.summaries.iter().map(|s| s.kinetic_energy).collect();
    assert!(
        ke.iter().cloned().fold(0.0, f64::max)
            > 1.01 * ke.iter().cloned().fold(f64::INFINITY, f64::min)
    );
}

#[test]
fn rough_elastic_walls_and_ceiling_conserve_energy() {
    // beta = 1 (perfectly rough, elastic) exchanges translational and rotational energy
    // without loss; walls and a ceiling are elastic too, first smooth (normal velocity
    // only), then perfectly rough as well (beta_b = 1: they reverse the slip too).
    let text = |boundary_beta: &str| {
        format!(
            r#"
seed = 5
[system]
n = 300
width = 15
[boundary]
sides = "walls"
ceiling = {{ height = 40.0 }}
{boundary_beta}
[particles]
tangential_restitution = 1.0
[initial]
placement = "random"
temperature = 3.0
[run]
production = 60
sample_interval = 1
"#
        )
    };
    let mut last_spins = Vec::new();
    for boundary in ["", "tangential_restitution = 1.0"] {
        let (e, rec) = run_recorded(&scene(&text(boundary)));
        let c = e.counters();
        assert!(c.walls > 1000 && c.ceiling > 10 && c.floor > 1000, "{c:?}");
        let worst = max_energy_drift(&rec.summaries);
        assert!(
            worst <= 1e-10,
            "{boundary}: relative energy drift {worst:e}"
        );
        let rot: Vec<f64> = rec.summaries.iter().map(|s| s.rotational_energy).collect();
        assert!(rot.iter().any(|&r| (r - rot[0]).abs() > 1e-3 * rot[0]));
        last_spins.push(rec.snapshots.last().expect("snapshots").omega.clone());
    }
    // The rough boundaries act on the spins: the two runs differ.
    assert_ne!(last_spins[0], last_spins[1]);
}

#[test]
fn spinning_disk_lands_rolling_on_a_rough_floor() {
    // One rough disk with spin w0 and horizontal velocity vx0 falls on a floor with
    // beta_b = 0: the floor stops the slip -vx - w/2 (contact point at rest) at the first
    // bounce and removes (1/2) q/(1+q) slip^2 (q = 1/2) of energy per unit mass; from then
    // on it rolls, and every later bounce (elastic, no slip) changes nothing.
    let sc = one_disk(
        "tangential_restitution = 0.0",
        "tangential_restitution = 1.0\ntc = 1e-3",
        "production = 12\nsample_interval = 0.25",
    );
    let mut cp = Engine::new(&sc)
        .expect("engine builds")
        .checkpoint()
        .expect("at sync");
    let (vx0, w0, z0) = (0.3, 4.0, 2.0);
    cp.disks[0].z = z0;
    cp.disks[0].vx = vx0;
    cp.disks[0].vz = 0.0;
    cp.omega = Some(vec![w0]);
    let mut e = Engine::from_checkpoint(cp).expect("restores");
    let mut rec = Recorder::default();
    e.run(&mut rec).expect("runs");
    assert!(e.counters().floor >= 3, "{:?}", e.counters());
    // First contact at t = sqrt(2 (z0 - 1/2)) (free fall, g = 1).
    let t_hit = (2.0 * (z0 - 0.5f64)).sqrt();
    let slip0 = -vx0 - 0.5 * w0;
    let e_lost = 0.5 * (0.5 / 1.5) * slip0 * slip0;
    let e0 = total_energy(&rec.summaries[0]);
    let (mut before, mut after) = (0, 0);
    for (snap, sum) in rec.snapshots.iter().zip(&rec.summaries) {
        let w = snap.omega.as_ref().expect("spins recorded")[0];
        let slip = -snap.vx[0] - 0.5 * w;
        if snap.t < t_hit {
            before += 1;
            assert_eq!((snap.vx[0], w), (vx0, w0), "t = {}", snap.t);
        } else {
            after += 1;
            assert!(slip.abs() < 1e-14, "t = {}: slip {slip}", snap.t);
            let de = e0 - total_energy(sum);
            assert!(
                (de - e_lost).abs() < 1e-12 * e0,
                "t = {}: lost {de}, want {e_lost}",
                snap.t
            );
        }
    }
    assert!(before >= 4 && after >= 30, "{before} {after}");
}

#[test]
fn rough_boundaries_need_rough_disks() {
    let err = Scene::from_toml(
        "seed = 1\n[system]\nn = 10\nmu = 2\n[boundary]\ntangential_restitution = 1.0\n[run]\nproduction = 1\nsample_interval = 1\n",
    )
    .and_then(|s| s.to_params())
    .expect_err("smooth disks with a rough floor");
    assert!(
        err.to_string().contains("boundary.tangential_restitution"),
        "{err}"
    );
}

/// Checks every event: the disks involved must not overlap any neighbour by more than
/// 1e-9 D nor poke through a boundary by more than 1e-9 D.
pub(crate) struct OverlapWatch {
    z_max: f64,
    worst: f64,
    cell_error: f64,
    events: u64,
    kinds: [u64; 12],
}

impl Observer for OverlapWatch {
    fn wants_events(&self) -> bool {
        true
    }
    fn event(&mut self, e: &Engine, info: &EventInfo) -> Result<(), SinkError> {
        self.events += 1;
        self.kinds[info.kind as usize] += 1;
        self.worst = self.worst.max(e.overlap_near(info.i));
        self.cell_error = self.cell_error.max(e.cell_error(info.i));
        if let Some(j) = info.j {
            self.worst = self.worst.max(e.overlap_near(j));
            self.cell_error = self.cell_error.max(e.cell_error(j));
        }
        Ok(())
    }
    fn snapshot(&mut self, s: &frostbed::sim::Snapshot<'_>) -> Result<(), SinkError> {
        self.z_max = s.z.iter().copied().fold(self.z_max, f64::max);
        Ok(())
    }
}

pub(crate) fn watch(sc: &Scene) -> (OverlapWatch, Engine) {
    let mut e = Engine::new(sc).unwrap();
    let mut w = OverlapWatch {
        z_max: 0.0,
        worst: 0.0,
        cell_error: 0.0,
        events: 0,
        kinds: [0; 12],
    };
    e.run(&mut w).unwrap();
    assert!(e.max_overlap() <= 1e-9);
    // Every disk involved in an event is filed under the cell that contains it (up to
    // round-off far below the 1e-6 D margin of the cells).
    assert!(
        w.cell_error <= 1e-9,
        "cell bookkeeping off by {:e}",
        w.cell_error
    );
    assert!(
        e.max_boundary_penetration() <= 1e-9,
        "{}",
        e.max_boundary_penetration()
    );
    (w, e)
}

#[test]
fn no_overlap_after_any_event_elastic_dense_bed() {
    let sc = scene(
        r#"
seed = 3
[system]
n = 1000
mu = 40
[initial]
temperature = 1.3
[run]
production = 60
sample_interval = 5
checkpoint_interval = 7
"#,
    );
    let (w, _) = watch(&sc);
    assert!(w.events > 1_000_000, "{}", w.events);
    assert!(w.worst <= 1e-9, "overlap {:e}", w.worst);
}

#[test]
fn no_overlap_after_any_event_driven_rough_inelastic_walls() {
    let sc = scene(
        r#"
seed = 4
[system]
n = 400
width = 20
[boundary]
sides = "walls"
floor_restitution = 0.9
wall_restitution = 0.9
tangential_restitution = 0.6
[particles]
restitution = 0.8
tc = 1e-3
tangential_restitution = 0.4
[initial]
temperature = 2.0
[driving]
kick_interval = 0.05
kick_width = 0.6
[run]
production = 150
sample_interval = 0.5
"#,
    );
    let (w, e) = watch(&sc);
    assert!(w.events > 1_000_000, "{}", w.events);
    assert!(w.worst <= 1e-9, "overlap {:e}", w.worst);
    let c = e.counters();
    assert!(
        c.kicks > 100_000 && c.walls > 1000 && c.floor > 1000,
        "{c:?}"
    );
    assert!(w.kinds[EventKind::Stale as usize] > 0);
    // Hot enough that disks leave the cell grid (which ends at 1.5 mu + 8 T0 + 4 = 50 D
    // here) and live in the open "sky" above it.
    assert!(w.z_max > 50.0, "highest disk at {}", w.z_max);
}

#[test]
fn inelastic_floor_does_not_collapse() {
    // One disk dropped on a floor with restitution 0.5: without the TC model the bounces
    // would accumulate infinitely many events before t = 2 sqrt(2 h/g)/(1-e). With t_c the
    // bounces freeze at a height of order g t_c^2 and the event count stays finite.
    let sc = one_disk(
        "floor_restitution = 0.5",
        "tc = 0.01",
        "production = 50\nsample_interval = 1",
    );
    let (e, rec) = run_recorded(&sc);
    let floor = e.counters().floor;
    // 50 time units of bounces of duration >= ~t_c/2 ... the last (elastic) bounces have
    // flight time about e * t_c = 0.005, so at most ~ 50 / 0.005 = 1e4 bounces.
    assert!(floor > 100 && floor < 20_000, "floor bounces {floor}");
    for s in &rec.snapshots {
        assert!(s.z[0] >= 0.5 - 1e-12 && s.z[0] < 0.51, "z = {}", s.z[0]);
    }
}

fn kurtosis(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let m2 = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
    let m4 = v.iter().map(|x| (x - m).powi(4)).sum::<f64>() / n;
    m4 / (m2 * m2)
}

#[test]
fn elastic_equilibrium_is_maxwellian_and_isothermal() {
    let sc = scene(
        r#"
seed = 21
[system]
n = 1000
mu = 20
[initial]
temperature = 3.0
[run]
equilibration = 100
production = 300
sample_interval = 3
"#,
    );
    let (_, rec) = run_recorded(&sc);
    let snaps = &rec.snapshots;
    assert!(snaps.len() >= 100);
    let vx: Vec<f64> = snaps.iter().flat_map(|s| s.vx.iter().copied()).collect();
    let vz: Vec<f64> = snaps.iter().flat_map(|s| s.vz.iter().copied()).collect();
    // Gaussian kurtosis 3, standard error sqrt(24/n) for independent values: n = 1e5
    // gives 0.016; samples 3 time units (~100 collisions per disk) apart are effectively
    // independent. Tolerance 5 standard errors.
    let se = (24.0 / vx.len() as f64).sqrt();
    for (name, v) in [("vx", &vx), ("vz", &vz)] {
        let k = kurtosis(v);
        assert!(
            (k - 3.0).abs() < 5.0 * se,
            "kurtosis of {name} = {k}, se {se}"
        );
    }
    // Temperature by height: 5 bins holding equal numbers of disks (by height rank within
    // each snapshot). Per-sample bin temperatures give a mean and its standard error.
    let nb = 5;
    let mut per_bin: Vec<Vec<f64>> = vec![Vec::new(); nb];
    let mut global = Vec::new();
    for s in snaps {
        let mut idx: Vec<usize> = (0..s.z.len()).collect();
        idx.sort_by(|&a, &b| s.z[a].total_cmp(&s.z[b]));
        let per = idx.len() / nb;
        let mut all = 0.0;
        for (b, chunk) in idx.chunks(per).take(nb).enumerate() {
            let t = chunk
                .iter()
                .map(|&i| 0.5 * (s.vx[i] * s.vx[i] + s.vz[i] * s.vz[i]))
                .sum::<f64>()
                / chunk.len() as f64;
            per_bin[b].push(t);
            all += t / nb as f64;
        }
        global.push(all);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let t_all = mean(&global);
    for (b, ts) in per_bin.iter().enumerate() {
        let m = mean(ts);
        // Differences from the global mean sample by sample remove the common fluctuation.
        let d: Vec<f64> = ts.iter().zip(&global).map(|(a, g)| a - g).collect();
        let md = mean(&d);
        let sd = (d.iter().map(|x| (x - md).powi(2)).sum::<f64>() / (d.len() - 1) as f64).sqrt();
        let se = sd / (d.len() as f64).sqrt();
        assert!(
            md.abs() < 4.0 * se,
            "bin {b}: T = {m:.4} vs {t_all:.4}, difference {md:.4} > 4 x {se:.4}"
        );
        // And the spread itself is small: every bin within 3% of the mean.
        assert!(
            (m / t_all - 1.0).abs() < 0.03,
            "bin {b}: T = {m} vs {t_all}"
        );
    }
    // Heights are exposed for profile tests: every disk above the floor.
    assert!(snaps.iter().all(|s| s.z.iter().all(|&z| z >= 0.5 - 1e-9)));
}

fn driven(width: f64, seed: u64) -> Scene {
    scene(&format!(
        r#"
seed = {seed}
[system]
n = 500
mu = 10
[boundary]
sides = "walls"
[particles]
restitution = 0.9
tc = 1e-4
[initial]
temperature = 1.0
[driving]
kick_interval = 0.1
kick_width = {width}
[run]
equilibration = 100
production = 400
sample_interval = 1
[record]
snapshots = false
"#
    ))
}

/// Mean of a series and its standard error from 10 block means.
fn mean_and_se(v: &[f64]) -> (f64, f64) {
    let nb = 10;
    let per = v.len() / nb;
    let blocks: Vec<f64> = v
        .chunks(per)
        .take(nb)
        .map(|c| c.iter().sum::<f64>() / c.len() as f64)
        .collect();
    let m = blocks.iter().sum::<f64>() / nb as f64;
    let var = blocks.iter().map(|b| (b - m).powi(2)).sum::<f64>() / (nb - 1) as f64;
    (m, (var / nb as f64).sqrt())
}

#[test]
fn driven_inelastic_run_reaches_a_steady_temperature_set_by_the_kick_width() {
    let mut temps = Vec::new();
    for width in [0.3, 0.6] {
        let (_, rec) = run_recorded(&driven(width, 1));
        let t: Vec<f64> = rec.summaries.iter().map(|s| s.temperature).collect();
        let half = t.len() / 2;
        let (a, sa) = mean_and_se(&t[..half]);
        let (b, sb) = mean_and_se(&t[half..]);
        // Steady: the two halves of production agree within 4 combined standard errors.
        let se = (sa * sa + sb * sb).sqrt();
        assert!(
            (a - b).abs() < 4.0 * se,
            "width {width}: not steady, {a} vs {b} (se {se})"
        );
        let (m, sm) = mean_and_se(&t);
        assert!(
            sm < 0.1 * m,
            "width {width}: T = {m} +- {sm} too noisy to compare"
        );
        temps.push(m);
    }
    // The energy input per disk and time is width^2 / kick_interval. A homogeneous dilute
    // gas dissipates ~ T^(3/2), giving T ~ width^(4/3); a dilute bed supported by gravity
    // (density ~ 1/T) dissipates ~ T^(1/2), giving T ~ width^4. So doubling the width must
    // multiply T by between 2^(4/3) = 2.52 and 2^4.5 = 22.6 (the upper end with slack
    // for the statistical error of ~10%).
    let ratio = temps[1] / temps[0];
    assert!(
        ratio > 2.52 && ratio < 22.6,
        "T ratio {ratio} ({} -> {})",
        temps[0],
        temps[1]
    );
}

#[test]
fn summary_only_and_omega_recording() {
    let sc = scene(
        "seed = 1\n[system]\nn = 50\nmu = 5\n[particles]\ntangential_restitution = 1.0\n\
         [initial]\ntemperature = 1.0\n[run]\nproduction = 2\nsample_interval = 1\n\
         [record]\nsnapshots = false\n",
    );
    let (_, rec) = run_recorded(&sc);
    assert!(rec.snapshots.is_empty());
    assert_eq!(rec.summaries.len(), 3);
    let sc2 = scene(
        "seed = 1\n[system]\nn = 50\nmu = 5\n[particles]\ntangential_restitution = 1.0\n\
         [initial]\ntemperature = 1.0\n[run]\nproduction = 2\nsample_interval = 1\n",
    );
    let (_, rec) = run_recorded(&sc2);
    assert!(rec
        .snapshots
        .iter()
        .all(|s| s.omega.as_ref().is_some_and(|w| w.len() == 50)));
    // Checkpoints away from a synchronisation point are refused.
    let mut e = Engine::new(&sc2).unwrap();
    assert!(e.checkpoint().is_ok());
    e.run_until(0.7, &mut NullObserver).unwrap();
    assert!(e.checkpoint().is_err());
    // A corrupt checkpoint (five disks piled on one spot) is refused with an error.
    let mut cp = Engine::new(&sc2).unwrap().checkpoint().unwrap();
    for k in 0..5 {
        cp.disks[k].x = 2.2;
        cp.disks[k].z = 3.3;
    }
    assert!(Engine::from_checkpoint(cp).is_err());
}

#[test]
fn example_scenes_are_valid() {
    let dir = crate::common::repo().join("data/scenes");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            let sc = Scene::from_toml(&text).unwrap_or_else(|e| panic!("{path:?}: {e}"));
            sc.to_params().unwrap_or_else(|e| panic!("{path:?}: {e}"));
            // The initial state builds and a short stretch runs without overlap.
            let mut e = Engine::new(&sc).unwrap_or_else(|e| panic!("{path:?}: {e}"));
            e.run_until(0.5, &mut NullObserver).unwrap();
            assert!(e.max_overlap() <= 1e-9, "{path:?}");
            n += 1;
        }
    }
    assert!(n >= 3);
}

#[test]
fn bench_smoke_runs_and_reports() {
    use frostbed::sim::bench::{format_table, run_bench, BenchCase, BenchConfig};
    let cfg = BenchConfig {
        cases: vec![BenchCase {
            label: "smoke".into(),
            n: 400,
            mu: 40.0,
            t_over_tc: 1.0,
        }],
        collisions_per_disk: 20.0,
        min_collisions: 10_000,
        equilibration: 4.0,
        tc_star: None,
        seed: 1,
    };
    let rows = run_bench(&cfg).unwrap();
    assert_eq!(rows.len(), 1);
    let r = &rows[0];
    assert!(r.collisions >= 10_000 && r.collisions_per_second > 0.0);
    assert!(r.engine_bytes_per_disk > 50.0 && r.engine_bytes_per_disk < 500.0);
    assert!((r.tc_star - 2.68).abs() < 0.03);
    assert!(format_table(&rows).contains("smoke"));
    // The alternating comparison: each round measures both sizes, for 1/3 of the
    // collisions each; the median lies within the rounds' range.
    let alt = frostbed::sim::bench::run_interleaved(&cfg, 400, 800, 3).unwrap();
    assert_eq!(alt.rounds.len(), 3);
    for (a, b) in &alt.rounds {
        assert_eq!((a.n, b.n), (400, 800));
        assert!(a.collisions as f64 >= 10_000.0 / 3.0 && b.collisions as f64 >= 16_000.0 / 3.0);
    }
    let r = alt.ratios();
    let m = alt.median_ratio();
    assert!(
        r.iter().all(|&x| x > 0.0 && x.is_finite()),
        "{}",
        alt.format()
    );
    assert!(
        r.iter().any(|&x| x <= m) && r.iter().any(|&x| x >= m),
        "{r:?} {m}"
    );
    assert_eq!(alt.format().lines().count(), 4);
    // The grid-growth pair: the bed started at T = 2 heats far above it and grows its grid
    // past the one the second bed, started at the temperature the first reached, is given.
    let [grown, sized] = frostbed::sim::bench::run_growth(&cfg).unwrap();
    assert_eq!(
        (grown.label.as_str(), sized.label.as_str()),
        ("drv-grown", "drv-sized")
    );
    assert!(
        grown.measured_t_over_tc > 20.0,
        "{}",
        format_table(std::slice::from_ref(&grown))
    );
    assert!((sized.t_over_tc / grown.measured_t_over_tc - 1.0).abs() < 1e-12);
    assert!(grown.engine_bytes_per_disk > sized.engine_bytes_per_disk);
    assert!(grown.collisions >= 10_000 && sized.collisions >= 10_000);
}

/// The full benchmark of issue 4 (minutes):
/// `cargo test --release --test frostbed -- --ignored --nocapture bench_full`.
#[test]
#[ignore]
fn bench_full() {
    use frostbed::sim::bench::{format_table, run_bench, BenchConfig};
    let rows = run_bench(&BenchConfig::default()).unwrap();
    println!("{}", format_table(&rows));
}

#[test]
fn no_overlap_after_any_event_rough_elastic_ceiling_random_start() {
    let sc = scene(
        r#"
seed = 12
[system]
n = 500
width = 20
[boundary]
ceiling = { height = 45.0, restitution = 1.0 }
[particles]
tangential_restitution = 1.0
[initial]
placement = "random"
temperature = 4.0
[run]
production = 60
sample_interval = 1
"#,
    );
    let (w, e) = watch(&sc);
    assert!(w.events > 300_000, "{}", w.events);
    assert!(w.worst <= 1e-9, "overlap {:e}", w.worst);
    assert!(e.counters().ceiling > 100, "{:?}", e.counters());
    assert!(w.z_max <= 45.0 - 0.5 + 1e-9);
}

#[test]
fn thermostat_acts_in_equilibration_only() {
    let sc = scene(
        r#"
seed = 13
[system]
n = 400
mu = 20
[initial]
temperature = 0.5
[thermostat]
temperature = 3.0
interval = 0.7
[run]
equilibration = 20
production = 30
sample_interval = 0.5
[record]
equilibration = true
snapshots = false
"#,
    );
    let (_, rec) = run_recorded(&sc);
    let eq: Vec<&Summary> = rec.summaries.iter().filter(|s| s.t < 20.0).collect();
    let prod: Vec<&Summary> = rec.summaries.iter().filter(|s| s.t >= 20.0).collect();
    // Equilibration: total energy is pumped up from the 0.5 burst towards T = 3.
    let e_first = total_energy(eq[0]);
    let e_last = total_energy(eq[eq.len() - 1]);
    assert!(e_last > 1.5 * e_first, "{e_first} -> {e_last}");
    // Late in equilibration the thermostat holds T near its target (rescaled to exactly 3
    // every 0.7 time units; in between T relaxes by exchange with potential energy).
    let late: Vec<f64> = eq
        .iter()
        .filter(|s| s.t > 15.0)
        .map(|s| s.temperature)
        .collect();
    let t_late = late.iter().sum::<f64>() / late.len() as f64;
    assert!(
        (t_late / 3.0 - 1.0).abs() < 0.1,
        "T late in equilibration {t_late}"
    );
    // Production: no thermostat, energy conserved.
    let e0 = total_energy(prod[0]);
    for s in &prod {
        assert!(((total_energy(s) - e0) / e0).abs() < 1e-10, "t = {}", s.t);
    }
}

/// A single-file column between walls 1.01 D apart (with `L = D` the scene is refused, it
/// used to hang): both placements run to the end and conserve energy.
#[test]
fn a_single_file_column_between_walls_just_over_one_diameter_apart_runs() {
    for placement in ["lattice", "random"] {
        let sc = scene(&format!(
            "seed = 3\n[system]\nn = 30\nwidth = 1.01\n[boundary]\nsides = \"walls\"\n\
             [initial]\nplacement = \"{placement}\"\ntemperature = 1.0\n[run]\nproduction = 5\n\
             sample_interval = 1\n"
        ));
        let (e, rec) = run_recorded(&sc);
        assert!(e.finished() && rec.summaries.len() == 6, "{placement}");
        // Elastic: round-off only (thousands of wall events per disk).
        assert!(max_energy_drift(&rec.summaries) < 1e-9, "{placement}");
    }
    let walls_1 = "seed = 3\n[system]\nn = 30\nwidth = 1\n[boundary]\nsides = \"walls\"\n\
                   [run]\nproduction = 5\nsample_interval = 1\n";
    let e = Engine::new(&scene(walls_1)).unwrap_err().to_string();
    assert!(e.contains("`system.width`") && e.contains("L > 1 D"), "{e}");
}

/// A scene the engine cannot run (here 1e301 samples, which used to wrap to 0 and give an
/// empty run with exit 0) is refused by `simulate` with exit 2, naming the file and the
/// key, before the store is created.
#[test]
fn simulate_refuses_an_unrunnable_scene_naming_file_and_key_and_changes_nothing() {
    let dir = std::env::temp_dir().join(format!("frostbed-scene-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    let store = dir.join("store");
    let simulate = |text: &str| {
        std::fs::write(&path, text).unwrap();
        let args = [
            "simulate",
            path.to_str().unwrap(),
            "--store",
            store.to_str().unwrap(),
        ];
        let out = crate::common::frostbed(&args);
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert_eq!(out.status.code(), Some(2), "{err}");
        err
    };
    let err = simulate(
        "seed = 1\n[system]\nn = 200\nmu = 10\n[run]\nproduction = 10\nsample_interval = 1e-300\n",
    );
    assert!(
        err.contains("bad.toml") && err.contains("`run.sample_interval`") && err.contains("1e9"),
        "{err}"
    );
    assert!(!store.exists(), "the store was created");
    // A parse error is printed once (it used to repeat as the error's source).
    let err = simulate("seed = 1\n[system\n");
    assert_eq!(err.matches("unclosed table").count(), 1, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
