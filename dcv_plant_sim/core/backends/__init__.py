"""Plant backends behind one seam, chosen by the ``sim.plant`` parameter.

The registry is :data:`dcv_control.core.plant_backends.PLANT_BACKENDS` (name ->
"module:Class"); :func:`make_plant` imports the selected backend's module only then. The
base class and the checklist for adding a backend are in
:class:`~dcv_plant_sim.core.backends.base.PlantBackend`.
"""

from __future__ import annotations

from dcv_control.core.config import Scenario
from dcv_control.core.plant_backends import DEFAULT_PLANT, plant_backend_names, plant_backend_path
from dcv_control.core.plugins import resolve_class
from dcv_plant_sim.core.backends.base import (
    CraneDrive,
    PeriodOutput,
    PlantBackend,
    PlantBackendError,
    TruthView,
)

__all__ = [
    "DEFAULT_PLANT",
    "CraneDrive",
    "PeriodOutput",
    "PlantBackend",
    "PlantBackendError",
    "TruthView",
    "backend_class",
    "make_plant",
    "plant_backend_names",
]


def backend_class(name: str) -> type[PlantBackend]:
    """The backend class registered as ``sim.plant: name`` (PlantBackendError naming the
    known ones otherwise)."""
    try:
        path = plant_backend_path(name)
    except ValueError as exc:
        raise PlantBackendError(str(exc)) from None
    cls: type[PlantBackend] = resolve_class(path, PlantBackend, f"sim.plant = {name!r}")
    return cls


def make_plant(model: Scenario, plant: Scenario | None = None) -> PlantBackend:
    """The backend of ``(plant or model).sim.plant`` for the model ``model`` and the plant's
    own scenario ``plant`` (None: the model's)."""
    name = (plant if plant is not None else model).sim.plant
    return backend_class(name)(model, plant)
