"""Faults and bad input injected into the running closed loop (lockstep, composed).

plant_sim, observer and controller run in one process on a private Context; the plant's
accelerometer and force topics are remapped through :class:`Injector`, a test-only node
that relays them and injects the faults (bad samples, a gap, bad stamps, lost forces).
Nothing of the observer, controller or plant is mocked. Each loop runs in a fresh
subprocess (``python test/test_faults.py SCENARIO``; several ROS runs in one process
have been flaky), which prints its measurements as JSON.

The measured figures are in docs/faults.md.
"""

from __future__ import annotations

import copy
import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("rclpy")

ROOT = Path(__file__).resolve().parent.parent
RAW_BATCH = "/test/raw/accel_batch"
PLANT_FORCE = "/test/plant/force"
DURATION = 3.0
BASE_PARAMS: dict[str, Any] = {
    "sim.duration": DURATION,
    "disturbance.enabled": False,  # the nominal model: the estimate error converges
    "sim.force_timeout": 0.1,
    "sim.start_subscribers": 1,
    "observer.sample_timeout": 0.01,
    "controller.period": 0.001,  # one sample per batch: faults per step
}
# Fault windows (simulation time, s).
NAN_WINDOW = (0.20, 0.25)
ABSURD_WINDOW = (0.25, 0.30)
FRAME_WINDOW = (0.30, 0.35)
STAMP_WINDOW = (0.35, 0.45)  # duplicates, stale (old) and future stamps
GAP_WINDOW = (1.0, 1.5)
FORCE_LOSS_WINDOW = (0.5, 0.55)
RESTART_AT = 1.5
LINK_DOWN_AT = 1.0  # simulation time (s) at which the plant's link goes down ...
LINK_DOWN_S = 1.6  # ... for this many wall seconds (no batch reaches the observer)


