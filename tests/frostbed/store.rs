//! Store: append (Parquet, CSV, LAMMPS), units, catalog, no-op re-appends, stage
//! tables and the streaming-writer API.

use crate::common::assert_float_statistics_readable;
use crate::store_support::*;

const N: usize = 20;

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
    // One run is text or JSON; the list's csv and parquet are refused, not ignored.
    for fmt in ["csv", "parquet"] {
        let o = run(&store, &["runs", "show", "csvrun", "--format", fmt]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{fmt}: {err}");
        assert!(err.contains("--format json"), "{fmt}: {err}");
    }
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
    assert_eq!(assert_float_statistics_readable(&root.join("profiles")), 3);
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
    // Snapshots and catalog: float statistics every reader uses (`store::footer`).
    assert_eq!(assert_float_statistics_readable(&root.join("snapshots")), 3);
    assert_eq!(assert_float_statistics_readable(&root.join("runs")), 1);
}

/// A store that exists but holds nothing answers with no rows; a store directory that does
/// not exist (a mistyped `--store`) is an error naming it, for every command that reads
/// one, and none of them creates it.
#[test]
fn empty_store_queries_return_no_rows_and_a_missing_store_is_an_error() {
    let d = TempDir::new("empty");
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    assert_eq!(scalar_i64(&empty, "SELECT count(*) FROM snapshots"), 0);
    assert_eq!(scalar_i64(&empty, "SELECT count(*) FROM runs"), 0);
    assert!(ok(&empty, &["runs"]).contains("(0 rows)"));
    let store = d.join("never-created");
    for args in [
        &["query", "SELECT count(*) FROM runs"][..],
        &["runs"],
        &["bin"],
        &["fit"],
        &["frozen"],
        &["regress"],
        &["report", "--out", d.join("report").to_str().unwrap()],
    ] {
        let out = run(&store, args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("never-created") && err.contains("no such directory"),
            "{args:?}: {err}"
        );
    }
    assert!(
        !store.exists(),
        "read-only commands must not create the store"
    );
}

