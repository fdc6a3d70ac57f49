"""One run of a general system split in its three roles: plant, observer, law.

``dcv-sim --system FILE`` (:func:`dcv_control.core.general.run.run_system`) holds the three
in one loop; ``dcv-run --system FILE`` holds one in each node (``dcv_control.ros.general``,
thin shells around these classes). Both make the same calls in the same order, so they give
the same numbers:

at step k (t_k = k dt)::

    sample = plant.arriving()            # (y, y')(t_k - tau), None while k < n_delay
    est = observer.update(sample)        # the estimate at t_k
    U = law.force(est)                   # the force over [t_k, t_k+1)
    observer.advance(U); plant.step(U)

Over DDS the plant publishes ``arriving()`` and the force it held over the previous step
in one message per step, the observer runs ``advance`` then ``update`` on it, the
controller ``force``. :class:`GeneralSetup` fixes the grid (N, dt, n_delay) and the number
of steps from the file, the duration and the cells, once for all three. Nothing here
imports ROS.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dcv_control.core.general.controller import VectorController, VectorEstimate
from dcv_control.core.general.observer import VectorObserver
from dcv_control.core.general.plant import VectorPlant
from dcv_control.core.general.system_file import SystemFile, load_system_file
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.model import ModelError

__all__ = [
    "DEFAULT_OMEGA_C",
    "GeneralSetup",
    "PlantRole",
    "Sample",
    "default_cells",
    "make_controller",
    "make_observer",
    "setup_from_file",
]

#: The law's filter cut-off (rad/s) of dcv-sim --system and the nodes.
DEFAULT_OMEGA_C = 30.0
#: A delayed measurement (y, y') = (C1 Y, C1 Y')(t - tau).
Sample = tuple[float, float]


def default_cells(file: SystemFile, dt_nominal: float = 1.0e-3) -> int:
    """N with dt = 1/(N q1) closest to ``dt_nominal`` (s) (the DCV: 2028), at least 16."""
    return max(16, round(1.0 / (file.system.q1 * dt_nominal)))


@dataclass(frozen=True)
class GeneralSetup:
    """The grid and the length of one run of a file.

    Attributes
    ----------
    file : the loaded system file.
    N : cells; dt = 1 / (N q1) (s); n_delay = round(tau / dt) steps.
    steps : steps of the run, round(duration / dt) >= 1 (forces 0 .. steps - 1 are held).
    """

    file: SystemFile
    N: int
    dt: float
    n_delay: int
    steps: int

    @property
    def grid(self) -> CharacteristicGrid:
        """The characteristic grid the law's design uses."""
        s = self.file.system
        tau = self.n_delay * self.dt
        return CharacteristicGrid(
            N=self.N,
            dt=self.dt,
            dx=1.0 / self.N,
            n_delay=self.n_delay,
            tau=tau,
            tau_requested=s.tau,
        )

    @property
    def t_end(self) -> float:
        """The last step's time steps dt (s)."""
        return self.steps * self.dt


def setup_from_file(
    file: SystemFile | str | Path, *, duration: float, cells: int | None = None
) -> GeneralSetup:
    """The run's grid from a file (loaded if a path), ``duration`` (s) and ``cells``
    (None or 0: :func:`default_cells`).

    Raises
    ------
    ModelError
        If duration is not positive or cells < 4 (and the file's own errors, by name).
    """
    loaded = file if isinstance(file, SystemFile) else load_system_file(file)
    if not (math.isfinite(duration) and duration > 0.0):
        raise ModelError(f"duration = {duration!r} s must be positive")
    N = default_cells(loaded) if not cells else int(cells)
    if N < 4:
        raise ModelError(f"cells = {N} must be >= 4")
    dt = 1.0 / (N * loaded.system.q1)
    return GeneralSetup(
        file=loaded,
        N=N,
        dt=dt,
        n_delay=round(loaded.system.tau / dt),
        steps=max(1, round(duration / dt)),
    )


class PlantRole:
    """The vector plant from the file's initial data and its delayed output line.

    :meth:`arriving` is the sample that arrives at the current step k: (y, y') of step
    k - n_delay, None while k < n_delay.
    """

    def __init__(self, setup: GeneralSetup) -> None:
        self.setup = setup
        s = setup.file.system
        self.plant = VectorPlant(s, setup.N, setup.file.initial.state(setup.N))
        self._c1, self._a1, self._b1 = s.C1[0], s.A1, s.B1[:, 0]
        self._line: deque[Sample] = deque(maxlen=setup.n_delay + 1)
        self._wq = np.full(setup.N + 1, 1.0 / setup.N)
        self._wq[0] = self._wq[-1] = 0.5 / setup.N
        self.k = 0
        self._measure()

    @property
    def state(self) -> VectorEstimate:
        """The plant's state at t_k."""
        return self.plant.state

    @property
    def t(self) -> float:
        """t_k = k dt (s)."""
        return self.k * self.setup.dt

    def _measure(self) -> None:
        st = self.plant.state
        y = float(self._c1 @ st.Y)
        ydot = float(self._c1 @ (self._a1 @ st.Y + self._b1 * st.z[-1]))
        self._line.append((y, ydot))

    def arriving(self) -> Sample | None:
        """(y, y')(t_k - tau), taken n_delay steps ago; None while k < n_delay."""
        if self.k < self.setup.n_delay:
            return None
        return self._line[0]

    def energy(self) -> float:
        """The PDE energy ``energy_density L / 4 int (z^2 + w^2)`` (trapezoid)."""
        st, f = self.plant.state, self.setup.file
        return f.energy_density * f.system.length / 4.0 * float(self._wq @ (st.z**2 + st.w**2))

    def step(self, U: float) -> None:
        """Hold U over [t_k, t_k+1)."""
        self.plant.step(U)
        self.k += 1
        self._measure()


def make_controller(setup: GeneralSetup, omega_c: float = DEFAULT_OMEGA_C) -> VectorController:
    """The law of the file's gains on the run's grid."""
    f = setup.file
    return VectorController(f.system, setup.grid, f.gains, omega_c=omega_c)


def make_observer(setup: GeneralSetup) -> VectorObserver:
    """The observer of the file's gains, zero initial estimate."""
    f = setup.file
    return VectorObserver(f.system, f.gains, setup.N, setup.n_delay)
