"""``controller.law: paper`` — the output-feedback law of Wang & Krstic, Section 4.

A thin adapter of :class:`dcv_control.core.controller.Controller` (kernels, target
system, low-pass filter, ``eq:w``) to the :class:`~dcv_control.core.laws.base.ControlLaw` seam. Its
gains are ``gains.L0``, ``gains.L1``, ``gains.F0``, ``gains.F1`` (the paper's names); its
own parameter is the filter cut-off ``controller.filter_omega_c``. The controller (scipy,
numba kernels) is imported when a law is built, not when the registry is imported.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, ClassVar

from dcv_control.core.estimate import EstimateLike
from dcv_control.core.laws.base import ControlLaw, LawContext, LawError
from dcv_control.core.model import design_matrices, validate_design
from dcv_control.core.parameters import ParameterSpec, ParameterValue

if TYPE_CHECKING:
    from dcv_control.core.controller import Controller

__all__ = ["SCREEN_CELLS", "PaperLaw"]

#: Cells of the quick kernel solve that screens a live gain change (a coarse grid: quick).
SCREEN_CELLS = 256


class PaperLaw(ControlLaw):
    """U = -F0 Z^ - (1/B0) (Omega * g): the paper's law (``docs/controller.md``)."""

    name: ClassVar[str] = "paper"
    designs_on_gains: ClassVar[bool] = True
    parameters: ClassVar[tuple[ParameterSpec, ...]] = (
        ParameterSpec(
            "controller.filter_omega_c",
            0.0,
            "rad/s",
            "cut-off of the paper law's low-pass Omega; 0 = automatic (30 rad/s if eq:w holds)",
            bounds=(0.0, math.inf),
            scope="controller",
            tunable=("controller",),
        ),
    )

    def __init__(self, context: LawContext) -> None:
        from dcv_control.core.controller import Controller, LowPassSpec  # the heavy part

        super().__init__(context)
        wc = context.value("controller.filter_omega_c")
        self.controller: Controller = Controller(
            context.system,
            context.grid,
            context.gains,
            filter=LowPassSpec(omega_c=wc) if wc > 0.0 else None,
            saturation=self.saturation,
            period=context.period,
        )

    def _force(self, est: EstimateLike) -> float:
        """The paper law's force (non-finite -> 0 N and the filter reset, then the clip: the
        controller clips inside its filter loop, so the template's clip finds nothing)."""
        return self.controller.force(est)

    def reset(self) -> None:
        super().reset()
        self.controller.reset()

    def diagnostics(self) -> dict[str, ParameterValue]:
        d = self.controller.diagnostics
        return {
            "law": self.name,
            "steps": d.steps,
            "saturated_steps": d.saturated_count,
            "nonfinite_forces": d.nonfinite_count,
            "M_max": d.M_max,
            "omega_c": d.omega_c,
            "eq_w_holds": d.eq_w.holds,
            "kernel_solve_s": float(d.kernel_solve_time),
        }

    @classmethod
    def tunable_names(cls) -> tuple[str, ...]:
        """The paper's four gains enter the kernels and the target: all are tunable."""
        return ("gains.L0", "gains.L1", "gains.F0", "gains.F1", *super().tunable_names())

    @classmethod
    def screen(cls, context: LawContext) -> None:
        """Model checks and a coarse kernel solve of a live change (ModelError's message)."""
        from dcv_control.core.controller import KERNEL_RESIDUAL_LIMIT
        from dcv_control.core.controller_kernels import kernel_residuals, solve_controller_kernels

        system, gains = context.system, context.gains
        try:
            validate_design(system, gains)
        except LawError:
            raise
        except ValueError as exc:
            raise LawError(f"gains rejected: {exc}") from exc
        kern = solve_controller_kernels(system, gains, SCREEN_CELLS)
        worst = max(kernel_residuals(kern).values())
        if not (math.isfinite(worst) and worst <= KERNEL_RESIDUAL_LIMIT):
            raise LawError(
                f"gains rejected: controller kernels for F1 = {float(gains.F1[0, 0]):.6g} are "
                f"not usable (relative residual {worst:.3g} > {KERNEL_RESIDUAL_LIMIT:g} on a "
                f"{SCREEN_CELLS}-cell solve; use a moderate F1)"
            )

    def screen_live(self, wanted: Mapping[str, ParameterValue]) -> None:
        """A new filter cut-off is checked against ``eq:w`` with this design's M_max."""
        wc = float(wanted.get("controller.filter_omega_c", 0.0))
        if wc > 0.0 and wc != self.context.values.get("controller.filter_omega_c"):
            self.check_filter(wc)

    def check_filter(self, omega_c: float) -> None:
        """``eq:w`` at a requested cut-off with this design's M_max (LawError if it fails)."""
        from dcv_control.core.controller import check_eq_w

        d = self.controller.diagnostics
        mats = design_matrices(self.context.system, self.context.gains)
        eqw = check_eq_w(
            d.M_max,
            float(mats.Ahat0[0, 0]),
            float(self.context.system.C0[0, 0]),
            omega_c,
            self.controller.zeta,
        )
        if not eqw.holds:
            raise LawError(
                f"controller.filter_omega_c = {omega_c} rad/s violates eq:w (margin "
                f"{eqw.margin:.3g} < 1 at {eqw.omega_worst:.3g} rad/s, M_max = {d.M_max:.4g})"
            )

    def carry_state_from(self, other: ControlLaw) -> None:
        """The low-pass state is carried over (output continuity at a live swap)."""
        if isinstance(other, PaperLaw):
            self.controller._xf[:] = other.controller._xf
