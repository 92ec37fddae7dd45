//! `frostbed append FILE… [--run-meta META.toml | flags]`: import snapshot data
//! (Parquet in our schema, CSV with a header, LAMMPS text dumps) as runs.

use std::path::PathBuf;

use clap::Args;
use frostbed::store::ingest::{self, InputFormat, RunMeta};
use frostbed::store::WriterOptions;

use super::store_args::StoreArgs;

/// Append snapshot files to the store; each file becomes one imported run.
///
/// Everything is validated before anything is written; the append is all-or-none.
/// Appending data that is already present (same content hash) does nothing.
#[derive(Debug, Args)]
pub struct AppendArgs {
    /// Input files (.parquet, .csv, .dump/.lammpstrj).
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// Run metadata file (TOML); flags override it.
    #[arg(long, value_name = "META.toml")]
    pub run_meta: Option<PathBuf>,
    /// Run id [default: imp-<content hash>].
    #[arg(long)]
    pub run: Option<String>,
    /// Parameter-set label, e.g. table1-set1.
    #[arg(long)]
    pub param_set: Option<String>,
    /// Producing code, e.g. "LAMMPS 2Aug2023".
    #[arg(long)]
    pub source_code: Option<String>,
    /// Units of the input values: reduced (D, sqrt(D/g), sqrt(gD)) or si.
    #[arg(long, value_parser = ["reduced", "si"])]
    pub units: Option<String>,
    /// Disk diameter D, m.
    #[arg(long, value_name = "M")]
    pub diameter: Option<f64>,
    /// Disk mass m, kg.
    #[arg(long, value_name = "KG")]
    pub mass: Option<f64>,
    /// Gravity g, m/s^2.
    #[arg(long, value_name = "M_S2")]
    pub gravity: Option<f64>,
    /// Bed width L, in D.
    #[arg(long, value_name = "D")]
    pub width: Option<f64>,
    /// Bed width L, in m.
    #[arg(long, value_name = "M")]
    pub width_m: Option<f64>,
    /// Layers mu = N D / L (sets L from N).
    #[arg(long)]
    pub mu: Option<f64>,
    /// Side boundary [default: periodic, or the LAMMPS box flags].
    #[arg(long, value_parser = ["periodic", "walls"])]
    pub boundary: Option<String>,
    /// Ceiling height, in D.
    #[arg(long, value_name = "D")]
    pub ceiling: Option<f64>,
    /// Particle restitution.
    #[arg(long)]
    pub restitution: Option<f64>,
    /// Nominal temperature T* = T/(m g D).
    #[arg(long)]
    pub temperature: Option<f64>,
    /// RNG seed of the producing run.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Time per LAMMPS step (input time units), when the dump has no ITEM: TIME.
    #[arg(long)]
    pub lammps_dt: Option<f64>,
    /// Tolerance of the box and overlap checks, in D [default: 1e-6].
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Also check that no two disks overlap.
    #[arg(long)]
    pub check_overlap: bool,
    /// Input format [default: from the extension].
    #[arg(long, value_parser = ["parquet", "csv", "lammps"])]
    pub format: Option<String>,
    #[command(flatten)]
    pub store: StoreArgs,
}

/// Run `append`.
pub fn run(args: AppendArgs) -> anyhow::Result<()> {
    let store = args.store.open()?;
    let base = match &args.run_meta {
        Some(p) => RunMeta::from_file(p)?,
        None => RunMeta::default(),
    };
    let format = args.format.as_deref().map(|f| match f {
        "parquet" => InputFormat::Parquet,
        "csv" => InputFormat::Csv,
        _ => InputFormat::Lammps,
    });
    let flags = RunMeta {
        run: args.run,
        param_set: args.param_set,
        source_code: args.source_code,
        units: args.units,
        diameter_m: args.diameter,
        mass_kg: args.mass,
        gravity_m_s2: args.gravity,
        width: args.width,
        width_m: args.width_m,
        mu: args.mu,
        boundary: args.boundary,
        ceiling: args.ceiling,
        restitution: args.restitution,
        temperature: args.temperature,
        seed: args.seed,
        lammps_dt: args.lammps_dt,
        tolerance: args.tolerance,
        check_overlap: args.check_overlap.then_some(true),
        format,
        ..RunMeta::default()
    };
    let meta = base.merged(flags);
    let outcomes = ingest::append(&store, &args.files, &meta, WriterOptions::from_env())?;
    for o in outcomes {
        if o.already_present {
            println!(
                "already present: {} is run {} ({}); nothing appended",
                o.path.display(),
                o.run,
                o.content_hash
            );
        } else {
            println!(
                "appended {} as run {}: {} rows, {} snapshots ({})",
                o.path.display(),
                o.run,
                o.rows,
                o.snapshots,
                o.content_hash
            );
        }
    }
    Ok(())
}
