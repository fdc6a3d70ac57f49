"""Topic names, message types and QoS of the DCV system (one place, no ROS import).

Every topic is documented field by field in ``msg_docs/topics.md`` (generated here, the
field tables from the ``.msg`` files of ``dcv_crane_msgs``). The state topics are typed
``dcv_crane_msgs`` messages; the array layouts below are those of the same topics in bags
recorded before (``std_msgs/Float64MultiArray``), which ``dcv-analyze`` and
``dcv-replay`` still read, and the flat vectors the readers index
(:func:`dcv_control.io.wire.layout_vector`).

Names and namespaces
--------------------
``TopicSpec.name`` is the topic's name in the root namespace (``/dcv/crane/force``), the
name a bag of a system without a namespace holds and the name the readers use. The nodes
create their publishers and subscriptions with ``TopicSpec.ros_name``: relative
(``dcv/crane/force``), so ROS resolves it in the node's namespace and applies remapping,
except the global topics ``/clock``, ``/diagnostics`` and ``/parameter_events``. A system
started in namespace ``/ship1`` uses ``/ship1/dcv/crane/force``
(:meth:`TopicSpec.in_namespace`); :func:`canonical_topic` maps such a name back. The type
and the namespace rules are in :mod:`dcv_control.io.topic_spec` (re-exported here).
"""

from __future__ import annotations

from dcv_control.io import msg_types
from dcv_control.io.topic_spec import GLOBAL_TOPIC_NAMES as GLOBAL_TOPIC_NAMES
from dcv_control.io.topic_spec import Durability as Durability
from dcv_control.io.topic_spec import NamespaceError as NamespaceError
from dcv_control.io.topic_spec import Reliability as Reliability
from dcv_control.io.topic_spec import TopicSpec as TopicSpec
from dcv_control.io.topic_spec import normalise_namespace as normalise_namespace

#: History depth of the topics published every control period that the recorder records
#: (10 s at the 10 ms period): /clock, the batch, the force, the estimate, the truth
#: summary and the sensors published beside the batch. The recorder is outside the
#: lockstep, which waits only for the observer and the controller, so a message it misses
#: comes again only from the writer's history: a reliable resend follows the next
#: heartbeat, which under load can be a second or more away while the loop runs on,
#: hundreds of periods a second in lockstep. The decimated topics (every
#: ``sim.truth_decimation`` steps) keep the default depth, as many periods again.
RECORD_DEPTH = 1000

