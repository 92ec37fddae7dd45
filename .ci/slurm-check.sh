#!/usr/bin/env bash
# `frostbed run --executor slurm` on a one-node Slurm cluster on this machine (loopback):
# 1. a small pipeline through Slurm equals the same pipeline run locally: every run once,
#    identical regressions (same seeds: the simulations are deterministic);
# 2. `scancel` of one array task midway, then the same command again: the study completes,
#    nothing duplicated, same regressions;
# 3. a sweep of 12 scenes with MaxArraySize=5 (.ci/slurm-setup.sh): three arrays (5, 5, 2
#    tasks), the analysis job after all of them, `--status` across them.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/frostbed-target}"
fail() { echo "slurm-check: FAIL: $*" >&2; exit 1; }
bash .ci/slurm-setup.sh
cargo build --release --quiet
B="$CARGO_TARGET_DIR/release/frostbed"
W="$(mktemp -d /tmp/frostbed-slurm.XXXXXX)"   # a path every node sees (one node here)
trap 'rm -rf "$W"' EXIT

write_pipeline() { # $1 = dir, $2 = production time: the pipeline of tests/frostbed/pipeline.rs
    mkdir -p "$1"
    sed "s/^production = .*/production = $2/" tests/data/tiny-pipeline/base.toml > "$1/base.toml"
    cp tests/data/tiny-pipeline/tiny.toml "$1/tiny.toml"
}

wait_job() { # wait until Slurm job $1 has left the queue
    for _ in $(seq 1 600); do
        [ -z "$(squeue -h -j "$1" 2>/dev/null)" ] && return 0
        sleep 1
    done
    fail "job $1 still queued after 10 min"
}

regressions() { # $1 = store
    "$B" query "SELECT set, measure, t_source, n, slope, intercept, tc_est FROM regressions ORDER BY set, measure, t_source" --store "$1" --format csv
}

check_once() { # $1 = store: 8 runs, each once, all complete
    local n dup
    n=$("$B" query "SELECT count(*) AS n FROM runs WHERE status = 'complete'" --store "$1" --format csv | tail -n 1)
    [ "$n" = "8" ] || fail "$1: $n complete runs, expected 8"
    dup=$("$B" query "SELECT run FROM snapshots GROUP BY run, t, id HAVING count(*) > 1 LIMIT 1" --store "$1" --format csv | tail -n +2)
    [ -z "$dup" ] || fail "$1: duplicated snapshot rows in run $dup"
}

echo "== local executor"
write_pipeline "$W/p1" 400.0
"$B" run "$W/p1/tiny.toml" --store "$W/local" --executor local --jobs 2 --report-dir "$W/local/report" --format json > /dev/null
regressions "$W/local" > "$W/local.csv"

echo "== slurm executor"
out=$("$B" run "$W/p1/tiny.toml" --store "$W/slurm" --executor slurm --report-dir "$W/slurm/report" --format json)
echo "$out"
ana=$(echo "$out" | sed -n 's/.*"analysis_job": *"\([0-9]*\)".*/\1/p')
[ -n "$ana" ] || fail "no analysis job id in: $out"
wait_job "$ana"
check_once "$W/slurm"
regressions "$W/slurm" > "$W/slurm.csv"
diff "$W/local.csv" "$W/slurm.csv" || fail "regressions differ between --executor local and slurm"
"$B" run "$W/p1/tiny.toml" --store "$W/slurm" --status

echo "== scancel one array task midway, then the same command again"
write_pipeline "$W/p2" 6000.0
out=$("$B" run "$W/p2/tiny.toml" --store "$W/cancel" --executor slurm --report-dir "$W/cancel/report" --format json)
arr=$(echo "$out" | sed -n 's/.*"array_job": *"\([0-9]*\)".*/\1/p')
[ -n "$arr" ] || fail "no array job id in: $out"
task=""
for _ in $(seq 1 120); do
    task=$(squeue -h -r -j "$arr" -t RUNNING -o "%i" | head -n 1)
    [ -n "$task" ] && break
    sleep 0.5
