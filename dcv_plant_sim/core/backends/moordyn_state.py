"""Setting the MoorDyn line's node state from the package (the paper's initial data).

MoorDyn's Python API reads a line's nodes but sets them only through its whole-system
state (``Serialize`` / ``Deserialize``: 64-bit words, the doubles little-endian IEEE 754).
:func:`set_line_state` finds the line's node positions in that state by their depths
(the line MoorDyn starts hangs vertically, every node at its own depth): the time
integrator's rows (x, y, z, vx, vy, vz) of the N - 1 interior nodes and the line's own
position and velocity lists (N + 1 nodes, 3 words each, after a count word), writes the
given positions and velocities there, and loads the state back.

Nothing here imports ROS.
"""

from __future__ import annotations

from typing import Any

import cmoordyn  # type: ignore[import-not-found]
import numpy as np
from numpy.typing import NDArray

__all__ = ["set_line_state"]


def _runs(words: NDArray[np.float64], z: NDArray[np.float64], stride: int) -> list[int]:
    """Indices i with words[i + stride j] == z[j] for every j (exact doubles)."""
    n = z.size
    span = stride * (n - 1)
    hits = np.flatnonzero(words[: words.size - span] == z[0])
    return [int(i) for i in hits if np.array_equal(words[i : i + span + 1 : stride], z)]


def set_line_state(
    system: Any, line: Any, segments: int, pos: NDArray[np.float64], vel: NDArray[np.float64]
) -> None:
    """Give the line's nodes 0..N the positions ``pos`` and velocities ``vel`` (m, m/s;
    shape (N + 1, 3), MoorDyn's axes); ValueError if the state layout is not found."""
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
        for j in range(3):
            words[start + j : start + j + 6 * (n - 1) : 6] = pos[1:n, j]
            words[start + 3 + j : start + 3 + j + 6 * (n - 1) : 6] = vel[1:n, j]
    for i in lists:
        start = i - 2
        rd = start + 3 * (n + 1) + 1
        for j in range(3):
            words[start + j : start + j + 3 * (n + 1) : 3] = pos[:, j]
            words[rd + j : rd + j + 3 * (n + 1) : 3] = vel[:, j]
    cmoordyn.deserialize(system, bytes(blob))
