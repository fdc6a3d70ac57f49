"""DCV model layer: Table 1 of Wang & Krstic -> coefficients of the sandwiched system.

The paper's plant (``eq:plant1``-``eq:plant7``) on the normalised domain x in [0, 1]::

    X'(t)   = A0 X + E0 w(0,t) + B0 U(t)
    z(0,t)  = p w(0,t) + C0 X(t)
    z_t     = -q1 z_x - c1 (z + w)
    w_t     =  q2 w_x - c2 (z + w)
    w(1,t)  = q z(1,t) + C1 Y(t)
    Y'(t)   = A1 Y + B1 z(1,t)
    y_out   = C1 Y(t - tau)

For the DCV (Section 6, ``eq:5.1``-``eq:5.5``) the Riemann variables are
``z = u_t - c u_x`` and ``w = u_t + c u_x`` with the wave speed ``c = sqrt(T0/rho)``;
X is the crane velocity, Y the payload velocity. On the normalised domain the
transport speeds are ``q1 = q2 = c / L`` (1/s), and ``c1 = c2 = d_c / (2 rho)``.

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "DEFAULT_GAINS",
    "PAPER_GAINS",
    "PAPER_PAYLOAD_VELOCITY_AT_START",
    "PAYLOAD_SIGNS",
    "PAYLOAD_TOLERANCE_M",
    "AssumptionError",
    "DerivedConstants",
    "DesignMatrices",
    "FloatArray",
    "GainError",
    "Gains",
    "KernelError",
    "ModelError",
    "PayloadSign",
    "PhysicalParameters",
    "SandwichedSystem",
    "check_assumption_1",
    "check_assumptions",
    "derived_constants",
    "design_matrices",
    "expm",
    "invariant_zeros",
    "sandwiched_system",
    "scalar_gain_bounds",
    "validate_design",
]

FloatArray = NDArray[np.float64]
PayloadSign = Literal["paper", "passive"]
PAYLOAD_SIGNS: tuple[PayloadSign, ...] = ("paper", "passive")


class ModelError(ValueError):
    """A model parameter or gain is outside the range the design allows."""


class KernelError(ModelError):
    """The system, gains or grid size are outside what a kernel solver supports, or its
    kernels are not accurate enough (observer and controller kernels alike)."""


class AssumptionError(ModelError):
    """One of the paper's Assumptions 1-4 does not hold."""


class GainError(ModelError):
    """A gain makes one of Abar0, Abar1, Ahat0, Ahat1 non-Hurwitz."""


