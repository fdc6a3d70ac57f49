"""``dcv-replay BAG``: re-run the observer and controller on a recorded bag; what-if tuning.

A bag recorded by ``dcv-sim`` or ``dcv-run`` holds the measurement stream
``/dcv/payload/accel`` (sensor_msgs/Imu, stamp t_k - tau, ``linear_acceleration.x`` =
a_k) and the force stream ``/dcv/crane/force`` (geometry_msgs/WrenchStamped, stamp t_k,
``force.x`` = U_k), and its scenario: the flattened parameters in ``metadata.yaml``
``custom_data`` (see :func:`scenario_custom_data`). ``dcv-replay`` runs a fresh
:class:`~dcv_control.core.observer.Observer` and :class:`~dcv_control.core.controller.Controller`
on that data, with the recorded parameters (the forces are then reproduced; the maximum
absolute and relative differences are reported) or with changed ones
(``--set L1=0.2``, ``--set F0=9e5``, ``--params FILE``): "what would this controller
have done".

Two modes
---------
**Open-loop replay** (default). The recorded samples a_0 .. a_{K-1} are fed in order to
the observer; the loop of the runner becomes::

    est   = observer.update(a_k)          # recorded measurement
    U'_k  = controller.force(est)         # the replayed controller's force
    observer.advance(U_k or U'_k)         # --observer-input recorded | replayed

The plant is not simulated: the measurements are those the plant produced under the
*recorded* forces U_k. ``--observer-input recorded`` (the default) advances the observer
with U_k, the force that really acted; the observer then stays consistent with the
measurements (its estimate of the recorded state converges as its gains L0, L1 dictate)
and U'_k is the force the replayed controller would command *in the recorded state*,
reported beside U_k. ``--observer-input replayed`` advances it with U'_k, what a
deployed observer would believe was applied; with changed gains the observer's model then
disagrees with the measurements (they reflect U_k, not U'_k) and the estimate is biased
by the difference. It is offered to show that sensitivity, not as a prediction. With
the recorded parameters both choices give the same numbers (U'_k = U_k). The grid (dt,
tau, N) must stay as recorded: the samples are on it.

**Closed-loop replay** (``--closed-loop``). The plant is re-simulated from the bag's
scenario with the (changed) parameters by the offline runner
(:func:`dcv_control.apps.runner.run_scenario`, same loop, same numbers), for the
recorded number of steps; U'_k is the new closed loop's force. Its response (b_L, cable
energy) is in the result. Any parameter may change here, including the grid. A bag of a
mismatched plant (``dcv-sim``/``dcv-run --plant-params``) records the plant's own values
(``plant.*`` custom_data): the plant is re-simulated with them (its other values follow the
replayed model's, as in the recorded run), on its own grid, and the recorded forces are
reproduced; ``--params`` files may hold ``plant.*`` entries too. The open-loop replay of
such a bag needs no plant: its samples are at the model's steps.

A force message the recorder lost (``dcv-run --mode processes`` may miss the first) is
bridged: the observer is advanced with U'_k there and the step is not compared
(``force_missing_steps``). The accelerometer stream must be complete.

Same bag and same flags give identical numbers (the replay is deterministic). With no
flags the recorded forces are reproduced (acceptance: max |U' - U| <= 1e-9 max |U|);
a replay with the recorded parameters that misses this returns status 1.

``--out NEWBAG`` writes the replay as a new bag (refused if the path exists), same
topics and layouts. Open loop: every message of the source bag is copied in order with
its timestamp, except ``/dcv/crane/force`` (the replayed U'_k) and
``/dcv/observer/state`` (the replayed estimate at the same steps); the truth topics
stay those of the recorded plant (driven by U_k). Closed loop: the runner's bag of the
new run. Its ``custom_data`` holds the replayed scenario and ``dcv.replay.*`` keys.

Nothing here imports ROS.
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.config import (
    Scenario,
    load_params_files,
    scenario_from_params,
)
from dcv_control.core.laws import DEFAULT_LAW, law_class, law_names
from dcv_control.core.loop import ClosedLoop
from dcv_control.core.schema import PLANT_PREFIX, PLANT_SCHEMA
from dcv_control.io import topics, wire
from dcv_control.io.scenario_record import (
    CONSTANT_FORCE_KEY,
    CONTROL_KEY,
    SCENARIO_FORMAT_KEY,
    ScenarioRecordError,
    encode_value,
    parameter_defaults,
    params_from_custom_data,
    parse_value,
    scenario_custom_data,
    scenario_params,
)
from dcv_plant_sim.core.mismatch import plant_scenario

FloatArray = NDArray[np.float64]
ObserverInput = Literal["recorded", "replayed"]

#: Acceptance of a replay with the recorded parameters: max |U' - U| / max |U|.
DEFAULT_TOLERANCE = 1.0e-9
#: Short names accepted by ``--set`` besides the dotted parameter names.
GAIN_ALIASES = {name: f"gains.{name}" for name in ("L0", "L1", "F0", "F1")}
#: Parameters that define the grid the recorded samples are on (fixed in open loop).
_GRID_FIELDS = ("N", "dt", "n_delay")


class ReplayError(ScenarioRecordError):
    """A replay could not be set up: bad bag, option, ``--set`` entry or output path."""


def resolve_name(name: str) -> str:
    """``--set`` name -> dotted parameter name (``L1`` -> ``gains.L1``, ``ML`` -> ``model.ML``).

    Raises
    ------
    ReplayError
        If the name is unknown (with the closest known name) or ambiguous.
    """
    defaults = parameter_defaults()
    if name in defaults or name in PLANT_SCHEMA:  # plant.model.ML: the plant's own (closed loop)
        return name
    if name in GAIN_ALIASES:
        return GAIN_ALIASES[name]
    tails = [k for k in defaults if k.rsplit(".", 1)[-1] == name]
    if len(tails) == 1:
        return tails[0]
    if len(tails) > 1:
        raise ReplayError(f"--set {name}: ambiguous parameter name; one of {', '.join(tails)}")
    tails = [k.rsplit(".", 1)[-1] for k in defaults]
    close = (  # a case slip first, then the gains: L2 -> L1, not the cable length L
        [t for t in [*GAIN_ALIASES, *tails] if t.lower() == name.lower()]
        or difflib.get_close_matches(name, list(GAIN_ALIASES), n=1, cutoff=0.5)
        or difflib.get_close_matches(name, tails, n=1)
        or difflib.get_close_matches(name, list(defaults), n=1)
    )
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise ReplayError(f"--set {name}: unknown parameter {name!r}{hint}")


def parse_set(entries: Sequence[str] | Mapping[str, Any]) -> dict[str, Any]:
    """``["L1=0.2", "F0=9e5"]`` (or a mapping) -> ``{"gains.L1": 0.2, "gains.F0": 9e5}``.

    Values are read as the parameter's type; the model checks run later, on the scenario.

    Raises
    ------
    ReplayError
        Naming the entry: not ``NAME=VALUE``, unknown name, value of the wrong type.
    """
    items: list[tuple[str, Any]] = []
    if isinstance(entries, Mapping):
        items = list(entries.items())
    else:
        for entry in entries:
            name, sep, value = str(entry).partition("=")
            if not sep or not name.strip():
                raise ReplayError(f"--set {entry!r} must be NAME=VALUE (e.g. L1=0.2)")
            items.append((name.strip(), value))
    defaults = parameter_defaults() | {k: s.default for k, s in PLANT_SCHEMA.items()}
    out: dict[str, Any] = {}
    for name, value in items:
        key = resolve_name(name)
        text = value if isinstance(value, str) else encode_value(value)
        try:
            out[key] = parse_value(key, text, defaults[key], f"--set {name}={text}")
        except ScenarioRecordError as exc:
            raise ReplayError(str(exc)) from None
    return out


# --------------------------------------------------------------------------- the bag


@dataclass
class RecordedStreams:
    """The measurement and force streams of a bag, one entry per step k = 0..K-1.

    Attributes
    ----------
    accel : a_k, ``linear_acceleration.x`` of the Imu stamped t_k - tau (m/s^2).
    force : U_k, ``force.x`` of the wrench stamped t_k (N); NaN where the bag has none.
    estimate_steps : steps at which the bag holds an ``/dcv/observer/state`` message.
    custom : the bag's ``custom_data``.
    warnings : notes (streams of different lengths, unclean bag...).
    """

    accel: FloatArray
    force: FloatArray
    estimate_steps: set[int]
    custom: dict[str, Any]
    warnings: list[str] = field(default_factory=list)


def _checked_metadata(bag: Path) -> dict[str, Any]:
    """The bag's metadata, checked like ``dcv-analyze`` does (ReplayError if bad)."""
    from dcv_control.apps.analyze import AnalysisError, _bag_metadata

    try:
        return _bag_metadata(bag)
    except AnalysisError as exc:
        raise ReplayError(str(exc)) from None