CLOCK = TopicSpec(
    "/clock",
    "rosgraph_msgs/msg/Clock",
    depth=RECORD_DEPTH,
    rate="once per control period (at its last step), not every step",
    meaning="simulation time t_k published by plant_sim before the period's other messages",
)
ACCEL = TopicSpec(
    "/dcv/payload/accel",
    "sensor_msgs/msg/Imu",
    rate="per sample, from a per-step source (a sensor, a fault injector); plant_sim "
    "publishes /dcv/payload/accel_batch instead",
    meaning=(
        "delayed payload accelerometer: linear_acceleration.x = b_L''(t_k - tau) in m/s^2; "
        "header.stamp = t_k - tau (when the sample was taken); frame_id 'payload'; "
        "orientation_covariance[0] = angular_velocity_covariance[0] = -1 (unused)"
    ),
)
ACCEL_BATCH = TopicSpec(
    "/dcv/payload/accel_batch",
    "dcv_crane_msgs/msg/AccelBatch",
    depth=RECORD_DEPTH,
    rate="once per control period (controller.period = m steps)",
    meaning=(
        "the plant's report of one control period: the "
        "accelerometer samples that arrived during it (the observer's measurements, one "
        "delivery per period) and the force the plant actually held over each of its steps "
        "(the observer's input; a late force never becomes a model error); run_id: the "
        "observer drops and counts (strangers) the batches of another run"
    ),
)
FORCE = TopicSpec(
    "/dcv/crane/force",
    "geometry_msgs/msg/WrenchStamped",
    depth=RECORD_DEPTH,
    rate="once per control period (controller.period = m steps)",
    meaning=(
        "commanded crane force U_j: wrench.force.x in N for the period [t_k, t_k + m dt) "
        "starting at header.stamp = t_k (k = j m); frame_id 'crane' ('crane@<run_id>' "
        "in a dcv-run system). The plant holds it "
        "from the first step after it arrived until the next force (zero-order hold); "
        "what it held is in /dcv/payload/accel_batch"
    ),
)
ESTIMATE = TopicSpec(
    "/dcv/observer/state",
    "dcv_crane_msgs/msg/ObserverEstimate",
    depth=RECORD_DEPTH,
    rate="once per control period (at its first step k = j m)",
    meaning=(
        "observer estimate at t_k; run_id: the controller drops and counts (strangers) "
        "the estimates of another run"
    ),
)
ESTIMATE_PHYSICAL = TopicSpec(
    "/dcv/observer/physical",
    "dcv_crane_msgs/msg/ObserverPhysical",
    rate="every sim.truth_decimation steps",
    meaning="observer estimate in physical terms (cable velocity and slope) at t_k",
)
TRUTH = TopicSpec(
    "/dcv/truth/summary",
    "dcv_crane_msgs/msg/TruthSummary",
    depth=RECORD_DEPTH,
    rate="once per control period, one sample per step",
    meaning=("plant ground truth: one TruthSample per step t_k of the period, in step order"),
)
TRUTH_STATE = TopicSpec(
    "/dcv/truth/state",
    "dcv_crane_msgs/msg/TruthState",
    rate="every sim.truth_decimation steps",
    meaning="full plant state at t_k",
)
TRUTH_TENSION = TopicSpec(
    "/dcv/truth/tension",
    "dcv_crane_msgs/msg/TruthTension",
    rate="every sim.truth_decimation steps (with /dcv/truth/state)",
    meaning=(
        "the cable's tension along it at t_k on the plant's own nodes: uniform T0 on the "
        "linear plant, the MoorDyn line's node tensions on sim.plant moordyn"
    ),
)
DIAGNOSTICS = TopicSpec(
    "/diagnostics",
    "diagnostic_msgs/msg/DiagnosticArray",
    depth=10,
    rate="1 Hz of simulation time; also at a gain swap and at the first fault after an OK",
    meaning=(
        "one DiagnosticStatus per node (dcv/plant_sim, dcv/observer, dcv/controller): level "
        "(WARN while a fault counter grew since the last report), message, key/value counts "
        "(rejected/missing/stale samples, timeouts, non-finite forces), rates, kernel status "
        "and solve time, swap_step (docs/faults.md)"
    ),
)
#: The fault counters of each node's /diagnostics status, by status name: the level is
#: WARN while one of them grew since the node's last report (docs/faults.md), and
#: ``dcv-analyze`` reports the nonzero ones of each node's last report (``node_faults``).
FAULT_COUNTERS: dict[str, tuple[str, ...]] = {
    "dcv/plant_sim": (
        "timeouts",
        "stale_forces",
        "nonfinite_forces",
        "deadline_misses",
        "overruns",
        "strangers",
    ),
    "dcv/observer": (
        "rejected",
        "rejected_frame",
        "stale",
        "duplicate",
        "future",
        "missing",
        "force_holds",
        "errors",
        "strangers",
    ),
    "dcv/controller": (
        "nonfinite_forces",
        "bad_estimates",
        "stale_estimates",
        "errors",
        "strangers",
    ),
}
POSITION_FIX = TopicSpec(
    "/dcv/payload/position_fix",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    depth=RECORD_DEPTH,
    rate="per fix (sim.sensors: position_fix; position_fix.period, about 0.5 Hz)",
    meaning=(
        "acoustic fix of the payload (docs/sensing.md): pose.pose.position.x = b_L in m, "
        "header.stamp = when it was taken; published (and logged) with the control period "
        "in which it arrived, latency = slant range / sound speed + processing after the "
        "stamp; covariance[0] its variance (m^2), the other "
        "diagonal entries -1 (not measured); frame_id 'world'. The same reading rides in "
        "/dcv/payload/accel_batch, the observer's input"
    ),
)
CRANE_ODOM = TopicSpec(
    "/dcv/crane/odom",
    "nav_msgs/msg/Odometry",
    depth=RECORD_DEPTH,
    rate="per reading (sim.sensors: crane_state; crane_state.rate, 10 Hz)",
    meaning=(
        "the crane's own position and velocity, published with the control period in "
        "which it arrived: pose.pose.position.x = b0 in m, "
        "twist.twist.linear.x = b0' in m/s, covariance[0] of each their variances, the "
        "other diagonal entries -1; frame_id 'world', child_frame_id 'crane'"
    ),
)
PAYLOAD_IMU = TopicSpec(
    "/dcv/payload/imu",
    "sensor_msgs/msg/Imu",
    depth=RECORD_DEPTH,
    rate="once per control period (its newest sample; every sample is in the batch)",
    meaning=(
        "the payload accelerometer for ROS tools, published by plant_sim beside "
        "/dcv/payload/accel_batch (which stays the observer's input) with the control period "
        "in which the sample arrived: linear_acceleration.x = the sample in m/s^2 with its "
        "errors (accelerometer.*), header.stamp = its sample time t_k - tau (none taken "
        "before the run's start, none for a lost sample); "
        "linear_acceleration_covariance[0] = the white-noise variance per sample "
        "(noise_density^2 / dt + quantisation^2 / 12 + "
        "sim.measurement_noise_std^2, m^2/s^4), the other axes 0 (the payload moves along "
        "x only); orientation_covariance[0] = angular_velocity_covariance[0] = -1 (not "
        "measured); frame_id 'payload'"
    ),
)
PARAMETER_EVENTS = TopicSpec(
    "/parameter_events",
    "rcl_interfaces/msg/ParameterEvent",
    depth=1000,
    rate="on change",
    meaning="parameter declarations and changes (gain swaps are recorded here)",
)

