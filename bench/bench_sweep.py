"""Sweep speed-up on dask.distributed: the same gain sweep of paper-pyramid on a LocalCluster with
2 workers and with 1, in one run; prints the wall-time ratio (timings only as ratios).

    python bench/bench_sweep.py            # 8 x 8 grid
    python bench/bench_sweep.py --n 20     # the issue's 20 x 20 grid
"""

from __future__ import annotations

import argparse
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

    times, results = {}, {}
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=":0") as cluster, Client(cluster) as client:  # fmt: skip
            client.run(lambda: __import__("bearcert.certificate.certify"))  # warm imports
            t0 = time.perf_counter()
            results[workers] = sweep(spec, kp=kp, kd=kd, tf=a.tf, client=client, progress=False)
            times[workers] = time.perf_counter() - t0
    same = results[1].points == results[2].points
    print(f"{a.n}x{a.n} sweep of paper-pyramid (tf {a.tf:g} s): 2 workers vs 1 speed-up "
          f"{times[1] / times[2]:.2f}x; identical results: {same}")  # fmt: skip


if __name__ == "__main__":
    main()
