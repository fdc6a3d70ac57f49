"""Validation figures of a plant backend (``dcv-plant-check``, ``docs/plant_validation.md``).

Each figure is measured on the backend the scenario selects (``sim.plant``), through the
plant seam only (the crane force in, the truth out), so the linear plant and MoorDyn are
measured by the same code:

- :func:`travel_time`: a smooth lateral pulse of the crane (a cos^2 bump of displacement,
  ``PULSE_WIDTH_S`` long, ``PULSE_HEIGHT_M`` high, driven by the force M0 b'' + d0 b'); its
  transit time to the payload is the lag maximising the cross-correlation of the crane
  velocity with the payload acceleration (the wave's slope at the payload end), refined by
  a parabola through the peak; on the linear plant close to L/c;
- :func:`first_mode`: the free system (U = 0) started with the first string mode's velocity
  u_t = a sin(pi x / L) (z = 2a sin, w = 0); the frequency of its modal velocity, the
  projection of u_t = (z + w)/2 on sin(pi x / L), by zero crossings;
- :func:`swing_mode`: the same free system with d0 = d_L = 0, started with the crane and
  the payload moving apart (w = 2 v cos: X = v, Y = -v); the frequency of b_L - b0 by zero
  crossings over at least three periods;
- :func:`forced_response`: b_L and b0 at 5, 10, 20, 40 s after U = 1e6 N held for 5 s,
  from rest;
- :func:`current_offsets`: the settled lateral payload offset b_L - b0 in a current, the
  crane held: on MoorDyn the equilibrium of ``initial.settled`` (a trim solve of the
  lumped-mass line, then a damped settling run with the crane held by a stiff PD force,
  ``dcv_plant_sim/core/backends/moordyn_settle.py``); on another backend a settling run
  with the crane held and the payload's damping set to the critical damping of its
  pendulum mode (a static figure: damping does not move the equilibrium)
  (:func:`settled_offsets`); on the linear plant the taut string's static deflection
  under the same Morison drag, in closed form (its own run in the current, the drag
  linearised about it, settles there: ``dcv_plant_sim/core/current_load.py``).

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.config import Scenario
from dcv_control.core.schema_plant import CurrentConfig
from dcv_plant_sim.core.backends import PlantBackend, make_plant
from dcv_plant_sim.core.truth import truth_tension

__all__ = [
    "FORCED_TIMES_S",
    "HYDRO_OFF",
    "NEUTRAL_DIAMETER_M",
    "PULSE_HEIGHT_M",
    "PULSE_WIDTH_S",
    "VALIDATION_BASE",
    "current_offsets",
    "damping_effect",
    "first_mode",
    "forced_response",
    "plant_figures",
    "settled_offsets",
    "still",
    "swing_mode",
    "tensions",
    "travel_time",
    "zero_crossing_frequency",
]

#: The validation's plant: the passive sign (MoorDyn's physics), no paper disturbance.
VALIDATION_BASE: dict[str, object] = {"model.payload_sign": "passive", "disturbance.enabled": False}
#: The diameter (m) whose displaced water is the cable's own 8.02 kg/m: 1024 pi d^2 / 4 =
#: 8.02, a neutrally buoyant cable of uniform tension (the linear model's).
NEUTRAL_DIAMETER_M = math.sqrt(4.0 * 8.02 / (1024.0 * math.pi))
#: MoorDyn's added mass and drag off (cable and payload): with the neutral diameter, the
#: plant the linear model describes.
HYDRO_OFF: dict[str, object] = {
    "hydro.cable_ca_normal": 0.0,
    "hydro.cable_cd_normal": 0.0,
    "hydro.payload_cd": 0.0,
    "hydro.payload_ca": 0.0,
}

FloatArray = NDArray[np.float64]

PULSE_WIDTH_S = 1.0
PULSE_HEIGHT_M = 2.0e-3
FORCED_TIMES_S = (5.0, 10.0, 20.0, 40.0)
FORCED_U_N = 1.0e6
FORCED_HOLD_S = 5.0


def still(scenario: Scenario, **initial: float) -> Scenario:
    """The scenario at rest in still water (no disturbance, no current), with the initial
    amplitudes ``initial`` (``z_amplitude``, ``w_amplitude``; default 0), its clock from
    t = 0 (``sim.start_time`` relabels time only; the figures read the plant's t)."""
    init = replace(
        scenario.initial,
        z_amplitude=initial.get("z_amplitude", 0.0),
        w_amplitude=initial.get("w_amplitude", 0.0),
        b0=0.0,
        bL=0.0,
    )
    dist = replace(scenario.disturbance, enabled=False)
    sim = replace(scenario.sim, start_time=0.0)
    return replace(scenario, initial=init, disturbance=dist, current=CurrentConfig(), sim=sim)


def _run(
    scenario: Scenario,
    duration: float,
    force: Callable[[PlantBackend], float],
    sample: Callable[[PlantBackend], Sequence[float]],
    every: int = 1,
) -> tuple[FloatArray, FloatArray]:
    """Run the scenario's backend for ``duration`` s under ``force(plant)``; the times and
    ``sample(plant)`` rows every ``every`` steps (from t = 0)."""
    plant = make_plant(scenario)
    n = round(duration / plant.dt)
    times, rows = [], []
    try:
        for k in range(n + 1):
            if k % every == 0:
                times.append(plant.t)
                rows.append(list(sample(plant)))
            if k < n:
                plant.step(force(plant))
    finally:
        close = getattr(plant, "close", None)
        if close is not None:
            close()
    return np.asarray(times), np.asarray(rows)


def zero_crossing_frequency(t: FloatArray, x: FloatArray, skip: int = 1) -> float:
    """Frequency (Hz) of ``x(t)`` from its zero crossings (linear interpolation), the
    first ``skip`` crossings left out; nan with fewer than 3 left."""
    s = np.sign(x)
    idx = np.flatnonzero(s[:-1] * s[1:] < 0)
    tc = t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])
    tc = tc[skip:]
    if tc.size < 3:
        return math.nan
    return float((tc.size - 1) / (2.0 * (tc[-1] - tc[0])))


