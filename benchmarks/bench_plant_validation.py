"""Benchmark: write ``docs/plant_validation.md``, the MoorDyn plant against the linear plant.

Every figure is measured by :mod:`dcv_plant_sim.core.validation` (``dcv-plant-check``'s
code) on the backend of the row: the linear plant (passive sign); MoorDyn made the design
model's string (added mass and drag off, a neutrally buoyant cable of the same inertia);
then the real terms added one at a time (the cable's real diameter: its buoyancy makes the
tension nonuniform; added mass; drag; the default MoorDyn plant); the current offsets; and
the convergence in segments and time step.

Usage: ``.venv/bin/python benchmarks/bench_plant_validation.py [--out docs/plant_validation.md]
[--quick]`` (``--quick``: no swing modes and no current offsets, a minute less).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from dcv_control.core.config import scenario_from_params
from dcv_plant_sim.core.validation import (
    HYDRO_OFF,
    NEUTRAL_DIAMETER_M,
    VALIDATION_BASE,
    current_offsets,
    damping_effect,
    first_mode,
    forced_response,
    forced_series,
    swing_mode,
    tensions,
    travel_time,
)

BASE = VALIDATION_BASE
NEUTRAL_D = NEUTRAL_DIAMETER_M
OFF = HYDRO_OFF
#: label, parameters: the rows of the term-by-term table (each adds one term)
STEPS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("linear plant", {"sim.plant": "linear"}),
    (
        "MoorDyn as the string (no added mass, no drag, neutral cable)",
        {"sim.plant": "moordyn", **OFF, "hydro.cable_diameter": NEUTRAL_D},
    ),
    ("+ the cable's real diameter (buoyant: nonuniform tension)", {"sim.plant": "moordyn", **OFF}),
    (
        "+ added mass (cable Ca_n = 1, payload Ca = 1)",
        {"sim.plant": "moordyn", "hydro.cable_cd_normal": 0.0, "hydro.payload_cd": 0.0},
    ),
    ("+ drag (cable Cd_n = 1.2, payload Cd = 1): the default plant", {"sim.plant": "moordyn"}),
)


def _scenario(extra: dict[str, Any]) -> Any:
    return scenario_from_params({**BASE, **extra})


def _row(label: str, extra: dict[str, Any], quick: bool) -> dict[str, Any]:
    sc = _scenario(extra)
    top, bottom = tensions(sc)
    forced = forced_response(sc)
    return {
        "label": label,
        "travel": travel_time(sc),
        "first": first_mode(sc),
        "swing": math.nan if quick else swing_mode(sc),
        "top": top,
        "bottom": bottom,
        "bL20": forced["b_L_m"][2],
        "bL40": forced["b_L_m"][3],
        "b040": forced["b0_m"][3],
    }


def _agreement() -> list[str]:
    lin = _scenario(STEPS[0][1])
    md = _scenario(STEPS[1][1] | {"moordyn.segments": 20})
    t_lin, b_lin = forced_series(lin)
    t_md, b_md = forced_series(md)
    dev = float(np.max(np.abs(np.interp(t_lin, t_md, b_md) - b_lin)))
    peak = float(np.max(np.abs(b_lin)))
    tl, tm = travel_time(lin), travel_time(md)
    fl, fm = first_mode(lin), first_mode(md)
    return [
        "| figure | linear | MoorDyn (20 segments) | difference | criterion |",
        "|---|---|---|---|---|",
        f"| travel time (s) | {tl:.4f} | {tm:.4f} | {100 * (tm / tl - 1):+.2f} % | 2 % |",
        f"| first mode (Hz) | {fl:.5f} | {fm:.5f} | {100 * (fm / fl - 1):+.2f} % | 2 % |",
        f"| forced b_L on [0, 40] s: max deviation / max b_L | - | - | "
        f"{100 * dev / peak:.2f} % (of {peak:.3f} m) | 5 % |",
    ]


def _damping() -> list[str]:
    """The paper's d_c on the linear plant: its figures with d_c against d_c = 0."""
    lin = _scenario(STEPS[0][1])
    eff = damping_effect(lin)
    return [
        "| figure | change from d_c = 0 to d_c = "
        f"{lin.physical.d_c:g} N s/m^2 | criterion of the agreement |",
        "|---|---|---|",
        f"| travel time | {100 * eff['travel_time']:+.3f} % | 2 % |",
        f"| first mode | {100 * eff['first_mode']:+.4f} % | 2 % |",
        f"| forced b_L on [0, 40] s: max change / max b_L | {100 * eff['forced_b_L']:.2f} % "
        "| 5 % |",
    ]


