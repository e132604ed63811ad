"""Read a granfluid campaign folder with three independent readers: pyarrow, polars and DuckDB.

Usage: python3 read_dataset.py results/NAME [README.md]

1. Runs the README's reader block (the ```python block after the line
   `<!-- readers: tests/read_dataset.py runs this block -->`) on this campaign, as a user would
   type it, and checks that all three readers return typed columns (eta, eps: double; run:
   unsigned or signed 64-bit integer; never strings from folder names).
2. Reads every per-run table (summary and each correlator file) with pyarrow, polars and DuckDB
   and checks that the three agree on the rows and on the identity columns, that the folder
   names agree with the columns, and that no float column holds a NaN (missing values are nulls).
3. Checks that the ensemble tables agree with the runs, per state point (η, ε): the scalars'
   mean of T, and for every correlator file of the ensemble its `value_mean` at each key
   (q, t, …) against the mean of `value` over that state point's run files, read with DuckDB.
Needs pyarrow, polars and duckdb (`.ci/run` installs them); a missing one fails.
"""
import glob
import json
import math
import os
import re
import sys
import tempfile

import duckdb
import polars as pl
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as ds
import pyarrow.parquet as pq

root = os.path.abspath(sys.argv[1])
readme = sys.argv[2] if len(sys.argv) > 2 else os.path.join(os.path.dirname(__file__), "..", "README.md")

# 1. The README's block, in a folder where results/default is this campaign.
text = open(readme, encoding="utf-8").read()
m = re.search(r"<!-- readers: tests/read_dataset.py runs this block -->\s*```python\n(.*?)```", text, re.S)
assert m, "README has no reader block"
block = m.group(1)
with tempfile.TemporaryDirectory() as tmp:
    os.makedirs(os.path.join(tmp, "results"))
    os.symlink(root, os.path.join(tmp, "results", "default"))
    cwd = os.getcwd()
    os.chdir(tmp)
    try:
        env = {}
        exec(compile(block, "README reader block", "exec"), env)
    finally:
        os.chdir(cwd)
INT = ("int64", "uint64")
runs_pa, runs_pl, runs_db = env["runs"], env["runs_pl"], env["runs_db"]
for name in ("eta", "eps", "run"):
    t_pa = str(runs_pa.schema.field(name).type)
    t_pl = str(runs_pl.schema[name]).lower()
    t_db = str(runs_db.schema.field(name).type)
    want = ("double",) if name != "run" else INT
    want_pl = ("float64",) if name != "run" else INT
    assert t_pa in want, f"pyarrow {name}: {t_pa}"
    assert t_db in want, f"duckdb {name}: {t_db}"
    assert t_pl in want_pl, f"polars {name}: {t_pl}"
assert runs_pa.num_rows == runs_pl.height == runs_db.num_rows, (runs_pa.num_rows, runs_pl.height, runs_db.num_rows)
# The folders are no hive partitions: pyarrow's hive partitioning finds none and adds no column.
hive = ds.dataset(os.path.join(root, "runs"), format="parquet", partitioning="hive")
assert "eta" in hive.schema.names and str(hive.schema.field("eta").type) == "double", hive.schema

# 2. Every per-run table with all three readers.
files = sorted(glob.glob(os.path.join(root, "runs", "**", "*.parquet"), recursive=True))
stems = sorted({os.path.basename(f)[: -len(".parquet")] for f in files})
assert "summary" in stems, stems
for stem in stems:
    sel = [f for f in files if os.path.basename(f) == stem + ".parquet"]
    t = ds.dataset(sel, format="parquet").to_table()
    pattern = os.path.join(root, "runs", "**", stem + ".parquet")
    t_pl = pl.read_parquet(pattern)
    t_db = duckdb.sql(f"SELECT * FROM '{pattern}'").to_arrow_table()
    assert t.num_rows == t_pl.height == t_db.num_rows, (stem, t.num_rows, t_pl.height, t_db.num_rows)
    assert t.column_names == t_pl.columns == t_db.column_names, (stem, t.column_names, t_db.column_names)
    for name in ("eta", "eps"):
        assert str(t_db.schema.field(name).type) == "double", (stem, name, t_db.schema)
    for field in t.schema:
        if pa.types.is_floating(field.type):
            col = t.column(field.name)
            nan = pc.sum(pc.is_nan(col.drop_null())).as_py() or 0
            assert nan == 0, f"{stem}.{field.name}: {nan} NaN (missing values must be nulls)"
    # The folder names agree with the columns (one row per file for the summary).
    if stem == "summary":
        for f in sel:
            row = pq.read_table(f).to_pylist()[0]
            want = f"eta{row['eta']}{os.sep}eps{row['eps']}{os.sep}run{row['run']:04d}"
            assert want in f, (f, row)
    # DuckDB's aggregate over the runs equals pyarrow's.
    if stem != "summary" and "value" in t.column_names:
        a = duckdb.sql(f"SELECT sum(value) FROM '{pattern}'").fetchall()[0][0]
        b = pc.sum(t.column("value")).as_py()
        assert math.isclose(a, b, rel_tol=1e-9), (stem, a, b)

