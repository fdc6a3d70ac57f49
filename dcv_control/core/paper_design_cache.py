"""The paper's kernel designs in the design cache: the controller's boundary kernels and
residuals, the observer's kernels (:mod:`dcv_control.core.design_cache` is the store).

Entries: ``controller-kernels`` (Kbar1..6, gamma, lambda; the kernel key),
``controller-kernel-matrices`` (K3, J3, K2, J2, upper triangles, loaded on first access),
``controller-residuals``, ``observer-kernels`` (K1 and the traces of psi, phi) and
``observer-kernel-fields`` (psi, phi, loaded on first access).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from dcv_control.core import controller_kernels as ck
from dcv_control.core import design_cache
from dcv_control.core import observer_kernels as ok
from dcv_control.core.model import Gains, SandwichedSystem

__all__ = ["controller_kernels", "kernel_residuals", "observer_kernels"]

FloatArray = NDArray[np.float64]


# ------------------------------------------------------------------ controller kernels

_CONTROLLER_MEMORY: dict[ck.KernelKey, ck.ControllerKernels] = design_cache.process_memory()


class _StoredMatrices:
    """Loads K3, J3, K2, J2 from the cache (solving them again if the entry is bad)."""

    def __init__(self, key: ck.KernelKey) -> None:
        self.key = key

    def __call__(self) -> ck.KernelMatrices:
        def build() -> design_cache.Arrays:
            return _matrix_arrays(ck._solve_cached(self.key).matrices)

        got = design_cache.cached_arrays(
            "controller-kernel-matrices", dataclasses.astuple(self.key), build
        )
        n = self.key.N + 1
        K3, J3, K2, J2 = (
            design_cache.from_upper(got[name], n, 0.0) for name in ("K3", "J3", "K2", "J2")
        )
        return K3, J3, K2, J2


def _matrix_arrays(m: ck.KernelMatrices) -> design_cache.Arrays:
    return {
        name: design_cache.upper(a) for name, a in zip(("K3", "J3", "K2", "J2"), m, strict=True)
    }


def controller_kernels(system: SandwichedSystem, gains: Gains, N: int) -> ck.ControllerKernels:
    """:func:`~dcv_control.core.controller_kernels.solve_controller_kernels`, cached on disk.

    Same arguments, errors and numbers; after a warm start the (N+1)^2 matrices are read
    from the cache only when first accessed.
    """
    key = ck.KernelKey.from_system(system, gains, N)
    kern = _CONTROLLER_MEMORY.get(key)
    if kern is not None:
        return kern
    parts = dataclasses.astuple(key)
    entry = design_cache.design_key("controller-kernels", parts)
    got = design_cache.load("controller-kernels", entry)
    if got is None:
        kern = ck.solve_controller_kernels(system, gains, N)
        names = ("x", "gamma", "lam", "Kbar1", "Kbar2", "Kbar4", "Kbar5")
        arrays: design_cache.Arrays = {name: getattr(kern, name) for name in names}
        arrays["scalars"] = np.array([kern.Kbar3, kern.Kbar6, kern.solve_time])
        if design_cache.store("controller-kernels", entry, arrays):
            matrices = design_cache.design_key("controller-kernel-matrices", parts)
            design_cache.store(
                "controller-kernel-matrices", matrices, _matrix_arrays(kern.matrices)
            )
    else:
        kb3, kb6, solve_time = (float(v) for v in got["scalars"])
        kern = ck.ControllerKernels(
            key=key,
            x=got["x"],
            gamma=got["gamma"],
            lam=got["lam"],
            Kbar1=got["Kbar1"],
            Kbar2=got["Kbar2"],
            Kbar4=got["Kbar4"],
            Kbar5=got["Kbar5"],
            Kbar3=kb3,
            Kbar6=kb6,
            solve_time=solve_time,
            matrix_source=_StoredMatrices(key),
        )
    design_cache.remember(_CONTROLLER_MEMORY, key, kern)
    return kern


def kernel_residuals(kern: ck.ControllerKernels) -> dict[str, float]:
    """:func:`~dcv_control.core.controller_kernels.kernel_residuals`, cached on disk."""

    def build() -> design_cache.Arrays:
        res = ck.kernel_residuals(kern)
        return {"names": np.array(list(res)), "values": np.array(list(res.values()))}

    got = design_cache.cached_arrays("controller-residuals", dataclasses.astuple(kern.key), build)
    return {str(n): float(v) for n, v in zip(got["names"], got["values"], strict=True)}


# -------------------------------------------------------------------- observer kernels

_OBSERVER_MEMORY: dict[ok.KernelCoefficients, ok.ObserverKernels] = design_cache.process_memory()


class _StoredFields:
    """Loads psi, phi from the cache (solving them again if the entry is bad)."""

    def __init__(self, co: ok.KernelCoefficients) -> None:
        self.co = co

    def __call__(self) -> ok.KernelFields:
        def build() -> design_cache.Arrays:
            psi, phi = ok._solve_cached(self.co).fields
            return {"psi": design_cache.upper(psi), "phi": design_cache.upper(phi)}

        got = design_cache.cached_arrays("observer-kernel-fields", _observer_parts(self.co), build)
        n = self.co.N + 1
        return design_cache.from_upper(got["psi"], n, np.nan), design_cache.from_upper(
            got["phi"], n, np.nan
        )


def _observer_parts(co: ok.KernelCoefficients) -> tuple[object, ...]:
    return (co.A0, co.E0, co.C0, co.L0, co.p, co.q1, co.q2, co.c1, co.c2, co.N)


def observer_kernels(
    system: SandwichedSystem, L0: FloatArray | float, N: int
) -> ok.ObserverKernels:
    """:func:`~dcv_control.core.observer_kernels.solve_observer_kernels`, cached on disk.

    Same arguments, errors and numbers; after a warm start psi and phi are read from the
    cache only when first accessed.
    """
    co = ok.kernel_coefficients(system, L0, N)
    kern = _OBSERVER_MEMORY.get(co)
    if kern is not None:
        return kern
    entry = design_cache.design_key("observer-kernels", _observer_parts(co))
    got = design_cache.load("observer-kernels", entry)
    if got is None:
        kern = ok.solve_observer_kernels(system, L0, N)
        arrays: design_cache.Arrays = {"x": kern.x, "K1": kern.K1, "traces": kern.traces}
        if design_cache.store("observer-kernels", entry, arrays):
            psi, phi = kern.fields
            fields = design_cache.design_key("observer-kernel-fields", _observer_parts(co))
            design_cache.store(
                "observer-kernel-fields",
                fields,
                {"psi": design_cache.upper(psi), "phi": design_cache.upper(phi)},
            )
    else:
        kern = ok.ObserverKernels(
            coefficients=co,
            x=got["x"],
            K1=got["K1"],
            traces=got["traces"],
            field_source=_StoredFields(co),
        )
    design_cache.remember(_OBSERVER_MEMORY, co, kern)
    return kern