def run_loop(scenario: str) -> dict[str, Any]:
    """Run one closed loop with the faults of ``scenario``; return the measurements."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import Imu

    from dcv_control.io import topics, wire
    from dcv_control.ros import interfaces as msgs
    from dcv_control.ros.controller_node import ControllerNode
    from dcv_control.ros.observer_node import ObserverNode
    from dcv_control.ros.ros_io import qos_of, time_of
    from dcv_control.ros.ros_runtime import make_executor
    from dcv_plant_sim.ros.plant_sim_node import PlantSimNode

    class Injector(Node):
        """Relays the plant's accelerometer and the forces to the plant through fault hooks,
        and records what every node sends."""

        def __init__(self, context: Context, dt: float, tau: float) -> None:
            super().__init__("fault_injector", context=context)
            self.dt, self.tau = dt, tau
            self.accel_fault: Callable[[Imu, float], list[Imu]] = lambda m, t: [m]
            self.force_fault: Callable[[WrenchStamped, float], bool] = lambda m, t: True
            self.batch_fault: Callable[[wire.AccelBatch], bool] = lambda b: True
            self.pub_accel = self.create_publisher(Imu, topics.ACCEL.name, qos_of(topics.ACCEL))
            self.pub_batch = self.create_publisher(
                msgs.AccelBatch,
                topics.ACCEL_BATCH.name,
                qos_of(topics.ACCEL_BATCH),
            )
            self.pub_force = self.create_publisher(WrenchStamped, PLANT_FORCE, qos_of(topics.FORCE))
            self.create_subscription(
                msgs.AccelBatch,
                RAW_BATCH,
                self.on_raw_batch,
                qos_of(topics.ACCEL_BATCH),
                raw=True,
            )
            self.create_subscription(
                WrenchStamped, topics.FORCE.name, self.on_force, qos_of(topics.FORCE)
            )
            self.create_subscription(msgs.TruthSummary, topics.TRUTH.name, self.on_truth, 100)
            self.create_subscription(msgs.ObserverEstimate, topics.ESTIMATE.name, self.on_est, 100)
            self.create_subscription(
                type_of("diagnostic_msgs/DiagnosticArray"),
                topics.DIAGNOSTICS.name,
                self.on_diag,
                100,
            )
            self.forces: list[tuple[float, float]] = []
            self.truth: dict[int, tuple[float, float, float]] = {}
            self.est: dict[int, tuple[float, float]] = {}
            self.diag: list[tuple[str, int, dict[str, str]]] = []
            self.sim_t = 0.0

        def on_raw_batch(self, data: bytes) -> None:
            """The plant's batch split: each sample as an Imu through the fault hook, the
            applied forces as a batch without samples."""
            batch = wire.decode_accel_batch(data)
            if not self.batch_fault(batch):
                return  # the link is down
            n_delay = round(self.tau / self.dt)
            for i, a in enumerate(batch.samples):
                if batch.k_sample + i < n_delay:
                    continue  # nothing is taken before t = 0: the observer knows it reads 0
                t = (batch.k_sample + i) * self.dt  # arrival time t_k
                self.sim_t = t
                msg = Imu()
                msg.header.stamp = stamp_of(t - self.tau)
                msg.header.frame_id = wire.PAYLOAD_FRAME
                msg.linear_acceleration.x = a
                for m in self.accel_fault(msg, t):
                    self.pub_accel.publish(m)
            self.pub_batch.publish(wire.accel_batch(replace(batch, samples=())))

        def on_force(self, msg: WrenchStamped) -> None:
            t = time_of(msg.header.stamp)
            self.forces.append((t, float(msg.wrench.force.x)))
            if self.force_fault(msg, t):
                self.pub_force.publish(msg)

        def on_truth(self, msg: Any) -> None:
            for s in msg.steps:  # one per step
                self.truth[round(s.t / self.dt)] = (s.crane_velocity, s.payload_velocity, s.force)

        def on_est(self, msg: Any) -> None:
            self.est[round(msg.t / self.dt)] = (msg.crane_velocity, msg.payload_velocity)

        def on_diag(self, msg: Any) -> None:
            for st in msg.status:
                values = {kv.key: kv.value for kv in st.values}
                self.diag.append((st.name, int.from_bytes(st.level, "little"), values))

    def stamp_of(t: float) -> Any:
        from builtin_interfaces.msg import Time

        sec, nanosec = wire.split_stamp(wire.seconds_to_ns(t))
        return Time(sec=sec, nanosec=nanosec)

    def type_of(name: str) -> Any:
        pkg, cls = name.split("/")
        return getattr(__import__(f"{pkg}.msg", fromlist=[cls]), cls)

    def in_window(t: float, w: tuple[float, float]) -> bool:
        return w[0] - 1e-9 <= t < w[1] - 1e-9

    def bad_samples(msg: Imu, t: float) -> list[Imu]:
        if in_window(t, NAN_WINDOW):
            msg.linear_acceleration.x = math.nan if int(t / 0.001) % 2 else math.inf
        elif in_window(t, ABSURD_WINDOW):
            msg.linear_acceleration.x = 1.0e9
        elif in_window(t, FRAME_WINDOW):
            msg.header.frame_id = "crane"
        elif in_window(t, STAMP_WINDOW):
            dup = copy.deepcopy(msg)
            dup.linear_acceleration.x = 1.0e3 * (1.0 + msg.linear_acceleration.x)  # must lose
            old = copy.deepcopy(msg)
            old.header.stamp.sec -= 1  # one second old: stale
            future = copy.deepcopy(msg)
            future.header.stamp.sec += 10  # far ahead of /clock
            return [msg, dup, old, future]
        elif in_window(t, GAP_WINDOW):
            return []
        return [msg]

    link: dict[str, float] = {}

    def link_down(batch: wire.AccelBatch) -> bool:
        """Relay nothing for LINK_DOWN_S wall seconds from sim time LINK_DOWN_AT on."""
        if batch.k_force * 0.001 >= LINK_DOWN_AT and "down" not in link:
            link["down"] = time.monotonic()
        return "down" not in link or time.monotonic() - link["down"] > LINK_DOWN_S

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = Context()
    rclpy.init(context=context)
    params = [Parameter(k, value=v) for k, v in BASE_PARAMS.items()]
    remap = ["--ros-args", "-r", f"{topics.ACCEL_BATCH.name}:={RAW_BATCH}"]
    remap += ["-r", f"{topics.FORCE.name}:={PLANT_FORCE}"]
    executor = make_executor(context)  # the nodes' own executor (EventsExecutor)
    nodes: list[Node] = []
    crashed: list[str] = []
    restart = {"down_at": None, "up_at": None, "k0": None}
    try:
        observer: Any = ObserverNode(context=context, parameter_overrides=params)
        controller = ControllerNode(context=context, parameter_overrides=params)
        grid = observer.grid
        inj = Injector(context, grid.dt, grid.tau)
        if scenario == "samples":
            inj.accel_fault = bad_samples
        elif scenario == "force_loss_restart":
            inj.force_fault = lambda m, t: not in_window(t, FORCE_LOSS_WINDOW)
        elif scenario == "link_down":
            inj.batch_fault = link_down
        for n in (observer, controller, inj):
            nodes.append(n)
            executor.add_node(n)
        # the matched endpoints before the plant starts: the observer reads the relayed
        # batch, the controller reads the estimate, the injector reads the force (the
        # plant's own force subscription is remapped, so it is not counted here)
        deadline = time.monotonic() + 60.0
        while not (
            inj.pub_accel.get_subscription_count() >= 1
            and observer.pub.get_subscription_count() >= 1
            and controller.pub.get_subscription_count() >= 1
        ):
            assert time.monotonic() < deadline, "the nodes did not discover each other"
            executor.spin_once(timeout_sec=0.05)
        plant = PlantSimNode(context=context, parameter_overrides=params, cli_args=remap)
        nodes.append(plant)
        executor.add_node(plant)
        wall0 = time.monotonic()
        deadline = time.monotonic() + 240.0
        while not plant.done and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if scenario == "force_loss_restart" and restart["down_at"] is None:
                if plant.plant.t >= RESTART_AT:
                    restart["down_at"] = plant.plant.k
                    executor.remove_node(observer)
                    nodes.remove(observer)
                    observer.destroy_node()
                    down_until = time.monotonic() + 0.3
                    while time.monotonic() < down_until:
                        executor.spin_once(timeout_sec=0.01)
                    observer = ObserverNode(context=context, parameter_overrides=params)
                    nodes.append(observer)
                    executor.add_node(observer)
                    restart["up_at"] = plant.plant.k
        wall = time.monotonic() - wall0
        for _ in range(50):
            executor.spin_once(timeout_sec=0.01)
        if scenario == "force_loss_restart":
            restart["k0"] = observer.seq.k0
        result = {
            "done": plant.done,
            "wall_s": wall,
            "dt": grid.dt,
            "plant_counts": dict(plant.counts),
            "observer_counts": observer.all_counts(),
            "controller_counts": dict(controller.counts),
            "forces": inj.forces,
            "truth": {str(k): v for k, v in inj.truth.items()},
            "est": {str(k): v for k, v in inj.est.items()},
            "diag": inj.diag,
            "restart": restart,
            "crashed": crashed,
        }
    finally:
        executor.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.shutdown(context=context)
    return result


SCENARIOS = ("samples", "force_loss_restart", "link_down")


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, Any]]:
    """Both fault runs, started in parallel as subprocesses (one ROS run per process)."""
    tmp = tmp_path_factory.mktemp("faults")
    procs = {}
    for i, scenario in enumerate(SCENARIOS):
        env = dict(os.environ)
        env["ROS_DOMAIN_ID"] = str(1 + (os.getpid() + 7 * i) % 18)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
        cmd = [sys.executable, str(Path(__file__)), scenario, str(tmp / f"{scenario}.json")]
        procs[scenario] = subprocess.Popen(
            cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
    out = {}
    for scenario, proc in procs.items():
        _stdout, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 0, f"{scenario}: {stderr[-4000:]}"
        out[scenario] = json.loads((tmp / f"{scenario}.json").read_text())
    return out


def steps_in(window: tuple[float, float], dt: float) -> int:
    """Number of grid steps whose time lies in the window."""
    return sum(1 for k in range(round(DURATION / dt)) if window[0] <= k * dt < window[1])


def check_loop_health(res: dict[str, Any]) -> list[float]:
    """The run finished, no node crashed, every published and applied force is finite."""
    assert res["done"] and not res["crashed"]
    n = round(DURATION / res["dt"])
    assert res["plant_counts"]["steps"] == n
    forces = [f for _t, f in res["forces"]]
    assert forces and all(math.isfinite(f) for f in forces)
    assert all(math.isfinite(v[2]) for v in res["truth"].values())
    assert res["controller_counts"]["nonfinite_forces"] == 0
    return forces


def warned(res: dict[str, Any], node: str, key: str) -> bool:
    """A WARN (level 1) status of ``node`` reports ``key`` > 0."""
    return any(
        name == node and level == 1 and int(values.get(key, "0")) > 0
        for name, level, values in res["diag"]
    )


def force_bound(res: dict[str, Any], window: tuple[float, float]) -> float:
    """max |force| the controller published for steps in the window (N)."""
    return max(abs(f) for t, f in res["forces"] if window[0] <= t < window[1])


def test_bad_samples_and_gap(results: dict[str, dict[str, Any]]) -> None:
    res = results["samples"]
    check_loop_health(res)
    dt = res["dt"]
    c = res["observer_counts"]
    n_nan, n_abs, n_frame = (steps_in(w, dt) for w in (NAN_WINDOW, ABSURD_WINDOW, FRAME_WINDOW))
    n_stamp, n_gap = steps_in(STAMP_WINDOW, dt), steps_in(GAP_WINDOW, dt)
    n_bad = n_nan + n_abs + n_frame
    # a sample later than sample_timeout on a loaded machine is predicted as missing and
    # then dropped as stale: every sample is consumed, rejected, missing-then-stale or dropped
    late = c["missing"] - n_gap
    assert late >= 0
    assert n_bad - late <= c["rejected"] <= n_bad
    assert n_frame - late <= c["rejected_frame"] <= n_frame
    assert c["future"] == n_stamp
    assert c["duplicate"] >= n_stamp - late and c["stale"] >= n_stamp
    assert warned(res, "dcv/observer", "rejected") and warned(res, "dcv/observer", "missing")
    ts, es = estimate_error(res)
    rec = recovery_time(ts, es, GAP_WINDOW[0], GAP_WINDOW[1])
    print(
        f"\nsamples: rejected {c['rejected']} (frame {c['rejected_frame']}), duplicate "
        f"{c['duplicate']}, stale {c['stale']}, future {c['future']}, missing {c['missing']}; "
        f"gap recovery {rec:.3f} s; |U| <= {force_bound(res, GAP_WINDOW):.4g} N in the gap, "
        f"<= {force_bound(res, (NAN_WINDOW[0], STAMP_WINDOW[1])):.4g} N in the bad samples"
    )
    assert rec < DURATION - GAP_WINDOW[1]
    assert es[-1] < min(es[: round(GAP_WINDOW[0] / dt)])  # converged past the pre-gap level


def test_force_loss_and_observer_restart(results: dict[str, dict[str, Any]]) -> None:
    res = results["force_loss_restart"]
    check_loop_health(res)
    dt = res["dt"]
    p = res["plant_counts"]
    n_lost = steps_in(FORCE_LOSS_WINDOW, dt)
    assert p["timeouts"] >= n_lost
    assert warned(res, "dcv/plant_sim", "timeouts")
    # after the loss the plant applies the controller's forces again (lockstep resumed).
    # On a loaded machine a force can also arrive later than sim.force_timeout (wall s):
    # the plant then holds and counts a timeout. Every step that did not apply the sent
    # force must be explained by such an extra timeout; without lockstep resuming,
    # hundreds of steps would differ against a few extra timeouts.
    extra = p["timeouts"] - n_lost
    sent = {round(t / dt): f for t, f in res["forces"]}

    def held(k: int) -> bool:
        return res["truth"][str(k + 1)][2] != sent.get(k)

    resumed = [k for k in range(round(0.6 / dt), round(1.4 / dt)) if held(k)]
    assert len(resumed) <= extra, f"{len(resumed)} steps held, {extra} extra timeouts"
    r = res["restart"]
    assert r["down_at"] <= r["up_at"] <= r["k0"]
    assert res["observer_counts"]["published"] == round(DURATION / dt) - r["k0"]
    n = round(DURATION / dt)
    mismatched = [k for k in range(r["k0"], n - 1) if held(k)]
    late = [k for k in mismatched if k >= r["k0"] + 100]  # lockstep within 100 steps
    assert len(resumed) + len(late) <= extra, f"held after the restart: {late[:10]}"
    synced = (max(mismatched) + 1) if mismatched else r["k0"]
    ts, es = estimate_error(res)
    rec = recovery_time(ts, es, RESTART_AT - 0.05, r["k0"] * dt)
    print(
        f"\nforce loss: {p['timeouts']} timeouts ({n_lost} lost steps + the restart), "
        f"|U applied| <= {max(abs(res['truth'][str(k)][2]) for k in range(500, 560)):.4g} N; "
        f"observer down at step {r['down_at']}, restarted at step {r['k0']}, estimate back "
        f"at the pre-restart level {rec:.3f} s after the restart; lockstep again from step "
        f"{synced}"
    )
    assert rec < DURATION - RESTART_AT


def test_link_down_is_reported_and_recovered(results: dict[str, dict[str, Any]]) -> None:
    """No batch reaches the observer for 1.6 wall s: it says so in /diagnostics (WARN,
    waiting_s >= 1) while nothing comes, then predicts without the lost samples, holds the
    lost forces and runs to the end."""
    res = results["link_down"]
    check_loop_health(res)
    c = res["observer_counts"]
    waits = [
        float(v["waiting_s"])
        for name, level, v in res["diag"]
        if name == "dcv/observer" and level == 1 and "waiting_s" in v
    ]
    assert waits and max(waits) >= 1.0, "no WARN while the observer waited"
    # (more forces are held on a loaded machine: with samples as Imu messages, a sample
    # ahead of its force batch by sample_timeout holds the force; test_period.py has the
    # exact bookkeeping of a lost batch)
    assert c["missing"] > 0 and c["force_holds"] > 0
    assert c["published"] == round(DURATION / res["dt"])  # every step has its estimate
    print(
        f"\nlink down: observer waited {max(waits):.2f} s (reported), then {c['missing']} "
        f"samples missing, {c['force_holds']} forces held"
    )


def estimate_error(res: dict[str, Any]) -> tuple[list[float], list[float]]:
    """(t, max(|X - X^|, |Y - Y^|)) at the steps with both truth and estimate."""
    ts, es = [], []
    for key, (xh, yh) in sorted(res["est"].items(), key=lambda kv: int(kv[0])):
        if key in res["truth"]:
            x, y, _ = res["truth"][key]
            ts.append(int(key) * res["dt"])
            es.append(max(abs(x - xh), abs(y - yh)))
    return ts, es


def recovery_time(ts: list[float], es: list[float], start: float, end: float) -> float:
    """Time after ``end`` until the error is back at (and stays below) its level at ``start``."""
    ref = min((abs(t - start), e) for t, e in zip(ts, es, strict=True))[1]
    after = [(t, e) for t, e in zip(ts, es, strict=True) if t >= end]
    back = None
    for t, e in after:
        if e > ref:
            back = None
        elif back is None:
            back = t
    return math.inf if back is None else back - end


if __name__ == "__main__":
    Path(sys.argv[2]).write_text(json.dumps(run_loop(sys.argv[1])))
