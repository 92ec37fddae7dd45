//! `frostbed report`: the store's stage tables as `OUT/index.html` with SVG figures
//! (library: [`frostbed::report`]). Prints the figures written, the notes (what is not
//! shown and why) and the page's path.

use std::path::PathBuf;

use clap::Args;
use frostbed::report::{write_report, Density, ReportOptions};
use serde_json::Value;

use super::output::{emit, Format, Table};
use super::store_args::StoreArgs;

/// Write an HTML report with SVG figures of the stage tables.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Output directory (created if needed): index.html and one SVG per figure.
    #[arg(long, default_value = "report", value_name = "DIR")]
    pub out: PathBuf,
    /// At most this many profile-fit figures, spread over temperature.
    #[arg(long, default_value_t = 12, value_name = "N")]
    pub max_runs: usize,
    /// Show this settings id where a stage table holds several (repeatable).
    #[arg(long = "settings", value_name = "ID")]
    pub settings: Vec<String>,
    /// Run of the bed figure [default: the coldest run below T_c].
    #[arg(long, value_name = "ID")]
    pub snapshot_run: Option<String>,
    /// Draw centre counts in the profile figures instead of slice-area fractions (the
    /// default; profiles binned without --area have centre counts only).
    #[arg(long)]
    pub centres: bool,
    /// Link to the repository's docs/ from the page (relative to the output directory).
    #[arg(long, default_value = "../docs", value_name = "HREF")]
    pub docs_href: String,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    #[command(flatten)]
    pub store: StoreArgs,
}

/// Run `report`.
pub fn run(a: ReportArgs) -> anyhow::Result<()> {
    let store = a.store.open()?;
    let opts = ReportOptions {
        max_profile_runs: a.max_runs,
        settings: a.settings.clone(),
        snapshot_run: a.snapshot_run.clone(),
        docs_href: a.docs_href.clone(),
        runs: Vec::new(),
        density: if a.centres {
            Density::Centres
        } else {
            Density::Area
        },
    };
    let s = write_report(&store, &a.out, &opts)?;
    for n in &s.notes {
        diag!("note: {n}");
    }
    let mut t = Table::new(&["file", "kind", "subject"]);
    for f in &s.figures {
        t.push(vec![
            Value::from(f.file.clone()),
            Value::from(f.kind.clone()),
            Value::from(f.subject.clone()),
        ]);
    }
    let settings: Vec<Value> = s
        .settings
        .iter()
        .map(|x| {
            serde_json::json!({"table": x.table, "scope": x.scope, "settings_id": x.id,
                               "rows": x.rows, "ids_present": x.ids_present})
        })
        .collect();
    let summary = [
        ("index", Value::from(s.index.display().to_string())),
        ("store", Value::from(s.store.display().to_string())),
        ("figures_written", Value::from(s.figures.len())),
        ("notes", Value::from(s.notes.len())),
    ];
    match a.format {
        Format::Json => {
            let mut all: Vec<(&str, Value)> = summary.to_vec();
            all.push(("settings", Value::Array(settings)));
            all.push(("note_texts", Value::from(s.notes.clone())));
            emit(a.format, &all, Some(("figures", &t)));
        }
        _ => emit(a.format, &summary, Some(("figures", &t))),
    }
    Ok(())
}
