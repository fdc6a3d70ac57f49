"""Crane force laws behind one seam, chosen by the ``controller.law`` parameter.

``LAWS`` is the registry: name -> :class:`~dcv_control.core.laws.base.ControlLaw` subclass.
Adding a law is one module here, one entry in the registry ``LAWS`` (or
:func:`register_law` from a ``DCV_PLUGINS`` module) and its tests (the checklist is in
the docstring of :class:`~dcv_control.core.laws.base.ControlLaw` and in
``docs/architecture.md``).
"""

from __future__ import annotations

from dcv_control.core.laws.base import SAFE_FORCE, ControlLaw, LawContext, LawError
from dcv_control.core.laws.mpc import MpcLaw
from dcv_control.core.laws.paper import PaperLaw
from dcv_control.core.laws.positioning import PositioningLaw
from dcv_control.core.laws.simple import ConstantLaw, OffLaw
from dcv_control.core.parameters import ParameterSpec

__all__ = [
    "DEFAULT_LAW",
    "LAWS",
    "SAFE_FORCE",
    "ControlLaw",
    "LawContext",
    "LawError",
    "law_class",
    "law_names",
    "law_parameters",
    "make_law",
    "register_law",
]

#: name -> law class. The paper's law is the default and the reference.
LAWS: dict[str, type[ControlLaw]] = {
    cls.name: cls for cls in (PaperLaw, PositioningLaw, OffLaw, ConstantLaw, MpcLaw)
}
DEFAULT_LAW = PaperLaw.name


def register_law(cls: type[ControlLaw]) -> type[ControlLaw]:
    """Register ``cls`` as ``controller.law: cls.name`` (from a ``DCV_PLUGINS`` module; its
    parameters are in the schema when the plugin is imported before it)."""
    if not (isinstance(cls, type) and issubclass(cls, ControlLaw)):
        raise LawError(f"{cls!r} is not a ControlLaw")
    LAWS[cls.name] = cls
    return cls


def law_names() -> tuple[str, ...]:
    """Every registered law name, the default first."""
    return (DEFAULT_LAW, *sorted(n for n in LAWS if n != DEFAULT_LAW))


def law_class(name: str) -> type[ControlLaw]:
    """The law registered as ``name`` (LawError naming the known ones otherwise)."""
    cls = LAWS.get(name)
    if cls is None:
        known = ", ".join(repr(n) for n in law_names())
        raise LawError(f"controller.law = {name!r} is not a known law; known laws: {known}")
    return cls


def make_law(name: str, context: LawContext) -> ControlLaw:
    """Build (design) the law ``name`` for ``context``."""
    return law_class(name)(context)


def law_parameters() -> tuple[ParameterSpec, ...]:
    """The parameters every registered law declares (for the schema)."""
    return tuple(p for cls in LAWS.values() for p in cls.parameters)
