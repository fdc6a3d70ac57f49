"""Live tuning of a node's design: a change of its tunable parameters is screened, the
new design built in a background thread while the running one keeps working, and swapped
in between two steps (shared by the observer and the controller).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from dcv_control.core.parameters import ParameterValue
from dcv_control.ros.ros_runtime import normal_scheduling

__all__ = [
    "BackgroundBuild",
    "Built",
    "LiveTuning",
]

T = TypeVar("T")


@dataclass
class Built(Generic[T]):
    """A design built in the background: the object, what it was built for, its solve time."""

    design: T
    label: dict[str, Any]
    solve_s: float


class BackgroundBuild(Generic[T]):
    """Build a replacement design (kernels, weights) in a thread; the node takes it between
    two steps. A newer request supersedes an older one still running."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._generation = 0
        self._ready: Built[T] | None = None
        self._failed: tuple[dict[str, Any], str] | None = None
        self.status = "idle"
        self.running = False

    def start(self, build: Callable[[], T], label: dict[str, Any]) -> None:
        """Run ``build()`` in a daemon thread."""
        with self._lock:
            self._generation += 1
            generation = self._generation
            self._ready = None
            self.status = "solving"
            self.running = True

        def work() -> None:
            normal_scheduling()  # a solve of seconds must not compete with the loop
            t0 = time.perf_counter()
            try:
                design = build()
            except Exception as exc:  # the solver's own error, reported by the node
                with self._lock:
                    if generation == self._generation:
                        self._failed = (label, str(exc))
                        self.status = f"failed: {exc}"
                        self.running = False
                return
            with self._lock:
                if generation == self._generation:
                    self._ready = Built(design, label, time.perf_counter() - t0)
                    self.status = "ready"
                    self.running = False

        threading.Thread(target=work, name="dcv-design", daemon=True).start()

    def take(self) -> Built[T] | None:
        """The finished design, once (None while none is ready)."""
        with self._lock:
            ready, self._ready = self._ready, None
            return ready

    def take_failure(self) -> tuple[dict[str, Any], str] | None:
        """(label, message) of a failed build, once."""
        with self._lock:
            failed, self._failed = self._failed, None
            return failed


class LiveTuning(Generic[T]):
    """Live tuning of a node's design, shared by the observer and the controller.

    A change of the tunable parameters is screened (cheap model checks; rejected with
    their message), then the new design is built in the background while the running one
    keeps working, swapped in between two steps (:meth:`take`), or, if the full build
    fails, the parameters are set back to the running values (:meth:`check_failure`).

    Parameters
    ----------
    node : the node whose parameters these are (for logging and the revert).
    running : the tunable values the running design was built with.
    """

    def __init__(self, node: Node, running: dict[str, ParameterValue]) -> None:
        self.node = node
        self.running = dict(running)
        self.requested = dict(running)
        self.build: BackgroundBuild[T] = BackgroundBuild()
        self.status = "ok"
        self.solve_s = 0.0
        self.swap_step: int | None = None
        self.swaps = 0
        self.errors = 0

    def request(
        self,
        changes: dict[str, ParameterValue],
        screen: Callable[[dict[str, ParameterValue]], None],
        make: Callable[[dict[str, ParameterValue]], T],
    ) -> SetParametersResult:
        """Accept or reject ``changes``; start the build of the accepted set."""
        wanted = self.requested | changes
        if not changes or wanted == self.requested:
            return SetParametersResult(successful=True)
        try:
            screen(wanted)
        except ValueError as exc:  # ModelError, LawError, ConfigError
            return SetParametersResult(successful=False, reason=str(exc))
        self.requested = wanted
        self.build.start(lambda: make(wanted), wanted)
        self.status = "solving"
        self.node.get_logger().info(f"{changes} accepted; building the design in the background")
        return SetParametersResult(successful=True)

    def take(self, k: int, dt: float) -> T | None:
        """Before step k: the finished design, once (None while none is ready)."""
        built = self.build.take()
        if built is None:
            return None
        self.running = dict(built.label)
        self.swap_step = k
        self.swaps += 1
        self.status = "ok"
        self.solve_s = built.solve_s
        self.node.get_logger().info(
            f"{built.label} swapped in at step {k} (t = {k * dt:.6f} s; built in "
            f"{built.solve_s:.3f} s)"
        )
        return built.design

    def check_failure(self) -> bool:
        """A background build failed: keep the running design, set the parameters back.
        Returns True if that happened."""
        failed = self.build.take_failure()
        if failed is None:
            return False
        label, message = failed
        self.status = f"failed: {message}"
        self.errors += 1
        self.node.get_logger().error(f"{label} rejected by the design: {message}")
        self.requested = dict(self.running)
        self.node.set_parameters([Parameter(n, value=v) for n, v in self.running.items()])
        return True

    def values(self) -> dict[str, Any]:
        """Figures for ``/diagnostics``."""
        return {
            "kernel_status": self.status,
            "kernel_solve_s": f"{self.solve_s:.3f}",
            "swap_step": self.swap_step if self.swap_step is not None else "",
            "swaps": self.swaps,
        }
