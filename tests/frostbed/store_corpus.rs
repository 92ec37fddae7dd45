//! Store: a corpus of bad inputs, each with its own specific error, a non-zero exit
//! and a store left byte-for-byte unchanged.

use std::path::Path;

use crate::store_support::*;

const N: usize = 20;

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
    // A huge NUMBER OF ATOMS fails on the short section, without allocating for it.
    v.push(bad(
        "natoms_huge.dump",
        lmp_with(&|l| l[5] = "99999999999999".into()),
        &[
            "natoms_huge.dump",
            "NUMBER OF ATOMS is 99999999999999",
            "20 lines",
        ],
    ));
    // -0 and 0 are the same time: a repeated snapshot (LAMMPS), or one snapshot with
    // every id twice (CSV, where rows of equal t form one snapshot).
    v.push(bad(
        "negzero.dump",
        lmp_with(&|l| l[1 + 11 + N] = "-0".into()),
        &["negzero.dump", "snapshot 2", "`t`", "repeats the previous"],
    ));
    v.push(bad(
        "negzero.csv",
        csv.replace("\n0.25,", "\n-0,"),
        &["negzero.csv", "snapshot 1", "duplicate particle id"],
    ));
    let mut mu = bad(
        "mu.csv",
        csv.clone(),
        &["mu.csv", "`mu`", "--mu 40", "disagrees"],
    );
    mu.flags = vec!["--mu", "40"];
    v.push(mu);
    // Non-finite or out-of-range metadata (it would reach the catalog as JSON null).
    for (name, flags, expect) in [
        ("ceil_nan.csv", vec!["--ceiling", "NaN"], "got NaN"),
        ("ceil_inf.csv", vec!["--ceiling", "inf"], "got inf"),
        ("ceil_low.csv", vec!["--ceiling", "0.5"], "got 0.5"),
        (
            "restitution.csv",
            vec!["--restitution", "1.5"],
            "between 0 and 1",
        ),
        (
            "temp_nan.csv",
            vec!["--temperature", "nan"],
            "`temperature`",
        ),
    ] {
        let mut b = bad(name, csv.clone(), &[name, "field", expect]);
        b.flags = flags;
        v.push(b);
    }
    let meta = dir.join("kick_nan.toml");
    std::fs::write(&meta, "[params]\nkick = nan\n").unwrap();
    let meta: &'static str = Box::leak(meta.to_string_lossy().into_owned().into_boxed_str());
    let mut kick = bad(
        "kick_nan.csv",
        csv.clone(),
        &["kick_nan.csv", "`params.kick`", "finite"],
    );
    kick.flags = vec!["--run-meta", meta];
    v.push(kick);
    v.push(bad(
        "box_nan.dump",
        lmp_with(&|l| l[7] = "0 nan".into()),
        &["box_nan.dump", "line 8", "BOX BOUNDS", "`0 nan`", "finite"],
    ));
    v.push(bad(
        "box_inf.dump",
        lmp_with(&|l| l[7] = "0 inf".into()),
        &["box_inf.dump", "line 8", "BOX BOUNDS", "`0 inf`", "finite"],
    ));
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
        let uids: ArrayRef = Arc::new(arrow::array::UInt64Array::from(vec![0, u64::MAX]));
        let x3: ArrayRef = Arc::new(Float64Array::from(vec![1.0, 3.0]));
        v.push(bad(
            "idu64.parquet",
            mk("idu64.tmp", x3, uids),
            &[
                "idu64.parquet",
                "row 2",
                "`id`",
                "18446744073709551615",
                "out of range",
            ],
        ));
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

/// The seed corpora of the ingest fuzz targets (`fuzz/seeds/{csv,lammps,parquet}`,
/// docs/fuzzing.md) are this module's corpus: every bad case above, by format, plus good
/// files of each format. The checked-in seeds must equal what the corpus makes now; after
/// an intended change of the corpus, rewrite them with
/// `FROSTBED_BLESS=1 cargo test --release --test frostbed store_corpus::fuzz_seeds`.
#[test]
fn fuzz_seeds_are_the_corpus() {
    let d = TempDir::new("seeds");
    let mut files: Vec<(String, Vec<u8>)> = corpus(&d.0)
        .into_iter()
        .map(|c| (c.name.to_string(), c.content))
        .collect();
    let good = make_data(3, N, 9, 0.0);
    files.push(("good.csv".into(), csv_text(&good, true).into_bytes()));
    files.push((
        "good.dump".into(),
        lammps_text(&good, 0.0, 0.0).into_bytes(),
    ));
    let pq = d.join("good.parquet");
    write_parquet(&pq, &good);
    files.push(("good.parquet".into(), std::fs::read(&pq).unwrap()));
    // Spins, columns in another order, an ignored column, CRLF line ends.
    let mut spun = String::from("id,t,z,x,vz,vx,omega,type\r\n");
    for (t, rows) in &good {
        for (k, (id, x, z, vx, vz)) in rows.iter().enumerate() {
            spun.push_str(&format!(
                "{id},{t},{z},{x},{vz},{vx},{},1\r\n",
                0.1 * k as f64
            ));
        }
    }
    files.push(("spins.csv".into(), spun.into_bytes()));
    let one = make_data(1, 4, 2, 1.5);
    files.push(("one.csv".into(), csv_text(&one, true).into_bytes()));
    files.push(("one.dump".into(), lammps_text(&one, 0.0, 0.0).into_bytes()));
    let seeds = crate::common::repo().join("fuzz/seeds");
    let bless = std::env::var_os("FROSTBED_BLESS").is_some();
    let mut want: Vec<std::path::PathBuf> = Vec::new();
    for (name, bytes) in files {
        let dir = match name.rsplit('.').next() {
            Some("csv") | Some("txt") => "csv",
            Some("dump") => "lammps",
            Some("parquet") => "parquet",
            _ => continue,
        };
        let path = seeds.join(dir).join(&name);
        if bless {
            std::fs::create_dir_all(seeds.join(dir)).unwrap();
            std::fs::write(&path, &bytes).unwrap();
        } else {
            let have = std::fs::read(&path).unwrap_or_default();
            assert!(
                have == bytes,
                "{} differs from the corpus case {name}. If the corpus changed on purpose: \
                 FROSTBED_BLESS=1 cargo test --release --test frostbed store_corpus::fuzz_seeds",
                path.display()
            );
        }
        want.push(path);
    }
    want.sort();
    let mut have: Vec<std::path::PathBuf> = ["csv", "lammps", "parquet"]
        .iter()
        .flat_map(|dir| std::fs::read_dir(seeds.join(dir)).into_iter().flatten())
        .flatten()
        .map(|e| e.path())
        .collect();
    have.sort();
    if bless {
        for stale in have.iter().filter(|p| !want.contains(p)) {
            std::fs::remove_file(stale).unwrap();
        }
    } else {
        assert_eq!(have, want, "fuzz/seeds has files the corpus does not make");
    }
    assert!(want.len() > 20, "{} seeds", want.len());
}
