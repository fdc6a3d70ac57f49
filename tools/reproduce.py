#!/usr/bin/env python3
"""Reproduction study of Wang & Krstic, Section 6: writes ``docs/reproduction.md`` and figures.

Run from the repository root::

    .venv/bin/python tools/reproduce.py            # full study (~5-8 min wall on 2 cores)
    .venv/bin/python tools/reproduce.py --quick    # smoke run (< 1 min), written elsewhere

The study uses the offline core only (:func:`dcv_plant_sim.apps.runner.run_scenario`), with the
scenario of ``params/dcv_paper.yaml`` (tuned gains L0 = 0.05, L1 = 0.1, F0 = 8.57e5, F1 = 0,
valid for both payload signs). Every run is a :class:`Case`; identical cases are run once.
The runs are spread over a process pool (``--jobs``, default 2). The report and all its
tables are generated here; nothing in ``docs/reproduction.md`` is typed by hand.

Studies
-------
1. Matrix: payload sign (paper, passive) x disturbance (off, per_mass, literal) x control
   (off, paper), seed 1, A_D = 400.
2. A_D sweep (400, 800, 1200, 1600), per_mass, both signs, open and closed loop.
3. Seeds 1..20 (per_mass, A_D = 400, both signs): distribution of b_L(T).
4. Fit (labelled as such, not the paper's model): the closed loop is linear in the
   disturbance, so b_L(T) is affine in A_D; the A_D (with its sign expressed as a phase
   shift of pi) that gives the paper's open-loop b_L(20 s) = -4.11 m for seed 1 is solved
   from two open-loop runs (A_D = 0 and 400), then verified and run closed loop, and over
   the seeds.
"""

from __future__ import annotations

# ruff: noqa: E402  (BLAS thread variables must be set before numpy is imported)
import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import math
import multiprocessing as mp
import pickle
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

REPO = Path(__file__).resolve().parent.parent
PARAMS = REPO / "params" / "dcv_paper.yaml"
SIGNS: tuple[str, ...] = ("paper", "passive")
DISTURBANCES: tuple[str, ...] = ("off", "per_mass", "literal")
CONTROLS: tuple[str, ...] = ("off", "paper")
TOLERANCE_M = 2.5
BASE_A_D = 400.0
BASE_PHASE = math.pi

#: The paper's Section 6 numbers.
PAPER = {
    "bL_closed": -0.77,
    "bL_open": -4.11,
    "t_below": 5.5,
    "A_D_fail": 1200.0,
    "gains": {"L0": 0.05, "L1": 0.1, "F0": 8.57e5, "F1": -2.9e6},
}


# --------------------------------------------------------------------------------------
# Runs
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, order=True)
class Case:
    """One simulation: payload sign, disturbance convention, control, amplitude, seed."""

    sign: str = "paper"
    disturbance: str = "per_mass"  # off | per_mass | literal
    control: str = "paper"  # off | paper
    A_D: float = BASE_A_D
    seed: int = 1
    phase: float = BASE_PHASE
    duration: float = 20.0
    dt: float | None = None  # None: the params file's sim.dt (paper grid, N = 2028)

    def label(self) -> str:
        """Short human-readable label."""
        loop = "closed" if self.control == "paper" else "open"
        return (
            f"{self.sign}/{self.disturbance}/{loop}/A_D={self.A_D:g}/seed={self.seed}"
            f"/phase={self.phase:.3g}"
        )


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
    wall_s: float


_BASE: Any = None


def _base_scenario(dt: float | None) -> Any:
    """The params-file scenario (cached per process), with ``sim.dt`` replaced if given."""
    global _BASE
    from dcv_control.core.config import load_scenario

    if _BASE is None:
        _BASE = load_scenario(PARAMS)
    if dt is None:
        return _BASE
    return replace(_BASE, sim=replace(_BASE.sim, dt=float(dt)))


def scenario_for(case: Case) -> Any:
    """The :class:`dcv_control.core.config.Scenario` of ``case``."""
    base = _base_scenario(case.dt)
    dist = base.disturbance
    enabled = case.disturbance != "off"
    dist = replace(
        dist,
        enabled=enabled,
        scale=case.disturbance if enabled else dist.scale,
        A_D=float(case.A_D),
        seed=int(case.seed),
        phase=float(case.phase),
    )
    return replace(base, payload_sign=case.sign, disturbance=dist)


def simulate(case: Case, decimate: int = 5) -> Trace:
    """Run ``case`` with :func:`run_scenario` and keep every ``decimate``-th sample."""
    from dcv_plant_sim.apps.runner import run_scenario

    start = time.process_time()
    res = run_scenario(scenario_for(case), control=case.control, duration=case.duration)  # type: ignore[arg-type]
    idx = np.arange(0, res.t.size, decimate)
    if idx[-1] != res.t.size - 1:
        idx = np.append(idx, res.t.size - 1)
    tail = res.t >= res.t[-1] - min(2.0, 0.25 * res.t[-1])
    return Trace(
        case=case,
        t=res.t[idx].copy(),
        b_L=res.b_L[idx].copy(),
        energy=res.cable_energy[idx].copy(),
        force=res.force[idx].copy(),
        bL_end=float(res.b_L[-1]),
        E_end=float(res.cable_energy[-1]),
        U_max=float(np.max(np.abs(res.force))),
        U_tail_max=float(np.max(np.abs(res.force[tail]))),
        status=int(res.status),
        nonfinite_forces=int(res.counts.get("nonfinite_forces", 0)),
        wall_s=time.process_time() - start,
    )


def run_all(
    cases: Iterable[Case], jobs: int, log: bool = True, cache: dict[Case, Trace] | None = None
) -> dict[Case, Trace]:
    """Run the distinct ``cases`` (closed loops first) in a pool of ``jobs`` processes.

    Cases already in ``cache`` are taken from it, not rerun.
    """
    wanted = set(cases)
    out: dict[Case, Trace] = {k: v for k, v in (cache or {}).items() if k in wanted}
    todo = sorted(wanted - set(out), key=lambda c: (c.control != "paper", c))
    if not todo:
        return out
    t0 = time.perf_counter()
    if jobs <= 1:
        results: Iterable[Trace] = map(simulate, todo)
        for i, tr in enumerate(results):
            out[tr.case] = tr
            _log(log, i, len(todo), tr, t0)
        return out
    ctx = mp.get_context("fork")
    with ctx.Pool(jobs) as pool:
        for i, tr in enumerate(pool.imap_unordered(simulate, todo)):
            out[tr.case] = tr
            _log(log, i, len(todo), tr, t0)
    return out


def _log(enabled: bool, i: int, n: int, tr: Trace, t0: float) -> None:
    if enabled:
        print(
            f"[{i + 1:3d}/{n}] {time.perf_counter() - t0:6.1f}s  {tr.case.label():60s} "
            f"b_L(T) = {tr.bL_end:+.4g} m  cpu {tr.wall_s:.1f}s",
            file=sys.stderr,
            flush=True,
        )


