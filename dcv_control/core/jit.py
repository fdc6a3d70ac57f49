"""Optional numba compilation of the hot loops (one switch for the whole package).

:func:`compiled` returns ``numba.njit`` of a function (cached on disk, no fast-math, numpy
error model) when numba can be imported and ``DCV_NO_JIT`` is not set to a non-empty value
other than ``0``; otherwise the function itself. Callers check :data:`AVAILABLE` and use
their numpy path when it is False (a pure-Python loop would be far slower than numpy).

Nothing here imports ROS.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar

__all__ = [
    "AVAILABLE",
    "F",
    "compiled",
]

F = TypeVar("F", bound=Callable[..., Any])

_DISABLED = os.environ.get("DCV_NO_JIT", "") not in ("", "0")

_numba: Any = None
if not _DISABLED:
    try:
        import numba as _numba
    except ImportError:  # pragma: no cover - numba is in requirements.txt
        _numba = None
#: Whether :func:`compiled` compiles (numba importable and not disabled).
AVAILABLE = _numba is not None


def compiled(fn: F) -> F:
    """``numba.njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")(fn)``.

    Without a writable cache location the function is compiled uncached (once per
    process). Without numba (or with ``DCV_NO_JIT``) ``fn`` is returned unchanged.
    """
    if not AVAILABLE:
        return fn
    options = {"nogil": True, "boundscheck": False, "error_model": "numpy"}
    try:
        jitted: F = _numba.njit(cache=True, **options)(fn)
    except RuntimeError:  # no writable cache location (read-only install, no HOME)
        jitted = _numba.njit(cache=False, **options)(fn)
    return jitted
