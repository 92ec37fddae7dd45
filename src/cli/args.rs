//! Arguments shared by several subcommands: EOS choice and constants, SI scales.

use anyhow::{bail, Result};
use clap::Args;
use frostbed::eos::{Constants, Eos, Model};
use frostbed::units::SiScale;

/// `--eos` and every EOS constant.
#[derive(Debug, Clone, Args)]
pub struct EosArgs {
    /// EOS model: luding (global, default), henderson, enskog (P4 only) or ideal.
    #[arg(long, default_value = "luding", value_parser = parse_model)]
    pub eos: Model,
    /// Henderson coefficient a in (1 - a nu) [default 7/16].
    #[arg(long = "eos-a", allow_negative_numbers = true)]
    pub a: Option<f64>,
    /// g4 correction coefficient b in b nu^3/(1-nu)^4 [default 1/128].
    #[arg(long = "eos-b", allow_negative_numbers = true)]
    pub b: Option<f64>,
    /// c1 of h(x) = 1 + c1 x + c3 x^3 [default -0.04].
    #[arg(long = "eos-c1", allow_negative_numbers = true)]
    pub c1: Option<f64>,
    /// c3 of h(x) [default 3.25].
    #[arg(long = "eos-c3", allow_negative_numbers = true)]
    pub c3: Option<f64>,
    /// Close packing nu_max [default pi/(2 sqrt 3)].
    #[arg(long = "eos-nu-max", allow_negative_numbers = true)]
    pub nu_max: Option<f64>,
    /// Width m0 of the merging function [default 0.0111].
    #[arg(long = "eos-m0", allow_negative_numbers = true)]
    pub m0: Option<f64>,
    /// Centre nu_c of the merging function (Luding's freezing point) [default 0.699].
    #[arg(long = "eos-nu-c", allow_negative_numbers = true)]
    pub nu_c: Option<f64>,
}

fn parse_model(s: &str) -> Result<Model, String> {
    s.parse()
        .map_err(|e: frostbed::eos::EosError| e.to_string())
}

impl EosArgs {
    /// Build the configured EOS; errors name the flag.
    pub fn build(&self) -> Result<Eos> {
        let d = Constants::default();
        let k = Constants {
            a: self.a.unwrap_or(d.a),
            b: self.b.unwrap_or(d.b),
            c1: self.c1.unwrap_or(d.c1),
            c3: self.c3.unwrap_or(d.c3),
            nu_max: self.nu_max.unwrap_or(d.nu_max),
            m0: self.m0.unwrap_or(d.m0),
            nu_c: self.nu_c.unwrap_or(d.nu_c),
        };
        Eos::new(self.eos, k).map_err(|e| match e {
            frostbed::eos::EosError::InvalidConstant { name, .. } => {
                let flag = format!("--eos-{}", name.replace('_', "-"));
                anyhow::anyhow!("{flag}: {e}")
            }
            other => anyhow::anyhow!("--eos: {other}"),
        })
    }
}

/// `--mass`, `--gravity`, `--diameter`: all three or none.
#[derive(Debug, Clone, Args)]
pub struct SiArgs {
    /// Particle mass m in kg (with --gravity and --diameter: SI input/output).
    #[arg(long, allow_negative_numbers = true)]
    pub mass: Option<f64>,
    /// Gravitational acceleration g in m/s^2.
    #[arg(long, allow_negative_numbers = true)]
    pub gravity: Option<f64>,
    /// Disk diameter D in m.
    #[arg(long, allow_negative_numbers = true)]
    pub diameter: Option<f64>,
}

impl SiArgs {
    /// The scales, if all three flags were given.
    pub fn scale(&self) -> Result<Option<SiScale>> {
        match (self.mass, self.gravity, self.diameter) {
            (None, None, None) => Ok(None),
            (Some(m), Some(g), Some(d)) => {
                for (flag, v) in [("--mass", m), ("--gravity", g), ("--diameter", d)] {
                    positive(flag, v)?;
                }
                Ok(Some(SiScale::new(m, g, d)?))
            }
            _ => {
                let missing: Vec<&str> = [
                    ("--mass", self.mass),
                    ("--gravity", self.gravity),
                    ("--diameter", self.diameter),
                ]
                .iter()
                .filter(|(_, v)| v.is_none())
                .map(|(f, _)| *f)
                .collect();
                bail!(
                    "{}: SI units need all of --mass, --gravity and --diameter",
                    missing.join(", ")
                )
            }
        }
    }
}

/// Check that a flag's value is finite and > 0.
pub fn positive(flag: &str, v: f64) -> Result<f64> {
    if !(v.is_finite() && v > 0.0) {
        bail!("{flag} = {v}: must be a finite number > 0");
    }
    Ok(v)
}

/// A count flag's parser: 1 or more (a count of 0 would divide by zero or time nothing).
pub fn at_least_one() -> clap::builder::RangedU64ValueParser<usize> {
    clap::builder::RangedU64ValueParser::<usize>::new().range(1..)
}
