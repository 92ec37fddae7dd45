//! `frostbed report`: a store of synthetic runs (two parameter sets with SI scales, runs
//! below and above T_c) through every stage, then the report through the library and
//! the CLI. Checks that every image the page references exists and is an SVG with its
//! axis labels, that the model curves are the fitted ones (their χ² equals the stored
//! one), that the bed figure draws every disk, and that missing tables give notes, not
//! failures.

use std::path::{Path, PathBuf};

use frostbed::eos::{Eos, Model};
use frostbed::report::data::load;
use frostbed::report::figures::model_curve;
use frostbed::report::whole_bed::continue_fit;
use frostbed::report::{write_report, ReportError, ReportOptions};
use frostbed::stages::bin::{bin_run, BinSettings};
use frostbed::stages::fit::{fit_run, fit_run_incremental, FitSettings, DEFAULT_MODELS};
use frostbed::stages::frozen::{frozen_run, FrozenSettings};
use frostbed::stages::synthetic::{write_run, SyntheticSpec};
use frostbed::stages::{f64_col, regress, str_col, Selection};
use frostbed::store::{Scales, Store};
use frostbed::theory::{Critical, NU_TH_DEFAULT};

use super::common::{frostbed, frostbed_json};

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("frostbed-report-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn tc40() -> f64 {
    Critical::new(&Eos::with_model(Model::Luding), 40.0, NU_TH_DEFAULT)
        .unwrap()
        .tc_reduced
}

/// Synthetic runs: (id, set, T/T_c, disk mass in kg or none), 40 snapshots 5 sqrt(D/g)
/// apart (4 cage-test windows of 50).
fn synthetic_store(root: &Path, runs: &[(&str, &str, f64, Option<f64>)], stages: usize) -> Store {
    let store = Store::open(root).unwrap();
    let eos = Eos::with_model(Model::Luding);
    for (k, &(run, set, f, mass)) in runs.iter().enumerate() {
        let spec = SyntheticSpec {
            n: 1000,
            mu: 40.0,
            t: f * tc40(),
            snapshots: 40,
            dt: 5.0,
            seed: 100 + k as u64,
            pool: None,
            param_set: Some(set.into()),
        };
        let mut e = write_run(&store, run, &spec, &eos).unwrap();
        if let Some(m) = mass {
            e.scales = Scales {
                diameter_m: Some(2e-4),
                mass_kg: Some(m),
                gravity_m_s2: Some(9.81),
            };
            store.put_run(&e).unwrap();
        }
    }
    for e in store.runs().unwrap() {
        // As `frostbed run` does: the fluid window fitted to the centre counts of a
        // binning that also has slice areas, and the whole bed (the pipeline's
        // `[compare]`) fitted to slice areas in 4 D bins.
        let fine = BinSettings {
            area: true,
            ..Default::default()
        };
        let wide = BinSettings {
            width: 4.0,
            area: true,
            ..Default::default()
        };
        let mut keys = (String::new(), String::new());
        if stages >= 1 {
            keys.0 = bin_run(&store, &e, &fine).unwrap().key;
            keys.1 = bin_run(&store, &e, &wide).unwrap().key;
        }
        if stages >= 2 {
            fit_run_incremental(&store, &e, &FitSettings::default(), Some(&keys.0), false).unwrap();
            let bed = FitSettings::bed(DEFAULT_MODELS.to_vec());
            fit_run_incremental(&store, &e, &bed, Some(&keys.1), false).unwrap();
        }
        if stages >= 3 {
            frozen_run(&store, &e, &FrozenSettings::default()).unwrap();
        }
    }
    if stages >= 4 {
        regress::regress(&store, &Selection::default()).unwrap();
    }
    store
}