ALL_TOPICS: tuple[TopicSpec, ...] = (
    CLOCK,
    ACCEL,
    ACCEL_BATCH,
    FORCE,
    ESTIMATE,
    ESTIMATE_PHYSICAL,
    TRUTH,
    TRUTH_STATE,
    TRUTH_TENSION,
    DIAGNOSTICS,
    PARAMETER_EVENTS,
    POSITION_FIX,
    CRANE_ODOM,
    PAYLOAD_IMU,
)

_CABLE_RATE = (
    "viz.rate (default 10 Hz) of simulation time, every round(1/(viz.rate m dt)) control "
    "periods; none with viz.rate 0"
)
TRUTH_CABLE = TopicSpec(
    "/dcv/truth/cable",
    "visualization_msgs/msg/MarkerArray",
    depth=100,  # 10 s at viz.rate 10 Hz
    rate=_CABLE_RATE,
    meaning=(
        "the plant's cable as shapes in frame 'world' (x lateral, z up, sea surface z = 0; "
        "lateral positions x viz.lateral_scale, depths true): ns 'truth', id 0 LINE_STRIP "
        "crane -> payload through the grid nodes (every node up to 256, else a whole "
        "stride of them, first and last kept: markers.line_nodes), u from u_x = (w - z)/(2c) "
        "with u(0) = b0, u(L) = b_L (docs/visualisation.md); 1 payload SPHERE; 2 crane "
        "CUBE; 3 target zone CUBE (+-2.5 m) at the seabed; 4 current ARROW (50 m per m/s "
        "of surface current; deleted without a current); 5 TEXT stating the scale"
    ),
)
ESTIMATE_CABLE = TopicSpec(
    "/dcv/estimate/cable",
    "visualization_msgs/msg/MarkerArray",
    depth=100,  # 10 s at viz.rate 10 Hz
    rate=_CABLE_RATE + "; published by the observer",
    meaning=(
        "the observer's cable as shapes, as /dcv/truth/cable in ns 'estimate' (orange): 0 "
        "LINE_STRIP of u^ from u_x = (w^ - z^)/(2c) anchored at u(L) = b_L^, 1 payload, 2 "
        "crane (at the u^(0) it implies); "
        "6, 7 the 2-sigma band (LINE_STRIPs at u +- 2 sigma) where an estimator has a "
        "variance (the observer has none)"
    ),
)
TF = TopicSpec(
    "/tf",
    "tf2_msgs/msg/TFMessage",
    depth=100,
    rate="with /dcv/truth/cable; in dcv-sim bags, in dcv-run bags (written by its recorder "
    "from the truth cable: the PyPI ROS wheels have no tf2_msgs for the nodes) and the "
    "live view",
    meaning=(
        "frames 'crane' (s b0, 0, 0) and 'payload' (s b_L, 0, -L), children of 'world', "
        "identity rotation; s = viz.lateral_scale"
    ),
)
#: The cable as shapes (docs/visualisation.md): the cable topics are in every DCV bag,
#: /tf only where the package can build it without ROS (dcv-sim, the live view).
VIZ_TOPICS: tuple[TopicSpec, ...] = (TRUTH_CABLE, ESTIMATE_CABLE, TF)
#: The cable topics the nodes publish (plant_sim the truth's, the observer the estimate's).
CABLE_TOPICS: tuple[TopicSpec, ...] = (TRUTH_CABLE, ESTIMATE_CABLE)

