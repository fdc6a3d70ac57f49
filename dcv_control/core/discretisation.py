"""Discretised sandwiched ODE-PDE-ODE system on the characteristic grid.

The normalised plant (``eq:plant1``-``eq:plant6``, DCV form ``eq:x1``-``eq:5.4b``) on
x in [0, 1], scalar case n = m = 1::

    X'(t)   = A0 X + E0 w(0,t) + B0 U + X_input(t)
    z(0,t)  = p w(0,t) + C0 X(t)
    z_t     = -q1 z_x - c1 (z + w) + z_source(x,t)
    w_t     =  q2 w_x - c2 (z + w) + w_source(x,t)
    w(1,t)  = q z(1,t) + C1 Y(t) + w1_injection(t)
    Y'(t)   = A1 Y + B1 z(1,t) + Y_input(t)

Grid
----
Nodes x_j = j / N, j = 0..N, step dt with q1 dt = q2 dt = dx = 1/N
(:class:`dcv_control.core.grid.CharacteristicGrid`). Along a characteristic z moves right and
w moves left by exactly one node per step, so transport is exact (no numerical diffusion).

Scheme (one step t_k -> t_{k+1} = t_k + dt, U held constant over the step)
--------------------------------------------------------------------------
1. *Interior shift and in-domain coupling.* Integrating ``dz/dt = -c1 (z + w) + s_z`` along
   the characteristic from (x_{j-1}, t_k) to (x_j, t_{k+1}) with the trapezoid rule, and
   ``dw/dt = -c2 (z + w) + s_w`` from (x_{j+1}, t_k) to (x_j, t_{k+1})::

       z_j' = z_{j-1} + dt/2 [-c1 (z_{j-1} + w_{j-1}) - c1 (z_j' + w_j') + s_z(x_{j-1}, t_k)
                               + s_z(x_j, t_{k+1})]
       w_j' = w_{j+1} + dt/2 [-c2 (z_{j+1} + w_{j+1}) - c2 (z_j' + w_j') + s_w(x_{j+1}, t_k)
                               + s_w(x_j, t_{k+1})]

   For interior nodes j = 1..N-1 this is a constant 2x2 linear system per node
   (determinant ``1 + c1 dt/2 + c2 dt/2``), solved in closed form, vectorised.
2. *ODEs.* X and Y are advanced with the exact exponential for an input that is linear in
   time over the step (the boundary traces w(0,.) and z(1,.) interpolated linearly between
   t_k and t_{k+1}; X_input, Y_input either held or linear)::

       X' = e^{A0 dt} X + W0 g(t_k) + W1 g(t_{k+1}),  g = E0 w(0) + B0 U + X_input,
       W1 = dt phi2(A0 dt),  W0 = dt (phi1(A0 dt) - phi2(A0 dt)),
       phi1(a) = (e^a - 1)/a,  phi2(a) = (e^a - 1 - a)/a^2.

3. *Boundary nodes.* At x = 0 the unknowns (w_0', X') satisfy the trapezoid characteristic
   equation for w_0' (which contains z_0' = p w_0' + C0 X') and the exponential update of X,
   a 2x2 linear system solved in closed form; likewise (z_N', Y') at x = 1 with
   w_N' = q z_N' + C1 Y' + w1_injection. The boundary conditions therefore hold exactly at
   every node time.

Accuracy: every ingredient (trapezoid along characteristics, linear interpolation of the
boundary traces in the exponential integrator) has local truncation error O(dt^3) for
smooth data, so the scheme is second order in dt (and in dx = q1 dt) globally. With
c1 = c2 = 0 and no sources the interior update is a pure copy, so transport is exact to
the last bit.

Grid-scale caveat: for data that alternate in sign from node to node along a
characteristic (the Nyquist mode, Im s = pi/dt), the trapezoid average of z + w vanishes,
so -c (z + w) does not damp them: the one-step map has |mu| = 1 + O(dt^2) there instead of
the model's decay rate -(c1 + c2)/2 (see ``docs/open_loop_modes.md``; ~1e-10 1/s at
N = 2028). Smooth data hardly excite these modes.

Sources are rates (units of z per second). Each of ``z_source`` and ``w_source`` is
``None``, one array of shape (N+1,) held over the step (its spatial variation is still
integrated with the trapezoid rule along the characteristic), or a pair
``(s(t_k), s(t_{k+1}))`` of such arrays (second order in time for a time-varying source).
``X_input`` and ``Y_input`` are rates (units of X, Y per second): a float held over the
step or a pair ``(value at t_k, value at t_{k+1})``. ``w1_injection`` is the value added to
the boundary condition at x = 1 at time t_{k+1}.

Cost: O(N) per step, about 15 vectorised numpy operations plus scalar boundary algebra;
:class:`StepCoefficients` holds every exponential so that the hot loop does no ``expm``.
:class:`RowStepper` is the same step, bit for bit, for states kept as rows of two
preallocated buffers (the plant, the observer): one call of the compiled loop of
:mod:`dcv_control.core.characteristic_kernel` per row and step (one pass over the nodes).

This module gathers the parts under one name: the state and input types
(:mod:`~dcv_control.core.sandwich_state`), the step coefficients
(:mod:`~dcv_control.core.step_coefficients`), the step itself
(:mod:`~dcv_control.core.characteristic_scheme`) and the row stepper
(:mod:`~dcv_control.core.row_stepper`).

Nothing here imports ROS.
"""

from __future__ import annotations

from dcv_control.core.characteristic_scheme import sandwich_step, sandwich_step_into
from dcv_control.core.row_stepper import RowStepper
from dcv_control.core.sandwich_state import (
    DiscretisationError,
    FloatArray,
    SandwichState,
    ScalarInput,
    SourceSpec,
)
from dcv_control.core.step_coefficients import (
    CFL_RELATIVE_TOLERANCE,
    SPEED_RELATIVE_TOLERANCE,
    StepCoefficients,
    coefficients_for,
)

__all__ = [
    "CFL_RELATIVE_TOLERANCE",
    "SPEED_RELATIVE_TOLERANCE",
    "DiscretisationError",
    "FloatArray",
    "RowStepper",
    "SandwichState",
    "ScalarInput",
    "SourceSpec",
    "StepCoefficients",
    "coefficients_for",
    "sandwich_step",
    "sandwich_step_into",
]
