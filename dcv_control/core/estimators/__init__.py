"""State estimators behind one seam, chosen by the ``observer.estimator`` parameter.

:data:`ESTIMATORS` is the registry (name -> "module:Class", imported when a run selects
it); the base class and the checklist for adding one are in
:class:`~dcv_control.core.estimators.base.Estimator`. ``paper`` is the paper's
delay-compensated observer (:class:`dcv_control.core.observer.Observer`), the default.
"""

from __future__ import annotations

from dcv_control.core.estimators.base import Estimator, EstimatorContext
from dcv_control.core.model import ModelError
from dcv_control.core.plugins import load_plugins, resolve_class

__all__ = [
    "DEFAULT_ESTIMATOR",
    "ESTIMATORS",
    "Estimator",
    "EstimatorContext",
    "EstimatorError",
    "estimator_class",
    "estimator_names",
    "make_estimator",
    "register_estimator",
]

#: ``observer.estimator`` value -> "module:Class" of its estimator.
ESTIMATORS: dict[str, str] = {
    "paper": "dcv_control.core.observer:Observer",
    "kalman": "dcv_control.core.estimators.kalman:KalmanEstimator",
}
DEFAULT_ESTIMATOR = "paper"


class EstimatorError(ModelError):
    """An estimator cannot be found or built."""


def register_estimator(name: str, path: str) -> None:
    """Register the estimator class at ``path`` ("module:Class") as ``name``."""
    if not name.isidentifier() or path.count(":") != 1:
        raise EstimatorError(f"estimator {name!r} at {path!r}: need an identifier and module:Class")
    ESTIMATORS[name] = path


def estimator_names() -> tuple[str, ...]:
    """Every registered ``observer.estimator`` value, the default first (plugins loaded)."""
    load_plugins()
    return (DEFAULT_ESTIMATOR, *sorted(n for n in ESTIMATORS if n != DEFAULT_ESTIMATOR))


def estimator_class(name: str) -> type[Estimator]:
    """The estimator registered as ``name`` (EstimatorError naming the known ones)."""
    load_plugins()
    path = ESTIMATORS.get(name)
    if path is None:
        known = ", ".join(repr(n) for n in estimator_names())
        raise EstimatorError(f"observer.estimator = {name!r} is not known; known: {known}")
    cls: type[Estimator] = resolve_class(path, Estimator, f"observer.estimator = {name!r}")
    return cls


def make_estimator(name: str, context: EstimatorContext) -> Estimator:
    """Design the estimator ``name`` for ``context``."""
    return estimator_class(name).from_context(context)
