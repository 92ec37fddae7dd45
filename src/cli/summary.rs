//! `frostbed summary`: the built-in default job — theory and profile of the seed's
//! parameter set 5 (mu = 40, m = 8.378e-9 kg, g = 9.81 m/s², D = 2e-4 m) at T = T_c/2.

use super::args::{EosArgs, SiArgs};
use super::output::{out, Format};
use super::{profile, theory};
use anyhow::Result;
use clap::Args;
use frostbed::eos::Eos;
use frostbed::theory::{Critical, NU_TH_DEFAULT};
use frostbed::units::{SiScale, SEED_SET5};

/// Theory and profile summary for the seed's mu = 40 bed.
#[derive(Debug, Args)]
pub struct SummaryCmd {
    /// Temperature as a multiple of T_c.
    #[arg(long = "t-over-tc", default_value_t = 0.5)]
    pub t_over_tc: f64,
    /// Output format.
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
}

pub fn run(cmd: SummaryCmd) -> Result<()> {
    let (m, g, d, mu) = SEED_SET5;
    let s = SiScale::new(m, g, d)?;
    let tc = Critical::new(&Eos::default(), mu, NU_TH_DEFAULT)?.tc_si(&s);
    let si = SiArgs {
        mass: Some(m),
        gravity: Some(g),
        diameter: Some(d),
    };
    let eos = EosArgs {
        eos: Default::default(),
        a: None,
        b: None,
        c1: None,
        c3: None,
        nu_max: None,
        m0: None,
        nu_c: None,
    };
    if cmd.format == Format::Table {
        out(&format!(
            "# Seed parameter set 5: mu = {mu}, m = {m:e} kg, g = {g} m/s^2, D = {d:e} m, T = {} T_c\n\n## Theory\n",
            cmd.t_over_tc
        ));
    }
    theory::run(theory::TheoryCmd {
        mu,
        nu_threshold: None,
        temperature: Some(cmd.t_over_tc * tc),
        si: si.clone(),
        eos: eos.clone(),
        format: cmd.format,
    })?;
    if cmd.format == Format::Table {
        out("\n## Profile (lengths in D)\n");
    }
    profile::run(profile::ProfileCmd {
        mu,
        temperature: Some(cmd.t_over_tc * tc),
        t_over_tc: None,
        si,
        eos,
        z0: 0.5,
        bin_width: Some(2.0),
        z_min: 0.0,
        z_max: None,
        format: cmd.format,
    })
}
