"""dcv-suite: the scenario files load alone and hold their sensor preset; a seed varies
the plant's physics and never the design model's; the figures of a series; a tiny suite
through the real Dask path and MoorDyn plant; bad arguments refused by name."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps import suite
from dcv_control.apps.runner import run_scenario
from dcv_control.apps.suite_cases import (
    CURRENT_SPREAD,
    HYDRO_SPREAD,
    HYDRO_VARIED,
    SUITE,
    case_params,
    scenarios_dir,
    seed_values,
    suite_points,
)
from dcv_control.apps.suite_table import metric_keys, run_metrics, suite_extra
from dcv_control.core.config import load_params_files, scenario_from_params
from dcv_plant_sim.core.mismatch import plant_scenario

REAL = ("paper_real", "current_hold", "relocate")


def _sensor_preset(name: str) -> dict[str, object]:
    return load_params_files([str(scenarios_dir().parent / "sensors" / f"{name}.yaml")])


@pytest.mark.parametrize("name", list(SUITE))
def test_scenario_file_is_usable_alone_and_holds_its_sensor_preset(name: str) -> None:
    values = case_params(name)
    sc = scenario_from_params(values)  # over the defaults, nothing else layered
    paper = str(scenarios_dir().parent / "dcv_paper.yaml")
    file = str(scenarios_dir() / f"{name}.yaml")
    assert scenario_from_params(load_params_files([paper, file])) == sc  # the same layered
    preset = _sensor_preset("ideal" if name == "paper_ideal" else "tactical_lbl")
    sensors = preset.pop("sim.sensors")
    assert {k: values[k] for k in preset} == preset
    # the preset's sensors; the realistic scenarios add the crane's own readings
    assert set(str(sensors).split(",")) <= set(str(values["sim.sensors"]).split(","))
    assert sc.disturbance.enabled is False
    if name == "paper_ideal":
        assert values["sim.plant"] == "linear" and sc.crane.bound("force_max") is None
        return
    assert values["sim.plant"] == "moordyn" and sc.payload_sign == "passive"
    assert values["model.added_mass"] == values["model.payload_added_mass"] == 1.0
    assert (sc.crane.force_max, sc.crane.force_rate_max) == (2.5e6, 1.0e6)
    assert (sc.crane.speed_max, sc.crane.stroke) == (2.0, 60.0)
    assert values["hydro.cable_ca_normal"] == values["hydro.payload_ca"] == 1.0


def test_seed_zero_is_nominal_and_a_seed_varies_the_plant_only() -> None:
    hold = case_params("current_hold")
    assert seed_values(hold, 0) == {"disturbance.seed": 0, "sim.noise_seed": 1}
    v = seed_values(hold, 3)
    assert v == seed_values(hold, 3)  # reproducible
    assert v["sim.noise_seed"] == 4
    varied = {k for k in v if k.startswith("plant.")}
    assert varied == {f"plant.{k}" for k in (*HYDRO_VARIED, "current.speed", "current.ramp_to")}
    factor = v["plant.current.speed"] / 0.5
    assert abs(factor - 1.0) <= CURRENT_SPREAD and factor != 1.0
    assert v["plant.current.ramp_to"] == pytest.approx(1.0 * factor)
    for k in HYDRO_VARIED:
        assert abs(v[f"plant.{k}"] / hold[k] - 1.0) <= HYDRO_SPREAD
    assert not any(k.startswith("plant.current") for k in seed_values(case_params("paper_real"), 3))
    assert set(seed_values(case_params("paper_ideal"), 3)) == {"disturbance.seed", "sim.noise_seed"}
    # the plant's scenario takes the values, the design model keeps the file's
    params = hold | v
    design = scenario_from_params({k: x for k, x in params.items() if not k.startswith("plant.")})
    plant = plant_scenario(params)
    assert plant is not None
    assert plant.hydro.payload_cd == v["plant.hydro.payload_cd"] != design.hydro.payload_cd
    assert plant.current.speed == v["plant.current.speed"] != design.current.speed
    assert design.hydro == scenario_from_params(hold).hydro
    assert design.physical == scenario_from_params(hold).physical


def test_metrics_of_a_series() -> None:
    """A set point moving at 10 s to -10 m, the payload reaching it linearly by 30 s with
    an overshoot of 0.3 m at 40 s, then at -10 m."""
    t = np.arange(0.0, 60.0 + 1e-9, 0.05)
    b = np.where(t < 10.0, 0.0, np.maximum(-10.0, -(t - 10.0) / 2.0))
    b = b - 0.3 * np.exp(-(((t - 40.0) / 1.0) ** 2))
    row = {"setpoint.move_at": 10.0, "setpoint.initial": 0.0, "controller.payload_setpoint": -10.0}
    peaks = {"force_peak_N": 1.0, "force_rate_peak_Nps": 2.0, "speed_peak_mps": 0.5}
    row |= peaks | {"stroke_peak_m": 3.0, "limit_overrun_steps": 0.0}
    m = run_metrics(SUITE["relocate"], row, {"t_s": t, "b_L_m": b})
    assert set(m) == set(metric_keys(SUITE["relocate"]))
    assert m["abs_b_L_20s_m"] == pytest.approx(5.0)
    assert m["settle_2.5m_s"] == pytest.approx(15.0, abs=0.051)  # on the 0.05 s grid
    assert m["reach_0.5m_s"] == pytest.approx(19.0, abs=0.051)
    assert m["max_abs_after_reach_m"] == pytest.approx(0.5, abs=1e-9)
    assert m["settle_0.5m_s"] == pytest.approx(19.0, abs=0.051)  # the 0.3 m overshoot is inside
    never = run_metrics(SUITE["paper_real"], {}, {"t_s": t, "b_L_m": np.full(t.size, 3.0)})
    assert never["settle_2.5m_s"] == math.inf and never["max_abs_from_45s_m"] == 3.0


def test_tiny_suite_through_dask_and_moordyn(tmp_path: Path) -> None:
    """paper_real, the open loop (its force does not read the sensors), two seeds, 2 s on
    a coarse model step: the seeds' runs differ only by the plant's drag and added mass."""
    over = {"sim.dt": 0.01}
    res = suite.run_suite(tmp_path, scenarios=["paper_real"], laws=["off"], seeds=2,
                          duration=2.0, overrides=over, workers=1)  # fmt: skip
    assert res.not_ok == 0 and len(res.rows) == 2
    table = json.loads((tmp_path / "paper_real.json").read_text())
    assert table["metrics"] == metric_keys(SUITE["paper_real"])
    law = table["laws"]["off"]
    assert (law["ok"], law["runs"]) == (2, 2) and set(law["stats"]) == set(table["metrics"])
    assert set(law["stats"]["force_peak_N"]) == {"p50", "p95"}
    assert [s["status"] for s in law["status"]] == ["ok", "ok"]
    assert table["frontier"]["horizon_s"] == 2.0 and "settle_0.5m_s" in table["frontier"]
    assert "| peak stroke (m) |" in (tmp_path / "paper_real.md").read_text()
    # the MoorDyn plant has its own frontier column: inputs found on the plant itself
    assert "plant:settle_0.5m_s" in table["frontier"] and table["frontier"]["plant:runs"] >= 1
    assert "| frontier (plant) |" in (tmp_path / "paper_real.md").read_text()
    # each row is the run of its point: seed 1's plant values reach the MoorDyn plant
    runs = suite_points(["paper_real"], ["off"], 2, duration=2.0, overrides=over)
    peaks = []
    for run, row in zip(runs, res.rows, strict=True):
        params = {k: v for k, v in run.point.items() if k != "control"} | {"controller.law": "off"}
        design = scenario_from_params(
            {k: v for k, v in params.items() if not k.startswith("plant.")}
        )
        assert design.physical.added_mass == 1.0 and design.hydro.payload_cd == 1.0
        direct = suite_extra(run_scenario(design, plant_scenario=plant_scenario(params)))
        assert row["stroke_peak_m"] == direct["stroke_peak_m"]
        peaks.append(row["stroke_peak_m"])
    assert "plant.hydro.cable_cd_normal" in runs[1].point and peaks[0] != peaks[1]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--scenarios", "nowhere"], "'nowhere' is not a suite scenario"),
        (["--seeds", "-1"], "--seeds = -1"),
        (["--laws", "bogus"], "'bogus' is not a law"),
        (["--set", "model.MLL=1"], "--set name 'model.MLL'"),
        (["--duration", "-2"], "--duration"),
    ],
)
def test_bad_arguments_are_refused_by_name(
    argv: list[str], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert suite.command([*argv, "--out", str(tmp_path / "out")]) == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_frontier_scenario_is_the_design_model_shifted_to_its_target() -> None:
    """relocate: the linear design model at rest 10 m from the target 0; current_hold: at
    rest on its target, where the frontier is 0 without a linear program."""
    shifted = suite.frontier_params(case_params("relocate"))
    assert shifted["sim.plant"] == "linear" and shifted["initial.settled"] is False
    assert shifted["initial.b0"] == shifted["initial.bL"] == 10.0
    assert shifted["model.added_mass"] == 1.0 and shifted["crane.speed_max"] == 2.0
    # (on the linear plant: the MoorDyn plant's own frontier is test_frontier_plant's)
    linear = case_params("current_hold") | {"sim.plant": "linear"}
    hold = suite.frontier_figures(SUITE["current_hold"], linear)
    assert hold == {"abs_b_L_20s_m": 0.0, "max_abs_from_0s_m": 0.0, "settle_2.5m_s": 0.0,
                    "settle_0.5m_s": 0.0, "horizon_s": 120.0}  # fmt: skip


def test_the_local_cluster_keeps_a_busy_worker() -> None:
    """The suite's own LocalCluster has no worker time-to-live: a frontier's LP holds the
    GIL for minutes, and a worker that sends no heartbeat meanwhile is not restarted."""
    from dask.distributed import Client

    from dcv_control.apps.suite import _scheduler

    with _scheduler(None, 1) as address:
        client = Client(address)  # type: ignore[no-untyped-call]
        try:
            ttl = client.run_on_scheduler(  # type: ignore[no-untyped-call]
                lambda dask_scheduler: dask_scheduler.worker_ttl
            )
        finally:
            client.close()  # type: ignore[no-untyped-call]
    assert ttl is None
