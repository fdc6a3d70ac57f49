"""``docs/figures.md`` is what ``benchmarks/figures.py`` makes of the committed figures, and a
benchmark's ``Recorder`` writes figures that the generator reads back."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _figures() -> ModuleType:
    path = ROOT / "benchmarks" / "figures.py"
    spec = importlib.util.spec_from_file_location("bench_figures", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look the module up by name
    spec.loader.exec_module(module)
    return module


def test_figures_doc_is_generated_from_the_committed_results() -> None:
    fig = _figures()
    committed = (ROOT / "docs" / "figures.md").read_text()
    assert committed == fig.render(fig.load_results()), (
        "docs/figures.md is stale: python benchmarks/figures.py --write"
    )


def test_every_committed_figure_is_a_catalogue_row() -> None:
    """A recorded figure the table does not show would be silently lost."""
    fig = _figures()
    rows = {(f.bench, f.key) for f in fig.CATALOGUE}
    for bench, figures in fig.load_results().items():
        for key in figures:
            assert (bench, key) in rows, f"{bench}.json: {key} has no row in CATALOGUE"


def test_recorder_merges_and_the_table_shows_it(tmp_path: Path) -> None:
    fig = _figures()
    rec = fig.Recorder("bench_plant", results=tmp_path)
    rec.add("plant_rtf_disturbance", [100.0, 120.0, 110.0], "x")
    rec.write()
    rec = fig.Recorder("bench_plant", results=tmp_path)
    rec.add("plant_us_per_step_2028", [8.0, 7.0], "us")
    rec.write()
    data = json.loads((tmp_path / "bench_plant.json").read_text())
    assert set(data) == {"plant_rtf_disturbance", "plant_us_per_step_2028"}
    rtf = data["plant_rtf_disturbance"]
    assert (rtf["best"], rtf["median"], rtf["runs"]) == (120.0, 110.0, 3)  # higher is better
    step = data["plant_us_per_step_2028"]
    assert (step["best"], step["median"]) == (7.0, 7.5)  # a time: lower is better
    table = fig.render(fig.load_results(tmp_path))
    assert "| 120x | 110x (n = 3) | >= 50x |" in table
    assert table.count(fig.NOT_MEASURED) == len(fig.CATALOGUE) - 2


def test_recorder_refuses_a_figure_outside_the_catalogue(tmp_path: Path) -> None:
    fig = _figures()
    with pytest.raises(ValueError, match="bench_nothing"):
        fig.Recorder("bench_nothing", results=tmp_path)
    rec = fig.Recorder("bench_plant", results=tmp_path)
    with pytest.raises(ValueError, match="control_step_us"):
        rec.add("control_step_us", [1.0], "us")
    with pytest.raises(ValueError, match="at least one run"):
        rec.add("plant_rtf_disturbance", [], "x")
