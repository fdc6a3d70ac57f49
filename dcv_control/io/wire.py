"""CDR bytes of every DCV topic, built and decoded without ROS: the one module the
runner, the nodes, the recorder and the readers import (``wire.X``).

The offline runner writes bags through these builders; the ROS nodes publish the
same bytes (``Publisher.publish`` of serialised bytes) and hand the recorder the
bytes they receive. ``test/test_wire.py`` checks that rclpy's serialisation and
these builders agree byte for byte except in CDR alignment padding, which rclpy
leaves uninitialised (garbage that changes from call to call) and these builders
zero, as rosbags does; :func:`canonical` zeroes the padding of any message.

The names live in four modules, one concern each, and are all importable from here:

- :mod:`dcv_control.io.cdr`: little-endian plain CDR (header ``00 01 00 00``), stamps
  (integer ns of simulation time, none before ``t = 0``: :class:`WireError`), frame ids
  and run-id tags, the encoder and the cursor;
- :mod:`dcv_control.io.wire_std`: the standard ROS 2 messages (Clock, Imu, WrenchStamped,
  DiagnosticArray, ParameterEvent) and the rosbags typestore (:func:`decode`,
  :func:`canonical`);
- :mod:`dcv_control.io.wire_typed`: the ``dcv_crane_msgs`` messages of the state topics
  (``AccelBatch``, ``ObserverEstimate``, ``ObserverPhysical``, ``TruthState``,
  ``TruthSummary``; ``msg_docs/topics.md``);
- :mod:`dcv_control.io.wire_legacy`: the ``std_msgs/msg/Float64MultiArray`` layout of
  bags recorded before those types (:data:`LEGACY_ARRAY_TYPE`), and the decoders that
  take the message type a bag names and give the same result for both
  (:func:`decode_accel_batch`, :func:`layout_vector`).
"""

from __future__ import annotations

from dcv_control.io.cdr import (
    CABLE_FRAME,
    CDR_HEADER,
    CRANE_FRAME,
    NS_PER_S,
    PAYLOAD_FRAME,
    PLANT_FRAME,
    RUN_SEPARATOR,
    FloatArray,
    WireError,
    join_stamp,
    seconds_to_ns,
    split_frame,
    split_stamp,
    tagged_frame,
)
from dcv_control.io.wire_legacy import (
    LEGACY_ARRAY_TYPE,
    batch_from_vector,
    decode_accel_batch,
    decode_float64_array,
    float64_array,
    from_layout_vector,
    layout_vector,
)
from dcv_control.io.wire_std import (
    DIAG_ERROR,
    DIAG_OK,
    DIAG_STALE,
    DIAG_WARN,
    PARAMETER_BOOL,
    PARAMETER_BOOL_ARRAY,
    PARAMETER_BYTE_ARRAY,
    PARAMETER_DOUBLE,
    PARAMETER_DOUBLE_ARRAY,
    PARAMETER_INTEGER,
    PARAMETER_INTEGER_ARRAY,
    PARAMETER_NOT_SET,
    PARAMETER_STRING,
    PARAMETER_STRING_ARRAY,
    DiagnosticStatus,
    ImuSample,
    ParameterInput,
    ParameterScalar,
    canonical,
    clock,
    decode,
    decode_clock,
    decode_header_stamp,
    decode_imu,
    decode_parameter_event_node,
    decode_wrench,
    decode_wrench_frame,
    diagnostic_array,
    imu,
    parameter_event,
    typestore,
    wrench,
)
from dcv_control.io.wire_typed import (
    ACCEL_BATCH_TYPE,
    ESTIMATE_PHYSICAL_TYPE,
    ESTIMATE_TYPE,
    TRUTH_STATE_TYPE,
    TRUTH_SUMMARY_TYPE,
    TRUTH_TENSION_TYPE,
    AccelBatch,
    StateMessage,
    accel_batch,
    decode_state,
    decode_truth_summary,
    estimate,
    estimate_physical,
    truth_state,
    truth_summary,
    truth_tension,
)

__all__ = [
    "ACCEL_BATCH_TYPE",
    "CABLE_FRAME",
    "CDR_HEADER",
    "CRANE_FRAME",
    "DIAG_ERROR",
    "DIAG_OK",
    "DIAG_STALE",
    "DIAG_WARN",
    "ESTIMATE_PHYSICAL_TYPE",
    "ESTIMATE_TYPE",
    "LEGACY_ARRAY_TYPE",
    "NS_PER_S",
    "PARAMETER_BOOL",
    "PARAMETER_BOOL_ARRAY",
    "PARAMETER_BYTE_ARRAY",
    "PARAMETER_DOUBLE",
    "PARAMETER_DOUBLE_ARRAY",
    "PARAMETER_INTEGER",
    "PARAMETER_INTEGER_ARRAY",
    "PARAMETER_NOT_SET",
    "PARAMETER_STRING",
    "PARAMETER_STRING_ARRAY",
    "PAYLOAD_FRAME",
    "PLANT_FRAME",
    "RUN_SEPARATOR",
    "TRUTH_STATE_TYPE",
    "TRUTH_SUMMARY_TYPE",
    "TRUTH_TENSION_TYPE",
    "AccelBatch",
    "DiagnosticStatus",
    "FloatArray",
    "ImuSample",
    "ParameterInput",
    "ParameterScalar",
    "StateMessage",
    "WireError",
    "accel_batch",
    "batch_from_vector",
    "canonical",
    "clock",
    "decode",
    "decode_accel_batch",
    "decode_clock",
    "decode_float64_array",
    "decode_header_stamp",
    "decode_imu",
    "decode_parameter_event_node",
    "decode_state",
    "decode_truth_summary",
    "decode_wrench",
    "decode_wrench_frame",
    "diagnostic_array",
    "estimate",
    "estimate_physical",
    "float64_array",
    "from_layout_vector",
    "imu",
    "join_stamp",
    "layout_vector",
    "parameter_event",
    "seconds_to_ns",
    "split_frame",
    "split_stamp",
    "tagged_frame",
    "truth_state",
    "truth_summary",
    "truth_tension",
    "typestore",
    "wrench",
]
