"""Benchmark: the whole proofs suite (issue: under 60 s on this machine).

Prints the suite's wall time and its ratio to a baseline measured in the same run: importing
sympy in a fresh interpreter (the fixed cost every symbolic run pays).

    python bench/bench_proofs.py
"""

from __future__ import annotations

import subprocess
import sys
import time


def main() -> None:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import sympy"], check=True)
    base = time.perf_counter() - t0
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "bearcert.cli", "proofs", "--quiet", "--json"],
        check=True,
        capture_output=True,
    )
    suite = time.perf_counter() - t0
    print(
        f"proofs suite: {suite:.2f} s (budget 60 s); import sympy: {base:.2f} s; ratio suite/import = {suite / base:.1f}"
    )


if __name__ == "__main__":
    main()
