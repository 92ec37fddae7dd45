//! The report step of `frostbed run`: when its inputs changed (a stamp of them), and
//! where its page links the project's docs.

use std::collections::BTreeSet;
use std::path::Path;

use anyhow::Result;
use frostbed::stages;
use frostbed::store::Store;
use serde_json::json;

/// Identity of the report's inputs: every stage-table file name, the settings shown and the
/// runs it covers.
pub fn report_stamp(store: &Store, settings: &[String], runs: &BTreeSet<String>) -> Result<String> {
    let mut names = Vec::new();
    for t in ["profiles", "fits", "frozen", "regressions"] {
        for (f, _) in frostbed::store::read::table_files(&store.table_dir(t))? {
            names.push(
                f.strip_prefix(store.root())
                    .unwrap_or(&f)
                    .display()
                    .to_string(),
            );
        }
    }
    names.sort();
    Ok(stages::settings_key(
        "report",
        &json!({"files": names, "settings": settings, "runs": runs,
                "code": frostbed::version::CODE}),
    ))
}

/// Where the report links the project's docs: `../docs` for a report beside them (the
/// README's `report/`), else the absolute path of the `docs/` beside the pipeline's
/// `pipelines/` folder, if there is one.
pub fn docs_href(pipeline: &Path, report_dir: &Path) -> String {
    let docs = std::fs::canonicalize(pipeline)
        .ok()
        .and_then(|p| Some(p.parent()?.parent()?.join("docs")))
        .filter(|d| d.is_dir());
    // The report directory's parent, resolved as the docs are (it need not exist yet).
    let parent = std::path::absolute(report_dir)
        .ok()
        .and_then(|r| std::fs::canonicalize(r.parent()?).ok());
    match (docs, parent) {
        (Some(d), Some(p)) if Some(p.as_path()) != d.parent() => d.display().to_string(),
        _ => "../docs".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::docs_href;

    #[test]
    fn the_report_links_the_docs_beside_the_pipelines_from_anywhere() {
        let root = std::env::temp_dir().join(format!("frostbed-docs-href-{}", std::process::id()));
        let repo = root.join("repo");
        std::fs::create_dir_all(repo.join("pipelines")).unwrap();
        std::fs::create_dir_all(repo.join("docs")).unwrap();
        std::fs::create_dir_all(root.join("elsewhere")).unwrap();
        let pipe = repo.join("pipelines").join("p.toml");
        std::fs::write(&pipe, "").unwrap();
        assert_eq!(docs_href(&pipe, &repo.join("report")), "../docs");
        let docs = std::fs::canonicalize(repo.join("docs")).unwrap();
        assert_eq!(
            docs_href(&pipe, &root.join("elsewhere").join("report")),
            docs.display().to_string()
        );
        // Without a docs/ beside the pipelines, the default.
        std::fs::remove_dir_all(repo.join("docs")).unwrap();
        assert_eq!(
            docs_href(&pipe, &root.join("elsewhere").join("r")),
            "../docs"
        );
        std::fs::remove_dir_all(&root).ok();
    }
}
