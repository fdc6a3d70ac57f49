"""Open-loop modes of the uncontrolled DCV plant (U = 0, no disturbance), both payload signs.

Two independent methods:

1. **One-step map.** The scheme of :mod:`dcv_control.core.discretisation` is linear, so one
   step on a coarse characteristic grid is a matrix S acting on (X, Y, z_0..z_N, w_0..w_N);
   S is assembled column by column (one step from each unit vector) and its eigenvalues
   mu are mapped to continuous time by s = log(mu) / dt (principal branch; meaningful for
   |Im s| well below pi / dt).
2. **Characteristic equation.** In the Laplace domain the PDEs give
   [z(1); w(1)] = Phi(s) [z(0); w(0)] with Phi(s) = exp(M(s)),
   M(s) = [[-(s + c1), -c1], [c2, s + c2]] / q1 (q1 = q2); the ODEs give
   z(0) = r0(s) w(0), r0 = p + C0 E0 / (s - A0), and w(1) = r1(s) z(1),
   r1 = q + C1 B1 / (s - A1). Eigenvalues are the zeros of the entire function
   G(s) = (s - A0)(s - A1) [Phi21 r0 + Phi22 - r1 (Phi11 r0 + Phi12)], found by Newton's
   method started from every one-step-map eigenvalue.

``python -m dcv_plant_sim.core.modes`` regenerates ``docs/open_loop_modes.md``.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.config import Scenario, SimConfig
from dcv_control.core.discretisation import SandwichState, StepCoefficients, sandwich_step_into
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.model import PayloadSign, PhysicalParameters, SandwichedSystem

__all__ = [
    "N_LOWEST",
    "RESOLVED_FRACTION",
    "ComplexArray",
    "FloatArray",
    "ModeTable",
    "characteristic_function",
    "default_tables",
    "discrete_modes",
    "mode_table",
    "one_step_matrix",
    "refine_root",
    "render_markdown",
    "write_report",
]

#: Map eigenvalues with |Im s| above this fraction of pi/dt are not resolved by the grid.
RESOLVED_FRACTION = 0.5
#: Besides the slowest modes, the tables list this many lowest-frequency modes.
N_LOWEST = 4

ComplexArray = NDArray[np.complex128]
FloatArray = NDArray[np.float64]


def one_step_matrix(system: SandwichedSystem, grid: CharacteristicGrid) -> FloatArray:
    """Matrix S (2N+4 square) of one U = 0 step on the state (X, Y, z_0..z_N, w_0..w_N)."""
    co = StepCoefficients.from_system(system, grid)
    n_nodes = grid.N + 1
    dim = 2 + 2 * n_nodes
    S = np.empty((dim, dim))
    z_out = np.empty(n_nodes)
    w_out = np.empty(n_nodes)
    for col in range(dim):
        e = np.zeros(dim)
        e[col] = 1.0
        st = SandwichState(X=e[0], Y=e[1], z=e[2 : 2 + n_nodes].copy(), w=e[2 + n_nodes :].copy())
        X1, Y1 = sandwich_step_into(st, 0.0, co, z_out, w_out)
        S[0, col] = X1
        S[1, col] = Y1
        S[2 : 2 + n_nodes, col] = z_out
        S[2 + n_nodes :, col] = w_out
    return S


def discrete_modes(system: SandwichedSystem, grid: CharacteristicGrid) -> ComplexArray:
    """Continuous-time images log(mu)/dt of the one-step map eigenvalues, sorted by -Re s."""
    mu = np.linalg.eigvals(one_step_matrix(system, grid))
    mu = mu[np.abs(mu) > 1e-12]  # the map has structurally zero eigenvalues (BC nodes)
    s = np.log(mu.astype(np.complex128)) / grid.dt
    order = np.argsort(-s.real)
    return np.asarray(s[order], dtype=np.complex128)


def characteristic_function(system: SandwichedSystem, s: complex) -> complex:
    """G(s) = (s - A0)(s - A1) [Phi21 r0 + Phi22 - r1 (Phi11 r0 + Phi12)] (see module doc)."""
    qs, c1, c2 = system.q1, system.c1, system.c2
    A0, E0, C0 = (float(m[0, 0]) for m in (system.A0, system.E0, system.C0))
    A1, B1, C1 = (float(m[0, 0]) for m in (system.A1, system.B1, system.C1))
    m11, m12 = -(s + c1) / qs, -c1 / qs
    m21, m22 = c2 / qs, (s + c2) / qs
    half_tr = 0.5 * (m11 + m22)
    k11, k22 = m11 - half_tr, m22 - half_tr
    kappa = cmath.sqrt(k11 * k11 + m12 * m21)
    ch = cmath.cosh(kappa)
    sh = cmath.sinh(kappa) / kappa if abs(kappa) > 1e-12 else 1.0 + kappa * kappa / 6.0
    g = cmath.exp(half_tr)
    phi11, phi12 = g * (ch + sh * k11), g * sh * m12
    phi21, phi22 = g * sh * m21, g * (ch + sh * k22)
    a0, a1 = s - A0, s - A1
    num_r0 = system.p * a0 + C0 * E0  # r0 (s - A0)
    num_r1 = system.q * a1 + C1 * B1  # r1 (s - A1)
    return complex(a1 * (phi21 * num_r0 + phi22 * a0) - num_r1 * (phi11 * num_r0 + phi12 * a0))


def refine_root(system: SandwichedSystem, s0: complex, tol: float = 1e-12) -> tuple[complex, bool]:
    """Newton's method on G from s0 (central-difference derivative); returns (root, converged)."""
    s = complex(s0)
    for _ in range(60):
        h = 1e-6 * (1.0 + abs(s))
        g = characteristic_function(system, s)
        dg = (characteristic_function(system, s + h) - characteristic_function(system, s - h)) / (
            2.0 * h
        )
        if dg == 0:
            return s, False
        step = g / dg
        s -= step
        if abs(step) <= tol * (1.0 + abs(s)):
            return s, True
    return s, False