def read_custom_data(bag: str | os.PathLike[str]) -> dict[str, Any]:
    """``custom_data`` of a bag's ``metadata.yaml`` (checked like ``dcv-analyze`` does)."""
    info = _checked_metadata(Path(bag))
    custom = info.get("custom_data") or {}
    return dict(custom) if isinstance(custom, dict) else {}


def _step_of(ns: int, dt_ns: float) -> int:
    return round(ns / dt_ns)


def _contiguous(steps: dict[int, float], what: str, bag: Path) -> int:
    """Number of steps 0..K-1 present without a gap."""
    k = 0
    while k in steps:
        k += 1
    extra = [s for s in steps if s >= k]
    if extra:
        raise ReplayError(
            f"bag {str(bag)!r}: {what} has a gap: step {k} is missing, "
            f"{len(extra)} later samples follow"
        )
    return k


def _add_batch(
    batch: wire.AccelBatch, accel: dict[int, float], applied: dict[int, float], bag: Path
) -> None:
    """The samples and applied forces of one batch into the per-step maps."""
    for i, a in enumerate(batch.samples):
        k = batch.k_sample + i
        if k in accel:
            raise ReplayError(
                f"bag {str(bag)!r}: {topics.ACCEL_BATCH.name} has two samples at step {k}"
            )
        accel[k] = a
    for i, u in enumerate(batch.forces):
        applied[batch.k_force + i] = u


