"""``dcv-sim``: one scenario offline (no DDS), recorded to an MCAP bag.

Three layers, as rosbags' CLIs: the library (:func:`dcv_control.apps.runner.run_scenario`),
:func:`command` (arguments in, exit code out: 0 done, 1 non-finite run, 2 bad input) and
:func:`main` (the console script).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

from dcv_control.apps.runner import RunError, checked_out, run_scenario, with_control
from dcv_control.core.config import (
    ConfigError,
    Scenario,
    check_scenario,
    default_params_path,
    load_params_files,
    scenario_from_params,
)
from dcv_control.core.laws import law_class, law_names
from dcv_control.core.model import ModelError
from dcv_plant_sim.core.mismatch import plant_overrides_from_files, plant_scenario

__all__ = ["SEED_MAX", "command", "main", "noise_seed_of", "plant_scenario_for"]


#: The largest seed (the schema's bound of disturbance.seed and sim.noise_seed).
SEED_MAX = 2**31 - 1


def noise_seed_of(seed: int) -> int:
    """``sim.noise_seed`` for ``--seed seed``: seed + 1 (wrapping at :data:`SEED_MAX`), so
    that the accelerometer's white noise (``default_rng(noise_seed)``) does not repeat the
    disturbance's stream (``default_rng(seed)``); every sensor draws from
    ``(noise_seed, crc32(its name))``."""
    return (int(seed) + 1) % (SEED_MAX + 1)


def _checked_seed(value: str) -> int:
    """``--seed``: a whole number in [0, SEED_MAX] (argparse exits 2 naming it otherwise)."""
    try:
        seed = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seed = {value!r} must be a whole number") from None
    if not 0 <= seed <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"--seed = {seed} must lie in [0, {SEED_MAX}]")
    return seed


def _cli_adjust(args: argparse.Namespace) -> Callable[[Scenario], Scenario]:
    """The command-line overrides (``--disturbance``, ``--seed``, ``--payload-sign``), for
    the model's scenario and the plant's alike."""

    def adjust(scenario: Scenario) -> Scenario:
        dist = scenario.disturbance
        if args.disturbance is not None:
            dist = replace(dist, enabled=args.disturbance != "off")
        if args.disturbance in ("literal", "per_mass"):
            dist = replace(dist, scale=args.disturbance)
        if args.seed is not None:
            dist = replace(dist, seed=args.seed)
            sim = replace(scenario.sim, noise_seed=noise_seed_of(args.seed))
            scenario = replace(scenario, sim=sim)
        scenario = replace(scenario, disturbance=dist)
        if args.payload_sign is not None:
            scenario = replace(scenario, payload_sign=args.payload_sign)
        return scenario

    return adjust


def _layered(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--params`` files layered, then ``--plant`` (``sim.plant``) and
    ``--start-time`` (``sim.start_time``)."""
    params = load_params_files(args.params or [default_params_path()])
    if args.plant is not None:
        params["sim.plant"] = str(args.plant)
    if getattr(args, "start_time", None) is not None:
        params["sim.start_time"] = float(args.start_time)
    return params


