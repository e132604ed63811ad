#!/usr/bin/env bash
# Golden hashes of every output byte (issue 11: "refactor, bytes unchanged").
#
#   bash scripts/golden-hashes.sh record   # write tests/golden/outputs.sha256
#   bash scripts/golden-hashes.sh check    # recompute and compare (exit 1 and a diff on change)
#
# Produces, into a temporary folder (the repository's results/ is not touched):
#   1. the default campaign (`make campaign`: run, tables),
#   2. the quick paper pipeline (`make paper-quick`: both campaigns, tables, figures, report),
#   3. one fixed-seed `granfluid simulate --json` with every observable written (--out),
# and hashes (SHA-256) every Parquet file, every PNG and SVG, Markdown and extended-XYZ file (the
# configurations of --dump-every), and every JSON file
# (including simulate's stdout) after removing the fields that measure time on this machine
# (Markdown tables with a CPU-time column are left out too)
# (wall_s, wall_total_s, collisions_per_s, events_per_s, timings, and the campaign's
# timestamps). Paths are relative to the temporary folder, so runs compare across checkouts.
#
# A change that moves bytes on purpose re-records with `record` and says in its commit which
# change moved which files and why. The release binary is built first (GRANFLUID_BIN overrides).
set -euo pipefail
cd "$(dirname "$0")/.."
mode="${1:-check}"
case "$mode" in record | check) ;; *) echo "usage: $0 record|check" >&2; exit 2 ;; esac

target="${CARGO_TARGET_DIR:-target}"
bin="${GRANFLUID_BIN:-$target/release/granfluid}"
if [ -z "${GRANFLUID_BIN:-}" ]; then cargo build --release --quiet; fi
bin="$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")"

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
res="$work/results"
jobs="${GOLDEN_JOBS:-2}"

# Every Parquet file names the build's commit (granfluid.commit); one fixed value lets the
# outputs of different builds compare byte for byte.
export GRANFLUID_COMMIT=golden
"$bin" campaign run campaigns/default.toml --results "$res" --jobs "$jobs" --progress never >/dev/null
"$bin" campaign tables campaigns/default.toml --results "$res" >/dev/null
for c in paper-self-quick paper-collective-quick; do
  "$bin" campaign run "campaigns/$c.toml" --results "$res" --jobs "$jobs" --progress never >/dev/null
  "$bin" campaign tables "campaigns/$c.toml" --results "$res" >/dev/null
done
"$bin" paper campaigns/paper-self-quick.toml campaigns/paper-collective-quick.toml \
  --name paper-quick --results "$res" >/dev/null
mkdir -p "$res/simulate"
"$bin" simulate --n 864 --eta 0.2 --eps 0.8 --seed 11 --t-eq 5 --t-relax 5 --t-run 12 \
  --observe all --q 0.6,1.2,2.5,6.5 --dump-every 4 --out "$res/simulate/obs" --json >"$res/simulate/stdout.json"
"$bin" simulate --n 864 --eta 0.2 --eps 0.8 --seed 11 --t-eq 5 --t-relax 5 --t-run 12 \
  --json >"$res/simulate/summary.json"

out="$work/hashes.sha256"
python3 - "$res" "$out" <<'PY'
import hashlib, json, os, sys
root, out = sys.argv[1], sys.argv[2]
# Fields that measure the machine, not the physics.
DROP = {"wall_s", "wall_total_s", "collisions_per_s", "events_per_s", "timings",
        "created", "updated", "started", "finished", "host", "hostname", "cpu_s", "machine"}
def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if k not in DROP}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x
rows = []
for d, _, files in os.walk(root):
    for f in files:
        p = os.path.join(d, f)
        rel = os.path.relpath(p, root)
        if rel.startswith("locks" + os.sep) or "/locks/" in rel:
            continue
        if f.endswith(".json"):
            with open(p) as fh:
                data = strip(json.load(fh))
            b = json.dumps(data, sort_keys=True).encode()
        elif f.endswith(".md"):
            # Tables of CPU time measure the machine: drop them (header to the next blank line).
            keep, skip = [], False
            with open(p) as fh:
                for line in fh:
                    if "CPU time" in line and line.startswith("|"):
                        skip = True
                    elif skip and not line.strip():
                        skip = False
                    if not skip:
                        keep.append(line)
            b = "".join(keep).encode()
        elif f.endswith((".parquet", ".png", ".svg", ".extxyz")):
            with open(p, "rb") as fh:
                b = fh.read()
        else:
            continue
        rows.append(f"{hashlib.sha256(b).hexdigest()}  {rel}")
rows.sort(key=lambda r: r.split("  ", 1)[1])
with open(out, "w") as fh:
    fh.write("\n".join(rows) + "\n")
PY

golden=tests/golden/outputs.sha256
if [ "$mode" = record ]; then
  mkdir -p tests/golden
  cp "$out" "$golden"
  echo "recorded $(wc -l <"$golden") hashes in $golden"
else
  if diff -u "$golden" "$out"; then
    echo "golden hashes: all $(wc -l <"$golden") outputs unchanged"
  else
    echo "golden hashes: outputs changed (lines above: - recorded, + now)" >&2
    exit 1
  fi
fi