def read_streams(bag: str | os.PathLike[str], scenario: Scenario) -> RecordedStreams:
    """Read the accelerometer and force streams of ``bag`` onto the grid of ``scenario``.

    Steps come from the header stamps: k = round((stamp + tau) / dt) for the Imu,
    k = round(stamp / dt) for the wrench (tau, dt of the grid, as the runner stamps them);
    a ``/dcv/payload/accel_batch`` gives its steps explicitly. The force stream is the
    force applied over each step (the batches' forces) if the bag has batches, else the
    recorded ``/dcv/crane/force`` (one per step in bags made before the control period).

    Raises
    ------
    ReplayError
        If the bag cannot be read, lacks either stream, or a stream has duplicate or
        missing steps.
    """
    from dcv_control.apps.analyze import iter_messages, metadata_types

    path = Path(bag)
    custom = read_custom_data(path)
    grid = scenario.grid
    dt_ns = grid.dt * wire.NS_PER_S
    tau_ns = wire.seconds_to_ns(grid.tau)
    accel: dict[int, float] = {}
    force: dict[int, float] = {}
    applied: dict[int, float] = {}
    est_steps: set[int] = set()
    warnings: list[str] = []
    wanted = {topics.ACCEL.name, topics.ACCEL_BATCH.name, topics.FORCE.name, topics.ESTIMATE.name}
    topic = ""
    info = _checked_metadata(path)
    types = metadata_types(info)
    try:
        for topic, raw in iter_messages(path, info, warnings, wanted):
            if topic == topics.ACCEL.name:
                sample = wire.decode_imu(raw)
                k = _step_of(sample.stamp_ns + tau_ns, dt_ns)
                if k in accel:
                    raise ReplayError(f"bag {str(path)!r}: {topic} has two samples at step {k}")
                accel[k] = sample.accel_x
            elif topic == topics.ACCEL_BATCH.name:
                _add_batch(wire.decode_accel_batch(raw, types[topic]), accel, applied, path)
            elif topic == topics.FORCE.name:
                stamp, fx = wire.decode_wrench(raw)
                k = _step_of(stamp, dt_ns)
                if k in force:
                    raise ReplayError(f"bag {str(path)!r}: {topic} has two forces at step {k}")
                force[k] = fx
            else:
                data = wire.layout_vector(types[topic], raw)
                if data.size:
                    est_steps.add(round(float(data[0]) / grid.dt))
    except ReplayError:
        raise
    except wire.WireError as exc:
        raise ReplayError(f"bag {str(path)!r}: corrupt {topic} message: {exc}") from exc
    except Exception as exc:  # rosbags ReaderError, OSError ...
        raise ReplayError(f"bag {str(path)!r} cannot be read: {type(exc).__name__}: {exc}") from exc
    if applied:
        force = applied
    if not accel:
        raise ReplayError(
            f"bag {str(path)!r} has no {topics.ACCEL.name} messages: nothing to replay"
        )
    if not force:
        raise ReplayError(
            f"bag {str(path)!r} has no {topics.FORCE.name} messages: replay needs the "
            "recorded force stream (to advance the observer and to compare with)"
        )
    n_delay = grid.n_delay
    if accel and min(accel) == n_delay and not any(k < n_delay for k in accel):
        accel.update(dict.fromkeys(range(n_delay), 0.0))  # Imu: nothing taken before t = 0
    K = _contiguous(accel, topics.ACCEL.name, path)
    if K == 0:
        raise ReplayError(f"bag {str(path)!r}: {topics.ACCEL.name} does not start at step 0")
    missing = [k for k in range(K) if k not in force]
    if missing:
        shown = ", ".join(str(k) for k in missing[:5]) + (", ..." if len(missing) > 5 else "")
        warnings.append(
            f"{topics.FORCE.name} lacks {len(missing)} of {K} steps ({shown}): there the "
            "observer is advanced with the replayed force and the step is not compared"
        )
    later = sum(1 for k in force if not 0 <= k < K)
    if later:
        warnings.append(
            f"{later} {topics.FORCE.name} messages after the last accelerometer step are ignored"
        )
    return RecordedStreams(
        accel=np.array([accel[k] for k in range(K)], dtype=np.float64),
        force=np.array([force.get(k, math.nan) for k in range(K)], dtype=np.float64),
        estimate_steps={k for k in est_steps if 0 <= k < K},
        custom=custom,
        warnings=warnings,
    )


