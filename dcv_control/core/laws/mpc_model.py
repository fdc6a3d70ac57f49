"""The reduced prediction model of the ``mpc`` law: a modal truncation of the design model.

The design model is the package's own characteristic-grid step on a coarse grid of
``mpc.n_design`` cells (:func:`~dcv_control.core.step_map.one_step_map`: x = [X, Y, z, w,
e_b], the payload error e_b = b_L - b_set), built from the law's system: its inertia is
whatever the system gives (an added payload mass included). Its eigenvalues are sorted by
the modulus of their continuous-time rate |ln(lambda)| / dt_d (slowest first: the payload
position, the crane, the lowest cable modes) and the first ``mpc.modes`` kept (a complex
pair whole); the kept modes in real form give the coordinates xi = P x and the basis
x ~ V xi (P V = I). The MPC's state adds the law's force U, the crane position b0 and the
integral q of e_b:

    z = [xi, U, b0, q],  U' = v  (the force's rate v (N/s), held over a step: the force is
    piecewise linear, so a rate bound on v is the crane's rate limit),

composed over k coarse steps into one MPC step ``step`` = k dt_d. Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dcv_control.core.estimate import FloatArray
from dcv_control.core.laws.base import LawError
from dcv_control.core.model import SandwichedSystem
from dcv_control.core.step_map import one_step_map

__all__ = ["ReducedModel", "modal_basis", "reduced_model"]


@dataclass(frozen=True)
class ReducedModel:
    """The MPC's prediction model (module docstring).

    Attributes
    ----------
    A : (nz, nz) map of z = [xi, U, b0, q] over one MPC step.
    Bv : (nz,) response to a unit force rate (1 N/s) held over the step.
    P : (r, 2n + 5) coarse state -> modal coordinates xi.
    c_X, c_e : (nz,) rows giving the crane velocity X (m/s) and e_b (m) from z.
    n_cells : cells n of the coarse grid.
    step : the MPC step (s), a whole number of coarse steps.
    rates : (r,) continuous-time rates ln(lambda) / dt_d of the kept modes (1/s, complex).
    """

    A: FloatArray = field(repr=False)
    Bv: FloatArray = field(repr=False)
    P: FloatArray = field(repr=False)
    c_X: FloatArray = field(repr=False)
    c_e: FloatArray = field(repr=False)
    n_cells: int
    step: float
    rates: np.ndarray = field(repr=False)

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
    Ar: FloatArray, Br: FloatArray, cX: FloatArray, ce: FloatArray, dt: float
) -> tuple[FloatArray, FloatArray]:
    """One coarse step of z = [xi, U, b0, q] under a force rate v held over it: the force
    over the step is its mean U + v dt / 2; b0 and q by the trapezoid."""
    r = Ar.shape[0]
    nz = r + 3
    F = np.zeros((nz, nz))
    G = np.zeros(nz)
    F[:r, :r] = Ar
    F[:r, r] = Br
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
    if not 2 <= modes <= A.shape[0]:
        raise LawError(f"parameter mpc.modes = {modes} must lie in [2, {A.shape[0]}]")
    k = max(1, round(step / dt))
    if not math.isfinite(step) or step <= 0.0:
        raise LawError(f"parameter mpc.step = {step!r} s must be > 0")
    P, V, rates = modal_basis(A, dt, modes)
    Ar, Br = P @ A @ V, P @ B
    cX, ce = V[0, :], V[-1, :]
    F, G = _coarse_step(Ar, Br, cX, ce, dt)
    Ak = np.eye(F.shape[0])
    Bk = np.zeros(F.shape[0])
    for _ in range(k):
        Bk = F @ Bk + G
        Ak = F @ Ak
    r = P.shape[0]
    c_X = np.zeros(r + 3)
    c_X[:r] = cX
    c_e = np.zeros(r + 3)
    c_e[:r] = ce
    return ReducedModel(Ak, Bk, P, c_X, c_e, int(n_cells), k * dt, rates)
