"""Real clients read the frostbed store: Python polars, pandas (pyarrow) and DuckDB.

Builds a small store with the frostbed binary (CSV and LAMMPS appends, a streamed
"simulated" run with snapshots and a summary, and the tables of the analysis stages:
profiles, fits, frozen, regressions), then checks that each client reads every
table -- hive partitions included -- with the same row counts and values as
`frostbed query ... --format json`.

Run: `python3 -m pytest tests/python/test_clients.py` (or `python3 tests/python/test_clients.py`).
The binary is $FROSTBED_BIN, else $CARGO_TARGET_DIR/release/frostbed, else target/release/frostbed.
"""

import json
import math
import os
import pathlib
import subprocess
import tempfile

import duckdb
import pandas as pd
import polars as pl

ROOT = pathlib.Path(__file__).resolve().parents[2]


def binary():
    if os.environ.get("FROSTBED_BIN"):
        return os.environ["FROSTBED_BIN"]
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    return str(pathlib.Path(target) / "release" / "frostbed")


def fb(store, *args):
    out = subprocess.run([binary(), *args, "--store", str(store)], capture_output=True, text=True)
    assert out.returncode == 0, f"frostbed {args} failed: {out.stderr}"
    return out.stdout


def fq(store, sql):
    return json.loads(fb(store, "query", sql, "--format", "json"))