def _terms(quick: bool) -> list[str]:
    lines = [
        "| plant | travel time (s) | first mode (Hz) | swing (Hz) | T top (N) | T payload (N) "
        "| b_L(20 s) (m) | b_L(40 s) (m) | b0(40 s) (m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, extra in STEPS:
        r = _row(label, extra, quick)
        lines.append(
            f"| {r['label']} | {r['travel']:.3f} | {r['first']:.4f} | {r['swing']:.5f} | "
            f"{r['top']:.4g} | {r['bottom']:.4g} | {r['bL20']:.3f} | {r['bL40']:.3f} | "
            f"{r['b040']:.3f} |"
        )
    return lines


def _currents(speeds: tuple[float, ...]) -> list[str]:
    lin = current_offsets(_scenario({"sim.plant": "linear"}), speeds)
    md = current_offsets(_scenario({"sim.plant": "moordyn"}), speeds)
    lines = [
        "| surface current (m/s) | linear: taut string, static (m) | MoorDyn, settled (m) |",
        "|---|---|---|",
    ]
    for v in speeds:
        key = f"{v:g}"
        lines.append(f"| {key} | {lin[key]:.2f} | {md[key]:.2f} |")
    return lines


def _convergence() -> list[str]:
    lines = [
        "| segments | moordyn.dt (s) | first mode (Hz) | travel time (s) | b_L(40 s) (m) |",
        "|---|---|---|---|---|",
    ]
    for n, dt in ((10, 2e-3), (20, 2e-3), (40, 2e-3), (80, 2e-3), (40, 5e-4)):
        sc = _scenario({"sim.plant": "moordyn", "moordyn.segments": n, "moordyn.dt": dt})
        f = first_mode(sc)
        tt = travel_time(sc)
        bl = forced_response(sc)["b_L_m"][3]
        lines.append(f"| {n} | {dt:g} | {f:.5f} | {tt:.3f} | {bl:.4f} |")
    return lines


HEADER = """# Plant validation: the MoorDyn plant against the linear plant

Generated by `benchmarks/bench_plant_validation.py` (do not edit by hand). Every figure
is measured by `dcv_plant_sim/core/validation.py`, the code of `dcv-plant-check`, through
the plant seam only (the crane force in, the truth out). The linear plant runs the
passive payload sign (MoorDyn is physics and refuses the paper's sign); no disturbance.
The same figures for one plant: `dcv-plant-check --plant moordyn --json` (or `--plant
linear`, `--params F`, `--current V1,V2`).

How each figure is measured (module docstring of `validation.py`): the travel time is
the lag maximising the cross-correlation of the crane velocity with the payload
acceleration after a 1 s, 2 mm cos^2 pulse of the crane; the first mode is the zero
crossings of the cable's first modal velocity (started with u_t = 0.02 sin(pi x / L)
m/s, U = 0); the swing the zero crossings of b_L - b0 with d0 = d_L = 0 (started with
X = 0.1, Y = -0.1 m/s); the forced response b_L and b0 after U = 1e6 N for 5 s from
rest; the current offset the settled b_L - b0 with the crane held: on MoorDyn the
equilibrium of `initial.settled` (a trim solve of the lumped-mass line with MoorDyn's own
node loads, then a damped settling run with the crane held by a stiff PD force), on the
linear plant the taut string's static deflection under the same Morison drag (where the
linear plant's own run in the current, its drag linearised about it, settles:
`test/test_plant_current.py`).

The MoorDyn plant: the cable a MoorDyn v2 line between two coupled points; the crane's
lateral ODE (M0, d0, U) and the payload's 3-D ODE (ML and its added mass, net weight,
Morison drag in the current, d_L) integrated by the package (velocity Verlet) from the
forces MoorDyn returns; d0 and d_L are external forces of those ODEs. The paper's d_c has
no MoorDyn element (MoorDyn-C lines take axial damping only and no external node force),
so on MoorDyn the cable is damped by its drag and its axial damping; the linear plant
keeps d_c = 0.5 N s/m^2 (what it moves: the second table of section 1).
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/plant_validation.md")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    parts = [HEADER]
    parts += [
        "## 1. MoorDyn as the design model's string",
        "",
        "Added mass and drag off, the cable's diameter reduced to "
        f"{NEUTRAL_D:.4f} m so that its displaced water is its own 8.02 kg/m (neutrally "
        "buoyant: the tension is uniform, T0). The issue's criteria, held by "
        "`test/test_moordyn_validation.py`:",
        "",
        *_agreement(),
        "",
        "The paper's d_c, which the MoorDyn plant does not apply (above), measured on the "
        "linear plant (`validation.damping_effect`, held below a tenth of each criterion by "
        "`test/test_plant_damping_effect.py`):",
        "",
        *_damping(),
        "",
        "## 2. The real terms, one at a time",
        "",
        "Each row adds one term to the row above (40 segments, moordyn.dt = 2 ms).",
        "",
        *_terms(args.quick),
        "",
    ]
    if not args.quick:
        parts += [
            "## 3. Current: the settled payload offset (crane held)",
            "",
            *_currents((0.25, 0.5, 1.0)),
            "",
        ]
    parts += [
        "## 4. Convergence in segments and time step (the default plant)",
        "",
        "The criterion (`test/test_moordyn_validation.py`): N -> 2N segments moves the first "
        "mode by at most 1 %. The travel time of the 1 s pulse converges more slowly: at the "
        "added-mass wave speed its wavelength is about 210 m, and a lumped-mass line delays "
        "a pulse a few segments long (dispersion); the default, 40 segments, is 25 m each. "
        "moordyn.dt = 5e-4 s runs three MoorDyn substeps per model step (~1 ms) instead of "
        "one.",
        "",
        *_convergence(),
        "",
    ]
    text = "\n".join(parts)
    Path(args.out).write_text(text)
    print(text)
    print(f"written {args.out} in {time.perf_counter() - start:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
