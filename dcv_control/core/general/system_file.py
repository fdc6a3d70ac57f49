"""A file format for a general sandwiched system (``params/systems/*.yaml``).

One YAML mapping with three sections (``docs/general_systems.md`` has an example)::

    system:    # the plant, eq:plant1-eq:plant7 (GeneralSystem's fields)
      name: example-n2-m3
      A0: [[0.0, 1.0], [-2.0, -3.0]]     # (n, n)
      E0: [0.3, -0.2]                    # (n, 1), flat or nested
      B0: [0.0, 1.0]                     # (n, 1)
      C0: [1.0, 1.0]                     # (1, n)
      A1: [[...], [...], [...]]          # (m, m)
      B1: [...]                          # (m, 1)
      C1: [...]                          # (1, m)
      p: 0.5
      q: -0.8
      q1: 1.0
      q2: 1.0
      c1: 0.1
      c2: 0.05
      tau: 0.2                           # s
      length: 1.0                        # m, the physical domain of x in [0, 1]
    gains:     # either the four gains ...
      L0: [...]                          # (n, 1)
      L1: [...]                          # (m, 1)
      F0: [...]                          # (1, n)
      F1: [...]                          # (1, m)
    # ... or poles (real, negative; n for X, m for Y), placed by core.general.gains:
    #   observer_poles: {X: [-1.0, -1.3], Y: [-1.0, -1.3, -1.6]}
    #   controller_poles: {X: [-0.8, -1.1], Y: [-0.8, -1.1, -1.4]}
    initial:   # initial data (optional; zero by default)
      X: [...]                           # (n,)
      Y: [...]                           # (m,)
      z: {sin: [a1, a2, ...], cos: [b0, b1, ...]}   # z(x) = sum a_k sin(k pi x) + b_k cos(k pi x)
      w: {sin: [...], cos: [...]}
    run:       # optional: what dcv-sim --system reports
      energy_density: 8.02               # the PDE energy is energy_density L/4 int (z^2 + w^2)

Loading validates everything: the shapes (:class:`SystemShapeError` naming the matrix),
Assumptions 1-4 (:class:`dcv_control.core.model.AssumptionError` naming the condition), the
gains (:class:`dcv_control.core.model.GainError`), and unknown or missing keys
(:class:`SystemFileError`, naming the key). Nothing here imports ROS.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from dcv_control.core.general.controller import VectorEstimate
from dcv_control.core.general.gains import place_gains
from dcv_control.core.general.system import (
    AssumptionReport,
    FloatArray,
    GeneralSystem,
    check_system,
)
from dcv_control.core.model import Gains, ModelError, design_matrices

__all__ = ["SystemFile", "SystemFileError", "load_system_file", "parse_system"]

_SYSTEM_KEYS = (
    "name", "A0", "E0", "B0", "C0", "A1", "B1", "C1",
    "p", "q", "q1", "q2", "c1", "c2", "tau", "length",
)  # fmt: skip
_REQUIRED = tuple(k for k in _SYSTEM_KEYS if k not in ("name", "length"))


class SystemFileError(ModelError):
    """A system file is malformed: an unknown or missing key, or a bad value."""


@dataclass(frozen=True)
class InitialData:
    """Initial data: X (n,), Y (m,) and the sine/cosine coefficients of z, w."""

    X: FloatArray
    Y: FloatArray
    z: dict[str, list[float]] = field(default_factory=dict)
    w: dict[str, list[float]] = field(default_factory=dict)

    def state(self, N: int) -> VectorEstimate:
        """The initial state on the N-cell grid."""
        x = np.linspace(0.0, 1.0, N + 1)

        def profile(series: dict[str, list[float]]) -> FloatArray:
            out = np.zeros(N + 1)
            for k, a in enumerate(series.get("sin", []), start=1):
                out += a * np.sin(k * np.pi * x)
            for k, b in enumerate(series.get("cos", [])):
                out += b * np.cos(k * np.pi * x)
            return out

        return VectorEstimate(
            X=self.X.copy(), Y=self.Y.copy(), z=profile(self.z), w=profile(self.w)
        )


@dataclass(frozen=True)
class SystemFile:
    """A loaded system file: the system, its gains, its initial data and its assumption
    report (the assumptions hold when it is returned)."""

    system: GeneralSystem
    gains: Gains
    initial: InitialData
    report: AssumptionReport
    path: Path | None = None
    energy_density: float = 1.0


def _section(data: dict[str, Any], name: str, allowed: tuple[str, ...]) -> dict[str, Any]:
    sec = data.get(name, {})
    if not isinstance(sec, dict):
        raise SystemFileError(f"{name} must be a mapping, got {type(sec).__name__}")
    unknown = sorted(set(sec) - set(allowed))
    if unknown:
        raise SystemFileError(f"{name}: unknown key(s) {unknown}; allowed: {list(allowed)}")
    return sec


def _gains(system: GeneralSystem, sec: dict[str, Any]) -> Gains:
    explicit = [k for k in ("L0", "L1", "F0", "F1") if k in sec]
    poles = [k for k in ("observer_poles", "controller_poles") if k in sec]
    if explicit and poles:
        raise SystemFileError("gains: give either L0, L1, F0, F1 or the poles, not both")
    if explicit:
        missing = sorted({"L0", "L1", "F0", "F1"} - set(explicit))
        if missing:
            raise SystemFileError(f"gains: missing {missing}")
        n, m = system.n, system.m
        shapes = {"L0": (n, 1), "L1": (m, 1), "F0": (1, n), "F1": (1, m)}
        vals = {k: np.array(sec[k], dtype=np.float64).reshape(shapes[k]) for k in shapes}
        gains = Gains(**vals)
        design_matrices(system.sandwiched(), gains)
        return gains
    if len(poles) != 2:
        raise SystemFileError("gains: give L0, L1, F0, F1 or both observer_poles, controller_poles")
    obs, ctl = sec["observer_poles"], sec["controller_poles"]
    for label, p in (("observer_poles", obs), ("controller_poles", ctl)):
        if not isinstance(p, dict) or set(p) != {"X", "Y"}:
            raise SystemFileError(f"gains.{label} must be a mapping with keys X and Y")
    return place_gains(system, (obs["X"], obs["Y"]), (ctl["X"], ctl["Y"]))


def parse_system(data: Any, path: Path | None = None) -> SystemFile:
    """A :class:`SystemFile` from the parsed YAML mapping (see the module docstring).

    Raises
    ------
    SystemFileError, SystemShapeError, AssumptionError, GainError
        Naming the key, matrix or condition.
    """
    if not isinstance(data, dict):
        raise SystemFileError("a system file must be a mapping with system, gains, initial")
    unknown = sorted(set(data) - {"system", "gains", "initial", "run"})
    if unknown:
        raise SystemFileError(f"unknown top-level key(s) {unknown}")
    sec = _section(data, "system", _SYSTEM_KEYS)
    missing = [k for k in _REQUIRED if k not in sec]
    if missing:
        raise SystemFileError(f"system: missing key(s) {missing}")
    system = GeneralSystem(**sec)
    report = check_system(system)
    gains = _gains(system, _section(data, "gains", ("L0", "L1", "F0", "F1", "observer_poles",
                                                      "controller_poles")))  # fmt: skip
    ini = _section(data, "initial", ("X", "Y", "z", "w"))
    X = np.array(ini.get("X", np.zeros(system.n)), dtype=np.float64).reshape(-1)
    Y = np.array(ini.get("Y", np.zeros(system.m)), dtype=np.float64).reshape(-1)
    if X.shape != (system.n,) or Y.shape != (system.m,):
        raise SystemFileError(
            f"initial: X has shape {X.shape}, Y {Y.shape}; expected ({system.n},), ({system.m},)"
        )
    series = {}
    for key in ("z", "w"):
        s = ini.get(key, {})
        if not isinstance(s, dict) or set(s) - {"sin", "cos"}:
            raise SystemFileError(f"initial.{key} must be a mapping with keys sin and/or cos")
        series[key] = {k: [float(v) for v in s[k]] for k in s}
    initial = InitialData(X=X, Y=Y, z=series["z"], w=series["w"])
    density = float(_section(data, "run", ("energy_density",)).get("energy_density", 1.0))
    if not (np.isfinite(density) and density > 0.0):
        raise SystemFileError(f"run.energy_density = {density!r} must be positive")
    return SystemFile(
        system=system, gains=gains, initial=initial, report=report, path=path,
        energy_density=density,
    )  # fmt: skip


def load_system_file(path: str | Path) -> SystemFile:
    """Load and validate a system file (see :func:`parse_system`)."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise SystemFileError(f"cannot read system file {p}: {exc}") from exc
    return parse_system(data, p)