def travel_time(scenario: Scenario) -> float:
    """The pulse's transit time crane -> payload (s) (module docstring)."""
    sc = still(scenario)
    ph = sc.physical
    w, h = PULSE_WIDTH_S, PULSE_HEIGHT_M
    om = 2.0 * math.pi / w

    def force(plant: PlantBackend) -> float:
        t = plant.t + 0.5 * plant.dt
        if t >= w:
            return 0.0
        # b = h sin^2(pi t / w) = h (1 - cos(om t)) / 2
        vel = 0.5 * h * om * math.sin(om * t)
        acc = 0.5 * h * om * om * math.cos(om * t)
        return ph.M0 * acc + ph.d0 * vel

    duration = max(6.0 * sc.constants.travel_time, 3.0) + 3.0 * w
    t, rows = _run(sc, duration, force, lambda p: (p.truth.X, p.truth.payload_acceleration))
    crane, payload = rows[:, 0], rows[:, 1]
    dt = float(t[1] - t[0])
    corr = np.correlate(payload, crane, mode="full")[crane.size - 1 :]
    i = int(np.argmax(np.abs(corr)))
    if 0 < i < corr.size - 1:
        a, b, c = np.abs(corr[i - 1 : i + 2])
        i_f = i + 0.5 * (a - c) / (a - 2.0 * b + c)
    else:
        i_f = float(i)
    return float(i_f * dt)


def _modal_velocity(plant: PlantBackend) -> tuple[float]:
    z, w = plant.truth.z, plant.truth.w
    s = np.linspace(0.0, 1.0, z.size)
    ut = 0.5 * (z + w)
    return (float(np.trapezoid(ut * np.sin(np.pi * s), s)),)


def first_mode(scenario: Scenario, amplitude: float = 0.02, duration: float = 24.0) -> float:
    """Lowest oscillatory lateral mode of the free system (Hz): u_t(x, 0) = ``amplitude``
    sin(pi x / L) (m/s), U = 0; zero crossings of the modal velocity."""
    sc = still(scenario, z_amplitude=2.0 * amplitude)
    every = max(1, round(0.01 / sc.grid.dt))
    t, rows = _run(sc, duration, lambda p: 0.0, _modal_velocity, every)
    return zero_crossing_frequency(t, rows[:, 0])