def make_store(tmp):
    store = tmp / "store"
    n, snaps = 30, 6
    csv_lines = ["t,id,x,z,vx,vz"]
    lmp = []
    for k in range(snaps):
        t = 0.5 * k
        lmp += [f"ITEM: TIME\n{t}", f"ITEM: TIMESTEP\n{k * 10}", f"ITEM: NUMBER OF ATOMS\n{n}",
                "ITEM: BOX BOUNDS pp ff pp\n0 30\n0 100\n-0.5 0.5", "ITEM: ATOMS id type x y vx vy"]
        for i in range(n):
            x = 1.0 + 2.0 * (i % 15) + 0.01 * k
            z = 0.6 + 2.0 * (i // 15) + 0.1 * math.sin(i + k)
            vx, vz = math.cos(3 * i + k) / 3, math.sin(5 * i - k) / 7
            csv_lines.append(f"{t},{i},{x},{z},{vx},{vz}")
            lmp.append(f"{i} 1 {x + 0.001} {z} {vx} {vz}")
    (tmp / "a.csv").write_text("\n".join(csv_lines) + "\n")
    (tmp / "b.dump").write_text("\n".join(lmp) + "\n")
    fb(store, "append", str(tmp / "a.csv"), "--width", "30", "--run", "csv-run", "--param-set", "demo")
    fb(store, "append", str(tmp / "b.dump"), "--run", "lmp-run", "--param-set", "demo")
    fb(store, "bench", "store", "--rows", "20000", "--particles", "100", "--no-read", "--run", "sim-run")
    # The analysis stages' tables (run-partitioned, and set-partitioned regressions).
    fb(store, "bin", "--blocks", "4")
    fb(store, "fit", "--run", "sim-run")
    fb(store, "frozen", "--run", "sim-run", "--window", "0.02")
    fb(store, "regress", "--run", "sim-run")
    return store


def tables(store):
    return sorted(p.name for p in store.iterdir() if p.is_dir() and not p.name.startswith("."))


def partitioned(store, table):
    return any(p.is_dir() for p in (store / table).iterdir())


def glob(store, table):
    return str(store / table / ("*/*.parquet" if partitioned(store, table) else "*.parquet"))


def numeric_columns(rows):
    num = lambda v: isinstance(v, (int, float)) and not isinstance(v, bool)
    return [k for k in rows[0] if all(num(r[k]) for r in rows)]


def check_table(store, table):
    ref = fq(store, f"SELECT * FROM {table}")
    assert ref, f"{table} is empty"
    nref = len(ref)
    hive = partitioned(store, table)
    key = "set" if table == "regressions" else "run"
    # polars
    lf = pl.scan_parquet(glob(store, table), hive_partitioning=hive)
    dpl = lf.collect()
    assert dpl.height == nref, (table, dpl.height, nref)
    # pandas (pyarrow dataset; hive partitions from the directory)
    dpd = pd.read_parquet(store / table) if hive else pd.concat(
        [pd.read_parquet(p) for p in sorted((store / table).glob("*.parquet"))])
    assert len(dpd) == nref, (table, len(dpd), nref)
    # DuckDB
    con = duckdb.connect()
    ddb = con.execute(f"SELECT * FROM read_parquet('{glob(store, table)}', hive_partitioning = {str(hive).lower()})").df()
    assert len(ddb) == nref, (table, len(ddb), nref)
    # Per-run counts and sums of every numeric column agree.
    assert key in dpl.columns and key in dpd.columns and key in ddb.columns, table
    cols = [c for c in numeric_columns(ref) if c in dpl.columns]
    agg = ", ".join(f"sum({c}) AS {c}" for c in cols)
    fref = {r[key]: r for r in fq(store, f"SELECT {key}, count(*) AS nrows_, {agg} FROM {table} GROUP BY {key}")}
    gpl = dpl.group_by(key).agg([pl.len().alias("nrows_")] + [pl.col(c).sum() for c in cols])
    gpd = dpd.assign(**{key: dpd[key].astype(str)}).groupby(key)
    gdb = ddb.assign(**{key: ddb[key].astype(str)}).groupby(key)
    for row in gpl.iter_rows(named=True):
        r = fref[row[key]]
        assert row["nrows_"] == r["nrows_"] == len(gpd.get_group(row[key])) == len(gdb.get_group(row[key])), (table, row[key])
        for c in cols:
            vals = [row[c], float(gpd.get_group(row[key])[c].sum()), float(gdb.get_group(row[key])[c].sum())]
            for v in vals:
                assert math.isclose(v, r[c], rel_tol=1e-12, abs_tol=1e-12), (table, row[key], c, v, r[c])
    return nref


def check_exact_rows(store):
    # A few individual rows: exact float equality across all readers.
    ref = fq(store, "SELECT run, t, id, x, z, vx, vz FROM snapshots WHERE id IN (0, 7, 29) ORDER BY run, t, id")
    dpl = (pl.scan_parquet(glob(store, "snapshots"), hive_partitioning=True)
           .filter(pl.col("id").is_in([0, 7, 29])).sort(["run", "t", "id"]).collect())
    ddb = duckdb.connect().execute(
        f"SELECT run, t, id, x, z, vx, vz FROM read_parquet('{glob(store, 'snapshots')}', hive_partitioning = true) "
        "WHERE id IN (0, 7, 29) ORDER BY run, t, id").fetchall()
    dpd = pd.read_parquet(store / "snapshots")
    dpd = dpd[dpd["id"].isin([0, 7, 29])].assign(run=lambda d: d["run"].astype(str)).sort_values(["run", "t", "id"])
    assert len(ref) == dpl.height == len(ddb) == len(dpd)
    for r, p, d, (_, q) in zip(ref, dpl.iter_rows(named=True), ddb, dpd.iterrows()):
        for i, c in enumerate(["run", "t", "id", "x", "z", "vx", "vz"]):
            assert r[c] == p[c] == d[i] == q[c], (c, r[c], p[c], d[i], q[c])


def check_float_statistics(store):
    # Every snapshot column has min/max statistics that pyarrow and DuckDB use (the float
    # columns are declared in the type-defined column order, src/store/footer.rs), and they
    # are the row group's true min and max.
    import pyarrow.parquet as pq
    files = sorted((store / "snapshots").glob("*/*.parquet"))
    assert files
    for f in files:
        pf = pq.ParquetFile(f)
        md = pf.metadata
        for g in range(md.num_row_groups):
            data = pf.read_row_group(g)
            for i in range(md.num_columns):
                col = md.row_group(g).column(i)
                st = col.statistics
                assert st is not None and st.has_min_max, (f, g, col.path_in_schema)
                vals = data.column(col.path_in_schema).to_pylist()
                assert (st.min, st.max) == (min(vals), max(vals)), (f, g, col.path_in_schema)
    # DuckDB: `stats_min_value`/`stats_max_value` are the statistics' current fields (it
    # reads them in either column order; `stats_min`/`stats_max` are the deprecated fields,
    # written for integers only).
    rows = duckdb.connect().execute(
        "SELECT path_in_schema, stats_min_value, stats_max_value "
        f"FROM parquet_metadata('{glob(store, 'snapshots')}')").fetchall()
    assert len(rows) == 6 * len(files)
    for name, lo, hi in rows:
        assert lo is not None and hi is not None, (name, lo, hi)


def test_clients_read_every_table():
    with tempfile.TemporaryDirectory() as tmp:
        store = make_store(pathlib.Path(tmp))
        names = tables(store)
        assert {"runs", "snapshots", "summary", "profiles", "fits", "frozen", "regressions"} <= set(names), names
        counts = {t: check_table(store, t) for t in names}
        assert counts["runs"] == 3
        assert counts["snapshots"] == 2 * 180 + 20000
        assert counts["summary"] == 200
        check_exact_rows(store)
        check_float_statistics(store)
        print("clients agree:", counts)


if __name__ == "__main__":
    test_clients_read_every_table()
    print("1 passed, 0 failed")
