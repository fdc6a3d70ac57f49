"""The typed messages of ``dcv_crane_msgs`` for rclpy: found, loadable, imported here.

This module is the one place that makes the built interface package usable by a
process, whatever started it (``ros2 run`` in a sourced workspace, the installed
executables that ``dcv-run`` and the tests start, a test importing a node class).
Importing it:

1. finds the install prefix of ``dcv_crane_msgs``: where Python already imports it
   from (a sourced workspace), else the first ``AMENT_PREFIX_PATH`` entry that holds
   it in its ament index, else ``install/dcv_crane_msgs`` next to the ``dcv_crane``
   install of this source tree (``tools/setup.sh``);
2. sets the variables the package's colcon hooks (``share/dcv_crane_msgs/hook/*.dsv``)
   set when a workspace is sourced, prepending without duplicates:
   ``AMENT_PREFIX_PATH`` and ``CMAKE_PREFIX_PATH`` (the prefix), ``LD_LIBRARY_PATH``
   (``<prefix>/lib``) and ``PYTHONPATH`` (``<prefix>/lib/python3.X/site-packages``), in
   ``os.environ`` so that every child process inherits them, and the site-packages
   directory in ``sys.path`` for this process;
3. loads the package's C libraries by path (``ctypes``, global symbols): the dynamic
   loader read ``LD_LIBRARY_PATH`` when this process started, so the Python typesupport
   extensions would not find them otherwise; rosidl's typesupport dispatch looks them up
   through ``LD_LIBRARY_PATH`` at call time, which step 2 set.

:func:`workspace_environment` gives the same variables for a child's environment
(``dcv-run`` uses it for its node processes). Nothing below ``dcv_control/ros`` imports
this module or ``dcv_crane_msgs``: the offline side reads the ``.msg`` text instead
(:mod:`dcv_control.io.msg_types`).
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
import sys
from collections.abc import MutableMapping
from pathlib import Path

PACKAGE = "dcv_crane_msgs"
#: The package's libraries, in link order (generator_c first: the others need it).
LIBRARIES = (
    "rosidl_generator_c",
    "rosidl_typesupport_c",
    "rosidl_typesupport_introspection_c",
    "rosidl_typesupport_fastrtps_c",
    "rosidl_generator_py",
)
_MARKER = Path("share") / "ament_index" / "resource_index" / "packages" / PACKAGE
_SITE = Path("lib") / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"


class InterfacesError(ValueError):
    """``dcv_crane_msgs`` is not built or not where it is looked for."""


def find_prefix(env: MutableMapping[str, str] | None = None) -> Path:
    """The install prefix of ``dcv_crane_msgs`` (see the module docstring for the order).

    Raises
    ------
    InterfacesError
        If no built package is found; the message names where it looked.
    """
    env = os.environ if env is None else env
    spec = importlib.util.find_spec(PACKAGE)
    if spec is not None and spec.origin:
        prefix = Path(spec.origin).resolve().parents[4]  # <prefix>/lib/pythonX/site-packages/pkg
        if (prefix / _MARKER).is_file():
            return prefix
    entries = [e for e in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if e]
    for entry in entries:
        if (Path(entry) / _MARKER).is_file():
            return Path(entry)
    local = Path(__file__).resolve().parents[2] / "install" / PACKAGE
    if (local / _MARKER).is_file():
        return local
    raise InterfacesError(
        f"{PACKAGE} is not built: not importable, not in AMENT_PREFIX_PATH "
        f"({os.pathsep.join(entries) or 'unset'}), not at {local}; run tools/setup.sh "
        "(or colcon build and source install/setup.bash)"
    )


def _prepend(env: MutableMapping[str, str], name: str, value: Path) -> None:
    parts = [p for p in env.get(name, "").split(os.pathsep) if p]
    if str(value) not in parts:
        env[name] = os.pathsep.join([str(value), *parts])


def workspace_environment(env: MutableMapping[str, str], prefix: Path | None = None) -> None:
    """Prepend the variables the colcon hooks of ``dcv_crane_msgs`` set, in ``env``.

    Parameters
    ----------
    env
        The environment to extend (``os.environ`` or a child's copy), in place.
    prefix
        The package's install prefix (default: :func:`find_prefix`).
    """
    prefix = find_prefix(env) if prefix is None else prefix
    _prepend(env, "AMENT_PREFIX_PATH", prefix)
    _prepend(env, "CMAKE_PREFIX_PATH", prefix)
    _prepend(env, "LD_LIBRARY_PATH", prefix / "lib")
    _prepend(env, "PYTHONPATH", prefix / _SITE)


def _load() -> Path:
    prefix = find_prefix()
    workspace_environment(os.environ, prefix)
    site = str(prefix / _SITE)
    if site not in sys.path:
        sys.path.insert(0, site)
    for lib in LIBRARIES:
        path = prefix / "lib" / f"lib{PACKAGE}__{lib}.so"
        try:
            ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
        except OSError as exc:
            raise InterfacesError(f"{PACKAGE}: cannot load {path}: {exc}") from exc
    return prefix


#: Where the loaded package lives.
PREFIX = _load()

from dcv_crane_msgs.msg import (  # noqa: E402  (after _load: the path and the libraries)
    AccelBatch,
    GeneralBatch,
    GeneralState,
    ObserverEstimate,
    ObserverPhysical,
    TruthState,
    TruthSummary,
    TruthTension,
)

#: ROS type name -> rclpy class of the package's topic messages.
MESSAGE_CLASSES: dict[str, type] = {
    f"{PACKAGE}/msg/{cls.__name__}": cls
    for cls in (
        AccelBatch,
        GeneralBatch,
        GeneralState,
        ObserverEstimate,
        ObserverPhysical,
        TruthState,
        TruthSummary,
        TruthTension,
    )
}

__all__ = [
    "MESSAGE_CLASSES",
    "PREFIX",
    "AccelBatch",
    "GeneralBatch",
    "GeneralState",
    "InterfacesError",
    "ObserverEstimate",
    "ObserverPhysical",
    "TruthState",
    "TruthSummary",
    "TruthTension",
    "find_prefix",
    "workspace_environment",
]
