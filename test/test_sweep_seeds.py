"""dcv-sweep over seeds: ``--vary seed=...`` seeds every random source as ``dcv-sim
--seed`` does, negative seeds are refused by name (exit 2), and the sweep's summary gives
the percentiles over the seeds of the estimator's figures (summary.json)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from dcv_control.apps import sweep
from dcv_control.apps.sim_cli import noise_seed_of
from dcv_control.apps.sweep_summary import SEED_FIGURES, SUMMARY_FILE, seed_percentiles

ROOT = Path(__file__).resolve().parents[1]


def test_seed_sets_both_streams_and_bad_seeds_are_refused() -> None:
    assert sweep.parse_vary("seed=0,1,7") == ("seed", (0, 1, 7))
    params = sweep.effective_params({"disturbance.seed": 1, "sim.noise_seed": 2}, {"seed": 7})
    assert params["disturbance.seed"] == 7 and params["sim.noise_seed"] == noise_seed_of(7) == 8
    assert "seed" not in params
    for text in ("seed=-1", "disturbance.seed=3,-2", "sim.noise_seed=-5", "seed=1.5"):
        name = text.partition("=")[0]
        with pytest.raises(sweep.SweepError, match=f"--vary {name} = .*whole number in"):
            sweep.parse_vary(text)
    with pytest.raises(sweep.SweepError, match="seed"):
        sweep.parse_vary(f"seed={2**31}")
    assert sweep.command(["--vary", "seed=-1", "--out", "unused"]) == 2


def test_percentiles_group_over_the_seeds() -> None:
    rows = [
        {
            "status": "ok",
            "seed": s,
            "gains.F0": f,
            "estimate_error_rms_m": v,
            "bias_error_relative": -v,
        }
        for s, f, v in ((0, 1, 0.1), (1, 1, 0.3), (2, 1, 0.2), (0, 2, 5.0))
    ]
    rows.append({"status": "error", "seed": 3, "gains.F0": 1, "estimate_error_rms_m": 99.0})
    groups = seed_percentiles(rows, ["seed", "gains.F0"])
    assert [g["point"] for g in groups] == [{"gains.F0": 1}, {"gains.F0": 2}]
    first = groups[0]["figures"]
    assert groups[0]["runs"] == 3
    assert first["estimate_error_rms_m"]["p95"] == pytest.approx(np.percentile([0.1, 0.3, 0.2], 95))
    assert first["bias_error_relative"]["max"] == 0.3  # |.|
    assert first["estimate_drift_ratio"] == {"p50": None, "p95": None, "max": None, "runs": 0}


def test_sweep_over_seeds_on_dask(tmp_path: Path) -> None:
    """Three seeds of mems_usbl for 70 s: each seed its own sensor noise (different
    errors without a disturbance), summary.json holds their 95th percentiles."""
    body = {
        "sim": {"dt": 0.01},
        "controller": {"period": 0.01, "law": "positioning"},
        "disturbance": {"enabled": False},
    }
    coarse = tmp_path / "coarse.yaml"
    coarse.write_text(yaml.safe_dump({"/**": {"ros__parameters": body}}))
    files = (str(ROOT / "params" / "sensors" / "mems_usbl.yaml"), str(coarse))
    spec = sweep.SweepSpec(grid={"seed": (0, 1, 2)}, params=files, duration=70.0)
    result = sweep.run_sweep(spec, tmp_path / "out", workers=2)
    assert all(r["status"] == "ok" for r in result.rows)
    rms = [r["estimate_error_rms_m"] for r in result.rows]
    assert len(set(rms)) == 3 and all(0.0 < v < 5.0 for v in rms)
    assert [r["seed"] for r in result.rows] == [0, 1, 2]
    doc = json.loads((tmp_path / "out" / SUMMARY_FILE).read_text())
    assert doc["figures"] == list(SEED_FIGURES)
    [group] = doc["groups"]
    assert group["point"] == {} and group["runs"] == 3
    st = group["figures"]["estimate_error_rms_m"]
    assert st["p95"] == pytest.approx(float(np.percentile(rms, 95)))
    assert st["max"] == max(rms)
    bias = [abs(r["bias_error_relative"]) for r in result.rows]
    assert group["figures"]["bias_error_relative"]["p95"] == pytest.approx(np.percentile(bias, 95))
    assert group["figures"]["estimate_drift_ratio"]["p95"] is None  # a 70 s run has none
    assert sweep.seed_summary(result, spec) == doc["groups"]


def test_a_negative_seed_in_a_params_file_exits_2_naming_it(tmp_path: Path) -> None:
    """dcv-sim and dcv-run take seeds from params files (dcv-run has no --seed): a negative
    disturbance.seed or sim.noise_seed is refused by name, exit 2, before any run."""
    from contextlib import redirect_stderr
    from io import StringIO

    from dcv_control.apps import sim_cli
    from dcv_control.ros import system

    for section, name in (("disturbance", "seed"), ("sim", "noise_seed")):
        bad = tmp_path / f"{name}.yaml"
        bad.write_text(yaml.safe_dump({"/**": {"ros__parameters": {section: {name: -1}}}}))
        for cmd, extra in ((sim_cli.command, []), (system.command, ["--out", str(tmp_path / "b")])):
            err = StringIO()
            with redirect_stderr(err):
                code = cmd(["--params", str(bad), "--duration", "0.1", *extra])
            assert (
                code == 2 and f"{section}.{name} = -1 must lie in [0, 2147483647]" in err.getvalue()
            )
        assert not (tmp_path / "b").exists()
