"""dcv_control.apps.reproduction: metrics on synthetic series with known answers, and the
whole report built from synthetic runs (no simulation)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps import reproduction as rep
from dcv_control.apps.reproduction_report import SECTIONS, build_report

PARAMS = Path(__file__).resolve().parent.parent / "params" / "dcv_paper.yaml"


def test_markdown_table_formats_cells() -> None:
    table = rep.markdown_table(["a", "b", "c"], [[1.23456, None, "x"], [2.0e7, math.nan, 3]])
    lines = table.splitlines()
    assert lines[0] == "| a | b | c |"
    assert lines[1] == "|---|---|---|"
    assert lines[2] == "| 1.235 | - | x |"
    assert lines[3] == "| 2.000e7 | non-finite | 3 |"
    with pytest.raises(ValueError):
        rep.markdown_table(["a", "b"], [[1.0]])


def test_fmt() -> None:
    assert rep.fmt(-0.77) == "-0.77"
    assert rep.fmt(32080.0) == "3.208e4"
    assert rep.fmt(0.0) == "0"
    assert rep.fmt(True) == "yes"
    assert rep.fmt_t(None) == "never"
    assert [rep.fmt_short(x) for x in (-2.9e6, 8.57e5, 0.05, 1e-5, 0.0)] == [
        "-2.9e6", "8.57e5", "0.05", "1e-5", "0"]  # fmt: skip
    assert rep.fmt_short(np.array([[0.1]])) == "0.1"
    assert rep.fmt_rate(0.0072063) == "+0.00721 1/s"
    assert rep.fmt_rate(-0.012467) == "-0.0125 1/s"


def test_time_below_and_tail_ratio() -> None:
    t = np.linspace(0.0, 10.0, 11)
    e_open = np.ones(11)
    e_closed = np.array([1.0, 1.2, 0.9, 1.1, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2])
    assert rep.time_below(t, e_closed, e_open) == pytest.approx(4.0)
    assert rep.time_below(t, e_closed + 1.0, e_open) is None
    assert rep.time_below(t, 0.5 * e_open, e_open) == pytest.approx(0.0)
    assert rep.tail_mean_ratio(t, e_closed, e_open, 2.0) == pytest.approx(0.3)


def test_decimation_and_force_tail() -> None:
    assert rep.decimation_indices(11, 5).tolist() == [0, 5, 10]
    assert rep.decimation_indices(12, 5).tolist() == [0, 5, 10, 11]
    t = np.linspace(0.0, 20.0, 201)
    # the tail is the last 2 s (min(2, 0.25 T)): |U| there peaks at t = 18 s
    assert rep.tail_max_abs(t, -t) == pytest.approx(20.0)
    assert rep.tail_max_abs(t, np.where(t < 18.0, 100.0, 1.0)) == 1.0
    short = np.linspace(0.0, 4.0, 41)  # T = 4 s: the last 1 s
    assert rep.tail_max_abs(short, np.where(short < 2.95, 9.0, 1.0)) == 1.0


def test_fit_amplitude_inverts_an_affine_map() -> None:
    def b(a: float) -> float:
        return -5.5 + 0.09 * a

    a = rep.fit_amplitude(b(0.0), b(400.0), -4.11)
    assert b(a) == pytest.approx(-4.11)
    assert rep.affine_residual([400, 800, 1200], [b(400), b(800), b(1200)]) < 1e-12
    with pytest.raises(ZeroDivisionError):
        rep.fit_amplitude(1.0, 1.0, -4.11)


def test_quadratic_in_amplitude_and_crossing() -> None:
    t = np.linspace(0.0, 10.0, 101)
    c0, c1, c2 = np.exp(-t), 0.1 + 0.0 * t, 0.01 * t
    energy = [c0 + k * c1 + k * k * c2 for k in (0.0, 1.0, 2.0)]
    coef = rep.quadratic_in_amplitude(*energy)
    assert np.allclose(rep.eval_quadratic(coef, 3.0), c0 + 3 * c1 + 9 * c2, rtol=1e-14)
    # closed E = 2 e^-t + k, open E = 1: below from t* = ln(2 / (1 - k)) on, the first
    # sample after it; t* >= 1.95 s first at k = 1 - 2 e^-1.9 (t* = 2 s on the 0.1 s grid)
    closed = rep.quadratic_in_amplitude(*(2.0 * np.exp(-t) + k for k in (0.0, 1.0, 2.0)))
    opened = rep.quadratic_in_amplitude(*(np.ones_like(t) for _ in range(3)))
    k = rep.crossing_amplitude(t, closed, opened, 1.95, np.linspace(0.0, 0.99, 100))
    assert k == pytest.approx(1.0 - 2.0 * math.exp(-1.9), abs=1e-9)
    assert rep.crossing_amplitude(t, closed, opened, 20.0, np.linspace(0.0, 0.5, 10)) is None


def test_stats_uses_the_payload_tolerance() -> None:
    st = rep.stats([-3.0, -1.0, 0.0, 2.0, 4.0])
    assert (st.n, st.median) == (5, 0.0)
    assert st.within_tol == pytest.approx(0.6)
    assert rep.stats([-3.0, 2.6], tolerance=3.0).within_tol == 1.0


def test_case_point_is_the_params_scenario(tmp_path: Path) -> None:
    plan = rep.Plan.standard(True, tmp_path, params=(str(PARAMS),))
    sc = plan.scenario(rep.Case(sign="passive", disturbance="literal", A_D=800.0, seed=3))
    assert sc.payload_sign == "passive" and sc.grid.N == 203
    d = sc.disturbance
    assert (d.enabled, d.scale, d.A_D, d.seed, d.phase) == (True, "literal", 800.0, 3, math.pi)
    assert not plan.scenario(rep.Case(disturbance="off")).disturbance.enabled
    assert rep.Case(control="off").point()["control"] == "off"


def _synthetic_run(plan: rep.Plan, cases: list[rep.Case]) -> dict[rep.Case, rep.Trace]:
    """Linear in the amplitude (signed by the phase), closed loop below the open loop."""
    t = np.linspace(0.0, plan.duration, 41)
    out = {}
    for c in set(cases):
        a = c.A_D * (1.0 if c.phase == math.pi else -1.0) / rep.BASE_A_D
        closed = c.control != "off"
        scale = {"off": 0.0, "per_mass": 1.0, "literal": 8.0}[c.disturbance] * (1 + 0.1 * c.seed)
        b = (-3.0 + 0.3 * closed + 5.0 * a * scale) * t / plan.duration
        e = (1.0 - 0.5 * closed) * np.exp(-t) + (1.0 - 0.01 * closed) * (a * scale) ** 2 * t
        u = (1e5 + 1e6 * abs(a) * scale) * closed * np.ones_like(t)
        out[c] = rep.Trace(c, t, b, e + 3.2e4 * (t == 0), u, float(b[-1]), float(e[-1]),
                           float(u.max()), float(u[-1]), 0, 0, 0.5)  # fmt: skip
    return out


def test_report_from_synthetic_runs(tmp_path: Path) -> None:
    plan = rep.Plan.standard(True, tmp_path, params=(str(PARAMS),))
    study = rep.compute_study(plan, run=_synthetic_run)
    assert study.fit.A_D == pytest.approx(rep.fit_amplitude(study.fit.b0, study.fit.b400, -4.11))
    assert study.facts.mode_rate["paper"] == pytest.approx(0.007206, abs=2e-6)  # open_loop_modes
    assert study.facts.mode_rate["passive"] == pytest.approx(-0.012467, abs=2e-6)
    assert study.facts.f1_bounds == pytest.approx((-51.5791, 49.5791), abs=1e-3)
    study.figs = {k: f"{k}.png" for k in ("off", "per_mass", "literal", "sweep", "seeds", "fit")}
    report = build_report(study)
    assert report.count("\n## ") == len(SECTIONS) - 2  # sections 6.x are ### under 6
    assert "mode +0.00721 1/s" in report and "--quick mode" in report
    assert "nan" not in report.lower().replace("non-finite", "")
    assert f"{len(study.runs)} distinct runs" in report
    assert "F1 must lie in (-51.58, 49.58)" in report


def test_pair_metrics_flags_non_finite_forces(tmp_path: Path) -> None:
    plan = rep.Plan.standard(True, tmp_path)
    runs = _synthetic_run(plan, [rep.Case(control="off"), rep.Case()])
    ol, cl = runs[rep.Case(control="off")], runs[rep.Case()]
    assert rep.pair_metrics(ol, cl, 1.0).ok
    assert not rep.pair_metrics(ol, replace(cl, nonfinite_forces=1), 1.0).ok