# --------------------------------------------------------------------------------------
# Metrics and fit (pure functions, unit-tested)
# --------------------------------------------------------------------------------------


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
    """Summary of a sample."""

    n: int
    mean: float
    std: float
    minimum: float
    median: float
    maximum: float
    within_tol: float  # fraction with |x| <= TOLERANCE_M


def stats(values: Sequence[float]) -> Stats:
    """Mean, sample std, min, median, max and fraction within the 2.5 m tolerance."""
    v = np.asarray(values, float)
    return Stats(
        n=int(v.size),
        mean=float(v.mean()),
        std=float(v.std(ddof=1)) if v.size > 1 else 0.0,
        minimum=float(v.min()),
        median=float(np.median(v)),
        maximum=float(v.max()),
        within_tol=float(np.mean(np.abs(v) <= TOLERANCE_M)),
    )


# --------------------------------------------------------------------------------------
# Markdown
# --------------------------------------------------------------------------------------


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
    if "e" in s:
        mant, exp = s.split("e")
        s = f"{mant}e{int(exp)}"
    return s


def fmt_t(x: float | None) -> str:
    """A crossing time t*: 'never' when the closed loop does not end below the open loop."""
    return "never" if x is None else fmt(x)


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub markdown table; cells are formatted with :func:`fmt`."""
    if any(len(r) != len(headers) for r in rows):
        raise ValueError("every row must have one cell per header")
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for r in rows:
        cells = [fmt(c) if not isinstance(c, str) else c for c in r]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------
# Study definition
# --------------------------------------------------------------------------------------


@dataclass
class Plan:
    """What to run: full or quick."""

    quick: bool
    duration: float
    dt: float | None
    seeds: list[int]
    sweep: list[float]
    jobs: int
    out_dir: Path
    fig_dir: Path
    cache: Path | None = None
    tail_window: float = field(init=False)

    def __post_init__(self) -> None:
        self.tail_window = min(5.0, 0.25 * self.duration)

    def case(self, **kw: Any) -> Case:
        """A :class:`Case` with this plan's duration and grid."""
        return Case(duration=self.duration, dt=self.dt, **kw)


def matrix_cases(plan: Plan) -> list[Case]:
    """Study 1."""
    return [
        plan.case(sign=s, disturbance=d, control=c)
        for s in SIGNS
        for d in DISTURBANCES
        for c in CONTROLS
    ]


def sweep_cases(plan: Plan) -> list[Case]:
    """Study 2."""
    return [
        plan.case(sign=s, disturbance="per_mass", control=c, A_D=a)
        for s in SIGNS
        for c in CONTROLS
        for a in plan.sweep
    ]


def seed_cases(plan: Plan) -> list[Case]:
    """Study 3, plus the A_D = 0 open-loop runs of the per-seed fit (paper sign)."""
    cases = [
        plan.case(sign=s, disturbance="per_mass", control=c, seed=k)
        for s in SIGNS
        for c in CONTROLS
        for k in plan.seeds
    ]
    cases += [
        plan.case(sign=s, disturbance="per_mass", control="off", seed=k, A_D=0.0)
        for s in SIGNS
        for k in plan.seeds[:1]
    ]
    cases += [
        plan.case(sign="paper", disturbance="per_mass", control="off", seed=k, A_D=0.0)
        for k in plan.seeds
    ]
    # for the energy fit: closed loop at A_D = 0 and A_D = 2 x 400 (k = 0, 2)
    cases += [
        plan.case(sign="paper", disturbance="per_mass", control=ctl, A_D=a)
        for ctl in CONTROLS
        for a in (0.0, 2.0 * BASE_A_D)
    ]
    return cases


def fitted_case(plan: Plan, a_fit: float, **kw: Any) -> Case:
    """Case at a fitted signed amplitude (negative -> |A_D| with phase + pi)."""
    phase = BASE_PHASE if a_fit >= 0.0 else BASE_PHASE + math.pi
    return plan.case(disturbance="per_mass", A_D=abs(a_fit), phase=phase, **kw)


def paper_gain_check(plan: Plan) -> list[tuple[str, str]]:
    """Try the paper's gain set (F1 = -2.9e6) for each sign; the error each raises."""
    from dcv_control.core.controller import Controller
    from dcv_control.core.model import PAPER_GAINS

    out = []
    for sign in SIGNS:
        sc = scenario_for(plan.case(sign=sign, disturbance="off"))
        try:
            Controller(sc.system, sc.grid, PAPER_GAINS)
            msg = "accepted"
        except Exception as exc:
            text = " ".join(str(exc).split())
            msg = f"{type(exc).__name__}: {text[:220]}{'...' if len(text) > 220 else ''}"
        out.append((sign, msg.replace("|", "/")))
    return out


# --------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 8, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def _save(fig: Any, path: Path) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    _plt().close(fig)
    return path.name


def fig_matrix(runs: dict[Case, Trace], plan: Plan, disturbance: str, path: Path) -> str:
    """Energy, b_L and U, open vs closed loop, for both signs under ``disturbance``."""
    plt = _plt()
    fig, axes = plt.subplots(3, 2, figsize=(9, 7), sharex=True)
    for j, sign in enumerate(SIGNS):
        ol = runs[plan.case(sign=sign, disturbance=disturbance, control="off")]
        cl = runs[plan.case(sign=sign, disturbance=disturbance, control="paper")]
        ax = axes[0, j]
        ax.semilogy(ol.t, ol.energy, "r--", lw=1, label="open loop")
        ax.semilogy(cl.t, cl.energy, "b-", lw=1, label="closed loop")
        ax.set_title(f"payload sign: {sign}, disturbance: {disturbance}")
        ax.set_ylabel("cable energy (J)")
        ax.legend(loc="best")
        ax = axes[1, j]
        ax.plot(ol.t, ol.b_L, "r--", lw=1, label=f"open, b_L(T) = {ol.bL_end:.3g} m")
        ax.plot(cl.t, cl.b_L, "b-", lw=1, label=f"closed, b_L(T) = {cl.bL_end:.3g} m")
        if abs(ol.bL_end) < 50 and abs(cl.bL_end) < 50:
            ax.axhspan(-TOLERANCE_M, TOLERANCE_M, color="g", alpha=0.1, label="±2.5 m")
        if sign == "paper" and plan.duration == 20.0:
            ax.plot([20.0], [PAPER["bL_closed"]], "bo", ms=4, label="paper closed -0.77 m")
            ax.plot([20.0], [PAPER["bL_open"]], "rs", ms=4, label="paper open -4.11 m")
        ax.set_ylabel("b_L (m)")
        ax.legend(loc="best", fontsize=6)
        ax = axes[2, j]
        ax.plot(cl.t, cl.force, "b-", lw=0.6)
        ax.set_ylabel("U (N), closed loop")
        ax.set_xlabel("t (s)")
    fig.tight_layout()
    return _save(fig, path)


