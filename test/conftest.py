"""Suite-wide set-up: a private design cache per test session; where the install is.

``DCV_CACHE_DIR`` points at a fresh temporary directory before any test runs (and is
inherited by the node processes the tests start), so tests never read or write the
user's cache (:mod:`dcv_control.core.design_cache`) and one session shares its designs.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]


def install_prefix() -> Path:
    """The ``dcv_crane`` install prefix the tests run: ``$DCV_INSTALL_PREFIX``, else the
    package found through the ament index on ``AMENT_PREFIX_PATH`` (a sourced workspace,
    as ``colcon test`` in a ``ws/src/dcv_crane`` layout has), else this checkout's colcon
    install (``tools/setup.sh``)."""
    given = os.environ.get("DCV_INSTALL_PREFIX")
    if given:
        return Path(given)
    marker = Path("share") / "ament_index" / "resource_index" / "packages" / "dcv_crane"
    for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if entry and (Path(entry) / marker).is_file():
            return Path(entry)
    return ROOT / "install" / "dcv_crane"


@contextlib.contextmanager
def private_ros_context(domain: int) -> Iterator[Any]:
    """A private rclpy ``Context`` on ``ROS_DOMAIN_ID = domain``, localhost discovery,
    shut down on exit (rclpy's ``init`` is not a context manager)."""
    import rclpy
    from rclpy.context import Context

    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.shutdown(context=ctx)


_PREVIOUS: dict[str, str | None] = {}


def pytest_configure(config: pytest.Config) -> None:
    """Point DCV_CACHE_DIR at a new temporary directory for this session."""
    _PREVIOUS["DCV_CACHE_DIR"] = os.environ.get("DCV_CACHE_DIR")
    os.environ["DCV_CACHE_DIR"] = tempfile.mkdtemp(prefix="dcv-cache-test-")


def pytest_unconfigure(config: pytest.Config) -> None:
    """Remove the session's cache directory and restore the variable."""
    shutil.rmtree(os.environ["DCV_CACHE_DIR"], ignore_errors=True)
    previous = _PREVIOUS.get("DCV_CACHE_DIR")
    if previous is None:
        os.environ.pop("DCV_CACHE_DIR", None)
    else:
        os.environ["DCV_CACHE_DIR"] = previous
