"""The robustness map of a ``dcv-sweep`` (``--map X,Y``): a heat map of |value| over two
varied parameters."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from dcv_control.apps.sweep_grid import SweepError

__all__ = ["robustness_map"]


def robustness_map(
    rows: Sequence[dict[str, Any]],
    x: str,
    y: str,
    path: str | os.PathLike[str],
    *,
    value: str = "payload_displacement_final_m",
    title: str | None = None,
    tolerance: float | None = 2.5,
) -> Path:
    """Heat map of |value| over two varied parameters (PNG); error cells are left blank.

    Parameters
    ----------
    rows : sweep rows (``status`` ``ok`` cells are drawn); other varied parameters must
        be fixed (one row per (x, y) cell), else :class:`SweepError`.
    x, y : parameter names (columns of the rows).
    path : PNG file to write.
    value : summary column (default |b_L(t_end)| in m).
    tolerance : draw the contour |value| = tolerance (m), None for none.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    xs = sorted({r[x] for r in rows if x in r})
    ys = sorted({r[y] for r in rows if y in r})
    if not xs or not ys:
        raise SweepError(f"robustness map: rows have no column {x!r} or {y!r}")
    grid = np.full((len(ys), len(xs)), np.nan)
    for r in rows:
        i, j = ys.index(r[y]), xs.index(r[x])
        if not math.isnan(grid[i, j]):
            raise SweepError(f"robustness map: two rows at {x} = {r[x]}, {y} = {r[y]}")
        ok = r.get("status") == "ok" and r.get(value) is not None
        grid[i, j] = abs(float(r[value])) if ok else np.inf
    grid[np.isinf(grid)] = np.nan
    fig, ax = plt.subplots(figsize=(1.2 * len(xs) + 3.0, 0.8 * len(ys) + 2.0))
    im = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto")
    ax.set_xticks(range(len(xs)), [f"{v:.4g}" if isinstance(v, float) else str(v) for v in xs])
    ax.set_yticks(range(len(ys)), [f"{v:.4g}" if isinstance(v, float) else str(v) for v in ys])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    for (i, j), v in np.ndenumerate(grid):
        ax.text(j, i, "error" if np.isnan(v) else f"{v:.3g}", ha="center", va="center",
                color="w" if np.isnan(v) or v < np.nanmean(grid) else "k", fontsize=8)  # fmt: skip
    if tolerance is not None and np.nanmin(grid) < tolerance < np.nanmax(grid):
        ax.contour(grid, levels=[tolerance], colors="r", linewidths=1.5)
    fig.colorbar(im, ax=ax, label=f"|{value}|")
    ax.set_title(title or f"|{value}| over {x} x {y}")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
