#!/usr/bin/env bash
# End-to-end test of `granfluid campaign slurm` on a real single-node Slurm (not a mock).
#
# 1. installs Debian's slurmctld, slurmd, slurm-client and munge if missing;
# 2. writes a single-node slurm.conf for this host (no cgroups: proctrack/linuxproc,
#    task/none; accounting off) in a private folder, starts munged, slurmctld and slurmd there,
#    and waits until the node is idle;
# 3. runs the campaign locally (`campaign run` + `tables`) as the reference;
# 4. submits the same campaign as a job array of 4 tasks plus the chained reduce job
#    (`bash script --wait`) and checks that the ensemble and table files are bit-identical;
# 5. submits again into a fresh folder, kills one array task in the middle of a run, checks that
#    the reduce job was cancelled (its state is CANCELLED and it wrote nothing), resubmits the
#    array and checks bit-identical files again;
# 6. submits again into a fresh folder and, once a task has written a checkpoint, sends it
#    SIGUSR1 the way Slurm does before a time limit (`scancel --signal=USR1 --batch`): the task
#    must log "checkpointed", requeue itself, continue from its checkpoint ("continuing from the
#    checkpoint") and the reduce job must run; the files must be bit-identical again.
# The daemons it started are stopped by their PID files at the end, also on failure.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BIN="${GRANFLUID_BIN:-$ROOT/target/release/granfluid}"
CAMPAIGN="$ROOT/tests/slurm/campaign.toml"
WORK=$(mktemp -d /tmp/granfluid-slurm.XXXXXX)
chmod 755 "$WORK"
T0=$(date +%s)
log() { echo "[test-slurm $(( $(date +%s) - T0 ))s] $*"; }

