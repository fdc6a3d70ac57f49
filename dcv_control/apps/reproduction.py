"""Reproduction study of Wang & Krstic, Section 6: runs, metrics, fits and model figures.

The study behind ``docs/reproduction.md`` (driven by ``tools/reproduce.py``; the markdown
is :mod:`dcv_control.apps.reproduction_report`, the figures
:mod:`dcv_control.apps.reproduction_figures`). Every run is a :class:`Case` of the params
file's scenario; the distinct cases run as explicit points of the sweep engine
(:func:`dcv_control.apps.sweep.run_sweep`, Dask, resumable), whose tasks keep the
decimated series of each run (:func:`trace_columns`).

Studies
-------
1. Matrix: payload sign (paper, passive) x disturbance (off, per_mass, literal) x control
   (off, paper), seed 1, A_D = 400.
2. A_D sweep (400, 800, 1200, 1600), per_mass, both signs, open and closed loop.
3. Seeds 1..20 (per_mass, A_D = 400, both signs): distribution of b_L(T).
4. Fits (labelled as such, not the paper's model): b_L(T) is affine in A_D, so the A_D
   that gives the paper's open-loop b_L(20 s) = -4.11 m is solved from two open-loop runs
   (FIT 1); the energy is quadratic in A_D, so the A_D that puts the energy crossing at
   the paper's 5.5 s is solved from runs at A_D = 0, 400, 800 (FIT 2). Both are simulated.

Every number of the report is computed here or in the report module: the model figures
(open-loop mode rates, disturbance amplitudes, gain bounds, target decay rate, ...) are
:class:`ModelFacts`; the paper's own numbers are :data:`PAPER` (and ``PAPER_GAINS``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.model import PAPER_GAINS, PAYLOAD_TOLERANCE_M

if TYPE_CHECKING:
    from dcv_control.apps.runner import RunResult
    from dcv_control.core.config import Scenario

__all__ = [
    "BASE_A_D",
    "CONTROLS",
    "DISTURBANCES",
    "PAPER",
    "SIGNS",
    "Case",
    "EnergyFit",
    "ModelFacts",
    "PairMetrics",
    "PaperClaims",
    "Plan",
    "ReproductionError",
    "SignedFit",
    "Stats",
    "Study",
    "Trace",
    "affine_residual",
    "compute_study",
    "crossing_amplitude",
    "decimation_indices",
    "eval_quadratic",
    "fit_amplitude",
    "fmt",
    "fmt_rate",
    "fmt_short",
    "fmt_t",
    "markdown_table",
    "model_facts",
    "pair_metrics",
    "quadratic_in_amplitude",
    "run_cases",
    "stats",
    "tail_max_abs",
    "tail_mean_ratio",
    "time_below",
    "trace_columns",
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
        loop = "open" if self.control == "off" else f"closed ({self.control})"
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


def decimation_indices(n: int, every: int = DECIMATE) -> NDArray[np.intp]:
    """Every ``every``-th of ``n`` sample indices, the last one always included."""
    idx = np.arange(0, n, every)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def tail_max_abs(t: FloatArray, x: FloatArray) -> float:
    """max |x| over the last min(U_TAIL_S, U_TAIL_FRACTION t_end) seconds."""
    tail = t >= t[-1] - min(U_TAIL_S, U_TAIL_FRACTION * t[-1])
    return float(np.max(np.abs(x[tail])))


def trace_columns(result: RunResult) -> dict[str, Any]:
    """The sweep ``extra`` of the study: decimated series, force tail, non-finite count."""
    idx = decimation_indices(result.t.size)
    return {
        "force_tail_max_abs_N": tail_max_abs(result.t, result.force),
        "nonfinite_forces": int(result.counts.get("nonfinite_forces", 0)),
        "t": result.t[idx].copy(),
        "b_L": result.b_L[idx].copy(),
        "energy": result.cable_energy[idx].copy(),
        "force": result.force[idx].copy(),
    }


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
        from dcv_control.apps.sweep import effective_params
        from dcv_control.core.config import scenario_from_params

        return scenario_from_params(effective_params(self.base_params(), case.point()))


def run_cases(plan: Plan, cases: Iterable[Case]) -> dict[Case, Trace]:
    """Run the distinct ``cases`` (closed loops first) through the sweep engine.

    Cases with a row in ``plan.runs_dir`` are read back, not rerun.
    """
    from dcv_control.apps.sweep import SweepSpec, read_series, run_sweep

    todo = sorted(set(cases), key=lambda c: (c.control == "off", c))
    dt = {} if plan.dt is None else {"sim.dt": float(plan.dt)}
    spec = SweepSpec(
        grid={},
        params=plan.params,
        duration=plan.duration,
        points=tuple(c.point() | dt for c in todo),
        extra=trace_columns,
    )
    result = run_sweep(spec, plan.runs_dir, scheduler=plan.scheduler, workers=plan.workers,
                       progress=plan.progress)  # fmt: skip
    return {
        c: trace_from_row(c, row, read_series(plan.runs_dir, row))
        for c, row in zip(todo, result.rows, strict=True)
    }


# ---------------------------------------------------------------------------- cases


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


# -------------------------------------------------------------------------- metrics


def time_below(t: FloatArray, e_closed: FloatArray, e_open: FloatArray) -> float | None:
    """Earliest t* such that E_closed(s) < E_open(s) for every sample s >= t*.

    None if the closed-loop energy is not below the open-loop energy at the last sample.
    """
    below = np.asarray(e_closed) < np.asarray(e_open)
    if below.size == 0 or not below[-1]:
        return None
    not_below = np.flatnonzero(~below)
    if not_below.size == 0:
        return float(t[0])
    return float(t[not_below[-1] + 1])


def tail_mean_ratio(
    t: FloatArray, e_closed: FloatArray, e_open: FloatArray, window: float
) -> float:
    """mean(E_closed) / mean(E_open) over the last ``window`` seconds."""
    m = np.asarray(t) >= t[-1] - window
    return float(np.mean(e_closed[m]) / np.mean(e_open[m]))


def fit_amplitude(b_zero: float, b_base: float, target: float, base: float = BASE_A_D) -> float:
    """A_D with b_L(T; A_D) = target, from the affine map through (0, b_zero), (base, b_base).

    The result may be negative: a negative amplitude is the same as a phase shift of pi.

    Raises
    ------
    ZeroDivisionError
        If b_L(T) does not depend on A_D.
    """
    slope = (b_base - b_zero) / base
    if slope == 0.0:
        raise ZeroDivisionError("b_L(T) does not depend on A_D")
    return (target - b_zero) / slope


def affine_residual(x: Sequence[float], y: Sequence[float]) -> float:
    """Largest |residual| / max|y| of the least-squares line through (x, y)."""
    xa, ya = np.asarray(x, float), np.asarray(y, float)
    coef = np.polyfit(xa, ya, 1)
    return float(np.max(np.abs(np.polyval(coef, xa) - ya)) / max(np.max(np.abs(ya)), 1e-300))


def quadratic_in_amplitude(e0: FloatArray, e1: FloatArray, e2: FloatArray) -> FloatArray:
    """Coefficients (3, n) of E(k) = c0 + c1 k + c2 k^2 from E at k = 0, 1, 2 (k = A_D/400).

    Exact for a linear system: the energy is a quadratic form of a state affine in k.
    """
    c0 = np.asarray(e0, float)
    c2 = 0.5 * (np.asarray(e2, float) - 2.0 * np.asarray(e1, float) + c0)
    c1 = np.asarray(e1, float) - c0 - c2
    return np.vstack([c0, c1, c2])


def eval_quadratic(coef: FloatArray, k: float) -> FloatArray:
    """E(k) from :func:`quadratic_in_amplitude` coefficients."""
    out: FloatArray = coef[0] + k * coef[1] + k * k * coef[2]
    return out


def crossing_amplitude(
    t: FloatArray,
    coef_closed: FloatArray,
    coef_open: FloatArray,
    target: float,
    k_grid: FloatArray,
) -> float | None:
    """Smallest k on ``k_grid`` (refined by bisection) at which t*(k) >= ``target``.

    t*(k) is :func:`time_below` of the interpolated closed- and open-loop energies; a k with
    no crossing at all (closed loop never below) counts as t* = infinity.
    """

    def late(k: float) -> bool:
        tb = time_below(t, eval_quadratic(coef_closed, k), eval_quadratic(coef_open, k))
        return tb is None or tb >= target

    prev = None
    for k in k_grid:
        if late(float(k)):
            if prev is None:
                return float(k)
            lo, hi = prev, float(k)
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if late(mid) else (mid, hi)
            return hi
        prev = float(k)
    return None


@dataclass(frozen=True)
class Stats:
    """Summary of a sample; ``within_tol`` is the fraction with |x| <= the tolerance."""

    n: int
    mean: float
    std: float
    minimum: float
    median: float
    maximum: float
    within_tol: float


def stats(values: Sequence[float], tolerance: float = PAYLOAD_TOLERANCE_M) -> Stats:
    """Mean, sample std, min, median, max and fraction within ``tolerance``."""
    v = np.asarray(values, float)
    return Stats(
        n=int(v.size),
        mean=float(v.mean()),
        std=float(v.std(ddof=1)) if v.size > 1 else 0.0,
        minimum=float(v.min()),
        median=float(np.median(v)),
        maximum=float(v.max()),
        within_tol=float(np.mean(np.abs(v) <= tolerance)),
    )


@dataclass(frozen=True)
class PairMetrics:
    """Open/closed comparison numbers of one configuration."""

    bL_open: float
    bL_closed: float
    E_open: float
    E_closed: float
    t_below: float | None
    ratio: float
    U_max: float
    U_tail: float
    ok: bool

    @property
    def within(self) -> bool:
        """The closed loop ends within the payload tolerance."""
        return abs(self.bL_closed) <= PAYLOAD_TOLERANCE_M


def pair_metrics(ol: Trace, cl: Trace, window: float) -> PairMetrics:
    """Compare the open-loop run ``ol`` with the closed-loop run ``cl``."""
    return PairMetrics(
        bL_open=ol.bL_end,
        bL_closed=cl.bL_end,
        E_open=ol.E_end,
        E_closed=cl.E_end,
        t_below=time_below(cl.t, cl.energy, ol.energy),
        ratio=tail_mean_ratio(cl.t, cl.energy, ol.energy, window),
        U_max=cl.U_max,
        U_tail=cl.U_tail_max,
        ok=(cl.status == 0 and ol.status == 0 and cl.nonfinite_forces == 0),
    )


# ----------------------------------------------------------------------- formatting


def fmt(x: float | int | str | None, digits: int = 4) -> str:
    """Compact number: ``digits`` significant figures, '-' for None, 'non-finite' for nan/inf."""
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    xf = float(x)
    if not math.isfinite(xf):
        return "non-finite"
    if xf == 0.0:
        return "0"
    s = f"{xf:.{digits}g}" if 1e-3 <= abs(xf) < 1e4 else f"{xf:.{max(digits - 1, 1)}e}"
    return _short_exponent(s)


def _short_exponent(s: str) -> str:
    """``2.9e+06`` -> ``2.9e6``."""
    if "e" not in s:
        return s
    mant, exp = s.split("e")
    return f"{mant}e{int(exp)}"


def fmt_t(x: float | None) -> str:
    """A crossing time t*: 'never' when the closed loop does not end below the open loop."""
    return "never" if x is None else fmt(x)


def fmt_short(x: Any) -> str:
    """Shortest form with at most three significant figures (scalar or 1 x 1 array):
    ``-2.9e6``, ``8.57e5``, ``0.05``, ``1e-5``, ``0``."""
    return _short_exponent(f"{float(np.asarray(x).reshape(-1)[0]):.3g}")


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub markdown table; cells are formatted with :func:`fmt`."""
    if any(len(r) != len(headers) for r in rows):
        raise ValueError("every row must have one cell per header")
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for r in rows:
        cells = [fmt(c) if not isinstance(c, str) else c for c in r]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def fmt_rate(rate: float) -> str:
    """A rate with its sign and unit, e.g. ``+0.00721 1/s``."""
    return f"{'+' if rate > 0 else ''}{fmt(rate, 3)} 1/s"


