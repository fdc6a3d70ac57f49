"""The reduced prediction model of the ``mpc`` law: a modal truncation of the design model.

The design model is the package's own characteristic-grid step on a coarse grid of
``mpc.n_design`` cells (:func:`~dcv_control.core.step_map.one_step_map`: x = [X, Y, z, w,
e_b], the payload error e_b = b_L - b_set), built from the law's system: its inertia is
whatever the system gives (an added payload mass included). Its eigenvalues are sorted by
the modulus of their continuous-time rate |ln(lambda)| / dt_d (slowest first: the payload
position, the crane, the lowest cable modes) and the first ``mpc.modes`` kept (a complex
pair whole); the kept modes in real form give the coordinates xi = P x and the basis
x ~ V xi (P V = I). The MPC's state adds the law's force U, the crane position b0 and the
integral q of e_b, the lateral load d (N per metre of cable) of a current, a force f (N)
on the crane besides U (constant) and the load's rate g (N/m/s, constant: a current that
strengthens steadily):

    z = [xi, U, b0, q, d, f, g],  U' = v,  d' = g  (the force's rate v (N/s), held over a
    step: the force is piecewise linear, so a rate bound on v is the crane's rate limit),

composed over k coarse steps into one MPC step ``step`` = k dt_d. The load d acts with the
shape of the design model's drag (``SandwichedSystem.extra``: uniform along the cable,
the payload's share by drag area), zero when the system states none. The coarse-step
modal model itself (Ar, Br, Bd over dt_d) is kept for the law's own filter
(:mod:`~dcv_control.core.laws.mpc_filter`). Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dcv_control.core.estimate import FloatArray
from dcv_control.core.laws.base import LawError
from dcv_control.core.model import SandwichedSystem
from dcv_control.core.step_map import coarse_coefficients, one_step_map

__all__ = ["ReducedModel", "load_response", "modal_basis", "reduced_model"]


@dataclass(frozen=True)
class ReducedModel:
    """The MPC's prediction model (module docstring).

    Attributes
    ----------
    A : (nz, nz) map of z = [xi, U, b0, q, d, f, g] over one MPC step.
    Bv : (nz,) response to a unit force rate (1 N/s) held over the step.
    P : (r, 2n + 5) coarse state -> modal coordinates xi.
    c_X, c_e : (nz,) rows giving the crane velocity X (m/s) and e_b (m) from z.
    n_cells : cells n of the coarse grid.
    step : the MPC step (s), a whole number of coarse steps.
    rates : (r,) continuous-time rates ln(lambda) / dt_d of the kept modes (1/s, complex).
    coarse : (r, r + 2) [Ar | Br | Bd], the modal map of one coarse step dt_d with the
        responses to a unit force (1 N) and a unit load (1 N/m) held over it.
    c_Y : (r,) row giving the payload velocity Y (m/s) from xi.
    c_D : (r,) row giving the cable's deflection b_L - b0 = L int_0^1 u_x dx (m) from xi
        (u_x = (w - z) / (2 c), the trapezoid on the coarse nodes).
    coarse_dt : dt_d (s).
    """

    A: FloatArray = field(repr=False)
    Bv: FloatArray = field(repr=False)
    P: FloatArray = field(repr=False)
    c_X: FloatArray = field(repr=False)
    c_e: FloatArray = field(repr=False)
    n_cells: int
    step: float
    rates: np.ndarray = field(repr=False)
    coarse: FloatArray = field(repr=False)
    c_Y: FloatArray = field(repr=False)
    c_D: FloatArray = field(repr=False)
    coarse_dt: float = 0.0

    @property
    def modes(self) -> int:
        """r, the modal coordinates kept."""
        return int(self.P.shape[0])

    @property
    def i_U(self) -> int:
        """Index of the force U in z."""
        return self.modes

    @property
    def i_b0(self) -> int:
        """Index of the crane position b0 in z."""
        return self.modes + 1

    @property
    def i_q(self) -> int:
        """Index of the integral q of e_b in z."""
        return self.modes + 2

    @property
    def i_d(self) -> int:
        """Index of the load d in z."""
        return self.modes + 3

    @property
    def i_f(self) -> int:
        """Index of the crane's other force f in z."""
        return self.modes + 4

    @property
    def i_g(self) -> int:
        """Index of the load's rate g in z."""
        return self.modes + 5


def modal_basis(A: FloatArray, dt: float, modes: int) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """(P, V, rates): the ``modes`` slowest modes of the map ``A`` (step ``dt``, s) in
    real form, P V = I; a complex pair is kept whole (so up to modes + 1 coordinates)."""
    lam, vecs = np.linalg.eig(A)
    left = np.linalg.inv(vecs)
    with np.errstate(divide="ignore"):
        rates = np.log(lam.astype(complex)) / dt
    order = np.argsort(np.abs(rates), kind="stable")
    cols: list[FloatArray] = []
    rows: list[FloatArray] = []
    kept: list[complex] = []
    for i in order:
        if len(cols) >= modes:
            break
        if lam[i].imag < -1e-12 * abs(lam[i]):
            continue  # the pair is taken with its upper member
        v, w = vecs[:, i], left[i, :]
        if abs(lam[i].imag) <= 1e-12 * abs(lam[i]):
            cols.append(v.real)
            rows.append(w.real)
            kept.append(rates[i])
        else:
            cols += [v.real, v.imag]
            rows += [2.0 * w.real, -2.0 * w.imag]
            kept += [rates[i], np.conj(rates[i])]
    V = np.column_stack(cols)
    P = np.vstack(rows)
    return P, V, np.array(kept)


