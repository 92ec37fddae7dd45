//! The equilibrium density profile of an elastic N = 1000, mu = 40 run near T_c against
//! frostbed's EOS profile at the run's measured kinetic temperature (issue: simulate).
//! Prints the residuals per bin; asserts agreement in the fluid above the floor's crystal.

use frostbed::eos::Eos;
use frostbed::profile::Profile;
use frostbed::sim::{Engine, Observer, Phase, Scene, SinkError, Snapshot};

const SCENE: &str = r#"
name = "elastic-mu40-near-Tc"
seed = 7
[system]
n = 1000
mu = 40
[boundary]
sides = "periodic"
[initial]
placement = "random"
temperature = 6.0
[thermostat]
temperature = 3.0
interval = 5.0
[run]
equilibration = 600.0
production = 1200.0
sample_interval = 2.0
checkpoint_interval = 100.0
[record]
snapshots = true
"#;

/// Histogram of centre heights and the kinetic temperature, per production sample.
struct Hist {
    width: f64,
    counts: Vec<Vec<u32>>,
    temps: Vec<f64>,
}

impl Observer for Hist {
    fn snapshot(&mut self, s: &Snapshot<'_>) -> Result<(), SinkError> {
        if s.phase != Phase::Production {
            return Ok(());
        }
        let mut c = vec![0u32; 120];
        for &z in s.z {
            let k = (z / self.width) as usize;
            if k < c.len() {
                c[k] += 1;
            }
        }
        self.counts.push(c);
        let v2: f64 = s.vx.iter().zip(s.vz).map(|(a, b)| a * a + b * b).sum();
        self.temps.push(0.5 * v2 / s.z.len() as f64);
        Ok(())
    }
}

#[test]
fn elastic_profile_matches_the_eos_at_the_kinetic_temperature() {
    let scene = Scene::from_toml(SCENE).unwrap();
    let mut engine = Engine::new(&scene).unwrap();
    let mut h = Hist {
        width: 1.0,
        counts: Vec::new(),
        temps: Vec::new(),
    };
    engine.run(&mut h).unwrap();
    let ns = h.counts.len();
    assert!(ns >= 500, "{ns} samples");
    let t_kin = h.temps.iter().sum::<f64>() / ns as f64;
    let (n, mu) = (1000.0, 40.0);
    let width_l = n / mu;
    let nbins = h.counts[0].len();
    // Mean area fraction per bin and its standard error from 10 blocks of samples.
    let blocks = 10;
    let per = ns / blocks;
    let to_nu = std::f64::consts::FRAC_PI_4 / (width_l * h.width);
    let mut mean = vec![0.0; nbins];
    let mut block_means = vec![vec![0.0; nbins]; blocks];
    for (i, c) in h.counts.iter().enumerate().take(per * blocks) {
        for k in 0..nbins {
            let v = c[k] as f64 * to_nu;
            mean[k] += v / (per * blocks) as f64;
            block_means[i / per][k] += v / per as f64;
        }
    }
    let se: Vec<f64> = (0..nbins)
        .map(|k| {
            let var = block_means
                .iter()
                .map(|b| (b[k] - mean[k]).powi(2))
                .sum::<f64>()
                / (blocks - 1) as f64;
            (var / blocks as f64).sqrt()
        })
        .collect();
    let eos = Eos::default();
    let edges: Vec<f64> = (0..=nbins).map(|k| k as f64 * h.width).collect();
    // The first layers crystallise at the floor (rows of L/D = 25 disks pinned by the periodic
    // width: counts per bin do not fluctuate there), which the fluid EOS does not describe.
    // Above z_c the bed is fluid: hydrostatics fixes its profile from T and the mass above
    // z_c alone, i.e. a profile of mu' = (mass above z_c)/(pi/4) layers starting at z_c.
    let z_c = 14.0;
    let kc = (z_c / h.width) as usize;
    let mass_above: f64 = mean[kc..].iter().sum::<f64>() * h.width;
    let mu_above = mass_above / std::f64::consts::FRAC_PI_4;
    let full = Profile::new(&eos, mu, t_kin, 0.5).unwrap();
    let upper = Profile::new(&eos, mu_above, t_kin, z_c).unwrap();
    let (mut model_full, mut model) = (Vec::new(), Vec::new());
    full.bin_means(&edges, &mut model_full);
    upper.bin_means(&edges, &mut model);
    eprintln!(
        "T_kin = {t_kin:.4} (T/T_c = {:.3}); mass above z_c = {z_c}: {mu_above:.3} layers of {mu}",
        t_kin / frostbed::sim::bench::critical_temperature(mu)
    );
    eprintln!(" z_lo  nu_sim    +-se  nu_eos(whole bed)  nu_eos(fluid above z_c)  resid/se");
    let (mut chi2, mut dof, mut worst_rel, mut worst_r) = (0.0, 0, 0.0f64, 0.0f64);
    for k in 0..nbins {
        if mean[k] < 1e-3 && model_full[k] < 1e-3 {
            continue;
        }
        let r = (mean[k] - model[k]) / se[k].max(1e-12);
        eprintln!(
            "{:5.1}  {:.4}  {:.4}  {:.4}  {:.4}  {:+.2}",
            edges[k], mean[k], se[k], model_full[k], model[k], r
        );
        if k >= kc && model[k] > 0.02 {
            chi2 += r * r;
            dof += 1;
            worst_rel = worst_rel.max((mean[k] / model[k] - 1.0).abs());
            worst_r = worst_r.max(r.abs());
        }
    }
    eprintln!(
        "fluid bins compared {dof}, chi2/dof = {:.2}, worst relative residual {worst_rel:.4}",
        chi2 / dof as f64
    );
    assert!(dof >= 20, "{dof} bins");
    // Mass conservation of the histogram itself: every disk is somewhere.
    let total: f64 = mean.iter().sum::<f64>() * h.width;
    assert!(
        (total / (std::f64::consts::FRAC_PI_4 * mu) - 1.0).abs() < 1e-3,
        "histogram mass {total}"
    );
    // Statistical agreement in the fluid: the whole-bed model is off by hundreds of errors in
    // the crystal, the fluid model must sit within the sampling errors.
    assert!(
        chi2 / (dof as f64) < 3.0,
        "chi2/dof = {}",
        chi2 / dof as f64
    );
    assert!(worst_r < 5.0, "worst residual {worst_r} standard errors");
}
