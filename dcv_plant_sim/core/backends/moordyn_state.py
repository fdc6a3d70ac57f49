"""Setting the MoorDyn line's node state from the package (the paper's initial data).

MoorDyn's Python API reads a line's nodes but sets them only through its whole-system
state (``Serialize`` / ``Deserialize``: 64-bit words, the doubles little-endian IEEE 754).
:func:`set_line_lateral_state` finds the line's node positions in that state by their
depths (the still-water line is vertical, every node at its own depth): the time
integrator's rows (x, y, z, vx, vy, vz) of the N - 1 interior nodes and the line's own
position and velocity lists (N + 1 nodes, 3 words each, after a count word), writes the
lateral position and velocity and the static depth, and loads the state back.

Nothing here imports ROS.
"""

from __future__ import annotations

from typing import Any

import cmoordyn  # type: ignore[import-not-found]
import numpy as np
from numpy.typing import NDArray

__all__ = ["set_line_lateral_state"]


def _runs(words: NDArray[np.float64], z: NDArray[np.float64], stride: int) -> list[int]:
    """Indices i with words[i + stride j] == z[j] for every j (exact doubles)."""
    n = z.size
    span = stride * (n - 1)
    hits = np.flatnonzero(words[: words.size - span] == z[0])
    return [int(i) for i in hits if np.array_equal(words[i : i + span + 1 : stride], z)]


def set_line_lateral_state(
    system: Any,
    line: Any,
    segments: int,
    u: NDArray[np.float64],
    ut: NDArray[np.float64],
    height: NDArray[np.float64],
) -> None:
    """Give the line's nodes 0..N the lateral (x) displacement ``u`` (m), velocity ``ut``
    (m/s) and height ``height`` (m, MoorDyn's z: the still-water static shape); ValueError
    if the state layout is not found."""

    n = segments
    z = np.array([cmoordyn.line_get_node_pos(line, i)[2] for i in range(n + 1)])
    if np.unique(z).size != z.size:
        raise ValueError("the line's nodes do not have distinct depths (not hanging still)")
    blob = bytearray(cmoordyn.serialize(system))
    words = np.frombuffer(blob, dtype="<f8")
    rows = _runs(words, z[1:n], 6)  # integrator rows: x, y, z, vx, vy, vz
    lists = _runs(words, z, 3)  # the line's r (then rd) lists
    if not rows or not lists:
        raise ValueError(
            "cannot map the initial data onto the MoorDyn line: its node state was not "
            "found in MoorDyn's serialized state (a MoorDyn version other than 2.7.x?)"
        )
    for i in rows:
        start = i - 2
        words[start : start + 6 * (n - 1) : 6] = u[1:n]
        words[start + 2 : start + 2 + 6 * (n - 1) : 6] = height[1:n]
        words[start + 3 : start + 3 + 6 * (n - 1) : 6] = ut[1:n]
    for i in lists:
        start = i - 2
        words[start : start + 3 * (n + 1) : 3] = u
        words[start + 2 : start + 2 + 3 * (n + 1) : 3] = height
        rd = start + 3 * (n + 1) + 1
        words[rd : rd + 3 * (n + 1) : 3] = ut
    cmoordyn.deserialize(system, bytes(blob))
