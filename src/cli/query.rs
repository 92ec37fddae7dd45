//! `frostbed query "SQL"`: polars SQL over every table of the store, each registered
//! by its name (`runs`, `snapshots`, `summary`, and stage tables as they appear). The
//! text forms of the result are [`frostbed::store::render`]'s.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use frostbed::store::render::{self, TextFormat};
use polars::prelude::{DataFrame, ParquetCompression, ParquetWriter};

use super::store_args::StoreArgs;

/// Output formats of a query.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Aligned text table.
    Table,
    /// CSV with a header.
    Csv,
    /// JSON array of row objects.
    Json,
    /// Parquet (zstd); needs --out.
    Parquet,
}

/// Run a SQL query over the store.
#[derive(Debug, Args)]
pub struct QueryArgs {
    /// The query, e.g. "SELECT run, count(*) AS n FROM snapshots GROUP BY run".
    pub sql: String,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Write to this file instead of standard output.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub store: StoreArgs,
}

/// Write a frame in a text format (`Table`, `Csv`, `Json`; `Parquet` is written as a table).
pub fn write_text(df: &DataFrame, format: Format, w: &mut dyn Write) -> anyhow::Result<()> {
    let f = match format {
        Format::Csv => TextFormat::Csv,
        Format::Json => TextFormat::Json,
        Format::Table | Format::Parquet => TextFormat::Table,
    };
    Ok(render::write_text(df, f, w)?)
}

/// Write a frame to `out` (or stdout) in `format`. A regular `out` file is written under
/// a temporary name and renamed into place when complete, so a failed write (a full disk,
/// a size limit) leaves no partial file and any previous file as it was; a special file
/// (`/dev/stdout`, a pipe) is written directly.
pub fn emit(
    mut df: DataFrame,
    format: Format,
    out: Option<&std::path::Path>,
) -> anyhow::Result<()> {
    if format == Format::Parquet && out.is_none() {
        anyhow::bail!("--format parquet needs --out FILE");
    }
    let write = |w: &mut dyn Write, df: &mut DataFrame| -> anyhow::Result<()> {
        if format == Format::Parquet {
            ParquetWriter::new(w)
                .with_compression(ParquetCompression::Zstd(None))
                .finish(df)?;
        } else {
            write_text(df, format, w)?;
        }
        Ok(())
    };
    match out {
        Some(path) => {
            let ctx = || format!("--out {}: cannot write it", path.display());
            let special = std::fs::metadata(path).is_ok_and(|m| !m.is_file());
            if special {
                let f = std::fs::OpenOptions::new()
                    .write(true)
                    .open(path)
                    .with_context(ctx)?;
                let mut w = std::io::BufWriter::new(f);
                write(&mut w, &mut df).with_context(ctx)?;
                w.flush().with_context(ctx)?;
            } else {
                let abs = std::path::absolute(path).with_context(ctx)?;
                let mut f = frostbed::store::atomic::AtomicFile::create(&abs).with_context(ctx)?;
                let mut w = f.take_writer();
                write(&mut w, &mut df).with_context(ctx)?;
                f.commit_with(w, true).with_context(ctx)?;
            }
        }
        None => {
            let stdout = std::io::stdout();
            let mut w = std::io::BufWriter::new(stdout.lock());
            write(&mut w, &mut df)?;
            w.flush()?;
        }
    }
    Ok(())
}

/// Run `query`.
pub fn run(args: QueryArgs) -> anyhow::Result<()> {
    let store = args.store.open_existing()?;
    let df = store.query(&args.sql)?;
    emit(df, args.format, args.out.as_deref())
}
