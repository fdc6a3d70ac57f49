"""The managed (lifecycle) controller: the transitions through its lifecycle_msgs services,
what it publishes in each state, the safe force on deactivate, a failed configure."""

from __future__ import annotations

import os
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rclpy")

from conftest import private_ros_context
from geometry_msgs.msg import WrenchStamped
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from dcv_control.core.config import load_params_files, scenario_from_params
from dcv_control.core.laws import make_law
from dcv_control.io import topics, wire
from dcv_control.io.estimate_msg import estimate_message
from dcv_control.ros.controller_node import SAFE_FORCE, ControllerNode
from dcv_control.ros.interfaces import ObserverEstimate
from dcv_control.ros.ros_io import qos_of

#: A bound on the spins a wait may take (a hang guard, not a timing assertion).
MAX_SPINS = 6000


class Harness:
    """The controller and a test node (lifecycle clients, estimate out, forces in)."""

    def __init__(self, context: Context, autostart: bool) -> None:
        params = [Parameter("controller.autostart", value=autostart)]
        self.ctrl = ControllerNode(context=context, parameter_overrides=params)
        self.node = Node("lifecycle_test", context=context)
        self.forces: list[tuple[int, float]] = []
        self.node.create_subscription(
            WrenchStamped,
            topics.FORCE.ros_name,
            lambda raw: self.forces.append(wire.decode_wrench(raw)),
            qos_of(topics.FORCE),
            raw=True,
        )
        self.est_pub = self.node.create_publisher(
            ObserverEstimate, topics.ESTIMATE.ros_name, qos_of(topics.ESTIMATE)
        )
        self.change = self.node.create_client(ChangeState, "controller/change_state")
        self.get = self.node.create_client(GetState, "controller/get_state")
        self.executor = SingleThreadedExecutor(context=context)
        for n in (self.ctrl, self.node):
            self.executor.add_node(n)

    def spin_until(self, done: Any, what: str) -> None:
        for _ in range(MAX_SPINS):
            if done():
                return
            self.executor.spin_once(timeout_sec=0.05)
        raise AssertionError(f"never happened: {what}")

    def call(self, client: Any, request: Any) -> Any:
        self.spin_until(client.service_is_ready, f"service {client.srv_name}")
        future = client.call_async(request)
        self.spin_until(future.done, f"reply of {client.srv_name}")
        return future.result()

    def state(self) -> int:
        return int(self.call(self.get, GetState.Request()).current_state.id)

    def transition(self, transition_id: int) -> bool:
        req = ChangeState.Request()
        req.transition.id = transition_id
        return bool(self.call(self.change, req).success)

    def send_estimate(self, est: Any, grid: Any) -> None:
        self.spin_until(lambda: self.est_pub.get_subscription_count() >= 1, "estimate matched")
        self.est_pub.publish(estimate_message(est))


def _estimate(grid: Any, k: int) -> Any:
    x = np.linspace(0.0, 1.0, grid.N + 1)
    return SimpleNamespace(
        t=k * grid.dt,
        X=0.3,
        Y=-1.2,
        b_L_hat=0.4,
        z=0.1 * np.sin(np.pi * x),
        w=-0.2 * np.cos(np.pi * x),
        v=np.full(grid.n_delay + 1, -0.5),
    )


@pytest.fixture
def context() -> Any:
    with private_ros_context(195 + os.getpid() % 5) as ctx:  # not test_bad_input's 150-189
        yield ctx


def test_lifecycle_transitions(context: Context) -> None:
    h = Harness(context, autostart=False)
    scenario = scenario_from_params(load_params_files(None))
    grid, m = scenario.grid, scenario.period_steps
    try:
        assert h.state() == State.PRIMARY_STATE_UNCONFIGURED
        assert h.ctrl.count_publishers(topics.FORCE.name) == 0  # no force publisher yet
        # a failed design (F1 outside its valid interval) leaves it unconfigured
        h.ctrl.set_parameters([Parameter("gains.F1", value=60.0)])
        assert not h.transition(Transition.TRANSITION_CONFIGURE)
        assert h.state() == State.PRIMARY_STATE_UNCONFIGURED
        assert h.ctrl.configure_error is not None and "F1" in str(h.ctrl.configure_error)
        h.ctrl.set_parameters([Parameter("gains.F1", value=0.0)])

        assert h.transition(Transition.TRANSITION_CONFIGURE)
        assert h.state() == State.PRIMARY_STATE_INACTIVE
        h.spin_until(lambda: h.ctrl.pub.get_subscription_count() >= 1, "force matched")
        h.send_estimate(_estimate(grid, 0), grid)
        h.spin_until(lambda: h.ctrl.counts["inactive_estimates"] == 1, "estimate counted")
        for _ in range(20):  # a force would have been sent in that callback
            h.executor.spin_once(timeout_sec=0.01)
        assert h.forces == []

        assert h.transition(Transition.TRANSITION_ACTIVATE)
        assert h.state() == State.PRIMARY_STATE_ACTIVE
        k = 5 * m
        est = _estimate(grid, k)
        h.send_estimate(est, grid)
        h.spin_until(lambda: len(h.forces) == 1, "a force when active")
        expected = make_law(scenario.law, scenario.law_context()).force(est)
        assert h.forces[0] == (wire.seconds_to_ns(k * grid.dt), expected)
        assert expected != SAFE_FORCE

        assert h.transition(Transition.TRANSITION_DEACTIVATE)
        h.spin_until(lambda: len(h.forces) == 2, "the safe force on deactivate")
        assert h.forces[1] == (wire.seconds_to_ns((k + m) * grid.dt), SAFE_FORCE)
        h.send_estimate(_estimate(grid, k + m), grid)
        h.spin_until(lambda: h.ctrl.counts["inactive_estimates"] == 2, "estimate counted")
        assert len(h.forces) == 2 and h.ctrl.counts["safe_forces"] == 1

        assert h.transition(Transition.TRANSITION_CLEANUP)
        assert h.state() == State.PRIMARY_STATE_UNCONFIGURED
        assert h.ctrl.count_publishers(topics.FORCE.name) == 0
        assert h.transition(Transition.TRANSITION_CONFIGURE)  # configurable again
        assert h.transition(Transition.TRANSITION_INACTIVE_SHUTDOWN)
        assert h.state() == State.PRIMARY_STATE_FINALIZED
    finally:
        h.executor.shutdown()
        h.ctrl.destroy_node()
        h.node.destroy_node()


def test_autostart_is_active(context: Context) -> None:
    h = Harness(context, autostart=True)
    try:
        assert h.state() == State.PRIMARY_STATE_ACTIVE
        assert h.ctrl.active and h.ctrl.state_label == "active"
    finally:
        h.executor.shutdown()
        h.ctrl.destroy_node()
        h.node.destroy_node()
