#!/usr/bin/env bash
# The batch and Ray tests, three times, pinned to one CPU core (taskset -c 0) beside a
# process that keeps that core busy: a test whose verdict depends on how fast the machine
# is (a sleep, a poll with a deadline, a race with a timeout) shows here. Prints each
# run's pytest summary and, at the end, what happened in each.
#
#   bash scripts/race_tests.sh                       # the batch, fault and Ray tests
#   bash scripts/race_tests.sh tests/test_batch.py   # or the tests named
#   RUNS=1 bash scripts/race_tests.sh                # fewer runs
#
# PYTHON picks the interpreter (default .venv/bin/python, else python3).
set -uo pipefail
cd "$(dirname "$0")/.."
python=${PYTHON:-.venv/bin/python}
[ -x "$python" ] || python=python3
runs=${RUNS:-3}
tests=("$@")
[ ${#tests[@]} -gt 0 ] || tests=(tests/test_batch.py tests/test_batch_faults.py tests/test_ray.py)
command -v taskset >/dev/null || { echo "race_tests: taskset (util-linux) is needed" >&2; exit 2; }

# the hog: a busy loop on core 0, ended by its process id when the script ends
taskset -c 0 "$python" -c 'while True: pass' &
hog=$!
trap 'kill "$hog" 2>/dev/null' EXIT
trap 'exit 130' INT TERM  # so that the EXIT trap ends the hog
echo "race_tests: ${tests[*]} on core 0 beside a CPU hog (pid $hog), $runs run(s)"

summary=()
failed=0
for ((run = 1; run <= runs; run++)); do
  start=$SECONDS
  log=$(mktemp)
  taskset -c 0 "$python" -m pytest -q -p no:cacheprovider "${tests[@]}" 2>&1 | tee "$log"
  status=${PIPESTATUS[0]}
  line=$(grep -E '[0-9]+ (passed|failed|error)' "$log" | tail -1)
  rm -f "$log"
  summary+=("run $run: exit $status in $((SECONDS - start)) s: $line")
  [ "$status" -eq 0 ] || failed=$((failed + 1))
done
echo
echo "race_tests: what happened (core 0 shared with a busy loop)"
printf '  %s\n' "${summary[@]}"
echo "race_tests: $((runs - failed)) of $runs run(s) passed"
[ "$failed" -eq 0 ]
