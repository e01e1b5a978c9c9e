"""Benchmark (issue #27): the small-formation fast path of the simulator, before / after in one run.

"Before" is a git revision of the package (default abd79ec, the commit before the fast path),
extracted with ``git archive`` into a temporary directory and imported as ``bearcert`` by a fresh
interpreter; "after" is the working tree's package.  Each side measures, on paper-pyramid:

* the CPU time of one right-hand-side call (closed loop and unforced, the mean of 5,000 calls);
* ``bearcert simulate --tf 300`` in-process (closed loop with the estimator + unforced run,
  analysis stages excluded: only ``run_simulation``): wall and CPU time, and the RHS calls.

CPU times (``time.process_time``) are the figures to compare on a shared machine: the wall time
of a process on 2 cores at a load average of 8 is mostly waiting.

    python bench/bench_small.py [--before REV]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = r"""
import json, time
from bearcert import examples
from bearcert.certificate.ratecert import analyse_rates
from bearcert.certificate.simcert import run_simulation
from bearcert.model.simulate import ClosedLoop
spec = examples.load("paper-pyramid")
out = {}
for mode in ("closed-loop", "unforced"):
    cl = ClosedLoop(spec, mode=mode)
    y = cl.initial_state()
    t0 = time.process_time()
    for k in range(5000):
        cl.rhs(0.001 * k, y)
    out[mode] = (time.process_time() - t0) / 5000
_, rows = analyse_rates(spec)
t0, c0 = time.perf_counter(), time.process_time()
rep = run_simulation(spec, 300.0, rows=rows)
out["simulate"] = time.perf_counter() - t0
out["simulate_cpu"] = time.process_time() - c0
out["nfev"] = rep.closed.nfev + rep.unforced.nfev
print(json.dumps(out))
"""


def probe(pythonpath: str | None) -> dict:
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    env["BEARCERT_PROGRESS"] = "0"
    res = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, check=True
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--before", default="abd79ec")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        arch = Path(tmp) / "src.tar"
        subprocess.run(
            ["git", "-C", str(ROOT), "archive", "-o", str(arch), args.before, "analysis"],
            check=True,
        )
        with tarfile.open(arch) as tf:
            tf.extractall(tmp, filter="data")
        (Path(tmp) / "analysis").rename(Path(tmp) / "bearcert")
        before = probe(tmp)
    after = probe(None)
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    for key in ("closed-loop", "unforced"):
        b, a = before[key] * 1e6, after[key] * 1e6
        print(f"RHS call ({key}, CPU): before {b:.1f} us, after {a:.1f} us: ratio {b / a:.2f}x")
    for key, what in (("simulate_cpu", "CPU"), ("simulate", "wall")):
        b, a = before[key], after[key]
        print(
            f"simulate --tf 300 (closed loop + estimator, unforced; {what}): before {b:.2f} s "
            f"({before['nfev']} RHS calls), after {a:.2f} s ({after['nfev']} RHS calls): "
            f"ratio {b / a:.2f}x"
        )


if __name__ == "__main__":
    main()
