#!/usr/bin/env python3
"""Collect the speed/accuracy and knob study of scripts/speed-accuracy.sh (issue 6).

Reads $OUT/design.tsv (written by the shell script), reduces subsets of runs in views under
$OUT/_views/ (folders of symlinks to the simulated runs, reduced with `granfluid campaign
tables`), and writes

  study.parquet / study.md   quantity, axis, setting, n, runs, t_run, cpu_s, value, err, rel_err
  knobs.parquet / knobs.md   knob, setting, eta, quantity, value, err, delta_vs_default,
                             err_of_delta, ratio, err_method

Quantities: D at eta = 0.2, c and D_T at eta = 0.1 (eps = 0.9); errors are the jackknife errors
over runs (`sigma_jackknife` of tables/derived.parquet); T is the `temperature` scalar of
ensemble/scalars.parquet (mean, sem). cpu_s is the sum of `summary.wall_total_s` (each run is
single-threaded) over the runs used at the quantity's own state point.

Knob deltas: for the observation-only knobs (sample_dt, max_lag_cap) the trajectories are those
of the reference (same task seeds, same dynamics), so the difference is paired and its error is
the jackknife of the difference: every leave-one-out subset is reduced for both campaigns and
var = (n-1)/n * sum_j (d_-j - mean d)^2. For delta and f_dr (other dynamics) the error is
sqrt(err_a^2 + err_b^2).

Only pyarrow is needed.
"""

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

EPS = 0.9
ETA_C = 0.1  # c, D_T
ETA_D = 0.2  # D
# (label in study.parquet, quantity of derived.parquet, eta). "D" is D at eta = 0.2 as specified;
# "D_eta0.1" is added because the D estimator fails at eta = 0.2 for N >= 4000 (see study.md).
STUDY_QUANTITIES = (("D", "D", ETA_D), ("c", "c", ETA_C), ("D_T", "D_T", ETA_C),
                    ("D_eta0.1", "D", ETA_C))


def read_design(out):
    rows = []
    with open(out / "design.tsv") as f:
        head = f.readline().rstrip("\n").split("\t")
        for line in f:
            if line.strip():
                rows.append(dict(zip(head, line.rstrip("\n").split("\t"))))
    return rows


def run_dirs(out, name, eta):
    """Complete runs (with run.json) of one state point, by run index."""
    d = out / name / "runs" / f"eta{eta}" / f"eps{EPS}"
    if not d.is_dir():
        return {}
    res = {}
    for r in sorted(d.iterdir()):
        if r.name.startswith("run") and (r / "run.json").is_file():
            res[int(r.name[3:])] = r
    return res


def etas_of(out, name):
    return json.load(open(out / name / "campaign.json"))["eta"]


def campaign_conf(out, name):
    c = json.load(open(out / name / "campaign.json"))
    return c["n"], c["phases"]["t_run"]


def cpu_s(out, name, eta, runs):
    rd = run_dirs(out, name, eta)
    return sum(json.load(open(rd[k] / "run.json"))["summary"]["wall_total_s"] for k in runs)


class Reducer:
    """Reduce subsets of a campaign's runs in views (symlink folders) with `campaign tables`."""

    def __init__(self, binary, out):
        self.bin, self.out, self.calls = binary, out, 0

    def tables(self, name, keep):
        """keep: {eta: [run indices]}; returns the root of the reduced results (real or view)."""
        full = {eta: sorted(run_dirs(self.out, name, eta)) for eta in etas_of(self.out, name)}
        if all(sorted(keep.get(eta, [])) == full[eta] for eta in full):
            return self.out / name  # the campaign itself (already reduced by the shell script)
        tag = ";".join(f"{eta}:{','.join(map(str, sorted(v)))}" for eta, v in sorted(keep.items()))
        vid = f"{name}@{abs(hash_str(tag)):016x}"
        root = self.out / "_views" / vid
        if (root / "view.txt").is_file() and (root / "view.txt").read_text() == tag and (
            root / name / "tables" / "derived.parquet"
        ).is_file():
            return root / name
        if root.exists():
            shutil.rmtree(root)
        (root / name).mkdir(parents=True)
        shutil.copy(self.out / name / "campaign.json", root / name / "campaign.json")
        for eta, ks in keep.items():
            rd = run_dirs(self.out, name, eta)
            for k in ks:
                dst = root / name / "runs" / f"eta{eta}" / f"eps{EPS}" / rd[k].name
                dst.parent.mkdir(parents=True, exist_ok=True)
                os.symlink(rd[k].resolve(), dst)
        subprocess.run(
            [self.bin, "campaign", "tables", str(self.out / "campaigns" / f"{name}.toml"),
             "--results", str(root)],
            check=True, stdout=subprocess.DEVNULL,
        )
        self.calls += 1
        (root / "view.txt").write_text(tag)
        return root / name


