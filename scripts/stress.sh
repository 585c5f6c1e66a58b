#!/usr/bin/env bash
# The tests that a scheduler could disturb — allocation counts, the two-thread step, the
# fork-join helper, Ctrl-C/SIGTERM and the GIL — each run REPEATS times pinned to one CPU
# (taskset -c 0) and REPEATS times beside a busy loop on every core. Any failure fails the
# script; it prints the pass counts per test and condition. Run after scripts/test.sh (it uses
# the release test binaries and the installed wheel that script leaves).
#
#   bash scripts/stress.sh [REPEATS]      (default 10)
set -euo pipefail
cd "$(dirname "$0")/.."
repeats="${1:-10}"
export OPENBLAS_NUM_THREADS=1

# The release test executables by target name (no rebuild: scripts/test.sh built them).
declare -A exe
while IFS=$'\t' read -r name path; do
  exe[$name]=$path
done < <(cargo test --workspace --release --no-run --message-format=json 2>/dev/null |
  python3 -c '
import json, sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["profile"]["test"]:
        t = m["target"]
        name = t["name"] if t["kind"] != ["lib"] else t["name"] + "-lib"
        print(name + "\t" + m["executable"])
')

# name | command (run from the repository root)
checks=(
  "step_alloc|${exe[step_alloc]}"
  "estimator_alloc|${exe[estimator_alloc]}"
  "two_thread_step|${exe[two_thread_step]}"
  "fork_join|${exe[dpcs_core-lib]} -q fork_join"
  "cli signals|${exe[cli]} -q sigint_and_sigterm"
  "python Ctrl-C, SIGTERM, GIL|python3 -m pytest -q -p no:cacheprovider
    python/tests/test_simulation.py::test_ctrl_c_interrupts_a_run_which_can_continue
    python/tests/test_simulation.py::test_ctrl_c_interrupts_run_many
    python/tests/test_simulation.py::test_gil_released_during_run
    python/tests/test_mcap.py::test_interrupted_run_leaves_a_partial_log
    python/tests/test_mcap.py::test_sigterm_to_a_python_run_leaves_a_partial_log_and_exit_143"
)

busy=()
start_busy() {
  for _ in $(seq "$(nproc)"); do
    (while :; do :; done) &
    busy+=($!)
  done
}
stop_busy() {
  kill "${busy[@]}" 2>/dev/null || true
  wait "${busy[@]}" 2>/dev/null || true
  busy=()
}
trap stop_busy EXIT

failed=0
report=()
for condition in pinned loaded; do
  [ "$condition" = loaded ] && start_busy
  for check in "${checks[@]}"; do
    name="${check%%|*}"
    cmd="${check#*|}"
    passed=0
    skipped=""
    for _ in $(seq "$repeats"); do
      if [ "$condition" = pinned ]; then
        # shellcheck disable=SC2086
        taskset -c 0 $cmd >/tmp/dpcs-stress.log 2>&1 && ok=1 || ok=0
      else
        # shellcheck disable=SC2086
        $cmd >/tmp/dpcs-stress.log 2>&1 && ok=1 || ok=0
      fi
      if [ "$ok" = 1 ]; then
        passed=$((passed + 1))
        if grep -q "skipped" /tmp/dpcs-stress.log; then
          skipped=" ($(grep -c "skipped" /tmp/dpcs-stress.log) part(s) skipped: $(grep -m1 -o "skipped: .*" /tmp/dpcs-stress.log | cut -c10-))"
        fi
      else
        failed=1
        echo "FAILED ($condition): $name" >&2
        tail -30 /tmp/dpcs-stress.log >&2
      fi
    done
    report+=("$(printf '%-30s %-7s %d/%d passed%s' "$name" "$condition" "$passed" "$repeats" "$skipped")")
  done
  [ "$condition" = loaded ] && stop_busy
done
printf '%s\n' "${report[@]}"
exit "$failed"