# --------------------------------------------------------------------------- result


@dataclass
class ReplayResult:
    """Outcome of one replay.

    Attributes
    ----------
    status : 0 ok; 1 if a replay with the recorded parameters did not reproduce the
        recorded forces within ``tolerance``, or a force was not finite.
    message : one line on the outcome.
    mode : ``"open-loop"`` or ``"closed-loop"``.
    observer_input : ``"recorded"`` / ``"replayed"`` (open loop), None (closed loop).
    bag, out : the source bag and the bag written (None).
    overrides : parameters that differ from the bag's scenario (name -> (recorded, replayed)).
    expect_reproduction : True when the replay uses the recorded scenario and controller.
    t : node times t_k (s), k = 0..K-1.
    accel : the recorded measurement samples a_k.
    recorded_force, replayed_force : U_k (NaN where the bag has none) and U'_k (N).
    max_abs_diff, rel_diff : max |U' - U| and that over max |U| (inf if U = 0 and U' != 0).
    estimate_X, estimate_Y, estimate_bL : the replayed observer's estimate (open loop).
    b_L, cable_energy : the re-simulated plant at t_0..t_K (closed loop).
    recorded_control : the recorded run's control (``paper``, ``off``, ``constant``).
    """

    status: int
    message: str
    mode: str
    observer_input: str | None
    bag: Path
    out: Path | None
    overrides: dict[str, tuple[Any, Any]]
    expect_reproduction: bool
    tolerance: float
    t: FloatArray
    accel: FloatArray
    recorded_force: FloatArray
    replayed_force: FloatArray
    max_abs_diff: float
    rel_diff: float
    recorded_control: str
    params_source: str
    wall_time_s: float
    estimate_X: FloatArray | None = None
    estimate_Y: FloatArray | None = None
    estimate_bL: FloatArray | None = None
    b_L: FloatArray | None = None
    cable_energy: FloatArray | None = None
    warnings: list[str] = field(default_factory=list)

    @property
    def reproduced(self) -> bool:
        """True if the replayed forces equal the recorded ones within ``tolerance``."""
        return self.rel_diff <= self.tolerance

    def summary(self) -> dict[str, Any]:
        """Headline numbers (JSON-serialisable)."""
        rec, rep = self.recorded_force, self.replayed_force
        have = np.isfinite(rec)
        out: dict[str, Any] = {
            "status": self.status,
            "message": self.message,
            "mode": self.mode,
            "observer_input": self.observer_input,
            "bag": str(self.bag),
            "out": str(self.out) if self.out else None,
            "params_source": self.params_source,
            "recorded_control": self.recorded_control,
            "overrides": {
                k: {"recorded": a, "replayed": b} for k, (a, b) in self.overrides.items()
            },
            "steps": int(rec.size),
            "t_end_s": float(self.t[-1]),
            "force_missing_steps": int(np.count_nonzero(~have)),
            "force_recorded_max_abs_N": float(np.max(np.abs(rec[have]))) if have.any() else None,
            "force_replayed_max_abs_N": float(np.max(np.abs(rep))),
            "force_max_abs_diff_N": self.max_abs_diff,
            "force_rel_diff": self.rel_diff if math.isfinite(self.rel_diff) else None,
            "force_rms_diff_N": (
                float(np.sqrt(np.mean((rep[have] - rec[have]) ** 2))) if have.any() else None
            ),
            "force_replayed_final_N": float(rep[-1]),
            "tolerance": self.tolerance,
            "reproduced": self.reproduced,
            "expect_reproduction": self.expect_reproduction,
            "wall_time_s": self.wall_time_s,
        }
        if self.b_L is not None:
            out["payload_displacement_final_m"] = float(self.b_L[-1])
        if self.cable_energy is not None:
            out["cable_energy_final_J"] = float(self.cable_energy[-1])
        if self.estimate_bL is not None:
            out["estimate_payload_displacement_final_m"] = float(self.estimate_bL[-1])
        if self.warnings:
            out["warnings"] = list(self.warnings)
        return out


