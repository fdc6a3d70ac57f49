"""Params YAML: ROS format, doubles, unknown keys, grid and delay."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from dcv_control.apps.constants_table import constants_markdown
from dcv_control.core.config import (
    ConfigError,
    default_params_path,
    load_params_file,
    load_params_files,
    load_scenario,
    scenario_from_params,
)
from dcv_control.core.grid import characteristic_grid
from dcv_control.core.model import ModelError

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "params" / "dcv_paper.yaml"


def test_paper_yaml_is_ros_format_and_holds_doubles() -> None:
    params = load_params_file(PARAMS)
    assert params["gains.F1"] == 0.0  # tuned default; the paper's preset is layered below
    preset = load_params_files([PARAMS, ROOT / "params" / "gains_paper.yaml"])
    assert {k: preset[f"gains.{k}"] for k in ("L0", "L1", "F0", "F1")} == {
        "L0": 0.05,
        "L1": 0.1,
        "F0": 8.57e5,
        "F1": -2.9e6,
    }
    assert params["model.E"] == 4.0e9
    assert isinstance(params["delay.tau"], float)
    # every numeric default that is a double in the dataclasses is written as a double
    for key, value in params.items():
        if key.startswith(("model.", "gains.", "delay.")) and key != "model.payload_sign":
            assert isinstance(value, float), key


def test_paper_scenario_grid() -> None:
    s = load_scenario(PARAMS)
    g = s.grid
    assert g.N == 2028
    assert g.n_delay == 100
    assert g.dt * g.N == pytest.approx(s.constants.travel_time, rel=1e-14)
    assert g.tau == pytest.approx(0.1, rel=2e-4)
    assert s.system.q1 * g.dt == pytest.approx(g.dx, rel=1e-14)


def test_unknown_key_suggests_known_one() -> None:
    params = load_params_file(PARAMS)
    params["gains.L_1"] = 0.1
    with pytest.raises(ConfigError, match=r"'gains.L_1'; did you mean 'gains.L1'"):
        scenario_from_params(params)


def test_wrong_type_named() -> None:
    params = load_params_file(PARAMS)
    params["sim.truth_decimation"] = 1.5
    with pytest.raises(ConfigError, match="sim.truth_decimation = 1.5 must be an integer"):
        scenario_from_params(params)
    params = load_params_file(PARAMS)
    params["gains.L0"] = "fast"
    with pytest.raises(ConfigError, match="gains.L0 = 'fast' must be a double"):
        scenario_from_params(params)


def test_rejected_gain_named() -> None:
    params = load_params_file(PARAMS)
    params["gains.L1"] = -0.3
    with pytest.raises(ModelError, match="L1 = -0.3 must exceed -0.245"):
        scenario_from_params(params)


def test_missing_and_malformed_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="does not exist"):
        load_params_file(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_params_file(bad)
    flat = tmp_path / "flat.yaml"
    flat.write_text("gains:\n  L0: 0.05\n")
    with pytest.raises(ConfigError, match="has no 'ros__parameters'"):
        load_params_file(flat)


def test_delay_not_whole_steps_rejected() -> None:
    with pytest.raises(ModelError, match=r"delay.tau = 0.00105 s is not a whole number of steps"):
        characteristic_grid(2.0, 1.0e-3, 0.00105)
    with pytest.raises(ModelError, match="sim.dt"):
        characteristic_grid(2.0, -1.0, 0.1)


def test_default_params_path_exists() -> None:
    assert default_params_path().is_file()


def test_constants_doc_is_generated_from_code() -> None:
    committed = (ROOT / "docs" / "derived_constants.md").read_text()
    assert committed.strip() == constants_markdown(PARAMS).strip(), (
        "docs/derived_constants.md is stale: regenerate with "
        "`dcv-constants --out docs/derived_constants.md`"
    )


def test_core_imports_without_rclpy() -> None:
    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'rclpy' or name.startswith('rclpy.'):\n"
        "            raise ImportError('rclpy blocked')\n"
        "sys.meta_path.insert(0, Block())\n"
        "import importlib, pkgutil, dcv_control, dcv_plant_sim\n"
        "for pkg in (dcv_control, dcv_plant_sim):\n"
        "    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):\n"
        "        if '.ros' not in m.name:\n"
        "            importlib.import_module(m.name)\n"
        "assert 'rclpy' not in sys.modules\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_topics_doc_is_generated_from_code() -> None:
    from dcv_control.io.topics_doc import topics_markdown

    committed = (ROOT / "msg_docs" / "topics.md").read_text()
    assert committed.strip() == topics_markdown().strip(), (
        "msg_docs/topics.md is stale: regenerate with "
        "`python -m dcv_control.io.topics_doc > msg_docs/topics.md`"
    )
