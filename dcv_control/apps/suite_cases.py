"""The scenarios of ``dcv-suite`` and its runs: each scenario's params file and evaluation
windows, the seed's variations of the plant, and the sweep points of scenario x law x seed.

A seed s draws (``numpy.random.default_rng([s, crc32("dcv-suite")])``, independent factors,
uniform):

- the run's random sources as ``dcv-sim --seed s`` sets them: ``disturbance.seed = s``,
  ``sim.noise_seed = s + 1`` (the accelerometer's noise and errors, every sensor's stream);
- on the MoorDyn plant only (the linear plant reads none of them), as the plant's own
  values (``plant.*``, ``--plant-params``: the design model, the estimator and the law keep
  the file's): the current's speed (``current.speed`` and ``current.ramp_to``, one factor
  in [0.8, 1.2]) when the scenario has a current, and each of the drag and added-mass
  coefficients ``hydro.cable_cd_normal``, ``hydro.payload_cd``, ``hydro.cable_ca_normal``,
  ``hydro.payload_ca`` (a factor in [0.9, 1.1] each).

Seed 0 keeps every physical value nominal (no ``plant.*`` entry). Nothing here imports ROS.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dcv_control.apps.sweep_grid import CONTROL, PLANT, SweepError

__all__ = [
    "CURRENT_SPREAD",
    "DEFAULT_LAWS",
    "HYDRO_SPREAD",
    "HYDRO_VARIED",
    "SUITE",
    "SuiteCase",
    "SuiteError",
    "SuiteRun",
    "case_params",
    "scenarios_dir",
    "seed_values",
    "suite_points",
]

#: The laws of a suite by default.
DEFAULT_LAWS: tuple[str, ...] = ("mpc", "positioning", "paper", "off")
#: Relative spread of the plant's current speed over seeds (uniform, +-).
CURRENT_SPREAD = 0.2
#: Relative spread of each of the plant's drag and added-mass coefficients (uniform, +-).
HYDRO_SPREAD = 0.1
#: The coefficients varied by HYDRO_SPREAD.
HYDRO_VARIED = (
    "hydro.cable_cd_normal",
    "hydro.payload_cd",
    "hydro.cable_ca_normal",
    "hydro.payload_ca",
)


class SuiteError(SweepError):
    """A suite argument (scenario, law, seeds, duration, override) is invalid."""


@dataclass(frozen=True)
class SuiteCase:
    """One scenario of the suite and how its runs are read.

    Attributes
    ----------
    name : the scenario's name, its file ``params/scenarios/<name>.yaml``.
    windows : starts (s) of the windows [start, end of run] of max |b_L - target|.
    reach_band : if set (m): the first time |b_L - target| <= reach_band and the max
        |b_L - target| from then on (the set point moves).
    what : one line for the table's heading.
    """

    name: str
    windows: tuple[float, ...]
    reach_band: float | None = None
    what: str = ""


SUITE: dict[str, SuiteCase] = {
    c.name: c
    for c in (
        SuiteCase("paper_ideal", (25.0, 45.0), None,
                  "the paper's nominal task: linear plant, ideal sensors, no limits"),
        SuiteCase("paper_real", (25.0, 45.0), None,
                  "the paper's initial data on MoorDyn, no current, real crane and sensors"),
        SuiteCase("current_hold", (0.0,), None,
                  "hold over the target, current ramping 0.5 -> 1.0 m/s over 300 s"),
        SuiteCase("relocate", (), 0.5,
                  "settled in 0.5 m/s, the set point moves 10 m upstream"),
    )
}  # fmt: skip


def scenarios_dir() -> Path:
    """The folder of the suite's params files (beside the installed ``dcv_paper.yaml``)."""
    from dcv_control.core.config import default_params_path

    return default_params_path().parent / "scenarios"


def case_params(name: str, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The flattened values of scenario ``name``'s file with ``overrides`` on top.

    Raises
    ------
    SuiteError
        Naming an unknown scenario (and the known ones) or a missing file.
    """
    from dcv_control.core.config import ConfigError, load_params_files

    if name not in SUITE:
        raise SuiteError(f"--scenarios: {name!r} is not a suite scenario; known: {list(SUITE)}")
    path = scenarios_dir() / f"{name}.yaml"
    if not path.is_file():
        raise SuiteError(f"--scenarios {name}: its params file {str(path)!r} does not exist")
    try:
        values = load_params_files([str(path)])
    except ConfigError as exc:
        raise SuiteError(f"--scenarios {name}: {exc}") from exc
    return values | dict(overrides or {})


def _nominal(params: Mapping[str, Any], name: str) -> float:
    from dcv_control.core.schema import SCHEMA

    return float(params.get(name, SCHEMA[name].default))


def seed_values(params: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """The values seed ``seed`` sets over the scenario ``params`` (module docstring).

    Raises
    ------
    SuiteError
        If ``seed`` is negative.
    """
    import numpy as np

    if seed < 0:
        raise SuiteError(f"seed = {seed} must be >= 0")
    out: dict[str, Any] = {"disturbance.seed": int(seed), "sim.noise_seed": int(seed) + 1}
    if seed == 0 or params.get("sim.plant", "linear") != "moordyn":
        return out
    rng = np.random.default_rng([int(seed), zlib.crc32(b"dcv-suite")])
    current = 1.0 + CURRENT_SPREAD * (2.0 * rng.random() - 1.0)
    if _nominal(params, "current.speed") > 0.0:
        for name in ("current.speed", "current.ramp_to"):
            if _nominal(params, name) > 0.0:
                out[PLANT + name] = _nominal(params, name) * current
    for name in HYDRO_VARIED:
        out[PLANT + name] = _nominal(params, name) * (
            1.0 + HYDRO_SPREAD * (2.0 * rng.random() - 1.0)
        )
    return out


@dataclass(frozen=True)
class SuiteRun:
    """One run of the suite: its labels and its sweep point."""

    scenario: str
    law: str
    seed: int
    point: dict[str, Any]


def suite_points(
    scenarios: Sequence[str],
    laws: Sequence[str],
    seeds: int,
    *,
    duration: float | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> list[SuiteRun]:
    """Every scenario x law x seed (0 .. seeds - 1) as a sweep point over the defaults.

    Raises
    ------
    SuiteError
        Naming the bad scenario, law, seed count or duration.
    """
    import math

    from dcv_control.core.laws import law_names

    if seeds < 1:
        raise SuiteError(f"--seeds = {seeds} must be >= 1")
    if duration is not None and not (math.isfinite(duration) and duration > 0.0):
        raise SuiteError(f"--duration = {duration!r} s must be positive")
    if not scenarios or not laws:
        raise SuiteError("--scenarios and --laws need at least one name each")
    for law in laws:
        if law not in law_names():
            raise SuiteError(f"--laws: {law!r} is not a law; known: {law_names()}")
    runs = []
    for name in scenarios:
        params = case_params(name, overrides)
        if duration is not None:
            params["sim.duration"] = float(duration)
        for law in laws:
            for seed in range(seeds):
                point = params | seed_values(params, seed) | {CONTROL: law}
                runs.append(SuiteRun(name, law, seed, point))
    return runs
