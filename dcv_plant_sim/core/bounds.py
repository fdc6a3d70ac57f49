"""Resource bounds of a run, checked before anything is allocated.

``dcv-sim`` keeps six doubles per step in memory and every program builds kernel
tables of (N+1)^2 doubles for the grid of ``sim.dt``; a duration of 1e12 s or a
tiny ``sim.dt`` would ask for petabytes and fail deep inside numpy. Bag stamps are
``builtin_interfaces/Time`` (int32 seconds), which bounds the duration too. And initial
data so large that the initial state is not finite (``initial.z_amplitude: 1e300``:
its energy overflows) cannot be simulated. :func:`check_run_resources` refuses all of
these with a message naming the parameter and the bound.
"""

from __future__ import annotations

import math
import os

import numpy as np

from dcv_control.core.config import ConfigError, Scenario

#: Bytes per step that ``dcv-sim`` keeps in memory (t, X, Y, b_L, energy, force).
BYTES_PER_STEP = 6 * 8
#: (N+1)^2 double tables the observer and controller kernels hold at once (upper bound).
KERNEL_TABLES = 8
#: Largest simulation time a bag stamp holds (int32 seconds of builtin_interfaces/Time).
MAX_STAMP_S = float(2**31 - 1)


class ResourceError(ConfigError):
    """A run would need more memory or time range than there is, or starts non-finite."""


def physical_memory_bytes() -> int:
    """Physical memory of this machine (bytes; 4 GiB if the system does not say)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 4 << 30


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def check_run_resources(
    scenario: Scenario, duration: float | None = None, *, memory_bytes: int | None = None
) -> int:
    """Refuse a run whose steps x grid need more memory than the machine has.

    Parameters
    ----------
    scenario
        The validated scenario.
    duration
        Run length (s); default ``scenario.sim.duration``.
    memory_bytes
        The bound (default :func:`physical_memory_bytes`).

    Returns
    -------
    int
        The number of steps of the run.

    Raises
    ------
    ResourceError
        Naming ``sim.duration``, ``sim.dt`` or ``initial.*`` and the bound.
    """
    t_end = scenario.sim.duration if duration is None else float(duration)
    if not (math.isfinite(t_end) and 0.0 < t_end <= MAX_STAMP_S):
        raise ResourceError(
            f"parameter sim.duration = {t_end!r} s must lie in (0, {MAX_STAMP_S:.0f}] "
            "(bag stamps hold int32 seconds)"
        )
    limit = physical_memory_bytes() if memory_bytes is None else memory_bytes
    grid = scenario.grid
    steps = round(t_end / grid.dt)
    grid_bytes = KERNEL_TABLES * 8 * (grid.N + 1) ** 2
    if grid_bytes > limit:
        raise ResourceError(
            f"parameter sim.dt = {scenario.sim.dt!r} s gives a grid of N = {grid.N} cells whose "
            f"kernel tables need about {_gib(grid_bytes)}, more than the {_gib(limit)} of "
            "memory here; use a larger sim.dt"
        )
    step_bytes = BYTES_PER_STEP * (steps + 1)
    if step_bytes + grid_bytes > limit:
        most = (limit - grid_bytes) / BYTES_PER_STEP * grid.dt
        raise ResourceError(
            f"parameter sim.duration = {t_end!r} s is {steps} steps of {grid.dt:.6g} s, "
            f"about {_gib(step_bytes + grid_bytes)} of memory, more than the {_gib(limit)} "
            f"here; at most about {most:.4g} s with this sim.dt"
        )
    check_initial_state(scenario)
    return steps


def check_initial_state(scenario: Scenario) -> None:
    """The initial data give a finite state and cable energy (checked without the plant).

    z = a_z sin(pi x/L), w = a_w cos(pi x/L): the energy (rho/4) int (z^2 + w^2) dx is
    evaluated in floating point, as the plant does, so an amplitude whose square
    overflows is refused.
    """
    ini = scenario.initial
    rho, length = scenario.physical.rho, scenario.physical.L
    with np.errstate(over="ignore", invalid="ignore"):
        for name in ("z_amplitude", "w_amplitude"):
            value = float(getattr(ini, name))
            energy = np.float64(rho) / 4.0 * np.float64(value) ** 2 * np.float64(length)
            if not (math.isfinite(value) and np.isfinite(energy)):
                raise ResourceError(
                    f"parameter initial.{name} = {value!r} gives a non-finite initial state "
                    f"(energy rho/4 a^2 L overflows); |initial.{name}| must stay below about "
                    f"{math.sqrt(np.finfo(np.float64).max / (rho * length)):.3g}"
                )