# ---------------------------------------------------------------------- model facts


@dataclass(frozen=True)
class ModelFacts:
    """The model's numbers the report quotes (computed, none typed).

    Attributes
    ----------
    scenario : the params file's scenario (paper sign, disturbance as in the file).
    mode_rate : payload sign -> Re s of the slowest open-loop mode (1/s;
        :func:`dcv_plant_sim.core.modes.mode_table`).
    f1_bounds : the open interval of F1 valid for both signs.
    ahat1_paper : Ahat1 with the paper's gains, paper sign (1/s).
    kernel_exponent : int_0^1 J2(y, y) dy of the paper's gains (paper sign): Kbar2 grows
        like e^kernel_exponent.
    pde_rate : the target system's decay-rate bound (1/s), whatever the gains.
    crane_kinetic, payload_kinetic : M0 X(0)^2 / 2, M_L Y(0)^2 / 2 (J).
    wave_speed : c = sqrt(T0 / rho) (m/s).
    pq : |p q|, the product of the end reflections.
    """

    scenario: Scenario
    mode_rate: dict[str, float]
    f1_bounds: tuple[float, float]
    ahat1_paper: float
    kernel_exponent: float
    pde_rate: float
    crane_kinetic: float
    payload_kinetic: float
    wave_speed: float
    pq: float

    def amplitudes(self, A_D: float | None = None) -> Any:
        """Disturbance amplitudes at P0 (``disturbances.DisturbanceAmplitudes``)."""
        from dcv_plant_sim.core.disturbances import amplitudes

        dist = self.scenario.disturbance
        dist = dist if A_D is None else replace(dist, A_D=float(A_D))
        return amplitudes(dist, self.scenario.physical)

    def phase_rate(self, t: float) -> float:
        """d(phase of the drag)/dP = 4 pi S_t t / R_D at time t (rad per m/s)."""
        return 4.0 * math.pi * self.scenario.disturbance.S_t * t / self.scenario.physical.R_D


