"""The grid of a ``dcv-sweep``: ``--vary NAME=V1,V2,...`` and ``--grid FILE.yaml``
parsed and checked against the parameter schema, its Cartesian product, and each point's
effective parameters and run id."""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:
    from dcv_control.apps.runner import RunResult

__all__ = [
    "CONTROL",
    "PLANT",
    "SEED",
    "SEED_NAMES",
    "Extra",
    "SweepError",
    "check_name",
    "effective_params",
    "expand_grid",
    "load_grid_file",
    "parse_vary",
    "run_id",
]

#: ``SweepSpec.extra``: more columns (scalars) and series (numpy arrays) of a finished run.
Extra = Callable[["RunResult"], dict[str, Any]]

#: The pseudo-parameter naming the law (run_scenario's ``control``).
CONTROL = "control"
#: The pseudo-parameter of one run's seed, as ``dcv-sim --seed S``: ``disturbance.seed =
#: S`` and ``sim.noise_seed = S + 1`` (every sensor's stream), so one number varies every
#: random source of the run (varying ``disturbance.seed`` alone leaves the sensors' noise
#: the same in every run).
SEED = "seed"
#: The names whose values are seeds: whole numbers in [0, 2^31 - 1].
SEED_NAMES = (SEED, "disturbance.seed", "sim.noise_seed")
#: Prefix of a plant-only physical parameter (``plant.model.ML``): the plant runs on it,
#: the observer and the law keep the model's value (``dcv-sim --plant-params``).
PLANT = "plant."


class SweepError(ValueError):
    """A sweep argument (parameter name, value list, grid file, output dir) is invalid."""


def _parse_value(text: str) -> Any:
    """``true``/``false`` -> bool, integers -> int, other numbers -> float, else the text
    (so ``off`` stays the law name, not YAML 1.1's False)."""
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text.strip()


def check_name(name: str) -> None:
    from dcv_control.core.schema import PLANT_SCHEMA, scope_names

    known = [*scope_names("scenario", "controller", "observer"), CONTROL, SEED, *PLANT_SCHEMA]
    if name not in known:
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise SweepError(f"--vary name {name!r} is not a parameter{hint}")


def _check_values(name: str, values: Sequence[Any]) -> tuple[Any, ...]:
    if not values:
        raise SweepError(f"--vary {name} needs at least one value")
    for v in values:
        if not isinstance(v, (bool, int, float, str)):
            raise SweepError(f"--vary {name}: value {v!r} must be a number, bool or string")
    from dcv_control.core.laws import law_names

    if name == CONTROL and any(v not in law_names() for v in values):
        raise SweepError(f"--vary control = {list(values)} must be among {law_names()}")
    if name in SEED_NAMES:
        _check_seeds(name, values)
    return tuple(values)


def _check_seeds(name: str, values: Sequence[Any]) -> None:
    """Seeds are whole numbers in [0, SEED_MAX] (a SweepError naming ``name`` otherwise)."""
    from dcv_control.apps.sim_cli import SEED_MAX

    for v in values:
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= SEED_MAX:
            raise SweepError(
                f"--vary {name} = {v!r}: a seed must be a whole number in [0, {SEED_MAX}]"
            )


def parse_vary(text: str) -> tuple[str, tuple[Any, ...]]:
    """``NAME=V1,V2,...`` -> (NAME, values) with YAML scalars (1e5, true, paper).

    Raises
    ------
    SweepError
        If there is no ``=``, the name is unknown or a value list is empty.
    """
    name, sep, rest = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise SweepError(f"--vary {text!r} must read NAME=V1,V2,...")
    check_name(name)
    values = [_parse_value(v.strip()) for v in rest.split(",") if v.strip()]
    return name, _check_values(name, values)


def load_grid_file(path: str | os.PathLike[str]) -> dict[str, tuple[Any, ...]]:
    """A YAML mapping NAME -> list of values (or one value) as a grid.

    Raises
    ------
    SweepError
        If the file is missing, not a mapping, or names an unknown parameter.
    """
    p = Path(path)
    if not p.is_file():
        raise SweepError(f"--grid file {str(p)!r} does not exist")
    doc = yaml.safe_load(p.read_text())
    if not isinstance(doc, dict) or not doc:
        raise SweepError(f"--grid file {str(p)!r} must map parameter names to value lists")
    grid: dict[str, tuple[Any, ...]] = {}
    for name, values in doc.items():
        check_name(str(name))
        vals = values if isinstance(values, list) else [values]
        vals = [_coerce_yaml(v) for v in vals]
        if name == CONTROL:
            vals = ["off" if v is False else v for v in vals]
        grid[str(name)] = _check_values(str(name), vals)
    return grid


def _coerce_yaml(v: Any) -> Any:
    if v is False or v is True:  # YAML 1.1 reads off/on as bools; control = off is meant
        return v
    return _parse_value(v) if isinstance(v, str) else v


def expand_grid(grid: dict[str, tuple[Any, ...]]) -> list[dict[str, Any]]:
    """Cartesian product of the grid, the first name varying slowest."""
    names = list(grid)
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*grid.values())]


def effective_params(base: dict[str, Any], point: dict[str, Any]) -> dict[str, Any]:
    """The flat parameters of a run: ``base`` with the point's values on top (an integer
    given for a double of ``base`` becomes a float); ``control`` is an alias of
    ``controller.law`` (default: the base's law, else paper); ``seed`` S sets
    ``disturbance.seed`` = S and ``sim.noise_seed`` = S + 1 (:data:`SEED`)."""
    params = dict(base)
    if SEED in point:
        from dcv_control.apps.sim_cli import noise_seed_of

        seed = int(point[SEED])
        params |= {"disturbance.seed": seed, "sim.noise_seed": noise_seed_of(seed)}
    for k, v in point.items():
        if k == SEED:
            continue
        if isinstance(params.get(k), float) and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        params["controller.law" if k == CONTROL else k] = v
    params.setdefault("controller.law", "paper")
    params.pop(CONTROL, None)
    return params


def run_id(
    base: dict[str, Any],
    point: dict[str, Any],
    duration: float | None,
    extra: Extra | None = None,
) -> str:
    """SHA-256 (hex, 16 chars) of the run's effective parameters, duration and ``extra``
    function (by name): the same run has the same id whichever names the grid varies."""
    doc: dict[str, Any] = {"params": effective_params(base, point), "duration": duration}
    if extra is not None:
        doc["extra"] = f"{extra.__module__}.{extra.__qualname__}"
    text = json.dumps(doc, sort_keys=True, default=repr, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