def fig_sweep(runs: dict[Case, Trace], plan: Plan, path: Path) -> str:
    """A_D sweep: energy and b_L, both signs."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    colors = plt.cm.viridis(np.linspace(0.0, 0.9, len(plan.sweep)))
    for j, sign in enumerate(SIGNS):
        for a, col in zip(plan.sweep, colors, strict=True):
            ol = runs[plan.case(sign=sign, disturbance="per_mass", control="off", A_D=a)]
            cl = runs[plan.case(sign=sign, disturbance="per_mass", control="paper", A_D=a)]
            axes[0, j].semilogy(ol.t, ol.energy, "--", color=col, lw=0.8)
            axes[0, j].semilogy(cl.t, cl.energy, "-", color=col, lw=0.8, label=f"A_D = {a:g}")
            axes[1, j].plot(ol.t, ol.b_L, "--", color=col, lw=0.8)
            axes[1, j].plot(cl.t, cl.b_L, "-", color=col, lw=0.8, label=f"A_D = {a:g}")
        axes[0, j].set_title(f"per_mass, payload sign {sign} (solid closed, dashed open)")
        axes[0, j].set_ylabel("cable energy (J)")
        axes[1, j].set_ylabel("b_L (m)")
        axes[1, j].set_xlabel("t (s)")
        axes[0, j].legend(fontsize=6)
    fig.tight_layout()
    return _save(fig, path)


def fig_seeds(groups: list[tuple[str, list[float], list[float]]], path: Path) -> str:
    """b_L(T) over seeds, open vs closed loop, one column per group."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(groups), figsize=(3.2 * len(groups), 3.6), squeeze=False)
    for ax, (title, ol, cl) in zip(axes[0], groups, strict=True):
        ax.boxplot([ol, cl], tick_labels=["open", "closed"], widths=0.5)
        rng = np.random.default_rng(0)
        for i, v in enumerate((ol, cl)):
            ax.plot(1 + i + 0.08 * rng.standard_normal(len(v)), v, ".", ms=4, alpha=0.7)
        ax.axhspan(-TOLERANCE_M, TOLERANCE_M, color="g", alpha=0.1)
        ax.set_title(title, fontsize=7)
        ax.set_ylabel("b_L(T) (m)")
    fig.tight_layout()
    return _save(fig, path)


def fig_fit(columns: Sequence[tuple[Trace, Trace, str]], path: Path) -> str:
    """Fitted-amplitude runs (one column each): energy, b_L, U, open vs closed loop."""
    plt = _plt()
    fig, axes = plt.subplots(3, len(columns), figsize=(4.6 * len(columns), 7), squeeze=False)
    for j, (ol, cl, title) in enumerate(columns):
        ax = axes[:, j]
        ax[0].semilogy(ol.t, ol.energy, "r--", lw=1, label="open loop")
        ax[0].semilogy(cl.t, cl.energy, "b-", lw=1, label="closed loop")
        ax[0].set_ylabel("cable energy (J)")
        ax[0].legend(fontsize=6)
        ax[0].set_title(title, fontsize=7)
        ax[1].plot(ol.t, ol.b_L, "r--", lw=1, label=f"open, b_L(T) = {ol.bL_end:.3g} m")
        ax[1].plot(cl.t, cl.b_L, "b-", lw=1, label=f"closed, b_L(T) = {cl.bL_end:.3g} m")
        ax[1].axhspan(-TOLERANCE_M, TOLERANCE_M, color="g", alpha=0.1, label="±2.5 m")
        if ol.case.duration == 20.0:
            ax[1].plot([20.0], [PAPER["bL_closed"]], "bo", ms=4, label="paper closed -0.77 m")
            ax[1].plot([20.0], [PAPER["bL_open"]], "rs", ms=4, label="paper open -4.11 m")
        ax[1].set_ylabel("b_L (m)")
        ax[1].legend(fontsize=6)
        ax[2].plot(cl.t, cl.force, "b-", lw=0.6)
        ax[2].set_ylabel("U (N), closed loop")
        ax[2].set_xlabel("t (s)")
    fig.tight_layout()
    return _save(fig, path)


# --------------------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------------------


def pair_metrics(ol: Trace, cl: Trace, window: float) -> dict[str, Any]:
    """Open/closed comparison numbers of one configuration."""
    return {
        "bL_open": ol.bL_end,
        "bL_closed": cl.bL_end,
        "E_open": ol.E_end,
        "E_closed": cl.E_end,
        "t_below": time_below(cl.t, cl.energy, ol.energy),
        "ratio": tail_mean_ratio(cl.t, cl.energy, ol.energy, window),
        "U_max": cl.U_max,
        "U_tail": cl.U_tail_max,
        "ok": (cl.status == 0 and ol.status == 0 and cl.nonfinite_forces == 0),
    }


