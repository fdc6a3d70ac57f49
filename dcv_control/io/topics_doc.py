"""The topic reference ``msg_docs/topics.md``, generated from :mod:`dcv_control.io.topics`
and the ``.msg`` files of ``dcv_crane_msgs``: ``python -m dcv_control.io.topics_doc >
msg_docs/topics.md`` (``test/test_config.py`` keeps the committed file in sync).
"""

from __future__ import annotations

from dcv_control.io import msg_types
from dcv_control.io.topics import (
    ACCEL_BATCH,
    ACCEL_BATCH_LAYOUT,
    GENERAL_TYPED_TOPICS,
    KNOWN_TOPICS,
    TRUTH,
    TRUTH_SUMMARY_LAYOUT,
    TYPED_TOPICS,
    TopicSpec,
)

__all__ = ["msg_fields", "topics_markdown"]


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


def topics_markdown() -> str:
    """The topic reference ``msg_docs/topics.md`` (generated; a test keeps it in sync)."""
    texts = msg_types.msg_texts()
    lines = [
        "# Topics of the DCV crane system",
        "",
        "Generated from `dcv_control/io/topics.py` and the `.msg` files of `dcv_crane_msgs`"
        " by `python -m dcv_control.io.topics_doc`; do not edit.",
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
