"""The compiled hot loops equal their numpy references.

- :func:`characteristic_step` (and :class:`RowStepper` through it) is bit-for-bit
  :func:`sandwich_step_into` for random states, sources, Y inputs and forces, coupled and
  uncoupled, both payload signs;
- the rotation form of the cable source equals the vectorised numpy form and ``eq:fxt``
  evaluated directly, to rounding that grows with the phase |theta| as cos itself does;
- with ``DCV_NO_JIT=1`` (numpy fallback) a plant + observer + controller run gives the same
  forces as the compiled run (bit-identical step, source to rounding).
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from dcv_control.core import jit
from dcv_control.core.config import Scenario, SimConfig, load_scenario
from dcv_control.core.discretisation import (
    DiscretisationError,
    RowStepper,
    SandwichState,
    StepCoefficients,
    sandwich_step_into,
)
from dcv_control.core.model import PhysicalParameters
from dcv_plant_sim.core.disturbances import OceanDisturbance, cable_drag

pytestmark = pytest.mark.skipif(not jit.AVAILABLE, reason="numba not available")


def _random_case(co: StepCoefficients, seed: int) -> dict[str, object]:
    rng = np.random.default_rng(seed)
    n1 = co.N + 1
    return {
        "X": float(rng.standard_normal()),
        "Y": float(rng.standard_normal()),
        "U": float(1.0e5 * rng.standard_normal()),
        "yi": (float(rng.standard_normal()), float(rng.standard_normal())),
        "z": rng.standard_normal(n1),
        "w": rng.standard_normal(n1),
        "s": (1e-3 * rng.standard_normal(n1), 1e-3 * rng.standard_normal(n1)),
    }


@pytest.mark.parametrize("sign", ["paper", "passive"])
@pytest.mark.parametrize("coupled", [True, False])
@pytest.mark.parametrize("with_source", [True, False])
def test_compiled_step_is_bitwise_the_numpy_step(
    sign: str, coupled: bool, with_source: bool
) -> None:
    phys = PhysicalParameters() if coupled else PhysicalParameters(d_c=0.0)
    sc = Scenario(physical=phys, payload_sign=sign, sim=dataclasses.replace(SimConfig(), dt=4e-3))
    co = StepCoefficients.from_system(sc.system, sc.grid)
    assert co.uncoupled is (not coupled)
    n1 = co.N + 1
    for seed in range(3):
        c = _random_case(co, seed)
        z, w = c["z"], c["w"]
        s0, s1 = c["s"]  # type: ignore[misc]
        yi0, yi1 = c["yi"]  # type: ignore[misc]
        src = (s0, s1) if with_source else None
        zr, wr = np.empty(n1), np.empty(n1)
        Xr, Yr = sandwich_step_into(
            SandwichState(X=c["X"], Y=c["Y"], z=z, w=w),  # type: ignore[arg-type]
            c["U"],  # type: ignore[arg-type]
            co,
            zr,
            wr,
            z_source=src,
            w_source=src,
            Y_input=(yi0, yi1),
            sources_prescaled=True,
        )
        a = np.zeros((1, 2 * n1))
        b = np.zeros((1, 2 * n1))
        a[0, :n1], a[0, n1:] = z, w
        acc = np.full(n1, 0.25)
        stepper = RowStepper(co, a, b)
        X1, Y1 = stepper.step(
            0,
            0,
            c["X"],  # type: ignore[arg-type]
            c["Y"],  # type: ignore[arg-type]
            c["U"],  # type: ignore[arg-type]
            yi0,
            yi1,
            s0 if with_source else None,
            s1 if with_source else None,
            accumulate=acc,
        )
        assert (X1, Y1) == (Xr, Yr)
        assert np.array_equal(b[0, :n1], zr)
        assert np.array_equal(b[0, n1:], wr)
        assert np.array_equal(acc, 0.25 + (zr + wr))


def test_row_stepper_numpy_fallback_is_bitwise_the_compiled_step() -> None:
    sc = load_scenario(validate=False)
    co = StepCoefficients.from_system(sc.system, sc.grid)
    n1 = co.N + 1
    c = _random_case(co, 7)
    s0, s1 = c["s"]  # type: ignore[misc]
    results = []
    for compiled in (True, False):
        a = np.zeros((2, 2 + 2 * n1))
        b = np.zeros((2, 2 + 2 * n1))
        a[1, 2 : 2 + n1], a[1, 2 + n1 :] = c["z"], c["w"]
        stepper = RowStepper(co, a, b, head=2)
        stepper.compiled = compiled
        XY = stepper.step(1, 0, 0.0, 0.0, 0.0)  # direction 1: b -> a (all zero)
        XY = stepper.step(0, 1, 0.3, -0.2, 2.0e5, 0.1, 0.2, s0, s1)
        results.append((XY, b.copy()))
    assert results[0][0] == results[1][0]
    assert np.array_equal(results[0][1], results[1][1])


def test_rotation_source_matches_numpy_source_and_eq_fxt() -> None:
    sc = load_scenario(validate=False)
    dist = OceanDisturbance(sc.disturbance, sc.physical, sc.grid.N, sc.grid.dt)
    out = np.empty(sc.grid.N + 1)
    ref_rows = np.empty((1, sc.grid.N + 1))
    for t, P in ((0.0, 2.0), (1.234, 1.7), (7.77, 0.3), (19.9, 2.3)):
        dist.cable_source_into(t, P, out, 0.5)
        dist.cable_source_rows_into(np.array([t]), np.array([P]), ref_rows, 0.5)
        direct = (
            0.5 * dist.cable_scale * cable_drag(P * dist.profile, t, sc.disturbance, sc.physical)
        )
        theta = dist._omega * P * t
        scale = float(np.max(np.abs(direct)))
        bound = 4e-16 * (1.0 + theta) * scale
        assert np.max(np.abs(out - direct)) <= bound
        assert np.max(np.abs(ref_rows[0] - direct)) <= bound
        assert np.max(np.abs(out - ref_rows[0])) <= bound


_RUN = """
import json, sys
from dcv_control.core import jit
from dcv_control.core.config import load_scenario
from dcv_plant_sim.core.plant import Plant
from dcv_control.apps.runner import build_loop, feedback_step
sc = load_scenario(validate=False)
plant = Plant(sc)
loop = build_loop(sc)
forces = [feedback_step(plant, None, loop) for _ in range(int(sys.argv[1]))]
print(json.dumps({"jit": jit.AVAILABLE, "forces": forces, "bL": plant.b_L}))
"""


def test_numpy_fallback_gives_the_same_closed_loop() -> None:
    runs = {}
    for flag in ("0", "1"):
        env = dict(os.environ, DCV_NO_JIT=flag)
        out = subprocess.run(
            [sys.executable, "-c", _RUN, "400"], env=env, capture_output=True, text=True, check=True
        )
        runs[flag] = json.loads(out.stdout)
    assert runs["0"]["jit"] is True and runs["1"]["jit"] is False
    f0 = np.array(runs["0"]["forces"])
    f1 = np.array(runs["1"]["forces"])
    assert np.max(np.abs(f0 - f1)) <= 1e-12 * np.max(np.abs(f0))
    assert runs["0"]["bL"] == pytest.approx(runs["1"]["bL"], rel=1e-12)


def test_uncoupled_step_is_a_copy_to_the_sign_of_zero() -> None:
    """c1 = c2 = 0: the compiled step shifts exactly like the reference (signed zeros, inf)."""
    sc = Scenario(
        physical=PhysicalParameters(d_c=0.0), sim=dataclasses.replace(SimConfig(), dt=4e-3)
    )
    co = StepCoefficients.from_system(sc.system, sc.grid)
    n1 = co.N + 1
    z = np.zeros(n1)
    w = np.zeros(n1)
    z[1::3] = -0.0
    w[2::5] = -0.0
    z[7] = np.inf
    w[9] = -np.inf
    zr, wr = np.empty(n1), np.empty(n1)
    Xr, Yr = sandwich_step_into(SandwichState(X=0.0, Y=0.0, z=z, w=w), 0.0, co, zr, wr)
    a = np.zeros((1, 2 * n1))
    b = np.zeros((1, 2 * n1))
    a[0, :n1], a[0, n1:] = z, w
    X1, Y1 = RowStepper(co, a, b).step(0, 0, 0.0, 0.0, 0.0)
    assert (X1, Y1) == (Xr, Yr)
    for got, ref in ((b[0, :n1], zr), (b[0, n1:], wr)):
        assert np.array_equal(got, ref)
        assert np.array_equal(np.signbit(got), np.signbit(ref))


def test_row_stepper_rejects_half_a_source_and_wrong_shapes() -> None:
    sc = load_scenario(validate=False)
    co = StepCoefficients.from_system(sc.system, sc.grid)
    n1 = co.N + 1
    stepper = RowStepper(co, np.zeros((1, 2 * n1)), np.zeros((1, 2 * n1)))
    with pytest.raises(DiscretisationError, match="both s_now and s_next"):
        stepper.step(0, 0, 0.0, 0.0, 0.0, s_now=np.zeros(n1))
    with pytest.raises(DiscretisationError, match=r"s_next has shape \(3,\)"):
        stepper.step(0, 0, 0.0, 0.0, 0.0, s_now=np.zeros(n1), s_next=np.zeros(3))
    with pytest.raises(DiscretisationError, match="accumulate has shape"):
        stepper.step(0, 0, 0.0, 0.0, 0.0, accumulate=np.zeros(n1 + 1))
