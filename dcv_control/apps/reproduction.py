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

from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dcv_control.apps.reproduction_cases import (
    BASE_A_D,
    CONTROLS,
    DISTURBANCES,
    K_BELOW,
    K_SCAN,
    K_STEP_OFF,
    PAPER,
    SIGNS,
    Case,
    PaperClaims,
    Plan,
    ReproductionError,
    Trace,
    fitted_case,
    matrix_cases,
    seed_cases,
    sweep_cases,
    trace_from_row,
)
from dcv_control.apps.reproduction_format import fmt, fmt_rate, fmt_short, fmt_t, markdown_table
from dcv_control.apps.reproduction_metrics import (
    PairMetrics,
    Stats,
    affine_residual,
    crossing_amplitude,
    decimation_indices,
    eval_quadratic,
    fit_amplitude,
    pair_metrics,
    quadratic_in_amplitude,
    stats,
    tail_max_abs,
    tail_mean_ratio,
    time_below,
)
from dcv_control.apps.reproduction_model import ModelFacts, model_facts, paper_gain_check
from dcv_control.core.laws import law_class

if TYPE_CHECKING:
    from dcv_control.apps.runner import RunResult

__all__ = [
    "BASE_A_D",
    "CONTROLS",
    "DISTURBANCES",
    "K_BELOW",
    "K_SCAN",
    "PAPER",
    "SIGNS",
    "Case",
    "EnergyFit",
    "ModelFacts",
    "PairMetrics",
    "PaperClaims",
    "Plan",
    "ReproductionError",
    "SeedGroup",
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


# ----------------------------------------------------------------------------- runs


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


def run_cases(plan: Plan, cases: Iterable[Case]) -> dict[Case, Trace]:
    """Run the distinct ``cases`` (closed loops first) through the sweep engine.

    Cases with a row in ``plan.runs_dir`` are read back, not rerun.
    """
    from dcv_control.apps.sweep import SweepSpec, run_sweep
    from dcv_control.apps.sweep_store import read_series

    todo = sorted(set(cases), key=lambda c: (not law_class(c.control).needs_estimate, c))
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
