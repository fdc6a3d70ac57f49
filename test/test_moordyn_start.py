"""MoorDyn's state right after its start is fully initialised (no word of it is read from
memory MoorDyn never wrote), whatever the heap held before.

The line's own time is set only by MoorDyn's dynamic initial-condition path; MoorDyn's
``Serialize`` of an infinite double never returns (``pack754`` halves it forever). The
child process below fills freed heap memory with +inf first, so a regression shows as a
line time other than 0 or as states that differ between starts, and a hang in the child
is reported as such instead of hanging the suite.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

CHILD = textwrap.dedent(
    """
    import json, os, sys, tempfile
    import cmoordyn
    import numpy as np
    from dcv_control.core.config import scenario_from_params
    from dcv_plant_sim.core.backends.moordyn_model import CableSetup, input_file_text

    sc = scenario_from_params({"sim.plant": "moordyn", "model.payload_sign": "passive",
                               "moordyn.segments": 10, "disturbance.enabled": False})
    setup = CableSetup.from_scenario(sc)
    blobs, times = [], []
    for start in range(int(sys.argv[1])):
        poison = [np.full(n, np.inf) for n in range(1, 3000, 7)]  # freed: heap full of inf
        del poison
        path = os.path.join(tempfile.mkdtemp(), "line.dat")
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(input_file_text(sc, setup, sc.moordyn.dt))
        system = cmoordyn.create(path)
        assert cmoordyn.init(system, [0.0] * 5 + [-setup.L], [0.0] * 6, 0) == 0
        line = cmoordyn.get_line(system, 1)
        z = [cmoordyn.line_get_node_pos(line, i)[2] for i in range(11)]
        words = np.frombuffer(bytes(cmoordyn.serialize(system)), dtype="<f8")
        # the line's record: its time, then its node positions (a count, then x, y, z each)
        first = [i for i in np.flatnonzero(words == z[0]) if words[i + 3] == z[1]][-1]
        times.append(float(words[first - 4]))
        blobs.append(words.view("<u8").tolist())
        cmoordyn.close(system)
    varying = int(np.count_nonzero((np.array(blobs) != blobs[0]).any(axis=0)))
    print(json.dumps({"times": times, "varying": varying}))
    """
)


def test_moordyns_start_reads_no_uninitialised_memory() -> None:
    starts = 8
    try:
        done = subprocess.run(
            [sys.executable, "-c", CHILD, str(starts)],
            capture_output=True,
            text=True,
            timeout=600,  # a hang guard only: the child takes seconds
            check=False,
        )
    except subprocess.TimeoutExpired:
        raise AssertionError("MoorDyn's Serialize hung on an uninitialised word") from None
    assert done.returncode == 0, done.stderr
    found = json.loads(done.stdout.strip().splitlines()[-1])
    assert found["times"] == [0.0] * starts
    assert found["varying"] == 0