# --------------------------------------------------------------------------- replay


def _diff(rec: FloatArray, rep: FloatArray) -> tuple[float, float]:
    """max |U' - U| and that over max |U|, over the steps with a recorded force."""
    if not np.all(np.isfinite(rep)):
        return math.inf, math.inf
    have = np.isfinite(rec)
    if not np.any(have):
        return 0.0, 0.0
    abs_diff = float(np.max(np.abs(rep[have] - rec[have])))
    scale = float(np.max(np.abs(rec[have])))
    if scale > 0.0:
        return abs_diff, abs_diff / scale
    return abs_diff, 0.0 if abs_diff == 0.0 else math.inf


@dataclass
class _Plan:
    """What a replay runs: the recorded and the replayed scenario, and what changed."""

    path: Path
    custom: dict[str, Any]
    recorded_control: str
    recorded: dict[str, Any] | None
    rec_scenario: Scenario | None
    scenario: Scenario
    changed: dict[str, tuple[Any, Any]]
    source: str
    expect: bool
    #: the plant's own scenario (a mismatched plant: ``plant.*`` of the bag or the files)
    plant: Scenario | None = None


def _recorded_control(custom: Mapping[str, Any], path: Path) -> tuple[str, float]:
    """The recorded law (``dcv.control``) and constant force of a bag's custom_data."""
    control = str(custom.get(CONTROL_KEY, DEFAULT_LAW))
    if control not in law_names():
        known = ", ".join(law_names())
        raise ReplayError(
            f"bag {str(path)!r} custom_data {CONTROL_KEY} = {control!r} is not a known law "
            f"({known})"
        )
    constant_force = parse_value(
        CONSTANT_FORCE_KEY, str(custom.get(CONSTANT_FORCE_KEY, "0.0")), 0.0, f"bag {str(path)!r}"
    )
    return control, float(constant_force)


def _plan(
    path: Path,
    set_values: Sequence[str] | Mapping[str, Any],
    params: Sequence[str | os.PathLike[str]] | None,
) -> _Plan:
    """Read the bag's scenario, layer ``params`` and ``set_values`` over it."""
    overrides = parse_set(set_values)
    custom = read_custom_data(path)
    if custom.get("system.file"):  # dcv-run --system: no DCV measurement to replay
        raise ReplayError(
            f"bag {str(path)!r} records the general system of system.file = "
            f"{custom['system.file']!r} (dcv-run --system): dcv-replay replays the DCV only; "
            "dcv-sim --system FILE reproduces its forces (docs/general_systems.md section 9)"
        )
    try:
        recorded = params_from_custom_data(custom, str(path))
    except ScenarioRecordError as exc:
        raise ReplayError(str(exc)) from None
    control, constant_force = _recorded_control(custom, path)
    if recorded is None and not params:
        raise ReplayError(
            f"bag {str(path)!r} carries no scenario (custom_data has no "
            f"{SCENARIO_FORMAT_KEY!r}); give it with --params FILE"
        )
    if recorded is not None:  # bags of format 1 name the law only in dcv.control
        recorded = {"controller.law": control, "constant.force": constant_force} | recorded
    merged: dict[str, Any] = dict(recorded or {})
    if params:
        merged.update(load_params_files(list(params)))
    merged.update(overrides)
    source = "bag" if recorded is not None else "files"
    if recorded is not None and params:
        source = "bag+files"
    # the scenario of the recorded run defines the grid the samples are on
    rec_scenario = scenario_from_params(recorded, validate=False) if recorded else None
    scenario = scenario_from_params(merged)
    plant = plant_scenario(merged)
    effective = scenario_params(scenario)
    if recorded is not None:
        changed = {
            k: (recorded.get(k), v) for k, v in sorted(effective.items()) if recorded.get(k) != v
        }
        own = sorted({k for k in [*recorded, *merged] if k.startswith(PLANT_PREFIX)})
        changed |= {k: (recorded.get(k), merged.get(k)) for k in own
                    if recorded.get(k) != merged.get(k)}  # fmt: skip
    else:  # nothing recorded to compare with: list what --set gave
        changed = {k: (None, effective.get(k, v)) for k, v in sorted(overrides.items())}
    expect = recorded is not None and not changed
    return _Plan(
        path, custom, control, recorded, rec_scenario, scenario, changed, source, expect, plant
    )


