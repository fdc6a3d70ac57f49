"""One step of the sandwiched system on the characteristic grid (the scheme, in numpy).

:func:`sandwich_step_into` writes the step into preallocated arrays (the hot loop's form);
:func:`sandwich_step` checks its arguments and returns a new state. The scheme, its
accuracy and the forms of the sources and inputs are described in
:mod:`dcv_control.core.discretisation`.

Nothing here imports ROS.
"""

from __future__ import annotations

import numpy as np

from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.model import SandwichedSystem
from dcv_control.core.sandwich_state import (
    DiscretisationError,
    FloatArray,
    SandwichState,
    ScalarInput,
    SourceSpec,
)
from dcv_control.core.step_coefficients import StepCoefficients, coefficients_for

__all__ = ["sandwich_step", "sandwich_step_into"]


def _source_pair(spec: SourceSpec, n_nodes: int, name: str) -> tuple[FloatArray, FloatArray] | None:
    if spec is None:
        return None
    if isinstance(spec, tuple):
        if len(spec) != 2:
            raise DiscretisationError(f"{name} must be an array or a pair of arrays (t_k, t_k+1)")
        s0, s1 = spec
    else:
        s0 = s1 = spec
    for arr, which in ((s0, "t_k"), (s1, "t_k+1")):
        if not isinstance(arr, np.ndarray) or arr.shape != (n_nodes,):
            shape = getattr(arr, "shape", None)
            raise DiscretisationError(
                f"{name} at {which} must be an array of shape ({n_nodes},), got {shape}"
            )
    return s0, s1


def _scalar_pair(value: ScalarInput, name: str) -> tuple[float, float]:
    if isinstance(value, tuple):
        if len(value) != 2:
            raise DiscretisationError(f"{name} must be a float or a pair (t_k, t_k+1)")
        return float(value[0]), float(value[1])
    v = float(value)
    return v, v


def sandwich_step_into(
    state: SandwichState,
    U: float,
    coeffs: StepCoefficients,
    z_out: FloatArray,
    w_out: FloatArray,
    *,
    z_source: SourceSpec = None,
    w_source: SourceSpec = None,
    X_input: ScalarInput = 0.0,
    Y_input: ScalarInput = 0.0,
    w1_injection: float = 0.0,
    sigma_in: FloatArray | None = None,
    sigma_out: FloatArray | None = None,
    sources_prescaled: bool = False,
) -> tuple[float, float]:
    """One step written into preallocated ``z_out``, ``w_out``; returns (X', Y').

    Same scheme and arguments as :func:`sandwich_step`. ``z_out`` and ``w_out`` are
    (N+1,) float64 arrays that must not alias ``state.z`` or ``state.w``. Optional
    ``sigma_in`` is ``state.z + state.w`` (saves one pass if the caller keeps it) and
    ``sigma_out`` (N+1,) receives ``z_out + w_out``. Inputs are not validated beyond what
    numpy broadcasting enforces (this is the hot loop). With ``sources_prescaled`` the
    source arrays are already multiplied by dt/2 (saves two passes per source).

    The interior uses sigma = z + w: with r_z, r_w the explicit halves of the trapezoid,
    ``z' + a1 sigma' = r_z`` and ``w' + a2 sigma' = r_w`` give
    ``sigma' = (r_z + r_w) / (1 + a1 + a2)``, then ``z' = r_z - a1 sigma'``,
    ``w' = r_w - a2 sigma'``.
    """
    co = coeffs
    N = co.N
    z = state.z
    w = state.w
    # 1. interior: explicit halves r_z (targets j = 1..N) and r_w (targets j = 0..N-1),
    #    stored in z_out[1:], w_out[:-1].
    rz = z_out[1:]
    rw = w_out[:-1]
    if co.uncoupled:
        np.copyto(rz, z[:-1])
        np.copyto(rw, w[1:])
    else:
        sig = sigma_in if sigma_in is not None else z + w
        np.multiply(sig[:-1], -co.a1, out=rz)
        rz += z[:-1]
        np.multiply(sig[1:], -co.a2, out=rw)
        rw += w[1:]
    if z_source is not None:
        if isinstance(z_source, tuple):
            sz0, sz1 = z_source
        else:
            sz0 = sz1 = z_source
        if sources_prescaled:
            rz += sz0[:-1]
            rz += sz1[1:]
        else:
            tmp = sz0[:-1] + sz1[1:]
            tmp *= co.half_dt
            rz += tmp
    if w_source is not None:
        if isinstance(w_source, tuple):
            sw0, sw1 = w_source
        else:
            sw0 = sw1 = w_source
        if sources_prescaled:
            rw += sw0[1:]
            rw += sw1[:-1]
        else:
            tmp = sw0[1:] + sw1[:-1]
            tmp *= co.half_dt
            rw += tmp
    rz_N = float(z_out[N])
    rw_0 = float(w_out[0])
    rzi = z_out[1:N]
    rwi = w_out[1:N]
    if not co.uncoupled:
        # implicit 2x2 per interior node j = 1..N-1, via sigma' = z' + w'
        si = sigma_out[1:N] if sigma_out is not None else np.empty(N - 1)
        np.add(rzi, rwi, out=si)
        si *= co.inv_det
        rzi -= co.a1 * si
        rwi -= co.a2 * si
    elif sigma_out is not None:
        np.add(rzi, rwi, out=sigma_out[1:N])
    # 2./3. ODEs coupled with the boundary nodes (closed-form 2x2 solves)
    if isinstance(X_input, tuple):
        xi0, xi1 = float(X_input[0]), float(X_input[1])
    else:
        xi0 = xi1 = float(X_input)
    if isinstance(Y_input, tuple):
        yi0, yi1 = float(Y_input[0]), float(Y_input[1])
    else:
        yi0 = yi1 = float(Y_input)
    bu = co.B0 * float(U)
    rX = co.eA0 * state.X + co.W0_0 * (co.E0 * float(w[0]) + bu + xi0) + co.W1_0 * (bu + xi1)
    w0_new = (rw_0 - co.a2 * co.C0 * rX) / co.det0
    X_new = rX + co.W1_0 * co.E0 * w0_new
    z0_new = co.p * w0_new + co.C0 * X_new
    w_out[0] = w0_new
    z_out[0] = z0_new
    rY = co.eA1 * state.Y + co.W0_1 * (co.B1 * float(z[N]) + yi0) + co.W1_1 * yi1
    inj = float(w1_injection)
    zN_new = (rz_N - co.a1 * inj - co.a1 * co.C1 * rY) / co.det1
    Y_new = rY + co.W1_1 * co.B1 * zN_new
    wN_new = co.q * zN_new + co.C1 * Y_new + inj
    z_out[N] = zN_new
    w_out[N] = wN_new
    if sigma_out is not None:
        sigma_out[0] = z0_new + w0_new
        sigma_out[N] = zN_new + wN_new
    return X_new, Y_new


