"""Persistent design cache: hit, miss on any changed input, corrupt entry rebuilt,
read-only or unusable directory, two processes writing the same entry at once, and a
warm Controller/Observer that runs no solve, no residual check and no M_max sweep."""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dcv_control.core import controller as ctl
from dcv_control.core import controller_kernels as ck
from dcv_control.core import controller_target as ct
from dcv_control.core import controller_weights as cw
from dcv_control.core import design_cache as dc
from dcv_control.core import observer_kernels as ok
from dcv_control.core import paper_design_cache as pdc
from dcv_control.core.config import load_scenario
from dcv_control.core.controller import TUNED_GAINS, Controller
from dcv_control.core.observer import Observer

N_SMALL = 40
DT = 0.01  # N = 203


_CLEAR_SOLVES = (ck._solve_cached.cache_clear, ok._solve_cached.cache_clear)


def _forget() -> None:
    """Drop every in-process design so that only the disk cache can help."""
    dc.clear_memory()
    for clear in _CLEAR_SOLVES:  # bound now: tests replace the solvers
        clear()
    ctl._MMAX_CACHE.clear()
    ctl._RESIDUAL_CACHE.clear()


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    d = tmp_path / "cache"
    monkeypatch.setenv(dc.ENV_VAR, str(d))
    monkeypatch.setattr(dc, "_STATS", dc.CacheStats())
    _forget()
    yield d
    _forget()


def _system() -> Any:
    return load_scenario(validate=False).system


def _forbid(monkeypatch: pytest.MonkeyPatch, module: Any, name: str) -> None:
    def fail(*args: object, **kwargs: object) -> None:
        raise AssertionError(f"{name} ran on a warm start")

    monkeypatch.setattr(module, name, fail)


