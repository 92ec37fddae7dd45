//! `frostbed profile`: the density profile of a bed, point values and bin means.

use super::args::{positive, EosArgs, SiArgs};
use super::output::{emit, num, Format, Table};
use anyhow::{bail, Context, Result};
use clap::Args;
use frostbed::profile::Profile;
use frostbed::theory::{Critical, NU_TH_DEFAULT};
use serde_json::Value;

/// Most rows a profile prints.
const MAX_ROWS: f64 = 1e6;
/// The default bin width gives at most this many rows.
const DEFAULT_ROWS: f64 = 250.0;

/// Density profile nu(z) of a bed of mu layers.
#[derive(Debug, Args)]
pub struct ProfileCmd {
    /// Layers mu = N D / L.
    #[arg(long, allow_negative_numbers = true)]
    pub mu: f64,
    /// Temperature: reduced T* = T/(m g D), or in J when the SI flags are given.
    #[arg(
        long,
        allow_negative_numbers = true,
        required_unless_present = "t_over_tc",
        conflicts_with = "t_over_tc"
    )]
    pub temperature: Option<f64>,
    /// Temperature as a multiple of T_c (of the chosen EOS, threshold pi/4).
    #[arg(long = "t-over-tc", allow_negative_numbers = true)]
    pub t_over_tc: Option<f64>,
    #[command(flatten)]
    pub si: SiArgs,
    #[command(flatten)]
    pub eos: EosArgs,
    /// Height of the lowest disk centres, in D [default 0.5].
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.5)]
    pub z0: f64,
    /// Bin width in D [default: the smallest 1, 2 or 5 x 10^k giving at most 250 rows].
    #[arg(long = "bin-width", allow_negative_numbers = true)]
    pub bin_width: Option<f64>,
    /// Bottom of the height range in D [default 0, the floor].
    #[arg(long = "z-min", allow_negative_numbers = true, default_value_t = 0.0)]
    pub z_min: f64,
    /// Top of the height range in D [default: where the mass above falls to 1e-6 of the total].
    #[arg(long = "z-max", allow_negative_numbers = true)]
    pub z_max: Option<f64>,
    /// Output format.
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
}

/// Smallest of 1, 2, 5 × 10^k that is ≥ `x`.
fn nice_ceil(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|w| *w >= x * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

pub fn run(cmd: ProfileCmd) -> Result<()> {
    positive("--mu", cmd.mu)?;
    if !(cmd.z0.is_finite() && cmd.z0 >= 0.0) {
        bail!("--z0 = {}: must be a finite number >= 0", cmd.z0);
    }
    let eos = cmd.eos.build()?;
    let si = cmd.si.scale()?;
    let t_red = match (cmd.temperature, cmd.t_over_tc) {
        (Some(t), _) => {
            positive("--temperature", t)?;
            si.map_or(t, |s| s.temperature_to_reduced(t))
        }
        (None, Some(r)) => {
            positive("--t-over-tc", r)?;
            let c = Critical::new(&eos, cmd.mu, NU_TH_DEFAULT)?;
            r * c.tc_reduced
        }
        (None, None) => bail!("--temperature: required (or give --t-over-tc)"),
    };
    positive("--temperature (reduced)", t_red)?;
    let prof = Profile::new(&eos, cmd.mu, t_red, cmd.z0).context("--temperature")?;
    let z_min = cmd.z_min;
    if !(z_min.is_finite() && z_min >= 0.0) {
        bail!("--z-min = {z_min}: must be a finite number >= 0");
    }
    let z_max = match cmd.z_max {
        Some(z) => {
            if !(z.is_finite() && z > z_min) {
                bail!("--z-max = {z}: must be a finite number > --z-min ({z_min})");
            }
            z
        }
        None => prof
            .default_top()
            .context("--temperature")?
            .max(z_min + f64::EPSILON),
    };
    let span = z_max - z_min;
    let w = match cmd.bin_width {
        Some(w) => positive("--bin-width", w)?,
        None => nice_ceil(span / DEFAULT_ROWS),
    };
    // A last bin may be partial up to z_max; a rounding sliver does not add a row.
    let n = (span / w * (1.0 - 1e-12)).ceil().max(1.0);
    if n > MAX_ROWS {
        bail!("--bin-width = {w}: gives {n} rows from z = {z_min} to {z_max}; at most {MAX_ROWS} are allowed");
    }
    let n = n as usize;
    let edges: Vec<f64> = (0..=n).map(|i| z_min + i as f64 * w).collect();
    // Halves first: e[0] + e[1] overflows for edges above f64::MAX/2 (a bed at T* ~ 1e307).
    let centres: Vec<f64> = edges.windows(2).map(|e| 0.5 * e[0] + 0.5 * e[1]).collect();
    let mut means = Vec::new();
    prof.bin_means(&edges, &mut means);
    let mut point = vec![0.0; n];
    prof.nu_at_sorted(&centres, &mut point);
    let mut cols = vec!["z", "nu", "z_lo", "z_hi", "nu_bin"];
    if si.is_some() {
        cols.push("z_m");
    }
    let mut t = Table::new(&cols);
    for i in 0..n {
        let mut row = vec![
            num(centres[i]),
            num(point[i]),
            num(edges[i]),
            num(edges[i + 1]),
            num(means[i]),
        ];
        if let Some(s) = &si {
            row.push(num(s.length_to_si(centres[i])));
        }
        t.push(row);
    }
    let mut summary: Vec<(&str, Value)> = vec![
        ("eos", Value::from(eos.model().name())),
        ("mu", num(cmd.mu)),
        ("temperature_reduced", num(t_red)),
        ("nu0", num(prof.nu0())),
        ("gap0", num(prof.gap0())),
        ("z0", num(cmd.z0)),
        ("bin_width", num(w)),
        ("z_max", num(edges[n])),
    ];
    if let Some(s) = &si {
        summary.push(("temperature", num(s.temperature_to_si(t_red))));
        summary.push(("diameter_m", num(s.diameter_m)));
    }
    emit(cmd.format, &summary, Some(("rows", &t)));
    Ok(())
}
