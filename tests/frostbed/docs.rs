//! The user docs run as written: every ```` ```sh ```` block of `docs/tutorial.md` and
//! `docs/import.md`, taken from the Markdown, runs in a scratch copy of the repository's
//! `pipelines/`, `data/` and `docs/examples/`, with the `frostbed` binary under test first
//! on `PATH` (the pages' build step, ```` ```console ````, is what built it). Their
//! ```` ```python ```` blocks (polars, DuckDB) run too when `python3` has both; with
//! `FROSTBED_DOCS_PYTHON=1` (set by `.ci/store-check.sh`, which installs them) a missing
//! module fails the test instead of skipping the blocks.
//!
//! The import page's dump, `docs/examples/bed.lammpstrj`, is generated here: disks drawn
//! from Luding's EOS profile at a known temperature ([`frostbed::stages::synthetic`]),
//! written as a LAMMPS text dump. The committed file must equal what this test draws;
//! after an intended change, regenerate it with
//! `FROSTBED_BLESS=1 cargo test --release --test frostbed docs::`.

use std::path::{Path, PathBuf};
use std::process::Command;

use frostbed::eos::{Eos, Model};
use frostbed::stages::synthetic::{write_run, SyntheticSpec};
use frostbed::stages::{f64_col, str_col};
use frostbed::store::Store;

use super::common::repo;

/// The example's bed: disks, layers, temperature (`m g D`), snapshots, seed.
pub const DUMP_N: usize = 200;
pub const DUMP_MU: f64 = 10.0;
pub const DUMP_T: f64 = 2.0;
const DUMP_SNAPSHOTS: usize = 40;
const DUMP_SEED: u64 = 7;

/// The fenced blocks of `lang` in a Markdown text, in order.
fn blocks(md: &str, lang: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur: Option<String> = None;
    for line in md.lines() {
        match &mut cur {
            None if line.trim_end() == format!("```{lang}") => cur = Some(String::new()),
            Some(b) if line.trim_end() == "```" => {
                out.push(std::mem::take(b));
                cur = None;
            }
            Some(b) => {
                b.push_str(line);
                b.push('\n');
            }
            None => {}
        }
    }
    assert!(cur.is_none(), "unclosed ```{lang} block");
    out
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("frostbed-docs-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    for sub in ["pipelines", "data/scenes", "docs/examples"] {
        let (from, to) = (repo().join(sub), d.join(sub));
        std::fs::create_dir_all(&to).unwrap();
        for e in std::fs::read_dir(&from).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, to.join(p.file_name().unwrap())).unwrap();
            }
        }
    }
    d
}

fn path_with_frostbed() -> std::ffi::OsString {
    let bin = Path::new(env!("CARGO_BIN_EXE_frostbed")).parent().unwrap();
    let mut paths = vec![bin.to_path_buf()];
    paths.extend(std::env::split_paths(
        &std::env::var_os("PATH").unwrap_or_default(),
    ));
    std::env::join_paths(paths).unwrap()
}

/// Whether the page's Python blocks can run here (see the module docs).
fn python_ready() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import polars, duckdb"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("FROSTBED_DOCS_PYTHON").is_none(),
            "FROSTBED_DOCS_PYTHON is set, but python3 lacks polars or duckdb"
        );
        eprintln!("docs: python3 without polars and duckdb: the pages' Python blocks not run");
    }
    ok
}

/// Run every sh block (and the Python ones when possible) of `page` in `dir`, in order of
/// kind: the shell first, as the pages read; returns the shell output.
fn run_page(page: &str, dir: &Path) -> String {
    let md = std::fs::read_to_string(repo().join(page)).unwrap();
    let sh = blocks(&md, "sh");
    assert!(!sh.is_empty(), "{page} has no ```sh block");
    let mut all = String::new();
    for b in &sh {
        let o = Command::new("sh")
            .args(["-euc", b])
            .current_dir(dir)
            .env("PATH", path_with_frostbed())
            .env("FROSTBED_PROGRESS", "none")
            .env_remove("FROSTBED_STORE")
            .output()
            .unwrap();
        let (out, err) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        assert!(
            o.status.success(),
            "{page}: block\n{b}failed:\n{out}\n{err}"
        );
        all.push_str(&out);
    }
    let py = blocks(&md, "python");
    if !py.is_empty() && python_ready() {
        for b in &py {
            let o = Command::new("python3")
                .args(["-c", b])
                .current_dir(dir)
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "{page}: Python block\n{b}failed:\n{}",
                String::from_utf8_lossy(&o.stderr)
            );
            all.push_str(&String::from_utf8_lossy(&o.stdout));
        }
    }
    all
}

