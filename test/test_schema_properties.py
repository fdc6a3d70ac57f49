"""Property test over the parameter schema: every out-of-type or out-of-range value is
refused with exit 2 and one line naming the parameter, by ``dcv-sim`` and by a node's
start-up alike, and nothing is left on disk."""

from __future__ import annotations

import math
import uuid
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dcv_control.apps import sim_cli as runner
from dcv_control.core.parameters import ParameterSpec
from dcv_control.core.schema import SCHEMA

#: Parameters with a static range, or a type to break (every one of the schema).
NAMES = sorted(SCHEMA)


def _bad_values(spec: ParameterSpec) -> st.SearchStrategy[object]:
    """Values of the wrong type, or out of the static range / choices."""
    wrong: list[st.SearchStrategy[object]] = []
    kind = spec.kind
    if kind in ("double", "integer"):
        wrong.append(st.text(alphabet="abcxyz", min_size=1, max_size=5))
        wrong.append(st.booleans())
    if kind == "double":
        wrong.append(st.integers(-10, 10))  # ROS typing: 1 is not a double
    if kind == "integer":
        wrong.append(st.floats(0.5, 100.5).filter(lambda v: not float(v).is_integer()))
    if kind == "bool":
        wrong.append(st.sampled_from(["maybe", 3, 1.5]))
    if kind == "string":
        wrong.append(st.floats(-1.0, 1.0))
    if spec.choices is not None:
        wrong.append(st.text(alphabet="qvz", min_size=1, max_size=6))
    if spec.bounds is not None:
        lo, hi = spec.bounds
        as_int = kind == "integer"
        if math.isfinite(lo):
            below = (
                st.integers(int(lo) - 1000, int(lo) - 1)
                if as_int
                else st.floats(lo - 1.0e6, lo, exclude_max=True, allow_nan=False)
            )
            wrong.append(below)
        if math.isfinite(hi):
            above = (
                st.integers(int(hi) + 1, int(hi) + 1000)
                if as_int
                else st.floats(hi, hi + 1.0e6, exclude_min=True, allow_nan=False)
            )
            wrong.append(above)
    return st.one_of(*wrong)


@st.composite
def bad_parameter(draw: st.DrawFn) -> tuple[str, object]:
    name = draw(st.sampled_from(NAMES))
    return name, draw(_bad_values(SCHEMA[name]))


def _params_file(path: Path, name: str, value: object) -> Path:
    tree: dict[str, object] = {}
    node = tree
    *sections, leaf = name.split(".")
    for s in sections:
        node = node.setdefault(s, {})  # type: ignore[assignment]
    node[leaf] = value
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": tree}}))
    return path


@settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(bad=bad_parameter())
def test_bad_value_exits_2_naming_it(
    bad: tuple[str, object], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from dcv_control.ros.observer_node import ObserverNode
    from dcv_control.ros.ros_io import run_node

    name, value = bad
    params = _params_file(tmp_path / "bad.yaml", name, value)
    out = tmp_path / f"never-{uuid.uuid4().hex}"
    code = runner.command(["--params", str(params), "--duration", "0.01", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and name in err[0], (name, value, err)
    assert not out.exists()
    code = run_node(ObserverNode, ["observer", "--ros-args", "--params-file", str(params)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and name in err[0], (name, value, err)
