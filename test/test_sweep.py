"""dcv-sweep: a small grid on a LocalCluster gives the numbers of the runs one by one;
resume runs only the missing rows; a run that raises is a row with its message; CLI."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest

from dcv_control.apps import sweep
from dcv_control.apps.runner import run_scenario
from dcv_control.core.config import load_params_files, scenario_from_params

DURATION = 0.2  # s


@pytest.fixture(scope="module")
def coarse(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A params overlay with a coarse grid (N = 203) so that designs are cheap."""
    p = tmp_path_factory.mktemp("params") / "coarse.yaml"
    p.write_text("/**:\n  ros__parameters:\n    sim:\n      dt: 0.01\n")
    return p


def _spec(coarse: Path, grid: dict[str, tuple[object, ...]]) -> sweep.SweepSpec:
    return sweep.SweepSpec(grid=grid, params=(str(coarse),), duration=DURATION)


def test_grid_parsing() -> None:
    assert sweep.parse_vary("gains.F0=8e5, 9.0e5") == ("gains.F0", (8e5, 9e5))
    assert sweep.parse_vary("disturbance.enabled=true,false") == (
        "disturbance.enabled",
        (True, False),
    )
    assert sweep.parse_vary("control=paper,off") == ("control", ("paper", "off"))
    with pytest.raises(sweep.SweepError, match="did you mean 'model.ML'"):
        sweep.parse_vary("model.MLL=1")
    with pytest.raises(sweep.SweepError, match="NAME=V1"):
        sweep.parse_vary("gains.F0")
    with pytest.raises(sweep.SweepError, match="control"):
        sweep.parse_vary("control=bogus")
    grid = {"a": (1, 2), "b": ("x", "y", "z")}
    points = sweep.expand_grid(grid)
    assert len(points) == 6 and points[0] == {"a": 1, "b": "x"} and points[-1] == {"a": 2, "b": "z"}


def test_grid_file(tmp_path: Path) -> None:
    f = tmp_path / "grid.yaml"
    f.write_text("gains.F0: [8.0e5, 9.0e5]\ndisturbance.seed: 3\n")
    assert sweep.load_grid_file(f) == {"gains.F0": (8e5, 9e5), "disturbance.seed": (3,)}
    f.write_text("nope: [1]\n")
    with pytest.raises(sweep.SweepError, match="nope"):
        sweep.load_grid_file(f)


