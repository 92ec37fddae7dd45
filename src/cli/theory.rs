//! `frostbed theory`: `T_c`, `h0`, the frozen-layer slope and `zeta_f`.

use super::args::{positive, EosArgs, SiArgs};
use super::output::{emit, num, Format};
use anyhow::{bail, Context, Result};
use clap::Args;
use frostbed::theory::{Critical, NU_TH_DEFAULT};
use serde_json::Value;

/// Critical temperature and frozen layers of a bed.
#[derive(Debug, Args)]
pub struct TheoryCmd {
    /// Layers mu = N D / L.
    #[arg(long, allow_negative_numbers = true)]
    pub mu: f64,
    /// Threshold floor density nu_th defining T_c [default pi/4, square packing].
    #[arg(long = "nu-threshold", allow_negative_numbers = true)]
    pub nu_threshold: Option<f64>,
    /// Temperature for zeta_f: reduced T* = T/(m g D), or in J when the SI flags are given.
    #[arg(long, allow_negative_numbers = true)]
    pub temperature: Option<f64>,
    #[command(flatten)]
    pub si: SiArgs,
    #[command(flatten)]
    pub eos: EosArgs,
    /// Output format.
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
}

pub fn run(cmd: TheoryCmd) -> Result<()> {
    positive("--mu", cmd.mu)?;
    let eos = cmd.eos.build()?;
    let si = cmd.si.scale()?;
    let nu_th = cmd.nu_threshold.unwrap_or(NU_TH_DEFAULT);
    if !(nu_th.is_finite() && nu_th > 0.0 && nu_th < eos.nu_top()) {
        bail!(
            "--nu-threshold = {nu_th}: must be in (0, {}) for the {} EOS",
            eos.nu_top(),
            eos.model()
        );
    }
    let c = Critical::new(&eos, cmd.mu, nu_th).context("--nu-threshold")?;
    let mut out: Vec<(&str, Value)> = vec![
        ("eos", Value::from(eos.model().name())),
        ("mu", num(cmd.mu)),
        ("nu_threshold", num(nu_th)),
        ("h0", num(c.h0)),
        ("tc_reduced", num(c.tc_reduced)),
        ("slope_reduced", num(c.slope_reduced)),
    ];
    match &si {
        Some(s) => {
            out.push(("tc", num(c.tc_si(s))));
            out.push(("slope", num(c.slope_si(s))));
            out.push(("energy_unit_j", num(s.energy_j())));
        }
        None => out.push(("slope", num(c.slope_reduced))),
    }
    if let Some(t) = cmd.temperature {
        positive("--temperature", t)?;
        let t_red = si.map_or(t, |s| s.temperature_to_reduced(t));
        out.push(("temperature_reduced", num(t_red)));
        out.push(("t_over_tc", num(t_red / c.tc_reduced)));
        out.push(("zeta_f", num(c.zeta_f(t_red))));
    }
    emit(cmd.format, &out, None);
    Ok(())
}