def _params_of(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--params`` files layered, with the ``--plant-params`` files' values as
    ``plant.*`` entries on top (:func:`plant_overrides_from_files`)."""
    params = _layered(args)
    if args.plant_params:
        plant_files = load_params_files(args.plant_params, plain=True)
        params |= plant_overrides_from_files(params, plant_files)
    return params


def _scenario_for(args: argparse.Namespace) -> Scenario:
    """The model's scenario: the ``--params`` files, then the command-line overrides."""
    params = _layered(args)
    scenario = scenario_from_params(params, validate=False)  # every value checked
    scenario = with_control(_cli_adjust(args)(scenario), args.control)
    check_scenario(scenario, validate_gains=law_class(scenario.law).designs_on_gains)
    return scenario


def plant_scenario_for(args: argparse.Namespace) -> Scenario | None:
    """The plant's scenario of ``--plant-params`` (their values over the ``--params`` files,
    later files winning, and any ``plant.*`` entries of those, with the same command-line
    overrides; :func:`dcv_plant_sim.core.mismatch.plant_scenario`); None without them."""
    return plant_scenario(_params_of(args), adjust=_cli_adjust(args))


def command(argv: Sequence[str] | None = None) -> int:
    """``dcv-sim``: run a scenario offline; returns an exit code."""
    parser = argparse.ArgumentParser(
        prog="dcv-sim",
        description="Run the DCV crane scenario offline (no DDS) and record it to an MCAP bag.",
    )
    parser.add_argument(
        "--params",
        action="append",
        help="ROS parameter YAML; repeat to layer files (default: installed dcv_paper.yaml)",
    )
    parser.add_argument(
        "--plant-params",
        action="append",
        help="parameter YAML layered over --params for the plant only (model mismatch: the "
        "observer and the law keep the --params model; only what the plant reads may "
        "differ, docs/parameters.md); repeat to layer, later files win",
    )
    parser.add_argument("--duration", type=float, help="run length in s (default: sim.duration)")
    parser.add_argument(
        "--start-time",
        type=float,
        metavar="S",
        help="the run's first instant in s: stamps and clocks start there (sim.start_time)",
    )
    parser.add_argument(
        "--plant", metavar="NAME", help="the plant backend (sim.plant; default: the params')"
    )
    parser.add_argument(
        "--control",
        choices=law_names(),
        default=None,
        help="the control law (default: controller.law of the params, paper)",
    )
    parser.add_argument(
        "--disturbance",
        choices=["off", "paper", "literal", "per_mass"],
        default=None,
        help="off; paper (on, the params file's scale); or on with this scale convention "
        "(default: as the params file says, disturbance.enabled)",
    )
    parser.add_argument("--payload-sign", choices=["paper", "passive"], default=None)
    parser.add_argument(
        "--seed",
        type=_checked_seed,
        help="seed of every random source: disturbance.seed = SEED, sim.noise_seed = SEED + 1 "
        "(the accelerometer's noise and errors, every sensor's own stream)",
    )
    parser.add_argument("--out", help="bag directory to create (must not exist)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument(
        "--system",
        help="a general system file (params/systems/*.yaml, docs/general_systems.md): run it "
        "instead of the DCV scenario (nominal, a force every step; --control paper or off)",
    )
    parser.add_argument(
        "--cells", type=int, help="with --system: grid cells N (default: dt ~ 1 ms)"
    )
    args = parser.parse_args(argv)
    if args.system is None and args.params:  # a params file's system.file, as for dcv-run
        try:
            layered = load_params_files(args.params)
            general = scenario_from_params(layered, validate=False)  # every value checked
        except (ConfigError, ModelError) as exc:
            print(f"dcv-sim: {exc}", file=sys.stderr)
            return 2
        if general.general.file:
            args.system = general.general.file
            if args.cells is None and general.general.cells:
                args.cells = general.general.cells
            if args.duration is None and "sim.duration" in layered:
                args.duration = general.sim.duration
    if args.system is not None:
        return _general_command(args)
    try:
        if args.out is not None:
            checked_out(args.out)  # before any design work
        scenario = _scenario_for(args)
        result = run_scenario(
            scenario,
            plant_scenario=plant_scenario_for(args),
            duration=args.duration,
            out=args.out,
            progress=_progress_bar if sys.stderr.isatty() else None,
        )
    except (ConfigError, ModelError, RunError) as exc:
        print(f"dcv-sim: {exc}", file=sys.stderr)
        return 2
    summary = result.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        for key, value in summary.items():
            print(f"{key:32s} {value}")
    return result.status


def _general_command(args: argparse.Namespace) -> int:
    """``dcv-sim --system FILE``: the general system's run (core.general.run)."""
    from dcv_control.core.general.run import run_system
    from dcv_control.core.general.system_file import load_system_file

    control = {None: "paper", "paper": "paper", "off": "off"}.get(args.control)
    try:
        if control is None:
            raise RunError(f"--control {args.control} is not available with --system (paper, off)")
        file = load_system_file(args.system)
        result = run_system(
            file,
            duration=20.0 if args.duration is None else args.duration,
            control=control,  # type: ignore[arg-type]
            cells=args.cells,
        )
    except (ModelError, RunError) as exc:
        print(f"dcv-sim: {exc}", file=sys.stderr)
        return 2
    summary = {"system": file.system.name, **result.summary()}
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        for key, value in summary.items():
            print(f"{key:32s} {value}")
    return 0


def _progress_bar(fraction: float) -> None:
    n = int(40 * fraction)
    sys.stderr.write(f"\r[{'#' * n}{'.' * (40 - n)}] {100 * fraction:5.1f}%")
    if fraction >= 1.0:
        sys.stderr.write("\n")


def main() -> None:
    """Console script ``dcv-sim``."""
    sys.exit(command())


if __name__ == "__main__":  # pragma: no cover
    main()