def _signed(scenario: Scenario, sign: str) -> Scenario:
    return replace(scenario, payload_sign=sign)  # type: ignore[arg-type]


def _f1_bounds(scenario: Scenario) -> tuple[float, float]:
    from dcv_control.core.model import scalar_gain_bounds

    lo, hi = -math.inf, math.inf
    for sign in SIGNS:
        relation, bound = scalar_gain_bounds(_signed(scenario, sign).system)["F1"]
        lo, hi = (max(lo, bound), hi) if relation == ">" else (lo, min(hi, bound))
    return float(lo), float(hi)


def _kernel_exponent(scenario: Scenario) -> float:
    from dcv_control.core.controller_kernels import solve_controller_kernels

    kern = solve_controller_kernels(scenario.system, PAPER_GAINS, scenario.grid.N)
    return float(np.trapezoid(np.diag(kern.J2), dx=1.0 / scenario.grid.N))


def model_facts(scenario: Scenario) -> ModelFacts:
    """The :class:`ModelFacts` of ``scenario`` (paper sign)."""
    from dcv_control.core.controller import pde_target_rate
    from dcv_control.core.model import design_matrices
    from dcv_plant_sim.core.modes import mode_table
    from dcv_plant_sim.core.plant import paper_initial_state

    phys, system = scenario.physical, scenario.system
    x0 = paper_initial_state(scenario)
    return ModelFacts(
        scenario=scenario,
        mode_rate={s: float(mode_table(phys, s, s).refined[0].real) for s in SIGNS},  # type: ignore[arg-type]
        f1_bounds=_f1_bounds(scenario),
        ahat1_paper=float(design_matrices(system, PAPER_GAINS).Ahat1[0, 0]),
        kernel_exponent=_kernel_exponent(scenario),
        pde_rate=pde_target_rate(system),
        crane_kinetic=0.5 * phys.M0 * x0.X**2,
        payload_kinetic=0.5 * phys.ML * x0.Y**2,
        wave_speed=scenario.constants.wave_speed,
        pq=abs(system.p * system.q),
    )