@dataclass(frozen=True)
class PhysicalParameters:
    """Table 1 of the paper (SI units).

    Attributes
    ----------
    L : cable length (m).
    R_D : cable diameter (m).
    E : cable effective Young's modulus (N/m^2); not used by the linear model.
    rho : cable linear density (kg/m).
    M0 : crane mass (kg).
    ML : payload mass (kg).
    g : gravitational acceleration (m/s^2).
    d_c : cable material damping (N s/m^2, per unit length).
    h_c : payload (cylinder) height (m).
    D_c : payload (cylinder) diameter (m).
    d_L : payload damping (N s/m).
    d0 : crane damping (N s/m).
    rho_s : seawater density (kg/m^3).
    added_mass : the cable's normal added-mass coefficient Ca (-): the design model's
        lateral inertia per length is rho + Ca rho_s pi R_D^2 / 4 (0 = the paper's rho).
    payload_added_mass : the payload's added-mass coefficient (-): its lateral inertia is
        ML + Ca_L rho_s pi/4 D_c^2 h_c (0 = the paper's ML). Neither changes the tension.
    drag_speed : the relative flow speed v_d (m/s) about which the model linearises the
        quadratic (Morison) drag f = -1/2 rho_s C_d A |v| v: its slope rho_s C_d A v_d
        adds a linear damping, rho_s drag_cd R_D v_d per length to d_c and
        rho_s payload_drag_cd D_c h_c v_d to d_L (0 = the paper: no drag). In a steady
        current v_d is the current speed (the exact slope); in still water a speed near
        the motion's velocity amplitude (docs/crane.md).
    drag_cd : the cable's normal drag coefficient of that linearisation (-).
    payload_drag_cd : the payload's drag coefficient on its side area D_c h_c (-).
    """

    L: float = 1000.0
    R_D: float = 0.2
    E: float = 4.0e9
    rho: float = 8.02
    M0: float = 1.0e6
    ML: float = 4.0e5
    g: float = 9.8
    d_c: float = 0.5
    h_c: float = 10.0
    D_c: float = 5.0
    d_L: float = 2.0e5
    d0: float = 8.0e5
    rho_s: float = 1024.0
    added_mass: float = 0.0
    payload_added_mass: float = 0.0
    drag_speed: float = 0.0
    drag_cd: float = 1.2
    payload_drag_cd: float = 1.0

    @property
    def cable_damping(self) -> float:
        """The model's transverse cable damping per length (N s/m^2): d_c plus the
        linearised drag rho_s drag_cd R_D drag_speed."""
        return self.d_c + self.rho_s * self.drag_cd * self.R_D * self.drag_speed

    @property
    def payload_damping(self) -> float:
        """The model's payload damping (N s/m): d_L plus the linearised drag
        rho_s payload_drag_cd D_c h_c drag_speed."""
        return self.d_L + self.rho_s * self.payload_drag_cd * self.D_c * self.h_c * self.drag_speed

    @property
    def lateral_density(self) -> float:
        """The cable's lateral inertia per length (kg/m): rho plus its added mass."""
        return self.rho + self.added_mass * self.rho_s * math.pi * self.R_D**2 / 4.0

    @property
    def payload_inertia(self) -> float:
        """The payload's lateral inertia (kg): ML plus its added mass."""
        volume = math.pi / 4.0 * self.D_c**2 * self.h_c
        return self.ML + self.payload_added_mass * self.rho_s * volume

    def __post_init__(self) -> None:
        for name in ("L", "R_D", "E", "rho", "M0", "ML", "g", "h_c", "D_c", "rho_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ModelError(f"{name} = {value!r} must be a finite positive number")
        for name in (
            "d_c", "d_L", "d0", "added_mass", "payload_added_mass",
            "drag_speed", "drag_cd", "payload_drag_cd",
        ):  # fmt: skip
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ModelError(f"{name} = {value!r} must be a finite non-negative number")


@dataclass(frozen=True)
class DerivedConstants:
    """Constants derived from Table 1.

    Attributes
    ----------
    buoyancy : F_b = pi/4 D_c^2 h_c rho_s g (N).
    T0 : static tension T0 = ML g - F_b (N).
    wave_speed : c = sqrt(T0 / rho_lat) (m/s), rho_lat = rho + its added mass
        (``PhysicalParameters.lateral_density``; rho itself by default).
    impedance : sqrt(T0 rho_lat) (N s/m), the cable's characteristic impedance.
    c1, c2 : in-domain coupling d_c / (2 rho_lat) (1/s).
    travel_time : L / c (s), one-way wave travel time along the cable.
    """

    buoyancy: float
    T0: float
    wave_speed: float
    impedance: float
    c1: float
    c2: float
    travel_time: float


def derived_constants(phys: PhysicalParameters) -> DerivedConstants:
    """Buoyancy, static tension, wave speed, impedance and couplings from Table 1.

    Raises
    ------
    ModelError
        If the payload is not heavy enough to keep the cable in tension (T0 <= 0).
    """
    buoyancy = math.pi / 4.0 * phys.D_c**2 * phys.h_c * phys.rho_s * phys.g
    T0 = phys.ML * phys.g - buoyancy
    if T0 <= 0.0:
        raise ModelError(
            f"static tension T0 = ML g - F_b = {T0:.6g} N must be positive "
            f"(ML = {phys.ML:g} kg is lighter than its buoyancy {buoyancy:.6g} N)"
        )
    rho = phys.lateral_density  # rho + 0.0 = rho exactly without added mass
    c = math.sqrt(T0 / rho)
    c1 = phys.cable_damping / (2.0 * rho)  # d_c + 0.0 = d_c exactly without drag
    return DerivedConstants(
        buoyancy=buoyancy,
        T0=T0,
        wave_speed=c,
        impedance=math.sqrt(T0 * rho),
        c1=c1,
        c2=c1,
        travel_time=phys.L / c,
    )


def _matrix(value: float | FloatArray, rows: int, cols: int, name: str) -> FloatArray:
    arr = np.array(value, dtype=np.float64, ndmin=2)
    if arr.shape != (rows, cols):
        raise ModelError(f"{name} has shape {arr.shape}, expected ({rows}, {cols})")
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"{name} = {arr.tolist()} must be finite")
    return arr


