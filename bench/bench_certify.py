"""Benchmark: `bearcert certify` on paper-pyramid against merely importing numpy, scipy, sympy
and cvxpy in one process (issue #7: ratio under 3), both as fresh interpreters, in one run.

    python bench/bench_certify.py
"""

from __future__ import annotations

import subprocess
import sys
import time


def wall(cmd: list[str], reps: int = 3) -> float:
    best = float("inf")
    for _ in range(reps):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=False, capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    base = wall([sys.executable, "-c", "import numpy, scipy, scipy.integrate, sympy, cvxpy"])
    cert = wall([sys.executable, "-m", "bearcert.cli", "certify", "--quiet"])
    print(
        f"import numpy+scipy+sympy+cvxpy: {base:.2f} s; bearcert certify (paper-pyramid): {cert:.2f} s; "
        f"ratio certify/imports = {cert / base:.2f} (budget 3)"
    )


if __name__ == "__main__":
    main()