def swing_mode(scenario: Scenario, speed: float = 0.1, periods: float = 3.5) -> float:
    """Crane-payload swing frequency (Hz) with d0 = d_L = 0, started with X = ``speed``,
    Y = -``speed`` (m/s); zero crossings of b_L - b0 over ``periods`` estimated periods."""
    phys = replace(scenario.physical, d0=0.0, d_L=0.0)
    sc = still(replace(scenario, physical=phys), w_amplitude=2.0 * speed)
    ph = sc.physical
    # the estimate: two masses on the string's lateral stiffness T0 / L
    mu = ph.M0 * ph.ML / (ph.M0 + ph.ML)
    period = 2.0 * math.pi * math.sqrt(mu * ph.L / sc.constants.T0)
    every = max(1, round(0.05 / sc.grid.dt))
    rel = lambda p: (p.truth.b_L - p.truth.b0,)  # noqa: E731
    t, rows = _run(sc, periods * period * 1.4, lambda p: 0.0, rel, every)
    return zero_crossing_frequency(t, rows[:, 0], skip=0)


def forced_response(scenario: Scenario) -> dict[str, list[float]]:
    """b_L and b0 (m) at ``FORCED_TIMES_S`` after U = 1e6 N held for 5 s from rest."""
    sc = still(scenario)
    force = lambda p: FORCED_U_N if p.t + 0.5 * p.dt < FORCED_HOLD_S else 0.0  # noqa: E731
    every = max(1, round(0.01 / sc.grid.dt))
    t, rows = _run(sc, FORCED_TIMES_S[-1], force, lambda p: (p.truth.b_L, p.truth.b0), every)
    out: dict[str, list[float]] = {"t_s": list(FORCED_TIMES_S), "b_L_m": [], "b0_m": []}
    for ts in FORCED_TIMES_S:
        out["b_L_m"].append(float(np.interp(ts, t, rows[:, 0])))
        out["b0_m"].append(float(np.interp(ts, t, rows[:, 1])))
    return out


def forced_series(scenario: Scenario) -> tuple[FloatArray, FloatArray]:
    """The forced run's times (s) and b_L (m) on [0, 40] s (every 10 ms)."""
    sc = still(scenario)
    force = lambda p: FORCED_U_N if p.t + 0.5 * p.dt < FORCED_HOLD_S else 0.0  # noqa: E731
    every = max(1, round(0.01 / sc.grid.dt))
    t, rows = _run(sc, FORCED_TIMES_S[-1], force, lambda p: (p.truth.b_L,), every)
    return t, rows[:, 0]


def tensions(scenario: Scenario) -> tuple[float, float]:
    """Still-water tension at the crane and at the payload (N): the ends of
    ``/dcv/truth/tension`` at t = 0."""
    sc = still(scenario)
    plant = make_plant(sc)
    try:
        values = truth_tension(plant.truth, plant.scenario)[1]
        return float(values[0]), float(values[-1])
    finally:
        close = getattr(plant, "close", None)
        if close is not None:
            close()


def _linear_offset(scenario: Scenario, speed: float) -> float:
    """The taut string's static payload offset (m) under the Morison drag of a current of
    surface speed ``speed``: (F_L L + int_0^L x f(x) dx) / T0, the crane held at 0."""
    from dcv_plant_sim.core.backends.moordyn_model import CableSetup, current_velocity

    sc = replace(scenario, current=replace(scenario.current, speed=speed, ramp_time=0.0))
    setup = CableSetup.from_scenario(sc)
    ph, hy = sc.physical, sc.hydro
    x = np.linspace(0.0, ph.L, 2001)
    vel = current_velocity(sc, x, 0.0)[0]
    drag = np.linalg.norm(vel, axis=1) * vel[:, 0]  # |v| v_x: the drag's lateral part
    f = 0.5 * ph.rho_s * hy.cable_cd_normal * setup.diameter * drag
    F_L = 0.5 * ph.rho_s * setup.payload_cda * drag[-1]
    moment = float(np.trapezoid(x * f, x))
    return float((F_L * ph.L + moment) / sc.constants.T0)


