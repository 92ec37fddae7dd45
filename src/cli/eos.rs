//! `frostbed eos`: the EOS terms at given area fractions.

use super::args::EosArgs;
use super::output::{emit, num, Format, Table};
use anyhow::{bail, Result};
use clap::Args;
use frostbed::eos::Model;
use serde_json::Value;

/// Evaluate an equation of state.
#[derive(Debug, Args)]
pub struct EosCmd {
    /// Area fraction(s) nu, comma-separated or repeated.
    #[arg(long, allow_negative_numbers = true, required = true, value_delimiter = ',', num_args = 1..)]
    pub nu: Vec<f64>,
    #[command(flatten)]
    pub eos: EosArgs,
    /// Output format.
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
}

pub fn run(cmd: EosCmd) -> Result<()> {
    let eos = cmd.eos.build()?;
    let luding = eos.model() == Model::Luding;
    let mut t = Table::new(&["nu", "Z", "dZ_dnu", "pressure", "F", "P4", "P_dense", "m"]);
    for &nu in &cmd.nu {
        if !(nu.is_finite() && nu > 0.0 && nu < eos.nu_top()) {
            bail!(
                "--nu = {nu}: must be in (0, {}) for the {} EOS",
                eos.nu_top(),
                eos.model()
            );
        }
        let e = eos.eval(&eos.point(nu)?);
        let (pd, m) = if luding {
            (num(eos.p_dense(nu)), num(eos.merge(nu)))
        } else {
            (Value::Null, Value::Null)
        };
        t.push(vec![
            num(nu),
            num(e.z),
            num(e.dz),
            num(e.pressure),
            num(e.f),
            num(eos.p4(nu)),
            pd,
            m,
        ]);
    }
    emit(
        cmd.format,
        &[("eos", Value::from(eos.model().name()))],
        Some(("rows", &t)),
    );
    Ok(())
}
