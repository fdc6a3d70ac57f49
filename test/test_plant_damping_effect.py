"""The paper's d_c, which the MoorDyn plant cannot apply (MoorDyn-C lines take no
transverse linear damping and no external node force), moves the linear plant's
validation figures by less than a tenth of each criterion of their agreement with
MoorDyn (travel time and first mode 2 %, forced b_L 5 % of its largest value): its
absence on MoorDyn is below what the validation resolves (issue 23)."""

from __future__ import annotations

from dcv_control.core.config import scenario_from_params
from dcv_plant_sim.core.validation import VALIDATION_BASE, damping_effect


def test_d_c_moves_the_figures_by_less_than_a_tenth_of_their_criteria() -> None:
    sc = scenario_from_params({**VALIDATION_BASE, "sim.plant": "linear"})
    assert sc.physical.d_c == 0.5  # Table 1
    eff = damping_effect(sc)
    assert 0.0 < abs(eff["travel_time"]) < 0.1 * 0.02
    assert abs(eff["first_mode"]) < 0.1 * 0.02
    assert 0.0 < eff["forced_b_L"] < 0.1 * 0.05
