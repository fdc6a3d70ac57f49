"""dcv-replay on a bag recorded by the offline runner: forces reproduced; what-if runs."""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps.replay import DEFAULT_TOLERANCE, command, replay
from dcv_control.apps.replay_params import ReplayError, parse_set
from dcv_control.apps.replay_streams import read_custom_data
from dcv_control.core.config import Scenario, known_parameter_names, load_scenario
from dcv_control.core.model import ModelError
from dcv_control.core.schema import scope_names
from dcv_control.io import wire
from dcv_control.io.recorded_run import load_run
from dcv_control.io.recording import BagRecorder, read_counts
from dcv_control.io.scenario_record import (
    params_from_custom_data,
    scenario_custom_data,
    scenario_params,
)
from dcv_control.io.topics import ACCEL, CLOCK

#: A coarser grid than the default (N = 507 instead of 2028) keeps the test fast.
DT = 0.004
DURATION = 1.0  # s; the forces start at t = tau = 0.1 s


@dataclass
class Recorded:
    bag: Path
    scenario: Scenario
    force: np.ndarray
    b_L: np.ndarray
    steps: int


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Recorded:
    from dcv_control.apps.runner import run_scenario

    base = load_scenario()
    # a control period of two steps: the replay sees forces held over the period
    scenario = replace(base, sim=replace(base.sim, dt=DT), period=2 * DT)
    bag = tmp_path_factory.mktemp("replay") / "run"
    run = run_scenario(scenario, duration=DURATION, out=bag)
    assert run.status == 0
    steps = run.force.size - 1
    return Recorded(bag, scenario, run.force[:steps].copy(), run.b_L.copy(), steps)


def test_bag_carries_its_scenario(recorded: Recorded) -> None:
    params = params_from_custom_data(read_custom_data(recorded.bag), str(recorded.bag))
    assert params is not None
    # the scenario-scope parameters and the law's (controller scope)
    assert set(params) == set(known_parameter_names()) | set(scope_names("controller"))
    assert params == scenario_params(recorded.scenario)
    assert params["sim.dt"] == DT


@pytest.mark.parametrize("observer_input", ["recorded", "replayed"])
def test_same_gains_reproduce_the_recorded_forces(recorded: Recorded, observer_input: str) -> None:
    res = replay(recorded.bag, observer_input=observer_input)  # type: ignore[arg-type]
    assert res.status == 0, res.message
    assert res.expect_reproduction and res.reproduced
    assert res.overrides == {}
    assert res.replayed_force.size == recorded.steps
    assert np.array_equal(res.recorded_force, recorded.force)
    assert res.rel_diff <= DEFAULT_TOLERANCE
    assert np.max(np.abs(res.replayed_force - recorded.force)) <= DEFAULT_TOLERANCE * np.max(
        np.abs(recorded.force)
    )
    assert np.max(np.abs(recorded.force)) > 1e5  # the loop did act