def paper_gain_check(plan: Plan) -> list[tuple[str, str]]:
    """Try the paper's gain set for each sign; the error each raises."""
    from dcv_control.core.controller import Controller

    out = []
    for sign in SIGNS:
        sc = plan.scenario(Case(sign=sign, disturbance="off"))
        try:
            Controller(sc.system, sc.grid, PAPER_GAINS)
            msg = "accepted"
        except Exception as exc:
            text = " ".join(str(exc).split())
            msg = f"{type(exc).__name__}: {text[:220]}{'...' if len(text) > 220 else ''}"
        out.append((sign, msg.replace("|", "/")))
    return out


# ----------------------------------------------------------------------------- fits


@dataclass(frozen=True)
class SignedFit:
    """FIT 1 for one sign and seed: the signed A_D that gives the paper's open-loop b_L."""

    A_D: float
    b0: float
    b400: float


@dataclass
class EnergyFit:
    """FIT 2: E(t; k) quadratic in k = A_D / 400 (paper sign, seed 1).

    ``A_D`` is None when no amplitude in the scan moves t* to the paper's value.
    """

    t: FloatArray
    coef: dict[str, FloatArray]
    quad_check: dict[str, float]
    k: float | None

    @property
    def A_D(self) -> float | None:
        """The fitted amplitude."""
        return None if self.k is None else self.k * BASE_A_D

    def t_star(self, k: float) -> float | None:
        """t*(k) from the quadratics."""
        return time_below(
            self.t, eval_quadratic(self.coef["paper"], k), eval_quadratic(self.coef["off"], k)
        )