def _coarse_step(
    Ar: FloatArray, Br: FloatArray, Bd: FloatArray, cX: FloatArray, ce: FloatArray, dt: float
) -> tuple[FloatArray, FloatArray]:
    """One coarse step of z = [xi, U, b0, q, d, f, g] under a force rate v held over it:
    the force over the step is its mean U + v dt / 2, the load its mean d + g dt / 2; b0
    and q by the trapezoid; f and g constant."""
    r = Ar.shape[0]
    nz = r + 6
    F = np.zeros((nz, nz))
    G = np.zeros(nz)
    F[:r, :r] = Ar
    F[:r, r] = Br
    F[:r, r + 3] = Bd
    F[:r, r + 4] = Br
    F[:r, r + 5] = 0.5 * dt * Bd
    F[r + 3, r + 3] = F[r + 4, r + 4] = F[r + 5, r + 5] = 1.0
    F[r + 3, r + 5] = dt
    G[:r] = 0.5 * dt * Br
    F[r, r] = 1.0
    G[r] = dt
    # b0' = b0 + dt/2 (X + X'), X = cX xi
    F[r + 1, :] = 0.5 * dt * (cX @ F[:r, :])
    F[r + 1, :r] += 0.5 * dt * cX
    F[r + 1, r + 1] += 1.0
    G[r + 1] = 0.5 * dt * float(cX @ G[:r])
    # q' = q + dt/2 (e + e'), e = ce xi
    F[r + 2, :] = 0.5 * dt * (ce @ F[:r, :])
    F[r + 2, :r] += 0.5 * dt * ce
    F[r + 2, r + 2] += 1.0
    G[r + 2] = 0.5 * dt * float(ce @ G[:r])
    return F, G


def reduced_model(system: SandwichedSystem, n_cells: int, modes: int, step: float) -> ReducedModel:
    """The reduced model of ``system`` (module docstring).

    Raises
    ------
    LawError
        Naming ``mpc.modes`` or ``mpc.step`` when they do not fit the coarse model.
    """
    A, B, dt = one_step_map(system, n_cells)
    Bload = load_response(system, n_cells)
    if not 2 <= modes <= A.shape[0]:
        raise LawError(f"parameter mpc.modes = {modes} must lie in [2, {A.shape[0]}]")
    k = max(1, round(step / dt))
    if not math.isfinite(step) or step <= 0.0:
        raise LawError(f"parameter mpc.step = {step!r} s must be > 0")
    P, V, rates = modal_basis(A, dt, modes)
    Ar, Br, Bd = P @ A @ V, P @ B, P @ Bload
    cX, ce = V[0, :], V[-1, :]
    F, G = _coarse_step(Ar, Br, Bd, cX, ce, dt)
    Ak = np.eye(F.shape[0])
    Bk = np.zeros(F.shape[0])
    for _ in range(k):
        Bk = F @ Bk + G
        Ak = F @ Ak
    r = P.shape[0]
    c_X = np.zeros(r + 6)
    c_X[:r] = cX
    c_e = np.zeros(r + 6)
    c_e[:r] = ce
    coarse = np.column_stack([Ar, Br, Bd])
    return ReducedModel(
        Ak, Bk, P, c_X, c_e, int(n_cells), k * dt, rates, coarse, V[1, :].copy(),
        _deflection_row(system, n_cells) @ V, dt,
    )  # fmt: skip


def _deflection_row(system: SandwichedSystem, n_cells: int) -> FloatArray:
    """(2n + 5,) the row of x = [X, Y, z, w, e_b] giving L int_0^1 (w - z) / (2 c) dx."""
    n1 = n_cells + 1
    weights = np.full(n1, 1.0 / n_cells)
    weights[[0, -1]] *= 0.5
    scale = 1.0 / (2.0 * system.q1)  # L / (2 c), c = q1 L
    row = np.zeros(2 * n1 + 3)
    row[2 : 2 + n1] = -scale * weights
    row[2 + n1 : 2 + 2 * n1] = scale * weights
    return row


def load_response(system: SandwichedSystem, n_cells: int) -> FloatArray:
    """(2n + 5,) the response of x = [X, Y, z, w, e_b] over one coarse step (zero state, no
    force) to a unit lateral load (1 N per metre of cable, the shape of
    ``system.extra``) held over the step; zero when the system states no load shape."""
    from dcv_control.core.discretisation import SandwichState, sandwich_step_into

    n1 = n_cells + 1
    out = np.zeros(2 * n1 + 3)
    cable = float(system.extra.get("load_cable_accel", 0.0))
    payload = float(system.extra.get("load_payload_accel", 0.0))
    if cable == 0.0 and payload == 0.0:
        return out
    co, dt = coarse_coefficients(system, n_cells)
    zero = SandwichState(X=0.0, Y=0.0, z=np.zeros(n1), w=np.zeros(n1))
    zo, wo = np.empty(n1), np.empty(n1)
    src = np.full(n1, cable)
    X, Y = sandwich_step_into(
        zero, 0.0, co, zo, wo, z_source=(src, src), w_source=(src, src), Y_input=(payload, payload)
    )
    out[: 2 * n1 + 2] = np.concatenate([[X, Y], zo, wo])
    out[-1] = 0.5 * dt * Y  # e_b by the trapezoid, as one_step_map
    return out