def build_report(plan: Plan, runs: dict[Case, Trace], extra: dict[str, Any]) -> str:
    """The markdown report."""
    T = plan.duration
    W = plan.tail_window
    tag = f"T = {T:g} s"
    c = plan.case
    seeds_txt = f"{plan.seeds[0]}..{plan.seeds[-1]}" if len(plan.seeds) > 1 else str(plan.seeds)
    grid = _base_scenario(plan.dt).grid
    m = {
        (s, d): pair_metrics(
            runs[c(sign=s, disturbance=d, control="off")],
            runs[c(sign=s, disturbance=d, control="paper")],
            W,
        )
        for s in SIGNS
        for d in DISTURBANCES
    }
    fit = extra["fit"]
    fit_m = pair_metrics(fit["ol"], fit["cl"], W)
    out: list[str] = []
    add = out.append
    add("# Reproduction of Section 6 (Wang & Krstic): paper vs this implementation")
    add("")
    add(
        "Generated by `tools/reproduce.py`"
        + (" **in --quick mode (short runs, few seeds: not the study)**" if plan.quick else "")
        + "; do not edit by hand. Regenerate with `.venv/bin/python tools/reproduce.py`."
    )
    add("")
    add(
        f"Settings: `params/dcv_paper.yaml` (Table 1, tau = 0.1 s, z(x,0) = 4 sin, w(x,0) = 4 cos),"
        f" grid N = {grid.N}, dt = {grid.dt:.6g} s, run length {tag}. Gains (L0, L1, F0, F1) ="
        " (0.05, 0.1, 8.57e5, **0**) for both payload signs. Disturbance seed 1 unless stated;"
        f" seed study: seeds {seeds_txt} ({len(plan.seeds)} seeds). Energy is the cable energy"
        " rho/8 (||w+z||^2 + ||w-z||^2); b_L is the payload displacement; U the crane force."
        f" {len(runs)} distinct runs, {extra['cpu_s']:.0f} s of CPU summed over the runs"
        f" ({plan.jobs} worker processes)."
    )
    add("")
    add("Conventions compared:")
    add("")
    add(
        "* **payload sign** `paper`: M_L b_L'' = -d_L b_L' + T0 u_x(L) + f_L as printed in"
        " eq:5.5 (open loop unstable, mode +0.0072 1/s); `passive`: -T0 u_x(L) (physical,"
        " open loop stable, slowest mode -0.0125 1/s)."
    )
    add(
        "* **disturbance scale** `per_mass`: f/rho added to z_t, w_t and f_L/M_L to Y'"
        " (consistent with eq:5.3, eq:5.5); `literal`: f and f_L added unscaled as printed in"
        " eq:x2, eq:x3, eq:5.4b. At A_D = 400, P = 2 m/s the cable source is 2.04e4 m/s^2"
        " (per_mass) or 1.64e5 m/s^2 (literal) at 4 Hz."
    )
    add("")

    # ---- headline
    add("## 1. Headline: the paper's claims next to ours")
    add("")
    sw = extra["sweep"]
    efit = extra["efit"]
    cols: list[tuple[str, dict[str, Any] | None, str]] = [
        ("ours: paper sign, per_mass", m[("paper", "per_mass")], sw["fail_text"]["paper"]),
        ("paper sign, literal", m[("paper", "literal")], "-"),
        ("passive sign, per_mass", m[("passive", "per_mass")], sw["fail_text"]["passive"]),
        ("passive sign, literal", m[("passive", "literal")], "-"),
        ("paper sign, no disturbance", m[("paper", "off")], "-"),
        ("passive sign, no disturbance", m[("passive", "off")], "-"),
        (f"FIT 1 (b_L fit): paper sign, per_mass, A_D = {fmt(fit['A_D'])}", fit_m, "-"),
    ]
    if efit.get("A_D") is not None:
        cols.append(
            (
                f"FIT 2 (t* fit): paper sign, per_mass, A_D = {fmt(efit['A_D'])}",
                pair_metrics(efit["ol"], efit["cl"], W),
                "-",
            )
        )
    spec: list[tuple[str, str, Any]] = [
        (f"b_L({T:g} s), closed loop (m)", "-0.77", lambda r: fmt(r["bL_closed"])),
        (f"b_L({T:g} s), open loop (m)", "-4.11", lambda r: fmt(r["bL_open"])),
        (
            "closed loop within 2.5 m",
            "yes",
            lambda r: fmt(abs(r["bL_closed"]) <= TOLERANCE_M),
        ),
        (
            "closed-loop energy below open loop from t* on (s)",
            "5.5",
            lambda r: fmt_t(r["t_below"]),
        ),
        (f"mean energy ratio closed/open, last {W:g} s", "< 1", lambda r: fmt(r["ratio"])),
        ("max abs U (N)", "bounded", lambda r: fmt(r["U_max"])),
        ("max abs U over the last 2 s (N)", "convergent", lambda r: fmt(r["U_tail"])),
    ]
    rows = [[name, ref, *[f(r) for _, r, _ in cols]] for name, ref, f in spec]
    rows.append(["threshold A_D where suppression fails", "1200 (3 x 400)"] + [x for *_, x in cols])
    rows.append(["F1", "-2.9e6"] + ["0"] * len(cols))
    add(markdown_table(["quantity", "paper", *[h for h, _, _ in cols]], rows))
    add("")
    add(
        "The FIT columns are **fits, not the paper's model** (section 6): FIT 1 is the"
        " amplitude A_D that makes our open-loop b_L(20 s) equal the paper's -4.11 m for seed 1,"
        " FIT 2 the amplitude that makes the closed-loop energy fall below the open loop from"
        " the paper's 5.5 s on. None of the other columns is tuned to the paper's numbers."
    )
    add("")

    # ---- gains
    add("## 2. Gains")
    add("")
    g_rows = [
        ["L0 (1/s)", "0.05", "0.05", "observer, crane ODE"],
        ["L1 (1/s)", "0.1", "0.1", "observer, payload ODE"],
        ["F0 (N s/m)", "8.57e5", "8.57e5", "controller, Z^"],
        [
            "F1 (-)",
            "-2.9e6",
            "0",
            "paper value unusable: kernels overflow (docs/controller.md section 6);"
            " F1 must lie in (-51.58, 49.58) to be valid for both signs",
        ],
    ]
    add(markdown_table(["gain", "paper", "ours", "note"], g_rows))
    add("")
    add("What the controller does with the paper's set (checked by this script):")
    add("")
    add(markdown_table(["payload sign", "Controller(..., PAPER_GAINS)"], extra["paper_gains"]))
    add("")

    # ---- matrix
    add(f"## 3. Open vs closed loop, seed 1, A_D = 400 ({tag})")
    add("")
    rows = []
    for s in SIGNS:
        for d in DISTURBANCES:
            r = m[(s, d)]
            rows.append(
                [
                    s,
                    d,
                    r["bL_open"],
                    r["bL_closed"],
                    fmt(abs(r["bL_closed"]) <= TOLERANCE_M),
                    r["E_open"],
                    r["E_closed"],
                    r["ratio"],
                    fmt_t(r["t_below"]),
                    r["U_max"],
                    r["U_tail"],
                    "ok" if r["ok"] else "NON-FINITE",
                ]
            )
    add(
        markdown_table(
            [
                "sign",
                "disturbance",
                "b_L(T) open (m)",
                "b_L(T) closed (m)",
                "closed within 2.5 m",
                "E(T) open (J)",
                "E(T) closed (J)",
                f"E ratio last {W:g} s",
                "t* E_cl < E_ol (s)",
                "max abs U (N)",
                "max abs U last 2 s (N)",
                "status",
            ],
            rows,
        )
    )
    add("")
    add("E(0) = 3.208e4 J in every run (same initial data). Figures:")
    add("")
    for d in DISTURBANCES:
        add(f"![{d}](figures/{extra['figs'][d]})")
        add("")

    # ---- sweep
    add(f"## 4. A_D sweep (per_mass, seed 1, {tag})")
    add("")
    rows = []
    for s in SIGNS:
        for a in plan.sweep:
            r = pair_metrics(
                runs[c(sign=s, disturbance="per_mass", control="off", A_D=a)],
                runs[c(sign=s, disturbance="per_mass", control="paper", A_D=a)],
                W,
            )
            rows.append(
                [
                    s,
                    a,
                    r["bL_open"],
                    r["bL_closed"],
                    r["E_open"],
                    r["E_closed"],
                    r["ratio"],
                    fmt_t(r["t_below"]),
                    r["U_max"],
                ]
            )
    add(
        markdown_table(
            [
                "sign",
                "A_D",
                "b_L(T) open (m)",
                "b_L(T) closed (m)",
                "E(T) open (J)",
                "E(T) closed (J)",
                f"E ratio last {W:g} s",
                "t* (s)",
                "max abs U (N)",
            ],
            rows,
        )
    )
    add("")
    add(
        "Linearity check: largest relative deviation of b_L(T) from a straight line in A_D"
        f" (A_D = {', '.join(f'{a:g}' for a in plan.sweep)}): "
        + ", ".join(
            f"{s} open {fmt(sw['affine'][(s, 'off')], 2)},"
            f" closed {fmt(sw['affine'][(s, 'paper')], 2)}"
            for s in SIGNS
        )
        + ". The closed loop (plant, observer, filter, law) is linear, so every state is"
        " affine in A_D and the energy is a quadratic in A_D; the closed/open energy ratio"
        " is a ratio of two quadratics that moves smoothly from its nominal value to its"
        " A_D -> infinity limit: there is no threshold."
    )
    add("")
    add(f"![A_D sweep](figures/{extra['figs']['sweep']})")
    add("")

    # ---- seeds
    add(f"## 5. Distribution over seeds {seeds_txt} (per_mass, {tag})")
    add("")
    rows = []
    for title, ol, cl in extra["seed_groups"]:
        for loop, v in (("open", ol), ("closed", cl)):
            st = stats(v)
            rows.append(
                [
                    title,
                    loop,
                    st.n,
                    st.mean,
                    st.std,
                    st.minimum,
                    st.median,
                    st.maximum,
                    f"{100 * st.within_tol:.0f} %",
                ]
            )
        better = np.mean(np.abs(np.asarray(cl)) < np.abs(np.asarray(ol)))
        rows.append(
            [
                title,
                "closed abs(b_L) < open abs(b_L)",
                "",
                "",
                "",
                "",
                "",
                "",
                f"{100 * better:.0f} %",
            ]
        )
    add(
        markdown_table(
            [
                "configuration",
                "loop",
                "n",
                "mean (m)",
                "std (m)",
                "min (m)",
                "median (m)",
                "max (m)",
                "within 2.5 m",
            ],
            rows,
        )
    )
    add("")
    add("Per seed, b_L(T) (m):")
    add("")
    hdr = ["seed"]
    for title, _, _ in extra["seed_groups"]:
        hdr += [f"{title} open", f"{title} closed"]
    if extra.get("seed_fit_A_D"):
        hdr += ["fitted A_D of this seed (paper sign)"]
    rows = []
    for i, k in enumerate(plan.seeds):
        row: list[Any] = [k]
        for _, ol, cl in extra["seed_groups"]:
            row += [ol[i], cl[i]]
        if extra.get("seed_fit_A_D"):
            row.append(extra["seed_fit_A_D"][i])
        rows.append(row)
    add(markdown_table(hdr, rows))
    add("")
    add(f"![seeds](figures/{extra['figs']['seeds']})")
    add("")

    # ---- fit
    add("## 6. Fits (NOT the paper's model): which disturbance amplitude matches the paper?")
    add("")
    add(
        "These two experiments are fits, labelled as such. They scale the cable-drag amplitude"
        " A_D of eq:fxt (per_mass reading, payload drag f_L unchanged, paper sign, seed 1) to"
        " match one of the paper's numbers, to show what disturbance the paper's figures"
        " imply. They are not the paper's printed model."
    )
    add("")
    add("### 6.1 FIT 1: the amplitude that gives open-loop b_L(20 s) = -4.11 m")
    add("")
    add(
        "Because the closed loop is linear, b_L(T) = b_0 + (A_D/400) (b_400 - b_0), where b_0"
        " is the open-loop run with the disturbance on but A_D = 0 (initial data and the payload"
        " drag f_L only) and b_400 the baseline run. Solving for -4.11 m (paper sign,"
        " per_mass, seed 1) gives the amplitude below; a negative value would be applied as"
        " |A_D| with the phase shifted by pi. The fitted amplitude is then simulated (open"
        " loop: check of the affine fit; closed loop: the comparison with -0.77 m)."
    )
    add("")
    rows = [
        ["b_0: open loop, A_D = 0 (m)", fit["b0"]],
        ["b_400: open loop, A_D = 400 (m)", fit["b400"]],
        ["fitted A_D (signed)", fit["A_D_signed"]],
        ["fitted A_D / 400", fit["A_D_signed"] / BASE_A_D],
        ["equivalent literal-scale factor on f (x 1/rho x A_D/400)", fit["literal_factor"]],
        ["cable drag amplitude at P = 2 m/s (N/m, as f in eq:5.3)", fit["force_amp"]],
        ["open loop at the fitted A_D, simulated (m)", fit["ol"].bL_end],
        ["closed loop at the fitted A_D (m) [paper: -0.77]", fit["cl"].bL_end],
        ["closed loop within 2.5 m", fmt(abs(fit["cl"].bL_end) <= TOLERANCE_M)],
        ["t*: closed-loop energy below open loop from (s) [paper: 5.5]", fmt_t(fit_m["t_below"])],
        ["max abs U (N)", fit_m["U_max"]],
        ["passive sign: fitted A_D (signed) for -4.11 m", fit["passive_A_D_signed"]],
    ]
    add(markdown_table(["quantity", "value"], rows))
    add("")
    if extra.get("fit_seed_group"):
        title, ol, cl = extra["fit_seed_group"]
        so, scl = stats(ol), stats(cl)
        add(
            f"Over seeds {seeds_txt} at the seed-1 fitted amplitude (paper sign): open loop"
            f" b_L(T) mean {fmt(so.mean)} m (std {fmt(so.std)}, range {fmt(so.minimum)} to"
            f" {fmt(so.maximum)}), closed loop mean {fmt(scl.mean)} m (std {fmt(scl.std)},"
            f" range {fmt(scl.minimum)} to {fmt(scl.maximum)}); closed loop within 2.5 m in"
            f" {100 * scl.within_tol:.0f} % of the seeds, open loop in"
            f" {100 * so.within_tol:.0f} %. Per-seed fitted amplitudes are in the seed table."
        )
        add("")
    efit = extra["efit"]
    add("### 6.2 FIT 2: the amplitude that puts the energy crossing at t* = 5.5 s")
    add("")
    add(
        "The energy is a quadratic form of a state that is affine in k = A_D/400, so"
        " E(t; k) = c0(t) + c1(t) k + c2(t) k^2 exactly; c0, c1, c2 follow from the runs at"
        " A_D = 0, 400 and 800 (open and closed loop). t*(k) is then scanned on a grid of k"
        " (1e-5 to 1, geometric) and refined by bisection, for the smallest amplitude at which"
        " the closed-loop energy is below the open loop only from 5.5 s or later (or never)."
        " t*(A_D) need not be continuous: where a new late touching of the two energy curves"
        " appears, it jumps, and then 5.5 s itself is not attained (the table gives t* on both"
        " sides of the fitted amplitude). The amplitude found is then simulated."
    )
    add("")
    if efit.get("A_D") is None:
        add("No amplitude in the scanned range moves t* to 5.5 s.")
    else:
        em = pair_metrics(efit["ol"], efit["cl"], W)
        qc = efit["quad_check"]
        rows = [
            ["fitted A_D", efit["A_D"]],
            ["fitted A_D / 400", efit["A_D"] / BASE_A_D],
            ["cable drag amplitude at P = 2 m/s (N/m)", 0.5 * 1024.0 * 4.0 * 0.2 * efit["A_D"]],
            [
                "t* just below the fitted A_D (x 1/1.002), from the quadratic (s)",
                fmt_t(efit["t_lo"]),
            ],
            ["t* at the fitted A_D, from the quadratic (s)", fmt_t(efit["t_pred"])],
            ["t* at the fitted A_D, simulated (s) [paper: 5.5]", fmt_t(em["t_below"])],
            ["open loop b_L(T), simulated (m) [paper: -4.11]", em["bL_open"]],
            ["closed loop b_L(T), simulated (m) [paper: -0.77]", em["bL_closed"]],
            [f"energy ratio closed/open, last {W:g} s", em["ratio"]],
            ["E(T) open / closed (J)", f"{fmt(em['E_open'])} / {fmt(em['E_closed'])}"],
            ["max abs U (N)", em["U_max"]],
            [
                "check of the quadratic at A_D = 1200: max relative error open / closed",
                f"{fmt(qc.get('off'), 2)} / {fmt(qc.get('paper'), 2)}",
            ],
        ]
        add(markdown_table(["quantity", "value"], rows))
    add("")
    add(f"![fit](figures/{extra['figs']['fit']})")
    add("")

    # ---- explanations
    add("## 7. Why our numbers differ from the paper's")
    add("")
    for para in explanations(plan, m, fit, fit_m, sw, extra):
        add(para)
        add("")
    return "\n".join(out).rstrip() + "\n"


