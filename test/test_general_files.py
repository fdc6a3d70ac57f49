"""System files (params/systems/*.yaml): loading, validation by name, the presets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from dcv_control.core.general.system import MATRIX_ROLES, GeneralSystem, SystemShapeError
from dcv_control.core.general.system_file import (
    SystemFileError,
    load_system_file,
    parse_system,
)
from dcv_control.core.model import DEFAULT_GAINS, AssumptionError, GainError

SYSTEMS = Path(__file__).resolve().parent.parent / "params" / "systems"


def _example() -> dict[str, object]:
    data = yaml.safe_load((SYSTEMS / "example_n2_m3.yaml").read_text())
    assert isinstance(data, dict)
    return data


def test_dcv_file_is_the_model_to_the_last_bit() -> None:
    f = load_system_file(SYSTEMS / "dcv_paper.yaml")
    dcv = GeneralSystem.dcv()
    for name in MATRIX_ROLES:
        assert np.array_equal(getattr(f.system, name), getattr(dcv, name)), name
    for name in ("p", "q", "q1", "q2", "c1", "c2", "tau", "length"):
        assert getattr(f.system, name) == getattr(dcv, name), name
    for name in ("L0", "L1", "F0", "F1"):
        assert np.array_equal(getattr(f.gains, name), getattr(DEFAULT_GAINS, name)), name
    st = f.initial.state(4)
    x = np.linspace(0.0, 1.0, 5)
    assert np.allclose(st.z, 4.0 * np.sin(np.pi * x)) and np.allclose(st.w, 4.0 * np.cos(np.pi * x))
    assert st.X.tolist() == [2.0] and st.Y.tolist() == [-2.0]


def test_example_file_places_its_poles() -> None:
    f = load_system_file(SYSTEMS / "example_n2_m3.yaml")
    assert (f.system.n, f.system.m) == (2, 3)
    assert f.report.zeros0 == pytest.approx(np.array([-1.0]), abs=1e-9)
    ahat1 = f.system.A1 - f.system.B1 @ f.gains.F1
    assert np.sort(np.linalg.eigvals(ahat1).real) == pytest.approx([-1.4, -1.1, -0.8])


def test_dcv_with_position_states_is_refused() -> None:
    with pytest.raises(AssumptionError, match=r"Assumption 2: \(A0, C0\) detectable.* s = 0"):
        load_system_file(SYSTEMS / "dcv_position_states.yaml")


def test_errors_name_the_key() -> None:
    data = _example()
    with pytest.raises(SystemFileError, match=r"unknown top-level key\(s\) \['plant'\]"):
        parse_system({**data, "plant": {}})
    sys_sec = dict(data["system"])  # type: ignore[call-overload]
    del sys_sec["tau"]
    with pytest.raises(SystemFileError, match=r"system: missing key\(s\) \['tau'\]"):
        parse_system({**data, "system": sys_sec})
    bad = {**data["system"], "B1": [1.0, 2.0]}  # type: ignore[dict-item]
    with pytest.raises(
        SystemShapeError, match=r"B1 .* shape \(2, 1\), expected \(m, 1\) = \(3, 1\)"
    ):
        parse_system({**data, "system": bad})
    with pytest.raises(SystemFileError, match="either L0, L1, F0, F1 or the poles"):
        parse_system({**data, "gains": {"L0": [1, 1], "observer_poles": {}}})
    with pytest.raises(GainError, match="F0"):
        gains = {"L0": [0.5, -1.0], "L1": [0, 2, 1], "F0": [-50.0, -50.0], "F1": [0, 1, 1]}
        parse_system({**data, "gains": gains})
    with pytest.raises(SystemFileError, match=r"initial: X has shape \(3,\)"):
        parse_system({**data, "initial": {"X": [1, 2, 3]}})
    with pytest.raises(SystemFileError, match="cannot read system file"):
        load_system_file(SYSTEMS / "missing.yaml")


def test_dcv_sim_runs_a_system_file(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from dcv_control.apps.sim_cli import command

    path = str(SYSTEMS / "example_n2_m3.yaml")
    rc = command(["--system", path, "--duration", "12", "--cells", "64", "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["system"] == "example-n2-m3" and summary["control_law"] == "paper"
    for key in ("cable_energy_initial_J", "cable_energy_final_J", "observer_error_linf_final"):
        assert summary[key] is not None, key
    assert summary["cable_energy_final_J"] < 1e-4 * summary["cable_energy_initial_J"]
    assert summary["observer_error_linf_final"] < 1e-3
    assert summary["state_decay_rate_per_s"] > 0.3
    rc = command(["--system", path, "--duration", "12", "--cells", "64", "--control", "off"])
    assert rc == 0 and "control_law" in capsys.readouterr().out
    bad = str(SYSTEMS / "dcv_position_states.yaml")
    assert command(["--system", bad, "--duration", "1"]) == 2
    assert "Assumption 2" in capsys.readouterr().err
    assert command(["--system", path, "--control", "constant"]) == 2
    assert "not available with --system" in capsys.readouterr().err


def test_dcv_sim_takes_system_file_from_the_params(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A params file with system.file (as dcv-run --system writes it) runs the same as
    --system FILE --cells --duration."""
    import json

    from dcv_control.apps.sim_cli import command

    path = str(SYSTEMS / "example_n2_m3.yaml")
    params = tmp_path / "p.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n    sim: {duration: 0.5}\n"
        f"    system: {{file: {path}, cells: 16}}\n"
    )
    assert command(["--params", str(params), "--json"]) == 0
    via_params = json.loads(capsys.readouterr().out)
    assert command(["--system", path, "--cells", "16", "--duration", "0.5", "--json"]) == 0
    direct = json.loads(capsys.readouterr().out)
    via_params.pop("real_time_factor")
    direct.pop("real_time_factor")
    assert via_params == direct and via_params["t_end_s"] == 0.5