def _check_recorded_grid(plan: _Plan) -> None:
    """Open loop: the samples are on the recorded grid, so it must not change."""
    if plan.rec_scenario is None:
        return
    g0, g1 = plan.rec_scenario.grid, plan.scenario.grid
    for name in _GRID_FIELDS:
        if getattr(g0, name) != getattr(g1, name):
            names = ", ".join(sorted(plan.changed)) or "--params"
            raise ReplayError(
                f"open-loop replay needs the recorded grid, but {names} changes "
                f"grid.{name} from {getattr(g0, name)} to {getattr(g1, name)}; "
                "use --closed-loop to re-simulate the plant"
            )


def _verdict(
    plan: _Plan, rec: FloatArray, rep: FloatArray, expect: bool, tolerance: float
) -> tuple[bool, str, float, float]:
    """(ok, message, max |U' - U|, relative difference) of a replay."""
    abs_diff, rel = _diff(rec, rep)
    finite = bool(np.all(np.isfinite(rep)))
    ok = finite and (not expect or rel <= tolerance)
    if not finite:
        message = "non-finite replayed forces"
    elif expect:
        message = (
            f"recorded forces reproduced (relative difference {rel:.3g} <= {tolerance:g})"
            if ok
            else f"recorded forces NOT reproduced: relative difference {rel:.3g} > {tolerance:g}"
        )
    else:
        changes = plan.changed.items()
        what = ", ".join(f"{k} = {b!r}" for k, (_a, b) in changes) or "the given scenario"
        message = f"what-if ({what}): max |U' - U| = {abs_diff:.6g} N (relative {rel:.3g})"
    return ok, message, abs_diff, rel


def _is_replay_of_replay(custom: Mapping[str, Any]) -> bool:
    return (
        custom.get("dcv.replay.mode") == "open-loop"
        and custom.get("dcv.replay.observer_input") == "recorded"
    )


def replay(
    bag: str | os.PathLike[str],
    *,
    set_values: Sequence[str] | Mapping[str, Any] = (),
    params: Sequence[str | os.PathLike[str]] | None = None,
    closed_loop: bool = False,
    observer_input: ObserverInput = "recorded",
    out: str | os.PathLike[str] | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
) -> ReplayResult:
    """Replay a recorded bag (see the module docstring for the two modes).

    Parameters
    ----------
    bag : bag directory recorded by ``dcv-sim`` / ``dcv-run``.
    set_values : overrides, ``["L1=0.2", ...]`` or ``{"L1": 0.2}``; names as in
        :func:`resolve_name`.
    params : parameter files layered over the bag's scenario (later files win), before
        ``set_values``; needed if the bag carries no scenario.
    closed_loop : re-simulate the plant instead of replaying the measurements.
    observer_input : open loop: advance the observer with the ``recorded`` force U_k
        (default) or the ``replayed`` U'_k.
    out : new bag directory for the replayed streams (refused if it exists).
    tolerance : relative acceptance of the force reproduction.

    Raises
    ------
    ReplayError
        Bad bag, option, ``--set`` entry, or existing ``out``.
    dcv_control.core.config.ConfigError, dcv_control.core.model.ModelError
        If the replayed parameters fail the scenario or model checks (same messages as
        the params files get, e.g. ``gains rejected: L1 = -0.3 must exceed ...``).
    """
    start = time.perf_counter()
    if observer_input not in ("recorded", "replayed"):
        raise ReplayError(f"observer_input = {observer_input!r} must be 'recorded' or 'replayed'")
    if not (math.isfinite(tolerance) and tolerance >= 0.0):
        raise ReplayError(f"tolerance = {tolerance!r} must be a non-negative number")
    out_path = Path(out) if out is not None else None
    if out_path is not None and out_path.exists():
        raise ReplayError(f"output path {str(out_path)!r} exists; refusing to overwrite it")
    plan = _plan(Path(bag), set_values, params)
    expect = plan.expect
    if closed_loop:
        streams, rep, extra = _replay_closed_loop(plan, out_path)
    else:
        _check_recorded_grid(plan)
        streams, rep, extra = _replay_open_loop(plan, observer_input, out_path)
        expect = expect and law_class(plan.scenario.law).needs_estimate
    if _is_replay_of_replay(plan.custom):
        # its forces are U'_k, but its measurements were made under the source bag's U_k
        expect = False
        streams.warnings.append(
            "this bag is an open-loop replay with observer input 'recorded': its forces did "
            f"not drive its measurements; replay {plan.custom.get('dcv.replay.bag')!r} instead"
        )
    ok, message, abs_diff, rel = _verdict(plan, streams.force, rep, expect, tolerance)
    if not expect and plan.recorded is not None and plan.recorded_control != "paper":
        streams.warnings.append(
            f"the bag was recorded with control {plan.recorded_control!r}: its forces are not "
            "the paper controller's"
        )
    return ReplayResult(
        status=0 if ok else 1,
        message=message,
        mode="closed-loop" if closed_loop else "open-loop",
        observer_input=None if closed_loop else observer_input,
        bag=plan.path,
        out=out_path,
        overrides=plan.changed,
        expect_reproduction=expect,
        tolerance=tolerance,
        t=np.arange(streams.force.size, dtype=np.float64) * plan.scenario.grid.dt,
        accel=streams.accel,
        recorded_force=streams.force,
        replayed_force=rep,
        max_abs_diff=abs_diff,
        rel_diff=rel,
        recorded_control=plan.recorded_control,
        params_source=plan.source,
        wall_time_s=time.perf_counter() - start,
        warnings=streams.warnings,
        **extra,
    )


