"""Section 7 of ``docs/reproduction.md``: why our numbers differ from the paper's.

Ten numbered paragraphs, a few per function; every number is the study's
(:class:`~dcv_control.apps.reproduction.Study`, its
:class:`~dcv_control.apps.reproduction.ModelFacts`) or the paper's
(:data:`~dcv_control.apps.reproduction.PAPER`, ``PAPER_GAINS``).
"""

from __future__ import annotations

import math

from dcv_control.apps.reproduction import (
    BASE_A_D,
    K_BELOW,
    PAPER,
    Study,
    fmt,
    fmt_rate,
    fmt_short,
    fmt_t,
    stats,
)
from dcv_control.core.model import PAPER_GAINS, PAYLOAD_TOLERANCE_M

__all__ = ["explanations"]


def _disturbance_swamps(study: Study) -> str:
    m, facts, T = study.matrix, study.facts, study.plan.duration
    pp, pl, vp, vl = m("paper", "per_mass"), m("paper", "literal"), m("passive", "per_mass"), \
        m("passive", "literal")  # fmt: skip
    amp, e0 = facts.amplitudes(), min(study.initial_energies())
    return (
        "1. **The disturbance as printed swamps the plant, and the crane cannot suppress it.**"
        f" Per_mass reading, seed {study.plan.seeds[0]}: open-loop b_L({T:g} s) ="
        f" {fmt(pp.bL_open)} m, closed loop {fmt(pp.bL_closed)} m (paper sign; passive"
        f" {fmt(vp.bL_open)} / {fmt(vp.bL_closed)} m). Literal reading: {fmt(pl.bL_open)} /"
        f" {fmt(pl.bL_closed)} m (passive {fmt(vl.bL_open)} / {fmt(vl.bL_closed)} m)."
        f" The cable energy reaches {fmt(pp.E_open)} J (per_mass) and {fmt(pl.E_open)} J"
        f" (literal) against {fmt(e0, 2)} J at t = 0: it is the forced response to the"
        f" {fmt(amp.cable_frequency)} Hz drag (2 S_t P/R_D at P = {fmt(amp.P)} m/s; source"
        f" {fmt(amp.per_mass_cable_source, 2)} m/s^2 per_mass,"
        f" {fmt(amp.literal_cable_source, 2)} m/s^2 literal) distributed along"
        f" {fmt(facts.scenario.physical.L)} m of cable. A force at the crane end cannot cancel"
        f" it: the closed/open energy ratio over the last {study.plan.tail_window:g} s is"
        f" {fmt(pp.ratio)} (per_mass) and {fmt(pl.ratio)} (literal; the control adds"
        f" energy). The paper's {fmt(PAPER.bL_open)} m, {fmt(PAPER.bL_closed)} m and"
        f" {fmt(PAPER.t_below)} s are of the size of our *undisturbed* response, so the"
        " disturbance behind the paper's figures was much weaker than either reading of"
        " eq:fxt."
    )


def _fit1_implies(study: Study) -> str:
    n_p, n_v, T = study.matrix("paper", "off"), study.matrix("passive", "off"), study.plan.duration
    fit, bo = study.fit, fmt(PAPER.bL_open)
    ol_seeds = stats(study.seed_groups()[0][1])
    literal = (fit.A_D / BASE_A_D) / study.facts.scenario.physical.rho
    return (
        f"2. **What the paper's open-loop {bo} m implies (FIT 1).** Without any disturbance"
        f" our open loop already ends at {fmt(n_p.bL_open)} m (paper sign;"
        f" {fmt(n_v.bL_open)} m passive): same sign and order as {bo} m. The disturbance"
        " the paper used therefore moved the uncontrolled payload by one or two metres at"
        f" {PAPER.horizon:g} s, not by tens. For seed {study.plan.seeds[0]}, {bo} m needs A_D ="
        f" {fmt(fit.A_D)} (x {fmt(fit.A_D / BASE_A_D, 3)} of the printed {BASE_A_D:g},"
        f" per_mass; a literal-scale factor of {fmt(literal, 3)} on f). The fitted amplitude"
        f" depends strongly on the seed (from {fmt(min(study.seed_fit))} to"
        f" {fmt(max(study.seed_fit))} over seeds, negative meaning opposite phase): the phase"
        " of the drag, 4 pi S_t P t / R_D, moves by 4 pi S_t t / R_D ="
        f" {fmt(study.facts.phase_rate(T), 3)} rad per 1 m/s of current at t = {T:g} s, so"
        " the small random walk of P(t) decides the sign of the net push. At the printed"
        f" A_D = {BASE_A_D:g} the open-loop b_L({T:g} s) over seeds has mean"
        f" {fmt(ol_seeds.mean)} m and std {fmt(ol_seeds.std)} m: a single printed value such"
        f" as {bo} m is not a property of the disturbance model but of one realisation."
    )