def sandwich_step(
    state: SandwichState,
    U: float,
    system: SandwichedSystem,
    grid: CharacteristicGrid,
    *,
    z_source: SourceSpec = None,
    w_source: SourceSpec = None,
    X_input: ScalarInput = 0.0,
    Y_input: ScalarInput = 0.0,
    w1_injection: float = 0.0,
    coefficients: StepCoefficients | None = None,
) -> SandwichState:
    """Advance the discretised sandwiched system from t_k to t_k + dt (pure function).

    Parameters
    ----------
    state : state at t_k; ``z``, ``w`` of shape (N+1,).
    U : boundary force held constant over the step (N for the DCV; enters as B0 U).
    system : coefficients (n = m = 1, q1 = q2).
    grid : characteristic grid with q1 dt = dx.
    z_source, w_source : rates added to z_t, w_t on the nodes (units of z per second):
        ``None``, one (N+1,) array held over the step, or a pair (at t_k, at t_{k+1}).
    X_input, Y_input : rates added to X', Y': float held, or pair (at t_k, at t_{k+1}).
    w1_injection : added to the boundary condition w(1) = q z(1) + C1 Y at t_{k+1}.
    coefficients : precomputed :class:`StepCoefficients` (default: cached for the pair).

    Returns
    -------
    SandwichState
        The state at t_{k+1} (new arrays; the input state is not modified).

    Raises
    ------
    DiscretisationError
        If the system/grid pair is unsupported (see :meth:`StepCoefficients.from_system`)
        or an array has the wrong shape.
    """
    co = coefficients if coefficients is not None else coefficients_for(system, grid)
    n_nodes = co.N + 1
    for arr, name in ((state.z, "state.z"), (state.w, "state.w")):
        if arr.shape != (n_nodes,):
            raise DiscretisationError(f"{name} has shape {arr.shape}, expected ({n_nodes},)")
    zs = _source_pair(z_source, n_nodes, "z_source")
    ws = _source_pair(w_source, n_nodes, "w_source")
    xin = _scalar_pair(X_input, "X_input")
    yin = _scalar_pair(Y_input, "Y_input")
    z_out = np.empty(n_nodes)
    w_out = np.empty(n_nodes)
    X_new, Y_new = sandwich_step_into(
        state,
        U,
        co,
        z_out,
        w_out,
        z_source=zs,
        w_source=ws,
        X_input=xin,
        Y_input=yin,
        w1_injection=w1_injection,
    )
    return SandwichState(X=X_new, Y=Y_new, z=z_out, w=w_out)
