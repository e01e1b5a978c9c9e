"""Benchmark (issue #27): the whole proofs suite against importing sympy in a fresh interpreter
(the fixed cost every symbolic run pays), cold (``--no-cache``, and an empty cache directory) and
warm (the cache filled by the cold run), in one run, with the load average.

    python bench/bench_proofs.py

Budgets: cold <= 5x import sympy, warm <= 1.5x.  The cache used here is a temporary directory
(XDG_CACHE_HOME), never the user's.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time


def wall(cmd: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    return time.perf_counter() - t0


def main() -> None:
    py = sys.executable
    proofs = [py, "-m", "bearcert.cli", "proofs", "--quiet", "--json"]
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        env = {k: v for k, v in os.environ.items() if k != "BEARCERT_NO_CACHE"}
        env["XDG_CACHE_HOME"] = tmp
        base = min(wall([py, "-c", "import sympy"], env) for _ in range(3))
        nocache = wall(proofs + ["--no-cache"], env)
        cold = wall(proofs, env)  # empty cache: every claim checked, results stored
        warm = min(wall(proofs, env) for _ in range(3))
    load1 = os.getloadavg()[0]
    print(f"load average (1 min) {load0:.2f} before, {load1:.2f} after")
    print(f"import sympy: {base:.2f} s (best of 3)")
    print(f"proofs --no-cache: {nocache:.2f} s; ratio = {nocache / base:.1f} (budget 5)")
    print(f"proofs, cold cache (fills it): {cold:.2f} s; ratio = {cold / base:.1f} (budget 5)")
    print(f"proofs, warm cache: {warm:.2f} s (best of 3); ratio = {warm / base:.2f} (budget 1.5)")


if __name__ == "__main__":
    main()