def hash_str(s):
    h = 0xCBF29CE484222325  # FNV-1a 64
    for b in s.encode():
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def nan_for_null(rows):
    """Rows with missing values (nulls in the files) as NaN, as the arithmetic below expects."""
    return [{k: (math.nan if v is None else v) for k, v in r.items()} for r in rows]


def derived(root):
    return nan_for_null(pq.read_table(root / "tables" / "derived.parquet").to_pylist())


def pick(rows, quantity, eta, q_target=None):
    for r in rows:
        if r["quantity"] == quantity and r["eta"] == eta and (
            q_target is None or r["q_target"] == q_target
        ):
            return r
    return None


def temperature(root, eta):
    for r in nan_for_null(pq.read_table(root / "ensemble" / "scalars.parquet").to_pylist()):
        if r["quantity"] == "temperature" and r["eta"] == eta:
            return r["mean"], r["sem"]
    return math.nan, math.nan


def values(root, dt_q=None):
    """{(quantity, eta): (value, err)} of T, D, c (and D_T at dt_q) of one reduced folder."""
    rows = derived(root)
    out = {}
    etas = sorted({r["eta"] for r in rows})
    for eta in etas:
        out[("T", eta)] = temperature(root, eta)
    for q, eta, qt in (("D", ETA_D, None), ("D", ETA_C, None), ("c", ETA_C, None),
                       ("D_T", ETA_C, dt_q)):
        if q == "D_T" and dt_q is None:
            continue
        r = pick(rows, q, eta, qt)
        if r is not None:
            out[(q, eta)] = (r["value"], r["sigma_jackknife"])
    return out


def fmt(v, e=None, digits=4):
    if v is None or not math.isfinite(v):
        return "–"
    if e is None:
        return f"{v:.{digits}g}"
    if not math.isfinite(e):
        return f"{v:.{digits}f}"
    return f"{v:.{digits}f} ± {e:.{digits}f}"


