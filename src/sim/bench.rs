//! Collisions-per-second benchmark of the engine.
//!
//! [`run_growth`] compares a hot driven bed whose cell grid grows at run time with the same
//! bed given a grid sized for its temperature up front.
//!
//! [`run_bench`] builds elastic, periodic beds on a lattice, heats them with a burst and a
//! velocity-rescaling thermostat during equilibration, then measures a production stretch
//! without thermostat. Rows report disk–disk collisions per second of wall time and of CPU
//! time of the benchmarking thread (from `/proc/thread-self/schedstat`, Linux; on a busy
//! machine wall time overstates the cost), nanoseconds per collision (CPU), engine heap
//! bytes per disk and the process's peak resident set (`VmHWM` of `/proc/self/status`; it
//! is a process-wide high-water mark, so only the largest case so far shows in it).
//!
//! Temperatures are given relative to the critical temperature
//! `T_c* = (pi/4) mu / (nu_th Z(nu_th))` at `nu_th = pi/4` (square packing), with Luding's
//! global EOS `Z` (S. Luding, Phys. Rev. E 63, 042201 (2001)), from [`crate::theory`];
//! `T_c* ~ 2.68` for `mu = 40`.

use std::time::Instant;

use super::engine::{Engine, SimError};
use super::observer::NullObserver;
use super::scene::{
    Boundary, Driving, Initial, Particles, Placement, Record, Run, Scene, Sides, System,
    Thermostat, UnitSystem,
};

/// Reduced critical temperature `T_c* = (pi/4) mu / (nu_th Z(nu_th))`, `nu_th = pi/4`,
/// with Luding's global EOS at its default constants ([`crate::theory::Critical`]).
pub fn critical_temperature(mu: f64) -> f64 {
    crate::theory::Critical::new(
        &crate::eos::Eos::default(),
        mu,
        crate::theory::NU_TH_DEFAULT,
    )
    .map_or(f64::NAN, |c| c.tc_reduced)
}

/// One benchmark case.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchCase {
    /// Label of the row.
    pub label: String,
    /// Number of disks.
    pub n: usize,
    /// Layers `mu = N D / L`.
    pub mu: f64,
    /// Target temperature as a multiple of `T_c`.
    pub t_over_tc: f64,
}

/// Benchmark settings.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchConfig {
    /// The cases, run in order.
    pub cases: Vec<BenchCase>,
    /// Disk–disk collisions per disk to measure in each case (after equilibration).
    pub collisions_per_disk: f64,
    /// At least this many collisions are measured in each case.
    pub min_collisions: u64,
    /// Equilibration time with thermostat (`sqrt(D/g)`).
    pub equilibration: f64,
    /// `T_c*` override (`m g D`); `None` computes it from Luding's EOS per case.
    pub tc_star: Option<f64>,
    /// Seed.
    pub seed: u64,
}

impl Default for BenchConfig {
    /// The benchmark: N = 1000, mu = 40 at 0.5, 1 and 2 T_c; scaling at T_c for
    /// N = 1e3, 1e4, 1e5 (mu = 40, width growing with N).
    fn default() -> Self {
        let case = |label: &str, n: usize, f: f64| BenchCase {
            label: label.to_string(),
            n,
            mu: 40.0,
            t_over_tc: f,
        };
        BenchConfig {
            cases: vec![
                case("T=0.5Tc", 1000, 0.5),
                case("T=Tc", 1000, 1.0),
                case("T=2Tc", 1000, 2.0),
                case("scaling", 10_000, 1.0),
                case("scaling", 100_000, 1.0),
            ],
            collisions_per_disk: 200.0,
            min_collisions: 10_000_000,
            equilibration: 30.0,
            tc_star: None,
            seed: 1,
        }
    }
}

impl BenchConfig {
    /// A quick variant (seconds, for smoke tests): same cases with N / 10 (at least 400) and
    /// short runs.
    pub fn quick() -> Self {
        let mut c = BenchConfig::default();
        c.cases.iter_mut().for_each(|k| k.n = (k.n / 10).max(400));
        c.collisions_per_disk = 50.0;
        c.min_collisions = 100_000;
        c.equilibration = 10.0;
        c
    }
}

