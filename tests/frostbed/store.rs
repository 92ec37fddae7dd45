//! Store: append (Parquet, CSV, LAMMPS), validation with a bad-input corpus, no-op
//! re-appends, concurrency, SIGKILL crash safety, queries and the catalog.

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::store_support::*;

const N: usize = 20;

fn append_ok(store: &Path, file: &Path, extra: &[&str]) -> String {
    let mut args = vec!["append", file.to_str().unwrap(), "--width", "20"];
    args.extend_from_slice(extra);
    ok(store, &args)
}

#[test]
fn csv_append_is_queryable_and_catalogued() {
    let d = TempDir::new("csv");
    let store = d.join("store");
    let data = make_data(5, N, 1, 0.0);
    let f = d.join("run.csv");
    std::fs::write(&f, csv_text(&data, true)).unwrap();
    let out = append_ok(
        &store,
        &f,
        &[
            "--param-set",
            "set-a",
            "--run",
            "csvrun",
            "--temperature",
            "2.5",
        ],
    );
    assert!(out.contains("appended") && out.contains("csvrun"), "{out}");
    assert_eq!(
        scalar_i64(
            &store,
            "SELECT count(*) AS n FROM snapshots WHERE run = 'csvrun'"
        ),
        100
    );
    assert_eq!(
        scalar_i64(&store, "SELECT count(DISTINCT t) AS n FROM snapshots"),
        5
    );
    // Values round-trip exactly (shortest round-trip float formatting on both sides).
    let rows = query(
        &store,
        "SELECT x, z FROM snapshots WHERE t = 0.5 AND id = 7",
    );
    let (x, z) = (data[2].1[7].1, data[2].1[7].2);
    assert_eq!(rows[0]["x"].as_f64().unwrap().to_bits(), x.to_bits());
    assert_eq!(rows[0]["z"].as_f64().unwrap().to_bits(), z.to_bits());
    let runs = query(&store, "SELECT run, param_set, n_particles, mu, status, source_kind, n_rows, temperature FROM runs");
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0]["param_set"], "set-a");
    assert_eq!(runs[0]["n_particles"], 20);
    assert_eq!(runs[0]["status"], "complete");
    assert_eq!(runs[0]["source_kind"], "imported");
    assert_eq!(runs[0]["n_rows"], 100);
    assert!((runs[0]["mu"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    let list = ok(&store, &["runs"]);
    assert!(
        list.contains("csvrun") && list.contains("(1 rows)"),
        "{list}"
    );
    let show = ok(&store, &["runs", "show", "csvrun"]);
    assert!(
        show.contains("content_hash: sha256:") && show.contains("param_set: set-a"),
        "{show}"
    );
    let unknown = run(&store, &["runs", "show", "nope"]);
    assert!(!unknown.status.success());
}

#[test]
fn same_data_twice_is_a_noop_across_formats() {
    let d = TempDir::new("dup");
    let store = d.join("store");
    let data = make_data(4, N, 2, 1.0);
    let csv = d.join("a.csv");
    std::fs::write(&csv, csv_text(&data, true)).unwrap();
    let pq = d.join("a.parquet");
    write_parquet(&pq, &data);
    let first = append_ok(&store, &csv, &[]);
    assert!(first.contains("appended"), "{first}");
    let before = tree_hash(&store);
    let again = append_ok(&store, &csv, &[]);
    assert!(
        again.contains("already present") && again.contains("nothing appended"),
        "{again}"
    );
    let as_parquet = append_ok(&store, &pq, &[]);
    assert!(as_parquet.contains("already present"), "{as_parquet}");
    assert_eq!(
        tree_hash(&store),
        before,
        "a no-op append changed the store"
    );
    assert_eq!(scalar_i64(&store, "SELECT count(*) FROM snapshots"), 80);
    // Same file twice in one command: appended once.
    let d2 = TempDir::new("dup2");
    let s2 = d2.join("store");
    let both = ok(
        &s2,
        &[
            "append",
            csv.to_str().unwrap(),
            csv.to_str().unwrap(),
            "--width",
            "20",
        ],
    );
    assert!(
        both.contains("appended") && both.contains("already present"),
        "{both}"
    );
    assert_eq!(scalar_i64(&s2, "SELECT count(*) FROM snapshots"), 80);
}

#[test]
fn lammps_dump_maps_xy_to_xz_and_box() {
    let d = TempDir::new("lmp");
    let store = d.join("store");
    let data = make_data(3, N, 3, 0.0);
    let f = d.join("bed.lammpstrj");
    std::fs::write(&f, lammps_text(&data, -10.0, 5.0)).unwrap();
    // No --width: L comes from the box (xhi - xlo = 20), periodic from `pp`.
    let out = ok(
        &store,
        &[
            "append",
            f.to_str().unwrap(),
            "--run",
            "lmp",
            "--source-code",
            "LAMMPS test",
        ],
    );
    assert!(out.contains("appended"), "{out}");
    let rows = query(
        &store,
        "SELECT x, z, vz FROM snapshots WHERE t = 0.25 AND id = 3",
    );
    let r = data[1].1[3];
    assert!((rows[0]["x"].as_f64().unwrap() - r.1).abs() < 1e-9);
    assert!((rows[0]["z"].as_f64().unwrap() - r.2).abs() < 1e-9);
    assert!((rows[0]["vz"].as_f64().unwrap() - r.4).abs() < 1e-12);
    let e = query(&store, "SELECT width_d, boundary, source FROM runs");
    assert!((e[0]["width_d"].as_f64().unwrap() - 20.0).abs() < 1e-12);
    assert_eq!(e[0]["boundary"], "periodic");
    assert!(e[0]["source"]
        .as_str()
        .unwrap()
        .starts_with("LAMMPS test: "));
}

#[test]
fn si_input_is_converted_to_reduced_units() {
    let d = TempDir::new("si");
    let store = d.join("store");
    let (dm, g, m) = (2e-4_f64, 9.81_f64, 8.378e-9_f64);
    let (tu, vu) = ((dm / g).sqrt(), (g * dm).sqrt());
    let data = make_data(2, N, 4, 0.0);
    let mut s = String::from("id,t,x,z,vx,vz,extra\n");
    for (t, rows) in &data {
        for (id, x, z, vx, vz) in rows {
            s.push_str(&format!(
                "{id},{},{},{},{},{},9\n",
                t * tu,
                x * dm,
                z * dm,
                vx * vu,
                vz * vu
            ));
        }
    }
    let f = d.join("si.csv");
    std::fs::write(&f, s).unwrap();
    let meta = d.join("meta.toml");
    std::fs::write(
        &meta,
        format!("units = \"si\"\ndiameter_m = {dm}\nmass_kg = {m}\ngravity_m_s2 = {g}\nwidth_m = {}\nparam_set = \"table1-set1\"\nseed = 7\n[scene]\nnote = \"si test\"\n", 20.0 * dm),
    )
    .unwrap();
    ok(
        &store,
        &[
            "append",
            f.to_str().unwrap(),
            "--run-meta",
            meta.to_str().unwrap(),
        ],
    );
    let rows = query(
        &store,
        "SELECT t, x, z, vx FROM snapshots WHERE id = 5 ORDER BY t",
    );
    assert!((rows[1]["t"].as_f64().unwrap() - 0.25).abs() < 1e-9);
    assert!((rows[1]["x"].as_f64().unwrap() - data[1].1[5].1).abs() < 1e-9);
    assert!((rows[1]["vx"].as_f64().unwrap() - data[1].1[5].3).abs() < 1e-9);
    let e = query(
        &store,
        "SELECT diameter_m, energy_unit_j, width_m, seed, scene_json, time_unit_s FROM runs",
    );
    assert!((e[0]["energy_unit_j"].as_f64().unwrap() - m * g * dm).abs() < 1e-20);
    assert!((e[0]["width_m"].as_f64().unwrap() - 20.0 * dm).abs() < 1e-15);
    assert!((e[0]["time_unit_s"].as_f64().unwrap() - tu).abs() < 1e-15);
    assert_eq!(e[0]["seed"], 7);
    assert!(e[0]["scene_json"].as_str().unwrap().contains("si test"));
}

/// One bad input: file name, content, extra flags, and what the error must say.
struct Bad {
    name: &'static str,
    content: Vec<u8>,
    flags: Vec<&'static str>,
    expect: Vec<&'static str>,
}

fn bad(name: &'static str, content: impl Into<Vec<u8>>, expect: &[&'static str]) -> Bad {
    Bad {
        name,
        content: content.into(),
        flags: vec![],
        expect: expect.to_vec(),
    }
}

fn corpus(dir: &Path) -> Vec<Bad> {
    let good = make_data(3, N, 9, 0.0);
    let csv = csv_text(&good, true);
    let lines: Vec<&str> = csv.lines().collect();
    let with_line = |k: usize, repl: &str| {
        let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
        l[k] = repl.to_string();
        l.join("\n") + "\n"
    };
    let lmp = lammps_text(&good, 0.0, 0.0);
    let lmp_lines: Vec<&str> = lmp.lines().collect();
    let lmp_with = |f: &dyn Fn(&mut Vec<String>)| {
        let mut l: Vec<String> = lmp_lines.iter().map(|s| s.to_string()).collect();
        f(&mut l);
        l.join("\n") + "\n"
    };
    let pq = dir.join("good.parquet");
    write_parquet(&pq, &good);
    let pq_bytes = std::fs::read(&pq).unwrap();
    let mut v = vec![
        bad("empty.csv", "", &["empty.csv", "file", "empty"]),
        bad("empty.parquet", "", &["empty.parquet", "empty"]),
        bad("empty.dump", "", &["empty.dump", "empty"]),
        bad(
            "noheader.csv",
            csv_text(&good, false),
            &["noheader.csv", "header", "no header"],
        ),
        bad(
            "missingcol.csv",
            csv.replace("t,id,x,z,vx,vz", "t,id,x,y,vx,vz"),
            &["missingcol.csv", "`z`", "missing"],
        ),
        bad(
            "nan.csv",
            with_line(5, "0,4,NaN,1.0,0,0"),
            &["nan.csv", "row 5", "`x`", "not finite"],
        ),
        bad(
            "inf.csv",
            with_line(7, "0,6,3.0,inf,0,0"),
            &["inf.csv", "row 7", "`z`", "not finite"],
        ),
        bad(
            "negvel.csv",
            with_line(8, "0,7,3.0,1.0,-inf,0"),
            &["negvel.csv", "`vx`", "not finite"],
        ),
        bad(
            "text.csv",
            with_line(3, "0,2,abc,1.0,0,0"),
            &["text.csv", "row 3", "`x`", "cannot parse `abc`"],
        ),
        bad(
            "floatid.csv",
            with_line(3, "0,1.5,3.0,1.0,0,0"),
            &["floatid.csv", "`id`", "not an integer"],
        ),
        bad(
            "short.csv",
            with_line(4, "0,3,3.0"),
            &["short.csv", "row 4", "fields"],
        ),
        bad(
            "outx.csv",
            with_line(10, "0,9,25.0,1.0,0,0"),
            &["outx.csv", "row 10", "`x`", "outside the box"],
        ),
        bad(
            "negx.csv",
            with_line(10, "0,9,-0.5,1.0,0,0"),
            &["negx.csv", "`x`", "outside the box"],
        ),
        bad(
            "belowfloor.csv",
            with_line(11, "0,10,3.0,0.2,0,0"),
            &["belowfloor.csv", "row 11", "`z`", "below the floor"],
        ),
        bad(
            "dupid.csv",
            with_line(12, "0,3,13.0,13.0,0,0"),
            &["dupid.csv", "`id`", "duplicate particle id 3"],
        ),
        bad(
            "timeback.csv",
            csv.clone() + "0.1,0,1.0,1.0,0,0\n",
            &["timeback.csv", "`t`", "before the previous"],
        ),
        bad(
            "countmismatch.csv",
            lines[..lines.len() - 1].join("\n") + "\n",
            &["countmismatch.csv", "snapshot 3", "19 particles", "20"],
        ),
        bad(
            "newid.csv",
            with_line(lines.len() - 1, "0.5,99,3.0,1.0,0,0"),
            &[
                "newid.csv",
                "snapshot 3",
                "id 99",
                "not in the first snapshot",
            ],
        ),
        bad(
            "truncated.parquet",
            pq_bytes[..pq_bytes.len() / 2].to_vec(),
            &["truncated.parquet", "Parquet"],
        ),
        bad(
            "garbage.parquet",
            b"PAR1 this is not parquet at all PAR1".to_vec(),
            &["garbage.parquet", "Parquet"],
        ),
        bad(
            "lmp_badsection.dump",
            lmp_with(&|l| l[4] = "ITEM: NUMBER OF ATOMZ".into()),
            &["lmp_badsection.dump", "line 5", "unknown section"],
        ),
        bad(
            "lmp_count.dump",
            lmp_with(&|l| l[5] = "21".into()),
            &[
                "lmp_count.dump",
                "NUMBER OF ATOMS is 21",
                "ATOMS section has 20 lines",
            ],
        ),
        bad(
            "lmp_truncated.dump",
            lmp_with(&|l| l.truncate(l.len() - 3)),
            &["lmp_truncated.dump", "file ends after 17 atom lines"],
        ),
        bad(
            "lmp_nonnum.dump",
            lmp_with(&|l| l[12] = "1 1 xx 1.0 0 0 0 0".into()),
            &["lmp_nonnum.dump", "line 13", "`x`", "cannot parse `xx`"],
        ),
        bad(
            "lmp_fields.dump",
            lmp_with(&|l| l[12] = "1 1 1.0 1.0".into()),
            &["lmp_fields.dump", "line 13", "fields"],
        ),
        bad(
            "lmp_nocol.dump",
            lmp_with(&|l| l[10] = "ITEM: ATOMS id type x y z vx vz".into()),
            &["lmp_nocol.dump", "no column for `vz`"],
        ),
        bad(
            "lmp_nan.dump",
            lmp_with(&|l| l[14] = "2 1 5.0 nan 0 0 0 0".into()),
            &["lmp_nan.dump", "line 15", "`z`", "not finite"],
        ),
        bad(
            "lmp_box.dump",
            lmp_with(&|l| l[7] = "0 twenty".into()),
            &["lmp_box.dump", "line 8", "BOX BOUNDS"],
        ),
        bad(
            "lmp_notime.dump",
            lammps_text_opts(&good, 0.0, 0.0, false),
            &["lmp_notime.dump", "--lammps-dt"],
        ),
        bad(
            "unknown.txt",
            csv.clone(),
            &["unknown.txt", "unknown extension"],
        ),
        bad(
            "latin1.csv",
            b"t,id,x,z,vx,vz\n0,1,\xe9,1,0,0\n".to_vec(),
            &["latin1.csv", "UTF-8"],
        ),
    ];
    let mut ov = bad(
        "overlap.csv",
        with_line(
            3,
            &format!("0,2,{},{},0,0", good[0].1[0].1 + 0.3, good[0].1[0].2),
        ),
        &["overlap.csv", "overlap"],
    );
    ov.flags = vec!["--check-overlap"];
    v.push(ov);
    let mut walls = bad(
        "walls.csv",
        with_line(1, "0,0,0.2,1.0,0,0"),
        &["walls.csv", "row 1", "`x`", "walls"],
    );
    walls.flags = vec!["--boundary", "walls"];
    v.push(walls);
    let mut ceil = bad(
        "ceiling.csv",
        with_line(2, "0,1,3.0,8.0,0,0"),
        &["ceiling.csv", "row 2", "above the ceiling"],
    );
    ceil.flags = vec!["--ceiling", "5"];
    v.push(ceil);
    let mut si = bad(
        "si_nodiam.csv",
        csv.clone(),
        &["--units si needs the diameter"],
    );
    si.flags = vec!["--units", "si"];
    v.push(si);
    // Wrong column types in Parquet: x as strings, id as floats.
    {
        use arrow::array::{ArrayRef, Float64Array, StringArray};
        use arrow::datatypes::{DataType, Field, Schema};
        use std::sync::Arc;
        let mk = |name: &str, xs: ArrayRef, ids: ArrayRef| -> Vec<u8> {
            let schema = Arc::new(Schema::new(vec![
                Field::new("t", DataType::Float64, false),
                Field::new("id", ids.data_type().clone(), false),
                Field::new("x", xs.data_type().clone(), false),
                Field::new("z", DataType::Float64, false),
                Field::new("vx", DataType::Float64, false),
                Field::new("vz", DataType::Float64, false),
            ]));
            let f64s = |v: f64| -> ArrayRef { Arc::new(Float64Array::from(vec![v; 2])) };
            let b = arrow::array::RecordBatch::try_new(
                schema.clone(),
                vec![f64s(0.0), ids, xs, f64s(1.0), f64s(0.0), f64s(0.0)],
            )
            .unwrap();
            let p = dir.join(name);
            let f = std::fs::File::create(&p).unwrap();
            let mut w = parquet::arrow::ArrowWriter::try_new(f, schema, None).unwrap();
            w.write(&b).unwrap();
            w.close().unwrap();
            std::fs::read(&p).unwrap()
        };
        let ids: ArrayRef = Arc::new(arrow::array::Int64Array::from(vec![0, 1]));
        let xs: ArrayRef = Arc::new(StringArray::from(vec!["1.0", "3.0"]));
        v.push(bad(
            "xstring.parquet",
            mk("xstring.tmp", xs, ids.clone()),
            &["xstring.parquet", "`x`", "floating-point", "Utf8"],
        ));
        let fids: ArrayRef = Arc::new(Float64Array::from(vec![0.0, 1.0]));
        let x2: ArrayRef = Arc::new(Float64Array::from(vec![1.0, 3.0]));
        v.push(bad(
            "idfloat.parquet",
            mk("idfloat.tmp", x2, fids),
            &["idfloat.parquet", "`id`", "integer"],
        ));
    }
    v
}

#[test]
fn bad_inputs_fail_specifically_and_leave_the_store_unchanged() {
    let d = TempDir::new("bad");
    let store = d.join("store");
    // A store with one committed run, so "unchanged" covers existing data too.
    let f = d.join("good.csv");
    std::fs::write(&f, csv_text(&make_data(2, N, 5, 0.0), true)).unwrap();
    append_ok(&store, &f, &[]);
    let before = tree_hash(&store);
    let inputs = d.join("bad");
    std::fs::create_dir_all(&inputs).unwrap();
    let cases = corpus(&inputs);
    assert!(cases.len() >= 25, "corpus has {} cases", cases.len());
    let mut seen = std::collections::HashSet::new();
    for c in &cases {
        let p = inputs.join(c.name);
        std::fs::write(&p, &c.content).unwrap();
        let mut args = vec!["append", p.to_str().unwrap(), "--width", "20"];
        args.extend(c.flags.iter().copied());
        let o = run(&store, &args);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(
            !o.status.success(),
            "{} was accepted: {}",
            c.name,
            String::from_utf8_lossy(&o.stdout)
        );
        assert_eq!(o.status.code(), Some(2), "{}", c.name);
        for e in &c.expect {
            assert!(
                err.contains(e),
                "{}: error does not mention {e:?}: {err}",
                c.name
            );
        }
        assert!(
            seen.insert(err.clone()),
            "{}: same error as another case: {err}",
            c.name
        );
        assert_eq!(tree_hash(&store), before, "{} changed the store", c.name);
    }
    // A non-UTF-8 path, and several files where only the last is bad: nothing is written.
    {
        use std::os::unix::ffi::OsStrExt;
        let name = std::ffi::OsStr::from_bytes(b"bad-\xff.csv");
        let p = inputs.join(name);
        std::fs::write(&p, csv_text(&make_data(2, N, 6, 0.0), true)).unwrap();
        let o = frostbed()
            .arg("append")
            .arg(&p)
            .args(["--width", "20", "--store"])
            .arg(&store)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains("not valid UTF-8"),
            "{err}"
        );
        assert_eq!(tree_hash(&store), before);
        let g2 = d.join("good2.csv");
        std::fs::write(&g2, csv_text(&make_data(2, N, 7, 0.0), true)).unwrap();
        let o = run(
            &store,
            &[
                "append",
                g2.to_str().unwrap(),
                inputs.join("nan.csv").to_str().unwrap(),
                "--width",
                "20",
            ],
        );
        assert!(!o.status.success());
        assert_eq!(
            tree_hash(&store),
            before,
            "a failed multi-file append wrote something"
        );
    }
    assert_eq!(scalar_i64(&store, "SELECT count(*) FROM snapshots"), 40);
}