def _fit2_implies(study: Study) -> list[str]:
    em, efit, T, ts = study.efit_metrics, study.efit, study.plan.duration, fmt(PAPER.t_below)
    if em is None or efit.A_D is None or efit.k is None:
        return []
    k = efit.k
    return [
        "3. **The paper's energy claim implies a far weaker disturbance still (FIT 2).**"
        f" The smallest amplitude that delays the crossing to {ts} s or later is A_D ="
        f" {fmt(efit.A_D)} (x {fmt(efit.A_D / BASE_A_D, 3)}); there t* jumps from"
        f" {fmt_t(efit.t_star(k / K_BELOW))} s to {fmt_t(efit.t_star(k))} s (simulated"
        f" {fmt_t(em.t_below)} s), so the paper's {ts} s lies in a gap of our t*(A_D)."
        f" At FIT 1's A_D = {fmt(study.fit.A_D)} the disturbance energy already dominates and"
        " the closed loop is never durably below (energy ratio"
        f" {fmt(study.fit_metrics.ratio)}). At FIT 2's amplitude b_L({T:g} s) is"
        f" {fmt(em.bL_open)} m open and {fmt(em.bL_closed)} m closed. No single amplitude of"
        f" eq:fxt reproduces both the paper's {fmt(PAPER.bL_open)} m and its {ts} s in our"
        f" model, and neither fit brings the closed loop near {fmt(PAPER.bL_closed)} m."
    ]


def _paper_f1(study: Study) -> str:
    facts, f1 = study.facts, fmt_short(PAPER_GAINS.F1)
    return (
        f"4. **F1 = {f1} cannot be run.** It makes Ahat1 = {fmt(facts.ahat1_paper, 3)} 1/s"
        " and the Volterra kernel grow like e^(int_0^1 J2(y,y) dy) ="
        f" e^{facts.kernel_exponent:.0f} (beyond the largest double); the controller refuses"
        " it for the paper sign and the passive sign rejects it as not Hurwitz (section 2)."
        f" We use F1 = {fmt_short(facts.scenario.gains.F1)}. The paper's F1 was \"tuned under the"
        ' disturbances", so its closed loop is not ours and its closed-loop payload transient'
        " cannot be matched gain for gain."
    )


def _decay_rate(study: Study) -> str:
    n_p, n_v, T = study.matrix("paper", "off"), study.matrix("passive", "off"), study.plan.duration
    fm, rate = study.fit_metrics, study.facts.pde_rate
    gone = 100.0 * (1.0 - math.exp(-rate * T))
    return (
        f"5. **The achievable decay rate is small, so {fmt(PAPER.bL_closed)} m is out of"
        f" reach.** Whatever the gains, the target system decays at most at {fmt(rate, 3)} 1/s"
        " (docs/controller.md section 6): both cable ends reflect almost fully"
        f" (|pq| = {fmt(study.facts.pq, 3)}) and d_c is small. After {T:g} s only"
        f" {gone:.0f} % of the initial velocity error has gone, so even the nominal closed"
        f" loop ends at {fmt(n_p.bL_closed)} m (paper sign) and {fmt(n_v.bL_closed)} m"
        f" (passive), outside the {PAYLOAD_TOLERANCE_M:g} m tolerance. The paper's control"
        f" improves b_L({PAPER.horizon:g} s) by {fmt(abs(PAPER.bL_open) - abs(PAPER.bL_closed), 3)}"
        f" m over the open loop; ours by {fmt(abs(n_p.bL_open) - abs(n_p.bL_closed), 3)}"
        f" m nominally (paper sign) and {fmt(abs(fm.bL_open) - abs(fm.bL_closed), 3)}"
        " m at FIT 1. With the passive sign the nominal closed loop even ends further out than"
        f" the open loop ({fmt(n_v.bL_closed)} vs {fmt(n_v.bL_open)} m): the law"
        " regulates velocities, not the position b_L, which is their integral."
    )


def _crossing(study: Study) -> str:
    m, ts = study.matrix, fmt(PAPER.t_below)
    n_p, n_v = m("paper", "off"), m("passive", "off")
    pp, pl, vp, vl = m("paper", "per_mass"), m("paper", "literal"), m("passive", "per_mass"), \
        m("passive", "literal")  # fmt: skip
    return (
        "6. **Energy crossing time.** Nominally the closed-loop energy is below the open loop"
        f" from t* = {fmt_t(n_p.t_below)} s (paper sign) and {fmt_t(n_v.t_below)} s"
        f" (passive) on, earlier than the paper's {ts} s, and the energy ratio over the last"
        f" {study.plan.tail_window:g} s is {fmt(n_p.ratio)} / {fmt(n_v.ratio)}. Under the"
        " printed disturbance the closed loop ends below the open loop only marginally or not"
        f" at all (t*, paper sign: per_mass {fmt_t(pp.t_below)}, literal"
        f" {fmt_t(pl.t_below)}; passive: per_mass {fmt_t(vp.t_below)} s with energy ratio"
        f" {fmt(vp.ratio)}, literal {fmt_t(vl.t_below)}). A crossing several seconds in, like"
        f" the paper's {ts} s, is what a weak disturbance gives (FIT 2)."
    )