def _open_loop_law(plan: _Plan) -> Scenario:
    """The scenario whose law the open-loop replay runs: the replayed law, or the paper law
    for a bag whose law reads no estimate (off, constant): what the controller would do."""
    scenario = plan.scenario
    if law_class(scenario.law).needs_estimate:
        return scenario
    return scenario.with_law(DEFAULT_LAW)


def _replay_open_loop(
    plan: _Plan, observer_input: ObserverInput, out: Path | None
) -> tuple[RecordedStreams, FloatArray, dict[str, Any]]:
    scenario = _open_loop_law(plan)
    streams = read_streams(plan.path, scenario)
    loop = ClosedLoop.for_law(scenario.law, scenario.law_context())
    K = streams.accel.size
    rep = np.empty(K)
    est_X, est_Y, est_bL = np.empty(K), np.empty(K), np.empty(K)
    est_bytes: dict[int, bytes] = {}
    use_recorded = observer_input == "recorded"
    accel, rec = streams.accel, streams.force
    for k in range(K):
        U = loop.command(float(accel[k]))
        U_rec = float(rec[k])
        loop.apply(U_rec if use_recorded and math.isfinite(U_rec) else U)
        rep[k] = U
        est = loop.estimate
        assert est is not None  # the law reads an estimate (_open_loop_law)
        est_X[k], est_Y[k], est_bL[k] = est.X, est.Y, est.b_L_hat
        if out is not None and k in streams.estimate_steps:
            est_bytes[k] = wire.estimate(est.t, est.X, est.Y, est.b_L_hat, est.z, est.w, est.v)
    if out is not None:
        # the truth topics are copied: those of the recorded plant (its own values, if any)
        recorded_plant = plant_scenario(plan.recorded) if plan.recorded else None
        custom = scenario_custom_data(scenario, source="dcv-replay", plant=recorded_plant)
        custom |= {
            "dcv.replay.bag": str(plan.path),
            "dcv.replay.mode": "open-loop",
            "dcv.replay.observer_input": observer_input,
        }
        _write_open_loop_bag(plan.path, out, scenario, streams, rep, est_bytes, custom)
    extra = {"estimate_X": est_X, "estimate_Y": est_Y, "estimate_bL": est_bL}
    return streams, rep, extra


def _write_open_loop_bag(
    bag: Path,
    out: Path,
    scenario: Scenario,
    streams: RecordedStreams,
    rep: FloatArray,
    est_bytes: Mapping[int, bytes],
    custom: Mapping[str, str],
) -> None:
    """Copy ``bag`` to ``out`` in order, the force (commanded and applied) and estimate
    streams replaced."""
    from rosbags.rosbag2 import Reader

    from dcv_control.io.recording import BagRecorder

    specs = {t.name: t for t in topics.ALL_TOPICS}
    dt = scenario.grid.dt
    dt_ns = dt * wire.NS_PER_S
    K = rep.size
    with Reader(bag) as reader, BagRecorder(out, custom_data=custom) as rec:
        conns = [c for c in reader.connections if c.topic in specs]
        skipped = sorted({c.topic for c in reader.connections} - set(specs))
        if skipped:
            streams.warnings.append(f"--out: topics not copied: {', '.join(skipped)}")
        for conn, ts, raw in reader.messages(connections=conns):
            spec = specs[conn.topic]
            data: bytes | memoryview = raw
            if spec.name == topics.FORCE.name:
                stamp, _fx = wire.decode_wrench(raw)
                k = _step_of(stamp, dt_ns)
                if k >= K:
                    continue
                data = wire.wrench(stamp, float(rep[k]))
            elif spec.name == topics.ACCEL_BATCH.name:  # the replayed force was applied
                b = wire.decode_accel_batch(raw, conn.msgtype)
                if conn.msgtype == wire.LEGACY_ARRAY_TYPE:
                    b = replace(b, stamp_ns=ts)
                forces = [float(rep[b.k_force + i]) for i in range(len(b.forces))]
                if b.k_force + len(forces) > K:
                    forces = forces[: max(0, K - b.k_force)]
                data = wire.accel_batch(replace(b, forces=tuple(forces)))
            elif spec.name == topics.ESTIMATE.name:
                arr = wire.layout_vector(conn.msgtype, raw)
                k = round(float(arr[0]) / dt) if arr.size else -1
                if k not in est_bytes:
                    continue
                data = est_bytes[k]
            elif conn.msgtype == wire.LEGACY_ARRAY_TYPE:  # an old bag: written typed
                data = wire.from_layout_vector(spec.msgtype, wire.layout_vector(conn.msgtype, raw))
            rec.write(spec, ts, data)