/// One benchmark result.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchRow {
    /// Label.
    pub label: String,
    /// Number of disks.
    pub n: usize,
    /// Layers.
    pub mu: f64,
    /// Target `T / T_c`.
    pub t_over_tc: f64,
    /// `T_c*` used (`m g D`).
    pub tc_star: f64,
    /// Mean kinetic temperature over the measurement, relative to `T_c`.
    pub measured_t_over_tc: f64,
    /// Disk–disk collisions measured.
    pub collisions: u64,
    /// All events measured (collisions, bounces, crossings, stale).
    pub events: u64,
    /// Wall-clock seconds of the measurement.
    pub seconds: f64,
    /// CPU seconds of the benchmarking thread during the measurement (`None` off Linux).
    pub cpu_seconds: Option<f64>,
    /// Collisions per wall-clock second.
    pub collisions_per_second: f64,
    /// Collisions per CPU second (wall-clock if CPU time is unavailable or shorter than
    /// [`MIN_CPU_SECONDS`]).
    pub collisions_per_cpu_second: f64,
    /// CPU nanoseconds per collision (wall-clock if CPU time is unavailable or shorter
    /// than [`MIN_CPU_SECONDS`]).
    pub ns_per_collision: f64,
    /// Engine heap bytes per disk (excluding output buffers).
    pub engine_bytes_per_disk: f64,
    /// Peak resident set of the process so far (bytes), if readable.
    pub peak_rss_bytes: Option<u64>,
}

/// Shortest CPU time (s) used for rates: the thread's CPU clock advances in scheduler
/// ticks, so shorter measurements use wall time.
pub const MIN_CPU_SECONDS: f64 = 0.1;

/// CPU time of the calling thread (s), from `/proc/thread-self/schedstat`.
pub fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Peak resident set size of this process (bytes), from `VmHWM` in `/proc/self/status`.
pub fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn bench_scene(case: &BenchCase, t: f64, cfg: &BenchConfig) -> Scene {
    Scene {
        name: Some(format!("bench {} N={}", case.label, case.n)),
        seed: cfg.seed,
        system: System {
            units: UnitSystem::Reduced,
            n: case.n,
            mu: Some(case.mu),
            width: None,
            diameter: None,
            mass: None,
            gravity: None,
        },
        boundary: Boundary {
            sides: Sides::Periodic,
            ..Boundary::default()
        },
        particles: Particles::default(),
        initial: Initial {
            placement: Placement::Lattice,
            temperature: Some(t),
        },
        thermostat: Some(Thermostat {
            temperature: t,
            interval: 1.0,
        }),
        driving: None,
        run: Run {
            equilibration: cfg.equilibration,
            production: 1e9,
            sample_interval: 1e9,
            checkpoint_interval: None,
        },
        record: Record {
            snapshots: false,
            omega: None,
            equilibration: false,
        },
    }
}

/// An equilibrated engine of a case, with what its measurement needs.
struct Prepared {
    engine: Engine,
    tc: f64,
    /// Collisions per unit time at the end of equilibration (`1/sqrt(D/g)`).
    rate: f64,
    /// The time the engine was last run to (`sqrt(D/g)`).
    t_at: f64,
}

fn prepare(case: &BenchCase, cfg: &BenchConfig) -> Result<Prepared, SimError> {
    let tc = cfg.tc_star.unwrap_or_else(|| critical_temperature(case.mu));
    warm_up(
        &bench_scene(case, case.t_over_tc * tc, cfg),
        tc,
        cfg.equilibration,
    )
}

/// Run `scene` to `t_eq`; the second half gives the collision rate to size the measurement.
fn warm_up(scene: &Scene, tc: f64, t_eq: f64) -> Result<Prepared, SimError> {
    let mut e = Engine::new(scene)?;
    e.run_until(0.5 * t_eq, &mut NullObserver)?;
    let c_half = e.counters().collisions;
    e.run_until(t_eq, &mut NullObserver)?;
    let rate = (e.counters().collisions - c_half) as f64 / (0.5 * t_eq);
    Ok(Prepared {
        engine: e,
        tc,
        rate,
        t_at: t_eq,
    })
}

