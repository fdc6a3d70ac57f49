"""The runs of the reproduction study (:mod:`dcv_control.apps.reproduction`): the
study's settings and the paper's claims, a run (:class:`Case`), its decimated series
(:class:`Trace`), what to run (:class:`Plan`) and the case lists of studies 1-3."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.laws import law_class

if TYPE_CHECKING:
    from dcv_control.core.config import Scenario


__all__ = [
    "BASE_A_D",
    "BASE_PHASE",
    "CONTROLS",
    "DECIMATE",
    "DISTURBANCES",
    "E_TAIL_FRACTION",
    "E_TAIL_S",
    "K_BELOW",
    "K_SCAN",
    "K_STEP_OFF",
    "PAPER",
    "SIGNS",
    "U_TAIL_FRACTION",
    "U_TAIL_S",
    "Case",
    "PaperClaims",
    "Plan",
    "ReproductionError",
    "Trace",
    "fitted_case",
    "matrix_cases",
    "seed_cases",
    "sweep_cases",
    "trace_from_row",
]

FloatArray = NDArray[np.float64]

SIGNS: tuple[str, ...] = ("paper", "passive")
DISTURBANCES: tuple[str, ...] = ("off", "per_mass", "literal")
CONTROLS: tuple[str, ...] = ("off", "paper")
BASE_A_D = 400.0
BASE_PHASE = math.pi
#: Keep every DECIMATE-th sample of a run's series (and the last one).
DECIMATE = 5
#: The force's tail: max |U| over the last min(U_TAIL_S, U_TAIL_FRACTION T) seconds.
U_TAIL_S = 2.0
U_TAIL_FRACTION = 0.25
#: The energy ratio's tail: the last min(E_TAIL_S, E_TAIL_FRACTION T) seconds.
E_TAIL_S = 5.0
E_TAIL_FRACTION = 0.25
#: FIT 2 scans k = A_D / 400 on geomspace(*K_SCAN), then steps off the bisection edge
#: by a factor 1 + K_STEP_OFF; "just below" the fit is k / K_BELOW.
K_SCAN: tuple[float, float, int] = (1e-5, 1.0, 121)
K_STEP_OFF = 1e-3
K_BELOW = 1.002


class ReproductionError(ValueError):
    """A run of the study did not produce its row (it raised in the sweep)."""


@dataclass(frozen=True)
class PaperClaims:
    """The paper's Section 6 numbers (the only numbers of the study typed by hand).

    Attributes
    ----------
    bL_closed, bL_open : b_L(horizon) closed / open loop (m).
    t_below : time from which the closed-loop energy is below the open loop (s).
    A_D_fail : amplitude at which suppression fails.
    horizon : simulated time of the claims (s).
    dt, dx : the paper's finite-difference steps (s, m).
    """

    bL_closed: float = -0.77
    bL_open: float = -4.11
    t_below: float = 5.5
    A_D_fail: float = 1200.0
    horizon: float = 20.0
    dt: float = 1.0e-3
    dx: float = 0.1


PAPER = PaperClaims()


# ----------------------------------------------------------------------------- runs


@dataclass(frozen=True, order=True)
class Case:
    """One simulation: payload sign, disturbance convention, control law, amplitude, seed."""

    sign: str = "paper"
    disturbance: str = "per_mass"  # off | per_mass | literal
    control: str = "paper"  # a registered law name; off is the open loop
    A_D: float = BASE_A_D
    seed: int = 1
    phase: float = BASE_PHASE

    def label(self) -> str:
        """Short human-readable label."""
        loop = f"closed ({self.control})" if law_class(self.control).needs_estimate else "open"
        return (
            f"{self.sign}/{self.disturbance}/{loop}/A_D={self.A_D:g}/seed={self.seed}"
            f"/phase={self.phase:.3g}"
        )

    def point(self) -> dict[str, Any]:
        """The case as a sweep point (flat parameter names, ``control`` = the law)."""
        enabled = self.disturbance != "off"
        point: dict[str, Any] = {
            "model.payload_sign": self.sign,
            "disturbance.enabled": enabled,
            "disturbance.A_D": float(self.A_D),
            "disturbance.seed": int(self.seed),
            "disturbance.phase": float(self.phase),
            "control": self.control,
        }
        if enabled:
            point["disturbance.scale"] = self.disturbance
        return point


@dataclass
class Trace:
    """Decimated time series and end values of one run."""

    case: Case
    t: FloatArray
    b_L: FloatArray
    energy: FloatArray
    force: FloatArray
    bL_end: float
    E_end: float
    U_max: float
    U_tail_max: float
    status: int
    nonfinite_forces: int
    cpu_s: float


def trace_from_row(case: Case, row: dict[str, Any], series: dict[str, Any]) -> Trace:
    """The :class:`Trace` of a sweep row and its series."""
    if row.get("status") == "error" or not series:
        raise ReproductionError(f"run {case.label()} gave no result: {row.get('error')}")
    return Trace(
        case=case,
        t=series["t"],
        b_L=series["b_L"],
        energy=series["energy"],
        force=series["force"],
        bL_end=float(row["payload_displacement_final_m"]),
        E_end=float(row["cable_energy_final_J"]),
        U_max=float(row["force_max_abs_N"]),
        U_tail_max=float(row["force_tail_max_abs_N"]),
        status=int(row["exit_status"]),
        nonfinite_forces=int(row["nonfinite_forces"]),
        cpu_s=float(row.get("cpu_s", 0.0)),
    )


@dataclass
class Plan:
    """What to run (full study or quick smoke run) and where the runs are kept.

    Attributes
    ----------
    quick : short runs on a coarse grid (not the study).
    duration : run length T (s).
    dt : time step (s); None: the params file's ``sim.dt`` (paper grid, N = 2028).
    seeds, sweep : disturbance seeds and the A_D sweep.
    runs_dir : the sweep directory (rows and series; a second call resumes).
    params : params YAML files (empty: the installed ``dcv_paper.yaml``).
    workers : Dask worker processes of the LocalCluster (when ``scheduler`` is None).
    scheduler : address of a running Dask scheduler; None: :func:`compute_study` starts
        one LocalCluster for both stages.
    progress : show the sweep's progress bar.
    """

    quick: bool
    duration: float
    dt: float | None
    seeds: list[int]
    sweep: list[float]
    runs_dir: Path
    params: tuple[str, ...] = ()
    workers: int = 2
    scheduler: str | None = None
    progress: bool = False

    @classmethod
    def standard(cls, quick: bool, runs_dir: Path, **kw: Any) -> Plan:
        """The study (T = 20 s, paper grid, 20 seeds) or its --quick smoke run."""
        if quick:
            return cls(True, 4.0, 0.01, [1, 2, 3], [400.0, 1200.0], runs_dir, **kw)
        return cls(False, 20.0, None, list(range(1, 21)), [400.0, 800.0, 1200.0, 1600.0],
                   runs_dir, **kw)  # fmt: skip

    @property
    def tail_window(self) -> float:
        """The window of the energy ratio (s)."""
        return min(E_TAIL_S, E_TAIL_FRACTION * self.duration)

    @property
    def force_tail(self) -> float:
        """The window of the force tail (s)."""
        return min(U_TAIL_S, U_TAIL_FRACTION * self.duration)

    def base_params(self) -> dict[str, Any]:
        """The flat parameters every case starts from (``sim.dt`` replaced if given)."""
        from dcv_control.core.config import load_params_files

        base = load_params_files(list(self.params) or None)
        return base if self.dt is None else base | {"sim.dt": float(self.dt)}

    def scenario(self, case: Case) -> Scenario:
        """The validated scenario of ``case``."""
        from dcv_control.apps.sweep_grid import effective_params
        from dcv_control.core.config import scenario_from_params

        return scenario_from_params(effective_params(self.base_params(), case.point()))


def matrix_cases(plan: Plan) -> list[Case]:
    """Study 1."""
    return [Case(sign=s, disturbance=d, control=c) for s in SIGNS for d in DISTURBANCES
            for c in CONTROLS]  # fmt: skip


def sweep_cases(plan: Plan) -> list[Case]:
    """Study 2."""
    return [
        Case(sign=s, disturbance="per_mass", control=c, A_D=a)
        for s in SIGNS
        for c in CONTROLS
        for a in plan.sweep
    ]


def seed_cases(plan: Plan) -> list[Case]:
    """Study 3, the A_D = 0 open-loop runs of the fits, the A_D = 0, 800 runs of FIT 2."""
    cases = [
        Case(sign=s, disturbance="per_mass", control=c, seed=k)
        for s in SIGNS
        for c in CONTROLS
        for k in plan.seeds
    ]
    cases += [Case(sign=s, control="off", seed=plan.seeds[0], A_D=0.0) for s in SIGNS]
    cases += [Case(sign="paper", control="off", seed=k, A_D=0.0) for k in plan.seeds]
    cases += [Case(control=c, A_D=a) for c in CONTROLS for a in (0.0, 2.0 * BASE_A_D)]
    return cases


def fitted_case(a_fit: float, **kw: Any) -> Case:
    """Case at a fitted signed amplitude (negative -> |A_D| with phase + pi)."""
    phase = BASE_PHASE if a_fit >= 0.0 else BASE_PHASE + math.pi
    return Case(disturbance="per_mass", A_D=abs(a_fit), phase=phase, **kw)