def signed_fit(runs: dict[Case, Trace], sign: str, seed: int) -> SignedFit:
    """FIT 1 from the open-loop runs at A_D = 0 and 400."""
    b0 = runs[Case(sign=sign, control="off", A_D=0.0, seed=seed)].bL_end
    b4 = runs[Case(sign=sign, control="off", seed=seed)].bL_end
    return SignedFit(fit_amplitude(b0, b4, PAPER.bL_open), b0, b4)


def energy_fit(plan: Plan, runs: dict[Case, Trace]) -> EnergyFit:
    """FIT 2 from the runs at A_D = 0, 400, 800 (checked at 1200 if swept)."""

    def energy(ctl: str, a: float) -> FloatArray:
        return runs[Case(control=ctl, A_D=a)].energy

    coef = {
        ctl: quadratic_in_amplitude(
            energy(ctl, 0.0), energy(ctl, BASE_A_D), energy(ctl, 2 * BASE_A_D)
        )
        for ctl in CONTROLS
    }
    check = {}
    if 3.0 * BASE_A_D in plan.sweep:
        for ctl in CONTROLS:
            e3 = energy(ctl, 3.0 * BASE_A_D)
            check[ctl] = float(np.max(np.abs(eval_quadratic(coef[ctl], 3.0) - e3) / e3))
    t = runs[Case(control="off", A_D=0.0)].t
    k = crossing_amplitude(t, coef["paper"], coef["off"], PAPER.t_below, np.geomspace(*K_SCAN))
    if k is not None:
        k *= 1.0 + K_STEP_OFF  # step off the bisection edge, where t* can jump
    return EnergyFit(t=t, coef=coef, quad_check=check, k=k)


# ---------------------------------------------------------------------------- study


SeedGroup = tuple[str, list[float], list[float]]


