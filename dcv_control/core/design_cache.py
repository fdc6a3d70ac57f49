"""Persistent design cache: the start-up designs of the observer and the controller on disk.

Building the controller and the observer solves the kernel equations (O(N^2)), checks
the kernel residuals, sweeps |G(j omega)| for M_max and precomposes the weight vectors:
seconds at N = 2028. The results depend only on numbers, so they are stored here, one
file per design quantity, and a warm start reads O(N) numbers. This module is the store
(keys, entries, checksums); each design states what it caches where it is built
(:mod:`dcv_control.core.paper_design_cache` for the paper's kernels, the laws' own
modules for theirs) through :func:`cached_arrays`, :func:`load` and :func:`store`.

Entries
-------
One ``.npz`` file (uncompressed, no pickles) per entry in :func:`cache_dir`::

    <kind>-<key>.npz    arrays of the entry + ``__meta__`` (JSON: format, code version,
                        kind, key, SHA-256 of the payload)

``key`` is the SHA-256 of :data:`FORMAT_VERSION`, :data:`CODE_VERSION`, the kind and
every number the design reads (floats by :meth:`float.hex`, arrays by dtype, shape and
bytes), so equal keys mean equal inputs, exactly. An entry is used only if its meta data
names the same format, code version, kind and key and its payload hashes to the stored
checksum; anything else (truncated file, flipped bit, another version) is rebuilt and
overwritten. Writes go to a temporary file in the same directory, then ``os.replace``:
readers see the old entry or the new one, never a part, and two processes writing the
same entry at once are safe (the last rename wins; both wrote the same numbers).

Location: ``$DCV_CACHE_DIR`` if set (``off`` disables the cache), else
``$XDG_CACHE_HOME/dcv_crane`` or ``~/.cache/dcv_crane``. A directory that cannot be
created or written is not an error: the design is computed as without a cache (one
debug log line per directory).

What is cached (kind: what it holds; the key inputs)
----------------------------------------------------
* ``controller-kernels``: the boundary kernels (Kbar1..6), gamma, lambda; the kernel
  key (scalar coefficients, F1, N). ``controller-kernel-matrices``: K3, J3, K2, J2
  (upper triangles), loaded only when something reads them (a warm start does not).
* ``controller-residuals``: :func:`~dcv_control.core.controller_kernels.kernel_residuals`,
  computed when the entry is built (the check the controller runs at start-up).
* ``controller-weights``: the precomposed functionals (Z^, g, alpha(1), beta(0)).
* ``controller-m-max``: M_max and its convergence evidence (the eq:Gs sweep).
* ``controller-omega-c``: the eq:w cut-off search of the filter design.
* ``observer-kernels``: K1 and the traces of psi, phi the injections need;
  ``observer-kernel-fields``: psi, phi (loaded on first access only).
* ``assumptions``: that :func:`~dcv_control.core.model.check_assumptions` passed for
  these system matrices (a failing check raises and stores nothing; the check's
  invariant zeros need ``scipy.linalg``, kept off a warm start).
* ``expm``: ``scipy.linalg.expm`` of a matrix (the controller filter's zero-order hold).

Bump :data:`CODE_VERSION` whenever a cached computation changes its numbers.

Nothing here imports ROS.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dcv_control.core import model
from dcv_control.core.model import DesignMatrices, Gains, SandwichedSystem

__all__ = [
    "CODE_VERSION",
    "ENV_VAR",
    "FORMAT_VERSION",
    "CacheStats",
    "DesignCacheError",
    "cache_dir",
    "cached_arrays",
    "check_assumptions",
    "clear_memory",
    "design_key",
    "entry_path",
    "from_upper",
    "load",
    "process_memory",
    "remember",
    "stats",
    "store",
    "upper",
    "validate_design",
]

FloatArray = NDArray[np.float64]
Arrays = dict[str, NDArray[Any]]

#: Layout of an entry file (bump when the file layout changes).
FORMAT_VERSION = 1
#: Version of the cached computations (bump when any of them changes its numbers).
CODE_VERSION = 2
#: Environment variable naming the cache directory (``off``: no cache).
ENV_VAR = "DCV_CACHE_DIR"
_OFF = ("off", "none", "0", "false", "no")
_META = "__meta__"
_MEMORY_SIZE = 8

_log = logging.getLogger(__name__)
_noted_dirs: set[str] = set()


class DesignCacheError(ValueError):
    """A key part has a type the cache cannot hash exactly."""


@dataclass
class CacheStats:
    """Counters of this process (for tests and benchmarks).

    Attributes
    ----------
    hits, misses : entries read / not found.
    rejected : entries found but corrupt or mismatching (then rebuilt).
    stored : entries written. write_failures : writes that failed (no cache).
    """

    hits: int = 0
    misses: int = 0
    rejected: int = 0
    stored: int = 0
    write_failures: int = 0


_STATS = CacheStats()


def stats() -> CacheStats:
    """The process-wide :class:`CacheStats` (mutable; reset it with ``CacheStats()``)."""
    return _STATS


def cache_dir() -> Path | None:
    """The cache directory (not created here), or None when ``DCV_CACHE_DIR=off``."""
    env = os.environ.get(ENV_VAR, "").strip()
    if env.lower() in _OFF:
        return None
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME", "").strip()
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "dcv_crane"


def _note(directory: Path, what: str, exc: BaseException) -> None:
    key = f"{directory}:{what}"
    if key not in _noted_dirs:
        _noted_dirs.add(key)
        _log.debug("design cache %s: %s (%s); computing without it", directory, what, exc)


# ------------------------------------------------------------------------------- keys


def _encode(h: Any, part: object) -> None:
    """Feed an exact, type-tagged encoding of ``part`` to the hash ``h``."""
    if part is None:
        h.update(b"N;")
    elif isinstance(part, (bool, np.bool_)):
        h.update(b"b1;" if part else b"b0;")
    elif isinstance(part, (int, np.integer)):
        h.update(b"i%d;" % int(part))
    elif isinstance(part, (float, np.floating)):
        h.update(b"f" + float(part).hex().encode() + b";")
    elif isinstance(part, str):
        raw = part.encode()
        h.update(b"s%d:" % len(raw) + raw)
    elif isinstance(part, bytes):
        h.update(b"y%d:" % len(part) + part)
    elif isinstance(part, np.ndarray):
        a = np.ascontiguousarray(part)
        h.update(b"a" + a.dtype.str.encode() + repr(a.shape).encode() + b":")
        h.update(a.tobytes())
    elif isinstance(part, (tuple, list)):
        h.update(b"(%d:" % len(part))
        for item in part:
            _encode(h, item)
        h.update(b")")
    else:
        raise DesignCacheError(
            f"key part of type {type(part).__name__} ({part!r:.60}) must be a number, "
            "string, bytes, array or tuple of them"
        )


def design_key(kind: str, parts: object) -> str:
    """SHA-256 (hex) of the versions, ``kind`` and ``parts`` (exact encoding).

    Raises
    ------
    DesignCacheError
        If a part is not a number, string, bytes, array, None or tuple/list of them.
    """
    h = hashlib.sha256()
    _encode(h, (FORMAT_VERSION, CODE_VERSION, kind, parts))
    return h.hexdigest()


def _checksum(arrays: Mapping[str, NDArray[Any]]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        _encode(h, (name, np.asarray(arrays[name])))
    return h.hexdigest()


# ------------------------------------------------------------------------ read, write


def entry_path(kind: str, key: str) -> Path | None:
    """Path of an entry (None without a cache directory)."""
    d = cache_dir()
    return None if d is None else d / f"{kind}-{key}.npz"


def load(kind: str, key: str) -> Arrays | None:
    """The arrays of a valid entry (read-only), or None (missing, corrupt, mismatching)."""
    path = entry_path(kind, key)
    if path is None:
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {name: z[name] for name in z.files}
        meta = json.loads(bytes(arrays.pop(_META)).decode())
        expected = {"format": FORMAT_VERSION, "code": CODE_VERSION, "kind": kind, "key": key}
        if any(meta.get(k) != v for k, v in expected.items()):
            raise ValueError(f"meta data {meta} do not match {expected}")
        if meta.get("checksum") != _checksum(arrays):
            raise ValueError("payload checksum mismatch")
    except FileNotFoundError:
        _STATS.misses += 1
        return None
    except Exception as exc:  # any unreadable entry is rebuilt, never trusted
        _STATS.rejected += 1
        _log.debug("design cache entry %s rejected (%s); rebuilding it", path, exc)
        return None
    for a in arrays.values():
        a.setflags(write=False)
    _STATS.hits += 1
    return arrays


def store(kind: str, key: str, arrays: Mapping[str, NDArray[Any]]) -> bool:
    """Write an entry atomically (temporary file + ``os.replace``); False if not possible."""
    path = entry_path(kind, key)
    if path is None:
        return False
    payload = {name: np.asarray(a) for name, a in arrays.items()}
    meta = {
        "format": FORMAT_VERSION,
        "code": CODE_VERSION,
        "kind": kind,
        "key": key,
        "checksum": _checksum(payload),
    }
    tmp: str | None = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{kind}-", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            payload[_META] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
            savez: Callable[..., None] = np.savez
            savez(f, **payload)
        os.replace(tmp, path)
    except OSError as exc:
        _STATS.write_failures += 1
        _note(path.parent, "not writable", exc)
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        return False
    _STATS.stored += 1
    return True


def cached_arrays(kind: str, parts: object, build: Callable[[], Arrays]) -> Arrays:
    """The entry for (kind, parts): loaded if valid, else built, stored and returned."""
    key = design_key(kind, parts)
    hit = load(kind, key)
    if hit is not None:
        return hit
    arrays = build()
    store(kind, key, arrays)
    return arrays


def check_assumptions(system: SandwichedSystem) -> None:
    """:func:`dcv_control.core.model.check_assumptions`, run once per system on disk.

    Raises
    ------
    AssumptionError
        As the uncached check (a failing check is never stored).
    """
    s = system
    parts = (s.p, s.q, s.q1, s.q2, s.c1, s.c2, s.tau, s.A0, s.B0, s.C0, s.A1, s.B1, s.C1)

    def build() -> Arrays:
        model.check_assumptions(system)
        return {"passed": np.ones(1)}

    cached_arrays("assumptions", parts, build)


def validate_design(system: SandwichedSystem, gains: Gains) -> DesignMatrices:
    """:func:`dcv_control.core.model.validate_design` with the assumption check cached."""
    check_assumptions(system)
    return model.design_matrices(system, gains)


def upper(a: FloatArray) -> FloatArray:
    """The upper triangle of a square matrix, row by row (what a kernel entry stores)."""
    return np.asarray(a[np.triu_indices(a.shape[0])])


def from_upper(tri: FloatArray, n: int, fill: float) -> FloatArray:
    """The (n, n) read-only matrix of an upper triangle, ``fill`` below it."""
    full = np.full((n, n), fill)
    full[np.triu_indices(n)] = tri
    full.setflags(write=False)
    return full


#: The in-process memories of the designs cached here (each registered by its owner).
_MEMORIES: list[dict[Any, Any]] = []


def process_memory() -> dict[Any, Any]:
    """A new in-process memory of designs (bounded; emptied by :func:`clear_memory`)."""
    memory: dict[Any, Any] = {}
    _MEMORIES.append(memory)
    return memory


def remember(memory: dict[Any, Any], key: object, value: Any) -> None:
    """Keep ``value`` under ``key`` in ``memory`` (forgetting all once it is full)."""
    if len(memory) >= _MEMORY_SIZE:
        memory.clear()
    memory[key] = value


def clear_memory() -> None:
    """Forget the designs kept in this process (the disk entries stay)."""
    for memory in _MEMORIES:
        memory.clear()