#[test]
fn concurrent_appends_keep_every_row_exactly_once() {
    let d = TempDir::new("conc");
    let store = d.join("store");
    let files: Vec<PathBuf> = (0..4)
        .map(|k| {
            let p = d.join(&format!("r{k}.parquet"));
            write_parquet(&p, &make_data(50, 200, 100 + k, k as f64 * 1000.0));
            p
        })
        .collect();
    for round in 0..3 {
        let children: Vec<_> = files
            .iter()
            .map(|f| {
                frostbed()
                    .args(["append", f.to_str().unwrap(), "--width", "20", "--store"])
                    .arg(&store)
                    .stdout(std::process::Stdio::piped())
                    .stderr(std::process::Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for c in children {
            let o = c.wait_with_output().unwrap();
            assert!(
                o.status.success(),
                "round {round}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
    }
    assert_eq!(scalar_i64(&store, "SELECT count(*) FROM runs"), 4);
    assert_eq!(
        scalar_i64(&store, "SELECT count(*) FROM snapshots"),
        4 * 50 * 200
    );
    let dup = scalar_i64(&store, "SELECT count(*) FROM (SELECT run, t, id, count(*) AS c FROM snapshots GROUP BY run, t, id) WHERE c > 1");
    assert_eq!(dup, 0);
    let per_run = query(
        &store,
        "SELECT run, count(*) AS n FROM snapshots GROUP BY run",
    );
    assert!(per_run.iter().all(|r| r["n"] == 10_000), "{per_run:?}");
    assert!(leftovers(&store).is_empty(), "{:?}", leftovers(&store));
}

/// Tiny deterministic RNG for kill times.
struct Lcg(u64);
impl Lcg {
    fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn sigkill_during_append_keeps_all_or_none() {
    let d = TempDir::new("killapp");
    let store = d.join("store");
    // A committed run that must survive every kill.
    let base = d.join("base.parquet");
    write_parquet(&base, &make_data(10, 200, 1, 0.0));
    ok(
        &store,
        &[
            "append",
            base.to_str().unwrap(),
            "--width",
            "20",
            "--run",
            "base",
        ],
    );
    let big_rows = 400 * 500;
    let append_cmd = |f: &Path, run: &str| {
        let mut c = frostbed();
        c.args([
            "append",
            f.to_str().unwrap(),
            "--width",
            "20",
            "--run",
            run,
            "--store",
        ])
        .arg(&store)
        .env("FROSTBED_TEST_ROW_GROUP_ROWS", "10000")
        .env("FROSTBED_TEST_ROW_GROUP_DELAY_MS", "15")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null());
        c
    };
    // Time one full append to choose kill points across validation, writing and commit.
    let f0 = d.join("big0.parquet");
    write_parquet(&f0, &make_data(400, 500, 1000, 0.0));
    let t0 = Instant::now();
    assert!(append_cmd(&f0, "big0").status().unwrap().success());
    let full = t0.elapsed().as_secs_f64();
    let mut rng = Lcg(42);
    let (mut none, mut all, mut mid_write) = (0, 0, 0);
    for k in 1..=22 {
        let f = d.join(&format!("big{k}.parquet"));
        write_parquet(&f, &make_data(400, 500, 1000 + k, 0.0));
        let run_id = format!("big{k}");
        let mut child = append_cmd(&f, &run_id).spawn().unwrap();
        let at = Duration::from_secs_f64(rng.unit() * full * 1.05);
        std::thread::sleep(at);
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        // Killed mid-write: a staging area or temporary file was left behind.
        if !leftovers(&store).is_empty() {
            mid_write += 1;
        }
        // The next command recovers and cleans up; the dataset reads cleanly.
        let rows = scalar_i64(
            &store,
            &format!("SELECT count(*) FROM snapshots WHERE run = '{run_id}'"),
        );
        let cat = scalar_i64(
            &store,
            &format!("SELECT count(*) FROM runs WHERE run = '{run_id}'"),
        );
        assert!(
            (rows == 0 && cat == 0) || (rows == big_rows && cat == 1),
            "kill {k} at {at:?}: {rows} rows, {cat} catalog entries"
        );
        if rows == 0 {
            none += 1
        } else {
            all += 1
        }
        assert_eq!(
            scalar_i64(&store, "SELECT count(*) FROM snapshots WHERE run = 'base'"),
            2000
        );
        assert_eq!(
            scalar_i64(&store, "SELECT count(*) FROM snapshots WHERE run = 'big0'"),
            big_rows
        );
        assert!(
            scalar_i64(
                &store,
                "SELECT count(*) FROM (SELECT sum(x) FROM snapshots)"
            ) == 1
        );
        assert!(
            leftovers(&store).is_empty(),
            "kill {k}: {:?}",
            leftovers(&store)
        );
        // Appending again after the kill completes the run (or is a no-op).
        let o = append_cmd(&f, &run_id).output().unwrap();
        assert!(o.status.success());
        assert_eq!(
            scalar_i64(
                &store,
                &format!("SELECT count(*) FROM snapshots WHERE run = '{run_id}'")
            ),
            big_rows
        );
    }
    eprintln!(
        "append kills: {none} left nothing, {all} left the whole append, {mid_write} interrupted a write (full append {full:.2} s)"
    );
    assert!(none >= 3, "too few kills landed before the commit: {none}");
    assert!(
        mid_write >= 3,
        "too few kills landed while files were being written: {mid_write}"
    );
}

#[test]
fn sigkill_during_streaming_write_loses_no_committed_row() {
    let d = TempDir::new("killstream");
    let store = d.join("store");
    let mut rng = Lcg(7);
    let (mut landed_mid, mut temp_left) = (0, 0);
    for k in 0..21 {
        let run_id = format!("stream{k}");
        let mut child = frostbed()
            .args([
                "bench-store",
                "--rows",
                "400000",
                "--particles",
                "500",
                "--row-group-rows",
                "5000",
                "--commit-every",
                "20",
                "--no-read",
                "--run",
                &run_id,
                "--store",
            ])
            .arg(&store)
            .env("FROSTBED_TEST_ROW_GROUP_DELAY_MS", "5")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let reader = std::thread::spawn(move || {
            let mut last = 0i64;
            for line in std::io::BufReader::new(stdout)
                .lines()
                .map_while(Result::ok)
            {
                if let Some(n) = line.strip_prefix("committed ") {
                    last = n.trim().parse().unwrap();
                }
            }
            last
        });
        std::thread::sleep(Duration::from_secs_f64(0.05 + rng.unit() * 0.6));
        let _ = child.kill();
        let _ = child.wait();
        let committed = reader.join().unwrap();
        if !leftovers(&store).is_empty() {
            temp_left += 1; // killed with a part file half-written
        }
        let rows = scalar_i64(
            &store,
            &format!("SELECT count(*) FROM snapshots WHERE run = '{run_id}'"),
        );
        assert!(
            rows >= committed,
            "kill {k}: {rows} rows visible < {committed} committed"
        );
        assert_eq!(rows % 500, 0, "kill {k}: a partial snapshot is visible");
        assert_eq!(
            rows % (20 * 500),
            0,
            "kill {k}: a partial commit is visible"
        );
        if rows < 400_000 {
            landed_mid += 1;
        }
        let snaps = scalar_i64(
            &store,
            &format!("SELECT count(DISTINCT t) FROM snapshots WHERE run = '{run_id}'"),
        );
        assert_eq!(snaps * 500, rows);
        let cat = scalar_i64(
            &store,
            &format!("SELECT count(*) FROM runs WHERE run = '{run_id}'"),
        );
        assert!(
            cat == 1 || (rows == 0 && cat == 0),
            "kill {k}: {rows} rows but {cat} catalog entries"
        );
        assert!(
            leftovers(&store).is_empty(),
            "kill {k}: {:?}",
            leftovers(&store)
        );
    }
    eprintln!("stream kills: {landed_mid} before the run ended, {temp_left} with a part file half-written");
    assert!(landed_mid >= 10, "only {landed_mid} kills landed mid-run");
    assert!(
        temp_left >= 5,
        "only {temp_left} kills interrupted a part file"
    );
}

#[test]
fn stage_tables_replace_rows_for_the_same_key_and_are_queryable() {
    use arrow::array::{Float64Array, RecordBatch, StringArray};
    use arrow::datatypes::{DataType, Field, Schema};
    use frostbed::store::Store;
    use std::sync::Arc;
    let d = TempDir::new("stage");
    let store = Store::open(d.join("store")).unwrap();
    let schema = Arc::new(Schema::new(vec![
        Field::new("settings", DataType::Utf8, false),
        Field::new("z", DataType::Float64, false),
        Field::new("nu", DataType::Float64, false),
    ]));
    let batch = |s: &str, n: usize, v: f64| {
        RecordBatch::try_new(
            schema.clone(),
            vec![
                Arc::new(StringArray::from(vec![s; n])),
                Arc::new(Float64Array::from(
                    (0..n).map(|i| i as f64).collect::<Vec<_>>(),
                )),
                Arc::new(Float64Array::from(vec![v; n])),
            ],
        )
        .unwrap()
    };
    let units = [("z", "D"), ("nu", "1")];
    store
        .replace_rows(
            "profiles",
            &[("run", "r1")],
            "bw0.5",
            schema.clone(),
            &[batch("bw=0.5", 10, 1.0)],
            &units,
        )
        .unwrap();
    store
        .replace_rows(
            "profiles",
            &[("run", "r1")],
            "bw0.5",
            schema.clone(),
            &[batch("bw=0.5", 7, 2.0)],
            &units,
        )
        .unwrap();
    store
        .replace_rows(
            "profiles",
            &[("run", "r1")],
            "bw1",
            schema.clone(),
            &[batch("bw=1", 3, 3.0)],
            &units,
        )
        .unwrap();
    store
        .replace_rows(
            "profiles",
            &[("run", "r2")],
            "bw1",
            schema.clone(),
            &[batch("bw=1", 4, 4.0)],
            &units,
        )
        .unwrap();
    let root = store.root().to_path_buf();
    assert_eq!(
        scalar_i64(
            &root,
            "SELECT count(*) FROM profiles WHERE run = 'r1' AND settings = 'bw=0.5'"
        ),
        7
    );
    assert_eq!(scalar_i64(&root, "SELECT count(*) FROM profiles"), 14);
    let s = query(&root, "SELECT sum(nu) AS s FROM profiles WHERE run = 'r1'");
    assert!((s[0]["s"].as_f64().unwrap() - (7.0 * 2.0 + 3.0 * 3.0)).abs() < 1e-12);
    assert!(store
        .replace_rows("../evil", &[], "k", schema.clone(), &[], &units)
        .is_err());
}

#[test]
fn streaming_writer_api_commits_and_hashes_like_append() {
    use frostbed::store::{RunEntry, Scales, SourceKind, Store, WriterOptions};
    let d = TempDir::new("api");
    let root = d.join("store");
    let store = Store::open(&root).unwrap();
    let data = make_data(30, N, 11, 0.0);
    let mut e = RunEntry::new(
        "sim-a",
        SourceKind::Simulated,
        "frostbed simulate",
        "frostbed-simulate",
        N as u64,
        20.0,
        "periodic",
        Scales::default(),
    );
    e.seed = Some(3);
    store.begin_run(&e).unwrap();
    assert!(
        store.begin_run(&e).is_err(),
        "a second begin_run of the same id must fail"
    );
    let opts = WriterOptions {
        row_group_rows: 64,
        rows_per_file: 256,
        zstd_level: 1,
    };
    let mut w = store
        .snapshot_writer("sim-a", false, Some("{\"scene\":1}"), opts)
        .unwrap();
    for (t, rows) in &data {
        let ids: Vec<i64> = rows.iter().map(|r| r.0).collect();
        let col = |f: fn(&Row) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
        w.push_snapshot(
            *t,
            &ids,
            &col(|r| r.1),
            &col(|r| r.2),
            &col(|r| r.3),
            &col(|r| r.4),
            None,
        )
        .unwrap();
    }
    let files = w.finish().unwrap();
    assert_eq!(files.len(), 3); // 600 rows, 256 per file
    let running = query(&root, "SELECT status FROM runs");
    assert_eq!(running[0]["status"], "running");
    let done = store.complete_run("sim-a").unwrap();
    assert_eq!(done.n_rows, 600);
    assert_eq!(done.n_snapshots, 30);
    // The same data appended from CSV has the same content hash, so it is a no-op.
    let f = d.join("same.csv");
    std::fs::write(&f, csv_text(&data, true)).unwrap();
    let out = append_ok(&root, &f, &[]);
    assert!(
        out.contains("already present") && out.contains("sim-a"),
        "{out}"
    );
    // File metadata: schema version, units, scene.
    let file = std::fs::File::open(&files[0]).unwrap();
    let r = parquet::file::reader::SerializedFileReader::new(file).unwrap();
    use parquet::file::reader::FileReader;
    let kv = r
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .unwrap()
        .clone();
    let get = |k: &str| {
        kv.iter()
            .find(|x| x.key == k)
            .and_then(|x| x.value.clone())
            .unwrap()
    };
    assert_eq!(get("frostbed.schema_version"), "1");
    assert!(get("frostbed.units").contains("\"vx\":\"sqrt(g D)\""));
    assert_eq!(get("frostbed.scene"), "{\"scene\":1}");
    assert_eq!(r.metadata().num_row_groups(), 4);
}
