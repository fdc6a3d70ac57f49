"""A general sandwiched system (``eq:plant1``-``eq:plant7``) and Assumptions 1-4 for vectors.

The plant on the normalised domain x in [0, 1]::

    X'(t)   = A0 X + E0 w(0,t) + B0 U(t)          X in R^n, U scalar
    z(0,t)  = p w(0,t) + C0 X(t)
    z_t     = -q1 z_x - c1 (z + w)
    w_t     =  q2 w_x - c2 (z + w)
    w(1,t)  = q z(1,t) + C1 Y(t)
    Y'(t)   = A1 Y + B1 z(1,t)                    Y in R^m
    y_out   = C1 Y(t - tau)

Shapes (the paper's Section 2): A0 (n, n), E0 (n, 1), B0 (n, 1), C0 (1, n), A1 (m, m),
B1 (m, 1), C1 (1, m); the PDE pair (z, w), the input U and the output are scalar.

Assumptions as the paper states them (its numbering):

1. ``|p q| < exp(c1/q1 + c2/q2)`` and ``q != 0``.
2. (A0, B0), (A1, B1) stabilisable and (A0, C0), (A1, C1) detectable: the PBH test,
   ``rank [sI - A, B] = n`` (``rank [sI - A; C] = n``) at every eigenvalue s of A with
   Re s >= 0.
3. ``det [[sI - A0, B0], [C0, 0]] != 0`` for Re s >= 0. For a single input and output this
   determinant is ``-C0 adj(sI - A0) B0``: it vanishes identically when every Markov
   parameter ``C0 A0^k B0`` (k < n) is zero, and otherwise at the invariant zeros (the finite
   generalised eigenvalues of the Rosenbrock pencil).
4. The same for (C1 e^{-tau A1}, A1, B1).

Every failure raises :class:`dcv_control.core.model.AssumptionError` naming the
assumption, the matrices and the condition. Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from dcv_control.core.model import (
    AssumptionError,
    ModelError,
    PayloadSign,
    PhysicalParameters,
    SandwichedSystem,
    check_assumption_1,
    invariant_zeros,
    sandwiched_system,
)

__all__ = [
    "AXIS_TOLERANCE",
    "MATRIX_ROLES",
    "AssumptionReport",
    "FloatArray",
    "GeneralSystem",
    "SystemShapeError",
    "check_system",
    "markov_parameters",
    "pbh_failures",
    "relative_degree",
    "transfer_zeros",
]

FloatArray = NDArray[np.float64]

#: Re s >= -AXIS_TOLERANCE * (1 + |s|) counts as the closed right half-plane (rounding of
#: eigenvalues and generalised eigenvalues computed in double precision).
AXIS_TOLERANCE = 1.0e-10

#: name -> (role, rows, cols) with rows/cols "n", "m" or 1.
MATRIX_ROLES: dict[str, tuple[str, str | int, str | int]] = {
    "A0": ("the proximal ODE's state matrix", "n", "n"),
    "E0": ("the PDE input of the proximal ODE (w(0,t))", "n", 1),
    "B0": ("the control input matrix", "n", 1),
    "C0": ("the proximal ODE's output into z(0,t)", 1, "n"),
    "A1": ("the distal ODE's state matrix", "m", "m"),
    "B1": ("the PDE input of the distal ODE (z(1,t))", "m", 1),
    "C1": ("the distal ODE's output (into w(1,t) and y_out)", 1, "m"),
}


class SystemShapeError(ModelError):
    """A matrix of a general system has the wrong shape or a non-finite entry."""


def _coerce(name: str, value: ArrayLike, dims: dict[str, int]) -> FloatArray:
    """The matrix ``name`` as a float (rows, cols) array, 1-D vectors oriented by role."""
    role, r, c = MATRIX_ROLES[name]
    rows = dims[r] if isinstance(r, str) else r
    cols = dims[c] if isinstance(c, str) else c
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise SystemShapeError(f"{name} ({role}) must be a numeric matrix: {exc}") from exc
    if arr.ndim == 1:  # a vector given flat: a column for (k, 1), a row for (1, k)
        arr = arr.reshape((-1, 1) if cols == 1 else (1, -1))
    elif arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.shape != (rows, cols):
        raise SystemShapeError(
            f"{name} ({role}) has shape {arr.shape}, expected ({r}, {c}) = ({rows}, {cols}) "
            f"with n = {dims['n']}, m = {dims['m']}"
        )
    if not np.all(np.isfinite(arr)):
        raise SystemShapeError(f"{name} ({role}) = {arr.tolist()} must be finite")
    return arr


def _state_dimension(name: str, value: ArrayLike) -> int:
    arr = np.array(value, dtype=np.float64, ndmin=2)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.shape[0] < 1:
        raise SystemShapeError(
            f"{name} ({MATRIX_ROLES[name][0]}) has shape {arr.shape}, expected a square "
            "(k, k) matrix with k >= 1"
        )
    return int(arr.shape[0])


@dataclass(frozen=True)
class GeneralSystem:
    """Coefficients of ``eq:plant1``-``eq:plant7`` with X in R^n, Y in R^m.

    Attributes
    ----------
    A0, E0, B0, C0 : proximal ODE, shapes (n, n), (n, 1), (n, 1), (1, n).
    A1, B1, C1 : distal ODE, shapes (m, m), (m, 1), (1, m).
    p, q : boundary reflections at x = 0 and x = 1 (dimensionless).
    q1, q2 : transport speeds (1/s, on the normalised domain).
    c1, c2 : in-domain couplings (1/s).
    tau : sensor delay (s).
    length : the physical length (m) of the normalised domain x in [0, 1] (the domain).
    name : a label (files, reports).

    Matrices are accepted as nested lists; a vector may be given flat (a column for E0,
    B0, B1, a row for C0, C1). n is read from A0 and m from A1.

    Raises
    ------
    SystemShapeError
        Naming the matrix, its role and the expected shape.
    ModelError
        For a non-positive speed or length, a negative delay or a non-finite scalar.
    """

    A0: FloatArray
    E0: FloatArray
    B0: FloatArray
    C0: FloatArray
    A1: FloatArray
    B1: FloatArray
    C1: FloatArray
    p: float
    q: float
    q1: float
    q2: float
    c1: float
    c2: float
    tau: float
    length: float = 1.0
    name: str = "system"

    def __post_init__(self) -> None:
        dims = {"n": _state_dimension("A0", self.A0), "m": _state_dimension("A1", self.A1)}
        for key in MATRIX_ROLES:
            object.__setattr__(self, key, _coerce(key, getattr(self, key), dims))
        for key in ("p", "q", "q1", "q2", "c1", "c2", "tau", "length"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise ModelError(f"{key} = {value!r} must be a number")
            if not math.isfinite(float(value)):
                raise ModelError(f"{key} = {value!r} must be finite")
            object.__setattr__(self, key, float(value))
        for key in ("q1", "q2", "length"):
            if getattr(self, key) <= 0.0:
                raise ModelError(f"{key} = {getattr(self, key)!r} must be positive")
        if self.tau < 0.0:
            raise ModelError(f"tau = {self.tau!r} s must be non-negative")

    @property
    def n(self) -> int:
        """Dimension of the proximal ODE X."""
        return int(self.A0.shape[0])

    @property
    def m(self) -> int:
        """Dimension of the distal ODE Y."""
        return int(self.A1.shape[0])

    def sandwiched(self) -> SandwichedSystem:
        """The same coefficients as a :class:`dcv_control.core.model.SandwichedSystem` (the
        type the observer-kernel solver and the model checks take)."""
        return SandwichedSystem(
            A0=self.A0,
            E0=self.E0,
            B0=self.B0,
            C0=self.C0,
            p=self.p,
            q1=self.q1,
            q2=self.q2,
            c1=self.c1,
            c2=self.c2,
            q=self.q,
            A1=self.A1,
            B1=self.B1,
            C1=self.C1,
            tau=self.tau,
            length=self.length,
        )

    @classmethod
    def from_sandwiched(cls, s: SandwichedSystem, name: str = "system") -> GeneralSystem:
        """A general system with the coefficients of ``s``."""
        return cls(
            A0=s.A0,
            E0=s.E0,
            B0=s.B0,
            C0=s.C0,
            A1=s.A1,
            B1=s.B1,
            C1=s.C1,
            p=s.p,
            q=s.q,
            q1=s.q1,
            q2=s.q2,
            c1=s.c1,
            c2=s.c2,
            tau=s.tau,
            length=s.length,
            name=name,
        )

    @classmethod
    def dcv(
        cls,
        phys: PhysicalParameters | None = None,
        tau: float = 0.1,
        payload_sign: PayloadSign = "paper",
    ) -> GeneralSystem:
        """The DCV of Section 6 (n = m = 1): :func:`dcv_control.core.model.sandwiched_system`."""
        s = sandwiched_system(phys or PhysicalParameters(), tau, payload_sign)
        return cls.from_sandwiched(s, name=f"dcv-{payload_sign}")


def pbh_failures(a: FloatArray, b: FloatArray, *, dual: bool) -> list[tuple[complex, int]]:
    """Eigenvalues s of ``a`` with Re s >= 0 where the PBH matrix loses rank.

    Parameters
    ----------
    a : (k, k) state matrix.
    b : (k, r) input matrix (controllability) or (r, k) output matrix (``dual=True``,
        observability: the test is run on the transposes).

    Returns
    -------
    list of (s, rank of [sI - a, b]) with rank < k.
    """
    k = a.shape[0]
    mat_a, mat_b = (a.T, b.T) if dual else (a, b)
    scale = max(1.0, float(np.linalg.norm(a, 2)), float(np.linalg.norm(b, 2)))
    bad = []
    for s in np.linalg.eigvals(mat_a):
        if s.real < -AXIS_TOLERANCE * (1.0 + abs(s)):
            continue
        pbh = np.hstack([s * np.eye(k) - mat_a, mat_b])
        sv = np.linalg.svd(pbh, compute_uv=False)
        rank = int(np.sum(sv > 1.0e-10 * scale))
        if rank < k:
            bad.append((complex(s), rank))
    return bad


def markov_parameters(a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
    """c a^k b for k = 0 .. n-1 (the SISO transfer function's Markov parameters)."""
    out = np.empty(a.shape[0])
    v = b[:, 0].copy()
    for k in range(a.shape[0]):
        out[k] = float(c[0] @ v)
        v = a @ v
    return out


def relative_degree(a: FloatArray, b: FloatArray, c: FloatArray) -> int | None:
    """Smallest r >= 1 with c a^{r-1} b != 0 (relative to the scale of a, b, c); None if
    the transfer function c (sI - a)^-1 b vanishes identically."""
    mk = markov_parameters(a, b, c)
    na = max(1.0, float(np.linalg.norm(a, 2)))
    scale = float(np.linalg.norm(b)) * float(np.linalg.norm(c))
    for k, value in enumerate(mk):
        if abs(value) > 1.0e-12 * scale * na**k:
            return k + 1
    return None


def transfer_zeros(a: FloatArray, b: FloatArray, c: FloatArray) -> NDArray[np.complex128] | None:
    """Zeros of det [[sI - a, b], [c, 0]]: None if it vanishes for every s, else the
    invariant zeros (the n - r finite generalised eigenvalues of the Rosenbrock pencil,
    r the relative degree)."""
    rd = relative_degree(a, b, c)
    if rd is None:
        return None
    zeros = invariant_zeros(a, b, c)
    # exactly n - r zeros are finite; rounding can return the infinite ones as huge numbers
    keep = np.argsort(np.abs(zeros))[: a.shape[0] - rd]
    return np.asarray(zeros[keep], dtype=np.complex128)


@dataclass(frozen=True)
class AssumptionReport:
    """What :func:`check_system` found (all assumptions hold when it is returned).

    Attributes
    ----------
    pq_margin : exp(c1/q1 + c2/q2) - |p q| (> 0).
    zeros0 : invariant zeros of (C0, A0, B0) (all Re < 0).
    zeros1 : invariant zeros of (C1 e^{-tau A1}, A1, B1) (all Re < 0).
    relative_degree0 : relative degree of W(s) = C0 (sI - A0)^-1 B0.
    relative_degree1 : relative degree of C1 e^{-tau A1} (sI - A1)^-1 B1.
    """

    pq_margin: float
    zeros0: NDArray[np.complex128]
    zeros1: NDArray[np.complex128]
    relative_degree0: int
    relative_degree1: int


def _fmt(v: complex) -> str:
    """A complex number as 6 significant digits (its real part alone when it is real)."""
    v = complex(v)
    return f"{v.real:.6g}" if abs(v.imag) <= 1e-12 * (1.0 + abs(v)) else f"{v:.6g}"


def _in_closed_rhp(z: NDArray[np.complex128]) -> NDArray[np.complex128]:
    return z[z.real >= -AXIS_TOLERANCE * (1.0 + np.abs(z))]


def _check_zeros(
    label: str, names: tuple[str, str, str], a: FloatArray, b: FloatArray, c: FloatArray
) -> int:
    zeros = transfer_zeros(a, b, c)
    if zeros is None:
        raise AssumptionError(
            f"{label}: det([[sI - {names[1]}, {names[2]}], [{names[0]}, 0]]) vanishes for every "
            f"s: every Markov parameter {names[0]} {names[1]}^k {names[2]} (k < {a.shape[0]}) "
            "is zero (the transfer function is identically zero)"
        )
    bad = _in_closed_rhp(zeros)
    if bad.size:
        raise AssumptionError(
            f"{label}: det([[sI - {names[1]}, {names[2]}], [{names[0]}, 0]]) = 0 at "
            f"s = {', '.join(_fmt(v) for v in bad)} with Re(s) >= 0 (invariant zeros of "
            f"({names[0]}, {names[1]}, {names[2]}) must lie in the open left half-plane)"
        )
    rd = relative_degree(a, b, c)
    assert rd is not None
    return rd


def check_system(system: GeneralSystem) -> AssumptionReport:
    """Check Assumptions 1-4 as the paper states them for vectors.

    Returns
    -------
    AssumptionReport

    Raises
    ------
    AssumptionError
        Naming the assumption, the matrices and the condition that fails.
    """
    s = system
    bound = check_assumption_1(s.p, s.q, s.q1, s.q2, s.c1, s.c2)
    for label, a, b, dual in (
        ("(A0, B0) stabilisable: rank [sI - A0, B0]", s.A0, s.B0, False),
        ("(A1, B1) stabilisable: rank [sI - A1, B1]", s.A1, s.B1, False),
        ("(A0, C0) detectable: rank [sI - A0; C0]", s.A0, s.C0, True),
        ("(A1, C1) detectable: rank [sI - A1; C1]", s.A1, s.C1, True),
    ):
        bad = pbh_failures(a, b, dual=dual)
        if bad:
            lam, rank = bad[0]
            raise AssumptionError(
                f"Assumption 2: {label} = {rank} < {a.shape[0]} at the eigenvalue "
                f"s = {_fmt(lam)} (Re s >= 0)"
            )
    rd0 = _check_zeros("Assumption 3", ("C0", "A0", "B0"), s.A0, s.B0, s.C0)
    c1d = s.C1 @ scipy.linalg.expm(-s.tau * s.A1)
    rd1 = _check_zeros("Assumption 4", ("C1 e^(-tau A1)", "A1", "B1"), s.A1, s.B1, c1d)
    zeros0 = transfer_zeros(s.A0, s.B0, s.C0)
    zeros1 = transfer_zeros(s.A1, s.B1, c1d)
    assert zeros0 is not None and zeros1 is not None
    return AssumptionReport(
        pq_margin=bound - abs(s.p * s.q),
        zeros0=zeros0,
        zeros1=zeros1,
        relative_degree0=rd0,
        relative_degree1=rd1,
    )