#[test]
fn query_output_formats_and_rough_disks_with_smooth_ones() {
    let d = TempDir::new("fmt");
    let store = d.join("store");
    let smooth = d.join("smooth.csv");
    std::fs::write(&smooth, csv_text(&make_data(2, N, 21, 0.0), true)).unwrap();
    append_ok(&store, &smooth, &["--run", "smooth"]);
    // Rough disks: an omega column (in any position).
    let mut s = String::from("omega,t,id,x,z,vx,vz\n");
    for (t, rows) in make_data(3, N, 22, 0.0) {
        for (id, x, z, vx, vz) in rows {
            s.push_str(&format!("{},{t},{id},{x},{z},{vx},{vz}\n", 0.5 * id as f64));
        }
    }
    let rough = d.join("rough.csv");
    std::fs::write(&rough, s).unwrap();
    append_ok(&store, &rough, &["--run", "rough"]);
    let rows = query(
        &store,
        "SELECT run, count(*) AS n, count(omega) AS n_omega, sum(omega) AS s FROM snapshots GROUP BY run ORDER BY run",
    );
    assert_eq!(rows[0]["run"], "rough");
    assert_eq!(rows[0]["n_omega"], 60);
    assert!((rows[0]["s"].as_f64().unwrap() - 3.0 * 0.5 * 190.0).abs() < 1e-9);
    assert_eq!(rows[1]["run"], "smooth");
    assert_eq!(rows[1]["n_omega"], 0);
    let e = query(&store, "SELECT with_omega FROM runs WHERE run = 'rough'");
    assert_eq!(e[0]["with_omega"], true);
    // CSV and Parquet outputs.
    let csv = ok(
        &store,
        &[
            "query",
            "SELECT run, id FROM snapshots WHERE t = 0 ORDER BY run, id",
            "--format",
            "csv",
        ],
    );
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "run,id");
    assert_eq!(lines.len(), 1 + 2 * N);
    assert_eq!(lines[1], "rough,0");
    let out = d.join("out.parquet");
    ok(
        &store,
        &[
            "query",
            "SELECT * FROM snapshots",
            "--format",
            "parquet",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let f = std::fs::File::open(&out).unwrap();
    use parquet::file::reader::FileReader;
    let r = parquet::file::reader::SerializedFileReader::new(f).unwrap();
    assert_eq!(r.metadata().file_metadata().num_rows(), 100);
    let no_out = run(&store, &["query", "SELECT 1", "--format", "parquet"]);
    assert!(!no_out.status.success());
    out_is_written_whole_or_not_at_all(&d, &store);
    // A smooth run exported from this mixed store carries an all-null omega column; it
    // appends back as smooth data with the same content, so as the run already there.
    let back = d.join("smooth-back.parquet");
    ok(
        &store,
        &[
            "query",
            "SELECT t, id, x, z, vx, vz, omega FROM snapshots WHERE run = 'smooth'",
            "--format",
            "parquet",
            "--out",
            back.to_str().unwrap(),
        ],
    );
    let out = run(
        &store,
        &[
            "append",
            back.to_str().unwrap(),
            "--width",
            "20",
            "--run",
            "smooth-back",
        ],
    );
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{said}");
    assert!(
        said.contains("already present") && said.contains("is run smooth "),
        "{said}"
    );
    // A query polars rejects: its reason and a hint, not its query plan.
    let dup = run(&store, &["query", "SELECT min(x), max(x) FROM snapshots"]);
    let err = String::from_utf8_lossy(&dup.stderr);
    assert!(!dup.status.success());
    assert!(
        err.contains("duplicate output name") && err.contains("hint: name every"),
        "{err}"
    );
    assert!(!err.contains("Resolved plan"), "{err}");
}

#[test]
fn lammps_scaled_coordinates_walls_and_run_conflicts() {
    let d = TempDir::new("lmp2");
    let store = d.join("store");
    let data = make_data(2, N, 31, 0.0);
    // Scaled coordinates xs, ys in a box [2, 22] x [1, 101]; no ITEM: TIME, so --lammps-dt.
    let mut s = String::new();
    for (k, (_, rows)) in data.iter().enumerate() {
        s.push_str(&format!(
            "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}\n",
            k * 100,
            rows.len()
        ));
        s.push_str(
            "ITEM: BOX BOUNDS ff ff pp\n2 22\n1 101\n-0.5 0.5\nITEM: ATOMS id xs ys vx vy\n",
        );
        for (id, x, z, vx, vz) in rows {
            s.push_str(&format!("{id} {} {} {vx} {vz}\n", x / 20.0, z / 100.0));
        }
    }
    let f = d.join("scaled.dump");
    std::fs::write(&f, s).unwrap();
    let out = ok(
        &store,
        &[
            "append",
            f.to_str().unwrap(),
            "--lammps-dt",
            "0.0025",
            "--run",
            "scaled",
        ],
    );
    assert!(out.contains("appended"), "{out}");
    let rows = query(
        &store,
        "SELECT t, x, z FROM snapshots WHERE id = 4 ORDER BY t",
    );
    assert!((rows[1]["t"].as_f64().unwrap() - 0.25).abs() < 1e-12);
    assert!((rows[1]["x"].as_f64().unwrap() - data[1].1[4].1).abs() < 1e-9);
    assert!((rows[1]["z"].as_f64().unwrap() - data[1].1[4].2).abs() < 1e-9);
    let e = query(&store, "SELECT boundary FROM runs");
    assert_eq!(e[0]["boundary"], "walls"); // from the `ff` x flag
                                           // The same run id with different data is refused, and nothing changes.
    let other = d.join("other.csv");
    std::fs::write(&other, csv_text(&make_data(2, N, 32, 0.0), true)).unwrap();
    let before = tree_hash(&store);
    let o = run(
        &store,
        &[
            "append",
            other.to_str().unwrap(),
            "--width",
            "20",
            "--run",
            "scaled",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("already exists with different content"),
        "{err}"
    );
    assert_eq!(tree_hash(&store), before);
}

/// A catalog written before a column existed (here: `engine_code`, dropped from the file)
/// still reads: the column is null, in a store of only such entries as in a mixed one.
#[test]
fn catalog_columns_added_since_read_as_null() {
    let d = TempDir::new("oldcat");
    let store = d.join("store");
    let f = d.join("run.csv");
    std::fs::write(&f, csv_text(&make_data(3, N, 2, 0.0), true)).unwrap();
    append_ok(&store, &f, &["--run", "old"]);
    let path = store.join("runs").join("old.parquet");
    crate::common::rewrite_parquet(&path, |_, batches| {
        let keep: Vec<usize> = (0..batches[0].num_columns())
            .filter(|&i| batches[0].schema().field(i).name() != "engine_code")
            .collect();
        assert_eq!(keep.len() + 1, batches[0].num_columns());
        for b in batches.iter_mut() {
            *b = b.project(&keep).unwrap();
        }
    });
    let rows = query(&store, "SELECT run, engine_code FROM runs");
    assert_eq!(rows.len(), 1);
    assert!(rows[0]["engine_code"].is_null(), "{rows:?}");
    // Beside an entry that has the column.
    let f2 = d.join("run2.csv");
    std::fs::write(&f2, csv_text(&make_data(3, N, 3, 0.0), true)).unwrap();
    append_ok(&store, &f2, &["--run", "new"]);
    let rows = query(&store, "SELECT run, engine_code FROM runs ORDER BY run");
    assert_eq!(rows.len(), 2, "{rows:?}");
    assert!(
        rows.iter().all(|r| r["engine_code"].is_null()),
        "imported runs: {rows:?}"
    );
}

#[test]
fn snappy_parquet_from_pyarrow_pandas_duckdb_defaults_is_imported() {
    use parquet::basic::Compression;
    use parquet::file::properties::WriterProperties;
    let d = TempDir::new("snappy");
    let store = d.join("store");
    // Our schema, snappy-compressed (the default of pyarrow, pandas and DuckDB).
    let plain = d.join("plain.parquet");
    let data = make_data(3, 20, 21, 0.0);
    write_parquet(&plain, &data);
    let f = std::fs::File::open(&plain).unwrap();
    let r = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .unwrap()
        .build()
        .unwrap();
    let batches: Vec<_> = r.map(|b| b.unwrap()).collect();
    let snappy = d.join("snappy.parquet");
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .build();
    crate::common::write_batches(&snappy, &batches, props);
    let out = append_ok(&store, &snappy, &["--run", "snappy"]);
    assert!(out.contains("appended") && out.contains("60 rows"), "{out}");
    // Same content as the uncompressed file.
    let again = append_ok(&store, &plain, &[]);
    assert!(again.contains("already present"), "{again}");
}

#[test]
fn runs_list_writes_parquet_to_out_and_an_unknown_width_names_the_file() {
    let d = TempDir::new("runs-out");
    let store = d.join("store");
    let f = d.join("nowidth.csv");
    std::fs::write(&f, csv_text(&make_data(2, 20, 31, 0.0), true)).unwrap();
    let o = run(&store, &["append", f.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("nowidth.csv") && err.contains("`width`") && err.contains("unknown"),
        "{err}"
    );
    append_ok(&store, &f, &[]);
    let out = d.join("runs.parquet");
    ok(
        &store,
        &[
            "runs",
            "--format",
            "parquet",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let r = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(
        std::fs::File::open(&out).unwrap(),
    )
    .unwrap()
    .build()
    .unwrap();
    assert_eq!(r.map(|b| b.unwrap().num_rows()).sum::<usize>(), 1);
}

/// `--out` is all or nothing: a write that fails part-way (here a file-size limit, with
/// SIGXFSZ ignored so that the write returns EFBIG) leaves the previous file as it was and
/// no temporary beside it, and the error names the file; `--out /dev/stdout` (a special
/// file) is written directly.
fn out_is_written_whole_or_not_at_all(d: &TempDir, store: &std::path::Path) {
    let target = d.join("big.csv");
    std::fs::write(&target, "previous\n").unwrap();
    let sql = "SELECT * FROM snapshots";
    let big = ok(store, &["query", sql, "--format", "csv"]);
    assert!(big.len() > 8192, "{} bytes", big.len());
    let out = std::process::Command::new("sh")
        .arg("-c")
        .arg("ulimit -f 4; trap '' XFSZ; exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_frostbed"))
        .args(["query", sql, "--format", "csv", "--out"])
        .arg(&target)
        .arg("--store")
        .arg(store)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("big.csv"), "{err}");
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "previous\n");
    let dir: Vec<String> = std::fs::read_dir(d.join(""))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("big.csv"))
        .collect();
    assert_eq!(dir, vec!["big.csv".to_string()], "temporaries left behind");
    // Within the limit the file is replaced whole.
    ok(
        store,
        &[
            "query",
            sql,
            "--format",
            "csv",
            "--out",
            target.to_str().unwrap(),
        ],
    );
    assert_eq!(std::fs::read_to_string(&target).unwrap(), big);
    let direct = ok(
        store,
        &[
            "query",
            "SELECT 1 AS one",
            "--format",
            "csv",
            "--out",
            "/dev/stdout",
        ],
    );
    assert_eq!(direct.trim(), "one\n1");
}