/// Measure at least `want` collisions from the engine's current time on.
fn measure(p: &mut Prepared, case: &BenchCase, want: f64) -> Result<BenchRow, SimError> {
    let e = &mut p.engine;
    let t0 = p.t_at;
    let step = want / p.rate.max(1e-9) / 10.0;
    let (c0, ev0) = (e.counters().collisions, e.counters().events);
    let mut t_sum = 0.0;
    let cpu0 = thread_cpu_seconds();
    let wall = Instant::now();
    // Ten pieces of the estimated span, more if the rate was overestimated.
    let mut pieces = 0u32;
    while pieces < 10 || ((e.counters().collisions - c0) as f64) < want {
        pieces += 1;
        e.run_until(t0 + step * pieces as f64, &mut NullObserver)?;
        t_sum += e.energies().0 / case.n as f64;
        if pieces >= 1000 {
            break;
        }
    }
    let seconds = wall.elapsed().as_secs_f64();
    let cpu_seconds = match (cpu0, thread_cpu_seconds()) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    p.t_at = t0 + step * pieces as f64;
    let collisions = e.counters().collisions - c0;
    let events = e.counters().events - ev0;
    // The thread's CPU clock advances in scheduler ticks (4 ms here): below
    // `MIN_CPU_SECONDS` it is too coarse, and wall time is used.
    let busy = cpu_seconds
        .filter(|&c| c >= MIN_CPU_SECONDS)
        .unwrap_or(seconds);
    Ok(BenchRow {
        label: case.label.clone(),
        n: case.n,
        mu: case.mu,
        t_over_tc: case.t_over_tc,
        tc_star: p.tc,
        measured_t_over_tc: t_sum / pieces as f64 / p.tc,
        collisions,
        events,
        seconds,
        cpu_seconds,
        collisions_per_second: collisions as f64 / seconds,
        collisions_per_cpu_second: collisions as f64 / busy,
        ns_per_collision: busy * 1e9 / collisions as f64,
        engine_bytes_per_disk: e.heap_bytes() as f64 / case.n as f64,
        peak_rss_bytes: peak_rss_bytes(),
    })
}

fn wanted(case: &BenchCase, cfg: &BenchConfig) -> f64 {
    (cfg.collisions_per_disk * case.n as f64).max(cfg.min_collisions as f64)
}

/// Run the benchmark cases in order.
pub fn run_bench(cfg: &BenchConfig) -> Result<Vec<BenchRow>, SimError> {
    let mut rows = Vec::new();
    for case in &cfg.cases {
        let mut p = prepare(case, cfg)?;
        rows.push(measure(&mut p, case, wanted(case, cfg))?);
    }
    Ok(rows)
}

/// The driven bed of the grid-growth comparison: `bench_scene`'s bed between side walls,
/// restitution 0.99 everywhere (TC 1e-4), kicked every 0.1 with width 1 (it heats to
/// T ~ 200 `m g D` whatever it starts at), no thermostat, starting at `t0`.
fn driven_scene(case: &BenchCase, t0: f64, cfg: &BenchConfig) -> Scene {
    let mut s = bench_scene(case, t0, cfg);
    s.thermostat = None;
    s.boundary = Boundary {
        sides: Sides::Walls,
        floor_restitution: 0.99,
        wall_restitution: Some(0.99),
        ..Boundary::default()
    };
    s.particles = Particles {
        restitution: 0.99,
        tc: 1e-4,
        tangential_restitution: None,
    };
    s.driving = Some(Driving {
        kick_interval: 0.1,
        kick_width: 1.0,
    });
    // Long enough for any measurement, within the limit of 1e9 kicks of a disk.
    s.run.production = 1e7;
    s
}

/// The grid-growth comparison (docs/sim-engine.md, `SKY_LIMIT`): a hot driven bed (N =
/// 1000, `mu = 40`) started at T = 2, whose grid is sized for T = 2 and grows as it
/// heats, against the same bed started at the temperature the first one reached, whose
/// first grid is sized for it. Each runs `cfg.equilibration` (at least 100) to its steady
/// state, then is measured like the other cases. Equal collision rates mean that the
/// grown grid costs nothing against one sized up front. Rows: grown, then sized.
pub fn run_growth(cfg: &BenchConfig) -> Result<[BenchRow; 2], SimError> {
    let tc = cfg.tc_star.unwrap_or_else(|| critical_temperature(40.0));
    let warm = cfg.equilibration.max(100.0);
    let row = |label: &str, t0: f64| -> Result<BenchRow, SimError> {
        let case = BenchCase {
            label: label.to_string(),
            n: 1000,
            mu: 40.0,
            t_over_tc: t0 / tc,
        };
        let mut p = warm_up(&driven_scene(&case, t0, cfg), tc, warm)?;
        measure(&mut p, &case, wanted(&case, cfg))
    };
    let grown = row("drv-grown", 2.0)?;
    let sized = row("drv-sized", grown.measured_t_over_tc * tc)?;
    Ok([grown, sized])
}

/// The scaling comparison measured in alternation: two equilibrated beds, `small` and
/// `large`, each measured for `1/rounds` of its collisions in turn, so that each round's
/// ratio compares stretches measured seconds apart. On a shared machine the large bed's
/// cost depends on what else uses the shared cache, which a single long stretch per size
/// cannot tell from the engine; the rounds show the spread, and their median is the
/// figure to compare with a target.
#[derive(Debug, Clone, PartialEq)]
pub struct Interleaved {
    /// Per round: the small bed's row and the large bed's row.
    pub rounds: Vec<(BenchRow, BenchRow)>,
}