@dataclass(frozen=True)
class ModeTable:
    """The slowest modes of one plant variant (upper half plane, Im s >= 0)."""

    label: str
    payload_sign: PayloadSign
    N: int
    dt: float
    discrete: ComplexArray
    refined: ComplexArray
    converged: NDArray[np.bool_]
    n_unstable: int
    grid_scale_max_real: float


def mode_table(
    phys: PhysicalParameters,
    sign: PayloadSign,
    label: str,
    *,
    dt_coarse: float = 0.02,
    n_modes: int = 8,
) -> ModeTable:
    """Slowest ``n_modes`` modes (Im >= 0) of a plant variant: map eigenvalues and roots of G."""
    sc = Scenario(physical=phys, payload_sign=sign, tau=0.0, sim=replace(SimConfig(), dt=dt_coarse))
    system, grid = sc.system, sc.grid
    s_all = discrete_modes(system, grid)
    nyquist = math.pi / grid.dt
    resolved = s_all[np.abs(s_all.imag) <= RESOLVED_FRACTION * nyquist]
    grid_scale = s_all[np.abs(s_all.imag) > 0.9 * nyquist]
    upper = resolved[resolved.imag >= -1e-9]
    # the slowest n_modes, plus the N_LOWEST lowest-frequency ones, sorted by -Re s
    lowest = upper[np.argsort(np.abs(upper.imag))[:N_LOWEST]]
    candidates = list(upper[:n_modes])
    for s_low in lowest:
        if not any(abs(s_low - c) < 1e-9 for c in candidates):
            candidates.append(s_low)
    picked = np.array(sorted(candidates, key=lambda v: -v.real), dtype=np.complex128)
    refined = []
    ok = []
    for s0 in picked:
        r, conv = refine_root(system, complex(s0))
        refined.append(complex(r.real, abs(r.imag)))
        ok.append(conv)
    return ModeTable(
        label=label,
        payload_sign=sign,
        N=grid.N,
        dt=grid.dt,
        discrete=np.asarray(picked, dtype=np.complex128),
        refined=np.asarray(refined, dtype=np.complex128),
        converged=np.asarray(ok, dtype=np.bool_),
        n_unstable=int(np.count_nonzero(resolved.real > 0.0)),
        grid_scale_max_real=float(np.max(grid_scale.real)) if grid_scale.size else math.nan,
    )


def _fmt(s: complex) -> str:
    return f"{s.real:+.6f} {'+' if s.imag >= 0 else '-'} {abs(s.imag):.5f}i"