def _replay_closed_loop(
    plan: _Plan, out: Path | None
) -> tuple[RecordedStreams, FloatArray, dict[str, Any]]:
    from dcv_control.apps.runner import run_scenario

    streams = read_streams(plan.path, plan.rec_scenario or plan.scenario)
    K = streams.force.size
    custom = {
        "dcv.replay.bag": str(plan.path),
        "dcv.replay.mode": "closed-loop",
        "dcv.source": "dcv-replay",
    }
    scenario = plan.scenario
    run = run_scenario(
        scenario,
        duration=K * scenario.grid.dt,
        out=out,
        custom_data=custom,
        plant_scenario=plan.plant,
    )
    rep = np.asarray(run.force[:K], dtype=np.float64)
    if rep.size != K:
        raise ReplayError(
            f"closed-loop replay made {rep.size} steps on the replayed grid, the bag has {K}"
        )
    return streams, rep, {"b_L": run.b_L, "cable_energy": run.cable_energy}


# --------------------------------------------------------------------------- CLI


def command(argv: Sequence[str] | None = None) -> int:
    """``dcv-replay``: replay a bag; returns an exit code (0 ok, 1 not reproduced, 2 error)."""
    parser = argparse.ArgumentParser(
        prog="dcv-replay",
        description=(
            "Re-run the observer and controller offline on a recorded bag's accelerometer "
            "and force streams; with changed gains: what would this controller have done."
        ),
    )
    parser.add_argument("bag", help="bag directory (recorded by dcv-sim or dcv-run)")
    parser.add_argument(
        "--set",
        dest="set_values",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a parameter: L0, L1, F0, F1 or a dotted name (gains.L1, model.ML, "
        "controller.saturation); repeatable",
    )
    parser.add_argument(
        "--params",
        action="append",
        help="ROS parameter YAML layered over the bag's scenario; repeatable",
    )
    parser.add_argument(
        "--closed-loop",
        action="store_true",
        help="re-simulate the plant from the bag's scenario (default: open-loop replay of "
        "the recorded measurements)",
    )
    parser.add_argument(
        "--observer-input",
        choices=["recorded", "replayed"],
        default=None,
        help="open loop: advance the observer with the recorded force (default; consistent "
        "with the measurements) or with the replayed controller's force",
    )
    parser.add_argument("--out", help="write the replayed streams to this new bag directory")
    parser.add_argument(
        "--tolerance",
        type=float,
        default=DEFAULT_TOLERANCE,
        help=f"relative acceptance of the force reproduction (default {DEFAULT_TOLERANCE:g})",
    )
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = parser.parse_args(argv)
    try:
        if args.closed_loop and args.observer_input is not None:
            raise ReplayError("--observer-input applies to open-loop replay, not --closed-loop")
        result = replay(
            args.bag,
            set_values=args.set_values,
            params=args.params,
            closed_loop=args.closed_loop,
            observer_input=args.observer_input or "recorded",
            out=args.out,
            tolerance=args.tolerance,
        )
    except ValueError as exc:  # ReplayError, ConfigError, ModelError, RunError, WireError
        print(f"dcv-replay: {exc}", file=sys.stderr)
        return 2
    for note in result.warnings:
        print(f"dcv-replay: warning: {note}", file=sys.stderr)
    summary = result.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        for key, value in summary.items():
            print(f"{key:40s} {value}")
    return result.status


def main() -> None:
    """Console script ``dcv-replay``."""
    sys.exit(command())


if __name__ == "__main__":
    main()
