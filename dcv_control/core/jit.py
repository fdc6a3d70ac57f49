"""Compiled hot loops (one switch for the whole package): ahead-of-time C, else numba.

:func:`compiled` returns, for a kernel written in Python,

1. the function of the same name in :mod:`dcv_control.core._native` (``_native.c``,
   compiled by ``tools/setup.sh`` through ``setup.py``: the same floating-point
   operations in the same order, no fast-math, no fused multiply-add, so bit-for-bit
   the numba results, ``test/test_native_kernels.py``) when that extension is built;
   loading it is a shared-library load, where numba's import and first dispatch build its
   typing registries in every process (and pull in ``scipy.linalg``);
2. otherwise ``numba.njit`` of the function (cached on disk, no fast-math, numpy error
   model), numba imported only then;
3. otherwise (or with ``DCV_NO_JIT`` set to a non-empty value other than ``0``) the
   function itself. Callers check :data:`AVAILABLE` and use their numpy path when it is
   False (a pure-Python loop would be far slower than numpy).

``DCV_NATIVE=0`` skips step 1 (numba even when the extension is built).
Nothing here imports ROS.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
from collections.abc import Callable
from types import ModuleType
from typing import Any, TypeVar

__all__ = [
    "AVAILABLE",
    "NATIVE",
    "F",
    "compiled",
    "numba_compiled",
]

F = TypeVar("F", bound=Callable[..., Any])


def _off(name: str) -> bool:
    return os.environ.get(name, "") not in ("", "0")


_DISABLED = _off("DCV_NO_JIT")


def _load_native() -> ModuleType | None:
    if _DISABLED or os.environ.get("DCV_NATIVE", "") == "0":
        return None
    try:
        from dcv_control.core import _native  # type: ignore[attr-defined]
    except ImportError:  # not built (no C compiler at set-up)
        return None
    module: ModuleType = _native
    return module


#: The ahead-of-time compiled kernels, or None (not built, or disabled).
NATIVE = _load_native()
_NUMBA_FOUND = not _DISABLED and importlib.util.find_spec("numba") is not None
#: Whether :func:`compiled` compiles (the extension or numba is there and not disabled).
AVAILABLE = NATIVE is not None or _NUMBA_FOUND


def numba_compiled(fn: F) -> F:
    """``numba.njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")(fn)``.

    Imports numba. Without a writable cache location the function is compiled uncached
    (once per process).
    """
    numba: Any = importlib.import_module("numba")
    options = {"nogil": True, "boundscheck": False, "error_model": "numpy"}
    try:
        jitted: F = numba.njit(cache=True, **options)(fn)
    except RuntimeError:  # no writable cache location (read-only install, no HOME)
        jitted = numba.njit(cache=False, **options)(fn)
    return jitted


def compiled(fn: F, native: str) -> F:
    """The compiled form of kernel ``fn``: ``NATIVE.<native>``, else numba's, else ``fn``.

    Parameters
    ----------
    fn : the kernel in Python (the reference the compiled forms follow operation by
        operation).
    native : the name of the same kernel in :mod:`dcv_control.core._native`.
    """
    if NATIVE is not None:
        kernel: F = getattr(NATIVE, native)
        return kernel
    if not _NUMBA_FOUND:
        return fn
    return numba_compiled(fn)
