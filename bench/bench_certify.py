"""Benchmark (issues #7, #27): `bearcert certify` on paper-pyramid against merely importing numpy,
scipy, sympy and cvxpy in one process, with and without the validated route, and `bearcert tune
--example paper-pyramid`, all as fresh interpreters in one run (best of ``--reps``), with the load
average.

Two ratios per command: wall time, and CPU time (user + system of the child, from
``resource.getrusage(RUSAGE_CHILDREN)``).  On this shared 2-core machine the wall time of a
process at a load average of 6 is mostly waiting for a core; the CPU ratio is the one that says
what the code costs, the wall ratio is what a user on an idle machine sees (close to the CPU ratio
there: certify is single-threaded except for BLAS).

    python bench/bench_certify.py [--reps N] [--tune] [--no-bytecode] [--baseline PYTHON]

The commands run round-robin (floor, default, three routes; then again), so that a change of load
during the run hits all of them; ``--baseline`` adds another interpreter's runs to the rounds
(before/after a change in one run, e.g. a venv with main installed).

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


def timed(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """(wall time, CPU time) of one run of ``cmd``, in seconds."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=False, capture_output=True, env=env)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def commands(py: str) -> dict[str, list[str]]:
    """The import floor and the two certify commands, for the interpreter ``py``."""
    cli = [py, "-m", "bearcert.cli", "certify", "--quiet"]
    return {
        "floor": [py, "-c", "import numpy, scipy, scipy.integrate, scipy.linalg, sympy, cvxpy"],
        "default": cli,
        "three": cli + ["--routes", "as_printed,tightened,cascade"],
    }


LABELS = {
    "default": ("bearcert certify (paper-pyramid, default routes)", 3.0),
    "three": ("bearcert certify --routes as_printed,tightened,cascade", 1.5),
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--tune", action="store_true", help="also time tune --example paper-pyramid")
    ap.add_argument(
        "--no-bytecode", action="store_true", help="keep the environment's bytecode setting"
    )
    ap.add_argument(
        "--baseline",
        metavar="PYTHON",
        help="also measure with this interpreter (e.g. a venv with main installed), the runs "
        "interleaved with this one's so that both see the same load",
    )
    args = ap.parse_args()
    bytecode = not args.no_bytecode
    env = child_env(bytecode)
    pythons = {"this": sys.executable}
    if args.baseline:
        pythons["baseline"] = args.baseline
    cmds = {who: commands(py) for who, py in pythons.items()}
    load0 = os.getloadavg()[0]
    if bytecode:  # fill the bytecode cache (untimed)
        for who in cmds:
            for cmd in cmds[who].values():
                subprocess.run(cmd, check=False, capture_output=True, env=env)
    best: dict[tuple[str, str], tuple[float, float]] = {}
    for _ in range(args.reps):  # round-robin: every command once per round
        for who in cmds:
            for key, cmd in cmds[who].items():
                w, c = timed(cmd, env)
                bw, bc = best.get((who, key), (float("inf"), float("inf")))
                best[who, key] = (min(bw, w), min(bc, c))
    tune = (
        timed([sys.executable, "-m", "bearcert.cli", "tune", "--example", "paper-pyramid"], env)
        if args.tune
        else None
    )
    load1 = os.getloadavg()[0]
    cache = "cached under a prefix after a warm-up run" if bytecode else "as the environment has it"
    print(f"load average (1 min) {load0:.2f} before, {load1:.2f} after; best of {args.reps}")
    print(f"bytecode: {cache}")
    for who, py in pythons.items():
        fw, fc = best[who, "floor"]
        print(f"[{who}: {py}]")
        print(f"import numpy+scipy+sympy+cvxpy: {fw:.2f} s wall, {fc:.2f} s CPU")
        for key, (name, budget) in LABELS.items():
            w, c = best[who, key]
            print(
                f"{name}: {w:.2f} s wall, {c:.2f} s CPU; ratio certify/imports = {w / fw:.2f} "
                f"wall, {c / fc:.2f} CPU (budget {budget:g})"
            )
    if len(pythons) > 1:  # one floor for both: the floors differ by noise alone (same imports)
        fw = min(best[who, "floor"][0] for who in pythons)
        print(f"against the smaller floor ({fw:.2f} s wall):")
        for key, (name, _) in LABELS.items():
            print(
                f"  {name}: " + ", ".join(f"{who} {best[who, key][0] / fw:.2f}" for who in pythons)
            )
    if tune is not None:
        print(f"bearcert tune --example paper-pyramid: {tune[0]:.1f} s wall, {tune[1]:.1f} s CPU "
              "(budget 15 s)")  # fmt: skip


if __name__ == "__main__":
    main()
