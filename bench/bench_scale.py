"""Scale benchmark (issue #17): wall time and peak RSS of check / pe / rates / simulate / certify
on generated formations of n = 10 ... 20,000 agents, and the fitted growth exponent.

Formations: desired positions spread in 3-D (so that the shortest edge does not shrink with n),
each follower sensing 1 to 3 earlier agents, rotation 0.4 rad/s about a tilted axis, admissible
gains, a non-zero initial error on every follower; simulate/certify run the estimator.

Each (command, n) runs in a fresh subprocess so that the peak RSS is that command's own
(``resource.getrusage(RUSAGE_SELF).ru_maxrss`` of the child).  Timings are ratios measured in
this one run on this machine; the growth exponent is the least-squares slope of log(wall)
against log(n) over the sizes n >= 1,000 that were run.

    python bench/bench_scale.py                      # every size, every command
    python bench/bench_scale.py --sizes 10 100 1000 --commands pe rates
    python bench/bench_scale.py --repeat 3           # minimum of 3 runs
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time

import numpy as np

SIZES = (10, 100, 1000, 5000, 20000)
COMMANDS = ("check", "pe", "rates", "simulate", "certify")


def scale_dict(n: int, seed: int = 0) -> dict:
    """A generated leader-follower formation of n agents (a dict for ``Spec.from_dict``)."""
    rng = np.random.default_rng(seed)
    side = 4.0 * n ** (1.0 / 3.0)  # about 4 length units per agent along each axis
    pos = rng.uniform(-side / 2, side / 2, size=(n, 3))
    agents = [{"id": 1, "desired": [float(x) for x in pos[0]]}]
    for k in range(1, n):
        m = int(rng.integers(1, 4)) if k > 2 else min(k, 2)
        nbrs = sorted({int(x) + 1 for x in rng.choice(k, size=min(m, k), replace=False)})
        m = len(nbrs)
        # kd > 1/m and kp < 4/m - 4/(kd^2 m^3), with margin
        kd = 5.0
        kp = round(0.5 * (4.0 / m - 4.0 / (kd * kd * m**3)), 3)
        err = rng.normal(size=3) * 0.05
        agents.append(
            {
                "id": k + 1,
                "neighbors": nbrs,
                "kp": kp,
                "kd": kd,
                "desired": [float(x) for x in pos[k]],
                "position": [float(x) for x in pos[k] + err],
                "velocity": [0.0, 0.0, 0.0],
            }
        )
    return {
        "name": f"scale-{n}",
        "motion": {"rotation": {"axis": [0.2, 0.1, 1.0], "rate": 0.4}},
        "agent": agents,
    }


def scale_spec(n: int, seed: int = 0):
    from bearcert.spec import Spec

    return Spec.from_dict(scale_dict(n, seed), source=f"scale-{n}")


def run_one(command: str, n: int, tf: float) -> dict:
    """Run one command in this process and return its wall time (spec generation excluded)."""
    import resource

    spec = scale_spec(n)
    t0 = time.perf_counter()
    if command == "check":
        from bearcert.certificate.check import run_check

        run_check(spec)
    elif command == "pe":
        from bearcert.certificate.pecert import analyse_pe

        analyse_pe(spec)
    elif command == "rates":
        from bearcert.certificate.ratecert import analyse_rates

        analyse_rates(spec)
    elif command == "simulate":
        from bearcert.certificate.simcert import run_simulation

        run_simulation(spec, tf, samples=1501, estimator=True)
    elif command == "certify":
        from bearcert.certificate.certify import certify

        cert = certify(spec, tf=tf, routes=())
        print(f"# verdict {cert.verdict.name}", file=sys.stderr)
    else:
        raise SystemExit(f"unknown command {command}")
    wall = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB -> MiB (Linux)
    return {"command": command, "n": n, "wall": wall, "rss_mib": rss}


def growth_exponent(ns: list[int], walls: list[float]) -> float | None:
    pts = [(math.log(n), math.log(w)) for n, w in zip(ns, walls) if n >= 1000 and w > 0]
    if len(pts) < 2:
        return None
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    ap.add_argument("--commands", nargs="*", default=list(COMMANDS))
    ap.add_argument("--tf", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=1800.0)
    ap.add_argument("--one", nargs=2, metavar=("COMMAND", "N"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(run_one(args.one[0], int(args.one[1]), args.tf)))
        return
    print(f"{'command':>9} {'n':>7} {'wall s':>9} {'peak RSS MiB':>13}")
    for cmd in args.commands:
        ns, walls = [], []
        for n in args.sizes:
            best = None
            for _ in range(args.repeat):
                try:
                    out = subprocess.run(
                        [sys.executable, __file__, "--one", cmd, str(n), "--tf", str(args.tf)],
                        capture_output=True,
                        text=True,
                        timeout=args.timeout,
                    )
                except subprocess.TimeoutExpired:
                    print(
                        f"{cmd:>9} {n:>7} {'> ' + str(int(args.timeout)):>9} {'-':>13}", flush=True
                    )
                    best = None
                    break
                if out.returncode != 0:
                    last = (out.stderr.strip().splitlines() or ["?"])[-1]
                    print(f"{cmd:>9} {n:>7} failed (exit {out.returncode}): {last}", flush=True)
                    best = None
                    break
                row = json.loads(out.stdout.strip().splitlines()[-1])
                if best is None or row["wall"] < best["wall"]:
                    best = row
            if best is None:
                continue
            ns.append(n)
            walls.append(best["wall"])
            print(f"{cmd:>9} {n:>7} {best['wall']:>9.2f} {best['rss_mib']:>13.0f}", flush=True)
        k = growth_exponent(ns, walls)
        if k is not None:
            print(f"{cmd:>9} growth exponent (n >= 1000): {k:.2f}", flush=True)


if __name__ == "__main__":
    main()
