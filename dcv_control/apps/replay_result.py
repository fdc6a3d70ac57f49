"""The outcome of a replay (:class:`ReplayResult`): the recorded and replayed forces,
their difference and the verdict on it, and the summary ``dcv-replay`` prints."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dcv_control.apps.replay_plan import ReplayPlan

__all__ = ["ReplayResult", "force_difference", "verdict"]

FloatArray = NDArray[np.float64]


@dataclass
class ReplayResult:
    """Outcome of one replay.

    Attributes
    ----------
    status : 0 ok; 1 if a replay with the recorded parameters did not reproduce the
        recorded forces within ``tolerance``, or a force was not finite.
    message : one line on the outcome.
    mode : ``"open-loop"`` or ``"closed-loop"``.
    observer_input : ``"recorded"`` / ``"replayed"`` (open loop), None (closed loop).
    bag, out : the source bag and the bag written (None).
    overrides : parameters that differ from the bag's scenario (name -> (recorded, replayed)).
    expect_reproduction : True when the replay uses the recorded scenario and controller.
    t : node times t_k (s), k = 0..K-1.
    accel : the recorded measurement samples a_k.
    recorded_force, replayed_force : U_k (NaN where the bag has none) and U'_k (N).
    max_abs_diff, rel_diff : max |U' - U| and that over max |U| (inf if U = 0 and U' != 0).
    estimate_X, estimate_Y, estimate_bL : the replayed observer's estimate (open loop).
    b_L, cable_energy : the re-simulated plant at t_0..t_K (closed loop).
    recorded_control : the recorded run's control (``paper``, ``off``, ``constant``).
    """

    status: int
    message: str
    mode: str
    observer_input: str | None
    bag: Path
    out: Path | None
    overrides: dict[str, tuple[Any, Any]]
    expect_reproduction: bool
    tolerance: float
    t: FloatArray
    accel: FloatArray
    recorded_force: FloatArray
    replayed_force: FloatArray
    max_abs_diff: float
    rel_diff: float
    recorded_control: str
    params_source: str
    wall_time_s: float
    estimate_X: FloatArray | None = None
    estimate_Y: FloatArray | None = None
    estimate_bL: FloatArray | None = None
    b_L: FloatArray | None = None
    cable_energy: FloatArray | None = None
    warnings: list[str] = field(default_factory=list)

    @property
    def reproduced(self) -> bool:
        """True if the replayed forces equal the recorded ones within ``tolerance``."""
        return self.rel_diff <= self.tolerance

    def summary(self) -> dict[str, Any]:
        """Headline numbers (JSON-serialisable)."""
        rec, rep = self.recorded_force, self.replayed_force
        have = np.isfinite(rec)
        out: dict[str, Any] = {
            "status": self.status,
            "message": self.message,
            "mode": self.mode,
            "observer_input": self.observer_input,
            "bag": str(self.bag),
            "out": str(self.out) if self.out else None,
            "params_source": self.params_source,
            "recorded_control": self.recorded_control,
            "overrides": {
                k: {"recorded": a, "replayed": b} for k, (a, b) in self.overrides.items()
            },
            "steps": int(rec.size),
            "t_end_s": float(self.t[-1]),
            "force_missing_steps": int(np.count_nonzero(~have)),
            "force_recorded_max_abs_N": float(np.max(np.abs(rec[have]))) if have.any() else None,
            "force_replayed_max_abs_N": float(np.max(np.abs(rep))),
            "force_max_abs_diff_N": self.max_abs_diff,
            "force_rel_diff": self.rel_diff if math.isfinite(self.rel_diff) else None,
            "force_rms_diff_N": (
                float(np.sqrt(np.mean((rep[have] - rec[have]) ** 2))) if have.any() else None
            ),
            "force_replayed_final_N": float(rep[-1]),
            "tolerance": self.tolerance,
            "reproduced": self.reproduced,
            "expect_reproduction": self.expect_reproduction,
            "wall_time_s": self.wall_time_s,
        }
        if self.b_L is not None:
            out["payload_displacement_final_m"] = float(self.b_L[-1])
        if self.cable_energy is not None:
            out["cable_energy_final_J"] = float(self.cable_energy[-1])
        if self.estimate_bL is not None:
            out["estimate_payload_displacement_final_m"] = float(self.estimate_bL[-1])
        if self.warnings:
            out["warnings"] = list(self.warnings)
        return out


def force_difference(rec: FloatArray, rep: FloatArray) -> tuple[float, float]:
    """max |U' - U| and that over max |U|, over the steps with a recorded force."""
    if not np.all(np.isfinite(rep)):
        return math.inf, math.inf
    have = np.isfinite(rec)
    if not np.any(have):
        return 0.0, 0.0
    abs_diff = float(np.max(np.abs(rep[have] - rec[have])))
    scale = float(np.max(np.abs(rec[have])))
    if scale > 0.0:
        return abs_diff, abs_diff / scale
    return abs_diff, 0.0 if abs_diff == 0.0 else math.inf


def verdict(
    plan: ReplayPlan, rec: FloatArray, rep: FloatArray, expect: bool, tolerance: float
) -> tuple[bool, str, float, float]:
    """(ok, message, max |U' - U|, relative difference) of a replay."""
    abs_diff, rel = force_difference(rec, rep)
    finite = bool(np.all(np.isfinite(rep)))
    ok = finite and (not expect or rel <= tolerance)
    if not finite:
        message = "non-finite replayed forces"
    elif expect:
        message = (
            f"recorded forces reproduced (relative difference {rel:.3g} <= {tolerance:g})"
            if ok
            else f"recorded forces NOT reproduced: relative difference {rel:.3g} > {tolerance:g}"
        )
    else:
        changes = plan.changed.items()
        what = ", ".join(f"{k} = {b!r}" for k, (_a, b) in changes) or "the given scenario"
        message = f"what-if ({what}): max |U' - U| = {abs_diff:.6g} N (relative {rel:.3g})"
    return ok, message, abs_diff, rel
