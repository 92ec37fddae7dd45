#!/usr/bin/env bash
# `frostbed run --executor slurm` on a one-node Slurm cluster on this machine (loopback):
# 1. a small pipeline through Slurm equals the same pipeline run locally: every run once,
#    identical regressions (same seeds: the simulations are deterministic);
# 2. `scancel` of one array task midway, then the same command again: the study completes,
#    nothing duplicated, same regressions.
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
echo "slurm-check: OK"
