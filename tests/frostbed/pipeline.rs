//! `frostbed run`: a small pipeline end to end — shared simulations for scenes identical
//! in reduced units, zero work on a second run, and after `append` of one run only that
//! run's rows and its set's regression are recomputed. Pipeline-file errors name the
//! line or the key.

use std::path::Path;

use super::common::{frostbed, frostbed_json};

pub(crate) const BASE: &str = include_str!("../data/tiny-pipeline/base.toml");

const PIPELINE: &str = include_str!("../data/tiny-pipeline/tiny.toml");

fn counts(j: &serde_json::Value) -> std::collections::BTreeMap<String, (u64, u64)> {
    j["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["stage"].as_str().unwrap().to_string(),
                (
                    r["computed"].as_u64().unwrap(),
                    r["up_to_date"].as_u64().unwrap(),
                ),
            )
        })
        .collect()
}

pub(crate) fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn run_is_incremental_and_shares_reduced_scenes() {
    let dir = std::env::temp_dir().join(format!("frostbed-pipeline-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    write(&dir, "base.toml", BASE);
    let pipe = write(&dir, "tiny.toml", PIPELINE);
    let store = dir.join("store");
    let st = store.to_str().unwrap().to_string();
    let rep = dir.join("report");
    let rep = rep.to_str().unwrap().to_string();

    let dry = frostbed_json(&[
        "run",
        &pipe,
        "--store",
        &st,
        "--dry-run",
        "--format",
        "json",
    ]);
    let plan = dry["scenes"].as_array().unwrap();
    assert_eq!(plan.len(), 8);
    assert_eq!(dry["compare"], "slice areas in 2 D bins, bed window");
    assert_eq!(
        plan.iter()
            .filter(|r| r["simulation"] == "simulate")
            .count(),
        4
    );
    assert_eq!(
        plan.iter()
            .filter(|r| r["simulation"].as_str().unwrap().starts_with("share"))
            .count(),
        4
    );
    assert!(!store.join("runs").exists(), "a dry run writes nothing");

    let first = frostbed_json(&[
        "run",
        &pipe,
        "--store",
        &st,
        "--jobs",
        "2",
        "--report-dir",
        &rep,
        "--format",
        "json",
    ]);
    assert_eq!(first["failed"].as_u64(), Some(0), "{first}");
    assert_eq!(first["shared_simulations"].as_array().unwrap().len(), 4);
    // Each shared simulation is binned (twice: the profile and the comparison), fitted
    // (three models in the fluid window, three in the bed window) and cage-tested once,
    // for the first set that has it.
    assert_eq!(
        first["shared_passes"].as_u64(),
        Some(4 * (2 + 6 + 1)),
        "{first}"
    );
    let c = counts(&first);
    assert_eq!(c["simulate"], (4, 4));
    assert_eq!(c["share"], (4, 0));
    assert_eq!(c["bin"], (8, 0));
    assert_eq!(c["fit"], (24, 0));
    // The model comparison: one slice-area binning and three bed-window fits per run.
    assert_eq!(c["compare"], (8 + 24, 0));
    assert_eq!(c["frozen"], (8, 0));
    assert_eq!(c["regress"], (2, 0));
    assert_eq!(c["report"], (1, 0));
    assert!(dir.join("report").join("index.html").exists());
    // The model comparison's table, with the count below T_c (tiny beds: 3 of 4 nominal
    // temperatures per set are below T_c).
    let page = std::fs::read_to_string(dir.join("report").join("index.html")).unwrap();
    assert!(page.contains("The whole bed and three equations of state"));
    let count = page
        .split("the global EOS has the lowest χ² in <b>")
        .nth(1)
        .and_then(|r| r.split("</b>").next())
        .expect("the comparison's count");
    // Sets a and b share every simulation: 3 simulations, 6 runs.
    assert!(count.ends_with(" of 3"), "{count}");
    assert!(page.contains("simulations (6 runs; runs that share a simulation count once)"));

    // The per-block profiles come out of `query` in full, as JSON arrays in JSON and CSV,
    // and pool back into `nu`; every global-EOS fit has its jackknife errors.
    let sql = "SELECT key, bin, nu, nu_blocks, block_snapshots FROM profiles WHERE NOT area ORDER BY key, bin";
    let prof = frostbed_json(&["query", sql, "--store", &st, "--format", "json"]);
    let csv = frostbed(&["query", sql, "--store", &st, "--format", "csv"]);
    let csv = String::from_utf8(csv.stdout).unwrap();
    let prof = prof.as_array().unwrap();
    assert!(!prof.is_empty());
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    for (row, line) in prof.iter().zip(csv.lines().skip(1)) {
        let (nb, w) = (nums(&row["nu_blocks"]), nums(&row["block_snapshots"]));
        assert_eq!((nb.len(), w.len()), (8, 8), "{row}");
        let pooled = nb.iter().zip(&w).map(|(x, w)| x * w).sum::<f64>() / w.iter().sum::<f64>();
        let nu = row["nu"].as_f64().unwrap();
        assert!((pooled - nu).abs() <= 1e-12 * nu.max(1e-6), "{row}");
        let cell = line.split("\"").nth(1).expect("a quoted list cell");
        let parsed: serde_json::Value = serde_json::from_str(cell).unwrap();
        assert_eq!(parsed, row["nu_blocks"], "{line}");
    }
    let jk = frostbed_json(&[
        "query",
        "SELECT t_fit_err, t_fit_err_jk, t_fit_err_jk4 FROM fits WHERE model = 'luding' AND window = 'fluid'",
        "--store",
        &st,
        "--format",
        "json",
    ]);
    for r in jk.as_array().unwrap() {
        for c in ["t_fit_err_jk", "t_fit_err_jk4"] {
            assert!(r[c].as_f64().is_some_and(|e| e > 0.0), "{r}");
        }
    }

    // Sets a and b are one reduced system: identical reduced results, and T_c in SI in the
    // ratio of m g D (4 exactly).
    let reg = frostbed_json(&[
        "query",
        "SELECT set, measure, t_source, slope, tc_est, tc_est_j, energy_unit_j FROM regressions ORDER BY measure, t_source, set",
        "--store",
        &st,
        "--format",
        "json",
    ]);
    let rows = reg.as_array().unwrap();
    // Two temperature sources for eq16, four for mobility and density (fit, kin, the front's
    // measured temperature, the fitted field there: none here, no field model is fitted),
    // two sets.
    assert_eq!(rows.len(), 2 * (2 + 4 + 4));
    for pair in rows.chunks(2) {
        let (a, b) = (&pair[0], &pair[1]);
        assert_eq!(
            (a["set"].as_str(), b["set"].as_str()),
            (Some("a"), Some("b"))
        );
        assert_eq!(a["slope"], b["slope"], "{a} {b}");
        if a["t_source"] == "field" {
            assert!(a["slope"].is_null(), "{a}");
            continue;
        }
        let ratio = b["tc_est_j"].as_f64().unwrap() / a["tc_est_j"].as_f64().unwrap();
        assert!((ratio - 4.0).abs() < 1e-12, "{ratio}");
    }

    // A fit taken from the other set's run of the same simulation is that run's own fit:
    // `frostbed fit` of one set-b run alone (nothing shared) rewrites the same rows, every
    // column but the fit's wall time.
    let b_run = first_run(&st, "b");
    let fits_of = |run: &str| {
        let mut j = frostbed_json(&[
            "query",
            &format!("SELECT * FROM fits WHERE run = '{run}' AND window = 'fluid' ORDER BY model"),
            "--store",
            &st,
            "--format",
            "json",
        ]);
        for r in j.as_array_mut().unwrap() {
            assert!(r.as_object_mut().unwrap().remove("wall_s").is_some());
        }
        j
    };
    let shared_fits = fits_of(&b_run);
    assert_eq!(shared_fits.as_array().unwrap().len(), 3, "{shared_fits}");
    let o = frostbed(&[
        "fit",
        "--run",
        &b_run,
        "--interface-exclusion",
        "3",
        "--store",
        &st,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(fits_of(&b_run), shared_fits);

    // Nothing changed: no work, and it says so.
    let out = frostbed(&run_args(&pipe, &st, &rep));
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("nothing to do"));
    assert!(!err.contains("another engine build"), "{err}");
    // Even with nothing to do, it ends with the study's result per set, from the
    // `regressions` table: the mobility slope against T_fit, and the seed's procedure.
    assert!(err.contains("slopes of zeta_f against T"), "{err}");
    assert!(err.contains("seed's eq16 vs T_kin"), "{err}");
    let slope_of = |m: &str, t: &str| {
        let r = rows
            .iter()
            .find(|r| r["set"] == "a" && r["measure"] == m && r["t_source"] == t)
            .unwrap();
        format!("{:.3}", r["slope"].as_f64().unwrap())
    };
    let line_a = err
        .lines()
        .find(|l| l.split_whitespace().nth(1) == Some("a"))
        .unwrap_or_else(|| panic!("no result line for set a: {err}"));
    for (m, t) in [("mobility", "fit"), ("eq16", "kin")] {
        assert!(line_a.contains(&slope_of(m, t)), "{m}/{t}: {line_a}");
    }
    let second: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(second["work_done"].as_u64(), Some(0));

    // Append one more run to set a (another code's data: a shifted copy of one run).
    let src = first_run(&st, "a");
    let pq = dir.join("extra.parquet");
    let q = format!("SELECT t + 1000.0 AS t, id, x, z, vx, vz FROM snapshots WHERE run = '{src}' ORDER BY t, id");
    let o = frostbed(&[
        "query",
        &q,
        "--store",
        &st,
        "--format",
        "parquet",
        "--out",
        pq.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = frostbed(&[
        "append",
        pq.to_str().unwrap(),
        "--store",
        &st,
        "--run",
        "extra-a",
        "--param-set",
        "a",
        "--mu",
        "10",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let third = frostbed_json(&run_args(&pipe, &st, &rep));
    let c = counts(&third);
    assert_eq!(c["simulate"], (0, 8));
    assert_eq!(c["bin"], (1, 8), "only the appended run is binned");
    assert_eq!(c["fit"], (3, 24));
    assert_eq!(c["compare"], (1 + 3, 8 + 24));
    assert_eq!(c["frozen"], (1, 8));
    assert_eq!(c["regress"], (1, 1), "only set a is regressed again");
    assert_eq!(c["report"], (1, 0), "the report follows its inputs");

    // A stage file written by a build that differs only in the command line or the
    // report is current: nothing is recomputed. One written by another build of the
    // analysis counts as missing: it alone is recomputed, under the same name (here: one
    // fit; a new build of the analysis makes every file stale).
    let fit_file = frostbed_json(&[
        "query",
        &format!(
            "SELECT key FROM fits WHERE run = '{src}' AND model = 'luding' AND window = 'fluid'"
        ),
        "--store",
        &st,
        "--format",
        "json",
    ])[0]["key"]
        .as_str()
        .map(|k| {
            store
                .join("fits")
                .join(format!("run={src}"))
                .join(format!("{k}.parquet"))
        })
        .unwrap();
    rewrite_as_another_build(&fit_file, false);
    let c = counts(&frostbed_json(&run_args(&pipe, &st, &rep)));
    assert_eq!(c["fit"], (0, 27), "same analysis code: nothing to refit");
    rewrite_as_another_build(&fit_file, true);
    let c = counts(&frostbed_json(&run_args(&pipe, &st, &rep)));
    assert_eq!(c["fit"], (1, 26), "only the other build's fit");
    assert!(frostbed::stages::is_current(&fit_file));
    let c = counts(&frostbed_json(&run_args(&pipe, &st, &rep)));
    assert_eq!(c["fit"], (0, 27));

    // A simulation made by another engine build (here: one that did not record it) is
    // kept, and `run` says so.
    let store = frostbed::store::Store::open(&st).unwrap();
    let mut e = store.run(&src).unwrap();
    e.engine_code = None;
    store.put_run(&e).unwrap();
    let out = frostbed(&run_args(&pipe, &st, &rep));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains(&format!("1 of 8 kept simulations ({src})"))
            && err.contains("another engine build"),
        "{err}"
    );

    // A killed run whose checkpoint another engine wrote cannot be resumed bit for bit:
    // `run` says so before it starts anything, and changes nothing.
    e.status = frostbed::store::catalog::RunStatus::Running;
    store.put_run(&e).unwrap();
    let cp = dir.join("store").join(".checkpoints").join(&src);
    std::fs::create_dir_all(&cp).unwrap();
    std::fs::write(
        cp.join("checkpoint.json"),
        r#"{"engine_code": "0123456789abcdef"}"#,
    )
    .unwrap();
    let before = crate::store_support::tree_hash(&dir.join("store"));
    let out = frostbed(&run_args(&pipe, &st, &rep));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("run {src}"))
            && err.contains("checkpoint.json")
            && err.contains("engine_code")
            && err.contains("0123456789abcdef"),
        "{err}"
    );
    assert_eq!(before, crate::store_support::tree_hash(&dir.join("store")));
    std::fs::remove_dir_all(&dir).ok();
}

/// `run PIPE --store ST --report-dir REP --format json`.
fn run_args<'a>(pipe: &'a str, st: &'a str, rep: &'a str) -> [&'a str; 8] {
    [
        "run",
        pipe,
        "--store",
        st,
        "--report-dir",
        rep,
        "--format",
        "json",
    ]
}

fn first_run(store: &str, set: &str) -> String {
    let j = frostbed_json(&[
        "query",
        &format!("SELECT run FROM runs WHERE param_set = '{set}' ORDER BY run LIMIT 1"),
        "--store",
        store,
        "--format",
        "json",
    ]);
    j[0]["run"].as_str().unwrap().to_string()
}

#[test]
fn pipeline_errors_name_the_line_or_key() {
    let dir = std::env::temp_dir().join(format!("frostbed-pipeline-err-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    write(&dir, "base.toml", BASE);
    let st = dir.join("store");
    let cases = [
        (
            PIPELINE.replace("seeds = [3]", "seeds = [3]\nbogus = 1"),
            "bogus",
        ),
        (
            PIPELINE.replace("mu = 10\nmass = 1e-8", "mu = -10\nmass = 1e-8"),
            "set[0].mu",
        ),
        (
            PIPELINE.replace(
                "t_over_tc = [0.6, 0.75, 0.9, 1.3]",
                "t_over_tc = [0.4, 0.0]",
            ),
            "sweep.t_over_tc[1]",
        ),
        (
            PIPELINE.replace("label = \"b\"", "label = \"a\""),
            "set[1].label",
        ),
        // A stage setting is named by its key in the file, not by its CLI flag.
        (
            PIPELINE.replace("blocks = 8", "blocks = 1"),
            "key `bin.blocks`",
        ),
        (
            PIPELINE.replace("blocks = 8", "blocks = 8\nwidth = -1.0"),
            "key `bin.width`",
        ),
        (
            PIPELINE.replace("window = 20.0", "window = 20.0\nnu_th = 1.5"),
            "key `frozen.nu_th`",
        ),
        (
            PIPELINE.replace("width = 2.0", "width = -2.0"),
            "key `compare.width`",
        ),
        (
            PIPELINE.replace("width = 2.0", "width = 2.0\nmodels = [\"vdw\"]"),
            "compare.models",
        ),
        (
            PIPELINE.replace("base = \"base.toml\"", "base = \"missing.toml\""),
            "missing.toml",
        ),
        (PIPELINE.replace("[sweep]", "[sweep\n"), "line"),
        (
            PIPELINE.replace("[bin]", &production("[\"a\"]", "[0.6]", "-1.0")),
            "sweep.production[0].production",
        ),
        (
            PIPELINE.replace("[bin]", &production("[\"c\"]", "[0.6]", "50.0")),
            "sweep.production[0].sets",
        ),
        (
            PIPELINE.replace("[bin]", &production("[\"a\"]", "[0.6, 0.7]", "50.0")),
            "sweep.production[0].t_over_tc[1]",
        ),
        (
            PIPELINE.replace(
                "[bin]",
                &(production("[\"a\"]", "[0.6]", "50.0").replace("[bin]", "")
                    + &production("[\"b\", \"a\"]", "[0.6]", "60.0")),
            ),
            "sweep.production[1].t_over_tc",
        ),
    ];
    for (i, (text, needle)) in cases.iter().enumerate() {
        let p = write(&dir, &format!("bad{i}.toml"), text);
        let out = frostbed(&["run", &p, "--store", st.to_str().unwrap(), "--dry-run"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "case {i}: {err}");
        assert!(err.contains(needle), "case {i}: `{needle}` not in: {err}");
        assert!(
            err.contains(&format!("bad{i}.toml")) || *needle == "missing.toml",
            "case {i}: {err}"
        );
    }
    assert!(!st.join("runs").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// A `[[sweep.production]]` table, placed before `[bin]`.
fn production(sets: &str, t: &str, production: &str) -> String {
    format!(
        "[[sweep.production]]\nsets = {sets}\nt_over_tc = {t}\nproduction = {production}\n\n[bin]"
    )
}

/// `[[sweep.production]]` gives its points, and only those, another production time; sets
/// given the same one still share their simulations, a set left out no longer does.
#[test]
fn sweep_production_lengthens_only_its_points() {
    let dir = std::env::temp_dir().join(format!("frostbed-pipeline-prod-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    write(&dir, "base.toml", BASE);
    let plan = |text: &str| {
        let p = write(&dir, "p.toml", text);
        frostbed::pipeline::Pipeline::parse(Path::new(&p))
            .unwrap()
            .scenes()
            .unwrap()
    };
    let plain = plan(PIPELINE);
    let both = plan(&PIPELINE.replace("[bin]", &production("[\"a\", \"b\"]", "[0.6]", "123.0")));
    let only_a = plan(&PIPELINE.replace("[bin]", &production("[\"a\"]", "[0.6]", "123.0")));
    assert_eq!(plain.len(), 8);
    for (p, (b, a)) in plain.iter().zip(both.iter().zip(&only_a)) {
        let at = p.t_over_tc == Some(0.6);
        for (s, long) in [(b, at), (a, at && p.set == "a")] {
            assert_eq!((&s.set, &s.label), (&p.set, &p.label));
            if long {
                assert_eq!(s.scene.run.production.to_bits(), 123f64.to_bits());
                assert_ne!(s.sim_hash, p.sim_hash, "{}", s.run_id());
            } else {
                let prod = |x: &frostbed::pipeline::PlannedScene| x.scene.run.production.to_bits();
                assert_eq!(prod(s), prod(p), "{}", s.run_id());
                assert_eq!(s.sim_hash, p.sim_hash, "{}", s.run_id());
            }
        }
    }
    // Sets a and b are one reduced system: with the same production they still share.
    let hash = |v: &[frostbed::pipeline::PlannedScene], set: &str| {
        v.iter()
            .find(|s| s.set == set && s.t_over_tc == Some(0.6))
            .unwrap()
            .sim_hash
            .clone()
    };
    assert_eq!(hash(&both, "a"), hash(&both, "b"));
    assert_ne!(hash(&only_a, "a"), hash(&only_a, "b"));
    std::fs::remove_dir_all(&dir).ok();
}

/// On a terminal (forced here with `FROSTBED_PROGRESS=bar`) a bar per running simulation,
/// one for the stage and one for the whole pipeline; the simulation stage moves with the
/// children's simulated time (`frostbed simulate --progress-lines`), not only when a scene
/// ends.
/// `frostbed run PIPE --store DIR/store --jobs 1 --report-dir DIR/report`.
fn run_in(dir: &Path, pipe: &str) -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_frostbed"));
    c.args(["run", pipe, "--jobs", "1"])
        .arg("--store")
        .arg(dir.join("store"))
        .arg("--report-dir")
        .arg(dir.join("report"));
    c
}

/// Run `c` to its end; it must succeed (else its stderr is the message).
fn succeed(c: &mut std::process::Command) -> std::process::Output {
    let out = c.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A fresh `dir` with a pipeline of one scene (the first set at 0.9 `T_c`) whose base
/// scene has `production` (a `production = …` line); returns the pipeline's path.
pub(crate) fn one_scene_pipeline(dir: &Path, production: &str) -> String {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    write(
        dir,
        "base.toml",
        &BASE.replace("production = 400.0", production),
    );
    let one_set = PIPELINE
        .split("[[set]]")
        .take(2)
        .collect::<Vec<_>>()
        .join("[[set]]")
        + &PIPELINE[PIPELINE.find("[sweep]").unwrap()..];
    write(
        dir,
        "one.toml",
        &one_set.replace("t_over_tc = [0.6, 0.75, 0.9, 1.3]", "t_over_tc = [0.9]"),
    )
}

/// `f` without its leading ANSI escape sequences (`ESC [ digits letter`).
fn strip_escapes(mut f: &str) -> &str {
    while let Some(rest) = f.strip_prefix("\x1b[") {
        let end = rest
            .find(|c: char| c.is_ascii_alphabetic())
            .map_or(rest.len(), |i| i + 1);
        f = &rest[end..];
    }
    f
}

#[test]
fn progress_bar_covers_the_pipeline_and_each_stage() {
    let dir = std::env::temp_dir().join(format!("frostbed-progress-{}", std::process::id()));
    // One scene long enough for several progress reports (one per 2^18 events).
    let pipe = one_scene_pipeline(&dir, "production = 2000.0");
    let out = succeed(run_in(&dir, &pipe).env("FROSTBED_PROGRESS", "bar"));
    let err = String::from_utf8_lossy(&out.stderr);
    // Each bar's line is padded with spaces to the width (200) of the terminal it is drawn
    // on, the bars' stand-in for a newline.
    let frames: Vec<&str> = err
        .split(['\r', '\n'])
        .flat_map(|f| f.split("          "))
        .map(|f| strip_escapes(f.trim_start()).trim_end())
        .filter(|f| !f.is_empty())
        .collect();
    let percent = |f: &str| -> f64 {
        let after = &f[f.find(']').unwrap() + 1..];
        let p = after.split('%').next().unwrap();
        p.split_whitespace().last().unwrap().parse().unwrap()
    };
    // The simulation stage passes through intermediate fractions.
    let sim: Vec<f64> = frames
        .iter()
        .filter(|f| f.starts_with("[1/7 simulate]"))
        .map(|f| percent(f))
        .collect();
    assert!(
        sim.iter().any(|&p| p > 0.0 && p < 100.0),
        "no intermediate simulation progress in {sim:?}"
    );
    assert!(sim.windows(2).all(|w| w[1] >= w[0]), "{sim:?}");
    for stage in [
        "[2/7 bin]",
        "[3/7 fit]",
        "[4/7 compare",
        "[5/7 frozen]",
        "[6/7 regress]",
        "[7/7 report]",
    ] {
        assert!(
            frames.iter().any(|f| f.starts_with(stage)),
            "{stage} missing"
        );
    }
    // The last frame of the stage bar is the report's, complete; the pipeline bar ends full.
    let last = frames.iter().rev().find(|f| f.starts_with('[')).unwrap();
    assert!(
        last.starts_with("[7/7 report] ####################"),
        "{last}"
    );
    let pipeline = frames
        .iter()
        .rev()
        .find(|f| f.starts_with("pipeline "))
        .unwrap();
    assert_eq!(*pipeline, "pipeline ########## 100%");
    // While it ran, the simulation had a bar of its own, with its event rate.
    assert!(
        frames
            .iter()
            .any(|f| f.starts_with("  a-") && f.contains(" M events/s") && f.contains("t = ")),
        "no simulation bar in {frames:?}"
    );
    // The child's own report line is passed through on a line of its own.
    assert!(
        err.lines()
            .any(|l| l.contains("snapshots, ") && l.contains("rows, content hash")),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A closed stderr (`frostbed run … 2>&1 | head` once `head` has exited) must not stop the
/// run: diagnostics that cannot be written are dropped, the study completes.
#[test]
fn run_completes_when_stderr_is_a_closed_pipe() {
    use std::process::Stdio;
    let dir = std::env::temp_dir().join(format!("frostbed-closed-stderr-{}", std::process::id()));
    let pipe = one_scene_pipeline(&dir, "production = 400.0");
    let mut child = run_in(&dir, &pipe)
        .arg("--format")
        .arg("json")
        .env("FROSTBED_PROGRESS", "lines")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Close the read end at once: every write to stderr now fails with EPIPE.
    drop(child.stderr.take());
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "exit {:?}", out.status);
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["failed"], 0, "{j}");
    assert!(j["work_done"].as_u64().unwrap() > 0, "{j}");
    assert!(dir.join("report/index.html").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Without a `[compare]` table the model comparison is off: no second binning, no
/// bed-window fits, and the report says how to get them.
#[test]
fn a_pipeline_without_compare_computes_no_comparison() {
    let dir = std::env::temp_dir().join(format!("frostbed-no-compare-{}", std::process::id()));
    let pipe = one_scene_pipeline(&dir, "production = 400.0");
    let text = std::fs::read_to_string(&pipe).unwrap();
    assert!(text.contains("[compare]\nwidth = 2.0\n"), "{text}");
    std::fs::write(&pipe, text.replace("[compare]\nwidth = 2.0\n", "")).unwrap();
    let out = succeed(run_in(&dir, &pipe).args(["--format", "json"]));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let c = counts(&j);
    assert!(!c.contains_key("compare"), "{c:?}");
    assert_eq!(c["bin"], (1, 0));
    assert_eq!(c["fit"], (3, 0));
    let store = dir.join("store");
    let bed = frostbed_json(&[
        "query",
        "SELECT count(*) AS n FROM fits WHERE \"window\" = 'bed'",
        "--store",
        store.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(bed[0]["n"].as_u64(), Some(0), "{bed}");
    let page = std::fs::read_to_string(dir.join("report/index.html")).unwrap();
    assert!(
        page.contains("No bed-window fits in the store"),
        "the report's note"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every pipeline shipped in `pipelines/` parses and plans its scenes; each planned scene
/// is what its scene file's text reads as, with the hash of that text's parameters (the
/// planner reads one table per temperature and sets each seed's seed and name).
#[test]
fn shipped_pipelines_parse_and_plan() {
    use sha2::Digest;
    let dir = crate::common::repo().join("pipelines");
    let mut names = Vec::new();
    for e in std::fs::read_dir(&dir).unwrap().flatten() {
        let path = e.path();
        if path.extension().is_some_and(|x| x == "toml") {
            let p = frostbed::pipeline::Pipeline::parse(&path)
                .unwrap_or_else(|err| panic!("{}: {err}", path.display()));
            let scenes = p
                .scenes()
                .unwrap_or_else(|err| panic!("{}: {err}", path.display()));
            assert!(!scenes.is_empty(), "{}", path.display());
            let mut ids = std::collections::BTreeSet::new();
            for s in &scenes {
                let read = frostbed::sim::scene::Scene::from_toml(&s.text()).unwrap();
                assert_eq!(read, s.scene, "{}", s.run_id());
                // Each seed's own seed and name, not the first seed's.
                let own = format!("-s{}", read.seed);
                assert!(s.label.ends_with(&own), "{}: seed {}", s.label, read.seed);
                let name = format!("{}-{}-{}", p.name, s.base_set, s.label);
                assert_eq!(read.name.as_deref(), Some(name.as_str()));
                let json = serde_json::to_string(&read.to_params().unwrap()).unwrap();
                let hash = sha2::Sha256::digest(json.as_bytes());
                let hex: String = hash[..8].iter().map(|b| format!("{b:02x}")).collect();
                assert_eq!(hex, s.sim_hash, "{}", s.run_id());
                assert!(ids.insert(s.run_id()), "{} twice", s.run_id());
            }
            names.push(p.name);
        }
    }
    names.sort();
    assert_eq!(
        names,
        [
            "driven-beds",
            "koser-quinn",
            "quickstart",
            "tutorial",
            "wide-bed"
        ]
    );
}

/// Rewrite a Parquet file as if another build of frostbed had written it: its
/// `frostbed.version` metadata names another code digest and, if `analysis`, its
/// `frostbed.analysis_code` another analysis digest too; the rows stay the same.
fn rewrite_as_another_build(path: &Path, analysis: bool) {
    use frostbed::version::{ANALYSIS_CODE, ENGINE_CODE, VERSION};
    let digest = if analysis {
        "0123456789abcdef"
    } else {
        ANALYSIS_CODE
    };
    super::common::rewrite_parquet(path, |kv, _| {
        for (key, value) in [
            (
                "frostbed.version",
                format!(
                    "{VERSION} (code fedcba9876543210, analysis {digest}, engine {ENGINE_CODE})"
                ),
            ),
            ("frostbed.analysis_code", digest.to_string()),
        ] {
            let v = kv
                .iter_mut()
                .find(|k| k.key == key)
                .unwrap_or_else(|| panic!("a {key} key"));
            v.value = Some(value);
        }
    });
    assert_eq!(frostbed::stages::is_current(path), !analysis);
}
