"""The figures of ``docs/reproduction.md`` (PNG, matplotlib Agg), one function each.

Each takes the :class:`~dcv_control.apps.reproduction.Study` (or the series it holds)
and a path, and returns the file name the report links.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dcv_control.apps.reproduction import PAPER, SIGNS, Case, SeedGroup, Study, Trace
from dcv_control.core.model import PAYLOAD_TOLERANCE_M

__all__ = ["fig_fit", "fig_matrix", "fig_seeds", "fig_sweep"]

TOL_LABEL = f"±{PAYLOAD_TOLERANCE_M:g} m"


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 8, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def _save(fig: Any, path: Path) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    _plt().close(fig)
    return path.name


def _energy_axes(ax: Any, ol: Trace, cl: Trace) -> None:
    ax.semilogy(ol.t, ol.energy, "r--", lw=1, label="open loop")
    ax.semilogy(cl.t, cl.energy, "b-", lw=1, label="closed loop")
    ax.set_ylabel("cable energy (J)")


def _payload_axes(ax: Any, ol: Trace, cl: Trace, horizon: float, band: bool) -> None:
    ax.plot(ol.t, ol.b_L, "r--", lw=1, label=f"open, b_L(T) = {ol.bL_end:.3g} m")
    ax.plot(cl.t, cl.b_L, "b-", lw=1, label=f"closed, b_L(T) = {cl.bL_end:.3g} m")
    if band:
        tol = PAYLOAD_TOLERANCE_M
        ax.axhspan(-tol, tol, color="g", alpha=0.1, label=TOL_LABEL)
    if horizon == PAPER.horizon:
        ax.plot(
            [horizon], [PAPER.bL_closed], "bo", ms=4, label=f"paper closed {PAPER.bL_closed:g} m"
        )
        ax.plot([horizon], [PAPER.bL_open], "rs", ms=4, label=f"paper open {PAPER.bL_open:g} m")
    ax.set_ylabel("b_L (m)")
    ax.legend(loc="best", fontsize=6)


def _force_axes(ax: Any, cl: Trace) -> None:
    ax.plot(cl.t, cl.force, "b-", lw=0.6)
    ax.set_ylabel("U (N), closed loop")
    ax.set_xlabel("t (s)")


def fig_matrix(study: Study, disturbance: str, path: Path) -> str:
    """Energy, b_L and U, open vs closed loop, for both signs under ``disturbance``."""
    plt = _plt()
    fig, axes = plt.subplots(3, 2, figsize=(9, 7), sharex=True)
    for j, sign in enumerate(SIGNS):
        ol = study.runs[Case(sign=sign, disturbance=disturbance, control="off")]
        cl = study.runs[Case(sign=sign, disturbance=disturbance, control="paper")]
        _energy_axes(axes[0, j], ol, cl)
        axes[0, j].set_title(f"payload sign: {sign}, disturbance: {disturbance}")
        axes[0, j].legend(loc="best")
        band = abs(ol.bL_end) < 50 and abs(cl.bL_end) < 50
        horizon = study.plan.duration if sign == "paper" else -1.0
        _payload_axes(axes[1, j], ol, cl, horizon, band)
        _force_axes(axes[2, j], cl)
    fig.tight_layout()
    return _save(fig, path)


def fig_sweep(study: Study, path: Path) -> str:
    """A_D sweep: energy and b_L, both signs."""
    plt = _plt()
    sweep = study.plan.sweep
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    colors = plt.cm.viridis(np.linspace(0.0, 0.9, len(sweep)))
    for j, sign in enumerate(SIGNS):
        for a, col in zip(sweep, colors, strict=True):
            ol = study.runs[Case(sign=sign, control="off", A_D=a)]
            cl = study.runs[Case(sign=sign, control="paper", A_D=a)]
            axes[0, j].semilogy(ol.t, ol.energy, "--", color=col, lw=0.8)
            axes[0, j].semilogy(cl.t, cl.energy, "-", color=col, lw=0.8, label=f"A_D = {a:g}")
            axes[1, j].plot(ol.t, ol.b_L, "--", color=col, lw=0.8)
            axes[1, j].plot(cl.t, cl.b_L, "-", color=col, lw=0.8, label=f"A_D = {a:g}")
        axes[0, j].set_title(f"per_mass, payload sign {sign} (solid closed, dashed open)")
        axes[0, j].set_ylabel("cable energy (J)")
        axes[1, j].set_ylabel("b_L (m)")
        axes[1, j].set_xlabel("t (s)")
        axes[0, j].legend(fontsize=6)
    fig.tight_layout()
    return _save(fig, path)


def fig_seeds(groups: Sequence[SeedGroup], path: Path) -> str:
    """b_L(T) over seeds, open vs closed loop, one column per group."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(groups), figsize=(3.2 * len(groups), 3.6), squeeze=False)
    for ax, (title, ol, cl) in zip(axes[0], groups, strict=True):
        ax.boxplot([ol, cl], tick_labels=["open", "closed"], widths=0.5)
        rng = np.random.default_rng(0)
        for i, v in enumerate((ol, cl)):
            ax.plot(1 + i + 0.08 * rng.standard_normal(len(v)), v, ".", ms=4, alpha=0.7)
        ax.axhspan(-PAYLOAD_TOLERANCE_M, PAYLOAD_TOLERANCE_M, color="g", alpha=0.1)
        ax.set_title(title, fontsize=7)
        ax.set_ylabel("b_L(T) (m)")
    fig.tight_layout()
    return _save(fig, path)


def fig_fit(columns: Sequence[tuple[Trace, Trace, str]], horizon: float, path: Path) -> str:
    """Fitted-amplitude runs (one column each): energy, b_L, U, open vs closed loop."""
    plt = _plt()
    fig, axes = plt.subplots(3, len(columns), figsize=(4.6 * len(columns), 7), squeeze=False)
    for j, (ol, cl, title) in enumerate(columns):
        ax = axes[:, j]
        _energy_axes(ax[0], ol, cl)
        ax[0].legend(fontsize=6)
        ax[0].set_title(title, fontsize=7)
        _payload_axes(ax[1], ol, cl, horizon, band=True)
        _force_axes(ax[2], cl)
    fig.tight_layout()
    return _save(fig, path)
