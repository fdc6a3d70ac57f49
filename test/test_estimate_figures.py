"""dcv-analyze's estimator figures (dcv_control/apps/estimate_figures.py): the windows of
the payload estimate's error relative to the run's start, the drift ratio, the 2-sigma
share, the bias against the truth, the fix outcomes; the same numbers from a bag and from
RunResult; the figure of truth, estimate, 2-sigma band and fixes."""

from __future__ import annotations

import json
import math
from io import StringIO
from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps.estimate_figures import (
    ESTIMATE_KEYS,
    estimate_figures,
    last_diagnostics,
)

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "params" / "dcv_paper.yaml"


def _synthetic() -> dict[str, object]:
    """Error 1 m on [60, 300] s, 2 m after, variance 1 m^2 (sigma 1 m) from 0 to 600 s."""
    t = np.arange(0.0, 600.0 + 1e-9, 0.5)
    err = np.where(t <= 300.0, 1.0, 2.0) * np.where(np.arange(t.size) % 2, 1.0, -1.0)
    err[t < 60.0] = 50.0  # the transient before the window is not scored
    truth = np.sin(t)
    diag = {"bias_estimate": "0.0105", "accelerometer_bias": "0.01", "bias_std": "1e-4"}
    diag |= {"fixes_fused": "290", "fixes_gated": "7", "fixes_stale": "0"}
    return {
        "t": t,
        "b_L_hat": truth + err,
        "b_L": truth,
        "variance": np.ones_like(t),
        "diagnostics": diag,
        "fixes_received": 300,
    }


def test_windows_ratio_band_and_bias() -> None:
    fig = estimate_figures(**_synthetic())  # type: ignore[arg-type]
    assert set(fig) == set(ESTIMATE_KEYS)
    assert fig["estimate_error_rms_early_m"] == pytest.approx(1.0, abs=1e-12)
    # [300, end] holds the sample at 300 s (1 m) and the rest (2 m)
    late = np.r_[1.0, np.full(600, 2.0)]
    assert fig["estimate_error_rms_late_m"] == pytest.approx(math.sqrt(np.mean(late**2)))
    assert fig["estimate_drift_ratio"] == pytest.approx(fig["estimate_error_rms_late_m"])
    assert fig["estimate_error_max_m"] == pytest.approx(2.0)
    # |err| <= 2 sigma = 2 m everywhere on [60, 600] s
    assert fig["estimate_within_2sigma_fraction"] == 1.0
    assert fig["bias_error_m_s2"] == pytest.approx(5e-4)
    assert fig["bias_error_relative"] == pytest.approx(0.05)
    assert fig["bias_std_m_s2"] == 1e-4
    assert (fig["position_fixes_received"], fig["position_fixes_fused"]) == (300, 290)
    assert (fig["position_fixes_gated"], fig["position_fixes_stale"]) == (7, 0)
    assert fig["position_fixes_out_of_order"] is None  # not reported


def test_short_runs_and_no_variance_give_none() -> None:
    data = _synthetic()
    short = {k: v[:500] if isinstance(v, np.ndarray) else v for k, v in data.items()}  # 250 s
    fig = estimate_figures(**short)  # type: ignore[arg-type]
    assert fig["estimate_drift_ratio"] is None and fig["estimate_error_rms_late_m"] is None
    assert fig["estimate_error_rms_m"] == pytest.approx(1.0)
    data["variance"] = np.full(1201, math.nan)
    data["diagnostics"] = {}
    fig = estimate_figures(**data)  # type: ignore[arg-type]
    assert fig["estimate_within_2sigma_fraction"] is None
    assert fig["bias_estimate_m_s2"] is None and fig["bias_error_m_s2"] is None
    empty = estimate_figures([], [], [], [], {}, 0)
    assert empty["estimate_error_rms_m"] is None and empty["estimate_error_max_m"] is None


def test_last_diagnostics_merges_the_nodes() -> None:
    merged = last_diagnostics(
        {"dcv/plant_sim": {"accelerometer_bias": "0.1"}, "dcv/observer": {"bias_estimate": "2"}}
    )
    assert merged == {"accelerometer_bias": "0.1", "bias_estimate": "2"}


def _coarse_params(tmp_path: Path) -> Path:
    import yaml

    body = {
        "sim": {"dt": 0.01},
        "controller": {"period": 0.01, "law": "positioning"},
        "disturbance": {"enabled": False},
    }
    p = tmp_path / "coarse.yaml"
    p.write_text(yaml.safe_dump({"/**": {"ros__parameters": body}}))
    return p


def test_dcv_analyze_reports_and_plots_the_estimator(tmp_path: Path) -> None:
    """A 70 s mems_usbl run: the bag's figures equal RunResult's (the same estimates), the
    table has the estimator's rows, --plots writes payload_estimate.png; a paper run has
    no estimator rows and no figure."""
    from dcv_control.apps.analyze import command
    from dcv_control.apps.runner import run_scenario
    from dcv_control.core.config import load_params_files, scenario_from_params

    files = [PAPER, ROOT / "params" / "sensors" / "mems_usbl.yaml", _coarse_params(tmp_path)]
    result = run_scenario(scenario_from_params(load_params_files(files)), duration=70.0,
                          out=tmp_path / "bag")  # fmt: skip
    out, err = StringIO(), StringIO()
    assert command([str(tmp_path / "bag"), "--json", "--plots", str(tmp_path / "p")], out, err) == 0
    doc = json.loads(out.getvalue())
    mine = result.summary()
    for key in ("estimate_error_rms_m", "estimate_error_max_m", "estimate_error_rms_early_m",
                "estimate_within_2sigma_fraction"):  # fmt: skip
        assert doc[key] == pytest.approx(mine[key], rel=1e-9), key
    assert 0.0 < doc["estimate_error_rms_m"] < 5.0 and doc["estimate_drift_ratio"] is None
    assert doc["position_fixes_received"] == mine["position_fixes_received"] == 35
    assert doc["position_fixes_fused"] + doc["position_fixes_gated"] == 35
    # the bag's last report is at 69 s, RunResult's at the end: the same bias to 1 %
    assert doc["bias_true_m_s2"] == pytest.approx(mine["bias_true_m_s2"], rel=0.01)
    assert doc["bias_estimate_m_s2"] == pytest.approx(mine["bias_estimate_m_s2"], rel=0.01)
    assert abs(doc["bias_error_relative"]) < 0.2
    assert (tmp_path / "p" / "payload_estimate.png").stat().st_size > 10_000
    out = StringIO()
    assert command([str(tmp_path / "bag")], out, StringIO()) == 0
    assert "drift ratio" not in out.getvalue()  # None for a 70 s run: no row
    assert "accelerometer bias estimate (last)" in out.getvalue()

    files = [PAPER, _coarse_params(tmp_path)]
    run_scenario(scenario_from_params(load_params_files(files)), duration=2.0, out=tmp_path / "b2")
    out = StringIO()
    assert command([str(tmp_path / "b2"), "--plots", str(tmp_path / "p2")], out, StringIO()) == 0
    assert "bias" not in out.getvalue() and not (tmp_path / "p2" / "payload_estimate.png").exists()
