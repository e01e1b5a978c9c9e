"""Benchmark (issues #7, #27): `bearcert certify` on paper-pyramid against merely importing numpy,
scipy, sympy and cvxpy in one process, with and without the validated route, all as fresh
interpreters in one run (best of ``--reps``), with the load average.

    python bench/bench_certify.py [--reps N]

Budgets (issue #27): default routes <= 3x the import floor; ``--routes as_printed,tightened,cascade``
<= 1.5x.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time


def wall(cmd: list[str], reps: int) -> float:
    best = float("inf")
    for _ in range(reps):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=False, capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=3)
    reps = ap.parse_args().reps
    py = sys.executable
    load0 = os.getloadavg()[0]
    base = wall([py, "-c", "import numpy, scipy, scipy.integrate, sympy, cvxpy"], reps)
    full = wall([py, "-m", "bearcert.cli", "certify", "--quiet"], reps)
    fast = wall(
        [
            py,
            "-m",
            "bearcert.cli",
            "certify",
            "--quiet",
            "--routes",
            "as_printed,tightened,cascade",
        ],
        reps,
    )
    load1 = os.getloadavg()[0]
    print(f"load average (1 min) {load0:.2f} before, {load1:.2f} after; best of {reps}")
    print(f"import numpy+scipy+sympy+cvxpy: {base:.2f} s")
    print(
        f"bearcert certify (paper-pyramid, default routes): {full:.2f} s; "
        f"ratio certify/imports = {full / base:.2f} (budget 3)"
    )
    print(
        f"bearcert certify --routes as_printed,tightened,cascade: {fast:.2f} s; "
        f"ratio certify/imports = {fast / base:.2f} (budget 1.5)"
    )


if __name__ == "__main__":
    main()