@dataclass
class Study:
    """Everything the report shows (runs, metrics, fits, model facts, figure names)."""

    plan: Plan
    runs: dict[Case, Trace]
    facts: ModelFacts
    fit: SignedFit
    fit_passive: SignedFit
    seed_fit: list[float]
    efit: EnergyFit
    paper_gains: list[tuple[str, str]]
    figs: dict[str, str] = field(default_factory=dict)

    def pair(self, case: Case) -> PairMetrics:
        """Open (``control = off``) vs closed loop (``case``'s law) at ``case``'s settings."""
        ol = self.runs[replace(case, control="off")]
        return pair_metrics(ol, self.runs[case], self.plan.tail_window)

    def matrix(self, sign: str, disturbance: str) -> PairMetrics:
        """Study 1 at (sign, disturbance)."""
        return self.pair(Case(sign=sign, disturbance=disturbance))

    def fit_case(self, control: str, seed: int = 1, a_fit: float | None = None) -> Case:
        """The FIT 1 run (or the run at ``a_fit``), paper sign."""
        return fitted_case(self.fit.A_D if a_fit is None else a_fit, control=control, seed=seed)

    @property
    def fit_metrics(self) -> PairMetrics:
        """FIT 1, seed 1."""
        return self.pair(self.fit_case("paper", self.plan.seeds[0]))

    @property
    def efit_metrics(self) -> PairMetrics | None:
        """FIT 2 (None without a fit)."""
        a = self.efit.A_D
        return None if a is None else self.pair(self.fit_case("paper", a_fit=a))

    def seed_values(self, **kw: Any) -> tuple[list[float], list[float]]:
        """b_L(T) over the seeds, open and closed loop."""
        ol = [self.runs[Case(control="off", seed=k, **kw)].bL_end for k in self.plan.seeds]
        cl = [self.runs[Case(control="paper", seed=k, **kw)].bL_end for k in self.plan.seeds]
        return ol, cl

    def seed_groups(self) -> list[SeedGroup]:
        """Study 3 per sign at A_D = 400."""
        return [
            (f"{s} sign, A_D = {BASE_A_D:g}", *self.seed_values(sign=s, disturbance="per_mass"))
            for s in SIGNS
        ]

    def fit_seed_values(self) -> tuple[list[float], list[float]]:
        """b_L(T) over the seeds at the seed-1 FIT 1 amplitude, open and closed loop."""
        ol = [self.runs[self.fit_case("off", k)].bL_end for k in self.plan.seeds]
        cl = [self.runs[self.fit_case("paper", k)].bL_end for k in self.plan.seeds]
        return ol, cl

    def sweep_ratio(self, sign: str, a: float) -> PairMetrics:
        """Study 2 at (sign, A_D)."""
        return self.pair(Case(sign=sign, A_D=a))

    def affine(self, sign: str, control: str) -> float:
        """Deviation of b_L(T) from a line in A_D."""
        bl = [self.runs[Case(sign=sign, control=control, A_D=a)].bL_end for a in self.plan.sweep]
        return affine_residual(self.plan.sweep, bl)

    def fail_text(self) -> dict[str, str]:
        """Per sign: no threshold, the closed/open energy ratio at each swept A_D."""
        return {
            s: "none (E ratio "
            + ", ".join(f"{a:g}: {self.sweep_ratio(s, a).ratio:.4f}" for a in self.plan.sweep)
            + ")"
            for s in SIGNS
        }

    def initial_energies(self) -> set[float]:
        """The distinct E(0) of the runs (J)."""
        return {float(tr.energy[0]) for tr in self.runs.values()}

    @property
    def cpu_s(self) -> float:
        """CPU seconds summed over the runs."""
        return sum(tr.cpu_s for tr in self.runs.values())


def stage2_cases(plan: Plan, fit: SignedFit, efit: EnergyFit) -> list[Case]:
    """The runs at the fitted amplitudes: FIT 1 over the seeds, FIT 2 at seed 1."""
    cases = [fitted_case(fit.A_D, control=c, seed=k) for c in CONTROLS for k in plan.seeds]
    if efit.A_D is not None:
        cases += [fitted_case(efit.A_D, control=c) for c in CONTROLS]
    return cases


@contextmanager
def _local_scheduler(plan: Plan) -> Iterator[Plan]:
    """``plan`` with the address of a LocalCluster of its workers (one for both stages)."""
    if plan.scheduler is not None:
        yield plan
        return
    from dask.distributed import LocalCluster

    cluster = LocalCluster(  # type: ignore[no-untyped-call]
        n_workers=plan.workers, threads_per_worker=1, processes=True, dashboard_address=None
    )
    with cluster:
        yield replace(plan, scheduler=cluster.scheduler_address)


def compute_study(
    plan: Plan, run: Callable[[Plan, list[Case]], dict[Case, Trace]] = run_cases
) -> Study:
    """Run both stages (stage 2 at the amplitudes fitted from stage 1); figures not drawn."""
    if run is run_cases and plan.scheduler is None:
        with _local_scheduler(plan) as on_cluster:
            return replace(compute_study(on_cluster, run), plan=plan)
    stage1 = matrix_cases(plan) + sweep_cases(plan) + seed_cases(plan)
    runs = run(plan, stage1)
    fit = signed_fit(runs, "paper", plan.seeds[0])
    efit = energy_fit(plan, runs)
    runs = run(plan, stage1 + stage2_cases(plan, fit, efit))
    return Study(
        plan=plan,
        runs=runs,
        facts=model_facts(plan.scenario(Case())),
        fit=fit,
        fit_passive=signed_fit(runs, "passive", plan.seeds[0]),
        seed_fit=[signed_fit(runs, "paper", k).A_D for k in plan.seeds],
        efit=efit,
        paper_gains=paper_gain_check(plan),
    )
