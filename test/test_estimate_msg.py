"""The /dcv/observer/state and /dcv/observer/physical layouts."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from dcv_control.io.estimate_msg import (
    EstimateLayoutError,
    estimate_from_vector,
    estimate_vector,
    physical_vector,
)


def _estimate(n: int = 8, nd: int = 3) -> SimpleNamespace:
    x = np.linspace(0.0, 1.0, n + 1)
    return SimpleNamespace(
        t=0.25,
        X=1.5,
        Y=-0.5,
        b_L_hat=0.1,
        z=np.sin(np.pi * x),
        w=np.cos(np.pi * x),
        v=np.arange(nd + 1, dtype=float),
    )


def test_state_round_trip_and_layout_checks() -> None:
    est = _estimate()
    vec = estimate_vector(est)
    assert vec.size == 6 + 2 * 9 + 4
    back = estimate_from_vector(vec, n_cells=8, n_delay=3)
    assert (back.t, back.X, back.Y, back.b_L_hat) == (0.25, 1.5, -0.5, 0.1)
    np.testing.assert_array_equal(back.z, est.z)
    np.testing.assert_array_equal(back.w, est.w)
    np.testing.assert_array_equal(back.v, est.v)
    with pytest.raises(EstimateLayoutError, match="has 26 entries, expected 28"):
        estimate_from_vector(vec[:-2], n_cells=8, n_delay=3)
    with pytest.raises(EstimateLayoutError, match="has 28 entries, expected 26"):
        estimate_from_vector(vec, n_cells=7, n_delay=3)


def test_physical_fields_are_velocity_and_slope() -> None:
    # z = u_t - c u_x, w = u_t + c u_x  =>  u_t = (z + w)/2, u_x = (w - z)/(2c)
    est = _estimate()
    c = 493.0
    vec = physical_vector(est, c)
    ut, ux = vec[6:15], vec[15:24]
    np.testing.assert_allclose(ut - c * ux, est.z, rtol=0, atol=1e-15)
    np.testing.assert_allclose(ut + c * ux, est.w, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(vec[24:], est.v)
