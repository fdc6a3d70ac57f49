"""dcv-plant-check: the figures, the sign it used, refusals (issue 23 item 3)."""

from __future__ import annotations

import json
import math

import pytest

from dcv_control.apps.plant_check import command


def test_linear_figures_as_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert command(["--plant", "linear", "--current", "0.5,1.0", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["plant"] == "linear" and figures["payload_sign"] == "passive"
    L_over_c = 1000.0 / math.sqrt(figures["tension_top_N"] / 8.02)
    assert figures["travel_time_s"] == pytest.approx(L_over_c, rel=0.02)
    assert figures["first_mode_hz"] == pytest.approx(0.5 / L_over_c, rel=0.02)
    # the swing: crane and payload on the string's lateral stiffness T0 / L
    mu = 1.0e6 * 4.0e5 / 1.4e6
    swing = math.sqrt(figures["tension_top_N"] / 1000.0 / mu) / (2.0 * math.pi)
    assert figures["swing_mode_hz"] == pytest.approx(swing, rel=0.02)
    assert figures["tension_payload_N"] == figures["tension_top_N"]
    offsets = figures["current_offset_m"]
    assert set(offsets) == {"0.5", "1"}
    assert offsets["1"] == pytest.approx(4.0 * offsets["0.5"], rel=1e-9)  # quadratic drag
    forced = figures["forced_response_m"]
    assert forced["t_s"] == [5.0, 10.0, 20.0, 40.0]
    assert 0.0 < forced["b_L_m"][-1] < forced["b0_m"][-1]


def test_moordyn_with_the_paper_sign_is_refused(tmp_path, capsys) -> None:
    params = tmp_path / "paper_sign.yaml"
    params.write_text("/**:\n  ros__parameters:\n    model:\n      payload_sign: paper\n")
    assert command(["--plant", "moordyn", "--params", str(params)]) == 2
    assert "model.payload_sign" in capsys.readouterr().err


def test_bad_current_list_is_refused(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        command(["--current", "fast"])
    assert exc.value.code == 2
    assert "--current" in capsys.readouterr().err
