#!/usr/bin/env bash
# The main job: the closed-loop run with the paper's parameters (tuned F1, see
# params/dcv_paper.yaml) as three ROS processes in lockstep, recorded to MCAP; an
# open-loop run beside it (offline runner, same seed); the summary and the plots.
set -euo pipefail
cd "$(dirname "$0")/.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
out=runs/paper-$(date -u +%Y%m%dT%H%M%SZ)
mkdir -p "$out"
.venv/bin/dcv-run --params params/dcv_paper.yaml --out "$out/closed_loop"
.venv/bin/dcv-sim --params params/dcv_paper.yaml --control off --out "$out/open_loop" >/dev/null
.venv/bin/dcv-analyze "$out/closed_loop" --compare "$out/open_loop" --plots "$out/plots" \
  --csv "$out/closed_loop.csv" --json > "$out/summary.json"
.venv/bin/dcv-analyze "$out/closed_loop" --compare "$out/open_loop"
echo "main job: bags, summary.json, closed_loop.csv and plots/ in $out"
