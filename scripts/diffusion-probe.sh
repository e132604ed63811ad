#!/usr/bin/env bash
# Issue 14, first study: D of the driven fluid (η = 0.2, ε = 0.8, and the elastic ε = 1) against
# the box size N = 2000, 16000, 128000 for the paper's global pairs and for local pairs, with
# the Green–Kubo D and C_T(q,0) at the smallest shells. Fixed seeds; tables into
# results/diffusion/probe-N*-*/tables/ and the summary results/diffusion/probe.md.
# Relaxation 100 time units: the slowest transverse mode at N = 128000 (q = 0.091) needs
# 1/(2νq²) ≈ 70. Production 50 (MSD lags to 25). Cost: 2087 CPU s (19.6 min wall on the
# 2-vCPU Xeon, 2026-12-16); the four N = 128000 runs per pairing take ≈ 270 CPU s each.
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${GRANFLUID_BIN:-target/release/granfluid}"
[ -n "${GRANFLUID_BIN:-}" ] || cargo build --release --quiet
out=results/diffusion
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
for n in 2000 16000 128000; do
  case $n in 2000) runs=8;; 16000) runs=4;; 128000) runs=2;; esac
  # The two smallest shells 2π/L·{1, √2} of this box, and q ≈ 0.7.
  q="$(python3 -c "import math; q=2*math.pi/($n*math.pi/1.2)**(1/3); print(f'{q:.5f}, {q*2**0.5:.5f}, 0.7')")"
  for pairing in global local; do
    name="probe-N$n-$pairing"
    cat > "$tmp/$name.toml" <<TOML
name = "$name"
seed = 1414
n = $n
eta = [0.2]
eps = [0.8, 1.0]
runs = $runs
[phases]
t_eq = 20.0
t_relax = 100.0
t_run = 50.0
calibrate = false
[driving]
drive = true
pairing = "$pairing"
[engine]
delta = 1e-4
dissipation = "hull"
sync_dt = 1.0
[observe]
observables = ["msd", "vacf", "ct"]
q = [$q]
sample_dt = 0.1
max_lag = 2.0
max_lag_cap = 20.0
self_max_lag = 25.0
origin_dt = 2.5
TOML
    "$bin" campaign run "$tmp/$name.toml" --results "$out" --progress never
    "$bin" campaign tables "$tmp/$name.toml" --results "$out" >/dev/null
    rm -rf "$out/$name/runs" "$out/$name/locks"
  done
done
python3 - "$out" <<'PY'
import sys, glob, os
import pyarrow.parquet as pq
out = sys.argv[1]
rows = []
for d in sorted(glob.glob(os.path.join(out, "probe-N*"))):
    name = os.path.basename(d)
    n, pairing = name.split("-")[1][1:], name.split("-")[2]
    for r in pq.read_table(os.path.join(d, "tables", "derived.parquet")).to_pylist():
        rows.append((int(n), pairing, r))
lines = ["# D against N and pairing (η = 0.2), `scripts/diffusion-probe.sh`", "",
         "Jackknife errors over the runs: 8 / 4 / 2 runs at N = 2000 / 16000 / 128000, i.e. 7 / 3 / 1",
         "degrees of freedom (Student t); the N = 128000 errors are indicative only. D from the MSD fit,",
         "D_GK = integral of psi to t = 25; relaxation 100, production 50 time units.", "",
         "| N | pairing | ε | runs | D (MSD) | D_GK | C_T(q,0) at the smallest shells |", "|---|---|---|---|---|---|---|"]
for n in sorted({r[0] for r in rows}):
    for pairing in ("global", "local"):
        for eps in (0.8, 1.0):
            sel = [r for (nn, p, r) in rows if nn == n and p == pairing and r["eps"] == eps]
            if not sel:
                continue
            get = lambda q: [r for r in sel if r["quantity"] == q]
            fmt = lambda r: f"{r['value']:.4f} ± {r['sigma_jackknife']:.4f}" if r else "–"
            d = get("D"); g = get("D_GK")
            ct = ", ".join(f"{r['value']:.2f} (q = {r['q']:.3f})" for r in get("C_T0"))
            lines.append(f"| {n} | {pairing} | {eps} | {sel[0]['n_runs']} | {fmt(d[0] if d else None)} | {fmt(g[0] if g else None)} | {ct} |")
open(os.path.join(out, "probe.md"), "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
