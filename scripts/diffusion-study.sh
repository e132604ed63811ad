#!/usr/bin/env bash
# Issue 14, the diffusion study (results/diffusion/report.md): the campaigns
# campaigns/diffusion-{tails-global,tails-local,size-N200000,eta-global,eta-local}.toml
# in that order, each followed by `campaign tables`; the CPU time of each (user + system, from
# /usr/bin/time) is appended to results/diffusion/cost.tsv. The per-run files stay under
# results/diffusion/<name>/runs/ (not committed) so that the tables can be re-derived; pass
# --clean to delete them after each campaign. An interrupted study resumes where it stopped
# (`campaign run` skips finished runs). Then `granfluid diffusion` draws the figures and tables.
# Cost on the 2-vCPU Xeon (2026-12-17): 1512 + 652 + 4811 + 468 + ≈ 300 CPU s (results/diffusion/cost.tsv).
# Usage: scripts/diffusion-study.sh [--clean] [campaign-name …]
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${GRANFLUID_BIN:-target/release/granfluid}"
[ -n "${GRANFLUID_BIN:-}" ] || cargo build --release --quiet
clean=0
if [ "${1:-}" = "--clean" ]; then clean=1; shift; fi
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(diffusion-tails-global diffusion-tails-local diffusion-size-N200000
  diffusion-eta-global diffusion-eta-local)
out=results/diffusion
mkdir -p "$out"
for name in "${names[@]}"; do
  spec="campaigns/$name.toml"
  /usr/bin/time -f "%U %S %e" -o "$out/.time.$name" \
    "$bin" campaign run "$spec" --results "$out" --progress never
  read -r user sys wall < "$out/.time.$name"
  rm -f "$out/.time.$name"
  printf '%s\t%s\t%s\t%s\n' "$name" "$(date -u +%FT%TZ)" \
    "$(python3 -c "print(round($user + $sys))")" "$wall" >> "$out/cost.tsv"
  "$bin" campaign tables "$spec" --results "$out" >/dev/null
  if [ $clean = 1 ]; then rm -rf "$out/$name/runs" "$out/$name/locks"; fi
done
