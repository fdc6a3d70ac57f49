#!/usr/bin/env bash
# The main job. First the nominal scenario (the paper's task: paper's initial data, no
# disturbance): open loop, the paper's law and the positioning law side by side (offline
# runner); then the disturbance scenario (params/dcv_paper.yaml): the paper's law as three
# ROS processes in lockstep, recorded to MCAP, and open loop / positioning law offline,
# same seed. The summary answers "within 2.5 m at 20 s?" per law; plots per scenario, and
# the nominal positioning run as an animation (plots/cable.mp4, docs/visualisation.md).
# Last, the realistic task (docs/suite.md): paper_real on MoorDyn (real crane, sensors and
# added-mass design model) with the laws side by side, one seed, beside the frontier.
set -euo pipefail
cd "$(dirname "$0")/.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
out=runs/paper-$(date -u +%Y%m%dT%H%M%SZ)
mkdir -p "$out"
P=params/dcv_paper.yaml
for scen in nominal disturbance; do
  dist=paper; [ "$scen" = nominal ] && dist=off
  for law in off paper positioning; do
    if [ "$scen" = disturbance ] && [ "$law" = paper ]; then
      .venv/bin/dcv-run --params "$P" --out "$out/$scen/$law"
    else
      .venv/bin/dcv-sim --params "$P" --control "$law" --disturbance "$dist" \
        --out "$out/$scen/$law" >/dev/null
    fi
    .venv/bin/dcv-analyze "$out/$scen/$law" --json > "$out/$scen/$law.json"
  done
  movie=(); [ "$scen" = nominal ] && movie=(--animate "$out/$scen/plots/cable.mp4")
  .venv/bin/dcv-analyze "$out/$scen/positioning" --compare "$out/$scen/paper" \
    --plots "$out/$scen/plots" "${movie[@]}" >/dev/null
done
.venv/bin/python - "$out" <<'PY'
import json, sys
from pathlib import Path
out = Path(sys.argv[1])
print(f"{'scenario':12s} {'law':12s} {'b_L(20 s) m':>12s} {'max|b_L| t>=12 s':>17s} "
      f"{'max|U| N':>10s} {'E(20) J':>10s}  within 2.5 m at 20 s?")
for scen in ("nominal", "disturbance"):
    for law in ("off", "paper", "positioning"):
        s = json.loads((out / scen / f"{law}.json").read_text())
        b = s["payload_displacement_final_m"]
        print(f"{scen:12s} {s['control_law'] or law:12s} {b:12.3f} "
              f"{s['payload_displacement_max_abs_after_12s_m']:17.3f} {s['force_max_abs_N']:10.3g} "
              f"{s['cable_energy_final_J']:10.4g}  {'yes' if abs(b) <= 2.5 else 'NO'}")
PY
rc=0
.venv/bin/dcv-suite --scenarios paper_real --seeds 1 --out "$out/suite" >/dev/null || rc=$?
[ "$rc" -le 1 ]  # 1: a run did not end ok, and its row says why
cat "$out/suite/paper_real.md"
echo "main job: bags, <law>.json and plots/ per scenario in $out; the suite's table in $out/suite"