GENERAL_BATCH = TopicSpec(
    "/dcv/general/output_batch",
    "dcv_crane_msgs/msg/GeneralBatch",
    depth=RECORD_DEPTH,
    rate="once per step (a general system's force is new every step)",
    meaning=(
        "dcv-run --system: the vector plant's report of one step, the delayed output pair "
        "(y, y') = (C1 Y, C1 Y')(t_k - tau) and the force it held (docs/general_systems.md)"
    ),
)
GENERAL_ESTIMATE = TopicSpec(
    "/dcv/general/estimate",
    "dcv_crane_msgs/msg/GeneralState",
    depth=RECORD_DEPTH,
    rate="once per step",
    meaning="dcv-run --system: the vector observer's estimate (X^, Y^, z^, w^) at t_k",
)
GENERAL_TRUTH_STATE = TopicSpec(
    "/dcv/general/truth_state",
    "dcv_crane_msgs/msg/GeneralState",
    rate="every sim.truth_decimation steps",
    meaning="dcv-run --system: the vector plant's full state (X, Y, z, w) at t_k",
)

#: The topics of a general system (``dcv-run --system FILE``): the scalar DCV's state
#: topics are replaced by the vector ones; /dcv/truth/summary keeps its rows (t, the PDE
#: energy, the force; NaN in the DCV's scalar columns) and /dcv/crane/force its type.
GENERAL_SYSTEM_TOPICS: tuple[TopicSpec, ...] = (
    CLOCK,
    GENERAL_BATCH,
    FORCE,
    GENERAL_ESTIMATE,
    TRUTH,
    GENERAL_TRUTH_STATE,
    DIAGNOSTICS,
    PARAMETER_EVENTS,
)
#: Every topic either system records (the DCV's and the general system's).
KNOWN_TOPICS: tuple[TopicSpec, ...] = (
    *ALL_TOPICS,
    *VIZ_TOPICS,
    GENERAL_BATCH,
    GENERAL_ESTIMATE,
    GENERAL_TRUTH_STATE,
)

#: /dcv/truth/summary: the fields of TruthSample, and the columns of a row: (name, unit)
TRUTH_SUMMARY_LAYOUT: tuple[tuple[str, str], ...] = (
    ("t", "s"),
    ("crane_velocity", "m/s"),  # X = b0'
    ("payload_velocity", "m/s"),  # Y = b_L'
    ("crane_displacement", "m"),  # b0
    ("payload_displacement", "m"),  # b_L
    ("cable_energy", "J"),  # rho/8 (||w+z||^2 + ||w-z||^2)
    ("payload_acceleration", "m/s^2"),  # undelayed b_L''(t_k)
    ("force", "N"),  # U applied over [t_k, t_k+dt) (previous step's before it is known)
)

#: /dcv/payload/accel_batch of old bags: the header, then n_samples samples, then n_forces
#: forces.
ACCEL_BATCH_LAYOUT: tuple[tuple[str, str, str], ...] = (
    ("k_sample", "-", "step k at which the first sample arrives (taken at t_k - tau)"),
    ("n_samples", "-", "number of samples n_s (consecutive steps k_sample .. k_sample+n_s-1)"),
    ("k_force", "-", "first step of the applied forces"),
    ("n_forces", "-", "number of applied forces n_f (steps k_force .. k_force+n_f-1)"),
    ("dt", "s", "grid step"),
    ("deadline_misses", "-", "steps so far over which the plant held an older force "
     "because the one commanded for the step's period was late (cumulative)"),
    ("latency_s", "s", "wall time from publishing the last sample of the previous period "
     "to the force of this batch's first period taking effect; NaN if none took effect"),
    ("wall_s", "s", "plant wall clock (monotonic, from the start of the run) at publication"),
)  # fmt: skip
ACCEL_BATCH_HEADER: tuple[str, ...] = tuple(name for name, _u, _m in ACCEL_BATCH_LAYOUT)