def loglog_slope(xs, ys):
    pts = [(math.log(x), math.log(y)) for x, y in zip(xs, ys) if x > 0 and y > 0 and math.isfinite(y)]
    if len(pts) < 2:
        return math.nan
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", required=True)
    ap.add_argument("--out", required=True, type=Path)
    a = ap.parse_args()
    out = a.out
    red = Reducer(a.bin, out)
    design = read_design(out)

    # ------------------------------------------------------------ speed/accuracy
    study_pts = []
    for d in (d for d in design if d["role"] == "study"):
        name, k = d["campaign"], int(d["runs"])
        keep = {eta: list(range(k)) for eta in etas_of(out, name)}
        root = red.tables(name, keep)
        n, t_run = campaign_conf(out, name)
        study_pts.append((d, name, k, n, t_run, root))
    # D_T: the smallest q bin >= 0.4 with a finite D_T (and error) in every variant.
    qts = sorted({r["q_target"] for r in derived(study_pts[0][5])
                  if r["quantity"] == "D_T" and r["q_target"] >= 0.4})
    dt_q = None
    for qt in qts:
        ok = all((r := pick(derived(p[5]), "D_T", ETA_C, qt)) is not None
                 and math.isfinite(r["value"]) and math.isfinite(r["sigma_jackknife"])
                 for p in study_pts)
        if ok:
            dt_q = qt
            break
    dt_qmean = {}
    failures = []
    study = []
    for d, name, k, n, t_run, root in study_pts:
        v = values(root, dt_q)
        for label, q, eta in STUDY_QUANTITIES:
            val, err = v.get((q, eta), (math.nan, math.nan))
            if not math.isfinite(val):
                r = pick(derived(root), q, eta, dt_q if q == "D_T" else None)
                failures.append(f"{label} at {d['axis']} = {d['setting']}: "
                                + (r["note"] if r else "no row"))
            if q == "D_T" and dt_q is not None:
                dt_qmean[(d["axis"], d["setting"])] = pick(derived(root), "D_T", ETA_C, dt_q)["q"]
            study.append(dict(
                quantity=label, axis=d["axis"], setting=float(d["setting"]), n=float(n),
                runs=float(k), t_run=float(t_run), cpu_s=cpu_s(out, name, eta, range(k)),
                value=val, err=err, rel_err=err / abs(val) if val else math.nan))
    cols = ["quantity", "axis", "setting", "n", "runs", "t_run", "cpu_s", "value", "err", "rel_err"]
    schema = pa.schema([(c, pa.string() if c in ("quantity", "axis") else pa.float64()) for c in cols])
    tab = pa.Table.from_pylist(study, schema=schema)
    pq.write_table(tab, out / "study.parquet", compression="snappy")

    # Markdown: the table, the scaling exponents and the CPU for 1 %.
    md = ["# Speed/accuracy study (issue 6)", ""]
    md.append(f"eps = {EPS}; D at eta = {ETA_D} (D_eta0.1: D at eta = {ETA_C}), c and D_T at eta = {ETA_C}; D_T at the q bin "
              f"{dt_q} (the smallest bin >= 0.4 with a finite D_T in every variant; mean |q| of "
              "its vectors per variant below). Errors: jackknife over runs. CPU s: sum of the "
              "runs' wall_total_s (single-threaded runs) at the quantity's own state point.")
    md.append("")
    md.append("| quantity | axis | setting | N | runs | t_run | CPU s | value ± err | rel. err | CPU s for 1 % |")
    md.append("|---|---|---|---|---|---|---|---|---|---|")
    for r in study:
        md.append(f"| {r['quantity']} | {r['axis']} | {r['setting']:g} | {r['n']:.0f} | "
                  f"{r['runs']:.0f} | {r['t_run']:g} | {r['cpu_s']:.1f} | "
                  f"{fmt(r['value'], r['err'])} | {100 * r['rel_err']:.2f} % | "
                  f"{r['cpu_s'] * (r['rel_err'] / 0.01) ** 2:.3g} |")
    md.append("")
    md.append("Scaling of the error: exponent b of err ∝ setting^b (least squares in log–log over "
              "the points of each axis; 1/√runs gives −0.5), and the CPU seconds that 1 % "
              "relative error would take at each configuration, CPU·(rel_err/0.01)², assuming "
              "err ∝ 1/√runs at fixed N and t_run (the best configuration is given).")
    md.append("")
    md.append("| quantity | b (N) | b (runs) | b (t_run) | b (CPU, N) | b (CPU, runs) | b (CPU, t_run) | CPU s for 1 % (best) | at N, runs, t_run |")
    md.append("|---|---|---|---|---|---|---|---|---|")
    summary = {}
    for q in [x[0] for x in STUDY_QUANTITIES]:
        bs, bc = [], []
        for ax in ("N", "runs", "t_run"):
            pts = [r for r in study if r["quantity"] == q and r["axis"] == ax]
            bs.append(loglog_slope([r["setting"] for r in pts], [r["err"] for r in pts]))
            bc.append(loglog_slope([r["cpu_s"] for r in pts], [r["err"] for r in pts]))
        cand = [(r["cpu_s"] * (r["rel_err"] / 0.01) ** 2, r) for r in study
                if r["quantity"] == q and math.isfinite(r["rel_err"])]
        best = min(cand, key=lambda x: x[0]) if cand else (math.nan, None)
        summary[q] = (bs, bc, best)
        cfg = (f"{best[1]['n']:.0f}, {best[1]['runs']:.0f}, {best[1]['t_run']:g}"
               if best[1] else "–")
        md.append(f"| {q} | " + " | ".join(f"{b:+.2f}" for b in bs + bc)
                  + f" | {best[0]:.3g} | {cfg} |")
    md.append("")
    if failures:
        md.append("No value (the estimator's reason): " + "; ".join(failures) + ".")
        md.append("")
    if dt_qmean:
        md.append("Mean |q| of the D_T bin " + str(dt_q) + ": " + ", ".join(
            f"{ax} = {s}: {qm:.3f}" for (ax, s), qm in dt_qmean.items()) + ".")
        md.append("")
    if (out / "machine.txt").is_file():
        md.append("Machine: " + "; ".join(
            ln.strip() for ln in (out / "machine.txt").read_text().splitlines() if ln.strip()) + ".")
        md.append("")
    (out / "study.md").write_text("\n".join(md))

    # ------------------------------------------------------------ knobs
    ref = next(d for d in design if d["role"] == "ref")
    kref = int(ref["runs"])
    ref_name = ref["campaign"]
    ref_keep = {eta: list(range(kref)) for eta in etas_of(out, ref_name)}
    ref_root = red.tables(ref_name, ref_keep)
    ref_v = values(ref_root)
    defaults = {"delta": "1e-4 (default)", "f_dr": "omega_E (default)",
                "sample_dt": "0.1 (default)", "max_lag_cap": None}
    paired = {"sample_dt", "max_lag_cap"}
    loo_ref = {}

    def loo(name, k):
        """Leave-one-out values of the first k runs (run j left out at every eta)."""
        res = []
        for j in range(k):
            keep = {eta: [i for i in range(k) if i != j] for eta in etas_of(out, name)}
            res.append(values(red.tables(name, keep)))
        return res

    knob_rows = []
    order = [(q, eta) for q, eta in (("T", ETA_C), ("T", ETA_D), ("D", ETA_D), ("c", ETA_C))]
    knobs = [d for d in design if d["role"] == "knob"]
    jk_check = []
    for kname in dict.fromkeys(d["axis"] for d in knobs):
        base_setting = defaults.get(kname)
        if base_setting is None:  # the lag cap of the reference
            base_setting = f"{json.load(open(out / ref_name / 'campaign.json'))['observe']['max_lag_cap']:g} (default)"
        ds = [d for d in knobs if d["axis"] == kname]
        etas_used = sorted({e for d in ds for e in etas_of(out, d["campaign"])})
        for q, eta in order:
            if eta in etas_used and (q, eta) in ref_v:
                v, e = ref_v[(q, eta)]
                knob_rows.append(dict(knob=kname, setting=base_setting, eta=eta, quantity=q,
                                      value=v, err=e, delta_vs_default=0.0,
                                      err_of_delta=math.nan, ratio=math.nan, err_method="reference"))
        for d in ds:
            name = d["campaign"]
            root = red.tables(name, {eta: list(range(int(d["runs"]))) for eta in etas_of(out, name)})
            kv = values(root)
            kl = None
            if kname in paired:
                if not loo_ref:
                    loo_ref["v"] = loo(ref_name, kref)
                    # check: our leave-one-out jackknife of the reference vs the tables' own
                    for key in (("D", ETA_D), ("c", ETA_C)):
                        th = [x.get(key, (math.nan,))[0] for x in loo_ref["v"]]
                        m = sum(th) / len(th)
                        s = math.sqrt((len(th) - 1) / len(th) * sum((t - m) ** 2 for t in th))
                        jk_check.append((key, s, ref_v[key][1]))
                kl = loo(name, int(d["runs"]))
            for q, eta in order:
                if (q, eta) not in kv or (q, eta) not in ref_v:
                    continue
                v, e = kv[(q, eta)]
                v0, e0 = ref_v[(q, eta)]
                delta = v - v0
                method = "sqrt(err_a^2 + err_b^2)"
                sd = math.sqrt(e * e + e0 * e0)
                if kl is not None:
                    dl = [a.get((q, eta), (math.nan,))[0] - b.get((q, eta), (math.nan,))[0]
                          for a, b in zip(kl, loo_ref["v"])]
                    if all(math.isfinite(x) for x in dl):
                        m = sum(dl) / len(dl)
                        sd = math.sqrt((len(dl) - 1) / len(dl) * sum((x - m) ** 2 for x in dl))
                        method = "paired jackknife"
                    else:
                        method = "sqrt(err_a^2 + err_b^2) (a leave-one-out fit failed)"
                if delta == 0.0:
                    ratio = 0.0  # identical (same trajectories, quantity not affected by the knob)
                else:
                    ratio = abs(delta) / sd if sd > 0 else math.inf
                knob_rows.append(dict(knob=kname, setting=d["setting"], eta=eta, quantity=q,
                                      value=v, err=e, delta_vs_default=delta, err_of_delta=sd,
                                      ratio=ratio, err_method=method))
    kcols = [("knob", pa.string()), ("setting", pa.string()), ("eta", pa.float64()),
             ("quantity", pa.string()), ("value", pa.float64()), ("err", pa.float64()),
             ("delta_vs_default", pa.float64()), ("err_of_delta", pa.float64()),
             ("ratio", pa.float64()), ("err_method", pa.string())]
    pq.write_table(pa.Table.from_pylist(knob_rows, schema=pa.schema(kcols)),
                   out / "knobs.parquet", compression="snappy")
    n0, t0 = campaign_conf(out, ref_name)
    md = ["# Numerical knobs (issue 6)", ""]
    md.append(f"N = {n0}, t_run = {t0:g}, {kref} runs per variant, eps = {EPS}; T at both eta, "
              f"D at eta = {ETA_D}, c at eta = {ETA_C}. value ± err: T mean ± sem over runs, D and "
              "c ± jackknife error. Δ = variant − default; σ(Δ): paired jackknife of the "
              "difference for the observation-only knobs (identical trajectories), "
              "√(err_a² + err_b²) for δ and f_Dr; ratio = |Δ|/σ(Δ) (0 where Δ = 0 exactly).")
    md.append("")
    md.append("| knob | setting | η | quantity | value ± err | Δ vs default | σ(Δ) | \\|Δ\\|/σ(Δ) | σ(Δ) from |")
    md.append("|---|---|---|---|---|---|---|---|---|")
    for r in knob_rows:
        dg = 5 if r["quantity"] == "T" else 4
        md.append(f"| {r['knob']} | {r['setting']} | {r['eta']:g} | {r['quantity']} | "
                  f"{fmt(r['value'], r['err'], dg)} | "
                  + ("–" if r["err_method"] == "reference" else f"{r['delta_vs_default']:+.{dg}f}")
                  + f" | {fmt(r['err_of_delta'], None, 2)} | {fmt(r['ratio'], None, 2)} | "
                  f"{r['err_method']} |")
    md.append("")
    for key, s, s0 in jk_check:
        md.append(f"Check: leave-one-out jackknife of the reference {key[0]} (eta = {key[1]}) "
                  f"recomputed from the {kref} reduced subsets: {s:.5f}; tables' sigma_jackknife: {s0:.5f}.")
    md.append("")
    (out / "knobs.md").write_text("\n".join(md))

    # ------------------------------------------------------------ totals
    total = 0.0
    for name in {d["campaign"] for d in design}:
        for eta in etas_of(out, name):
            rd = run_dirs(out, name, eta)
            total += cpu_s(out, name, eta, rd.keys())
    print(f"total CPU of all runs: {total:.1f} s; views reduced now: {red.calls}; "
          f"D_T bin: {dt_q}")
    print((out / "study.md").read_text())
    print((out / "knobs.md").read_text())


if __name__ == "__main__":
    sys.exit(main())