def test_sweep_matches_single_runs_resumes_and_records_errors(coarse: Path, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    grid = {"gains.F0": (8.0e5, 9.0e5), "disturbance.seed": (1, 2)}
    first = sweep.run_sweep(_spec(coarse, grid), out, workers=2)
    assert (first.computed, first.skipped) == (4, 0)
    assert all(r["status"] == "ok" for r in first.rows)
    base = load_params_files([str(coarse)])
    for row in first.rows:
        point = {k: row[k] for k in grid}
        scenario = scenario_from_params(base | point)
        want = run_scenario(scenario, control="paper", duration=DURATION).summary()
        for key in ("payload_displacement_final_m", "cable_energy_final_J", "force_max_abs_N"):
            assert row[key] == want[key], key
    table = pq.read_table(out / "results.parquet").to_pylist()
    assert [r["run_id"] for r in table] == [r["run_id"] for r in first.rows]
    assert (out / "results.csv").read_text().count("\n") == 5

    # an interrupted sweep: a torn last line in the journal, then a larger grid
    with (out / "rows.jsonl").open("a") as f:
        f.write('{"run_id": "torn')
    grid2 = grid | {"disturbance.seed": (1, 2, 3)}
    grid2["sim.dt"] = (0.01, -1.0)  # -1 raises in the scenario check: an error row
    second = sweep.run_sweep(_spec(coarse, grid2), out, workers=1)
    assert second.skipped == 4 and second.computed == 8
    errors = [r for r in second.rows if r["status"] == "error"]
    assert len(errors) == 6
    assert all("sim.dt = -1.0 must be" in r["error"] for r in errors)
    again = sweep.run_sweep(_spec(coarse, grid2), out, workers=1)
    assert again.computed == 0 and len(again.rows) == 12


def test_map_and_cli(coarse: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli"
    argv = ["--params", str(coarse), "--vary", "gains.F0=8e5,9e5", "--vary", "gains.F1=0.0,1e9"]
    argv += ["--duration", str(DURATION), "--workers", "1", "--map", "gains.F0,gains.F1"]
    assert sweep.command([*argv, "--out", str(out)]) == 1  # F1 = 1e9 is rejected: error rows
    assert "4 rows (4 run now, 0 found), 2 not ok" in capsys.readouterr().out
    assert (out / "map.png").stat().st_size > 1000
    rows = [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]
    assert {r["status"] for r in rows} == {"ok", "error"}
    assert sweep.command(["--vary", "gains.F9=1", "--out", str(out)]) == 2
    assert "did you mean" in capsys.readouterr().err


def energy_series(result: object) -> dict[str, object]:
    """An ``extra`` for the test: one scalar and two arrays of the run."""
    import numpy as np

    energy = np.asarray(result.cable_energy)  # type: ignore[attr-defined]
    return {"energy_max_J": float(energy.max()), "t": result.t, "energy": energy}  # type: ignore[attr-defined]


def test_explicit_points_and_extra_series(coarse: Path, tmp_path: Path) -> None:
    out = tmp_path / "points"
    points: tuple[dict[str, Any], ...] = (
        {"disturbance.seed": 1, "control": "off"},
        {"disturbance.seed": 2},
    )
    spec = sweep.SweepSpec(
        grid={}, params=(str(coarse),), duration=DURATION, points=points, extra=energy_series
    )
    first = sweep.run_sweep(spec, out, workers=1)
    assert first.computed == 2 and all(r["status"] == "ok" for r in first.rows)
    base = load_params_files([str(coarse)])
    for row, point in zip(first.rows, points, strict=True):
        want = run_scenario(scenario_from_params(sweep.effective_params(base, point)),
                            duration=DURATION)  # fmt: skip
        series = sweep.read_series(out, row)
        assert (series["energy"] == want.cable_energy).all() and (series["t"] == want.t).all()
        assert row["energy_max_J"] == float(want.cable_energy.max())
        assert row["cpu_s"] > 0.0 and "series" not in row
    # the id depends on the extra function, and the rows resume with their series
    assert first.rows[0]["run_id"] != sweep.run_id(base, points[0], DURATION)
    again = sweep.run_sweep(spec, out, workers=1)
    assert again.computed == 0 and sweep.read_series(out, again.rows[1]).keys() == {"t", "energy"}


def test_plant_only_mismatch_is_dcv_sim_plant_params(
    coarse: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``plant.model.X`` varies the plant alone: the row equals ``dcv-sim --plant-params``."""
    from dcv_control.apps.sim_cli import command

    assert sweep.parse_vary("plant.model.d_L=1.6e5") == ("plant.model.d_L", (1.6e5,))
    base = load_params_files([str(coarse)])
    row = sweep.run_point(base, {"plant.model.d_L": 1.6e5}, DURATION)
    nominal = sweep.run_point(base, {}, DURATION)
    assert row["status"] == "ok" and nominal["status"] == "ok"
    plant = tmp_path / "plant.yaml"
    plant.write_text("/**:\n  ros__parameters:\n    model:\n      d_L: 1.6e5\n")
    argv = ["--params", str(coarse), "--plant-params", str(plant), "--duration", str(DURATION)]
    assert command([*argv, "--json"]) == 0
    want = json.loads(capsys.readouterr().out)
    key = "payload_displacement_final_m"
    assert row[key] == want[key] != nominal[key]


def test_any_plant_parameter_varies_the_plant_alone(coarse: Path) -> None:
    """Every ``plant.*`` name of the schema is a --vary name; values keep their type (an
    integer seed stays one, a mass read as an integer becomes a double)."""
    assert sweep.parse_vary("plant.disturbance.seed=3") == ("plant.disturbance.seed", (3,))
    with pytest.raises(sweep.SweepError, match="plant.gains.L1"):
        sweep.parse_vary("plant.gains.L1=0.5")
    base = load_params_files([str(coarse)])
    plant = sweep._plant_scenario(base, {"disturbance.seed": 3, "model.ML": 500000})
    assert plant.disturbance.seed == 3 and plant.physical.ML == 5.0e5
