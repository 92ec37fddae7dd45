//! `frostbed runs` lists the catalog; `frostbed runs show RUN` shows one run;
//! `frostbed runs compact` compacts the catalog ([`frostbed::store::compact`]).

use std::path::PathBuf;

use clap::{Args, Subcommand};

use super::query::{emit, Format};
use super::store_args::StoreArgs;

/// List the runs in the catalog, or show one.
#[derive(Debug, Args)]
pub struct RunsArgs {
    #[command(subcommand)]
    pub command: Option<RunsCommand>,
    /// Output format of the list.
    #[arg(long, value_enum, default_value_t = Format::Table, global = true)]
    pub format: Format,
    /// Write the list to this file instead of standard output (needed by --format parquet).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub store: StoreArgs,
}

/// `runs` subcommands.
#[derive(Debug, Subcommand)]
pub enum RunsCommand {
    /// Show every field of one run (JSON with --format json).
    Show {
        /// The run id.
        run: String,
    },
    /// Fold the catalog's per-run entry files into its checkpoint now (frostbed also
    /// does this by itself once a few hundred have accumulated).
    Compact,
}

/// Run `runs`.
pub fn run(args: RunsArgs) -> anyhow::Result<()> {
    let store = args.store.open_existing()?;
    match args.command {
        None => {
            let df = store.query(
                "SELECT run, status, source_kind, source_format, param_set, n_particles, mu, boundary, \
                 temperature, n_snapshots, n_rows, created_at FROM runs ORDER BY created_unix_ms, run",
            )?;
            emit(df, args.format, args.out.as_deref())
        }
        Some(RunsCommand::Compact) => {
            match store.compact()? {
                Some(c) => println!(
                    "runs compact: {} entries folded into the checkpoint ({} runs), {} left (being written)",
                    c.folded, c.rows, c.kept
                ),
                None => println!(
                    "runs compact: nothing folded (no entry file, or another process is compacting)"
                ),
            }
            Ok(())
        }
        Some(RunsCommand::Show { run }) => {
            if matches!(args.format, Format::Csv | Format::Parquet) || args.out.is_some() {
                anyhow::bail!(
                    "runs show: --format csv|parquet and --out are for the list; one run is \
                     shown as text or with --format json"
                );
            }
            let e = store.run(&run)?;
            if args.format == Format::Json {
                println!("{}", serde_json::to_string_pretty(&e)?);
                return Ok(());
            }
            let mut v = serde_json::to_value(&e)?;
            if let Some(obj) = v.as_object_mut() {
                // Show every parameter (N, D, m, g, L, mu, units, …), not only the extras.
                obj.insert("params".into(), serde_json::to_value(e.all_params())?);
                if let Some(serde_json::Value::Object(sc)) = obj.remove("scales") {
                    for (k, val) in sc {
                        obj.insert(k, val);
                    }
                }
            }
            if let serde_json::Value::Object(map) = v {
                for (k, val) in map {
                    match (k.as_str(), &val) {
                        ("params", serde_json::Value::Array(ps)) => {
                            println!("params:");
                            for p in ps {
                                let get = |f: &str| p.get(f).cloned().unwrap_or_default();
                                let si = match get("si") {
                                    serde_json::Value::Null => "-".to_string(),
                                    s => format!("{s} {}", get("si_unit").as_str().unwrap_or("")),
                                };
                                println!(
                                    "  {:<16} {} {}  (SI: {si})",
                                    get("name").as_str().unwrap_or(""),
                                    get("reduced"),
                                    get("reduced_unit").as_str().unwrap_or("")
                                );
                            }
                        }
                        (_, serde_json::Value::String(s)) => println!("{k}: {s}"),
                        _ => println!("{k}: {val}"),
                    }
                }
            }
            Ok(())
        }
    }
}
