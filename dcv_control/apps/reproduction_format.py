"""Number and table formatting of the reproduction report (markdown)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["fmt", "fmt_rate", "fmt_short", "fmt_t", "markdown_table"]


def fmt(x: float | int | str | None, digits: int = 4) -> str:
    """Compact number: ``digits`` significant figures, '-' for None, 'non-finite' for nan/inf."""
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    xf = float(x)
    if not math.isfinite(xf):
        return "non-finite"
    if xf == 0.0:
        return "0"
    s = f"{xf:.{digits}g}" if 1e-3 <= abs(xf) < 1e4 else f"{xf:.{max(digits - 1, 1)}e}"
    return _short_exponent(s)


def _short_exponent(s: str) -> str:
    """``2.9e+06`` -> ``2.9e6``."""
    if "e" not in s:
        return s
    mant, exp = s.split("e")
    return f"{mant}e{int(exp)}"


def fmt_t(x: float | None) -> str:
    """A crossing time t*: 'never' when the closed loop does not end below the open loop."""
    return "never" if x is None else fmt(x)


def fmt_short(x: Any) -> str:
    """Shortest form with at most three significant figures (scalar or 1 x 1 array):
    ``-2.9e6``, ``8.57e5``, ``0.05``, ``1e-5``, ``0``."""
    return _short_exponent(f"{float(np.asarray(x).reshape(-1)[0]):.3g}")


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub markdown table; cells are formatted with :func:`fmt`."""
    if any(len(r) != len(headers) for r in rows):
        raise ValueError("every row must have one cell per header")
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for r in rows:
        cells = [fmt(c) if not isinstance(c, str) else c for c in r]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def fmt_rate(rate: float) -> str:
    """A rate with its sign and unit, e.g. ``+0.00721 1/s``."""
    return f"{'+' if rate > 0 else ''}{fmt(rate, 3)} 1/s"