impl Interleaved {
    /// Per-round ratios of the cost per collision, large over small.
    pub fn ratios(&self) -> Vec<f64> {
        self.rounds
            .iter()
            .map(|(a, b)| b.ns_per_collision / a.ns_per_collision)
            .collect()
    }

    /// Median of [`Self::ratios`] (`NaN` without rounds).
    pub fn median_ratio(&self) -> f64 {
        let mut r = self.ratios();
        if r.is_empty() {
            return f64::NAN;
        }
        r.sort_by(f64::total_cmp);
        let m = r.len() / 2;
        if r.len() % 2 == 1 {
            r[m]
        } else {
            0.5 * (r[m - 1] + r[m])
        }
    }

    /// The median and range of the round ratios against the 1.5x target, one line.
    pub fn summary(&self) -> String {
        let r = self.ratios();
        let (lo, hi) = r
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
        let (small, large) = self.rounds.first().map_or((0, 0), |(a, b)| (a.n, b.n));
        format!(
            "median cost ratio N = {large} / N = {small}: {:.2}x (rounds {lo:.2}-{hi:.2}x; target <= 1.5x)\n",
            self.median_ratio()
        )
    }

    /// The rounds as a plain-text table (one line per round, after a header).
    pub fn format(&self) -> String {
        let mut s = String::from("round  N_small  ns/coll  N_large  ns/coll  ratio\n");
        for (k, ((a, b), r)) in self.rounds.iter().zip(self.ratios()).enumerate() {
            s.push_str(&format!(
                "{:<6} {:<8} {:<8.0} {:<8} {:<8.0} {:.3}\n",
                k + 1,
                a.n,
                a.ns_per_collision,
                b.n,
                b.ns_per_collision,
                r
            ));
        }
        s
    }
}

/// Measure `small` and `large` (each at `T_c`, `mu = 40`) in `rounds` alternating stretches
/// that together measure what [`run_bench`] measures for one case of each size.
pub fn run_interleaved(
    cfg: &BenchConfig,
    small: usize,
    large: usize,
    rounds: u32,
) -> Result<Interleaved, SimError> {
    let case = |n: usize| BenchCase {
        label: "alternate".into(),
        n,
        mu: 40.0,
        t_over_tc: 1.0,
    };
    let (cs, cl) = (case(small), case(large));
    let mut ps = prepare(&cs, cfg)?;
    let mut pl = prepare(&cl, cfg)?;
    let k = f64::from(rounds.max(1));
    let mut out = Vec::new();
    for _ in 0..rounds {
        let a = measure(&mut ps, &cs, wanted(&cs, cfg) / k)?;
        let b = measure(&mut pl, &cl, wanted(&cl, cfg) / k)?;
        out.push((a, b));
    }
    Ok(Interleaved { rounds: out })
}

/// The rows as a plain-text table.
pub fn format_table(rows: &[BenchRow]) -> String {
    let mut s = String::from(
        "label      N        mu    T/Tc  T_meas/Tc  collisions   wall_s   cpu_s    Mcoll/s(wall) Mcoll/s(cpu) ns/coll  B/disk  peakRSS_MB\n",
    );
    for r in rows {
        s.push_str(&format!(
            "{:<10} {:<8} {:<5} {:<5} {:<10.3} {:<12} {:<8.2} {:<8} {:<13.3} {:<12.3} {:<8.0} {:<7.0} {}\n",
            r.label,
            r.n,
            r.mu,
            // 3 significant digits, no trailing zeros: 0.5, 1, 2, 0.747.
            format!("{:.3}", r.t_over_tc)
                .trim_end_matches('0')
                .trim_end_matches('.'),
            r.measured_t_over_tc,
            r.collisions,
            r.seconds,
            r.cpu_seconds.map_or("-".into(), |c| format!("{c:.2}")),
            r.collisions_per_second / 1e6,
            r.collisions_per_cpu_second / 1e6,
            r.ns_per_collision,
            r.engine_bytes_per_disk,
            r.peak_rss_bytes
                .map_or("-".into(), |b| format!("{:.1}", b as f64 / 1048576.0)),
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn critical_temperature_for_mu_40() {
        // (pi/4) 40 / ((pi/4) Z(pi/4)) = 40 / Z(pi/4), Z(pi/4) ~ 14.9.
        let tc = critical_temperature(40.0);
        assert!((tc - 2.68).abs() < 0.03, "{tc}");
    }
}