def explanations(
    plan: Plan,
    m: dict[tuple[str, str], dict[str, Any]],
    fit: dict[str, Any],
    fit_m: dict[str, Any],
    sw: dict[str, Any],
    extra: dict[str, Any],
) -> list[str]:
    """Numbered explanation paragraphs, with the numbers of this run filled in."""
    n_p, n_v = m[("paper", "off")], m[("passive", "off")]
    pp, pl = m[("paper", "per_mass")], m[("paper", "literal")]
    vp, vl = m[("passive", "per_mass")], m[("passive", "literal")]
    k = fit["A_D_signed"] / BASE_A_D
    efit = extra["efit"]
    seed_fit = extra.get("seed_fit_A_D") or [fit["A_D_signed"]]
    ol_seeds = stats(extra["seed_groups"][0][1])
    T = plan.duration
    paras = [
        "1. **The disturbance as printed swamps the plant, and the crane cannot suppress it.**"
        f" Per_mass reading, seed 1: open-loop b_L({T:g} s) = {fmt(pp['bL_open'])} m, closed"
        f" loop {fmt(pp['bL_closed'])} m (paper sign; passive {fmt(vp['bL_open'])} /"
        f" {fmt(vp['bL_closed'])} m). Literal reading: {fmt(pl['bL_open'])} /"
        f" {fmt(pl['bL_closed'])} m (passive {fmt(vl['bL_open'])} / {fmt(vl['bL_closed'])} m)."
        f" The cable energy reaches {fmt(pp['E_open'])} J (per_mass) and {fmt(pl['E_open'])} J"
        " (literal) against 3.2e4 J at t = 0: it is the forced response to the 4 Hz drag"
        " (2 S_t P/R_D at P = 2 m/s; source 2.0e4 m/s^2 per_mass, 1.6e5 m/s^2 literal)"
        " distributed along 1000 m of cable. A force at the crane end cannot cancel it:"
        f" the closed/open energy ratio over the last {plan.tail_window:g} s is"
        f" {fmt(pp['ratio'])} (per_mass) and {fmt(pl['ratio'])} (literal; the control adds"
        " energy). The paper's -4.11 m, -0.77 m and 5.5 s are of the size of our"
        " *undisturbed* response, so the disturbance behind the paper's figures was much"
        " weaker than either reading of eq:fxt.",
        "2. **What the paper's open-loop -4.11 m implies (FIT 1).** Without any disturbance our"
        f" open loop already ends at {fmt(n_p['bL_open'])} m (paper sign;"
        f" {fmt(n_v['bL_open'])} m passive): same sign and order as -4.11 m. The disturbance"
        " the paper used therefore moved the uncontrolled payload by one or two metres at"
        " 20 s, not by tens. For seed 1, -4.11 m needs A_D ="
        f" {fmt(fit['A_D_signed'])} (x {fmt(k, 3)} of the printed 400, per_mass; a literal-scale"
        f" factor of {fmt(fit['literal_factor'], 3)} on f). The fitted amplitude depends"
        f" strongly on the seed (from {fmt(min(seed_fit))} to {fmt(max(seed_fit))} over"
        " seeds, negative meaning opposite phase): the phase of the drag, 4 pi S_t P t / R_D,"
        " moves by 4 pi S_t t / R_D = 251 rad per 1 m/s of current at t = 20 s, so the small"
        " random walk of P(t) decides the sign of the net push. At the printed A_D = 400 the"
        f" open-loop b_L({T:g} s) over seeds has mean {fmt(ol_seeds.mean)} m and std"
        f" {fmt(ol_seeds.std)} m: a single printed value such as -4.11 m is not a property of"
        " the disturbance model but of one realisation.",
    ]
    if efit.get("A_D") is not None:
        em = pair_metrics(efit["ol"], efit["cl"], plan.tail_window)
        paras.append(
            "3. **The paper's energy claim implies a far weaker disturbance still (FIT 2).**"
            " The smallest amplitude that delays the crossing to 5.5 s or later is A_D ="
            f" {fmt(efit['A_D'])} (x {fmt(efit['A_D'] / BASE_A_D, 3)}); there t* jumps from"
            f" {fmt_t(efit['t_lo'])} s to {fmt_t(efit['t_pred'])} s (simulated"
            f" {fmt_t(em['t_below'])} s), so the paper's 5.5 s lies in a gap of our t*(A_D)."
            f" At FIT 1's A_D ="
            f" {fmt(fit['A_D_signed'])} the disturbance energy already dominates and the closed"
            f" loop is never durably below (energy ratio {fmt(fit_m['ratio'])}). At FIT 2's"
            f" amplitude b_L({T:g} s) is {fmt(em['bL_open'])} m open and"
            f" {fmt(em['bL_closed'])} m closed. No single amplitude of eq:fxt reproduces both"
            " the paper's -4.11 m and its 5.5 s in our model, and neither fit brings the"
            " closed loop near -0.77 m."
        )
    paras += [
        "4. **F1 = -2.9e6 cannot be run.** It makes Ahat1 = -2.87e4 1/s and the Volterra"
        " kernel grow like e^58145 (beyond the largest double); the controller refuses it for"
        " the paper sign and the passive sign rejects it as not Hurwitz (section 2). We use"
        ' F1 = 0. The paper\'s F1 was "tuned under the disturbances", so its closed loop is not'
        " ours and its closed-loop payload transient cannot be matched gain for gain.",
        "5. **The achievable decay rate is small, so -0.77 m is out of reach.** Whatever the"
        " gains, the target system decays at most at 0.0312 1/s (docs/controller.md"
        " section 6): both cable ends reflect almost fully (|pq| = 1) and d_c is small. After"
        " 20 s only 46 % of the initial velocity error has gone, so even the nominal closed"
        f" loop ends at {fmt(n_p['bL_closed'])} m (paper sign) and {fmt(n_v['bL_closed'])} m"
        " (passive), outside the 2.5 m tolerance. The paper's control improves b_L(20 s) by"
        f" 3.34 m over the open loop; ours by {fmt(abs(n_p['bL_open']) - abs(n_p['bL_closed']), 3)}"
        f" m nominally (paper sign) and {fmt(abs(fit_m['bL_open']) - abs(fit_m['bL_closed']), 3)}"
        " m at FIT 1. With the passive sign the nominal closed loop even ends further out than"
        f" the open loop ({fmt(n_v['bL_closed'])} vs {fmt(n_v['bL_open'])} m): the law"
        " regulates velocities, not the position b_L, which is their integral.",
        "6. **Energy crossing time.** Nominally the closed-loop energy is below the open loop"
        f" from t* = {fmt(n_p['t_below'])} s (paper sign) and {fmt(n_v['t_below'])} s"
        " (passive) on, earlier than the paper's 5.5 s, and the energy ratio over the last"
        f" {plan.tail_window:g} s is {fmt(n_p['ratio'])} / {fmt(n_v['ratio'])}. Under the"
        " printed disturbance the closed loop ends below the open loop only marginally or not"
        f" at all (t*, paper sign: per_mass {fmt_t(pp['t_below'])}, literal"
        f" {fmt_t(pl['t_below'])}; passive: per_mass {fmt_t(vp['t_below'])} s with energy ratio"
        f" {fmt(vp['ratio'])}, literal {fmt_t(vl['t_below'])})."
        " A crossing several seconds in, like the paper's 5.5 s, is what a weak disturbance"
        " gives (FIT 2).",
        "7. **No failure threshold at A_D = 1200.** Plant, observer, filter and control law"
        " are linear, so b_L(T) is affine in A_D (deviation from a straight line at round-off"
        " level, section 4) and the energy is quadratic in A_D. Once the disturbance dominates"
        " (already at A_D = 400) the closed/open energy ratio is constant in A_D:"
        f" {sw['fail_text']['paper']} for the paper sign, {sw['fail_text']['passive']} for the"
        " passive sign. Suppression in our model is as poor at 400 as at 1200. A loss of"
        " suppression that sets in at 3 x the baseline needs a nonlinearity the printed model"
        " does not have (force saturation; the tension or drag nonlinearities of the How et"
        " al. model), or a criterion on the absolute energy that the paper does not state.",
        "8. **Payload sign.** The printed +T0 u_x(L) gives a growing open-loop mode"
        " (+0.0072 1/s; x1.155 in 20 s) and the larger nominal payload error"
        f" ({fmt(n_p['bL_open'])} vs {fmt(n_v['bL_open'])} m open loop). The open-loop cable"
        " energy grows in the first seconds with either sign (nominal E(20 s):"
        f" {fmt(n_p['E_open'])} J paper, {fmt(n_v['E_open'])} J passive, from 3.2e4 J),"
        " because the crane and the payload start with kinetic energies M0 X(0)^2/2 = 2e6 J"
        " and M_L Y(0)^2/2 = 8e5 J that flow into the cable. The sign changes the details"
        " (under the per_mass disturbance even the sign of b_L(20 s) for seed 1) but none of"
        " the conclusions above.",
        "9. **Control force.** Bounded in every run. Nominally it decays with the closed loop"
        f" (max {fmt(n_p['U_max'])} N, last 2 s {fmt(n_p['U_tail'])} N, paper sign), as the"
        ' paper says ("bounded and convergent"). Under the printed disturbance U follows the'
        f" forced response and does not converge in 20 s (max {fmt(pp['U_max'])} N, last 2 s"
        f" {fmt(pp['U_tail'])} N, per_mass; {fmt(pl['U_max'])} N literal): the observer sees"
        " the disturbed output and the law reacts to it.",
        "10. **Numerics are not the cause.** The paper used finite differences with dt = 1 ms"
        " and dx = 0.1 m (c dt/dx = 4.9, unstable for an explicit upwind scheme); we use the"
        " exact characteristic grid dx = c dt (N = 2028, dt = 1.0001 ms, the paper's time"
        " step), on which the disturbance is also sampled. Kernels, observer and closed loop"
        " are second-order convergent (docs/controller.md, docs/observer.md).",
    ]
    return paras


