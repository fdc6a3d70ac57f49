"""A run counts the steps its crane drive ended past a limit, and the suite reports them.

The drive's force and rate limits are physics and win over its speed and stroke governor
(``crane_drive``): a crane pushed at full force towards a stroke end it cannot brake for
at the force rate allowed overruns it, and the run says how many steps did.
"""

from __future__ import annotations

from dcv_control.apps.runner import run_scenario
from dcv_control.apps.suite_table import suite_extra
from dcv_control.core.config import scenario_from_params

_LIMITS = {
    "model.payload_sign": "passive",
    "disturbance.enabled": False,
    "crane.force_max": 2.5e6,
    "crane.force_rate_max": 1.0e6,
    "crane.speed_max": 2.0,
}


def _run(stroke: float, force: float) -> dict[str, int]:
    params = _LIMITS | {"crane.stroke": stroke, "controller.law": "constant"}
    result = run_scenario(scenario_from_params(params), duration=8.0, constant_force=force)
    assert result.status == 0
    assert suite_extra(result)["limit_overrun_steps"] == (
        result.counts["crane_speed_over"] + result.counts["crane_stroke_over"]
    )
    return result.counts


def test_a_stroke_end_the_drive_cannot_brake_for_is_counted() -> None:
    counts = _run(stroke=0.5, force=2.5e6)  # full force at a stroke end 0.5 m away
    assert counts["crane_stroke_over"] > 0


def test_a_run_within_the_drives_reach_counts_none() -> None:
    counts = _run(stroke=60.0, force=2.0e5)
    assert counts["crane_stroke_over"] == 0
    assert counts["crane_speed_over"] == 0


def test_a_crane_without_limits_has_no_counters() -> None:
    result = run_scenario(scenario_from_params({}), duration=0.2)
    assert "crane_stroke_over" not in result.counts