#[test]
fn the_tutorial_runs_as_written() {
    let dir = scratch("tutorial");
    run_page("docs/tutorial.md", &dir);
    // What the page promises: a store with every stage table, and the report with its
    // summary panel first.
    let store = Store::open(dir.join("tutorial-data")).unwrap();
    let regs = store.query("SELECT set, measure FROM regressions").unwrap();
    assert!(str_col(&regs, "measure")
        .unwrap()
        .iter()
        .any(|m| m == "mobility"));
    let html = std::fs::read_to_string(dir.join("tutorial-report/index.html")).unwrap();
    let panel = html.find("<section id=\"summary\"").expect("summary panel");
    assert!(panel < html.find("<img ").expect("figures"));
    std::fs::remove_dir_all(dir).ok();
}

/// The example dump as LAMMPS text: `DUMP_SNAPSHOTS` independent snapshots of `DUMP_N`
/// disks drawn from Luding's profile of `DUMP_MU` layers at `DUMP_T`, box `[0, L] × [0, 100]`
/// (periodic in x, a floor at y = 0), four decimals.
fn example_dump() -> String {
    let dir = std::env::temp_dir().join(format!("frostbed-docs-dump-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let store = Store::open(&dir).unwrap();
    let spec = SyntheticSpec {
        n: DUMP_N,
        mu: DUMP_MU,
        t: DUMP_T,
        snapshots: DUMP_SNAPSHOTS,
        dt: 5.0,
        seed: DUMP_SEED,
        pool: None,
        param_set: None,
    };
    write_run(&store, "example", &spec, &Eos::with_model(Model::Luding)).unwrap();
    let df = store
        .query("SELECT t, id, x, z, vx, vz FROM snapshots ORDER BY t, id")
        .unwrap();
    let col = |c: &str| f64_col(&df, c).unwrap();
    let (t, x, z, vx, vz) = (col("t"), col("x"), col("z"), col("vx"), col("vz"));
    let width = DUMP_N as f64 / DUMP_MU;
    let mut s = String::new();
    for (k, rows) in (0..t.len()).collect::<Vec<_>>().chunks(DUMP_N).enumerate() {
        s.push_str(&format!(
            "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{DUMP_N}\nITEM: BOX BOUNDS pp fm pp\n0 {width}\n0 100\n-0.5 0.5\nITEM: ATOMS id type x y vx vy\n",
            k * 1000
        ));
        for (id, &i) in rows.iter().enumerate() {
            s.push_str(&format!(
                "{} 1 {:.4} {:.4} {:.4} {:.4}\n",
                id + 1,
                x[i],
                z[i],
                vx[i],
                vz[i]
            ));
        }
    }
    std::fs::remove_dir_all(dir).ok();
    s
}

#[test]
fn the_import_page_runs_as_written_on_the_generated_dump() {
    let path = repo().join("docs/examples/bed.lammpstrj");
    let now = example_dump();
    if std::env::var_os("FROSTBED_BLESS").is_some() {
        std::fs::write(&path, &now).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == now,
        "docs/examples/bed.lammpstrj is not the dump this test draws; regenerate it with \
         FROSTBED_BLESS=1 cargo test --release --test frostbed docs::"
    );
    let dir = scratch("import");
    run_page("docs/import.md", &dir);
    // The page fits the temperature of a bed drawn at DUMP_T: the global EOS recovers it.
    let store = Store::open(dir.join("import-data")).unwrap();
    let df = store
        .query("SELECT t_fit, t_fit_err, t_kin FROM fits WHERE model = 'luding'")
        .unwrap();
    let (tf, err, tk) = (
        f64_col(&df, "t_fit").unwrap(),
        f64_col(&df, "t_fit_err").unwrap(),
        f64_col(&df, "t_kin").unwrap(),
    );
    assert_eq!(tf.len(), 1);
    assert!(
        (tf[0] - DUMP_T).abs() < 4.0 * err[0],
        "T_fit {} ± {} against the drawn T {DUMP_T}",
        tf[0],
        err[0]
    );
    assert!((tk[0] / DUMP_T - 1.0).abs() < 0.05, "T_kin {}", tk[0]);
    std::fs::remove_dir_all(dir).ok();
}
