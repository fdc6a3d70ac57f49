"""The model's numbers the reproduction report quotes (:class:`ModelFacts`, computed
from the scenario, none typed) and the paper's gain set tried for each payload sign."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from dcv_control.apps.reproduction_cases import SIGNS, Case, Plan
from dcv_control.core.model import PAPER_GAINS

if TYPE_CHECKING:
    from dcv_control.core.config import Scenario

__all__ = ["ModelFacts", "model_facts", "paper_gain_check"]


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
