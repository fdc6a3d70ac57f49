"""Compiled hot loop of the characteristic-grid step (numba), bit-identical to the numpy one.

:func:`characteristic_step` is :func:`dcv_control.core.discretisation.sandwich_step_into` for the
arguments the plant and the observer use in their loops (sources ``z_source = w_source``
as prescaled pairs, a Y input pair, no X input, no w(1) injection), written as one pass
over the nodes instead of about fifteen numpy calls. Every floating-point operation is the
one of :func:`~dcv_control.core.discretisation.sandwich_step_into`, in the same order, with no
fast-math (no reassociation, no fused multiply-add), so the results are bit-for-bit equal
(``test/test_characteristic_kernel.py``).

Coefficient vector ``co`` (float64, length :data:`N_COEFFICIENTS`, from
:func:`kernel_coefficients`)::

    [a1, a2, inv_det, eA0, W0_0, E0, B0, W1_0, a2 C0, det0, W1_0 E0, p, C0,
     eA1, W0_1, B1, W1_1, a1 C1, det1, W1_1 B1, q, C1]

If numba cannot be imported (or ``DCV_NO_JIT`` is set, see :mod:`dcv_control.core.jit`),
:data:`AVAILABLE` is False and callers use the numpy step.
Nothing here imports ROS.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from dcv_control.core import jit

__all__ = [
    "AVAILABLE",
    "EMPTY",
    "N_COEFFICIENTS",
    "FloatArray",
    "kernel_coefficients",
    "warm_up",
]

FloatArray = NDArray[np.float64]

#: Length of the coefficient vector of :func:`characteristic_step`.
N_COEFFICIENTS = 22


def kernel_coefficients(co: Any) -> FloatArray:
    """The coefficient vector ``co`` of :func:`characteristic_step` from StepCoefficients."""
    return np.array(
        [
            co.a1, co.a2, co.inv_det, co.eA0, co.W0_0, co.E0, co.B0, co.W1_0,
            co.a2 * co.C0, co.det0, co.W1_0 * co.E0, co.p, co.C0,
            co.eA1, co.W0_1, co.B1, co.W1_1, co.a1 * co.C1, co.det1, co.W1_1 * co.B1,
            co.q, co.C1,
        ],
        dtype=np.float64,
    )  # fmt: skip


def _characteristic_step(
    z: FloatArray,
    w: FloatArray,
    zo: FloatArray,
    wo: FloatArray,
    s_now: FloatArray,
    s_next: FloatArray,
    acc: FloatArray,
    co: FloatArray,
    X: float,
    Y: float,
    U: float,
    yi0: float,
    yi1: float,
) -> tuple[float, float]:
    """One step t_k -> t_{k+1} of (X, Y, z, w) into (zo, wo); returns (X', Y').

    Parameters
    ----------
    z, w : (N+1,) state at t_k (m/s). zo, wo : (N+1,) outputs; must not alias z, w.
    s_now, s_next : (N+1,) node sources at t_k, t_{k+1} already weighted by dt/2, the same
        for z and w; both empty arrays (size 0) for no source (checked by the caller).
    acc : (N+1,) array that receives ``acc += zo + wo`` (the running sum of sigma for the
        displacement field); an empty array for none.
    co : coefficient vector (module docstring). X, Y : ODE states at t_k.
    U : force held over the step (N). yi0, yi1 : Y input rate at t_k, t_{k+1}.
    """
    N = z.shape[0] - 1
    a1 = co[0]
    a2 = co[1]
    inv_det = co[2]
    na1 = -a1
    na2 = -a2
    # explicit halves r_z (targets 1..N) into zo[1:], r_w (targets 0..N-1) into wo[:-1];
    # uncoupled (c1 = c2 = 0): a pure shift plus sources, no implicit solve (as the reference)
    uncoupled = a1 == 0.0 and a2 == 0.0
    has_source = s_now.shape[0] > 0
    if uncoupled:
        for j in range(1, N + 1):
            zo[j] = z[j - 1]
        for j in range(N):
            wo[j] = w[j + 1]
        if has_source:
            for j in range(1, N + 1):
                zo[j] = (zo[j] + s_now[j - 1]) + s_next[j]
            for j in range(N):
                wo[j] = (wo[j] + s_now[j + 1]) + s_next[j]
    elif has_source:
        for j in range(1, N + 1):
            zl = z[j - 1]
            zo[j] = (((zl + w[j - 1]) * na1 + zl) + s_now[j - 1]) + s_next[j]
        for j in range(N):
            wr = w[j + 1]
            wo[j] = (((z[j + 1] + wr) * na2 + wr) + s_now[j + 1]) + s_next[j]
    else:
        for j in range(1, N + 1):
            zl = z[j - 1]
            zo[j] = (zl + w[j - 1]) * na1 + zl
        for j in range(N):
            wr = w[j + 1]
            wo[j] = (z[j + 1] + wr) * na2 + wr
    # implicit 2x2 per interior node via sigma' = (r_z + r_w) / (1 + a1 + a2)
    if not uncoupled:
        for j in range(1, N):
            rz = zo[j]
            rw = wo[j]
            si = (rz + rw) * inv_det
            zo[j] = rz - a1 * si
            wo[j] = rw - a2 * si
    # ODEs coupled with the boundary nodes (closed-form 2x2 solves)
    eA0 = co[3]
    W0_0 = co[4]
    E0 = co[5]
    B0 = co[6]
    W1_0 = co[7]
    a2C0 = co[8]
    det0 = co[9]
    W1E0 = co[10]
    p = co[11]
    C0 = co[12]
    eA1 = co[13]
    W0_1 = co[14]
    B1 = co[15]
    W1_1 = co[16]
    a1C1 = co[17]
    det1 = co[18]
    W1B1 = co[19]
    q = co[20]
    C1 = co[21]
    bu = B0 * U
    rX = eA0 * X + W0_0 * (E0 * w[0] + bu + 0.0) + W1_0 * (bu + 0.0)
    w0_new = (wo[0] - a2C0 * rX) / det0
    X_new = rX + W1E0 * w0_new
    z0_new = p * w0_new + C0 * X_new
    rY = eA1 * Y + W0_1 * (B1 * z[N] + yi0) + W1_1 * yi1
    zN_new = (zo[N] - a1 * 0.0 - a1C1 * rY) / det1
    Y_new = rY + W1B1 * zN_new
    wN_new = q * zN_new + C1 * Y_new + 0.0
    wo[0] = w0_new
    zo[0] = z0_new
    zo[N] = zN_new
    wo[N] = wN_new
    if acc.shape[0] > 0:
        for j in range(N + 1):
            acc[j] += zo[j] + wo[j]
    return X_new, Y_new


def _add_combination(buf: FloatArray, E: FloatArray, c: FloatArray) -> None:
    """``buf += c @ E`` for a (4, n) matrix E and weights c (4,), one pass over buf.

    Single-threaded (a BLAS gemv's threads contend with the loop on a small machine); for
    each entry the four products are summed in row order, then added to buf.
    """
    c0 = c[0]
    c1 = c[1]
    c2 = c[2]
    c3 = c[3]
    e0 = E[0]
    e1 = E[1]
    e2 = E[2]
    e3 = E[3]
    for i in range(buf.shape[0]):
        buf[i] = buf[i] + (c0 * e0[i] + c1 * e1[i] + c2 * e2[i] + c3 * e3[i])


def _weighted_sums(
    Wz: FloatArray, Ww: FloatArray, z: FloatArray, w: FloatArray
) -> tuple[float, float]:
    """``(Wz[0] . z + Ww[0] . w, Wz[1] . z + Ww[1] . w)`` in one pass, single-threaded.

    Wz, Ww : (2, n) weights; z, w : (n,) (the controller's two functionals, Z^ and g).
    """
    a = 0.0
    b = 0.0
    for i in range(z.shape[0]):
        zi = z[i]
        wi = w[i]
        a += Wz[0, i] * zi + Ww[0, i] * wi
        b += Wz[1, i] * zi + Ww[1, i] * wi
    return a, b


#: The step of :func:`_characteristic_step`, compiled when numba is importable.
characteristic_step = jit.compiled(_characteristic_step, "characteristic_step")
#: ``buf += c @ E`` (:func:`_add_combination`), compiled when numba is importable.
add_combination = jit.compiled(_add_combination, "add_combination")
#: The two sums of :func:`_weighted_sums`, compiled when numba is importable.
weighted_sums = jit.compiled(_weighted_sums, "weighted_sums")
#: Whether :func:`characteristic_step` is compiled (else callers use the numpy step).
AVAILABLE = jit.AVAILABLE

#: An empty float64 array: "no source" / "no accumulator" for :func:`characteristic_step`.
EMPTY = np.empty(0, dtype=np.float64)


def warm_up() -> None:
    """Compile (or load from the on-disk cache) the kernels of this module now.

    Called once when a :class:`~dcv_control.core.discretisation.RowStepper` is built, so that
    the first step of a node in a lockstep loop does not wait for the compiler. Uses the
    argument types of every later call (1-D C-contiguous float64 arrays, floats).
    """
    if not AVAILABLE:
        return
    a = np.zeros(3)
    characteristic_step(
        a, a.copy(), np.zeros(3), np.zeros(3), EMPTY, EMPTY, EMPTY, np.ones(N_COEFFICIENTS),
        0.0, 0.0, 0.0, 0.0, 0.0,
    )  # fmt: skip
    add_combination(np.zeros(3), np.zeros((4, 3)), np.zeros(4))
    W = np.zeros((2, 3))
    readonly = np.zeros(3)
    readonly.flags.writeable = False
    for zw in (np.zeros(3), readonly):  # estimates decoded from CDR bytes are read-only
        weighted_sums(W, W, zw, zw)
