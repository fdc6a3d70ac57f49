"""The plant's optional sensors behind one seam, chosen by ``sim.sensors``.

``sim.sensors`` is a comma-separated list of names in the registry :data:`SENSORS`
("" = none: the accelerometer alone, the paper's). The base class and the checklist for
adding a sensor are in :class:`~dcv_plant_sim.core.sensors.base.Sensor`.
"""

from __future__ import annotations

from dcv_control.core.config import Scenario
from dcv_control.core.plugins import load_plugins, resolve_class
from dcv_plant_sim.core.sensors.base import Sensor
from dcv_plant_sim.core.truth_view import PlantBackendError

__all__ = ["SENSORS", "Sensor", "make_sensors", "register_sensor", "sensor_names"]

#: ``sim.sensors`` entry -> "module:Class" of its sensor.
SENSORS: dict[str, str] = {
    "crane_state": "dcv_plant_sim.core.sensors.crane_state:CraneStateSensor",
    "position_fix": "dcv_plant_sim.core.sensors.position_fix:PositionFixSensor",
}


def register_sensor(name: str, path: str) -> None:
    """Register the sensor class at ``path`` ("module:Class") as ``sim.sensors`` ``name``."""
    if not name.isidentifier() or path.count(":") != 1:
        raise PlantBackendError(f"sensor {name!r} at {path!r}: need an identifier and module:Class")
    SENSORS[name] = path


def sensor_names() -> tuple[str, ...]:
    """Every registered sensor name (plugins loaded)."""
    load_plugins()
    return tuple(sorted(SENSORS))


def _sensor_class(name: str) -> type[Sensor]:
    path = SENSORS.get(name)
    if path is None:
        known = ", ".join(repr(n) for n in sensor_names())
        raise PlantBackendError(f"sim.sensors names {name!r}, no known sensor; known: {known}")
    cls: type[Sensor] = resolve_class(path, Sensor, f"sim.sensors entry {name!r}")
    return cls


def make_sensors(scenario: Scenario, dt: float) -> tuple[Sensor, ...]:
    """The sensors ``scenario.sim.sensors`` lists, in its order (each at most once)."""
    load_plugins()
    names = [n.strip() for n in scenario.sim.sensors.split(",") if n.strip()]
    if len(set(names)) != len(names):
        raise PlantBackendError(f"sim.sensors = {scenario.sim.sensors!r} lists a sensor twice")
    return tuple(_sensor_class(n)(scenario, dt) for n in names)
