"""The control-law seam: the base class every crane force law derives from.

A law maps a state estimate at node time t_k to the crane force U_k (N) held over
[t_k, t_k + dt). It is built once per design (kernels, weights: the expensive part) from a
:class:`LawContext`, and then costs O(N) per :meth:`ControlLaw.force` call.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar

from dcv_control.core.crane_limits import CraneLimits
from dcv_control.core.estimate import EstimateLike
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.model import Gains, ModelError, SandwichedSystem
from dcv_control.core.parameters import ParameterSpec, ParameterValue

__all__ = ["SAFE_FORCE", "ControlLaw", "LawContext", "LawError"]

#: The force sent instead of a non-finite one (N): no crane force for that step.
SAFE_FORCE = 0.0


class LawError(ModelError):
    """A control law cannot be built or run: unknown name, bad parameter, bad estimate."""


@dataclass(frozen=True)
class LawContext:
    """What a law is designed from, built once and handed down.

    Parameters
    ----------
    system : sandwiched-system coefficients the law (and the observer) assume.
    grid : characteristic grid of the estimate (N cells, step dt).
    gains : the observer's L0, L1 and the paper law's F0, F1.
    values : every ``controller``-scope parameter by dotted name (``controller.saturation``,
        the law's own parameters), checked against the schema.
    period_steps : the control period in grid steps m (``controller.period``): ``force`` is
        called once per period and its result held over m dt.
    crane : the crane drive's limits (``crane.*``): ``controller.saturation`` 0 takes
        ``crane.force_max``; a constrained law designs on all four.
    """

    system: SandwichedSystem
    grid: CharacteristicGrid
    gains: Gains
    values: Mapping[str, ParameterValue]
    period_steps: int = 1
    crane: CraneLimits = field(default_factory=CraneLimits)

    @property
    def period(self) -> float:
        """The control period m dt (s): the time between two calls of ``force``."""
        return self.period_steps * self.grid.dt

    def value(self, name: str) -> float:
        """A numeric parameter as a float (``LawError`` if it is absent)."""
        if name not in self.values:
            raise LawError(f"parameter {name} is not set for this law")
        return float(self.values[name])


class ControlLaw(ABC):
    """Base class of the crane force laws (the pattern of scipy's ``OdeSolver``).

    To add a law:

    1. Write one module in ``dcv_control/core/laws/`` with a subclass that sets
       :attr:`name` (the ``controller.law`` value), :attr:`parameters` (its own
       :class:`~dcv_control.core.parameters.ParameterSpec`, prefixed by the law's name,
       e.g. ``positioning.q_b``; ``tunable=("controller",)`` for live-tunable ones) and
       implements ``__init__(context)`` (the design: validate, solve, precompose weight
       vectors) and :meth:`_force` (O(N): the raw force of the estimate). The template
       :meth:`force` checks the estimate, calls it, replaces a non-finite force by
       :data:`SAFE_FORCE` and clips to ``controller.saturation`` (both counted); a law
       never clips or counts itself.
    2. Add the class to ``LAWS`` in ``dcv_control/core/laws/__init__.py`` (the registry; from
       outside the package, ``register_law`` in a module named by ``DCV_PLUGINS``). The schema, the
       nodes (``controller.law``), ``dcv-sim --control``, ``dcv-replay`` and the docs pick
       it up from there.
    3. Test it: its design (eigenvalues, residuals), the closed loop through
       :class:`~dcv_control.core.loop.ClosedLoop`, and its parameter errors.

    Override :meth:`reset`, :meth:`diagnostics`, :meth:`design_key`, :meth:`screen` and
    :meth:`carry_state_from` when the defaults do not fit.
    """

    #: The ``controller.law`` value that selects this law.
    name: ClassVar[str]
    #: The law's own parameters (``controller.saturation`` and ``controller.law`` are
    #: common to all laws and live in the schema).
    parameters: ClassVar[tuple[ParameterSpec, ...]] = ()
    #: Whether the law reads a state estimate (False: the loop runs no observer for it).
    needs_estimate: ClassVar[bool] = True
    #: Whether the law's design reads the paper's gains F0, F1 (then a scenario's gains are
    #: checked against the paper's Hurwitz and kernel conditions before a run).
    designs_on_gains: ClassVar[bool] = False

    def __init__(self, context: LawContext) -> None:
        self.context = context
        saturation = context.value("controller.saturation")
        if not (math.isfinite(saturation) and saturation >= 0.0):
            raise LawError(f"controller.saturation = {saturation!r} must be >= 0 N (0 = off)")
        if saturation == 0.0:  # the law's bound defaults to the drive's
            saturation = context.crane.bound("force_max") or 0.0
        #: |U| limit (N), or None for no limit.
        self.saturation = saturation if saturation > 0.0 else None
        self.steps = 0
        self.saturated_count = 0
        self.nonfinite_count = 0

    def force(self, est: EstimateLike) -> float:
        """U_k (N) from the estimate at t_k, finite and within the saturation; advances the
        law's internal state by one control period (``context.period``).

        Raises
        ------
        LawError
            If the law reads an estimate and its z, w do not have the N + 1 nodes of the
            design's grid.
        """
        if self.needs_estimate:
            n = self.context.grid.N + 1
            if est.z.shape[0] != n or est.w.shape[0] != n:
                raise LawError(
                    f"estimate has {est.z.shape[0]}/{est.w.shape[0]} nodes; "
                    f"the design of law {self.name!r} expects {n}"
                )
        return self.limit(self._force(est))

    @abstractmethod
    def _force(self, est: EstimateLike) -> float:
        """The law's raw force U_k (N) from the estimate at t_k (the template :meth:`force`
        checks, clips and counts it); advances the law's state by one control period."""

    def limit(self, U: float) -> float:
        """Count the step; ``SAFE_FORCE`` for a non-finite ``U``; clip to the saturation."""
        self.steps += 1
        if not math.isfinite(U):
            self.nonfinite_count += 1
            return SAFE_FORCE
        sat = self.saturation
        if sat is not None and abs(U) > sat:
            self.saturated_count += 1
            return math.copysign(sat, U)
        return float(U)

    def reset(self) -> None:
        """Zero the internal state (filters, integrators) and the counters."""
        self.steps = self.saturated_count = self.nonfinite_count = 0

    def diagnostics(self) -> dict[str, ParameterValue]:
        """Figures for ``/diagnostics`` and summaries (name -> value)."""
        return {
            "law": self.name,
            "steps": self.steps,
            "saturated_steps": self.saturated_count,
            "nonfinite_forces": self.nonfinite_count,
        }

    @classmethod
    def tunable_names(cls) -> tuple[str, ...]:
        """The law's parameters a running controller node accepts changes of."""
        return tuple(p.name for p in cls.parameters if "controller" in p.tunable)

    @classmethod
    def screen(cls, context: LawContext) -> None:
        """Cheap checks of a live change before the background build (raise LawError or
        ModelError naming the parameter). Default: none."""
        return None

    def screen_live(self, wanted: Mapping[str, ParameterValue]) -> None:
        """Checks of a live change that need this running design (raise LawError naming the
        parameter); ``wanted`` holds the requested values. Default: none."""
        return None

    def carry_state_from(self, other: ControlLaw) -> None:
        """Take over the internal state of the law this one replaces (live swap). Default:
        nothing to carry."""
        return None
