"""The names of the plant backends (``sim.plant``) and where each one lives.

The backends themselves are in :mod:`dcv_plant_sim.core.backends` (the plant package, a
leaf above this layer); this table lets the schema list the choices of ``sim.plant`` and
the plant package import a backend only when a run selects it. Each entry is
``name -> "module:Class"``, the class a subclass of
:class:`dcv_plant_sim.core.backends.base.PlantBackend`.

To add a backend: write its module (see the ``PlantBackend`` docstring), then add one line
to :data:`PLANT_BACKENDS` here (or, from outside the package, call
:func:`register_plant_backend` in a module named by ``DCV_PLUGINS``).
"""

from __future__ import annotations

from dcv_control.core.plugins import load_plugins

__all__ = [
    "DEFAULT_PLANT",
    "PLANT_BACKENDS",
    "plant_backend_names",
    "plant_backend_path",
    "register_plant_backend",
]

#: ``sim.plant`` value -> "module:Class" of its backend.
PLANT_BACKENDS: dict[str, str] = {
    "linear": "dcv_plant_sim.core.backends.linear:LinearPlant",
    "moordyn": "dcv_plant_sim.core.backends.moordyn_plant:MoorDynPlant",
}
#: The exact characteristic plant of the design model (the paper's).
DEFAULT_PLANT = "linear"


def register_plant_backend(name: str, path: str) -> None:
    """Register the backend class at ``path`` ("module:Class") as ``sim.plant: name``."""
    if not name.isidentifier():
        raise ValueError(f"plant backend name {name!r} must be an identifier")
    if path.count(":") != 1:
        raise ValueError(f"plant backend path {path!r} must be 'module:Class'")
    PLANT_BACKENDS[name] = path


def plant_backend_names() -> tuple[str, ...]:
    """Every registered ``sim.plant`` value, the default first (plugins loaded)."""
    load_plugins()
    return (DEFAULT_PLANT, *sorted(n for n in PLANT_BACKENDS if n != DEFAULT_PLANT))


def plant_backend_path(name: str) -> str:
    """The "module:Class" of backend ``name`` (ValueError naming the known ones)."""
    load_plugins()
    path = PLANT_BACKENDS.get(name)
    if path is None:
        known = ", ".join(repr(n) for n in plant_backend_names())
        raise ValueError(f"sim.plant = {name!r} is not a known plant backend; known: {known}")
    return path
