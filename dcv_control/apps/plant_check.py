"""``dcv-plant-check``: the validation figures of a plant backend (issue 23).

Prints, for the plant it builds (``--plant``, else ``sim.plant`` of the params), the
figures of :mod:`dcv_plant_sim.core.validation`: ``travel_time_s``, ``first_mode_hz``,
``swing_mode_hz``, ``tension_top_N``, ``tension_payload_N``, ``current_offset_m`` (one
entry per ``--current`` speed) and ``forced_response_m``, with the payload sign it used.

The check starts from the package's ``params/dcv_paper.yaml`` with the passive payload
sign and the paper's disturbance off (the MoorDyn plant is physics and refuses the
others); ``--params`` files are layered on that, later files winning.

Exit codes: 0 the figures were printed, 2 bad input (a parameter, a refused scenario, a
plant that cannot run).

Three layers: :func:`check` (the library function), :func:`command` (arguments -> exit
code), :func:`main` (the console script).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

from dcv_control.core.config import (
    ConfigError,
    default_params_path,
    load_params_file,
    scenario_from_params,
)
from dcv_control.core.model import ModelError
from dcv_control.core.plant_backends import plant_backend_names

__all__ = ["CHECK_BASE", "check", "command", "main"]

#: What the check sets before the ``--params`` files: the passive sign, no disturbance.
CHECK_BASE: dict[str, Any] = {"model.payload_sign": "passive", "disturbance.enabled": False}


def check(
    params_files: Sequence[str] = (),
    plant: str | None = None,
    currents: Sequence[float] = (0.5, 1.0),
) -> dict[str, Any]:
    """The figures (a JSON-able dict) of the plant ``plant`` (None: ``sim.plant`` of the
    params) for the params files ``params_files`` layered on the check's base."""
    from dcv_plant_sim.core.validation import plant_figures

    params = load_params_file(default_params_path())
    params.update(CHECK_BASE)
    for path in params_files:
        params.update(load_params_file(path))
    if plant is not None:
        params["sim.plant"] = plant
    scenario = scenario_from_params(params, validate=False)
    return plant_figures(scenario, tuple(float(v) for v in currents))


def _speeds(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--current {text!r}: comma-separated speeds (m/s)"
        ) from None
    if not values or any(not 0.0 <= v <= 10.0 for v in values):
        raise argparse.ArgumentTypeError(f"--current {text!r}: speeds in [0, 10] m/s")
    return values


def _text(figures: dict[str, Any]) -> str:
    lines = [f"plant {figures['plant']} (payload sign {figures['payload_sign']})"]
    for key in ("travel_time_s", "first_mode_hz", "swing_mode_hz"):
        lines.append(f"  {key}: {figures[key]:.6g}")
    for key in ("tension_top_N", "tension_payload_N"):
        lines.append(f"  {key}: {figures[key]:.6g}")
    for speed, offset in figures["current_offset_m"].items():
        lines.append(f"  current_offset_m[{speed} m/s]: {offset:.4g}")
    forced = figures["forced_response_m"]
    for t, bL, b0 in zip(forced["t_s"], forced["b_L_m"], forced["b0_m"], strict=True):
        lines.append(f"  forced_response_m[{t:g} s]: b_L {bL:.4g}, b0 {b0:.4g}")
    return "\n".join(lines)


def command(argv: Sequence[str] | None = None) -> int:
    """Entry point returning an exit code (0 printed, 2 bad input)."""
    parser = argparse.ArgumentParser(
        prog="dcv-plant-check",
        description="Validation figures of a plant backend (docs/plant_validation.md).",
    )
    parser.add_argument("--plant", choices=plant_backend_names(), help="the plant backend")
    parser.add_argument("--params", action="append", default=[], help="params file (repeat)")
    parser.add_argument(
        "--current", type=_speeds, default=[0.5, 1.0], help="surface speeds V1,V2 (m/s)"
    )
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)
    try:
        figures = check(args.params, args.plant, args.current)
    except (ConfigError, ModelError, OSError) as exc:
        print(f"dcv-plant-check: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(figures, indent=2) if args.json else _text(figures))
    return 0


def main() -> None:
    """Console script."""
    sys.exit(command())
