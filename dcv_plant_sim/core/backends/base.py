"""The plant seam: the base class every plant backend derives from.

A backend is the physical plant seen at the model's step dt (the loop's clock: the
observer's grid step): at each node time t_k = k dt it gives the accelerometer sample that
arrives then, takes the crane force the controller commanded over [t_k, t_{k+1}), turns it
into the force the crane applies (its :class:`CraneDrive`), and exposes the truth: crane
and payload velocity and position, the payload acceleration, the cable's Riemann variables
z, w on its own nodes (z = u_t - c u_x, w = u_t + c u_x, the model's wave speed c) and
its energy. Everything downstream (truth topics, the estimate error, full-state feedback,
the recorded batch) reads only this.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.config import Scenario
from dcv_control.core.measurement import Measurement
from dcv_plant_sim.core.backends.crane_drive import CraneDrive, make_drive
from dcv_plant_sim.core.sensors import make_sensors
from dcv_plant_sim.core.sensors.accelerometer import AccelerometerModel
from dcv_plant_sim.core.truth_view import PlantBackendError, TruthView

__all__ = [
    "CraneDrive",
    "PeriodOutput",
    "PlantBackend",
    "PlantBackendError",
    "TruthView",
]

FloatArray = NDArray[np.float64]


@dataclass
class PeriodOutput:
    """What :meth:`PlantBackend.advance` produced over the steps it took.

    ``samples[i]`` is the accelerometer sample arriving at the node time after step i,
    ``applied[i]`` the force held over step i (N), ``measurements`` the other sensors'
    readings that arrived then, ``k_end`` the model step reached.
    """

    k_end: int
    samples: list[float] = field(default_factory=list)
    applied: list[float] = field(default_factory=list)
    measurements: list[Measurement] = field(default_factory=list)


class PlantBackend(ABC):
    """Base class of the plant backends (the pattern of scipy's ``OdeSolver``).

    Parameters
    ----------
    model : the design model's scenario: its grid step dt is the loop's step.
    plant : the plant's own scenario (model mismatch, ``plant.*`` parameters; the
        backend's physics, delay, disturbance, initial data), None: the model's.

    To add a backend:

    1. Write one module in ``dcv_plant_sim/core/backends/`` with a subclass that sets
       :attr:`name` (the ``sim.plant`` value) and implements :meth:`_advance` (one model
       step under the applied force), :meth:`measurement` (the accelerometer sample that
       arrives at t_k) and :attr:`truth` (a :class:`TruthView` at t_k); its ``__init__``
       takes ``(model, plant)`` (what :meth:`reset` builds it from again). Its physical
       parameters belong to the one schema (``dcv_control/core/schema.py``), read from
       ``plant`` (a scenario); validate them in ``__init__`` and raise
       :class:`PlantBackendError` naming the parameter and the bound.
    2. Add one line to ``PLANT_BACKENDS`` in ``dcv_control/core/plant_backends.py``
       (``"name": "module:Class"``), or call ``register_plant_backend`` from a module named
       by ``DCV_PLUGINS``. ``dcv-sim --plant``, ``dcv-run --plant``, plant_sim, ``dcv-sweep``
       (``--vary sim.plant=...``) and ``dcv-replay --closed-loop`` pick it up from there.
    3. Test it: against an analytic reference, a convergence study, and a run through
       ``dcv-sim`` and the nodes (``test/test_plant_seam.py`` shows the pattern).
    """

    #: The ``sim.plant`` value that selects this backend.
    name: ClassVar[str]

    def __init__(self, model: Scenario, plant: Scenario | None = None) -> None:
        self._built_from = (model, plant)
        self.model = model
        self.scenario = plant if plant is not None else model
        #: The loop's step (s): the model's grid step.
        self.dt = float(model.grid.dt)
        #: The run's first instant (s, ``sim.start_time``): the clock starts there.
        self.start_time = float(model.sim.start_time)
        #: Model steps taken.
        self.k = 0
        #: The crane drive (``crane.*`` limits of the plant's scenario; none: a hold).
        self.drive = make_drive(self.scenario, self.dt)
        #: The optional sensors of ``sim.sensors`` (the accelerometer is :meth:`measurement`).
        self.sensors = make_sensors(self.scenario, self.dt)
        self._arrived: tuple[int, list[Measurement]] = (-1, [])
        #: The accelerometer's errors (``accelerometer.*``), applied to :meth:`measurement`.
        self.accelerometer = AccelerometerModel(self.scenario, self.dt)
        self._sensed: tuple[int, float] = (-1, 0.0)
        self._sensing = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Wrap a backend's own :meth:`measurement` (the ideal channel) in the
        accelerometer's errors: every backend, plugins included, gets them."""
        super().__init_subclass__(**kwargs)
        raw = cls.__dict__.get("measurement")
        if raw is None or getattr(raw, "_with_errors", False):
            return

        @functools.wraps(raw)
        def measurement(self: PlantBackend) -> float:
            return self._sensed_sample(raw)

        measurement._with_errors = True  # type: ignore[attr-defined]
        cls.measurement = measurement  # type: ignore[method-assign]

    def _sensed_sample(self, raw: Any) -> float:
        """The ideal sample of ``raw`` with the accelerometer's errors, drawn once per step
        (the same value on a second call at the same step); the identity when ideal."""
        if not self.accelerometer.active or self._sensing:
            return float(raw(self))
        if self._sensed[0] != self.k:
            self._sensing = True
            try:
                ideal = float(raw(self))
            finally:
                self._sensing = False
            self._sensed = (self.k, self.accelerometer.apply(ideal))
        return self._sensed[1]

    def reset(self) -> None:
        """Back to the initial data at k = 0: the backend as built from its scenarios (its
        sensors' random streams start again)."""
        type(self).__init__(self, *self._built_from)

    @property
    def t(self) -> float:
        """The model's time t_k = start_time + k dt (s): the clock of the loop's messages."""
        return self.start_time + self.k * self.dt

    @property
    def last_force(self) -> float:
        """The force applied over the last step (N; 0 before the first)."""
        return self.drive.applied

    @property
    @abstractmethod
    def truth(self) -> TruthView:
        """The truth at the current node time."""

    @abstractmethod
    def measurement(self) -> float:
        """The accelerometer sample arriving at t_k (m/s^2)."""

    def measurements(self) -> Sequence[Measurement]:
        """The optional sensors' readings arriving at t_k (each sensor asked once per step;
        the same list on a second call at the same step). A sensor runs on the time since
        the run's start (its schedule); its readings carry the run's clock."""
        if not self.sensors:
            return ()
        if self._arrived[0] != self.k:
            truth, t, t0 = self.truth, self.k * self.dt, self.start_time
            arrived = [m for s in self.sensors for m in s.observe(truth, t)]
            if t0:
                arrived = [
                    replace(m, sample_time=t0 + m.sample_time, arrival_time=t0 + m.arrival_time)
                    for m in arrived
                ]
            self._arrived = (self.k, arrived)
        return self._arrived[1]

    @abstractmethod
    def _advance(self, U: float) -> None:
        """One model step t_k -> t_{k+1} under the applied force ``U`` (N)."""

    def step(self, commanded: float) -> float:
        """One model step under the commanded force; returns the applied force (N)."""
        drive = self.drive
        if drive.limited:
            truth = self.truth
            U = drive.apply(commanded, truth.X, truth.b0)
            self._advance(U)
            truth = self.truth
            drive.observe(truth.X, truth.b0)
        else:
            U = drive.apply(commanded, self.truth.X)
            self._advance(U)
        self.k += 1
        return U

    def advance(self, commanded: float, steps: int) -> PeriodOutput:
        """``steps`` model steps under one commanded force (a control period): the samples
        that arrived and the forces applied."""
        if int(steps) != steps or steps < 0:
            raise PlantBackendError(f"steps = {steps!r} must be a whole number >= 0")
        out = PeriodOutput(self.k)
        for _ in range(int(steps)):
            out.applied.append(self.step(commanded))
            out.samples.append(self.measurement())
            out.measurements.extend(self.measurements())
        out.k_end = self.k
        return out

    @property
    def X(self) -> float:
        """Crane velocity (m/s): with Y, z, w the backend is a full-state estimate."""
        return self.truth.X

    @property
    def Y(self) -> float:
        """Payload velocity (m/s)."""
        return self.truth.Y

    @property
    def z(self) -> FloatArray:
        """z on the plant's nodes (m/s)."""
        return self.truth.z

    @property
    def w(self) -> FloatArray:
        """w on the plant's nodes (m/s)."""
        return self.truth.w

    @property
    def series_every(self) -> int:
        """Model steps between a run's samples of the cable's energy and state norm
        (``dcv_control.apps.runner``): 1, every step; a backend whose field reads are
        costly samples them less often (they are plotted and fitted over seconds)."""
        return 1

    @property
    def round_trip_s(self) -> float:
        """2 L / c (s), the window of the decay-rate fit (the model's wave speed)."""
        sc = self.scenario
        return 2.0 * sc.physical.L / sc.constants.wave_speed

    def diagnostics(self) -> dict[str, str | int]:
        """Figures of the backend for ``/diagnostics``: its name and cable nodes."""
        return {
            "plant_backend": self.name,
            "plant_cells": int(self.truth.z.size - 1),
            **self.drive.diagnostics(),
        }

    def metadata(self) -> dict[str, str]:
        """What a bag records of the backend beside the scenario (``custom_data``):
        :meth:`describe` of the scenarios it was built from."""
        return type(self).describe(*self._built_from)

    @classmethod
    def describe(cls, model: Scenario, plant: Scenario | None = None) -> dict[str, str]:
        """What a bag records of the backend the scenarios select, without building it
        (dcv-run's recorder, whose plant runs in another process): its name; a backend
        adds what its parameters do not say (``plant_backend.*``)."""
        return {"plant_backend": cls.name}