def render_markdown(tables: list[ModeTable]) -> str:
    """The report ``docs/open_loop_modes.md``."""
    lines = [
        "# Open-loop modes of the DCV plant",
        "",
        "Generated by `python -m dcv_plant_sim.core.modes` (do not edit by hand).",
        "",
        "Uncontrolled plant (U = 0, no disturbance) on the normalised domain, Table 1",
        "parameters. Method: eigenvalues mu of the one-step map of the characteristic-grid",
        "scheme (`dcv_control.core.discretisation`) on a coarse grid, mapped to s = log(mu)/dt;",
        "each is refined by Newton's method on the characteristic function",
        "G(s) = (s - A0)(s - A1)[Phi21 r0 + Phi22 - r1 (Phi11 r0 + Phi12)], Phi(s) = exp(M(s)),",
        "r0 = p + C0 E0/(s - A0), r1 = q + C1 B1/(s - A1) (see the module docstring).",
        "The map's spectrum is exact only for |Im s| << pi/dt; the Newton roots are the",
        "continuous-model eigenvalues. Listed (Im s >= 0): the slowest modes (largest Re s)",
        "and the lowest-frequency ones. Decay time = -1/Re s; a mode with Re s > 0 is",
        "unstable (its e-folding growth time is given).",
        "",
    ]
    for tb in tables:
        lines += [
            f"## {tb.label}",
            "",
            f"payload sign `{tb.payload_sign}`; map grid N = {tb.N}, dt = {tb.dt:.6g} s; "
            f"resolved map eigenvalues (|Im s| <= {RESOLVED_FRACTION} pi/dt) with Re s > 0: "
            f"**{tb.n_unstable}**; grid-scale (|Im s| > 0.9 pi/dt) map modes: "
            f"max Re s = {tb.grid_scale_max_real:.3g} 1/s",
            "",
            "| # | map log(mu)/dt (1/s) | root of G (1/s) | |difference| | decay time (s) |"
            " freq (Hz) |",
            "|---|---|---|---|---|---|",
        ]
        for i, (sd, sr, ok) in enumerate(zip(tb.discrete, tb.refined, tb.converged, strict=True)):
            decay = f"grows, {1.0 / sr.real:.1f}" if sr.real > 0 else f"{-1.0 / sr.real:.3f}"
            diff = f"{abs(sd - sr):.2e}" if ok else "no conv."
            lines.append(
                f"| {i + 1} | {_fmt(complex(sd))} | {_fmt(complex(sr))} | {diff} | {decay} | "
                f"{sr.imag / (2 * math.pi):.4f} |"
            )
        lines.append("")
    summary = []
    for tb in tables:
        slowest = complex(tb.refined[0])
        if slowest.real > 0:
            growth = math.exp(20.0 * slowest.real)
            note = (
                f" (unstable, e-folding {1.0 / slowest.real:.1f} s; x{growth:.3f}"
                " in amplitude over the 20 s scenario)"
            )
        else:
            note = f" (decay time {-1.0 / slowest.real:.1f} s)"
        summary.append(f"- {tb.label}: slowest mode s = {_fmt(slowest)} 1/s{note}")
    lines += [
        "## Reading",
        "",
        *summary,
        "- Both ends reflect almost fully (|p q| = 1 at high frequency) and the cable damping",
        "  c1 = d_c/(2 rho) is small, so the wave modes decay slowly; their rate tends to",
        "  -(c1 + c2)/2 = -d_c/(2 rho) for high frequencies.",
        "- Without cable damping (d_c = 0) the passive plant's wave modes lose energy only",
        "  at the ends, and less so the higher their frequency: the slowest listed mode is",
        "  set by the resolved band of the coarse map grid.",
        "- The rows labelled `d_c = 0` isolate the payload-sign effect: with the paper's",
        "  sign the payload boundary feeds energy into the cable (r1(0) = q + C1 B1/(-A1) has",
        "  |r1| > 1), which the cable damping must overcome.",
        "- Grid-scale modes (Im s near pi/dt, z + w alternating in sign from node to node",
        "  along a characteristic) are not damped by the trapezoid treatment of -c (z + w):",
        "  the scheme gives them |mu| = 1 + O(dt^2) instead of the model's Re s = -d_c/(2 rho).",
        "  Their real part is listed per variant (it shrinks like dt^2: at the paper grid,",
        "  N = 2028, it is ~1e-10 1/s, irrelevant over any simulated horizon), and it is",
        "  excited only by data that are rough on the grid scale.",
        "",
    ]
    return "\n".join(lines)


def default_tables() -> list[ModeTable]:
    """Table 1 with both payload signs, and the undamped-cable (d_c = 0) variants."""
    base = PhysicalParameters()
    undamped = replace(base, d_c=0.0)
    return [
        mode_table(base, "paper", "Table 1, paper sign (+T0 u_x(L), eq:5.5 as printed)"),
        mode_table(base, "passive", "Table 1, passive sign (-T0 u_x(L))"),
        mode_table(undamped, "paper", "d_c = 0, paper sign"),
        mode_table(undamped, "passive", "d_c = 0, passive sign"),
    ]


def write_report(path: str | Path | None = None) -> Path:
    """Compute the tables and write ``docs/open_loop_modes.md`` (or ``path``)."""
    out = Path(path) if path is not None else Path(__file__).resolve().parents[2] / "docs"
    if out.suffix != ".md":
        out = out / "open_loop_modes.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(render_markdown(default_tables()))
    return out


if __name__ == "__main__":
    print(write_report())
