#!/usr/bin/env bash
# Sound-speed convergence study (issue 13): c and ω_max(q) against the lag window, the production
# length and the number of runs at fixed CPU time, both estimators side by side.
#
#   bash scripts/sound-study.sh                  # every set below (≈ 1 CPU hour, 35 min on 2 cores)
#   SS_SETS="0.2:1:16:1000:1000" bash scripts/sound-study.sh    # one set
#
# Environment: GRANFLUID (binary, default target/release/granfluid), SS_OUT (run folders,
# default /tmp/granfluid-sound: bulk data, not committed), SS_JOBS (parallel runs, default 2),
# SS_SETS (space-separated ETA:EPS:RUNS:T_RUN:SEED0 sets).
#
# Each run: N = 10000, 50 time units of elastic equilibration, 100 of driven relaxation when
# ε < 1 (none at ε = 1, no driving), then T_RUN of production observing F(q,t) and C_l(q,t) on
# the eight smallest pure lattice shells |n|² = 1 … 6, 8, 9 (the default pure-q-max selects
# them exactly), lags up to min(100, T_RUN/2). Run k of a set has seed SEED0 + k, so a set is
# reproducible bit for bit. Then `granfluid sound` prints, per set and lag window, ω_max/q by
# the raw peak of the transform and by the time-domain fit, the sound pole ω_s/q, and the q → 0
# limits; the tables are appended to $SS_OUT/report-tables.md with the CPU seconds of each set.
set -euo pipefail
cd "$(dirname "$0")/.."

BIN=${GRANFLUID:-target/release/granfluid}
OUT=${SS_OUT:-/tmp/granfluid-sound}
JOBS=${SS_JOBS:-2}
# The sets of results/sound/report.md (16 × 1000 and 64 × 250 at η = 0.2 compare runs against
# production length at the same CPU time).
SETS=${SS_SETS:-"0.2:1:16:1000:1000 0.1:1:16:1000:1000 0.2:0.8:16:1000:2000 0.05:1:16:2000:3000 \
0.05:0.8:16:2000:4000 0.2:1:64:250:5000"}
mkdir -p "$OUT"

one_run() { # ETA EPS T_RUN SEED DIR
    local eta=$1 eps=$2 trun=$3 seed=$4 d=$5
    [ -f "$d/run.json" ] && return 0
    local l q drive lag
    l=$(python3 -c "import math; print((10000*math.pi/(6*$eta))**(1/3))")
    q=$(python3 -c "import math; k=2*math.pi/$l; print(','.join('%.6f' % (k*math.sqrt(m)) for m in [1,2,3,4,5,6,8,9]))")
    drive="--t-relax 100"
    [ "$eps" = "1" ] && drive="--no-drive --t-relax 0"
    lag=$(python3 -c "print(min(100, $trun/2))")
    # shellcheck disable=SC2086
    "$BIN" simulate --n 10000 --eta "$eta" --eps "$eps" --seed "$seed" --t-eq 50 $drive \
        --t-run "$trun" --observe fqt,cl --q "$q" --max-lag "$lag" --max-lag-cap "$lag" \
        --out "$d" > "$d.log" 2>&1
}
export -f one_run
export BIN

for set in $SETS; do
    IFS=: read -r eta eps runs trun seed0 <<< "$set"
    dir="$OUT/eta$eta-eps$eps-T$trun-R$runs"
    mkdir -p "$dir"
    start=$(date +%s)
    seq 1 "$runs" | xargs -P "$JOBS" -I{} bash -c \
        "one_run $eta $eps $trun \$(( $seed0 + {} )) $dir/run{}"
    cpu=$(python3 - "$dir" <<'PY'
import json, sys, glob
print(round(sum(json.load(open(f))["timings"]["wall_total_s"] for f in glob.glob(sys.argv[1] + "/run*/run.json"))))
PY
)
    lags="20,40,80"
    [ "$trun" -le 250 ] && lags="20,40,60"
    {
        echo "### eta = $eta, eps = $eps: $runs runs x $trun time units ($cpu s of single-thread run time; wall $(( $(date +%s) - start )) s)"
        echo
        "$BIN" sound "$dir"/run*/ --lag-max "$lags" --eta "$eta" --eps "$eps"
        echo
    } | tee -a "$OUT/report-tables.md"
done
