"""The general observer (X in R^n, Y in R^m) and the closed loop plant + observer + law."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dcv_control.core.general.controller import VectorController, VectorEstimate
from dcv_control.core.general.draw import draw_system
from dcv_control.core.general.observer import VectorObserver, VectorObserverError
from dcv_control.core.general.plant import VectorPlant, state_norm
from dcv_control.core.general.system import transfer_zeros
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.model import design_matrices


def _envelope_rate(values: np.ndarray, N: int, t_from: float) -> float:
    win = 2 * N
    env = np.array([values[i : i + win].max() for i in range(0, values.size - win + 1, win)])
    te = np.arange(env.size) * 2.0
    sel = te >= t_from
    return float(-np.polyfit(te[sel], np.log(env[sel]), 1)[0])


def _run(n: int, m: int, N: int, law: str, seconds: int = 40) -> dict[str, float]:
    """Plant, observer and (law = "observer" | "full" | "off") the vector law."""
    d = draw_system(seed=100 * n + m, n=n, m=m)
    s = d.system
    nd = round(s.tau * N * s.q1)
    grid = CharacteristicGrid(
        N=N, dt=1.0 / N, dx=1.0 / N, n_delay=nd, tau=nd / N, tau_requested=s.tau
    )
    vc = VectorController(s, grid, d.gains, omega_c=30.0)
    x = np.linspace(0.0, 1.0, N + 1)
    rng = np.random.default_rng(1)
    plant = VectorPlant(
        s,
        N,
        VectorEstimate(
            rng.normal(size=n), rng.normal(size=m), np.sin(np.pi * x), np.cos(np.pi * x)
        ),
    )
    obs = VectorObserver(s, d.gains, N, nd)
    samples = []
    errors, norms = np.empty(seconds * N), np.empty(seconds * N)
    for k in range(seconds * N):
        st = plant.state
        samples.append(
            (float(s.C1[0] @ st.Y), float(s.C1[0] @ (s.A1 @ st.Y + s.B1[:, 0] * st.z[-1])))
        )
        est = obs.update(samples[k - nd] if k >= nd else None)
        err = VectorEstimate(st.X - est.X, st.Y - est.Y, st.z - est.z, st.w - est.w)
        errors[k], norms[k] = state_norm(err, N), state_norm(st, N)
        U = vc.force(est) if law == "observer" else vc.force(st) if law == "full" else 0.0
        assert math.isfinite(U)
        obs.advance(U)
        plant.step(U)
    mats = design_matrices(s.sandwiched(), d.gains)
    zeros = transfer_zeros(s.A1, s.B1, s.C1)
    assert zeros is not None
    obs_bound = min(
        -float(np.max(np.linalg.eigvals(mats.Abar0).real)),
        -float(np.max(np.linalg.eigvals(s.A1 - d.gains.L1 @ s.C1).real)),
        -float(np.max(zeros.real)) if zeros.size else math.inf,
    )
    return {
        "error_ratio": float(errors[-1] / errors[0]),
        "error_rate": _envelope_rate(errors, N, 8.0),
        "state_rate": _envelope_rate(norms, N, 8.0),
        "observer_bound": obs_bound,
    }


@pytest.mark.parametrize(("n", "m"), [(1, 1), (2, 3), (3, 2)])
def test_observer_error_decays_at_the_target_rate(n: int, m: int) -> None:
    """Full-state feedback keeps the plant bounded; the observer runs alongside."""
    r = _run(n, m, 64, "full")
    assert r["error_ratio"] < 1e-10, r
    assert 0.8 * r["observer_bound"] <= r["error_rate"] <= 1.05 * r["observer_bound"], r


def test_closed_loop_plant_observer_law_on_a_random_n2_m3_system() -> None:
    off = _run(2, 3, 64, "off", seconds=30)
    closed = _run(2, 3, 64, "observer")
    assert off["state_rate"] < 0.0  # the open loop grows
    assert closed["error_ratio"] < 1e-10
    assert closed["state_rate"] > 0.3, closed  # bound min(PDE 0.41, Ahat 0.80, zero 0.36)


def test_observer_refusals() -> None:
    d = draw_system(seed=203, n=2, m=3)
    s = d.system
    with pytest.raises(VectorObserverError, match="C1 B1 = 0"):
        VectorObserver(replace(s, B1=[0.0, 0.0, 1.0], C1=[1.0, 1.0, 0.0]), d.gains, 32, 3)
    # C1 (sI - A1)^-1 B1 with a zero at +0.5 (and C1 B1 = 1)
    a1 = np.array([[0.0, 1.0, 0.0], [-2.0, -3.0, 0.0], [0.0, 0.0, -1.0]])
    bad = replace(s, A1=a1, B1=[0.0, 1.0, 0.0], C1=[-0.5, 1.0, 0.0])
    with pytest.raises(VectorObserverError, match=r"\(C1, A1, B1\) has invariant zeros"):
        VectorObserver(bad, d.gains, 32, 3)