def test_what_if_L1_differs_and_is_reproducible(
    recorded: Recorded, capsys: pytest.CaptureFixture[str]
) -> None:
    first = replay(recorded.bag, set_values=["L1=0.2"])
    assert first.status == 0
    assert not first.expect_reproduction
    assert first.overrides == {"gains.L1": (0.1, 0.2)}
    assert first.rel_diff > 1e-3, first.message
    assert "gains.L1 = 0.2" in first.message
    assert command([str(recorded.bag), "--set", "L1=0.2", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["mode"] == "open-loop" and summary["observer_input"] == "recorded"
    assert summary["force_max_abs_diff_N"] == first.max_abs_diff  # same bag + flags: same numbers
    again = replay(recorded.bag, set_values={"gains.L1": 0.2})
    assert np.array_equal(again.replayed_force, first.replayed_force)
    assert np.array_equal(again.estimate_bL, first.estimate_bL)  # type: ignore[arg-type]


def test_closed_loop_reproduces_the_run(recorded: Recorded) -> None:
    res = replay(recorded.bag, closed_loop=True)
    assert res.status == 0 and res.mode == "closed-loop" and res.observer_input is None
    assert res.reproduced and res.rel_diff <= DEFAULT_TOLERANCE
    assert res.b_L is not None and np.array_equal(res.b_L, recorded.b_L)


def test_out_writes_a_new_bag_that_replays_itself(recorded: Recorded, tmp_path: Path) -> None:
    out = tmp_path / "whatif"
    res = replay(recorded.bag, set_values=["F0=9e5"], observer_input="replayed", out=out)
    assert res.rel_diff > 1e-4
    run = load_run(out)
    assert np.array_equal(run.force, res.replayed_force[::2])  # one force per period
    assert run.loop is not None and np.array_equal(run.loop.applied, res.replayed_force)
    assert read_counts(out) == read_counts(recorded.bag)  # same topics, same message counts
    custom = read_custom_data(out)
    assert custom["gains.F0"] == "900000.0" and custom["dcv.replay.observer_input"] == "replayed"
    # the new bag carries the what-if scenario and its own forces: replaying it reproduces it
    again = replay(out)
    assert again.expect_reproduction and again.status == 0, again.message
    assert again.max_abs_diff == 0.0
    with pytest.raises(ReplayError, match="exists"):
        replay(recorded.bag, out=out)


@pytest.mark.parametrize(
    ("entry", "pattern"),
    [
        ("L2=0.1", r"--set L2: unknown parameter 'L2'; did you mean 'L[01]'\?"),
        ("L1=abc", r"--set L1=abc: value 'abc' of gains\.L1 must be a number"),
        ("L1=nan", r"value 'nan' of gains\.L1 must be finite"),
        ("L1", r"--set 'L1' must be NAME=VALUE"),
        ("seed=x", r"value 'x' of disturbance\.seed must be an integer"),
    ],
)
def test_bad_set_entries_are_named(
    recorded: Recorded, entry: str, pattern: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(ReplayError, match=pattern):
        replay(recorded.bag, set_values=[entry])
    assert command([str(recorded.bag), "--set", entry]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dcv-replay: ") and entry.split("=")[0] in err


def test_gains_checked_with_the_model_messages(
    recorded: Recorded, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(ModelError, match=r"gains rejected: L1 = -0\.3 must exceed -0\.245"):
        replay(recorded.bag, set_values=["L1=-0.3"])
    assert command([str(recorded.bag), "--set", "L1=-0.3"]) == 2
    assert "L1 = -0.3 must exceed" in capsys.readouterr().err


def test_set_names() -> None:
    assert parse_set(["L1=0.2", "F0=9e5", "ML=5e5", "disturbance.enabled=false"]) == {
        "gains.L1": 0.2,
        "gains.F0": 9e5,
        "model.ML": 5e5,
        "disturbance.enabled": False,
    }
    assert parse_set(["tau=0.2", "controller.saturation=1e6"]) == {
        "delay.tau": 0.2,
        "controller.saturation": 1e6,
    }


def test_open_loop_keeps_the_recorded_grid(recorded: Recorded) -> None:
    with pytest.raises(ReplayError, match=r"sim\.dt changes grid\.N .*--closed-loop"):
        replay(recorded.bag, set_values=["sim.dt=0.002"])


def test_observer_input_is_open_loop_only(
    recorded: Recorded, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [str(recorded.bag), "--closed-loop", "--observer-input", "replayed"]
    assert command(argv) == 2
    assert "--observer-input applies to open-loop replay" in capsys.readouterr().err


def _accel_only_bag(path: Path, scenario: Scenario, custom: dict[str, str] | None) -> None:
    tau_ns = wire.seconds_to_ns(scenario.grid.tau)
    with BagRecorder(path, custom_data=custom) as rec:
        for k in range(5):
            ns = wire.seconds_to_ns(k * scenario.grid.dt)
            rec.write(CLOCK, ns, wire.clock(ns))
            rec.write(ACCEL, ns + tau_ns, wire.imu(ns, 0.0))  # taken at t_k, arrives t_k + tau


def test_bag_without_force_stream(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = load_scenario()
    bag = tmp_path / "noforce"
    _accel_only_bag(bag, scenario, scenario_custom_data(scenario))
    with pytest.raises(ReplayError, match=r"has no /dcv/crane/force messages"):
        replay(bag)
    assert command([str(bag)]) == 2
    assert "/dcv/crane/force" in capsys.readouterr().err


def test_bag_without_scenario(tmp_path: Path) -> None:
    bag = tmp_path / "noscenario"
    _accel_only_bag(bag, load_scenario(), None)
    with pytest.raises(ReplayError, match=r"carries no scenario.*--params"):
        replay(bag)
    with pytest.raises(ReplayError, match="does not exist"):
        replay(tmp_path / "missing")


def test_a_lost_force_message_is_bridged(recorded: Recorded, tmp_path: Path) -> None:
    from rosbags.rosbag2 import Reader

    from dcv_control.io.topics import ACCEL_BATCH, ALL_TOPICS, VIZ_TOPICS

    lost = 150  # the first step of a period (2 steps): the first force of its batch
    bag = tmp_path / "lost"
    specs = {t.name: t for t in (*ALL_TOPICS, *VIZ_TOPICS)}
    custom = read_custom_data(recorded.bag)
    with (
        Reader(recorded.bag) as reader,
        BagRecorder(bag, specs.values(), custom_data=custom) as rec,
    ):
        dt_ns = recorded.scenario.grid.dt * 1e9
        for conn, ts, raw in reader.messages():
            if conn.topic == ACCEL_BATCH.name:
                b = wire.decode_accel_batch(raw)
                if b.k_force == lost:  # the applied force of step `lost` was lost
                    raw = wire.accel_batch(replace(b, k_force=lost + 1, forces=b.forces[1:]))
            rec.write(specs[conn.topic], ts, raw)
        assert round(recorded.scenario.grid.dt * 1e9) == round(dt_ns)
    res = replay(bag)
    assert res.status == 0 and res.reproduced, res.message
    assert np.isnan(res.recorded_force[lost]) and res.summary()["force_missing_steps"] == 1
    assert res.replayed_force[lost] == recorded.force[lost] != 0.0
    assert any("lacks 1 of" in w for w in res.warnings)
