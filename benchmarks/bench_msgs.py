"""CDR cost of the typed state messages against the old Float64MultiArray layout (prints a
table; not a test).

The estimate of the default grid (N = 2029, n_delay = 100: about 33 kB) and a 10-step
accelerometer batch, built and decoded by :mod:`dcv_control.io.wire` as the nodes do
(``ObserverEstimate``/``AccelBatch`` vs the ``std_msgs/Float64MultiArray`` of old bags).
Printed: message sizes, best and median time per call over ``--repeat`` rounds.

Usage: ``.venv/bin/python benchmarks/bench_msgs.py [--number 2000] [--repeat 7] [--record]``
(``--record``: the typed estimate's figures to ``benchmarks/results/bench_msgs.json``,
``docs/figures.md``).
"""

from __future__ import annotations

import argparse
import statistics
import timeit
from collections.abc import Callable

import numpy as np
from figures import Recorder, add_record_flag

from dcv_control.io import wire
from dcv_control.io.estimate_msg import estimate_from_message, estimate_from_vector

N, N_DELAY, RUN_ID = 2029, 100, "3f9c0a7e12b4d5c6"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--number", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=7)
    add_record_flag(parser)
    args = parser.parse_args()
    rec = Recorder("bench_msgs")
    keys = {
        "estimate encode, typed": "estimate_encode_typed_us",
        "estimate decode, typed": "estimate_decode_typed_us",
    }
    z = np.random.default_rng(0).normal(size=N + 1)
    v = np.zeros(N_DELAY + 1)
    vec = np.concatenate([[0.5, 1.0, 2.0, 3.0, N, N_DELAY], z, z, v])
    typed = wire.estimate(0.5, 1.0, 2.0, 3.0, z, z, v, run_id=RUN_ID)
    old = wire.float64_array(vec)
    ones = tuple(np.ones(10).tolist())
    batch = wire.AccelBatch(1, ones, 0, ones, 1e-3, 0, 1e-3, 1.0, 10_000_000, RUN_ID)
    typed_b = wire.accel_batch(batch)
    old_b = wire.float64_array(np.array([1, 10, 0, 10, 1e-3, 0, 1e-3, 1.0, *ones, *ones]))
    print(f"estimate: typed {len(typed)} B, Float64MultiArray {len(old)} B")
    print(
        f"batch (10 samples, 10 forces): typed {len(typed_b)} B, Float64MultiArray {len(old_b)} B"
    )
    cases: dict[str, Callable[[], object]] = {
        "estimate encode, typed": lambda: wire.estimate(0.5, 1, 2, 3, z, z, v, run_id=RUN_ID),
        "estimate encode, Float64MultiArray": lambda: wire.float64_array(vec),
        "estimate decode, typed": lambda: estimate_from_message(typed, n_cells=N, n_delay=N_DELAY),
        "estimate decode, Float64MultiArray": lambda: estimate_from_vector(
            wire.decode_float64_array(old)[1], n_cells=N, n_delay=N_DELAY
        ),
        "batch encode, typed": lambda: wire.accel_batch(batch),
        "batch decode, typed": lambda: wire.decode_accel_batch(typed_b),
        "batch decode, Float64MultiArray": lambda: wire.decode_accel_batch(
            old_b, wire.LEGACY_ARRAY_TYPE
        ),
    }
    print(f"{'call':38s} {'best us':>8s} {'median us':>10s}")
    for name, call in cases.items():
        runs = timeit.repeat(call, number=args.number, repeat=args.repeat)
        per = [r / args.number * 1e6 for r in runs]
        print(f"{name:38s} {min(per):8.2f} {statistics.median(per):10.2f}")
        if name in keys:
            rec.add(keys[name], per, "us")
    if args.record:
        rec.write()


if __name__ == "__main__":
    main()
