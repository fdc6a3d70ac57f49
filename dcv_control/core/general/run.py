"""One offline run of a general system: plant, observer and law (``dcv-sim --system FILE``).

The roles of :mod:`dcv_control.core.general.roles` in one loop (``dcv-run --system`` holds
them in three nodes, the same calls in the same order). The plant
(:class:`dcv_control.core.general.plant.VectorPlant`, nominal: no disturbance
model), the observer (:class:`dcv_control.core.general.observer.VectorObserver`, fed
(C1 Y, C1 Y') delayed by tau) and the law (:class:`dcv_control.core.general.controller.
VectorController`), a new force every grid step. The summary keeps the DCV's keys where they
apply: ``cable_energy_initial_J``/``cable_energy_final_J`` are the PDE energy
``energy_density L / 4 int_0^1 (z^2 + w^2) dx`` (the file's ``run.energy_density``; for the
DCV with energy_density = rho this is
the cable's kinetic + potential energy in J, ``eq:5.3``; otherwise in the file's units), and
``observer_error_linf_final`` is the sup norm of the last estimate's error. Nothing here
imports ROS.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from dcv_control.core.general.controller import VectorEstimate
from dcv_control.core.general.plant import state_norm
from dcv_control.core.general.roles import (
    DEFAULT_OMEGA_C,
    PlantRole,
    default_cells,
    make_controller,
    make_observer,
    setup_from_file,
)
from dcv_control.core.general.system_file import SystemFile
from dcv_control.core.model import ModelError

__all__ = ["GENERAL_CONTROLS", "GeneralControl", "GeneralRun", "default_cells", "run_system"]

GeneralControl = Literal["paper", "full_state", "off"]
#: paper: observer + law; full_state: the law on the plant's state; off: U = 0.
GENERAL_CONTROLS: tuple[GeneralControl, ...] = ("paper", "full_state", "off")


@dataclass(frozen=True)
class GeneralRun:
    """Time series and headline numbers of one run (``summary`` is JSON-serialisable)."""

    t: np.ndarray
    force: np.ndarray
    state_norm: np.ndarray
    energy: np.ndarray
    observer_error: np.ndarray
    control: str
    wall_time_s: float
    n_delay: int

    def summary(self) -> dict[str, Any]:
        """The DCV summary's keys that apply to a general system, and a few of its own."""
        rate = None
        if self.t.size > 10 and np.all(self.state_norm > 0.0):
            half = self.t >= 0.5 * self.t[-1]
            rate = float(-np.polyfit(self.t[half], np.log(self.state_norm[half]), 1)[0])
        return {
            "status": 0,
            "message": "ok",
            "control_law": self.control,
            "t_end_s": float(self.t[-1]),
            "state_decay_rate_per_s": rate,
            "cable_energy_initial_J": float(self.energy[0]),
            "cable_energy_final_J": float(self.energy[-1]),
            "force_max_abs_N": float(np.max(np.abs(self.force))),
            "force_final_abs_N": float(abs(self.force[-1])),
            "observer_error_linf_final": (
                float(self.observer_error[-1]) if self.observer_error.size else None
            ),
            "n_delay_steps": self.n_delay,
            "real_time_factor": float(self.t[-1] / max(self.wall_time_s, 1e-12)),
        }


def _sup_error(a: VectorEstimate, b: VectorEstimate) -> float:
    parts = (a.X - b.X, a.Y - b.Y, a.z - b.z, a.w - b.w)
    return max(float(np.max(np.abs(p))) if p.size else 0.0 for p in parts)


def run_system(
    file: SystemFile,
    *,
    duration: float,
    control: GeneralControl = "paper",
    cells: int | None = None,
    omega_c: float = DEFAULT_OMEGA_C,
) -> GeneralRun:
    """Run the file's system from its initial data for ``duration`` s.

    Raises
    ------
    ModelError
        If duration or cells is not positive, the control is unknown, or a design step
        refuses the system (naming the condition).
    """
    if control not in GENERAL_CONTROLS:
        raise ModelError(f"control = {control!r} must be one of {GENERAL_CONTROLS}")
    setup = setup_from_file(file, duration=duration, cells=cells)
    if cells is not None and int(cells) < 4:
        raise ModelError(f"cells = {cells} must be >= 4")
    plant = PlantRole(setup)
    law = make_controller(setup, omega_c) if control != "off" else None
    observer = make_observer(setup) if control == "paper" else None
    steps, N = setup.steps, setup.N
    out = {k: np.empty(steps + 1) for k in ("force", "norm", "energy")}
    errors: list[float] = []
    start = time.perf_counter()
    for k in range(steps + 1):
        st = plant.state
        out["norm"][k] = state_norm(st, N)
        out["energy"][k] = plant.energy()
        U = 0.0
        if observer is not None and law is not None:
            est = observer.update(plant.arriving())
            errors.append(_sup_error(st, est))
            U = law.force(est)
            observer.advance(U)
        elif law is not None:
            U = law.force(st)
        out["force"][k] = U
        if k < steps:
            plant.step(U)
    return GeneralRun(
        t=np.arange(steps + 1) * setup.dt,
        force=out["force"],
        state_norm=out["norm"],
        energy=out["energy"],
        observer_error=np.array(errors),
        control=control,
        wall_time_s=time.perf_counter() - start,
        n_delay=setup.n_delay,
    )