@dataclass(frozen=True)
class SandwichedSystem:
    """Coefficients of the ODE-PDE-ODE system ``eq:plant1``-``eq:plant7`` on x in [0, 1].

    Shapes: A0 (n, n), E0 (n, 1), B0 (n, 1), C0 (1, n), A1 (m, m), B1 (m, 1),
    C1 (1, m). q1, q2, c1, c2 in 1/s; tau in s. ``length`` (m) maps the
    normalised x to the physical depth ``x L``; ``payload_sign`` records which
    sign of the cable force on the payload was used (see :func:`sandwiched_system`);
    ``extra`` holds what a design may need beyond the coefficients (the DCV's: the shape
    of a current's load, ``load_cable_accel`` and ``load_payload_accel``, m/s^2 per N/m).
    """

    A0: FloatArray
    E0: FloatArray
    B0: FloatArray
    C0: FloatArray
    p: float
    q1: float
    q2: float
    c1: float
    c2: float
    q: float
    A1: FloatArray
    B1: FloatArray
    C1: FloatArray
    tau: float
    length: float = 1.0
    payload_sign: PayloadSign = "paper"
    extra: dict[str, float] = field(default_factory=dict, compare=False)

    @property
    def n(self) -> int:
        """Dimension of the proximal ODE X."""
        return int(self.A0.shape[0])

    @property
    def m(self) -> int:
        """Dimension of the distal ODE Y."""
        return int(self.A1.shape[0])

    def __post_init__(self) -> None:
        n = np.asarray(self.A0).shape[0]
        m = np.asarray(self.A1).shape[0]
        object.__setattr__(self, "A0", _matrix(self.A0, n, n, "A0"))
        object.__setattr__(self, "E0", _matrix(self.E0, n, 1, "E0"))
        object.__setattr__(self, "B0", _matrix(self.B0, n, 1, "B0"))
        object.__setattr__(self, "C0", _matrix(self.C0, 1, n, "C0"))
        object.__setattr__(self, "A1", _matrix(self.A1, m, m, "A1"))
        object.__setattr__(self, "B1", _matrix(self.B1, m, 1, "B1"))
        object.__setattr__(self, "C1", _matrix(self.C1, 1, m, "C1"))
        for name in ("q1", "q2"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ModelError(f"{name} = {value!r} must be a positive transport speed")
        for name in ("p", "q", "c1", "c2"):
            if not math.isfinite(getattr(self, name)):
                raise ModelError(f"{name} = {getattr(self, name)!r} must be finite")
        if not (math.isfinite(self.tau) and self.tau >= 0.0):
            raise ModelError(f"tau = {self.tau!r} s must be finite and non-negative")


def sandwiched_system(
    phys: PhysicalParameters, tau: float, payload_sign: PayloadSign = "paper"
) -> SandwichedSystem:
    """The DCV's sandwiched-system coefficients (``eq:ABC0``, ``eq:ABC1``).

    Parameters
    ----------
    phys : Table 1.
    tau : sensor delay (s).
    payload_sign : ``"paper"`` uses ``eq:5.5`` as printed,
        ``M_L b_L'' = -d_L b_L' + T0 u_x(L) + f_L``, which gives
        ``A1 = (-d_L + sqrt(T0 rho)) / M_L``, ``B1 = -sqrt(T0 rho) / M_L``.
        ``"passive"`` uses the physical sign of a hanging cable, ``-T0 u_x(L)``,
        which gives ``A1 = (-d_L - sqrt(T0 rho)) / M_L``, ``B1 = +sqrt(T0 rho) / M_L``.

    With ``z(L) = Y - c u_x(L)`` and ``w(L) = Y + c u_x(L)``: ``p = q = -1`` and
    ``C0 = C1 = 2`` in both cases.
    """
    if payload_sign not in PAYLOAD_SIGNS:
        raise ModelError(f"payload_sign = {payload_sign!r} must be one of {PAYLOAD_SIGNS}")
    d = derived_constants(phys)
    imp = d.impedance
    ML = phys.payload_inertia  # ML + 0.0 = ML exactly without added mass
    sign = 1.0 if payload_sign == "paper" else -1.0
    return SandwichedSystem(
        extra=_load_shape(phys),
        A0=np.array([[(-phys.d0 - imp) / phys.M0]]),
        E0=np.array([[imp / phys.M0]]),
        B0=np.array([[1.0 / phys.M0]]),
        C0=np.array([[2.0]]),
        p=-1.0,
        q1=d.wave_speed / phys.L,
        q2=d.wave_speed / phys.L,
        c1=d.c1,
        c2=d.c2,
        q=-1.0,
        A1=np.array([[(-phys.payload_damping + sign * imp) / ML]]),
        B1=np.array([[-sign * imp / ML]]),
        C1=np.array([[2.0]]),
        tau=float(tau),
        length=phys.L,
        payload_sign=payload_sign,
    )


def _load_shape(phys: PhysicalParameters) -> dict[str, float]:
    """The accelerations (m/s^2) a steady lateral load of 1 N per metre of cable gives the
    cable (``load_cable_accel`` = 1 / rho_lat) and, with the payload's share of the same
    flow (drag areas payload_drag_cd D_c h_c against drag_cd R_D per metre), the payload
    (``load_payload_accel``): the shape of a current's drag, uniform with depth."""
    ratio = 0.0
    if phys.drag_cd > 0.0:
        ratio = phys.payload_drag_cd * phys.D_c * phys.h_c / (phys.drag_cd * phys.R_D)
    return {
        "load_cable_accel": 1.0 / phys.lateral_density,
        "load_payload_accel": ratio / phys.payload_inertia,
    }


@dataclass(frozen=True)
class Gains:
    """Observer gains L0 (n, 1), L1 (m, 1) and controller gains F0 (1, n), F1 (1, m)."""

    L0: FloatArray
    L1: FloatArray
    F0: FloatArray
    F1: FloatArray

    @classmethod
    def scalar(cls, L0: float, L1: float, F0: float, F1: float) -> Gains:
        """Gains of the scalar case n = m = 1 (the DCV)."""
        return cls(
            L0=np.array([[float(L0)]]),
            L1=np.array([[float(L1)]]),
            F0=np.array([[float(F0)]]),
            F1=np.array([[float(F1)]]),
        )

    def as_dict(self) -> dict[str, float]:
        """The scalar gains by name (n = m = 1 only)."""
        return {
            "L0": float(self.L0[0, 0]),
            "L1": float(self.L1[0, 0]),
            "F0": float(self.F0[0, 0]),
            "F1": float(self.F1[0, 0]),
        }


#: The gains of the paper's Section 6 (L0 = 0.05, L1 = 0.1, F0 = 8.57e5, F1 = -2.9e6).
PAPER_GAINS = Gains.scalar(L0=0.05, L1=0.1, F0=8.57e5, F1=-2.9e6)
#: Default gains: the paper's L0, L1, F0 with F1 = 0, valid for both payload signs (F1 must
#: lie in (-51.58, 49.58) for Ahat1 to be Hurwitz under both signs). The paper's
#: F1 = -2.9e6 makes the Kbar Volterra equations overflow (Kbar3 ~ 1e129 at N = 2028).
DEFAULT_GAINS = Gains.scalar(L0=0.05, L1=0.1, F0=8.57e5, F1=0.0)
#: Y(0) of the paper's Section 6.3.1 (m/s): where the observer's integrated payload
#: velocity starts.
PAPER_PAYLOAD_VELOCITY_AT_START = -2.0
#: The paper's task: the payload within this distance of the target at the end (m;
#: the permissible placement tolerance of How 2011, Section 6 of the paper).
PAYLOAD_TOLERANCE_M = 2.5


@dataclass(frozen=True)
class DesignMatrices:
    """Abar0 = A0 - L0 C0, Abar1 = A1 - e^{tau A1} L1 C1 e^{-tau A1},
    Ahat0 = A0 - B0 F0, Ahat1 = A1 - B1 F1 (``eq:barA0``-``eq:bA1``)."""

    Abar0: FloatArray
    Abar1: FloatArray
    Ahat0: FloatArray
    Ahat1: FloatArray


def expm(a: FloatArray) -> FloatArray:
    """``scipy.linalg.expm(a)`` of a square matrix; a (1, 1) matrix without scipy.

    ``np.exp(a)`` for shape (1, 1) is what ``scipy.linalg.expm`` itself returns there
    (its scalar case), so the numbers are the same; importing ``scipy.linalg`` costs about
    a heavy import at a process's start (the scalar crane model never needs it).
    """
    if a.shape == (1, 1):
        return np.asarray(np.exp(a), dtype=np.float64)
    import scipy.linalg

    return np.asarray(scipy.linalg.expm(a), dtype=np.float64)


def _max_real_eig(a: FloatArray) -> float:
    return float(np.max(np.linalg.eigvals(a).real))


def _pbh_rank_deficient(a: FloatArray, b: FloatArray, *, controllability: bool) -> list[complex]:
    """Eigenvalues with Re >= 0 that fail the PBH rank test (uncontrollable/unobservable)."""
    bad = []
    n = a.shape[0]
    for lam in np.linalg.eigvals(a):
        if lam.real < 0.0:
            continue
        if controllability:
            mat = np.hstack([lam * np.eye(n) - a, b])
        else:
            mat = np.vstack([lam * np.eye(n) - a, b])
        if np.linalg.matrix_rank(mat) < n:
            bad.append(complex(lam))
    return bad


def invariant_zeros(a: FloatArray, b: FloatArray, c: FloatArray) -> NDArray[np.complex128]:
    """Finite s with det([[sI - A, B], [C, 0]]) = 0 (generalised eigenvalues)."""
    n = a.shape[0]
    k = b.shape[1]
    pencil_a = np.block([[a, -b], [-c, np.zeros((c.shape[0], k))]])
    pencil_e = np.block([[np.eye(n), np.zeros((n, k))], [np.zeros((c.shape[0], n + k))]])
    import scipy.linalg  # here: a warm start has this check cached

    vals = scipy.linalg.eigvals(pencil_a, pencil_e)
    finite = vals[np.isfinite(vals)]
    return np.asarray(finite, dtype=np.complex128)


def check_assumption_1(p: float, q: float, q1: float, q2: float, c1: float, c2: float) -> float:
    """Assumption 1: ``|p q| < exp(c1/q1 + c2/q2)`` and ``q != 0``; returns the bound.

    Raises
    ------
    AssumptionError
        Naming the condition that fails.
    """
    bound = math.exp(c1 / q1 + c2 / q2)
    if q == 0.0:
        raise AssumptionError("Assumption 1: q = 0 is not allowed (q must be non-zero)")
    if not abs(p * q) < bound:
        raise AssumptionError(
            f"Assumption 1: |p q| = {abs(p * q):.6g} must be below exp(c1/q1 + c2/q2) = {bound:.6g}"
        )
    return bound


def check_assumptions(system: SandwichedSystem) -> None:
    """Check Assumptions 1-4 of the paper; raise :class:`AssumptionError` naming the broken one.

    1. ``|p q| < exp(c1/q1 + c2/q2)`` and ``q != 0``.
    2. (A0, B0), (A1, B1) stabilisable; (A0, C0), (A1, C1) detectable (PBH test).
    3. (C0, A0, B0) has no invariant zero with Re(s) >= 0.
    4. (C1 e^{-tau A1}, A1, B1) has no invariant zero with Re(s) >= 0.
    """
    s = system
    check_assumption_1(s.p, s.q, s.q1, s.q2, s.c1, s.c2)
    for name, a, b, ctrb in (
        ("(A0, B0) stabilisable", s.A0, s.B0, True),
        ("(A1, B1) stabilisable", s.A1, s.B1, True),
        ("(A0, C0) detectable", s.A0, s.C0, False),
        ("(A1, C1) detectable", s.A1, s.C1, False),
    ):
        bad = _pbh_rank_deficient(a, b, controllability=ctrb)
        if bad:
            raise AssumptionError(f"Assumption 2: {name} fails at eigenvalue(s) {bad}")
    z0 = invariant_zeros(s.A0, s.B0, s.C0)
    if np.any(z0.real >= 0.0):
        raise AssumptionError(
            f"Assumption 3: (C0, A0, B0) has invariant zeros {z0.tolist()} with Re(s) >= 0"
        )
    c1d = s.C1 @ expm(-s.tau * s.A1)
    z1 = invariant_zeros(s.A1, s.B1, c1d)
    if np.any(z1.real >= 0.0):
        raise AssumptionError(
            f"Assumption 4: (C1 e^(-tau A1), A1, B1) has invariant zeros {z1.tolist()} "
            "with Re(s) >= 0"
        )


def scalar_gain_bounds(system: SandwichedSystem) -> dict[str, tuple[str, float]]:
    """For n = m = 1: the bound each gain must respect for its matrix to be Hurwitz.

    Returns ``{name: (relation, bound)}`` with relation ``">"`` or ``"<"``, e.g.
    ``{"L1": (">", A1 / C1)}``.
    """
    if system.n != 1 or system.m != 1:
        raise ModelError("scalar_gain_bounds needs n = m = 1")
    a0, b0, c0 = system.A0[0, 0], system.B0[0, 0], system.C0[0, 0]
    a1, b1, c1 = system.A1[0, 0], system.B1[0, 0], system.C1[0, 0]

    def rel(coef: float) -> str:
        return ">" if coef > 0 else "<"

    return {
        "L0": (rel(c0), a0 / c0),
        "L1": (rel(c1), a1 / c1),
        "F0": (rel(b0), a0 / b0),
        "F1": (rel(b1), a1 / b1),
    }


def design_matrices(system: SandwichedSystem, gains: Gains) -> DesignMatrices:
    """Abar0, Abar1, Ahat0, Ahat1; raise :class:`GainError` if any is not Hurwitz.

    The message names the gain, its value and (for n = m = 1) the bound it broke,
    e.g. ``L1 = -0.3 must exceed -0.24506 so that Abar1 is Hurwitz``.
    """
    s = system
    L0 = _matrix(gains.L0, s.n, 1, "L0")
    L1 = _matrix(gains.L1, s.m, 1, "L1")
    F0 = _matrix(gains.F0, 1, s.n, "F0")
    F1 = _matrix(gains.F1, 1, s.m, "F1")
    e_plus = expm(s.tau * s.A1)
    e_minus = expm(-s.tau * s.A1)
    mats = DesignMatrices(
        Abar0=s.A0 - L0 @ s.C0,
        Abar1=s.A1 - e_plus @ L1 @ s.C1 @ e_minus,
        Ahat0=s.A0 - s.B0 @ F0,
        Ahat1=s.A1 - s.B1 @ F1,
    )
    checks = (("L0", L0, "Abar0"), ("L1", L1, "Abar1"), ("F0", F0, "Ahat0"), ("F1", F1, "Ahat1"))
    bounds = scalar_gain_bounds(s) if s.n == 1 and s.m == 1 else {}
    for gname, gval, mname in checks:
        mat = getattr(mats, mname)
        lam = _max_real_eig(mat)
        if lam < 0.0:
            continue
        value = float(gval[0, 0]) if gval.size == 1 else gval.tolist()
        if gname in bounds:
            relation, bound = bounds[gname]
            word = "exceed" if relation == ">" else "be below"
            raise GainError(
                f"{gname} = {value:.6g} must {word} {bound:.6g} so that {mname} is Hurwitz "
                f"({mname} = {mat[0, 0]:.6g})"
            )
        raise GainError(
            f"{gname} = {value} makes {mname} non-Hurwitz (largest real part {lam:.6g})"
        )
    return mats


def validate_design(system: SandwichedSystem, gains: Gains) -> DesignMatrices:
    """Assumptions 1-4 and the Hurwitz conditions together (the check every entry point runs)."""
    check_assumptions(system)
    return design_matrices(system, gains)
