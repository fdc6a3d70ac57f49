"""``sim.plant: linear`` — the exact characteristic plant of the design model (the paper's).

:class:`dcv_plant_sim.core.plant.Plant` (the lateral string with uniform tension, the
characteristic-grid step) on the plant's own grid, seen at the model's step through a
:class:`~dcv_plant_sim.core.mismatch.ZeroOrderHold`. Model mismatch is its property: the
plant scenario (``plant.*`` parameters) may differ from the model's in physics, delay,
disturbance, initial data and step; with the model's own scenario it is one plant step per
model step, the numbers of the design model itself.
"""

from __future__ import annotations

from typing import ClassVar

from dcv_control.core.config import Scenario
from dcv_plant_sim.core.backends.base import PlantBackend, TruthView
from dcv_plant_sim.core.current import has_current
from dcv_plant_sim.core.mismatch import ZeroOrderHold, plant_grid_scenario
from dcv_plant_sim.core.plant import Plant

__all__ = ["LinearPlant"]


class LinearPlant(PlantBackend):
    """The characteristic-grid plant behind a zero-order hold at the model's step.

    Parameters
    ----------
    model, plant : as :class:`~dcv_plant_sim.core.backends.base.PlantBackend`.
    track_displacement : integrate u(x, t) too (one O(N) update per step; the truth
        topics do not need it).
    """

    name: ClassVar[str] = "linear"

    def __init__(
        self, model: Scenario, plant: Scenario | None = None, *, track_displacement: bool = False
    ) -> None:
        super().__init__(model, plant)
        self.plant = Plant(
            plant_grid_scenario(self.scenario), track_displacement=track_displacement
        )
        self.scenario = self.plant.scenario
        self.hold = ZeroOrderHold(self.plant, self.dt)

    @property
    def truth(self) -> TruthView:
        """The characteristic plant itself (its node nearest t_k)."""
        return self.plant

    @property
    def round_trip_s(self) -> float:
        """2 N dt (s) of the plant's own grid."""
        return 2.0 * self.plant.grid.N * self.plant.dt

    def diagnostics(self) -> dict[str, str | int]:
        """The name, the cells and the step of the plant's own grid."""
        return super().diagnostics() | {"plant_dt_s": f"{self.plant.dt:.9g}"}

    @classmethod
    def describe(cls, model: Scenario, plant: Scenario | None = None) -> dict[str, str]:
        """The backend; in a current, how it takes it (``current.*`` in the scenario)."""
        out = {"plant_backend": cls.name}
        if has_current(plant if plant is not None else model):
            out["plant_backend.current"] = "Morison drag linearised about the current"
        return out

    def measurement(self) -> float:
        """The plant's delayed accelerometer at its node nearest t_k (m/s^2)."""
        return self.hold.measurement()

    def _advance(self, U: float) -> None:
        self.hold.step(U)
