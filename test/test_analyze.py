"""dcv-analyze on a bag recorded from a real Plant open-loop run: numbers equal the truth."""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps.analyze import command
from dcv_control.apps.run_summary import CSV_COLUMNS, summarize
from dcv_control.core.config import load_scenario
from dcv_control.io import wire
from dcv_control.io.recorded_run import load_run
from dcv_control.io.recording import BagRecorder
from dcv_control.io.topics import (
    ALL_TOPICS,
    CLOCK,
    DIAGNOSTICS,
    ESTIMATE,
    FORCE,
    TRUTH,
    TRUTH_STATE,
)

STEPS = 2500
DECIMATION = 100
EST_EVERY = 20
EST_OFFSET = 0.125  # synthetic observer error (m/s) on X, Y, z, w ...
EST_SPIKE = 0.5  # ... and one node of w^ off by this much


@dataclass
class Truth:
    """What the test wrote, straight from the plant."""

    t: np.ndarray
    X: np.ndarray
    Y: np.ndarray
    bL: np.ndarray
    E: np.ndarray
    U: np.ndarray
    counts: dict[str, int]
    last_state_err: float


def _force(t: float) -> float:
    return 2.0e5 * math.sin(2.0 * t) * math.exp(-0.5 * t)  # open loop: a fixed input


def record_plant_run(bag: Path, steps: int = STEPS) -> Truth:
    from dcv_plant_sim.core.plant import Plant

    # the literal-scale disturbance makes the open-loop plant run away (b_L ~ 2.6 km at 3 s)
    plant = Plant(load_scenario(), disturbance_enabled=False)
    rows: list[tuple[float, ...]] = []
    with BagRecorder(bag, custom_data={"model.L": "1000.0"}) as rec:
        for k in range(steps + 1):
            o = plant.outputs()
            U = _force(o.t)
            ns = wire.seconds_to_ns(o.t)
            rec.write(CLOCK, ns, wire.clock(ns))
            rec.write(FORCE, ns, wire.wrench(ns, U))
            summary = (o.t, o.X, o.Y, o.b0, o.b_L, o.cable_energy, o.payload_acceleration, U)
            rec.write(TRUTH, ns, wire.truth_summary(summary))
            rows.append((o.t, o.X, o.Y, o.b_L, o.cable_energy, U))
            z, w = plant.z.copy(), plant.w.copy()
            if k % EST_EVERY == 0:  # estimate first, truth state after: both orders are paired
                w_hat = w + EST_OFFSET
                w_hat[7] += EST_SPIKE
                est = wire.estimate(
                    o.t,
                    o.X + EST_OFFSET,
                    o.Y - EST_OFFSET,
                    o.b_L,
                    z - EST_OFFSET,
                    w_hat,
                    np.zeros(plant.n_delay + 1),
                )
                rec.write(ESTIMATE, ns, est)
            if k % DECIMATION == 0:
                rec.write(TRUTH_STATE, ns, wire.truth_state(o.t, o.X, o.Y, o.b0, o.b_L, z, w))
            if k < steps:
                plant.step(U)
        counts = rec.counts
    a = np.array(rows)
    return Truth(
        a[:, 0],
        a[:, 1],
        a[:, 2],
        a[:, 3],
        a[:, 4],
        a[:, 5],
        counts,
        last_state_err=EST_OFFSET + EST_SPIKE,
    )


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Truth]:
    bag = tmp_path_factory.mktemp("analyze") / "openloop"
    return bag, record_plant_run(bag)


def run_cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    rc = command(list(argv), out=out, err=err)
    return rc, out.getvalue(), err.getvalue()


