"""tools/reproduce.py: the table builder and metrics on tiny synthetic input (no simulation)."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "tools" / "reproduce.py"


@pytest.fixture(scope="module")
def rep() -> ModuleType:
    spec = importlib.util.spec_from_file_location("reproduce", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["reproduce"] = module
    spec.loader.exec_module(module)
    return module


def test_markdown_table_formats_cells(rep: ModuleType) -> None:
    table = rep.markdown_table(["a", "b", "c"], [[1.23456, None, "x"], [2.0e7, math.nan, 3]])
    lines = table.splitlines()
    assert lines[0] == "| a | b | c |"
    assert lines[1] == "|---|---|---|"
    assert lines[2] == "| 1.235 | - | x |"
    assert lines[3] == "| 2.000e7 | non-finite | 3 |"


def test_markdown_table_rejects_ragged_rows(rep: ModuleType) -> None:
    with pytest.raises(ValueError):
        rep.markdown_table(["a", "b"], [[1.0]])


def test_fmt(rep: ModuleType) -> None:
    assert rep.fmt(-0.77) == "-0.77"
    assert rep.fmt(32080.0) == "3.208e4"
    assert rep.fmt(0.0) == "0"
    assert rep.fmt(True) == "yes"


def test_time_below(rep: ModuleType) -> None:
    t = np.linspace(0.0, 10.0, 11)
    e_open = np.ones(11)
    e_closed = np.array([1.0, 1.2, 0.9, 1.1, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2])
    assert rep.time_below(t, e_closed, e_open) == pytest.approx(4.0)
    assert rep.time_below(t, e_closed + 1.0, e_open) is None
    assert rep.time_below(t, 0.5 * e_open, e_open) == pytest.approx(0.0)


def test_fit_amplitude_inverts_an_affine_map(rep: ModuleType) -> None:
    def b(a: float) -> float:
        return -5.5 + 0.09 * a

    a = rep.fit_amplitude(b(0.0), b(400.0), -4.11)
    assert b(a) == pytest.approx(-4.11)
    assert rep.affine_residual([400, 800, 1200], [b(400), b(800), b(1200)]) < 1e-12


def test_stats(rep: ModuleType) -> None:
    st = rep.stats([-3.0, -1.0, 0.0, 2.0, 4.0])
    assert st.n == 5
    assert st.median == 0.0
    assert st.within_tol == pytest.approx(0.6)
