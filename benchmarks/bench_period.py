"""Closed loop at a control period of 10 ms against 1 ms (prints a table; not a test).

Each law of ``--laws`` (default: every registered law that reads an estimate, e.g.
``paper``) runs the default scenario (``params/dcv_paper.yaml``, disturbance as there)
offline for ``--duration`` s at each period of ``--periods``; printed per run: b_L at the
end, the cable energy at the end, max |U| and the real-time factor, and the relative
change of b_L(t_end) against the first period.

Usage: ``.venv/bin/python benchmarks/bench_period.py [--duration 20] [--periods 0.001,0.01]``
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from dcv_control.apps.runner import run_scenario
from dcv_control.core.config import load_scenario
from dcv_control.core.laws import law_class, law_names


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--periods", default="0.001,0.01")
    default_laws = ",".join(n for n in law_names() if law_class(n).needs_estimate)
    parser.add_argument("--laws", default=default_laws)
    args = parser.parse_args()
    base = load_scenario(None)
    print(
        "| law | period | b_L(t_end) (m) | energy(t_end) (J) | max abs U (N) | RTF | b_L vs first |"
    )
    print("|---|---|---|---|---|---|---|")
    for law in args.laws.split(","):
        first = None
        for p in (float(x) for x in args.periods.split(",")):
            scenario = replace(base.with_law(law), period=p)
            r = run_scenario(scenario, duration=args.duration)
            s = r.summary()
            bl = float(r.b_L[-1])
            first = bl if first is None else first
            rel = (bl - first) / abs(first) if first else 0.0
            print(
                f"| {law} | {1e3 * scenario.control_period:.3f} ms | {bl:.4f} | "
                f"{float(r.cable_energy[-1]):.4g} | {s['force_max_abs_N']:.4g} | "
                f"{s['real_time_factor']:.1f} | {100 * rel:+.2f} % |",
                flush=True,
            )


if __name__ == "__main__":
    main()