def _moordyn_offset(scenario: Scenario, speed: float) -> float:
    """The MoorDyn plant's equilibrium offset (m) in a current of surface speed ``speed``:
    the trim and settling run of ``initial.settled`` (crane held; cached)."""
    from dcv_plant_sim.core.backends.moordyn_plant import MoorDynPlant
    from dcv_plant_sim.core.backends.moordyn_settle import settled_state

    sc = replace(scenario, current=replace(scenario.current, speed=speed, ramp_time=0.0))
    pos = settled_state(sc, sc, MoorDynPlant)["pos"]
    return float(pos[-1, 0] - pos[0, 0])


def current_offsets(
    scenario: Scenario, speeds: Sequence[float], settle_s: float = 200.0
) -> dict[str, float]:
    """Surface current speed (m/s, as text) -> settled lateral payload offset b_L - b0 (m),
    the crane held (module docstring)."""
    base = still(scenario)
    if base.sim.plant == "linear":
        return {f"{v:g}": _linear_offset(base, v) for v in speeds}
    if base.sim.plant == "moordyn":
        return {f"{v:g}": _moordyn_offset(base, v) for v in speeds}
    return settled_offsets(scenario, speeds, settle_s)


def settled_offsets(
    scenario: Scenario, speeds: Sequence[float], settle_s: float = 200.0
) -> dict[str, float]:
    """The settled b_L - b0 (m) of a run of the scenario's backend in each current, the
    crane held by a stiff PD force and the payload damped critically (module docstring)."""
    out: dict[str, float] = {}
    base = still(scenario)
    ph = base.physical
    volume = math.pi / 4.0 * ph.D_c**2 * ph.h_c
    mass = ph.ML + base.hydro.payload_ca * ph.rho_s * volume
    d_crit = 2.0 * math.sqrt(base.constants.T0 / ph.L * mass)
    kp = ph.M0 * 4.0  # the crane held: a 2 rad/s PD loop on it
    kd = ph.M0 * 3.6

    def hold(plant: PlantBackend) -> float:
        return -kp * plant.truth.b0 - kd * plant.truth.X

    for v in speeds:
        cur = replace(base.current, speed=float(v), direction=scenario.current.direction)
        sc = replace(base, current=cur, physical=replace(ph, d_L=d_crit))
        every = max(1, round(0.1 / sc.grid.dt))
        _, rows = _run(sc, settle_s, hold, lambda p: (p.truth.b_L - p.truth.b0,), every)
        out[f"{v:g}"] = float(rows[-1, 0])
    return out


def damping_effect(scenario: Scenario) -> dict[str, float]:
    """What the paper's d_c does to the figures of the scenario's backend: the relative
    change of the travel time and of the first mode from d_c = 0 to the scenario's d_c, and
    the largest change of the forced b_L on [0, 40] s over its largest value (-). MoorDyn
    has no element for d_c; these are the figures its absence moves on the linear plant."""
    off = replace(scenario, physical=replace(scenario.physical, d_c=0.0))
    _, b_on = forced_series(scenario)
    _, b_off = forced_series(off)
    return {
        "travel_time": travel_time(scenario) / travel_time(off) - 1.0,
        "first_mode": first_mode(scenario) / first_mode(off) - 1.0,
        "forced_b_L": float(np.max(np.abs(b_on - b_off)) / np.max(np.abs(b_off))),
    }


def plant_figures(scenario: Scenario, speeds: Sequence[float] = (0.5, 1.0)) -> dict[str, object]:
    """Every figure of ``dcv-plant-check`` for the scenario's backend."""
    top, bottom = tensions(scenario)
    return {
        "plant": scenario.sim.plant,
        "payload_sign": scenario.payload_sign,
        "travel_time_s": travel_time(scenario),
        "first_mode_hz": first_mode(scenario),
        "swing_mode_hz": swing_mode(scenario),
        "tension_top_N": top,
        "tension_payload_N": bottom,
        "current_offset_m": current_offsets(scenario, speeds),
        "forced_response_m": forced_response(scenario),
    }