# Every file (per-run, ensemble, tables) documents itself: provenance keys, and a unit and a
# definition for every column, in order (granfluid.columns), with the unit also on each field.
everything = sorted(glob.glob(os.path.join(root, "**", "*.parquet"), recursive=True))
assert any("/ensemble/" in f for f in everything) and any("/tables/" in f for f in everything)
for f in everything:
    schema = pq.read_schema(f)
    md = {k.decode(): v.decode() for k, v in (schema.metadata or {}).items()}
    for k in ("granfluid.version", "granfluid.commit", "granfluid.table", "granfluid.units"):
        assert md.get(k), f"{f}: no {k}"
    if "/runs/" not in f:
        assert "granfluid.campaign_spec" in md, f"{f}: no campaign"
    cols = json.loads(md["granfluid.columns"])
    assert [c["name"] for c in cols] == schema.names, (f, cols)
    for c, field in zip(cols, schema):
        assert c["definition"], f"{f}: column {c['name']} undocumented"
        if not pa.types.is_string(field.type):
            assert c["unit"] and field.metadata and field.metadata[b"unit"].decode() == c["unit"], (f, field)

# Column names fit SQL: none is a reserved word of DuckDB, and all can be selected unquoted.
reserved = {r[0].lower() for r in duckdb.sql(
    "SELECT keyword_name FROM duckdb_keywords() WHERE keyword_category = 'reserved'").fetchall()}
for f in everything:
    names = pq.read_schema(f).names
    bad = sorted(set(n.lower() for n in names) & reserved)
    assert not bad, f"{f}: reserved column names {bad}"
    duckdb.sql(f"SELECT {', '.join(names)} FROM '{f}' LIMIT 1").fetchall()

runs = ds.dataset([f for f in files if f.endswith("summary.parquet")], format="parquet").to_table()
need = {"eta", "eps", "run", "seed", "n", "t_run", "collisions", "temperature", "z_pressure", "collision_rate", "a2"}
missing = need - set(runs.column_names)
assert not missing, f"missing columns {missing}"
assert str(runs.schema.field("temperature").type) == "double"
assert str(runs.schema.field("collisions").type) == "uint64"
for t in runs.column("temperature").to_pylist():
    assert 0.9 < t < 1.1, t

# 3. The ensemble mean of T at each state point (η, ε) equals the mean over the run files.
ens = pq.read_table(os.path.join(root, "ensemble", "scalars.parquet"))
assert ens.column_names == ["eta", "eps", "quantity", "unit", "mean", "sem", "n_runs"], ens.column_names
assert all(ens.column("unit").to_pylist()), "a scalar without unit"
points = sorted(set(zip(runs.column("eta").to_pylist(), runs.column("eps").to_pylist())))
assert len(points) >= 2, f"the dataset test wants several state points, got {points}"
for eta, eps in points:
    sel = runs.filter(pc.and_(pc.equal(runs["eta"], eta), pc.equal(runs["eps"], eps)))
    mean = sum(sel.column("temperature").to_pylist()) / sel.num_rows
    row = ens.filter(pc.and_(pc.and_(pc.equal(ens["eta"], eta), pc.equal(ens["eps"], eps)),
                             pc.equal(ens["quantity"], "temperature")))
    assert row.num_rows == 1, (eta, eps, row.num_rows)
    assert math.isclose(row.column("mean")[0].as_py(), mean, rel_tol=1e-12), (row, mean)
    assert row.column("n_runs")[0].as_py() == sel.num_rows

# Every correlator of the ensemble against the mean of its run files (DuckDB's GROUP BY over the
# per-run files, joined to the ensemble on all key columns).
checked = []
for f in sorted(glob.glob(os.path.join(root, "ensemble", "*.parquet"))):
    stem = os.path.basename(f)[: -len(".parquet")]
    if stem in ("scalars", "timeseries") or stem not in stems:
        continue
    e_names = pq.read_schema(f).names
    r_names = pq.read_schema(next(x for x in files if x.endswith(os.sep + stem + ".parquet"))).names
    value = "msd" if stem == "msd" else "value"
    assert value in r_names and f"{value}_mean" in e_names, (stem, r_names, e_names)
    # Keys: the columns both tables have, less the run's identity and the origin counts.
    keys = [c for c in r_names if c in e_names and c not in ("seed", "run", "n_origins")]
    assert "eta" in keys and "eps" in keys and len(keys) > 3, (stem, keys)
    pattern = os.path.join(root, "runs", "**", stem + ".parquet")
    on = " AND ".join(f"e.{k} IS NOT DISTINCT FROM r.{k}" for k in keys)
    rows = duckdb.sql(f"""
        WITH r AS (SELECT {', '.join(keys)}, avg({value}) AS m, count(*) AS k
                   FROM '{pattern}' GROUP BY {', '.join(keys)})
        SELECT e.{value}_mean, r.m, e.n_runs, r.k FROM '{f}' e JOIN r ON {on}""").fetchall()
    n_ens = duckdb.sql(f"SELECT count(*) FROM '{f}'").fetchall()[0][0]
    assert len(rows) == n_ens and n_ens > 0, (stem, len(rows), n_ens)
    for em, rm, n_runs, k in rows:
        assert n_runs == k, (stem, n_runs, k)
        if em is None or rm is None:
            assert em is None and rm is None, (stem, em, rm)
            continue
        assert math.isclose(em, rm, rel_tol=1e-9, abs_tol=1e-12), (stem, em, rm)
    checked.append(stem)
assert {"msd", "fqt", "sq"} <= set(checked), f"correlators checked: {checked}"
print("rows", runs.num_rows, "tables", len(stems), "ensemble correlators", len(checked))