done
[ -n "$task" ] || fail "no running task of array $arr"
sleep 2
echo "scancel $task"
scancel "$task"
wait_job "$arr"   # the other tasks finish; the analysis job can no longer run
"$B" run "$W/p2/tiny.toml" --store "$W/cancel" --status
out=$("$B" run "$W/p2/tiny.toml" --store "$W/cancel" --executor slurm --report-dir "$W/cancel/report" --format json)
echo "$out"
tasks=$(echo "$out" | sed -n 's/.*"tasks": *\([0-9]*\).*/\1/p')
[ "$tasks" = "1" ] || fail "the second submission should resubmit only the cancelled task, got $tasks"
ana=$(echo "$out" | sed -n 's/.*"analysis_job": *"\([0-9]*\)".*/\1/p')
wait_job "$ana"
check_once "$W/cancel"
echo "== local reference of the long pipeline"
"$B" run "$W/p2/tiny.toml" --store "$W/local2" --executor local --jobs 2 --report-dir "$W/local2/report" --format json > /dev/null
diff <(regressions "$W/local2") <(regressions "$W/cancel") || fail "regressions differ after scancel and resubmission"
echo "== a sweep of 12 scenes, MaxArraySize=5: three arrays, the analysis after all of them"
max=$(scontrol show config | sed -n 's/^MaxArraySize *= *\([0-9]*\).*/\1/p')
[ "$max" = "5" ] || fail "MaxArraySize is '$max', .ci/slurm-setup.sh sets 5 (restart slurmctld after changing slurm.conf)"
mkdir -p "$W/p3"
cp tests/data/tiny-pipeline/base.toml "$W/p3/base.toml"
# tests/data/tiny-pipeline/tiny.toml with its set a only, and 3 seeds: 4 x 3 = 12 scenes.
cat > "$W/p3/sweep.toml" <<'TOML'
name = "sweep12"
base = "base.toml"

[[set]]
label = "a"
n = 200
mu = 10
mass = 1e-8
gravity = 9.81
diameter = 2e-4

[sweep]
t_over_tc = [0.6, 0.75, 0.9, 1.3]
seeds = [3, 4, 5]

[bin]
blocks = 8

[fit]
interface_exclusion = 3.0

[frozen]
window = 20.0
TOML
out=$("$B" run "$W/p3/sweep.toml" --store "$W/sweep" --executor slurm --report-dir "$W/sweep/report" --format json)
echo "$out"
flat=$(echo "$out" | tr -d ' \n')
echo "$flat" | grep -q '"tasks":12[,}]' || fail "expected 12 tasks"
echo "$flat" | grep -q '"max_array":5[,}]' || fail "expected max_array 5 (from scontrol show config)"
arrays=$(echo "$flat" | sed -n 's/.*"array_jobs":\[\([^]]*\)\].*/\1/p' | tr -d '"' | tr ',' ' ')
ana=$(echo "$flat" | sed -n 's/.*"analysis_job":"\([0-9]*\)".*/\1/p')
set -- $arrays
[ "$#" = "3" ] || fail "expected 3 arrays, got '$arrays'"
[ -n "$ana" ] || fail "no analysis job id in: $out"
# The analysis job waits for every array (squeue %E: the dependencies remaining).
dep=$(squeue -h -j "$ana" -o "%E")
echo "analysis job $ana: dependency $dep"
for a in $arrays; do
    echo "$dep" | grep -Eq "(^|[^0-9])$a([^0-9]|$)" || fail "the analysis job does not wait for array $a: '$dep'"
done
# Each array's size (Slurm accepted them: no index reached MaxArraySize).
sizes=$(grep -h '^#SBATCH --array=' "$W/sweep/.pipelines/sweep12/slurm/"sim-*.sbatch | sed 's/.*=0-//' | tr '\n' ' ')
[ "$sizes" = "4 4 1 " ] || fail "array index ranges 0-N should be 0-4, 0-4, 0-1: got '$sizes'"
# --status sees the tasks of every array (the third's are still queued by now).
st=$("$B" run "$W/p3/sweep.toml" --store "$W/sweep" --status --format json | tr -d ' \n')
third=$3
echo "$st" | grep -q "\"slurm_job\":\"${third}_[01]\"" || fail "--status shows no task of the third array $third: $st"
wait_job "$ana"
for a in $arrays; do
    if [ -n "$(squeue -h -j "$a" 2>/dev/null)" ]; then fail "array $a still queued after the analysis job"; fi
done
n=$("$B" query "SELECT count(*) AS n FROM runs WHERE status = 'complete'" --store "$W/sweep" --format csv | tail -n 1)
[ "$n" = "12" ] || fail "sweep: $n complete runs, expected 12"
dup=$("$B" query "SELECT run FROM snapshots GROUP BY run, t, id HAVING count(*) > 1 LIMIT 1" --store "$W/sweep" --format csv | tail -n +2)
[ -z "$dup" ] || fail "sweep: duplicated snapshot rows in run $dup"
logs=$(ls "$W/sweep/.pipelines/sweep12/slurm/"sim-*_*.out | wc -l)
[ "$logs" = "12" ] || fail "sweep: $logs task logs, expected 12 (one per task of the three arrays)"
done_n=$("$B" run "$W/p3/sweep.toml" --store "$W/sweep" --status --format json | tr -d ' \n' | grep -o '"state":"done"' | wc -l)
[ "$done_n" = "12" ] || fail "sweep: --status shows $done_n scenes done, expected 12"
test -s "$W/sweep/report/index.html" || fail "sweep: the analysis job wrote no report"
echo "slurm-check: OK"