# --------------------------------------------------------------------------------------
# Main
# --------------------------------------------------------------------------------------


def _load_cache(path: Path | None) -> dict[Case, Trace]:
    """Runs pickled by an earlier invocation with the same ``--cache`` (empty if none)."""
    if path is None or not path.is_file():
        return {}
    with path.open("rb") as fh:
        data = pickle.load(fh)
    return data if isinstance(data, dict) else {}


def _save_cache(path: Path | None, runs: dict[Case, Trace]) -> None:
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("wb") as fh:
            pickle.dump(runs, fh)


def run_study(plan: Plan) -> str:
    """Run everything, write figures and the report; returns the report path."""
    t_wall = time.perf_counter()
    stage1 = matrix_cases(plan) + sweep_cases(plan) + seed_cases(plan)
    cache = _load_cache(plan.cache)
    runs = run_all(stage1, plan.jobs, cache=cache)
    c = plan.case

    # fit from stage 1
    def signed_fit(sign: str, seed: int) -> tuple[float, float, float]:
        b0 = runs[c(sign=sign, disturbance="per_mass", control="off", A_D=0.0, seed=seed)].bL_end
        b4 = runs[c(sign=sign, disturbance="per_mass", control="off", seed=seed)].bL_end
        return fit_amplitude(b0, b4, PAPER["bL_open"]), b0, b4

    a_fit, b0, b4 = signed_fit("paper", plan.seeds[0])
    a_fit_passive, _, _ = signed_fit("passive", plan.seeds[0])
    seed_fit = [signed_fit("paper", k)[0] for k in plan.seeds]

    # energy fit: E(t; k) quadratic in k = A_D/400 (paper sign, seed 1)
    def trace(ctl: str, a: float) -> Trace:
        return runs[c(sign="paper", disturbance="per_mass", control=ctl, A_D=a)]

    coefs = {
        ctl: quadratic_in_amplitude(
            trace(ctl, 0.0).energy, trace(ctl, BASE_A_D).energy, trace(ctl, 2 * BASE_A_D).energy
        )
        for ctl in CONTROLS
    }
    t_e = trace("off", 0.0).t
    quad_check = {}
    for ctl in CONTROLS:
        a3 = 3.0 * BASE_A_D
        if a3 in plan.sweep:
            e3 = trace(ctl, a3).energy
            quad_check[ctl] = float(np.max(np.abs(eval_quadratic(coefs[ctl], 3.0) - e3) / e3))
    k_e = crossing_amplitude(
        t_e, coefs["paper"], coefs["off"], PAPER["t_below"], np.geomspace(1e-5, 1.0, 121)
    )
    if k_e is not None:
        k_e *= 1.0 + 1e-3  # step off the bisection edge, where t* can jump
    a_energy = None if k_e is None else k_e * BASE_A_D

    stage2 = [
        fitted_case(plan, a_fit, sign="paper", control=ctl, seed=k)
        for ctl in CONTROLS
        for k in plan.seeds
    ]
    if a_energy is not None:
        stage2 += [fitted_case(plan, a_energy, sign="paper", control=ctl) for ctl in CONTROLS]
    runs.update(run_all(stage2, plan.jobs, cache=cache))
    _save_cache(plan.cache, runs)

    base = _base_scenario(plan.dt)
    phys = base.physical
    force_amp = 0.5 * phys.rho_s * base.disturbance.C_d * 2.0**2 * phys.R_D * abs(a_fit)
    fit = {
        "A_D": a_fit,
        "A_D_signed": a_fit,
        "passive_A_D_signed": a_fit_passive,
        "b0": b0,
        "b400": b4,
        "literal_factor": (a_fit / BASE_A_D) / phys.rho,
        "force_amp": force_amp,
        "ol": runs[fitted_case(plan, a_fit, sign="paper", control="off", seed=plan.seeds[0])],
        "cl": runs[fitted_case(plan, a_fit, sign="paper", control="paper", seed=plan.seeds[0])],
    }
    efit: dict[str, Any] = {"A_D": a_energy, "quad_check": quad_check}
    if a_energy is not None:
        efit["ol"] = runs[fitted_case(plan, a_energy, sign="paper", control="off")]
        efit["cl"] = runs[fitted_case(plan, a_energy, sign="paper", control="paper")]
        efit["t_pred"] = time_below(
            t_e,
            eval_quadratic(coefs["paper"], k_e or 0.0),
            eval_quadratic(coefs["off"], k_e or 0.0),
        )
        k_lo = (k_e or 0.0) / 1.002
        efit["t_lo"] = time_below(
            t_e, eval_quadratic(coefs["paper"], k_lo), eval_quadratic(coefs["off"], k_lo)
        )

    def seed_values(**kw: Any) -> tuple[list[float], list[float]]:
        ol = [runs[c(control="off", seed=k, **kw)].bL_end for k in plan.seeds]
        cl = [runs[c(control="paper", seed=k, **kw)].bL_end for k in plan.seeds]
        return ol, cl

    seed_groups = []
    for s in SIGNS:
        ol, cl = seed_values(sign=s, disturbance="per_mass")
        seed_groups.append((f"{s} sign, A_D = 400", ol, cl))
    fit_ol = [
        runs[fitted_case(plan, a_fit, sign="paper", control="off", seed=k)].bL_end
        for k in plan.seeds
    ]
    fit_cl = [
        runs[fitted_case(plan, a_fit, sign="paper", control="paper", seed=k)].bL_end
        for k in plan.seeds
    ]
    fit_group = (f"FIT: paper sign, A_D = {fmt(a_fit)}", fit_ol, fit_cl)
    seed_groups_all = [*seed_groups, fit_group]

    # sweep summary
    affine = {}
    fail_text = {}
    for s in SIGNS:
        for ctl in CONTROLS:
            affine[(s, ctl)] = affine_residual(
                plan.sweep,
                [
                    runs[c(sign=s, disturbance="per_mass", control=ctl, A_D=a)].bL_end
                    for a in plan.sweep
                ],
            )
        parts = []
        for a in plan.sweep:
            r = pair_metrics(
                runs[c(sign=s, disturbance="per_mass", control="off", A_D=a)],
                runs[c(sign=s, disturbance="per_mass", control="paper", A_D=a)],
                plan.tail_window,
            )
            parts.append(f"{a:g}: {r['ratio']:.4f}")
        fail_text[s] = "none (E ratio " + ", ".join(parts) + ")"

    figs = {}
    for d in DISTURBANCES:
        figs[d] = fig_matrix(runs, plan, d, plan.fig_dir / f"reproduction_{d}.png")
    figs["sweep"] = fig_sweep(runs, plan, plan.fig_dir / "reproduction_AD_sweep.png")
    figs["seeds"] = fig_seeds(seed_groups_all, plan.fig_dir / "reproduction_seeds.png")
    columns = [
        (fit["ol"], fit["cl"], f"FIT 1 (not the paper's model): b_L fit, A_D = {fmt(a_fit)}")
    ]
    if a_energy is not None:
        columns.append(
            (
                efit["ol"],
                efit["cl"],
                f"FIT 2 (not the paper's model): t* fit, A_D = {fmt(a_energy)}",
            )
        )
    figs["fit"] = fig_fit(columns, plan.fig_dir / "reproduction_fit.png")
    extra = {
        "fit": fit,
        "efit": efit,
        "sweep": {"affine": affine, "fail_text": fail_text},
        "seed_groups": seed_groups,
        "fit_seed_group": fit_group,
        "seed_fit_A_D": seed_fit,
        "paper_gains": paper_gain_check(plan),
        "figs": figs,
        "cpu_s": sum(tr.wall_s for tr in runs.values()),
        "wall_s": time.perf_counter() - t_wall,
    }
    report = build_report(plan, runs, extra)
    plan.out_dir.mkdir(parents=True, exist_ok=True)
    path = plan.out_dir / "reproduction.md"
    path.write_text(report)
    return str(path)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="short runs, 3 seeds, coarse grid")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument(
        "--out-dir",
        type=Path,
        help="where reproduction.md and figures/ go"
        " (default docs/; --quick: /tmp/dcv_reproduction_quick)",
    )
    parser.add_argument(
        "--cache",
        type=Path,
        help="pickle of finished runs: reused for identical cases, updated at the end"
        " (for regenerating the report without rerunning; the code must be unchanged)",
    )
    args = parser.parse_args(argv)
    if args.quick:
        out = args.out_dir or Path("/tmp/dcv_reproduction_quick")
        plan = Plan(
            quick=True,
            duration=4.0,
            dt=0.01,
            seeds=[1, 2, 3],
            sweep=[400.0, 1200.0],
            jobs=args.jobs,
            out_dir=out,
            fig_dir=out / "figures",
            cache=args.cache,
        )
    else:
        out = args.out_dir or REPO / "docs"
        plan = Plan(
            quick=False,
            duration=20.0,
            dt=None,
            seeds=list(range(1, 21)),
            sweep=[400.0, 800.0, 1200.0, 1600.0],
            jobs=args.jobs,
            out_dir=out,
            fig_dir=out / "figures",
            cache=args.cache,
        )
    path = run_study(plan)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