def test_json_equals_ground_truth(recorded: tuple[Path, Truth]) -> None:
    bag, truth = recorded
    rc, out, err = run_cli(str(bag), "--json")
    assert rc == 0, err
    doc = json.loads(out)
    assert doc["t_end_s"] == truth.t[-1]
    assert doc["payload_displacement_final_m"] == truth.bL[-1]
    assert doc["payload_tolerance_m"] == 2.5
    assert doc["payload_within_tolerance"] == bool(abs(truth.bL[-1]) <= 2.5)
    assert doc["cable_energy_initial_J"] == truth.E[0]
    assert doc["cable_energy_final_J"] == truth.E[-1]
    half = truth.t >= truth.t[0] + 0.5 * (truth.t[-1] - truth.t[0])
    lam = -np.polyfit(truth.t[half], np.log(truth.E[half]), 1)[0]
    assert doc["energy_decay_rate_per_s"] == pytest.approx(lam, rel=1e-12)
    assert doc["force_max_abs_N"] == np.max(np.abs(truth.U))
    assert doc["force_final_abs_N"] == abs(truth.U[-1])
    assert doc["observer_error_linf_final"] == pytest.approx(truth.last_state_err, abs=1e-12)
    assert doc["observer_error_time_s"] == truth.t[(STEPS // DECIMATION) * DECIMATION]
    assert doc["topics"] == truth.counts
    assert set(doc["topics"]) == {s.name for s in ALL_TOPICS}


def test_csv_equals_ground_truth(recorded: tuple[Path, Truth], tmp_path: Path) -> None:
    bag, truth = recorded
    out = tmp_path / "run.csv"
    rc, _out, err = run_cli(str(bag), "--csv", str(out))
    assert rc == 0, err
    with out.open() as f:
        reader = csv.reader(f)
        assert tuple(next(reader)) == CSV_COLUMNS
        got = np.array([[float(x) for x in row] for row in reader])
    expected = np.column_stack([truth.t, truth.X, truth.Y, truth.bL, truth.E, truth.U])
    # force stamps are t rounded to ns
    np.testing.assert_allclose(got[:, 0], truth.t, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(got[:, 1:6], expected[:, 1:])
    assert got.shape[1] == len(CSV_COLUMNS)  # crane_position_m, applied_force_N beside them


def test_zero_order_hold_on_force_time_base(tmp_path: Path) -> None:
    """Truth every 10 ms, force every 1 ms: the CSV holds the last truth sample."""
    bag = tmp_path / "zoh"
    with BagRecorder(bag, handle_signals=False) as rec:
        for k in range(50):
            ns = k * 1_000_000
            if k % 10 == 0:
                rec.write(TRUTH, ns, wire.truth_summary([k / 1e3, k, -k, 0, 2 * k, 100 - k, 0, 0]))
            rec.write(FORCE, ns, wire.wrench(ns, float(k)))
    rows = np.loadtxt(_csv(bag, tmp_path), delimiter=",", skiprows=1)
    assert rows.shape == (50, 8)
    np.testing.assert_array_equal(rows[:, 1], (np.arange(50) // 10) * 10)
    np.testing.assert_array_equal(rows[:, 5], np.arange(50))


def test_node_faults_are_the_last_reports_nonzero_fault_counters(tmp_path: Path) -> None:
    """Two /diagnostics reports per node written, read back: node_faults holds the fault
    counters (not other values) of each node's last report that are nonzero."""
    bag = tmp_path / "diag"

    def status(name: str, **values: int) -> wire.DiagnosticStatus:
        return wire.DiagnosticStatus(name, values={k: str(v) for k, v in values.items()})

    reports = [
        [status("dcv/observer", missing=3, published=7), status("dcv/plant_sim", overruns=1)],
        [
            status("dcv/observer", missing=10, force_holds=10, stale=0, published=99),
            status("dcv/plant_sim", overruns=0, deadline_misses=0, steps=500),
            status("dcv/controller", stale_estimates=0),
        ],
    ]
    with BagRecorder(bag, handle_signals=False) as rec:
        for k, statuses in enumerate(reports):
            ns = k * 1_000_000_000
            rec.write(TRUTH, ns, wire.truth_summary([float(k), 0, 0, 0, 0, 1, 0, 0]))
            rec.write(DIAGNOSTICS, ns, wire.diagnostic_array(ns, statuses))
    doc = summarize(load_run(bag, progress=False))
    assert doc["node_faults"] == {"dcv/observer": {"missing": 10, "force_holds": 10}}
    assert json.loads(json.dumps(doc))["node_faults"] == doc["node_faults"]


def _csv(bag: Path, tmp_path: Path) -> Path:
    out = tmp_path / "out.csv"
    rc, _o, err = run_cli(str(bag), "--csv", str(out))
    assert rc == 0, err
    return out


def test_table_and_compare(recorded: tuple[Path, Truth]) -> None:
    bag, _truth = recorded
    rc, out, _err = run_cli(str(bag))
    assert rc == 0
    assert "payload displacement" in out and "/dcv/truth/state" in out
    rc, out, _err = run_cli(str(bag), "--json", "--compare", str(bag))
    assert rc == 0
    doc = json.loads(out)
    assert doc["compare"]["t_end_s"] == doc["t_end_s"]


def test_plots_written(recorded: tuple[Path, Truth], tmp_path: Path) -> None:
    bag, _truth = recorded
    plots = tmp_path / "plots"
    rc, _out, err = run_cli(str(bag), "--plots", str(plots), "--compare", str(bag))
    assert rc == 0, err
    names = {p.name for p in plots.iterdir()}
    assert names == {
        "cable_energy.png",
        "payload_displacement.png",
        "control_force.png",
        "crane_payload_velocity.png",
        "z_w_heatmap.png",
        "z_w_heatmap_compare.png",
        "observer_errors.png",
        "observer_error_heatmap.png",
    }
    for p in plots.iterdir():
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_library_matches_cli(recorded: tuple[Path, Truth]) -> None:
    bag, truth = recorded
    run = load_run(bag, progress=False)
    assert run.truth is not None and run.truth.z.shape == (STEPS // DECIMATION + 1, 2029)
    assert summarize(run)["steps"] == truth.t.size


def test_progress_bar_on_stderr(recorded: tuple[Path, Truth]) -> None:
    bag, _truth = recorded
    rc, _out, err = run_cli(str(bag), "--json", "--progress")
    assert rc == 0
    assert "100%" in err


def _bad(tmp_path: Path, recorded: tuple[Path, Truth]) -> Path:
    bag = tmp_path / "bad"
    shutil.copytree(recorded[0], bag)
    return bag


def test_truncated_bag_is_salvaged_and_incomplete(
    recorded: tuple[Path, Truth], tmp_path: Path
) -> None:
    """A listed file cut in half: the complete chunks are read, the range is named, and the
    run is incomplete (exit 3, never scored)."""
    bag = _bad(tmp_path, recorded)
    victim = bag / "openloop_1.mcap"
    data = victim.read_bytes()
    victim.write_bytes(data[: len(data) // 2])
    rc, out, err = run_cli(str(bag), "--json")
    assert rc == 3, err
    doc = json.loads(out)
    assert doc["complete"] is False and doc["payload_within_tolerance"] is None
    assert "openloop_1.mcap is truncated" in err and "recovered" in err and "t = " in err
    assert "Traceback" not in err
    full = load_run(recorded[0], progress=False)
    part = load_run(bag, progress=False)
    assert part.salvaged and 0 < part.summary.shape[0] < full.summary.shape[0]
    # what was recovered is exactly what was recorded at those times
    t_full = full.column("t")
    idx = np.searchsorted(t_full, part.column("t"))
    np.testing.assert_array_equal(full.summary[idx], part.summary)


@pytest.mark.parametrize(
    ("damage", "expected"),
    [
        ("nothing_there", "does not exist"),
        ("no_metadata", "no metadata.yaml"),
        ("bad_metadata", "not valid rosbag2 metadata"),
        ("missing_file", "openloop_0.mcap listed in metadata.yaml is missing"),
        ("not_mcap", "openloop_2.mcap is not an MCAP file"),
        ("corrupt_chunk", "cannot be read"),
        ("a_file", "not a rosbag2 bag directory"),
    ],
)
def test_bad_bags_clear_errors(
    recorded: tuple[Path, Truth], tmp_path: Path, damage: str, expected: str
) -> None:
    bag = _bad(tmp_path, recorded)
    if damage == "nothing_there":
        shutil.rmtree(bag)
    elif damage == "no_metadata":
        (bag / "metadata.yaml").unlink()
    elif damage == "bad_metadata":
        (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [1, 2\n")
    elif damage == "missing_file":
        (bag / "openloop_0.mcap").unlink()
    elif damage == "not_mcap":
        (bag / "openloop_2.mcap").write_bytes(b"hello, world, not an mcap file")
    elif damage == "corrupt_chunk":
        f = bag / "openloop_0.mcap"
        data = bytearray(f.read_bytes())
        data[200:4000] = b"\xff" * 3800
        f.write_bytes(bytes(data))
    elif damage == "a_file":
        bag = bag / "metadata.yaml"
    rc, out, err = run_cli(str(bag), "--json")
    assert rc == 2 and out == ""
    assert expected in err, err
    assert str(bag.name) in err
    assert "Traceback" not in err
