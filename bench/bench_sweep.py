"""Sweep speed-up on dask.distributed: the same gain sweep of paper-pyramid on a LocalCluster with
2 workers and with 1, in one run; prints the wall-time ratio (timings only as ratios) and the
machine's load average (os.getloadavg) before and after each run: the speed-up needs two idle
cores, so a ratio measured next to other work says how loaded the machine was.  Each point is a
whole certify + simulation (about 1 s of CPU), far above Dask's per-task overhead (milliseconds),
so the points are not batched.

    python bench/bench_sweep.py            # 8 x 8 grid
    python bench/bench_sweep.py --n 20     # the issue's 20 x 20 grid
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main() -> None:
    import bearcert
    from bearcert.certificate.sweep import sweep

    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=8, help="grid points per axis")
    ap.add_argument("--tf", type=float, default=3.0)
    a = ap.parse_args()
    spec = bearcert.examples.load("paper-pyramid")
    kp = tuple(float(f"{v:.12g}") for v in np.linspace(0.2, 3.8, a.n))
    kd = tuple(float(f"{v:.12g}") for v in np.linspace(1.1, 12.0, a.n))
    from distributed import Client, LocalCluster

    times, results, loads, cpus = {}, {}, {}, {}
    print(f"cores: {os.cpu_count()}; load average (1, 5, 15 min) at start: "
          f"{_load()}", flush=True)  # fmt: skip
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=":0") as cluster, Client(cluster) as client:  # fmt: skip
            # warm every worker with one whole point (imports, SDP solver, caches): a cold
            # worker spends seconds on its first point, which would count once per worker
            client.run(_warm, spec, a.tf)
            before = os.getloadavg()[0]
            cpu0 = client.run(time.process_time)
            t0 = time.perf_counter()
            results[workers] = sweep(spec, kp=kp, kd=kd, tf=a.tf, client=client, progress=False)
            times[workers] = time.perf_counter() - t0
            cpu = client.run(time.process_time)
            share = [(cpu[w] - cpu0[w]) / times[workers] for w in cpu0]
            cpus[workers] = sum(cpu[w] - cpu0[w] for w in cpu0)
            loads[workers] = (before, os.getloadavg()[0])
            print(f"{workers} worker(s): {times[workers]:.1f} s wall; each worker busy "
                  f"{', '.join(f'{x:.0%}' for x in share)} of the wall time (CPU time / wall: "
                  f"below 100% = waiting for a core); 1-min load {loads[workers][0]:.2f} before, "
                  f"{loads[workers][1]:.2f} after", flush=True)  # fmt: skip
    same = results[1].points == results[2].points
    print(f"{a.n}x{a.n} sweep of paper-pyramid (tf {a.tf:g} s): 2 workers vs 1 speed-up "
          f"{times[1] / times[2]:.2f}x; identical results: {same}")  # fmt: skip
    print(f"CPU time of the workers: {cpus[1]:.1f} s with 1, {cpus[2]:.1f} s with 2; if each "
          f"worker had a core of its own the ratio would be about 2 x {cpus[1]:.1f} / "
          f"{cpus[2]:.1f} = {2 * cpus[1] / cpus[2]:.2f}x (an estimate, not a measurement)")  # fmt: skip
    busy = max(x for pair in loads.values() for x in pair)
    if busy > 0.5:
        print(f"note: the 1-min load average reached {busy:.2f} on {os.cpu_count()} cores during "
              "the runs (other processes): the ratio is below what an idle machine gives")  # fmt: skip


def _warm(spec, tf: float) -> None:
    from bearcert.certificate.sweep import SweepTask, evaluate_point

    evaluate_point(spec, SweepTask(0, 2.0, 5.0, None, 0, 0.5), None, tf, ("tightened",))


def _load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


if __name__ == "__main__":
    main()
