"""Benchmark (issues #7, #27): `bearcert certify` on paper-pyramid against merely importing numpy,
scipy, sympy and cvxpy in one process, with and without the validated route, and `bearcert tune
--example paper-pyramid`, all as fresh interpreters in one run (best of ``--reps``), with the load
average.

Two ratios per command: wall time, and CPU time (user + system of the child, from
``resource.getrusage(RUSAGE_CHILDREN)``).  On this shared 2-core machine the wall time of a
process at a load average of 6 is mostly waiting for a core; the CPU ratio is the one that says
what the code costs, the wall ratio is what a user on an idle machine sees (close to the CPU ratio
there: certify is single-threaded except for BLAS).

    python bench/bench_certify.py [--reps N] [--tune] [--no-bytecode]

Bytecode: an installed bearcert has its modules compiled once (``__pycache__``); a shell with
PYTHONDONTWRITEBYTECODE=1 (as these sessions have) recompiles the worktree's ~70 modules in every
run (~0.15-0.2 s).  By default the children write and read bytecode under a cache prefix in the
temporary folder (PYTHONPYCACHEPREFIX, never in the tree) after one untimed warm-up run of each
command, as a user's install would; ``--no-bytecode`` keeps the calling environment's setting.

Budgets (issue #27): default routes <= 3x the import floor; ``--routes as_printed,tightened,cascade``
<= 1.5x; tune under 15 s.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time


def child_env(bytecode: bool) -> dict[str, str]:
    """The children's environment: no progress bars; bytecode cached under a prefix (see above)."""
    env = dict(os.environ, BEARCERT_PROGRESS="0")
    if bytecode:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = os.path.join(tempfile.gettempdir(), "bearcert-bench-pycache")
    return env


def measure(cmd: list[str], reps: int, env: dict[str, str], warm: bool) -> tuple[float, float]:
    """(best wall time, best CPU time) of ``reps`` runs of ``cmd``, in seconds (after one
    untimed run when ``warm``: the bytecode cache filled)."""
    best_wall = best_cpu = float("inf")
    if warm:
        subprocess.run(cmd, check=False, capture_output=True, env=env)
    for _ in range(reps):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, check=False, capture_output=True, env=env)
        wall = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        best_wall, best_cpu = min(best_wall, wall), min(best_cpu, cpu)
    return best_wall, best_cpu


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--tune", action="store_true", help="also time tune --example paper-pyramid")
    ap.add_argument(
        "--no-bytecode", action="store_true", help="keep the environment's bytecode setting"
    )
    args = ap.parse_args()
    reps = args.reps
    py = sys.executable
    bytecode = not args.no_bytecode
    env = child_env(bytecode)
    load0 = os.getloadavg()[0]
    floor = [py, "-c", "import numpy, scipy, scipy.integrate, scipy.linalg, sympy, cvxpy"]
    base = measure(floor, reps, env, bytecode)
    runs = {
        "bearcert certify (paper-pyramid, default routes)": (
            [py, "-m", "bearcert.cli", "certify", "--quiet"],
            3.0,
        ),
        "bearcert certify --routes as_printed,tightened,cascade": (
            [py, "-m", "bearcert.cli", "certify", "--quiet", "--routes",
             "as_printed,tightened,cascade"],
            1.5,
        ),
    }  # fmt: skip
    res = {name: measure(cmd, reps, env, bytecode) for name, (cmd, _) in runs.items()}
    tune = (
        measure([py, "-m", "bearcert.cli", "tune", "--example", "paper-pyramid"], 1, env, False)
        if args.tune
        else None
    )
    load1 = os.getloadavg()[0]
    cache = "cached under a prefix after a warm-up run" if bytecode else "as the environment has it"
    print(f"load average (1 min) {load0:.2f} before, {load1:.2f} after; best of {reps}")
    print(f"bytecode: {cache}")
    print(f"import numpy+scipy+sympy+cvxpy: {base[0]:.2f} s wall, {base[1]:.2f} s CPU")
    for name, (_, budget) in runs.items():
        w, c = res[name]
        print(
            f"{name}: {w:.2f} s wall, {c:.2f} s CPU; ratio certify/imports = {w / base[0]:.2f} "
            f"wall, {c / base[1]:.2f} CPU (budget {budget:g})"
        )
    if tune is not None:
        print(f"bearcert tune --example paper-pyramid: {tune[0]:.1f} s wall, {tune[1]:.1f} s CPU "
              "(budget 15 s)")  # fmt: skip


if __name__ == "__main__":
    main()