#: /dcv/truth/state: [t, X, Y, b0, b_L, N, z_0..z_N, w_0..w_N] (z, w in m/s on x_j = j L / N)
TRUTH_STATE_HEADER: tuple[str, ...] = ("t", "X", "Y", "b0", "bL", "N")

#: /dcv/observer/state as a vector (old bags, layout_vector): [t, X^, Y^, b_L^, N, n_delay,
#: z^_0..z^_N, w^_0..w^_N, v^_0..v^_nd]
ESTIMATE_HEADER: tuple[str, ...] = ("t", "X", "Y", "bL", "N", "n_delay")


#: /dcv/observer/physical as a vector: [t, X^, Y^, b_L^, N, n_delay, u_t^_0..u_t^_N, u_x^_0..u_x^_N,
#: v^_0..v^_nd] (u_t in m/s, u_x dimensionless, v in m/s)
ESTIMATE_PHYSICAL_HEADER: tuple[str, ...] = ("t", "X", "Y", "bL", "N", "n_delay")


#: Global topics that a namespaced ``dcv-run`` system moves into its namespace (remapped
#: on every node), so that two systems on one domain share none: a second plant's
#: ``/clock`` would otherwise drive this system's sim time and bag stamps (and its ``/tf``
#: frames, named alike, would mix with this one's).
NAMESPACED_GLOBALS: tuple[str, ...] = ("/clock", "/diagnostics", "/tf")


def system_topic_name(spec: TopicSpec, namespace: str) -> str:
    """A topic's name in a ``dcv-run`` system in ``namespace``: :meth:`TopicSpec.in_namespace`,
    and ``/clock``, ``/diagnostics`` moved to ``<namespace>/clock`` etc. (not in ``/``)."""
    ns = normalise_namespace(namespace)
    if spec.name in NAMESPACED_GLOBALS and ns != "/":
        return ns + spec.name
    return spec.in_namespace(ns)


def system_remaps(namespace: str) -> list[str]:
    """``--ros-args`` of a node of a ``dcv-run`` system in ``namespace``: the namespace and
    the remaps of :data:`NAMESPACED_GLOBALS` (nothing in ``/``)."""
    ns = normalise_namespace(namespace)
    if ns == "/":
        return []
    out = ["-r", f"__ns:={ns}"]
    for name in NAMESPACED_GLOBALS:
        out += ["-r", f"{name}:={ns}{name}"]
    return out


def canonical_topic(topic: str) -> tuple[str, str | None]:
    """A recorded topic name -> ``(TopicSpec.name, namespace)``.

    ``'/ship1/dcv/crane/force'`` -> ``('/dcv/crane/force', '/ship1')``, ``'/ship1/clock'``
    -> ``('/clock', '/ship1')`` (:func:`system_topic_name`); a root-namespace name ->
    ``(name, '/')``; a global topic -> ``(name, None)``; a topic that is not the system's
    -> ``(topic, None)``.
    """
    if topic in GLOBAL_TOPIC_NAMES:
        return topic, None
    for spec in KNOWN_TOPICS:
        rel = spec.name.lstrip("/")
        if topic == spec.name:
            return spec.name, "/" if spec.name not in GLOBAL_TOPIC_NAMES else None
        if topic.endswith("/" + rel) and topic.startswith("/"):
            ns = topic[: -len(rel) - 1]
            try:
                return spec.name, normalise_namespace(ns)
            except NamespaceError:
                continue
    return topic, None


def truth_index(name: str) -> int:
    """Index of a named entry of /dcv/truth/summary."""
    for i, (entry, _unit) in enumerate(TRUTH_SUMMARY_LAYOUT):
        if entry == name:
            return i
    raise KeyError(f"{name!r} is not in TRUTH_SUMMARY_LAYOUT")


def msg_fields(text: str) -> list[tuple[str, str, str]]:
    """``(type, name, comment)`` of each field of a ``.msg`` text; the comment is the
    block of ``#`` lines right above the field (blank lines end a block)."""
    fields: list[tuple[str, str, str]] = []
    comment: list[str] = []
    for raw in text.splitlines():
        line = raw.strip()
        if not line:
            comment = []
        elif line.startswith("#"):
            comment.append(line.lstrip("#").strip())
        else:
            ftype, name = line.split()[:2]
            fields.append((ftype, name, " ".join(comment)))
            comment = []
    return fields


