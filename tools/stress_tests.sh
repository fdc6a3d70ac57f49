#!/usr/bin/env bash
# Run the ROS and timing tests with both cores saturated by a competing load.
#
#   tools/stress_tests.sh [ROUNDS] [pytest args...]
#
# Starts one busy-loop python process per core (nproc), each bounded by `timeout`,
# runs the ROS / timing tests ROUNDS times (default 1) while they spin, stops the load
# (by its pids) and exits non-zero if any round failed. A round is bounded too
# (STRESS_ROUND_TIMEOUT, default 1200 s). Set STRESS_ALL=1 to run the whole suite.
set -uo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${1:-1}
shift || true
ROUND_TIMEOUT=${STRESS_ROUND_TIMEOUT:-1200}
LOAD_TIMEOUT=$(( ROUNDS * ROUND_TIMEOUT + 60 ))
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
if [ "${STRESS_ALL:-0}" = 1 ]; then
  TESTS=(test)
else
  TESTS=(test/test_plant_node.py test/test_system.py test/test_system_faults.py
         test/test_faults.py test/test_live_tuning.py test/test_node_params.py
         test/test_bad_input.py)
fi
pids=()
stop_load() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait "${pids[@]}" 2>/dev/null; }
trap stop_load EXIT
for _ in $(seq "$(nproc)"); do
  timeout "$LOAD_TIMEOUT" .venv/bin/python -c "while True: pass" &
  pids+=($!)
done
echo "stress: ${#pids[@]} busy loops (pids ${pids[*]}), $ROUNDS round(s)"
status=0
for r in $(seq "$ROUNDS"); do
  start=$(date +%s)
  timeout "$ROUND_TIMEOUT" .venv/bin/python -m pytest -q "${TESTS[@]}" "$@"
  rc=$?
  echo "stress: round $r rc=$rc in $(( $(date +%s) - start )) s"
  [ "$rc" -ne 0 ] && status=1
done
exit $status
