"""``mems_usbl`` has no drift (issue 24: RMS on [300, 600] s at most 1.1 x the RMS on
[60, 300] s), judged over seeds: one seed's ratio of two RMS over a few hundred seconds of
an error correlated over tens of seconds is a random figure (docs/sensing.md), so the
criterion is applied to the error pooled over the seeds; the filter is consistent (the
error's variance within its stated variance on both windows) and its variance does not
grow."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from dcv_control.apps.sensing_study import run_sensing
from dcv_control.apps.sim_cli import noise_seed_of
from dcv_control.core.config import load_params_files, scenario_from_params

ROOT = Path(__file__).resolve().parents[1]
FILES = [ROOT / "params" / "dcv_paper.yaml", ROOT / "params" / "sensors" / "mems_usbl.yaml"]
COARSE = {
    "sim.dt": 0.01,
    "controller.period": 0.01,
    "controller.law": "positioning",
    "disturbance.enabled": False,
}
SEEDS = range(6)


def _windows(seed: int) -> tuple[dict[str, float], dict[str, float]]:
    """Mean squared error and mean stated variance of one seed on both windows."""
    seeds = {"disturbance.seed": seed, "sim.noise_seed": noise_seed_of(seed)}
    s = run_sensing(scenario_from_params(load_params_files(FILES) | COARSE | seeds), 600.0)
    err2 = (s.b_L_hat - s.b_L) ** 2
    windows = {"early": (s.t >= 60.0) & (s.t <= 300.0), "late": s.t >= 300.0}
    sq = {name: float(np.mean(err2[sel])) for name, sel in windows.items()}
    var = {name: float(np.mean(s.variance[sel])) for name, sel in windows.items()}
    return sq, var


def test_mems_usbl_has_no_drift_over_seeds() -> None:
    with ProcessPoolExecutor(max_workers=2) as pool:  # the seeds are independent runs
        runs = list(pool.map(_windows, SEEDS))
    sq = {k: [r[0][k] for r in runs] for k in ("early", "late")}
    var = {k: [r[1][k] for r in runs] for k in ("early", "late")}
    ratios = [np.sqrt(late / early) for early, late in zip(sq["early"], sq["late"], strict=True)]
    pooled = {k: float(np.mean(v)) for k, v in sq.items()}
    stated = {k: float(np.mean(v)) for k, v in var.items()}
    assert np.sqrt(pooled["late"] / pooled["early"]) <= 1.1
    assert float(np.median(ratios)) <= 1.1
    assert stated["late"] <= stated["early"]  # the filter's variance settles, never grows
    for name in ("early", "late"):  # consistent: no error the filter does not account for
        assert 0.5 <= pooled[name] / stated[name] <= 1.2, name
    assert max(ratios) / min(ratios) > 1.2  # one seed's ratio is itself a random figure