def _message_section(spec: TopicSpec, texts: dict[str, str]) -> list[str]:
    text = texts[spec.msgtype]
    head = [line.lstrip("#").strip() for line in text.split("\n\n", 1)[0].splitlines()]
    lines = [f"## `{spec.name}` (`{spec.msgtype}`)", "", " ".join(h for h in head if h), ""]
    lines += ["| field | type | meaning (unit) |", "|---|---|---|"]
    lines += [f"| `{n}` | `{t}` | {c} |" for t, n, c in msg_fields(text)]
    return [*lines, ""]


#: The typed topics, in the order of msg_docs/topics.md.
TYPED_TOPICS: tuple[TopicSpec, ...] = (
    ACCEL_BATCH,
    ESTIMATE,
    ESTIMATE_PHYSICAL,
    TRUTH,
    TRUTH_STATE,
    TRUTH_TENSION,
)
#: The typed topics of a general system (GENERAL_TRUTH_STATE has GENERAL_ESTIMATE's type).
GENERAL_TYPED_TOPICS: tuple[TopicSpec, ...] = (GENERAL_BATCH, GENERAL_ESTIMATE)


def topics_markdown() -> str:
    """The topic reference ``msg_docs/topics.md`` (generated; a test keeps it in sync)."""
    texts = msg_types.msg_texts()
    lines = [
        "# Topics of the DCV crane system",
        "",
        "Generated from `dcv_control/io/topics.py` and the `.msg` files of `dcv_crane_msgs`"
        " by `python -m dcv_control.io.topics`; do not edit.",
        "All stamps are simulation time (`/clock`, `use_sim_time`), none before t = 0. Units SI.",
        "",
        "Names are given in the root namespace. The nodes use them relative (`dcv/...`), so",
        "a namespace (`--ros-args -r __ns:=/ship1`, `dcv-run --namespace ship1`, the launch",
        "file's `namespace:=ship1`) moves them to `/ship1/dcv/...` and remapping applies;",
        "`/clock`, `/diagnostics`, `/parameter_events` and `/tf` stay global.",
        "",
        "| topic | type | QoS | rate | meaning |",
        "|---|---|---|---|---|",
    ]
    for t in KNOWN_TOPICS:
        qos = f"{t.reliability}, {t.durability}, keep last {t.depth}"
        lines.append(f"| `{t.name}` | `{t.msgtype}` | {qos} | {t.rate} | {t.meaning} |")
    lines += [
        "",
        "The state topics are messages of the interface package `dcv_crane_msgs` (built by",
        "`tools/setup.sh`; in a ROS install `ros2 interface show dcv_crane_msgs/msg/AccelBatch`",
        "prints a definition). Every bag carries their `ros2msg` schemas, so rosbags,",
        "mcap-ros2-support and Foxglove decode them by field name without the package.",
        "",
    ]
    for spec in TYPED_TOPICS:
        lines += _message_section(spec, texts)
        if spec is ACCEL_BATCH:
            lines += [
                "One message per period, not several `sensor_msgs/Imu`: one delivery per",
                "period whatever its length, and it carries the applied forces too",
                "(`benchmarks/bench_lockstep.py` and docs/performance.md: each extra delivery",
                "costs a fixed rclpy + DDS overhead). In a lockstep run the batch after the force",
                "of the period starting at step k holds the samples of steps k+1 .. k+m and",
                "the forces of steps k .. k+m-1; the first batch (step 0) holds the sample of",
                "step 0 and no force.",
                "",
                "A mismatched plant (plant_sim's `plant.*` parameters, `dcv-run --plant-params`,",
                "docs/parameters.md) runs on its own grid; steps, `dt` and stamps here are the",
                "model's all the same: sample i is the plant's accelerometer at its node nearest",
                "t_(k_sample + i), force i was held over the plant's steps within",
                "[t_(k_force + i), t_(k_force + i + 1)) (zero-order hold,",
                "`dcv_plant_sim/core/mismatch.py`). The truth topics are the plant's own: its",
                "nodes (`/dcv/truth/state`), its time `t` in each sample, one sample per model",
                "step.",
                "",
            ]
        if spec is TRUTH:
            lines += ["`TruthSample` (one step):", "", "| field | type | meaning (unit) |"]
            lines += ["|---|---|---|"]
            sample = texts[msg_types.msg_type("TruthSample")]
            lines += [f"| `{n}` | `{t}` | {c} |" for t, n, c in msg_fields(sample)]
            lines += [""]
    lines += [
        "## General systems (`dcv-run --system FILE`)",
        "",
        "A run of a general system (X in R^n, Y in R^m, docs/general_systems.md) records",
        "`/clock`, `/dcv/crane/force`, `/dcv/truth/summary`, `/diagnostics`,",
        "`/parameter_events` as above and replaces the scalar state topics by",
        "`/dcv/general/output_batch`, `/dcv/general/estimate` and",
        "`/dcv/general/truth_state`. The truth summary's rows keep their columns: `t`,",
        "`cable_energy` (the PDE energy `energy_density L/4 int (z^2 + w^2)` of the file's",
        "`run.energy_density`), `force`; the DCV's scalar columns (crane and payload",
        "velocity and displacement, payload acceleration) are NaN. The measurement is the",
        "pair (y, y') = (C1 Y, C1 Y') at t - tau, two scalars per step whatever m: a new",
        "message rather than a second array in `AccelBatch`, whose layout old bags and",
        "`dcv-replay` keep.",
        "",
    ]
    for spec in GENERAL_TYPED_TOPICS:
        lines += _message_section(spec, texts)
    lines += _legacy_markdown()
    return "\n".join(lines)


