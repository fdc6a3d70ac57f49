"""Start-up benchmark: ``dcv-sim`` end to end, cold and warm design cache; node start-up.

Run: ``.venv/bin/python benchmarks/bench_startup.py [--repeats 5] [--duration 20]
[--no-nodes] [--record]``. Prints figures, asserts nothing (on a shared machine they
fluctuate); ``--record`` writes them to ``benchmarks/results/bench_startup.json``
(``docs/figures.md``).

* ``dcv-sim --duration D --control paper --disturbance off --json`` as a fresh process:
  cold (a new empty ``DCV_CACHE_DIR``: solves, residual check, M_max sweep, writes) and
  warm (the same directory again), best and median wall time of ``--repeats`` processes.
  The compiled kernels are ready in both (the extension built by ``tools/setup.sh``, or
  numba's on-disk cache beside the sources after a first run). Targets (issue 15): warm
  <= 2 s for D = 20, cold <= 10 s.
* The whole command ``dcv-sim --duration D --out DIR`` as a user types it (the params'
  law and disturbance, its MCAP bag written), warm cache: the console script's body
  (``dcv_control.apps.sim_cli.main``) in a fresh process from the source tree.
* Node start-up to ready (warm design cache): a fresh process that imports rclpy and the
  node module, initialises rclpy and constructs the node (which builds its design) with
  the installed params; the time from process start to the constructed node, split into
  interpreter start, imports (rclpy, the node module: numpy, rclpy messages) and rclpy
  init + construction (parameters, publishers, the design from the cache), and the
  process's CPU time to ready (less sensitive to a loaded machine than wall time).
  Target <= 1 s each. Skipped if rclpy cannot be imported. ``--nodes-only`` fills a
  fresh cache with one short ``dcv-sim`` and times only the nodes.

The load average (1 min) is printed beside each block.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from figures import Recorder, add_record_flag

ROOT = Path(__file__).resolve().parents[1]
SIM = [sys.executable, "-c", "from dcv_control.apps.sim_cli import main; main()"]
NODES = {
    "controller": "dcv_control.ros.controller_node:ControllerNode",
    "observer": "dcv_control.ros.observer_node:ObserverNode",
    "plant_sim": "dcv_plant_sim.ros.plant_sim_node:PlantSimNode",
}
_NODE_SCRIPT = """
import time, sys
t0 = float(sys.argv[1])
t_exec = time.time()
import rclpy
from importlib import import_module
mod, _, cls = sys.argv[2].partition(":")
node_cls = getattr(import_module(mod), cls)
t_import = time.time()
rclpy.init(args=["node", "--ros-args", "--params-file", sys.argv[3]])
node = node_cls()
ready = time.time() - t0
cpu = time.process_time()
node.destroy_node()
rclpy.shutdown()
print(t_exec - t0, t_import - t_exec, ready, cpu)
"""


def _run_sim(duration: float, cache: str) -> tuple[float, dict[str, object]]:
    env = os.environ | {"DCV_CACHE_DIR": cache}
    args = ["--duration", str(duration), "--control", "paper", "--disturbance", "off", "--json"]
    t0 = time.perf_counter()
    out = subprocess.run([*SIM, *args], env=env, capture_output=True, text=True, check=True)
    return time.perf_counter() - t0, json.loads(out.stdout)


def _run_command(duration: float, cache: str) -> float:
    """Wall time of ``dcv-sim --duration D --out DIR`` (defaults otherwise), warm cache."""
    env = os.environ | {"DCV_CACHE_DIR": cache}
    with tempfile.TemporaryDirectory(prefix="dcv-bench-bag-") as tmp:
        args = ["--duration", str(duration), "--out", str(Path(tmp) / "bag")]
        t0 = time.perf_counter()
        subprocess.run([*SIM, *args], env=env, capture_output=True, text=True, check=True)
        return time.perf_counter() - t0


def bench_command(duration: float, repeats: int, cache: str, rec: Recorder) -> None:
    """The whole ``dcv-sim --duration D`` command (bag written), warm design cache."""
    print(f"dcv-sim --duration {duration:g} --out DIR (the command as typed; warm cache; "
          f"load average {os.getloadavg()[0]:.1f})")  # fmt: skip
    _run_command(duration, cache)  # the params' design (disturbance on) into the cache
    walls = [_run_command(duration, cache) for _ in range(repeats)]
    rec.add("sim_command_warm_s", walls, "s")
    _report("warm", walls, duration)


def _report(label: str, walls: list[float], duration: float) -> None:
    best, median = min(walls), statistics.median(walls)
    print(
        f"  {label:5s} best {best:6.2f} s  median {median:6.2f} s  "
        f"({duration / best:4.1f}x real time incl. start-up)  n = {len(walls)}"
    )


def bench_sim(duration: float, repeats: int, rec: Recorder) -> str:
    """Cold and warm dcv-sim; returns the warm cache directory (for the node figures)."""
    print(
        f"dcv-sim --duration {duration:g} --control paper --disturbance off --json "
        f"(load average {os.getloadavg()[0]:.1f})"
    )
    cold, warm = [], []
    keep = tempfile.mkdtemp(prefix="dcv-bench-cache-")
    for i in range(repeats):
        d = keep if i == 0 else tempfile.mkdtemp(prefix="dcv-bench-cache-")
        wall, summary = _run_sim(duration, d)
        cold.append(wall)
        if d != keep:
            shutil.rmtree(d, ignore_errors=True)
        if i == 0:
            print(f"  (b_L(t_end) = {summary['payload_displacement_final_m']:.6f} m)")
    for _ in range(repeats):
        warm.append(_run_sim(duration, keep)[0])
    rec.add("sim_cold_s", cold, "s")
    rec.add("sim_warm_s", warm, "s")
    _report("cold", cold, duration)
    _report("warm", warm, duration)
    return keep


def bench_nodes(cache: str, repeats: int, rec: Recorder) -> None:
    """Process start to constructed node (design built), warm cache."""
    try:
        import rclpy  # noqa: F401
    except ImportError:
        print("node start-up: rclpy not importable, skipped")
        return
    from dcv_control.core.config import default_params_path

    params = str(default_params_path())
    env = os.environ | {"DCV_CACHE_DIR": cache}
    print("node start-up to ready (warm design cache; process start to constructed node)")
    print(f"  (PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', '')!r}; "
          f"load average {os.getloadavg()[0]:.1f} at the start)")  # fmt: skip
    for name, target in NODES.items():
        walls, phases = [], []
        for _ in range(repeats):
            cmd = [sys.executable, "-c", _NODE_SCRIPT, repr(time.time()), target, params]
            out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
            t_exec, t_import, ready, cpu = map(float, out.stdout.strip().splitlines()[-1].split())
            walls.append(ready)
            phases.append((t_exec, t_import, ready - t_exec - t_import, cpu))
        med = [statistics.median(p[i] for p in phases) for i in range(4)]
        rec.add(f"start_{name}_s", walls, "s")
        print(
            f"  {name:10s} best {min(walls):5.2f} s  median {statistics.median(walls):5.2f} s"
            f"  (median: interpreter {med[0]:.2f} s, imports {med[1]:.2f} s, "
            f"init + construct {med[2]:.2f} s; CPU to ready best "
            f"{min(p[3] for p in phases):.2f} s, median {med[3]:.2f} s)"
        )


def main() -> None:
    """Print the start-up figures."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--no-nodes", action="store_true")
    p.add_argument("--nodes-only", action="store_true", help="fill a cache, time the nodes")
    add_record_flag(p)
    args = p.parse_args()
    rec = Recorder("bench_startup")
    if args.nodes_only:
        cache = tempfile.mkdtemp(prefix="dcv-bench-cache-")
        _run_sim(0.1, cache)  # fills the design cache (the same design as the nodes')
    else:
        cache = bench_sim(args.duration, args.repeats, rec)
        bench_command(args.duration, args.repeats, cache, rec)
    try:
        if not args.no_nodes:
            bench_nodes(cache, args.repeats, rec)
        if args.record:
            rec.write()
    finally:
        shutil.rmtree(cache, ignore_errors=True)


if __name__ == "__main__":
    main()
