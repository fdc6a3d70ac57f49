"""The ahead-of-time compiled kernels (``dcv_control/core/_native.c``) are numba's bit for bit.

For each of the five kernels, random arguments (several sizes, coupled and uncoupled
coefficients, with and without sources and accumulator, read-only inputs, large phases
for the cable source) go through the C function and through ``numba.njit`` of the Python
kernel; every output entry and every returned float must be identical (``array_equal``,
no tolerance). Bad arguments (wrong dtype, non-contiguous, wrong lengths) are refused.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from dcv_control.core import characteristic_kernel as ck
from dcv_control.core import jit, observer_kernels
from dcv_plant_sim.core import disturbances

pytestmark = pytest.mark.skipif(
    jit.NATIVE is None or not jit._NUMBA_FOUND, reason="needs the built extension and numba"
)

_NUMBA: dict[str, Callable[..., Any]] = {}


def _pair(python_fn: Callable[..., Any], name: str) -> tuple[Callable[..., Any], Any]:
    if name not in _NUMBA:
        _NUMBA[name] = jit.numba_compiled(python_fn)
    return getattr(jit.NATIVE, name), _NUMBA[name]


def _readonly(a: np.ndarray) -> np.ndarray:
    """A read-only, misaligned copy (buffer format "=d", at an offset of 4 bytes), as the
    arrays decoded from CDR bytes (``np.frombuffer(data, "<f8", offset=...)``)."""
    out = np.frombuffer(b"1234" + a.astype("<f8").tobytes(), dtype="<f8", offset=4)
    assert (a.size == 0 or not out.flags.aligned) and not out.flags.writeable
    return out


@pytest.mark.parametrize("n1", [1, 2, 3, 17, 1015])
@pytest.mark.parametrize("uncoupled", [False, True])
@pytest.mark.parametrize("with_source", [False, True])
@pytest.mark.parametrize("with_acc", [False, True])
def test_characteristic_step(n1: int, uncoupled: bool, with_source: bool, with_acc: bool) -> None:
    native, numba_fn = _pair(ck._characteristic_step, "characteristic_step")
    rng = np.random.default_rng(n1 + 10 * uncoupled + 100 * with_source + 1000 * with_acc)
    co = rng.standard_normal(ck.N_COEFFICIENTS)
    if uncoupled:
        co[0] = co[1] = 0.0
    z, w = _readonly(rng.standard_normal(n1)), _readonly(rng.standard_normal(n1))
    s = (rng.standard_normal(n1), rng.standard_normal(n1)) if with_source else (ck.EMPTY,) * 2
    acc0 = rng.standard_normal(n1) if with_acc else ck.EMPTY
    scal = [float(x) for x in 1e3 * rng.standard_normal(5)]
    zo0, wo0 = rng.standard_normal(n1), rng.standard_normal(n1)  # read where N = 0
    outs = []
    for fn in (native, numba_fn):
        zo, wo, acc = zo0.copy(), wo0.copy(), acc0.copy()
        XY = fn(z, w, zo, wo, s[0], s[1], acc, co, *scal)
        outs.append((XY, zo, wo, acc))
    (xy_c, zo_c, wo_c, acc_c), (xy_n, zo_n, wo_n, acc_n) = outs
    assert xy_c == xy_n
    assert np.isfinite(xy_c).all()
    for a, b in ((zo_c, zo_n), (wo_c, wo_n), (acc_c, acc_n)):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("n", [0, 1, 5, 2029])
def test_add_combination_and_weighted_sums(n: int) -> None:
    add_c, add_n = _pair(ck._add_combination, "add_combination")
    ws_c, ws_n = _pair(ck._weighted_sums, "weighted_sums")
    rng = np.random.default_rng(n)
    E, c, buf0 = rng.standard_normal((4, n)), rng.standard_normal(4), rng.standard_normal(n)
    b1, b2 = buf0.copy(), buf0.copy()
    add_c(b1, E, c)
    add_n(b2, E, c)
    assert np.array_equal(b1, b2)
    assert not np.array_equal(b1, buf0) or n == 0
    Wz, Ww = rng.standard_normal((2, n)), rng.standard_normal((2, n))
    z, w = _readonly(rng.standard_normal(n)), _readonly(rng.standard_normal(n))
    assert ws_c(Wz, Ww, z, w) == ws_n(Wz, Ww, z, w)


@pytest.mark.parametrize("n", [0, 1, 2029])
def test_recursion_loop(n: int) -> None:
    rec_c, rec_n = _pair(observer_kernels._recursion_loop, "recursion_loop")
    rng = np.random.default_rng(n)
    drive = rng.standard_normal(n)
    for r in (0.0, 0.999, -1.3):
        o1, o2 = np.empty(n), np.empty(n)
        rec_c(r, drive, o1)
        rec_n(r, drive, o2)
        assert np.array_equal(o1, o2)


@pytest.mark.parametrize("n_upper, n_lower", [(0, 0), (5, 0), (0, 1), (3, 47), (300, 1729)])
@pytest.mark.parametrize("phase_scale", [1.0, 1e3, 1e6])
def test_lower_source_row(n_upper: int, n_lower: int, phase_scale: float) -> None:
    row_c, row_n = _pair(disturbances._lower_source_row, "lower_source_row")
    rng = np.random.default_rng(n_upper + n_lower)
    profile2 = rng.random(n_lower)
    for _ in range(5):
        upper, scale = float(rng.standard_normal()), float(rng.standard_normal())
        alpha0 = float(phase_scale * rng.standard_normal())
        psi = float(1e-3 * phase_scale * rng.standard_normal())
        res = []
        for fn in (row_c, row_n):
            out = np.full(n_upper + n_lower + 2, np.nan)
            cb, sb = np.full(disturbances.TRIG_BLOCK, 7.0), np.full(disturbances.TRIG_BLOCK, 7.0)
            fn(out, n_upper, upper, profile2, scale, alpha0, psi, cb, sb)
            res.append((out, cb, sb))
        for a, b in zip(res[0], res[1], strict=True):
            assert np.array_equal(a, b, equal_nan=True)


def test_bad_arguments_are_refused() -> None:
    native = jit.NATIVE
    n = 8
    ok = np.zeros(n)
    co = np.zeros(ck.N_COEFFICIENTS)
    e = ck.EMPTY
    with pytest.raises(TypeError, match="zo must be a C-contiguous writable"):
        native.characteristic_step(ok, ok, _readonly(ok), ok, e, e, e, co, 0, 0, 0, 0, 0)
    misaligned = np.frombuffer(bytearray(8 * n + 4), dtype="<f8", offset=4)
    assert misaligned.flags.writeable and not misaligned.flags.aligned
    with pytest.raises(TypeError, match="wo must be an aligned"):
        native.characteristic_step(ok, ok, ok, misaligned, e, e, e, co, 0, 0, 0, 0, 0)
    with pytest.raises(TypeError, match="z must be a C-contiguous"):
        native.characteristic_step(np.zeros(2 * n)[::2], ok, ok, ok, e, e, e, co, 0, 0, 0, 0, 0)
    with pytest.raises(TypeError, match="w must be a 1-D float64"):
        native.characteristic_step(ok, ok.astype(np.float32), ok, ok, e, e, e, co, 0, 0, 0, 0, 0)
    with pytest.raises(TypeError, match="w must be a 1-D float64"):
        native.characteristic_step(ok, ok.astype(">f8"), ok, ok, e, e, e, co, 0, 0, 0, 0, 0)
    with pytest.raises(ValueError, match="one length N"):
        native.characteristic_step(ok, np.zeros(n + 1), ok, ok, e, e, e, co, 0, 0, 0, 0, 0)
    with pytest.raises(TypeError, match="13 arguments"):
        native.characteristic_step(ok, ok)
    with pytest.raises(ValueError, match=r"shape \(4, n\)"):
        native.add_combination(ok, np.zeros((3, n)), np.zeros(4))
    with pytest.raises(ValueError, match=r"shape \(2, n\)"):
        native.weighted_sums(np.zeros((2, n - 1)), np.zeros((2, n)), ok, ok)
    with pytest.raises(ValueError, match="shorter"):
        native.recursion_loop(0.5, ok, np.zeros(n - 1))
    with pytest.raises(ValueError, match="n_upper"):
        native.lower_source_row(ok, n, 0.0, np.ones(2), 1.0, 0.0, 0.0, np.empty(4), np.empty(4))
