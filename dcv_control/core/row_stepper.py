"""The characteristic-grid step for states kept as rows of two preallocated buffers.

:class:`RowStepper` is :func:`dcv_control.core.characteristic_scheme.sandwich_step_into`,
bit for bit, in the form the plant and the observer run every step: one call of the
compiled loop of :mod:`dcv_control.core.characteristic_kernel` per row and step.

Nothing here imports ROS.
"""

from __future__ import annotations

import numpy as np

from dcv_control.core import characteristic_kernel
from dcv_control.core.characteristic_scheme import sandwich_step_into
from dcv_control.core.sandwich_state import DiscretisationError, FloatArray, SandwichState
from dcv_control.core.step_coefficients import StepCoefficients

__all__ = ["RowStepper"]


class RowStepper:
    """:func:`sandwich_step_into` for states held as rows of two preallocated buffers.

    The hot-loop form of the step used by the plant and the observer. Each of the buffers
    ``a`` and ``b`` has shape (r, head + 2 (N + 1)), C-contiguous; row i holds ``head``
    leading entries (not touched), then z_0..z_N, then w_0..w_N. A step a -> b
    (direction 0) or b -> a (direction 1) of one row is one call of the compiled
    :func:`dcv_control.core.characteristic_kernel.characteristic_step` on views built once; its
    arithmetic is that of :func:`sandwich_step_into`, element by element and in the same
    order, so the results are bit-for-bit identical. Without numba the step falls back to
    :func:`sandwich_step_into` on the same views (same numbers, slower).

    Parameters
    ----------
    coeffs : step coefficients (N, a1, a2, boundary scalars).
    a, b : the two state buffers, float64, shape (r, head + 2 (N + 1)), C-contiguous.
    head : leading entries per row (e.g. 2 for a row [X, Y, z, w]).

    Raises
    ------
    DiscretisationError
        If a buffer has the wrong shape, dtype or layout.
    """

    def __init__(
        self, coeffs: StepCoefficients, a: FloatArray, b: FloatArray, *, head: int = 0
    ) -> None:
        co = coeffs
        N = co.N
        n1 = N + 1
        width = head + 2 * n1
        for arr in (a, b):
            if arr.dtype != np.float64 or not arr.flags.c_contiguous or arr.ndim != 2:
                raise DiscretisationError("RowStepper buffers must be 2-D C-contiguous float64")
        if a.shape != b.shape or a.shape[1] != width:
            raise DiscretisationError(
                f"RowStepper buffers have shapes {a.shape}, {b.shape}; expected (r, {width})"
            )
        self.coefficients = co
        self.rows = int(a.shape[0])
        self.head = head
        self.compiled = characteristic_kernel.AVAILABLE
        characteristic_kernel.warm_up()
        self._co = characteristic_kernel.kernel_coefficients(co)
        h = head
        bufs = (a, b)
        # per direction d (source bufs[d], target bufs[1 - d]) and row i: (z, w, z', w')
        self._views: list[list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]]] = [
            [
                (
                    bufs[d][i, h : h + n1],
                    bufs[d][i, h + n1 :],
                    bufs[1 - d][i, h : h + n1],
                    bufs[1 - d][i, h + n1 :],
                )
                for i in range(self.rows)
            ]
            for d in (0, 1)
        ]

    def step(
        self,
        d: int,
        row: int,
        X: float,
        Y: float,
        U: float,
        yi0: float = 0.0,
        yi1: float = 0.0,
        s_now: FloatArray | None = None,
        s_next: FloatArray | None = None,
        accumulate: FloatArray | None = None,
    ) -> tuple[float, float]:
        """One step of one row in direction d; returns (X', Y').

        ``X``, ``Y`` are the row's ODE states at t_k and ``U`` its force;
        ``(yi0, yi1)`` is the Y input rate at (t_k, t_{k+1}) (``Y_input``); ``s_now``,
        ``s_next`` are optional prescaled (times dt/2) node sources (N+1,) at t_k and
        t_{k+1}, the same for z and w (``z_source = w_source = (s_now, s_next)`` with
        ``sources_prescaled``). No X input and no w(1) injection. ``accumulate`` (N+1,)
        optionally receives ``+= z' + w'`` (a running sum of sigma).
        """
        z, w, zo, wo = self._views[d][row]
        shape = z.shape
        empty = characteristic_kernel.EMPTY
        if s_now is None or s_next is None:
            if s_now is not s_next:
                raise DiscretisationError("RowStepper.step: give both s_now and s_next, or neither")
            sources = (empty, empty)
        elif s_now.shape != shape:
            raise self._shape_error("s_now", s_now.shape)
        elif s_next.shape != shape:
            raise self._shape_error("s_next", s_next.shape)
        else:
            sources = (s_now, s_next)
        if accumulate is None:
            acc = empty
        elif accumulate.shape == shape:
            acc = accumulate
        else:
            raise self._shape_error("accumulate", accumulate.shape)
        if self.compiled:
            return characteristic_kernel.characteristic_step(
                z, w, zo, wo, *sources, acc, self._co, X, Y, U, yi0, yi1
            )
        src = None if s_now is None else sources
        X_new, Y_new = sandwich_step_into(
            SandwichState(X=X, Y=Y, z=z, w=w),
            U,
            self.coefficients,
            zo,
            wo,
            z_source=src,
            w_source=src,
            Y_input=(yi0, yi1),
            sources_prescaled=True,
        )
        if accumulate is not None:
            accumulate += zo + wo
        return X_new, Y_new

    def _shape_error(self, name: str, got: object) -> DiscretisationError:
        n1 = self.coefficients.N + 1
        return DiscretisationError(f"RowStepper.step: {name} has shape {got}, expected ({n1},)")