cleanup() {
    local rc=$?
    for pf in "$WORK/run/slurmd.pid" "$WORK/run/slurmctld.pid" "$WORK/run/munged.pid"; do
        if [ -f "$pf" ]; then kill "$(cat "$pf")" 2>/dev/null || true; fi
    done
    sleep 1
    for pf in "$WORK/run/slurmd.pid" "$WORK/run/slurmctld.pid" "$WORK/run/munged.pid"; do
        if [ -f "$pf" ]; then kill -9 "$(cat "$pf")" 2>/dev/null || true; fi
    done
    if [ $rc -ne 0 ]; then
        echo "test-slurm FAILED (rc=$rc); logs:"
        tail -n 30 "$WORK"/log/*.log 2>/dev/null || true
        tail -n 30 "$WORK"/results*/slurm-test/slurm/*.out 2>/dev/null || true
    else
        rm -rf "$WORK"
    fi
    exit $rc
}
trap cleanup EXIT

[ -x "$BIN" ] || { echo "build the release binary first (make build)"; exit 1; }
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    log "installing slurm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq slurmctld slurmd slurm-client munge >/dev/null
fi

mkdir -p "$WORK"/{run,log,state,spool,munge}
chmod 700 "$WORK/munge"
# munge: its own key, socket and PID file (runs as root with --force, in the private folder).
dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$WORK/munge/munge.key"
munged --force --key-file="$WORK/munge/munge.key" --socket="$WORK/munge/socket" \
    --pid-file="$WORK/run/munged.pid" --log-file="$WORK/log/munged.log" --seed-file="$WORK/munge/seed"

HOST=$(hostname -s)
CPUS=$(nproc)
MEM=$(awk '/MemTotal/ {print int($2/1024*0.8)}' /proc/meminfo)
cat > "$WORK/slurm.conf" <<CONF
ClusterName=granfluidtest
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$WORK/munge/socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/run/slurmctld.pid
SlurmdPidFile=$WORK/run/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
ReturnToService=2
MaxArraySize=1000
NodeName=$HOST CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=test Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$WORK/slurm.conf"
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 1 60); do
    state=$(sinfo -h -o %T 2>/dev/null | head -n 1 || true)
    [ "$state" = "idle" ] && break
    sleep 1
done
[ "$state" = "idle" ] || { echo "node never became idle (state '$state')"; exit 1; }
log "slurm is up: node $HOST idle with $CPUS CPUs"

compare() { # compare the reduced files of two results folders (campaign name: $3, default slurm-test)
    local a="$1/${3:-slurm-test}" b="$2/${3:-slurm-test}"
    local n=0
    for f in "$a"/ensemble/*.parquet "$a"/tables/*; do
        cmp "$f" "$b/${f#"$a"/}" || { echo "differs: ${f#"$a"/}"; return 1; }
        n=$((n + 1))
    done
    [ "$n" -ge 3 ] || { echo "only $n files compared"; return 1; }
    log "bit-identical: $n reduced files ($1 vs $2)"
}

log "local reference run"
"$BIN" campaign run "$CAMPAIGN" --results "$WORK/results-local" --jobs 2 --progress never
"$BIN" campaign tables "$CAMPAIGN" --results "$WORK/results-local" >/dev/null

log "job array of 4 tasks + reduce job"
"$BIN" campaign slurm "$CAMPAIGN" --results "$WORK/results-slurm" --array-size 4 --cpus-per-task 1 \
    --time 00:10:00 --partition test --output "$WORK/submit.sh"
bash "$WORK/submit.sh" --wait
compare "$WORK/results-local" "$WORK/results-slurm"
"$BIN" campaign status "$CAMPAIGN" --results "$WORK/results-slurm" --shards 4

log "kill one array task mid-run, resubmit"
"$BIN" campaign slurm "$CAMPAIGN" --results "$WORK/results-kill" --array-size 4 --cpus-per-task 1 \
    --time 00:10:00 --partition test --output "$WORK/submit-kill.sh"
out=$(bash "$WORK/submit-kill.sh")
echo "$out"
array=$(echo "$out" | sed -n 's/^submitted array job \([0-9]*\).*/\1/p')
reduce=$(echo "$out" | sed -n 's/.*reduce job \([0-9]*\).*/\1/p')
# Wait until task 1 is running and has simulated for a while, then SIGKILL it.
for _ in $(seq 1 120); do
    st=$(squeue -h -j "${array}_1" -o %T 2>/dev/null || true)
    [ "$st" = "RUNNING" ] && break
    sleep 0.5
done
[ "$st" = "RUNNING" ] || { echo "task 1 never ran (state '$st')"; exit 1; }
sleep 1
scancel --signal=KILL "${array}_1"
log "killed task ${array}_1"
# Wait for the array to drain; the reduce job must be cancelled (dependency never satisfied).
for _ in $(seq 1 240); do
    left=$(squeue -h -j "$array" 2>/dev/null | wc -l)
    [ "$left" -eq 0 ] && break
    sleep 0.5
done
for _ in $(seq 1 20); do
    squeue -h -j "$reduce" 2>/dev/null | grep -q . || break
    sleep 0.5
done
if squeue -h -j "$reduce" 2>/dev/null | grep -q .; then echo "reduce job still queued after a failed task"; exit 1; fi
# Gone from the queue is not enough: it must have been cancelled, not run.
reduce_state=$(scontrol show job "$reduce" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')
[ "$reduce_state" = "CANCELLED" ] || { echo "reduce job state '$reduce_state', expected CANCELLED"; exit 1; }
[ ! -e "$WORK/results-kill/slurm-test/ensemble" ] || { echo "the cancelled reduce wrote an ensemble"; exit 1; }
log "reduce job $reduce was cancelled and wrote nothing"
"$BIN" campaign status "$CAMPAIGN" --results "$WORK/results-kill" --shards 4 | tee "$WORK/status-kill.txt"
# The kill really interrupted shard 1: it has runs left.
line=$(grep '^| 1/4 |' "$WORK/status-kill.txt")
done_runs=$(echo "$line" | sed 's/^| 1\/4 | \([0-9]*\)\/\([0-9]*\) |$/\1/')
all_runs=$(echo "$line" | sed 's/^| 1\/4 | \([0-9]*\)\/\([0-9]*\) |$/\2/')
[ "$done_runs" -lt "$all_runs" ] || { echo "task 1 finished before the kill ($line)"; exit 1; }
log "shard 1 interrupted with $done_runs of $all_runs runs done"
bash "$WORK/submit-kill.sh" --wait
compare "$WORK/results-local" "$WORK/results-kill"

log "SIGUSR1 to a running task: checkpoint, requeue, continue"
"$BIN" campaign slurm "$CAMPAIGN" --results "$WORK/results-usr1" --array-size 4 --cpus-per-task 1 \
    --time 00:10:00 --partition test --output "$WORK/submit-usr1.sh"
grep -q -- '--signal=B:USR1@120' "$WORK/submit-usr1.sh" || { echo "script asks for no USR1"; exit 1; }
out=$(bash "$WORK/submit-usr1.sh")
echo "$out"
array=$(echo "$out" | sed -n 's/^submitted array job \([0-9]*\).*/\1/p')
reduce=$(echo "$out" | sed -n 's/.*reduce job \([0-9]*\).*/\1/p')
ck="$WORK/results-usr1/slurm-test/checkpoints"
# Wait until task 2 runs and some run has a checkpoint (they are written every 5 min by
# default, and on the signal itself; the signal alone must suffice).
for _ in $(seq 1 120); do
    st=$(squeue -h -j "${array}_2" -o %T 2>/dev/null || true)
    [ "$st" = "RUNNING" ] && break
    sleep 0.5
done
[ "$st" = "RUNNING" ] || { echo "task 2 never ran (state '$st')"; exit 1; }
sleep 2
scancel --signal=USR1 --batch "${array}_2"
log "sent SIGUSR1 to the batch shell of ${array}_2"
log2="$WORK/results-usr1/slurm-test/slurm/granfluid-slurm-test-${array}_2.out"
for _ in $(seq 1 120); do
    grep -q "requeueing" "$log2" 2>/dev/null && break
    sleep 0.5
done
grep -q "checkpointed" "$log2" || { echo "task 2 did not checkpoint:"; cat "$log2"; exit 1; }
grep -q "requeueing" "$log2" || { echo "task 2 did not requeue itself:"; cat "$log2"; exit 1; }
log "task 2 checkpointed and requeued itself"
# The requeued task runs again (a requeued job may be held back for a while: release it).
scontrol release "${array}_2" 2>/dev/null || true
for _ in $(seq 1 600); do
    squeue -h -j "$reduce" 2>/dev/null | grep -q . || break
    sleep 0.5
done
if squeue -h -j "$reduce" 2>/dev/null | grep -q .; then echo "reduce job never ran"; squeue; exit 1; fi
reduce_state=$(scontrol show job "$reduce" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')
[ "$reduce_state" = "COMPLETED" ] || { echo "reduce job state '$reduce_state'"; exit 1; }
grep -q "continuing from the checkpoint" "$log2" || { echo "the requeued task did not continue from a checkpoint:"; cat "$log2"; exit 1; }
[ -z "$(ls -A "$ck" 2>/dev/null)" ] || { echo "checkpoints left: $(ls "$ck")"; exit 1; }
compare "$WORK/results-local" "$WORK/results-usr1"

# Step 4: accuracy targets. The script runs the current batch as an array, and each round's
# reduce job submits the next round until `campaign status --runs-left` is 0: the same runs,
# and the same reduced bytes, as a local `campaign run`.
log "accuracy targets: rounds of array + reduce until the target is met"
TARGET="$ROOT/tests/slurm/target.toml"
"$BIN" campaign run "$TARGET" --results "$WORK/results-target-local" --jobs 2 --progress never
"$BIN" campaign tables "$TARGET" --results "$WORK/results-target-local" >/dev/null
"$BIN" campaign slurm "$TARGET" --results "$WORK/results-target" --cpus-per-task 1 \
    --time 00:10:00 --partition test --output "$WORK/submit-target.sh"
grep -q '^#SBATCH --array=0-3$' "$WORK/submit-target.sh" || { echo "array not sized from the batch"; exit 1; }
bash "$WORK/submit-target.sh" --wait
# Later rounds are submitted by each round's reduce job before it ends: wait for none queued.
for _ in $(seq 1 600); do
    n=$(squeue -h -n granfluid-slurm-target,granfluid-slurm-target-reduce 2>/dev/null | wc -l)
    [ "$n" -eq 0 ] && break
    sleep 0.5
done
[ "$n" -eq 0 ] || { echo "target rounds still queued"; squeue; exit 1; }
left=$("$BIN" campaign status "$TARGET" --results "$WORK/results-target" --runs-left)
[ "$left" = 0 ] || { echo "$left runs left after the rounds"; exit 1; }
rounds=$(cat "$WORK"/results-target/slurm-target/slurm/granfluid-slurm-target-reduce-*.out | grep -c "runs left in the current batches")
# One round per batch of 4 (the array size) that the local run needed to meet the target.
nruns=$(find "$WORK/results-target-local/slurm-target/runs" -name run.json | wc -l)
expected=$((nruns / 4))
[ "$expected" -ge 2 ] || { echo "the local run met the target with $nruns runs: too few batches to test rounds"; exit 1; }
[ "$rounds" -eq "$expected" ] || { echo "expected $expected rounds ($nruns runs), got $rounds"; cat "$WORK"/results-target/slurm-target/slurm/*reduce*.out; exit 1; }
log "$rounds rounds of batches, targets met"
"$BIN" campaign status "$TARGET" --results "$WORK/results-target"
compare "$WORK/results-target-local" "$WORK/results-target" slurm-target
log "passed"
echo "test-slurm: 4 passed, 0 failed"
