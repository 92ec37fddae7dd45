"""Crystal rows at the bottom of the Koser-Quinn set-5 beds, and a density measure of the
frozen layers from the disk-slice area fraction (docs/reproduce-koser-quinn.md).

    python3 docs/scripts/crystal_rows.py STORE [SET]

Reads `snapshots` of every `SET-T*` run (default `set5`, N = 1000, mu = 40, L = 25 D,
reduced units) with polars and numpy. For each run, over the last 80% of its snapshots:
- the kinetic temperature T_kin = <(vx^2 + vz^2)/2> (m g D);
- the rows of the last snapshot's bottom crystal (from the floor up, while a row holds 20 to
  25 disks): their number, disks per row, spacing;
- the area-fraction profile (each disk's slices, 0.05 D bins) averaged over 1 D, the first
  height above 1 D where it falls below nu_th = pi/4, and the layers below it.
Then the OLS slope of those layers against T_kin below T_c, beside -mu/T_c.
"""
import glob
import math
import sys

import numpy as np
import polars as pl

store = sys.argv[1]
label = sys.argv[2] if len(sys.argv) > 2 else "set5"
L, MU, TC = 25.0, 40.0, 2.676476  # D, layers, T_c* of Luding's EOS at nu_th = pi/4
DZ = 0.05
edges = np.arange(0.0, 80.0 + DZ, DZ)
mids = 0.5 * (edges[1:] + edges[:-1])
offs = np.arange(-0.5 + DZ / 2, 0.5, DZ)
chord = 2 * np.sqrt(np.maximum(0.25 - offs**2, 0.0))
chord *= (math.pi / 4) / (chord.sum() * DZ)  # a disk's area, pi/4 D^2, spread over its slices
runs = sorted({p.split("run=")[1].split("/")[0] for p in glob.glob(f"{store}/snapshots/run={label}-T*/*.parquet")})
rows_out = []
for run in runs:
    df = pl.read_parquet(glob.glob(f"{store}/snapshots/run={run}/*.parquet"), columns=["t", "z", "vx", "vz"])
    ts = np.unique(df["t"].to_numpy())
    d = df.filter(pl.col("t") >= np.quantile(ts, 0.2))
    nsnap = d["t"].n_unique()
    z, vx, vz = (d[c].to_numpy() for c in ("z", "vx", "vz"))
    tk = 0.5 * np.mean(vx**2 + vz**2)
    h = np.histogram(z, bins=edges)[0] / nsnap  # centres per bin per snapshot
    nu = np.convolve(h, chord, mode="same") / L  # area fraction
    sm = np.convolve(nu, np.ones(round(1 / DZ)) / round(1 / DZ), mode="same")
    start = round(1 / DZ)
    below = np.nonzero(sm[start:] < math.pi / 4)[0]
    zth = mids[start + below[0]] if len(below) else 0.0
    zeta = h[mids < zth].sum() / L
    last = np.sort(df.filter(pl.col("t") == ts[-1])["z"].to_numpy())
    rows, cur = [], [last[0]]
    for v in last[1:]:
        if v - cur[-1] < 0.35:
            cur.append(v)
        else:
            rows.append(cur)
            cur = [v]
    rows.append(cur)
    crystal = []
    for r in rows:
        if not 20 <= len(r) <= 25:  # a crystal row holds at most L/D = 25 disks
            break
        crystal.append((float(np.mean(r)), len(r)))
    counts = sorted({c for _, c in crystal})
    sp = np.diff([m for m, _ in crystal])
    print(
        f"{run:30s} T_kin/T_c {tk / TC:5.3f}  crystal rows {len(crystal):2d} of {counts} disks,"
        f" spacing {sp.min() if len(sp) else float('nan'):.2f}-{sp.max() if len(sp) else float('nan'):.2f} D,"
        f" nu(1 D) {sm[start]:.3f}  layers above pi/4 {zeta:5.2f}  theory {max(0.0, MU * (1 - tk / TC)):5.2f}"
    )
    rows_out.append((tk, zeta))
t = np.array([r[0] for r in rows_out])
zeta = np.array([r[1] for r in rows_out])
m = t < TC
slope, icpt = np.polyfit(t[m], zeta[m], 1)
print(f"slope {slope:.2f} /(m g D) against theory {-MU / TC:.3f} ({100 * (slope / (-MU / TC) - 1):+.1f}%), T_c estimate {-icpt / slope:.2f}")
