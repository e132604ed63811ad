"""Read a granfluid campaign folder with pyarrow (an independent Parquet reader).

Usage: python3 read_dataset.py results/NAME
Reads all per-run summaries as one dataset (state point and run index are columns of every file;
the eta=…/eps=…/run=… folder names repeat them), checks the schema and a few values, and that the
ensemble table agrees with the runs.
"""
import glob
import math
import os
import sys

import pyarrow.compute as pc
import pyarrow.dataset as ds
import pyarrow.parquet as pq

root = sys.argv[1]
files = sorted(glob.glob(os.path.join(root, "runs", "**", "summary.parquet"), recursive=True))
runs = ds.dataset(files, format="parquet").to_table()
# The folder names agree with the columns.
for f, eta, eps, run in zip(files, runs.column("eta").to_pylist(), runs.column("eps").to_pylist(),
                            runs.column("run").to_pylist()):
    assert f"eta={eta}{os.sep}eps={eps}{os.sep}run={run:04d}" in f, (f, eta, eps, run)
need = {"eta", "eps", "run", "seed", "n", "t_run", "collisions", "temperature", "z_pressure", "collision_rate", "a2"}
missing = need - set(runs.column_names)
assert not missing, f"missing columns {missing}"
assert str(runs.schema.field("temperature").type) == "double"
assert str(runs.schema.field("collisions").type) == "uint64"
for t in runs.column("temperature").to_pylist():
    assert 0.9 < t < 1.1, t
ens = pq.read_table(os.path.join(root, "ensemble", "scalars.parquet"))
assert ens.column_names == ["eta", "eps", "quantity", "mean", "sem", "n_runs"], ens.column_names
# The ensemble mean of T at each state point equals the mean over the run files.
for eta in sorted(set(runs.column("eta").to_pylist())):
    sel = runs.filter(pc.equal(runs["eta"], eta))
    mean = sum(sel.column("temperature").to_pylist()) / sel.num_rows
    row = ens.filter(pc.and_(pc.equal(ens["eta"], eta), pc.equal(ens["quantity"], "temperature")))
    assert row.num_rows == 1
    assert math.isclose(row.column("mean")[0].as_py(), mean, rel_tol=1e-12), (row, mean)
    assert row.column("n_runs")[0].as_py() == sel.num_rows
print("rows", runs.num_rows)