/// The `src` of every `<img>` of a page.
fn images(html: &str) -> Vec<String> {
    html.split("<img src=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap().to_string())
        .collect()
}

/// Read an SVG and check it minimally: one `<svg …>` root, closed, with these texts.
fn check_svg(path: &Path, texts: &[&str]) -> String {
    let s = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(s.starts_with("<svg "), "{}: not an SVG", path.display());
    assert!(s.contains("xmlns=\"http://www.w3.org/2000/svg\""));
    assert!(
        s.trim_end().ends_with("</svg>"),
        "{}: not closed",
        path.display()
    );
    assert_eq!(s.matches("<svg").count(), 1);
    assert_eq!(s.matches("<text").count(), s.matches("</text>").count());
    for t in texts {
        assert!(s.contains(t), "{}: no text `{t}`", path.display());
    }
    s
}

/// Three runs below `T_c` per set: a line through fewer has no error and is not drawn.
const RUNS: [(&str, &str, f64, Option<f64>); 7] = [
    ("a-050", "set-a", 0.5, Some(8.378e-9)),
    ("a-075", "set-a", 0.75, Some(8.378e-9)),
    ("a-062", "set-a", 0.625, Some(8.378e-9)),
    ("a-130", "set-a", 1.3, Some(8.378e-9)),
    ("b-050", "set-b", 0.5, Some(4.189e-9)),
    ("b-075", "set-b", 0.75, Some(4.189e-9)),
    ("b-062", "set-b", 0.625, Some(4.189e-9)),
];

#[test]
fn report_of_a_full_store_references_only_well_formed_svgs() {
    let dir = temp_dir("full");
    let root = dir.join("store");
    let store = synthetic_store(&root, &RUNS, 4);
    let out = dir.join("report");
    let s = write_report(&store, &out, &ReportOptions::default()).unwrap();
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert_eq!(s.index, out.join("index.html"));

    // Every referenced image exists and is an SVG with its axis labels and units.
    let imgs = images(&html);
    assert_eq!(imgs.len(), s.figures.len());
    let kinds = |k: &str| s.figures.iter().filter(|f| f.kind == k).count();
    assert_eq!(kinds("profile-fit"), RUNS.len());
    // The seed's Fig. 1 for every run with a bed-window fit.
    assert_eq!(kinds("whole-bed"), RUNS.len());
    assert_eq!(kinds("zeta-vs-t"), 2);
    assert_eq!(kinds("bed"), 1);
    assert_eq!(kinds("tfit-vs-tkin"), 1);
    assert_eq!(kinds("tc-vs-energy"), 1);
    for (src, f) in imgs.iter().zip(&s.figures) {
        assert_eq!(src, &f.file);
        let labels: &[&str] = match f.kind.as_str() {
            "profile-fit" => &[
                "height z (D)",
                // Slice-area fractions by default.
                "area fraction ν, disk slices (1)",
                "global EOS (Luding)",
                "Enskog (P4 only)",
                "ideal gas",
                "fit window",
            ],
            "whole-bed" => &[
                "height z (D)",
                "area fraction ν, disk slices (1)",
                "measured − model (1)",
                "global EOS (Luding)",
                "Enskog (P4 only)",
                "ideal gas",
                "close packing",
                "bed window",
            ],
            "zeta-vs-t" => &[
                "temperature T_fit (m g D)",
                "frozen layers ζ_f (layers)",
                "theory μ (1 − T/T_c)",
                "OLS mobility",
                "Eq. 16 at T_kin (measure eq16, t_source fit: not a count)",
            ],
            "bed" => &[
                "horizontal position x (D)",
                "height z (D)",
                "frozen (",
                "mobile (",
            ],
            "tfit-vs-tkin" => &[
                "kinetic temperature T_kin (m g D)",
                "fitted temperature T_fit (m g D)",
                "identity",
            ],
            "tc-vs-energy" => &[
                "energy unit m g D (J)",
                "critical temperature T_c (J)",
                "theory T_c",
            ],
            k => panic!("unknown kind {k}"),
        };
        let svg = check_svg(&out.join(src), labels);
        if f.kind == "bed" {
            // Every disk twice (fill and outline) plus two legend keys, all of one radius.
            assert!(
                f.subject.ends_with("-050"),
                "the coldest run below T_c: {}",
                f.subject
            );
            assert_eq!(svg.matches("<circle").count(), 2 * 1000 + 2);
        }
    }
    // The summary panel comes first, before every figure; the provenance (the store and
    // the settings ids) last, collapsed.
    let at = |t: &str| html.find(t).unwrap_or_else(|| panic!("page lacks {t}"));
    let panel = at("<section id=\"summary\"");
    assert!(
        panel < at("<img "),
        "the summary panel precedes the figures"
    );
    let provenance = at("<details id=\"provenance\">");
    assert!(provenance > html.rfind("<img ").unwrap());
    let panel_html = &html[panel..at("</section>")];
    for t in [
        "set-a",
        "set-b",
        "T_c, theory",
        "the seed's procedure",
        "counted by mobility",
        "T_fit/T_kin",
        "σ",
        "effective freezing pressure p_f",
        "liquid-hexatic β P D² = 9.185",
        "hexatic-solid β P D² = 9.23",
        "Bernard and W. Krauth",
    ] {
        assert!(panel_html.contains(t), "summary panel lacks {t}");
    }
    // One line per criterion of the seed, each with its verdict.
    assert_eq!(panel_html.matches("<span class=\"verdict ").count(), 5);
    // The page names the store and every settings id it shows, and the seed's figures.
    assert!(html.contains(&std::fs::canonicalize(&root).unwrap().display().to_string()));
    assert!(!s.settings.is_empty());
    for st in &s.settings {
        assert!(
            html[provenance..].contains(&st.id),
            "settings id {} not in the provenance",
            st.id
        );
    }
    for t in [
        "26.8097",
        "-1.631e11",
        "-1.668e11",
        "2.45",
        "30.95",
        "by the seed's procedure",
        "<td class=\"l\">eq16</td>",
        "work-precision.md",
        "image-check",
    ] {
        assert!(html.contains(t), "page lacks {t}");
    }
    // Set a is at the seed's scales: both measured-slope rows show its values, from the
    // same settings (the count, and the seed's procedure).
    for label in [
        "counted by mobility, against T_fit",
        "by the seed's procedure",
    ] {
        let row = html
            .split(label)
            .nth(1)
            .and_then(|r| r.split("</tr>").next())
            .unwrap_or_else(|| panic!("no row {label}"));
        assert!(
            row.contains("set set-a") && row.contains(" /J ("),
            "{label}: {row}"
        );
    }
    // The regressions table has every set, in reduced and SI units.
    assert!(html.contains("set-a") && html.contains("set-b") && html.contains("(1/J)"));
    // No temporary file is left behind.
    for e in std::fs::read_dir(&out).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with('.'), "temporary file {n} left");
    }

    // The model curves are the fitted models: their χ² over the window is the stored one.
    let inp = load(&store, &[], &[]);
    let df = store.query("SELECT * FROM fits").unwrap();
    let runs = str_col(&df, "run").unwrap();
    let models = str_col(&df, "model").unwrap();
    let windows = str_col(&df, "window").unwrap();
    let chi2 = f64_col(&df, "chi2").unwrap();
    let stored = |run: &str, model: &str, window: &str| {
        let i = (0..runs.len())
            .find(|&i| runs[i] == run && models[i] == model && windows[i] == window)
            .unwrap();
        chi2[i]
    };
    assert_eq!(inp.fits.rows().len(), 3 * RUNS.len());
    assert_eq!(inp.bed_fits.len(), 3 * RUNS.len());
    for f in inp.fits.rows() {
        let p = &inp.profiles[&f.profile_key];
        let curve = model_curve(f, &p.edges).unwrap();
        let first = p
            .edges
            .iter()
            .position(|&e| (e - f.window.0).abs() < 1e-9)
            .unwrap();
        let c2: f64 = curve
            .iter()
            .enumerate()
            .map(|(k, &(_, m))| ((p.nu[first + k] - m) / p.nu_err[first + k]).powi(2))
            .sum();
        let want = stored(&f.run, &f.model, "fluid");
        assert!(
            (c2 / want - 1.0).abs() < 1e-6,
            "run {} {}: χ² of the drawn curve {c2} vs fitted {want}",
            f.run,
            f.model,
        );
    }
    // The whole-bed curves continue the fitted bed-window models: over the window their
    // bin means give the stored χ² against the slice areas.
    for f in &inp.bed_fits {
        let p = &inp.profiles[&f.profile_key];
        let c = continue_fit(f, f.mu, &p.edges).unwrap();
        let c2: f64 = p
            .edges
            .windows(2)
            .enumerate()
            .filter(|(_, e)| e[0] >= f.window.0 - 1e-9 && e[1] <= f.window.1 + 1e-9)
            .map(|(k, _)| ((p.nu_area[k] - c.means[k]) / p.nu_area_err[k]).powi(2))
            .sum();
        let want = stored(&f.run, &f.model, "bed");
        assert!(
            (c2 / want - 1.0).abs() < 1e-6,
            "run {} {}: χ² of the whole-bed curve {c2} over the window vs fitted {want}",
            f.run,
            f.model,
        );
    }

    // A cap spreads the profile figures over temperature and says so; the figures of
    // the earlier report that are no longer referenced are removed.
    let opts = ReportOptions {
        max_profile_runs: 3,
        ..Default::default()
    };
    let s2 = write_report(&store, &out, &opts).unwrap();
    let prof: Vec<&str> = s2
        .figures
        .iter()
        .filter(|f| f.kind == "profile-fit")
        .map(|f| f.subject.as_str())
        .collect();
    // In T_kin order the runs are two at 0.5 T_c, two at 0.625, two at 0.75 and one at
    // 1.3: the spread keeps the first, the middle and the last.
    assert_eq!(prof.len(), 3, "{prof:?}");
    assert!(
        prof[0].ends_with("-050") && prof[1].ends_with("-062") && prof[2] == "a-130",
        "{prof:?}"
    );
    assert!(s2.notes.iter().any(|n| n.contains("Showing 3 of 7 runs")));
    let svgs = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".svg"))
        .count();
    assert_eq!(svgs, s2.figures.len());

    // The CLI: JSON summary, same figures.
    let j = frostbed_json(&[
        "report",
        "--store",
        root.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(j["figures"].as_array().unwrap().len(), s.figures.len());
    assert_eq!(j["figures_written"], s.figures.len());
    assert!(j["index"].as_str().unwrap().ends_with("index.html"));
    // `--centres` draws the centre counts instead (the profiles binned with --area have
    // both); the whole-bed figures keep the slice areas they were fitted to.
    let centres = dir.join("report-centres");
    let j = frostbed_json(&[
        "report",
        "--store",
        root.to_str().unwrap(),
        "--out",
        centres.to_str().unwrap(),
        "--centres",
        "--format",
        "json",
    ]);
    for f in j["figures"].as_array().unwrap() {
        let (kind, file) = (f["kind"].as_str().unwrap(), f["file"].as_str().unwrap());
        let svg = std::fs::read_to_string(centres.join(file)).unwrap();
        match kind {
            "profile-fit" => {
                assert!(svg.contains("centre counts (1)") && !svg.contains("disk slices"))
            }
            "whole-bed" => assert!(svg.contains("disk slices (1)")),
            _ => {}
        }
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn missing_tables_give_notes_not_failures() {
    let dir = temp_dir("missing");
    // An empty store: a page of notes.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let out = dir.join("r-empty");
    let s = write_report(
        &Store::open(&empty).unwrap(),
        &out,
        &ReportOptions::default(),
    )
    .unwrap();
    assert!(s.figures.is_empty());
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(images(&html).is_empty());
    for t in ["fits", "frozen", "regressions"] {
        assert!(
            s.notes.iter().any(|n| n.contains(&format!("`{t}`"))),
            "no note on {t}: {:?}",
            s.notes
        );
    }
    assert!(html.contains("class=\"note\"") && html.contains("frostbed fit"));

    // Profiles and fits only: the profile and T_fit figures, notes for the rest.
    let root = dir.join("store");
    let store = synthetic_store(&root, &RUNS[..2], 2);
    let out = dir.join("r-part");
    let s = write_report(&store, &out, &ReportOptions::default()).unwrap();
    let kinds: Vec<&str> = s.figures.iter().map(|f| f.kind.as_str()).collect();
    assert_eq!(
        kinds,
        [
            "whole-bed",
            "whole-bed",
            "profile-fit",
            "profile-fit",
            "tfit-vs-tkin"
        ]
    );
    assert!(s.notes.iter().any(|n| n.contains("`frozen`")));
    assert!(s.notes.iter().any(|n| n.contains("`regressions`")));
    for src in images(&std::fs::read_to_string(out.join("index.html")).unwrap()) {
        check_svg(&out.join(src), &["D)"]);
    }

    // A store directory that does not exist is an error naming it (CLI: exit 2).
    let nowhere = dir.join("nowhere");
    match write_report(
        &Store::open(&nowhere).unwrap(),
        &dir.join("r-x"),
        &ReportOptions::default(),
    ) {
        Err(ReportError::NoStore(p)) => assert_eq!(p, nowhere),
        other => panic!("expected NoStore, got {other:?}"),
    }
    let o = frostbed(&[
        "report",
        "--store",
        nowhere.to_str().unwrap(),
        "--out",
        dir.join("r-y").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nowhere"));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn the_page_names_the_settings_it_shows_and_one_figure_shows_one_binning() {
    let dir = temp_dir("settings");
    let root = dir.join("store");
    let store = synthetic_store(&root, &RUNS[..1], 0);
    let e = store.runs().unwrap().remove(0);
    // Two binnings side by side, each fitted with every model.
    for w in [0.5, 1.0] {
        let s = BinSettings {
            width: w,
            ..Default::default()
        };
        bin_run(&store, &e, &s).unwrap();
    }
    fit_run(&store, &e, &FitSettings::default()).unwrap();
    let out = dir.join("report");
    let s = write_report(&store, &out, &ReportOptions::default()).unwrap();
    let luding = s
        .settings
        .iter()
        .find(|x| x.table == "fits" && x.scope == "model luding")
        .unwrap();
    assert_eq!(luding.ids_present, 2);
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains(&luding.id) && html.contains("--settings ID"));
    // The other luding id, asked for: shown, and the other models follow its binning.
    let df = store.query("SELECT settings_id, model FROM fits").unwrap();
    let (ids, models) = (
        str_col(&df, "settings_id").unwrap(),
        str_col(&df, "model").unwrap(),
    );
    let other = (0..ids.len())
        .find(|&i| models[i] == "luding" && ids[i] != luding.id)
        .map(|i| ids[i].clone())
        .unwrap();
    for pick in [luding.id.clone(), other.clone()] {
        let inp = load(&store, std::slice::from_ref(&pick), &[]);
        let rows = inp.fits.rows();
        assert_eq!(rows.len(), 3, "one fit per model");
        assert!(rows
            .iter()
            .any(|f| f.model == "luding" && f.settings_id == pick));
        assert!(
            rows.iter().all(|f| f.profile_key == rows[0].profile_key),
            "one binning"
        );
        let p = &inp.profiles[&rows[0].profile_key];
        let w = p.edges[1] - p.edges[0];
        assert!((w - 0.5).abs() < 1e-12 || (w - 1.0).abs() < 1e-12);
    }
    let s2 = write_report(
        &store,
        &out,
        &ReportOptions {
            settings: vec![other.clone()],
            ..Default::default()
        },
    )
    .unwrap();
    assert!(s2.settings.iter().any(|x| x.id == other));
    std::fs::remove_dir_all(dir).ok();
}
