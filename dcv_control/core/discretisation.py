"""Discretised sandwiched ODE-PDE-ODE system on the characteristic grid.

The normalised plant (``eq:plant1``-``eq:plant6``, DCV form ``eq:x1``-``eq:5.4b``) on
x in [0, 1], scalar case n = m = 1::

    X'(t)   = A0 X + E0 w(0,t) + B0 U + X_input(t)
    z(0,t)  = p w(0,t) + C0 X(t)
    z_t     = -q1 z_x - c1 (z + w) + z_source(x,t)
    w_t     =  q2 w_x - c2 (z + w) + w_source(x,t)
    w(1,t)  = q z(1,t) + C1 Y(t) + w1_injection(t)
    Y'(t)   = A1 Y + B1 z(1,t) + Y_input(t)

Grid
----
Nodes x_j = j / N, j = 0..N, step dt with q1 dt = q2 dt = dx = 1/N
(:class:`dcv_control.core.grid.CharacteristicGrid`). Along a characteristic z moves right and
w moves left by exactly one node per step, so transport is exact (no numerical diffusion).

Scheme (one step t_k -> t_{k+1} = t_k + dt, U held constant over the step)
--------------------------------------------------------------------------
1. *Interior shift and in-domain coupling.* Integrating ``dz/dt = -c1 (z + w) + s_z`` along
   the characteristic from (x_{j-1}, t_k) to (x_j, t_{k+1}) with the trapezoid rule, and
   ``dw/dt = -c2 (z + w) + s_w`` from (x_{j+1}, t_k) to (x_j, t_{k+1})::

       z_j' = z_{j-1} + dt/2 [-c1 (z_{j-1} + w_{j-1}) - c1 (z_j' + w_j') + s_z(x_{j-1}, t_k)
                               + s_z(x_j, t_{k+1})]
       w_j' = w_{j+1} + dt/2 [-c2 (z_{j+1} + w_{j+1}) - c2 (z_j' + w_j') + s_w(x_{j+1}, t_k)
                               + s_w(x_j, t_{k+1})]

   For interior nodes j = 1..N-1 this is a constant 2x2 linear system per node
   (determinant ``1 + c1 dt/2 + c2 dt/2``), solved in closed form, vectorised.
2. *ODEs.* X and Y are advanced with the exact exponential for an input that is linear in
   time over the step (the boundary traces w(0,.) and z(1,.) interpolated linearly between
   t_k and t_{k+1}; X_input, Y_input either held or linear)::

       X' = e^{A0 dt} X + W0 g(t_k) + W1 g(t_{k+1}),  g = E0 w(0) + B0 U + X_input,
       W1 = dt phi2(A0 dt),  W0 = dt (phi1(A0 dt) - phi2(A0 dt)),
       phi1(a) = (e^a - 1)/a,  phi2(a) = (e^a - 1 - a)/a^2.

3. *Boundary nodes.* At x = 0 the unknowns (w_0', X') satisfy the trapezoid characteristic
   equation for w_0' (which contains z_0' = p w_0' + C0 X') and the exponential update of X,
   a 2x2 linear system solved in closed form; likewise (z_N', Y') at x = 1 with
   w_N' = q z_N' + C1 Y' + w1_injection. The boundary conditions therefore hold exactly at
   every node time.

Accuracy: every ingredient (trapezoid along characteristics, linear interpolation of the
boundary traces in the exponential integrator) has local truncation error O(dt^3) for
smooth data, so the scheme is second order in dt (and in dx = q1 dt) globally. With
c1 = c2 = 0 and no sources the interior update is a pure copy, so transport is exact to
the last bit.

Grid-scale caveat: for data that alternate in sign from node to node along a
characteristic (the Nyquist mode, Im s = pi/dt), the trapezoid average of z + w vanishes,
so -c (z + w) does not damp them: the one-step map has |mu| = 1 + O(dt^2) there instead of
the model's decay rate -(c1 + c2)/2 (see ``docs/open_loop_modes.md``; ~1e-10 1/s at
N = 2028). Smooth data hardly excite these modes.

Sources are rates (units of z per second). Each of ``z_source`` and ``w_source`` is
``None``, one array of shape (N+1,) held over the step (its spatial variation is still
integrated with the trapezoid rule along the characteristic), or a pair
``(s(t_k), s(t_{k+1}))`` of such arrays (second order in time for a time-varying source).
``X_input`` and ``Y_input`` are rates (units of X, Y per second): a float held over the
step or a pair ``(value at t_k, value at t_{k+1})``. ``w1_injection`` is the value added to
the boundary condition at x = 1 at time t_{k+1}.

Cost: O(N) per step, about 15 vectorised numpy operations plus scalar boundary algebra;
:class:`StepCoefficients` holds every exponential so that the hot loop does no ``expm``.
:class:`RowStepper` is the same step, bit for bit, for states kept as rows of two
preallocated buffers (the plant, the observer): one call of the compiled loop of
:mod:`dcv_control.core.characteristic_kernel` per row and step (one pass over the nodes).

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dcv_control.core import characteristic_kernel
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.model import ModelError, SandwichedSystem

__all__ = [
    "CFL_RELATIVE_TOLERANCE",
    "SPEED_RELATIVE_TOLERANCE",
    "DiscretisationError",
    "FloatArray",
    "RowStepper",
    "SandwichState",
    "ScalarInput",
    "SourceSpec",
    "StepCoefficients",
    "coefficients_for",
    "sandwich_step",
    "sandwich_step_into",
]

FloatArray = NDArray[np.float64]
#: A source on the nodes: one (N+1,) array held over the step, or a pair (at t_k, at t_{k+1}).
SourceSpec = FloatArray | tuple[FloatArray, FloatArray] | None
#: A scalar ODE input rate: held over the step, or a pair (at t_k, at t_{k+1}).
ScalarInput = float | tuple[float, float]

#: Largest allowed relative difference |q1 - q2| / q1 for the characteristic grid.
SPEED_RELATIVE_TOLERANCE = 1.0e-12
#: Largest allowed relative mismatch |q1 dt - dx| / dx.
CFL_RELATIVE_TOLERANCE = 1.0e-9


class DiscretisationError(ModelError):
    """The system or grid does not fit the characteristic-grid discretisation."""


@dataclass
class SandwichState:
    """State of the discretised sandwiched system at one node time.

    Attributes
    ----------
    X : proximal ODE state (for the DCV: crane velocity, m/s).
    Y : distal ODE state (payload velocity, m/s).
    z : (N+1,) rightward Riemann variable on the nodes x_j = j/N (m/s).
    w : (N+1,) leftward Riemann variable on the nodes (m/s).
    """

    X: float
    Y: float
    z: FloatArray
    w: FloatArray

    def copy(self) -> SandwichState:
        """A deep copy (new z, w arrays)."""
        return SandwichState(X=self.X, Y=self.Y, z=self.z.copy(), w=self.w.copy())


def _phi12(a: float) -> tuple[float, float]:
    """phi1(a) = (e^a - 1)/a and phi2(a) = (e^a - 1 - a)/a^2, accurate for small |a|."""
    if abs(a) < 1.0e-4:
        phi1 = 1.0 + a / 2.0 + a * a / 6.0 + a**3 / 24.0
        phi2 = 0.5 + a / 6.0 + a * a / 24.0 + a**3 / 120.0
        return phi1, phi2
    em1 = math.expm1(a)
    phi1 = em1 / a
    phi2 = (em1 - a) / (a * a)
    return phi1, phi2


@dataclass(frozen=True)
class StepCoefficients:
    """Precomputed scalars of one step of :func:`sandwich_step` (scalar case n = m = 1).

    Attributes
    ----------
    N : number of cells; arrays have N + 1 nodes.
    dt : step (s).
    p, q, C0, E0, B0, C1, B1 : plant coefficients as floats.
    a1, a2 : c1 dt / 2, c2 dt / 2 (trapezoid weights of the in-domain coupling).
    inv_det : 1 / (1 + a1 + a2), inverse determinant of the per-node implicit 2x2 system.
    half_dt : dt / 2 (source weight).
    eA0, W0_0, W1_0 : X update X' = eA0 X + W0_0 g(t_k) + W1_0 g(t_{k+1}).
    eA1, W0_1, W1_1 : Y update, same form.
    det0, det1 : determinants of the boundary 2x2 systems at x = 0 and x = 1.
    uncoupled : True if c1 = c2 = 0 (pure shift).
    """

    N: int
    dt: float
    p: float
    q: float
    C0: float
    E0: float
    B0: float
    C1: float
    B1: float
    a1: float
    a2: float
    inv_det: float
    half_dt: float
    eA0: float
    W0_0: float
    W1_0: float
    eA1: float
    W0_1: float
    W1_1: float
    det0: float
    det1: float
    uncoupled: bool

    @classmethod
    def from_system(cls, system: SandwichedSystem, grid: CharacteristicGrid) -> StepCoefficients:
        """Check the system/grid pair and precompute all step coefficients.

        Raises
        ------
        DiscretisationError
            If n != 1 or m != 1, if q1 != q2 (to ``SPEED_RELATIVE_TOLERANCE``), if
            q1 dt != dx (to ``CFL_RELATIVE_TOLERANCE``), or if N < 2.
        """
        if system.n != 1 or system.m != 1:
            raise DiscretisationError(
                f"the characteristic-grid step supports n = m = 1 only (got n = {system.n}, "
                f"m = {system.m})"
            )
        if abs(system.q1 - system.q2) > SPEED_RELATIVE_TOLERANCE * abs(system.q1):
            raise DiscretisationError(
                f"q1 = {system.q1!r} and q2 = {system.q2!r} must be equal (relative tolerance "
                f"{SPEED_RELATIVE_TOLERANCE:g}) for a shared characteristic grid"
            )
        if grid.N < 2:
            raise DiscretisationError(f"grid.N = {grid.N} must be at least 2")
        if abs(system.q1 * grid.dt - grid.dx) > CFL_RELATIVE_TOLERANCE * grid.dx:
            raise DiscretisationError(
                f"q1 dt = {system.q1 * grid.dt!r} must equal dx = {grid.dx!r} (relative "
                f"tolerance {CFL_RELATIVE_TOLERANCE:g}); build the grid from this system"
            )
        dt = float(grid.dt)
        a1 = 0.5 * system.c1 * dt
        a2 = 0.5 * system.c2 * dt
        det = 1.0 + a1 + a2
        A0 = float(system.A0[0, 0])
        A1 = float(system.A1[0, 0])
        eA0 = math.exp(A0 * dt)
        eA1 = math.exp(A1 * dt)
        p01, p02 = _phi12(A0 * dt)
        p11, p12 = _phi12(A1 * dt)
        W1_0, W0_0 = dt * p02, dt * (p01 - p02)
        W1_1, W0_1 = dt * p12, dt * (p11 - p12)
        p = float(system.p)
        q = float(system.q)
        C0 = float(system.C0[0, 0])
        E0 = float(system.E0[0, 0])
        B0 = float(system.B0[0, 0])
        C1 = float(system.C1[0, 0])
        B1 = float(system.B1[0, 0])
        det0 = (1.0 + a2 + a2 * p) + a2 * C0 * W1_0 * E0
        det1 = (1.0 + a1 + a1 * q) + a1 * C1 * W1_1 * B1
        for name, value in (("det0", det0), ("det1", det1)):
            if not (math.isfinite(value) and abs(value) > 1.0e-300):
                raise DiscretisationError(f"boundary system {name} = {value!r} is singular")
        return cls(
            N=int(grid.N),
            dt=dt,
            p=p,
            q=q,
            C0=C0,
            E0=E0,
            B0=B0,
            C1=C1,
            B1=B1,
            a1=a1,
            a2=a2,
            inv_det=1.0 / det,
            half_dt=0.5 * dt,
            eA0=eA0,
            W0_0=W0_0,
            W1_0=W1_0,
            eA1=eA1,
            W0_1=W0_1,
            W1_1=W1_1,
            det0=det0,
            det1=det1,
            uncoupled=(a1 == 0.0 and a2 == 0.0),
        )


_COEFF_CACHE: dict[tuple[int, int], tuple[SandwichedSystem, CharacteristicGrid, StepCoefficients]]
_COEFF_CACHE = {}
_COEFF_CACHE_SIZE = 16


def coefficients_for(system: SandwichedSystem, grid: CharacteristicGrid) -> StepCoefficients:
    """:meth:`StepCoefficients.from_system`, cached by the identity of (system, grid)."""
    key = (id(system), id(grid))
    hit = _COEFF_CACHE.get(key)
    if hit is not None and hit[0] is system and hit[1] is grid:
        return hit[2]
    coeffs = StepCoefficients.from_system(system, grid)
    if len(_COEFF_CACHE) >= _COEFF_CACHE_SIZE:
        _COEFF_CACHE.pop(next(iter(_COEFF_CACHE)))
    _COEFF_CACHE[key] = (system, grid, coeffs)
    return coeffs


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


class RowStepper:
    """:func:`sandwich_step_into` for states held as rows of two preallocated buffers.

    The hot-loop form of the step used by the plant and the observer. Each of the buffers
    ``a`` and ``b`` has shape (r, head + 2 (N + 1)), C-contiguous; row i holds ``head``
    leading entries (not touched), then z_0..z_N, then w_0..w_N. A step a -> b
    (direction 0) or b -> a (direction 1) of one row is one call of the compiled
    :func:`dcv_control.core.characteristic_kernel.characteristic_step` on views built once; its
    arithmetic is that of :func:`sandwich_step_into`, element by element and in the same
    order, so the results are bit-for-bit identical. Without numba the step falls back to
    :func:`sandwich_step_into` on the same views (same numbers, slower).

    Parameters
    ----------
    coeffs : step coefficients (N, a1, a2, boundary scalars).
    a, b : the two state buffers, float64, shape (r, head + 2 (N + 1)), C-contiguous.
    head : leading entries per row (e.g. 2 for a row [X, Y, z, w]).

    Raises
    ------
    DiscretisationError
        If a buffer has the wrong shape, dtype or layout.
    """

    def __init__(
        self, coeffs: StepCoefficients, a: FloatArray, b: FloatArray, *, head: int = 0
    ) -> None:
        co = coeffs
        N = co.N
        n1 = N + 1
        width = head + 2 * n1
        for arr in (a, b):
            if arr.dtype != np.float64 or not arr.flags.c_contiguous or arr.ndim != 2:
                raise DiscretisationError("RowStepper buffers must be 2-D C-contiguous float64")
        if a.shape != b.shape or a.shape[1] != width:
            raise DiscretisationError(
                f"RowStepper buffers have shapes {a.shape}, {b.shape}; expected (r, {width})"
            )
        self.coefficients = co
        self.rows = int(a.shape[0])
        self.head = head
        self.compiled = characteristic_kernel.AVAILABLE
        characteristic_kernel.warm_up()
        self._co = characteristic_kernel.kernel_coefficients(co)
        h = head
        bufs = (a, b)
        # per direction d (source bufs[d], target bufs[1 - d]) and row i: (z, w, z', w')
        self._views: list[list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]]] = [
            [
                (
                    bufs[d][i, h : h + n1],
                    bufs[d][i, h + n1 :],
                    bufs[1 - d][i, h : h + n1],
                    bufs[1 - d][i, h + n1 :],
                )
                for i in range(self.rows)
            ]
            for d in (0, 1)
        ]

    def step(
        self,
        d: int,
        row: int,
        X: float,
        Y: float,
        U: float,
        yi0: float = 0.0,
        yi1: float = 0.0,
        s_now: FloatArray | None = None,
        s_next: FloatArray | None = None,
        accumulate: FloatArray | None = None,
    ) -> tuple[float, float]:
        """One step of one row in direction d; returns (X', Y').

        ``X``, ``Y`` are the row's ODE states at t_k and ``U`` its force;
        ``(yi0, yi1)`` is the Y input rate at (t_k, t_{k+1}) (``Y_input``); ``s_now``,
        ``s_next`` are optional prescaled (times dt/2) node sources (N+1,) at t_k and
        t_{k+1}, the same for z and w (``z_source = w_source = (s_now, s_next)`` with
        ``sources_prescaled``). No X input and no w(1) injection. ``accumulate`` (N+1,)
        optionally receives ``+= z' + w'`` (a running sum of sigma).
        """
        z, w, zo, wo = self._views[d][row]
        shape = z.shape
        empty = characteristic_kernel.EMPTY
        if s_now is None or s_next is None:
            if s_now is not s_next:
                raise DiscretisationError("RowStepper.step: give both s_now and s_next, or neither")
            sources = (empty, empty)
        elif s_now.shape != shape:
            raise self._shape_error("s_now", s_now.shape)
        elif s_next.shape != shape:
            raise self._shape_error("s_next", s_next.shape)
        else:
            sources = (s_now, s_next)
        if accumulate is None:
            acc = empty
        elif accumulate.shape == shape:
            acc = accumulate
        else:
            raise self._shape_error("accumulate", accumulate.shape)
        if self.compiled:
            return characteristic_kernel.characteristic_step(
                z, w, zo, wo, *sources, acc, self._co, X, Y, U, yi0, yi1
            )
        src = None if s_now is None else sources
        X_new, Y_new = sandwich_step_into(
            SandwichState(X=X, Y=Y, z=z, w=w),
            U,
            self.coefficients,
            zo,
            wo,
            z_source=src,
            w_source=src,
            Y_input=(yi0, yi1),
            sources_prescaled=True,
        )
        if accumulate is not None:
            accumulate += zo + wo
        return X_new, Y_new

    def _shape_error(self, name: str, got: object) -> DiscretisationError:
        n1 = self.coefficients.N + 1
        return DiscretisationError(f"RowStepper.step: {name} has shape {got}, expected ({n1},)")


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