def _legacy_markdown() -> list[str]:
    """The array layouts of bags recorded before dcv_crane_msgs."""
    lines = [
        "## Bags of the old layout (`std_msgs/Float64MultiArray`)",
        "",
        "Bags recorded before `dcv_crane_msgs` carry the same topics as",
        "`std_msgs/msg/Float64MultiArray` (counts stored as float64, no header); `dcv-analyze`",
        "and `dcv-replay` read them as well as the typed ones. The layouts:",
        "",
        "### `/dcv/payload/accel_batch`",
        "",
        "| index | name | unit | meaning |",
        "|---|---|---|---|",
    ]
    lines += [f"| {i} | {n} | {u} | {m} |" for i, (n, u, m) in enumerate(ACCEL_BATCH_LAYOUT)]
    h = len(ACCEL_BATCH_LAYOUT)
    lines += [
        f"| {h} .. {h}+n_s-1 | a_i | m/s^2 | b_L''(t_(k_sample+i) - tau): the sample arriving "
        "at step k_sample+i |",
        f"| {h}+n_s .. {h}+n_s+n_f-1 | U_i | N | force held over [t_(k_force+i), "
        "t_(k_force+i+1)) |",
        "",
        "### `/dcv/truth/summary`, rows of one period",
        "",
        "| index | name | unit |",
        "|---|---|---|",
    ]
    lines += [f"| {i} | {n} | {u} |" for i, (n, u) in enumerate(TRUTH_SUMMARY_LAYOUT)]
    lines += [
        "",
        "### `/dcv/truth/state`",
        "",
        "| index | content | unit |",
        "|---|---|---|",
        "| 0 .. 5 | t, X, Y, b0, b_L, N | s, m/s, m/s, m, m, - |",
        "| 6 .. 6+N | z(x_j), j = 0..N | m/s |",
        "| 7+N .. 7+2N | w(x_j), j = 0..N | m/s |",
        "",
        "### `/dcv/observer/state` (and `/dcv/observer/physical`)",
        "",
        "| index | content | unit |",
        "|---|---|---|",
        "| 0 .. 5 | t, X^, Y^, b_L^, N, n_delay | s, m/s, m/s, m, -, - |",
        "| 6 .. 6+N | z^(x_j) (physical: u_t^(x_j)) | m/s |",
        "| 7+N .. 7+2N | w^(x_j) (physical: u_x^(x_j), -) | m/s |",
        "| 8+2N .. 8+2N+n_delay | v^(1 + i/n_delay) = C1 Y^(t - i dt) | m/s |",
        "",
        "Cable velocity and slope follow as u_t = (z+w)/2 and u_x = (w-z)/(2c).",
        "",
    ]
    return lines


if __name__ == "__main__":
    print(topics_markdown())
