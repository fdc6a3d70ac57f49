"""A delay-compensated observer for a general system (X in R^n, Y in R^m).

The realisation of the DCV observer (``docs/observer.md`` section 5) with vector ODEs:

1. *Delayed observer*: the tau = 0 observer on the delayed axis. At real step k the
   sample of delayed time t_j = t_k - tau arrives, ``(y, y') = (C1 Y(t_j), C1 Y'(t_j))``
   (the output and its derivative: the DCV's accelerometer measures Y'), and the copy of the
   plant steps t_{j-1} -> t_j (:class:`dcv_control.core.general.plant.VectorPlant`) with the
   injections of ``docs/observer.md`` section 2 (signs as derived there)::

       h1 = q1 K1(1) eps,  h2 = -q1 phi(x,1) eps,  h3 = -q1 psi(x,1) eps,
       w^(1) = q z^(1) + C1 Y^ + q eps + y~,   Y^' = A1 Y^ + B1 z^(1) + L1 y~,

   y~ = y - C1 Y^ and eps the estimate of z~(1) = r0(s)^-1 y~, r0 = C1 (sI - A1 + L1 C1)^-1 B1.
   For m = 1 eps = (y~' - Abar1 y~)/(C1 B1) exactly. For m > 1 Y~ is not known from y~, and
   eps comes from a left inverse of (C1, Abar1, B1): a state zeta (m,) with
   ``zeta' = P Abar1 zeta + B1 y~'/(C1 B1)``, P = I - B1 C1/(C1 B1), reset at every sample to
   ``C1 zeta = y~``; then ``eps = (y~' - C1 Abar1 zeta)/(C1 B1)``. The error Y~ - zeta lies in
   ker C1 and decays with the invariant zeros of (C1, A1, B1) (which must lie in Re s < 0:
   the delayed-axis form of Assumption 4, the paper's being those of (C1 e^{-tau A1}, A1,
   B1); identical for m = 1). The injections enter as sources held over the step (first
   order in time), the boundary injection exactly at t_j.
2. *Predictor*: ``x^p_k = S^nd x^d_{k-nd} + sum S^i G U``, kept as ``x^p_k += S^nd Delta_j``
   at each delayed update (Delta_j is linear in (eps_{j-1}, y~_{j-1}, eps_j, y~_j): four
   profiles propagated nd steps once at design) and ``x^p_{k+1} = S x^p_k + G U_k``; every
   nd delayed updates x^p is recomputed from x^d over the last nd forces (the open-loop map
   S may be unstable and would amplify rounding). O(N) per step on average.

Nothing here imports ROS.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import scipy.linalg

from dcv_control.core.general.controller import VectorEstimate
from dcv_control.core.general.plant import VectorPlant
from dcv_control.core.general.system import FloatArray, GeneralSystem, transfer_zeros
from dcv_control.core.model import Gains, ModelError, design_matrices
from dcv_control.core.observer_kernels import solve_observer_kernels

__all__ = ["VectorObserver", "VectorObserverError"]


class VectorObserverError(ModelError):
    """The system or data are outside what the general observer supports."""


def _copy(e: VectorEstimate) -> VectorEstimate:
    return VectorEstimate(X=e.X.copy(), Y=e.Y.copy(), z=e.z.copy(), w=e.w.copy())


def _flat(e: VectorEstimate) -> FloatArray:
    return np.concatenate([e.X, e.Y, e.z, e.w])


class VectorObserver:
    """The general observer: :meth:`update` with each delayed sample, :meth:`advance` with
    the force held over the step; :attr:`estimate` is the prediction at the current time.

    Parameters
    ----------
    system : a general system (q1 = q2); gains : L0 (n, 1), L1 (m, 1) are used.
    N : cells of the grid (dt = 1/(N q1)); n_delay : the delay tau in whole steps.
    initial : the initial estimate (default zero).

    Raises
    ------
    VectorObserverError
        If C1 B1 = 0 (relative degree > 1: eps would need y''), or (C1, A1, B1) has an
        invariant zero with Re s >= 0, or n_delay < 0.
    """

    def __init__(
        self,
        system: GeneralSystem,
        gains: Gains,
        N: int,
        n_delay: int,
        initial: VectorEstimate | None = None,
    ) -> None:
        s = system
        cb = float(s.C1[0] @ s.B1[:, 0])
        if abs(cb) <= 1e-12 * float(np.linalg.norm(s.C1) * np.linalg.norm(s.B1)):
            raise VectorObserverError(
                "C1 B1 = 0: the observer needs relative degree 1 of (C1, A1, B1)"
            )
        zeros = transfer_zeros(s.A1, s.B1, s.C1)
        if zeros is not None and zeros.size and float(np.max(zeros.real)) >= 0.0:
            raise VectorObserverError(
                f"(C1, A1, B1) has invariant zeros {zeros.tolist()} with Re s >= 0: the "
                "delayed observer's left inverse would be unstable"
            )
        if n_delay < 0:
            raise VectorObserverError(f"n_delay = {n_delay} must be >= 0")
        design_matrices(s.sandwiched(), gains)
        self.system, self.N, self.n_delay, self.cb = s, N, int(n_delay), cb
        kern = solve_observer_kernels(s.sandwiched(), gains.L0, N)
        self.h1 = s.q1 * kern.K1_at_1
        self.h2 = -s.q1 * kern.phi_at_y1
        self.h3 = -s.q1 * kern.psi_at_y1
        self.L1 = np.asarray(gains.L1, dtype=np.float64).reshape(-1)
        self.abar1 = s.A1 - np.outer(self.L1, s.C1[0])
        start = initial if initial is not None else VectorEstimate(
            X=np.zeros(s.n), Y=np.zeros(s.m), z=np.zeros(N + 1), w=np.zeros(N + 1)
        )  # fmt: skip
        self.delayed = VectorPlant(s, N, _copy(start))
        self.predicted = VectorPlant(s, N, _copy(start))
        self.dt = self.delayed.dt
        self._inverse_filter()
        self._profiles()
        self._forces: deque[float] = deque(maxlen=self.n_delay + 1)
        self._prev = (0.0, 0.0)
        self._ydot_prev = 0.0
        self.zeta = np.zeros(s.m)
        self.k = 0
        self.last_eps = 0.0
        self.last_ytilde = 0.0

    def _inverse_filter(self) -> None:
        """zeta' = P Abar1 zeta + B1 y~'/(C1 B1), discretised with y~' held over the step."""
        s, m = self.system, self.system.m
        P = np.eye(m) - np.outer(s.B1[:, 0], s.C1[0]) / self.cb
        aug = np.zeros((m + 1, m + 1))
        aug[:m, :m] = P @ self.abar1 * self.dt
        aug[:m, m] = s.B1[:, 0] / self.cb * self.dt
        ex = scipy.linalg.expm(aug)
        self._zeta_a, self._zeta_b = ex[:m, :m], ex[:m, m]

    def _profiles(self) -> None:
        """Delta_j = eps_prev P1 + y~_prev P2 + eps P3 + y~ P4, and S^nd of each."""
        s, N, dt = self.system, self.N, self.dt
        zero = VectorEstimate(
            X=np.zeros(s.n), Y=np.zeros(s.m), z=np.zeros(N + 1), w=np.zeros(N + 1)
        )
        p1 = _copy(zero)  # the sources h1, h2, h3 over one step, boundary values restored
        p1.X[:] = dt * self.h1
        p1.z[:] = dt * self.h2
        p1.w[:] = dt * self.h3
        p1.z[0] = s.p * p1.w[0] + float(s.C0[0] @ p1.X)
        p1.w[N] = s.q * p1.z[N]
        p2 = _copy(zero)  # L1 y~ over one step
        p2.Y[:] = dt * self.L1
        p2.w[N] = float(s.C1[0] @ p2.Y)
        p3, p4 = _copy(zero), _copy(zero)  # the boundary injection q eps + y~ at t_j
        p3.w[N], p4.w[N] = s.q, 1.0
        self._delta = [p1, p2, p3, p4]
        propagated = []
        for p in self._delta:
            plant = VectorPlant(s, N, _copy(p))
            for _ in range(self.n_delay):
                plant.step(0.0)
            propagated.append(_flat(plant.state))
        self._delta_nd = np.stack(propagated)  # (4, n + m + 2(N+1))

    @property
    def estimate(self) -> VectorEstimate:
        """The predicted state at the current time t_k."""
        return self.predicted.state

    def update(self, sample: tuple[float, float] | None) -> VectorEstimate:
        """Take the delayed sample (y, y') of time t_k - tau (None while k < n_delay) and
        return the estimate at t_k.

        Raises
        ------
        VectorObserverError
            If a sample arrives before n_delay steps or none arrives after.
        """
        j = self.k - self.n_delay
        if (sample is None) != (j < 0):
            raise VectorObserverError(
                f"step {self.k}: a sample is expected from step n_delay = {self.n_delay} on"
            )
        if sample is not None:
            self._delayed_update(j, float(sample[0]), float(sample[1]))
        return self.estimate

    def _delayed_update(self, j: int, y: float, ydot: float) -> None:
        s, d = self.system, self.delayed
        eps_prev, yt_prev = self._prev
        if j > 0:
            d.step(self._forces[0])
            st = d.state
            for coef, p in ((eps_prev, self._delta[0]), (yt_prev, self._delta[1])):
                st.X[:] += coef * p.X
                st.Y[:] += coef * p.Y
                st.z[:] += coef * p.z
                st.w[:] += coef * p.w
            self.zeta = self._zeta_a @ self.zeta + self._zeta_b * self._ydot_prev
        st = d.state
        C1 = s.C1[0]
        yt = y - float(C1 @ st.Y)
        ydot_hat = float(C1 @ (s.A1 @ st.Y + s.B1[:, 0] * st.z[-1] + self.L1 * yt))
        yt_dot = ydot - ydot_hat
        self.zeta = self.zeta + s.B1[:, 0] * (yt - float(C1 @ self.zeta)) / self.cb  # C1 zeta = y~
        eps = (yt_dot - float(C1 @ (self.abar1 @ self.zeta))) / self.cb
        st.w[-1] += s.q * eps + yt
        coefs = np.array([eps_prev, yt_prev, eps, yt]) if j > 0 else np.array([0, 0, eps, yt])
        if self.n_delay > 0 and j % self.n_delay == 0:
            self._resynchronise()
        else:
            self._add_predicted(coefs @ self._delta_nd)
        self._prev = (eps, yt)
        self._ydot_prev = yt_dot
        self.last_eps, self.last_ytilde = eps, yt

    def _resynchronise(self) -> None:
        """x^p = S^nd x^d + sum S^i G U by stepping a copy of the delayed state over the last
        nd forces. The incremental update is the same map in exact arithmetic, but S may be
        unstable (an open loop that grows), and then its rounding grows with it; redone every
        nd steps it costs O(N) per step on average and keeps the drift at rounding level."""
        plant = VectorPlant(self.system, self.N, _copy(self.delayed.state))
        for U in list(self._forces)[-self.n_delay :]:
            plant.step(U)
        self.predicted.state = plant.state

    def _add_predicted(self, flat: FloatArray) -> None:
        s, st = self.system, self.predicted.state
        n, m, n1 = s.n, s.m, self.N + 1
        st.X[:] += flat[:n]
        st.Y[:] += flat[n : n + m]
        st.z[:] += flat[n + m : n + m + n1]
        st.w[:] += flat[n + m + n1 :]

    def advance(self, U: float) -> None:
        """The force (N) held over [t_k, t_{k+1}): the prediction steps, U is recorded."""
        self.predicted.step(U)
        self._forces.append(float(U))
        self.k += 1
