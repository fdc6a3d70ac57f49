"""Modules that register seam entries from outside the package (``DCV_PLUGINS``).

A plugin is an importable module that, when imported, registers plant backends
(:func:`dcv_control.core.plant_backends.register_plant_backend`), sensors
(:func:`dcv_plant_sim.core.sensors.register_sensor`), estimators
(:func:`dcv_control.core.estimators.register_estimator`) or control laws
(:func:`dcv_control.core.laws.register_law`). ``DCV_PLUGINS`` names them, comma-separated
(``DCV_PLUGINS=my_pkg.my_plant,my_pkg.my_law``), the way ``PYTEST_PLUGINS`` names pytest's;
every process of a run (``dcv-sim``, the three nodes of ``dcv-run``) inherits it, so a
plugin's entries are known to all of them. Registries call :func:`load_plugins` before
they answer a lookup; it imports each module once.
"""

from __future__ import annotations

import importlib
import os
from typing import Any

__all__ = ["PLUGINS_VARIABLE", "PluginError", "load_plugins", "resolve_class"]


#: The environment variable naming the plugin modules.
PLUGINS_VARIABLE = "DCV_PLUGINS"

_loaded: set[str] = set()


class PluginError(ValueError):
    """A module named in ``DCV_PLUGINS`` cannot be imported."""


def load_plugins() -> tuple[str, ...]:
    """Import the modules named in ``DCV_PLUGINS`` that are not imported yet; return all
    names it lists."""
    names = tuple(n.strip() for n in os.environ.get(PLUGINS_VARIABLE, "").split(",") if n.strip())
    for name in names:
        if name in _loaded:
            continue
        _loaded.add(name)
        try:
            importlib.import_module(name)
        except ImportError as exc:
            _loaded.discard(name)
            raise PluginError(
                f"{PLUGINS_VARIABLE}: module {name!r} cannot be imported: {exc}"
            ) from exc
    return names


def resolve_class(path: str, base: type[Any], what: str) -> type[Any]:
    """The class at ``path`` ("module:Class", a registry entry), checked to derive from
    ``base``; ``what`` names the parameter in the error (PluginError)."""
    module, _, name = path.partition(":")
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise PluginError(f"{what}: {path} cannot be imported: {exc}") from exc
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise PluginError(f"{what}: {path} is not a {base.__name__}")
    return cls
