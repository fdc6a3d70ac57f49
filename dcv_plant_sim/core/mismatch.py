"""Model mismatch: a plant with parameters of its own, on its own grid, seen at the model's step.

The observer and the law run on the model's scenario; the plant may differ in what it
reads (:func:`~dcv_control.core.schema.plant_parameter_names`: its physics, delay,
disturbance, initial data, step, accelerometer noise), given as ``plant.<name>``
parameters (:data:`~dcv_control.core.schema.PLANT_SCHEMA`). One code path for every
runner: ``dcv-sim --plant-params``, ``dcv-sweep`` (``plant.model.*``), the ``plant_sim``
node (``dcv-run --plant-params``) and ``dcv-replay --closed-loop`` of such a bag:

- :func:`plant_overrides_from_files`: the values of ``--plant-params`` files as ``plant.*``;
- :func:`plant_scenario`: the plant's scenario from flattened parameters with ``plant.*``;
- :func:`plant_grid_scenario`: its delay rounded to whole steps of its own grid;
- :class:`ZeroOrderHold`: the plant sampled, and its force held, at the model's step.

Nothing here imports ROS.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

from dcv_control.core.config import (
    ConfigError,
    Scenario,
    check_known,
    check_scenario,
    plant_values,
    scenario_from_params,
)
from dcv_control.core.model import ModelError
from dcv_control.core.parameters import coerce
from dcv_control.core.schema import PLANT_PREFIX, SCHEMA, plant_parameter_names
from dcv_plant_sim.core.plant import Plant

__all__ = [
    "ZeroOrderHold",
    "plant_grid_scenario",
    "plant_overrides_from_files",
    "plant_scenario",
]


def plant_grid_scenario(scenario: Scenario) -> Scenario:
    """The plant's scenario with its delay rounded to a whole number of its own steps.

    A plant with other physics than the model (ML changes T0 and so the wave speed; L the
    travel time) has its own grid, N_p = round((L/c)_p / sim.dt), dt_p = (L/c)_p / N_p; its
    delay tau is rounded to n dt_p (error <= dt_p / 2) so that the grid exists. For the
    model's own physics this is the scenario itself.
    """
    travel = scenario.constants.travel_time
    n_cells = max(1, round(travel / scenario.sim.dt))
    dt_p = travel / n_cells
    tau = round(scenario.tau / dt_p) * dt_p
    if abs(tau - scenario.tau) <= 1e-12 * max(scenario.tau, 1.0):
        return scenario
    return replace(scenario, tau=tau)


def _differing(base: Mapping[str, Any], values: Mapping[str, Any]) -> str:
    """``plant.model.ML = 0.0, ...``: the plant's values that differ from the model's."""
    diff = [
        f"{PLANT_PREFIX}{k} = {v!r}"
        for k, v in values.items()
        if base.get(k, SCHEMA[k].default) != v
    ]
    return ", ".join(diff) or "the model's values"


def plant_scenario(
    params: Mapping[str, Any], *, adjust: Callable[[Scenario], Scenario] | None = None
) -> Scenario | None:
    """The plant's scenario: ``params`` (flattened, the model's) with its ``plant.*`` values
    on top, on the plant's own grid; None if ``params`` has no ``plant.*`` entry.

    Parameters
    ----------
    params : flattened parameters (dotted names) of the run, ``plant.<name>`` entries
        included (:data:`~dcv_control.core.schema.PLANT_SCHEMA`).
    adjust : applied to the plant's scenario before its grid is fixed (``dcv-sim``'s
        command-line overrides: ``--disturbance``, ``--seed``, ``--payload-sign``).

    Returns
    -------
    The plant's scenario (its ``sim.duration``, ``sim.mode``, ... are the model's; its
    ``controller.period`` is one of its steps: the loop's period is the model's), or None.

    Raises
    ------
    ConfigError, ModelError
        Naming the ``plant.*`` parameter (wrong type or range; physics or grid that the
        plant cannot run, with the plant's values that differ from the model's).
    """
    values = plant_values(params)
    if not values:
        return None
    base = {k: v for k, v in params.items() if not k.startswith(PLANT_PREFIX)}
    merged = base | values
    tau = float(coerce(SCHEMA["delay.tau"], merged.get("delay.tau", SCHEMA["delay.tau"].default)))
    dt = merged.get("sim.dt", SCHEMA["sim.dt"].default)
    # the grid exists for tau = 0 at any dt; the delay is rounded to it below
    merged |= {"delay.tau": 0.0, "controller.period": dt}
    try:
        scenario = replace(scenario_from_params(merged, validate=False), tau=tau)
        if adjust is not None:
            scenario = adjust(scenario)
        scenario = plant_grid_scenario(scenario)
        check_scenario(scenario, validate_gains=False)
    except (ConfigError, ModelError) as exc:
        cls = ConfigError if isinstance(exc, ConfigError) else ModelError
        raise cls(f"plant parameters ({_differing(base, values)}): {exc}") from None
    return scenario


def plant_overrides_from_files(
    model: Mapping[str, Any], files: Mapping[str, Any], where: str = "--plant-params"
) -> dict[str, Any]:
    """The values of ``--plant-params`` files (flattened, layered) as ``plant.*`` entries.

    A plant parameter (``model.ML``) becomes ``plant.model.ML``; a ``plant.*`` entry stays;
    a parameter the plant does not read (a gain, ``controller.*``, ``sim.duration``) is
    accepted if it equals the model's value (``model``: the run's flattened parameters),
    and refused otherwise: the observer and the law keep the model's.

    Raises
    ------
    ConfigError
        Naming the parameter (unknown, or not the plant's and different from the model's).
    """
    plant_names = set(plant_parameter_names())
    out: dict[str, Any] = {}
    for key, value in files.items():
        if key.startswith(PLANT_PREFIX):
            out[key] = value
        elif key in plant_names:
            out[PLANT_PREFIX + key] = value
        elif key not in SCHEMA:
            check_known({key: value})  # raises naming it (and the closest known name)
        elif model.get(key, SCHEMA[key].default) != value:
            raise ConfigError(
                f"{where}: parameter {key} = {value!r} is not read by the plant (the observer "
                f"and the law keep the model's {key} = {model.get(key, SCHEMA[key].default)!r})"
                f"; a plant file may set {', '.join(sorted(plant_names))}"
            )
    plant_values(out)  # type and range, naming plant.<name>
    return out


class ZeroOrderHold:
    """The plant seen at the model's step dt_m: sample and hold both ways.

    At model step k (t_k = k dt_m) the loop reads the plant's accelerometer at its current
    node (the plant node nearest t_k); the force U_k is held over the plant steps j with
    round(k dt_m / dt_p) <= j < round((k+1) dt_m / dt_p). With the same grid it is exactly
    one plant step per model step.

    Attributes
    ----------
    plant : the plant (its own grid, step dt_p = ``plant.dt``).
    dt_model : the model's step dt_m (s).
    ratio : dt_m / dt_p.
    k : model steps taken.
    """

    def __init__(self, plant: Plant, dt_model: float) -> None:
        self.plant = plant
        self.dt_model = float(dt_model)
        self.ratio = self.dt_model / plant.dt
        self.k = 0

    @property
    def t(self) -> float:
        """The model's time t_k = k dt_m (s): the clock of the loop's messages."""
        return self.k * self.dt_model

    def measurement(self) -> float:
        """The plant's accelerometer sample at its current node (m/s^2)."""
        return self.plant.measurement()

    def step(self, U: float) -> None:
        """Hold U (N) over the plant steps up to the model time t_{k+1}."""
        self.k += 1
        target = round(self.k * self.ratio)
        while self.plant.k < target:
            self.plant.step(U)