def test_cache_dir_default_override_and_off(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(dc.ENV_VAR, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", "/x/y")
    assert dc.cache_dir() == Path("/x/y/dcv_crane")
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert dc.cache_dir() == Path.home() / ".cache" / "dcv_crane"
    monkeypatch.setenv(dc.ENV_VAR, "/tmp/elsewhere")
    assert dc.cache_dir() == Path("/tmp/elsewhere")
    monkeypatch.setenv(dc.ENV_VAR, "off")
    assert dc.cache_dir() is None
    assert dc.store("k", "0" * 64, {"a": np.zeros(1)}) is False
    assert dc.load("k", "0" * 64) is None


def test_hit_returns_the_same_numbers_without_solving(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    system = _system()
    cold = pdc.controller_kernels(system, TUNED_GAINS, N_SMALL)
    assert dc.stats().stored == 2  # the O(N) entry and the matrices
    ref = ck._solve_cached(cold.key)
    _forget()
    _forbid(monkeypatch, ck, "solve_controller_kernels")
    _forbid(monkeypatch, ck, "_solve_cached")
    warm = pdc.controller_kernels(system, TUNED_GAINS, N_SMALL)
    assert dc.stats().hits == 1
    for name in ("x", "gamma", "lam", "Kbar1", "Kbar2", "Kbar4", "Kbar5"):
        assert np.array_equal(getattr(warm, name), getattr(ref, name)), name
        assert not getattr(warm, name).flags.writeable
    assert (warm.Kbar3, warm.Kbar6) == (ref.Kbar3, ref.Kbar6)
    assert "matrices" not in vars(warm)  # not loaded until read
    for name in ("K3", "J3", "K2", "J2"):
        assert np.array_equal(getattr(warm, name), getattr(ref, name)), name
    assert dc.stats().hits == 2


def test_observer_kernels_hit(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    system = _system()
    ref = ok.solve_observer_kernels(system, 0.05, N_SMALL, use_cache=False)
    pdc.observer_kernels(system, 0.05, N_SMALL)
    _forget()
    _forbid(monkeypatch, ok, "_solve")
    warm = pdc.observer_kernels(system, 0.05, N_SMALL)
    assert np.array_equal(warm.K1, ref.K1)
    assert np.array_equal(warm.phi_at_y1, ref.phi_at_y1)
    assert np.array_equal(warm.psi_at_x0, ref.psi_at_x0)
    assert np.array_equal(warm.psi, ref.psi, equal_nan=True)
    assert np.array_equal(warm.phi, ref.phi, equal_nan=True)


def test_warm_controller_and_observer_run_no_design(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    base = load_scenario(validate=False)
    sc = replace(base, sim=replace(base.sim, dt=DT))
    system, grid = sc.system, sc.grid
    cold = Controller(system, grid, TUNED_GAINS)
    cold_obs = Observer(system, grid, TUNED_GAINS)
    _forget()
    for module, name in (
        (ck, "_solve_cached"),
        (ck, "kernel_residuals"),
        (ct, "compute_M_max"),
        (cw, "precompose"),
        (ok, "_solve"),
    ):
        _forbid(monkeypatch, module, name)
    warm = Controller(system, grid, TUNED_GAINS)
    warm_obs = Observer(system, grid, TUNED_GAINS)
    assert warm.diagnostics.residuals == cold.diagnostics.residuals
    assert warm.diagnostics.M_max_result == cold.diagnostics.M_max_result
    assert warm.omega_c == cold.omega_c
    rng = np.random.default_rng(1)
    for _ in range(5):
        a = float(rng.standard_normal())
        e_cold, e_warm = cold_obs.update(a), warm_obs.update(a)
        assert np.array_equal(e_cold.z, e_warm.z)
        U = cold.force(e_cold)
        assert warm.force(e_warm) == U
        cold_obs.advance(U)
        warm_obs.advance(U)


def test_any_changed_input_changes_the_key() -> None:
    arr = np.linspace(0.0, 1.0, 5)
    base = ("kind", (1, 2.5, arr, "s", None, True))
    key = dc.design_key(*base)
    bumped = arr.copy()
    bumped[3] = np.nextafter(bumped[3], 2.0)
    variants = [
        ("kind2", (1, 2.5, arr, "s", None, True)),
        ("kind", (2, 2.5, arr, "s", None, True)),
        ("kind", (1, np.nextafter(2.5, 3.0), arr, "s", None, True)),
        ("kind", (1, 2.5, bumped, "s", None, True)),
        ("kind", (1, 2.5, arr.astype(np.float32), "s", None, True)),
        ("kind", (1, 2.5, arr.reshape(5, 1), "s", None, True)),
        ("kind", (1, 2.5, arr, "t", None, True)),
        ("kind", (1, 2.5, arr, "s", 0, True)),
        ("kind", (1, 2.5, arr, "s", None, False)),
        ("kind", (1.0, 2.5, arr, "s", None, True)),
        ("kind", (1, 2.5, arr, "s", None)),
    ]
    keys = {dc.design_key(*v) for v in variants}
    assert key not in keys and len(keys) == len(variants)
    assert dc.design_key(*base) == key
    with pytest.raises(dc.DesignCacheError, match="key part of type object"):
        dc.design_key("kind", (object(),))


def test_miss_on_changed_kernel_input_or_code_version(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    system = _system()
    pdc.controller_kernels(system, TUNED_GAINS, N_SMALL)
    _forget()
    f1 = float(np.nextafter(0.0, 1.0))
    other = replace(TUNED_GAINS, F1=np.array([[f1]]))
    k = pdc.controller_kernels(system, other, N_SMALL)
    assert k.key.F1 == f1 and dc.stats().hits == 0
    _forget()
    monkeypatch.setattr(dc, "CODE_VERSION", dc.CODE_VERSION + 1)
    pdc.controller_kernels(system, TUNED_GAINS, N_SMALL)
    assert dc.stats().hits == 0


def _only_entry(cache: Path, kind: str) -> Path:
    (path,) = cache.glob(f"{kind}-*.npz")
    return path


@pytest.mark.parametrize("damage", ["flip", "truncate", "garbage", "other_key"])
def test_corrupt_or_mismatching_entry_is_rebuilt(cache: Path, damage: str) -> None:
    calls = []

    def build() -> dict[str, Any]:
        calls.append(1)
        return {"a": np.arange(1000.0), "b": np.array([1.5])}

    dc.cached_arrays("test-entry", (1, 2.0), build)
    path = _only_entry(cache, "test-entry")
    raw = bytearray(path.read_bytes())
    if damage == "flip":
        i = raw.find(np.arange(1000.0)[500:501].tobytes())
        raw[i] ^= 0x01
        path.write_bytes(bytes(raw))
    elif damage == "truncate":
        path.write_bytes(bytes(raw[: len(raw) // 2]))
    elif damage == "garbage":
        path.write_bytes(b"not an npz")
    else:  # a valid entry of another key under this name
        dc.cached_arrays("test-entry", (1, 3.0), build)
        other = next(p for p in cache.glob("test-entry-*.npz") if p != path)
        os.replace(other, path)
    got = dc.cached_arrays("test-entry", (1, 2.0), build)
    assert len(calls) == (3 if damage == "other_key" else 2)
    assert dc.stats().rejected == 1
    assert np.array_equal(got["a"], np.arange(1000.0))
    hit = dc.load("test-entry", dc.design_key("test-entry", (1, 2.0)))
    assert hit is not None and np.array_equal(hit["a"], np.arange(1000.0))


class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.DEBUG)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


def test_unusable_cache_dir_falls_back_without_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("a file where the directory should be")
    monkeypatch.setenv(dc.ENV_VAR, str(blocker / "cache"))
    monkeypatch.setattr(dc, "_STATS", dc.CacheStats())
    monkeypatch.setattr(dc, "_noted_dirs", set())
    calls = []

    def build() -> dict[str, Any]:
        calls.append(1)
        return {"a": np.ones(3)}

    logger = logging.getLogger("dcv_control.core.design_cache")
    records = _Records()
    logger.addHandler(records)
    level = logger.level
    logger.setLevel(logging.DEBUG)  # setLevel clears the logger's isEnabledFor cache
    try:
        for _ in range(3):
            assert np.array_equal(dc.cached_arrays("x", (1,), build)["a"], np.ones(3))
    finally:
        logger.removeHandler(records)
        logger.setLevel(level)
    assert len(calls) == 3
    assert dc.stats().write_failures == 3
    assert len([m for m in records.messages if "not writable" in m]) == 1


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores directory permissions")
def test_read_only_cache_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    monkeypatch.setenv(dc.ENV_VAR, str(d))
    try:
        got = dc.cached_arrays("x", (1,), lambda: {"a": np.ones(3)})
        assert np.array_equal(got["a"], np.ones(3))
        assert list(d.iterdir()) == []
    finally:
        d.chmod(0o700)


_WRITER = """
import sys
import numpy as np
from dcv_control.core import design_cache as dc
from dcv_control.core import paper_design_cache as pdc
key = dc.design_key("race", (7,))
payload = {"a": np.arange(200_000.0), "b": np.full(10, 3.0)}
for _ in range(int(sys.argv[1])):
    assert dc.store("race", key, payload)
"""


def test_two_processes_writing_the_same_entry(cache: Path) -> None:
    env = os.environ | {dc.ENV_VAR: str(cache)}
    procs = [subprocess.Popen([sys.executable, "-c", _WRITER, "25"], env=env) for _ in range(2)]
    key = dc.design_key("race", (7,))
    seen = 0
    while any(p.poll() is None for p in procs):
        got = dc.load("race", key)  # never a partial entry: a miss or the whole payload
        if got is not None:
            seen += 1
            assert np.array_equal(got["a"], np.arange(200_000.0))
        time.sleep(0.005)
    assert [p.wait() for p in procs] == [0, 0]
    assert dc.stats().rejected == 0
    got = dc.load("race", key)
    assert got is not None and np.array_equal(got["b"], np.full(10, 3.0))
    assert [p.name for p in cache.iterdir()] == [f"race-{key}.npz"]  # no temporary left


def test_read_only_cache_dir_simulated(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Entries already there are still read; new ones are computed and not stored."""
    dc.cached_arrays("x", (1,), lambda: {"a": np.ones(3)})

    def refuse(*args: object, **kwargs: object) -> None:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(dc.tempfile, "mkstemp", refuse)
    assert np.array_equal(dc.cached_arrays("x", (1,), lambda: {"a": np.zeros(3)})["a"], np.ones(3))
    assert np.array_equal(dc.cached_arrays("x", (2,), lambda: {"a": np.zeros(3)})["a"], np.zeros(3))
    assert dc.stats().hits == 1 and dc.stats().write_failures == 1