def _no_threshold(study: Study) -> str:
    fail, a = study.fail_text(), fmt(PAPER.A_D_fail)
    return (
        f"7. **No failure threshold at A_D = {a}.** Plant, observer, filter and control law"
        " are linear, so b_L(T) is affine in A_D (deviation from a straight line at round-off"
        " level, section 4) and the energy is quadratic in A_D. Once the disturbance dominates"
        f" (already at A_D = {BASE_A_D:g}) the closed/open energy ratio is constant in A_D:"
        f" {fail['paper']} for the paper sign, {fail['passive']} for the passive sign."
        f" Suppression in our model is as poor at {BASE_A_D:g} as at {a}. A loss of"
        f" suppression that sets in at {fmt(PAPER.A_D_fail / BASE_A_D)} x the baseline needs a"
        " nonlinearity the printed model does not have (force saturation; the tension or drag"
        " nonlinearities of the How et al. model), or a criterion on the absolute energy that"
        " the paper does not state."
    )


def _payload_sign(study: Study) -> str:
    n_p, n_v, T = study.matrix("paper", "off"), study.matrix("passive", "off"), study.plan.duration
    facts = study.facts
    rate, e0 = facts.mode_rate["paper"], fmt(min(study.initial_energies()), 2)
    return (
        "8. **Payload sign.** The printed +T0 u_x(L) gives a growing open-loop mode"
        f" ({fmt_rate(rate)}; x{math.exp(rate * T):.3f} in {T:g} s) and the larger nominal payload"
        f" error ({fmt(n_p.bL_open)} vs {fmt(n_v.bL_open)} m open loop). The open-loop cable"
        f" energy grows in the first seconds with either sign (nominal E({T:g} s):"
        f" {fmt(n_p.E_open)} J paper, {fmt(n_v.E_open)} J passive, from {e0} J), because the"
        " crane and the payload start with kinetic energies M0 X(0)^2/2 ="
        f" {fmt_short(facts.crane_kinetic)} J and M_L Y(0)^2/2 ="
        f" {fmt_short(facts.payload_kinetic)} J that flow into the cable. The sign changes"
        " the details (under the per_mass"
        f" disturbance even the sign of b_L({T:g} s) for seed {study.plan.seeds[0]}) but none"
        " of the conclusions above."
    )


def _force_and_numerics(study: Study) -> list[str]:
    m, T, tail = study.matrix, study.plan.duration, study.plan.force_tail
    n_p, pp, pl = m("paper", "off"), m("paper", "per_mass"), m("paper", "literal")
    grid, c = study.facts.scenario.grid, study.facts.wave_speed
    same = abs(grid.dt - PAPER.dt) < 1e-3 * PAPER.dt
    step = "the paper's time step" if same else "not the paper's time step"
    return [
        "9. **Control force.** Bounded in every run. Nominally it decays with the closed loop"
        f" (max {fmt(n_p.U_max)} N, last {tail:g} s {fmt(n_p.U_tail)} N, paper sign), as the"
        ' paper says ("bounded and convergent"). Under the printed disturbance U follows the'
        f" forced response and does not converge in {T:g} s (max {fmt(pp.U_max)} N, last"
        f" {tail:g} s {fmt(pp.U_tail)} N, per_mass; {fmt(pl.U_max)} N literal): the observer"
        " sees the disturbed output and the law reacts to it.",
        "10. **Numerics are not the cause.** The paper used finite differences with dt ="
        f" {fmt(PAPER.dt * 1e3)} ms and dx = {fmt(PAPER.dx)} m (c dt/dx ="
        f" {fmt(c * PAPER.dt / PAPER.dx, 2)}, unstable for an explicit upwind scheme); we use"
        f" the exact characteristic grid dx = c dt (N = {grid.N}, dt = {fmt(grid.dt * 1e3, 5)}"
        f" ms, {step}), on which the disturbance is also sampled. Kernels,"
        " observer and closed loop are second-order convergent (docs/controller.md,"
        " docs/observer.md).",
    ]


def explanations(study: Study) -> list[str]:
    """The numbered paragraphs of section 7, with the numbers of this study filled in."""
    return [
        _disturbance_swamps(study),
        _fit1_implies(study),
        *_fit2_implies(study),
        _paper_f1(study),
        _decay_rate(study),
        _crossing(study),
        _no_threshold(study),
        _payload_sign(study),
        *_force_and_numerics(study),
    ]
