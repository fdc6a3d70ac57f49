"""The paper's law as linear functionals of the observer state (the realisation).

Z^ of ``eq:contran2``, g of ``eq:ta1``, alpha(1) and beta(0) are linear in
(X^, z^, w^, Y^): :func:`precompose` composes the first transformation
``eq:contran1a``-``eq:contran1b`` (trapezoid quadrature of the kernels) with them into
weight vectors once (:class:`LinearFunctional`, cached on disk by
:func:`cached_precompose`), so that each control step is four dot products of length N+1.
:func:`first_transformation` is the transformation itself (O(N^2), for checks).

Nothing here imports ROS.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from dcv_control.core import design_cache
from dcv_control.core.controller_kernels import ControllerKernels
from dcv_control.core.controller_target import FloatArray, TargetCoefficients, _scalar, _trap
from dcv_control.core.model import SandwichedSystem

__all__ = ["LinearFunctional", "cached_precompose", "first_transformation", "precompose"]


@dataclass(frozen=True)
class LinearFunctional:
    """f(X, z, w, Y) = cX X + wz . z + ww . w + cY Y (the precomposed weights)."""

    cX: float
    wz: FloatArray
    ww: FloatArray
    cY: float

    def __call__(self, X: float, z: FloatArray, w: FloatArray, Y: float) -> float:
        return float(self.cX * X + self.cY * Y + self.wz @ z + self.ww @ w)


def _transform_matrices(kern: ControllerKernels) -> tuple[FloatArray, ...]:
    """Quadrature matrices T with (T v)_i = int_{x_i}^1 Kernel(x_i, y) v(y) dy (trapezoid)."""
    N = kern.N
    h = 1.0 / N
    W = np.triu(np.full((N + 1, N + 1), h))
    W[np.arange(N + 1), np.arange(N + 1)] = 0.5 * h
    W[:, N] = 0.5 * h
    W[N, N] = 0.0
    return (W * kern.K3, W * kern.J3, W * kern.K2, W * kern.J2)


def first_transformation(
    kern: ControllerKernels, z: FloatArray, w: FloatArray, Y: float
) -> tuple[FloatArray, FloatArray]:
    """alpha, beta of ``eq:contran1a``-``eq:contran1b`` on the nodes (O(N^2), for checks)."""
    TK3, TJ3, TK2, TJ2 = _transform_matrices(kern)
    alpha = z - TK3 @ z - TJ3 @ w - kern.gamma * Y
    beta = w - TK2 @ z - TJ2 @ w - kern.lam * Y
    return alpha, beta


def precompose(
    system: SandwichedSystem, kern: ControllerKernels, tc: TargetCoefficients
) -> tuple[LinearFunctional, LinearFunctional, LinearFunctional, LinearFunctional]:
    """Weights of Z^ (eq:contran2), g (eq:ta1), alpha(1) and beta(0) as state functionals."""
    N = kern.N
    h = 1.0 / N
    wq = _trap(N + 1, h)
    C0 = _scalar(system.C0)
    TK3, TJ3, TK2, TJ2 = _transform_matrices(kern)

    def integral_of(ua: FloatArray, ub: FloatArray) -> tuple[FloatArray, FloatArray, float]:
        """int ua alpha + int ub beta = az . z + aw . w + aY Y."""
        va, vb = wq * ua, wq * ub
        az = va - TK3.T @ va - TK2.T @ vb
        aw = vb - TJ3.T @ va - TJ2.T @ vb
        aY = -float(va @ kern.gamma) - float(vb @ kern.lam)
        return az, aw, aY

    zz, zw, zY = integral_of(np.asarray(kern.Kbar1), np.asarray(kern.Kbar2))
    Zf = LinearFunctional(cX=1.0, wz=zz / C0, ww=zw / C0, cY=(zY + kern.Kbar3) / C0)
    # alpha(1) = z(1) - gamma(1) Y ; beta(0) = w(0) - int K2(0,.) z - int J2(0,.) w - lam(0) Y
    e_last = np.zeros(N + 1)
    e_last[N] = 1.0
    e_first = np.zeros(N + 1)
    e_first[0] = 1.0
    a1f = LinearFunctional(cX=0.0, wz=e_last, ww=np.zeros(N + 1), cY=-float(kern.gamma[N]))
    b0f = LinearFunctional(cX=0.0, wz=-TK2[0].copy(), ww=e_first - TJ2[0], cY=-float(kern.lam[0]))
    gz, gw, gY = integral_of(tc.M_alpha, tc.M_beta)
    gf = LinearFunctional(
        cX=tc.kz * Zf.cX,
        wz=tc.kz * Zf.wz + gz + tc.N1 * a1f.wz + tc.N2 * b0f.wz,
        ww=tc.kz * Zf.ww + gw + tc.N1 * a1f.ww + tc.N2 * b0f.ww,
        cY=tc.kz * Zf.cY + gY + tc.M_Y + tc.N1 * a1f.cY + tc.N2 * b0f.cY,
    )
    for f in (Zf, gf, a1f, b0f):
        f.wz.setflags(write=False)
        f.ww.setflags(write=False)
    return Zf, gf, a1f, b0f


def cached_precompose(
    system: SandwichedSystem, kern: ControllerKernels, tc: TargetCoefficients
) -> tuple[LinearFunctional, LinearFunctional, LinearFunctional, LinearFunctional]:
    """:func:`precompose`, cached on disk (O(N) numbers)."""
    C0 = float(np.asarray(system.C0, dtype=np.float64).reshape(-1)[0])
    parts = (
        dataclasses.astuple(kern.key),
        C0,
        (tc.M_alpha, tc.M_beta, tc.M_Y, tc.N1, tc.N2, tc.kz),
    )
    tags = ("Z", "g", "a1", "b0")

    def build() -> design_cache.Arrays:
        fs = precompose(system, kern, tc)
        out: design_cache.Arrays = {"scalars": np.array([v for f in fs for v in (f.cX, f.cY)])}
        for tag, f in zip(tags, fs, strict=True):
            out[f"{tag}_wz"], out[f"{tag}_ww"] = f.wz, f.ww
        return out

    got = design_cache.cached_arrays("controller-weights", parts, build)
    sc = got["scalars"]
    Zf, gf, a1f, b0f = (
        LinearFunctional(
            cX=float(sc[2 * i]), wz=got[f"{t}_wz"], ww=got[f"{t}_ww"], cY=float(sc[2 * i + 1])
        )
        for i, t in enumerate(tags)
    )
    return Zf, gf, a1f, b0f
