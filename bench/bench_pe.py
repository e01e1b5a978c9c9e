"""Benchmark: PE levels for paper-pyramid and a 1,000-agent formation (issue #4).

Ours: the closed form (rotations) and the cumulative-trapezoid quadrature (any motion).
Baseline: a naive loop that integrates every window from scratch (O(windows x samples)).
Ratios are measured in this one run, per agent, on the same agents and the same windows.

    python bench/bench_pe.py
"""

from __future__ import annotations

import math
import time

import numpy as np
from bearcert import examples
from bearcert.model.geometry import proj
from bearcert.model.pe import default_window, pe_closed_form, pe_quadrature
from bearcert.model.trajectory import DesiredTrajectory
from bearcert.spec import parse_spec


def big_spec(n: int, seed: int = 0) -> str:
    rng = np.random.default_rng(seed)
    parts = ['name = "big"\n[motion]\nrotation = { axis = [0.2, 0.1, 1], rate = 0.4 }\n']
    pos = rng.normal(size=(n, 3)) * 5
    for k in range(n):
        parts.append(
            f"[[agent]]\nid = {k + 1}\ndesired = [{pos[k, 0]:.6f}, {pos[k, 1]:.6f}, {pos[k, 2]:.6f}]\n"
        )
        if k:
            nb = sorted({int(rng.integers(0, k)) + 1 for _ in range(1 + (k > 2))})
            parts.append(f"neighbors = {nb}\nkp = 0.5\nkd = 5.0\n")
    return "".join(parts)


def naive(traj: DesiredTrajectory, agent: int, T: float, per_window: int = 400) -> float:
    edges = [e for e in traj.edges if e.i == agent]
    h = T / per_window
    best = math.inf
    for t0 in np.arange(0.0, traj.sample_span(), h):  # every window integrated from scratch
        ts = t0 + np.arange(per_window + 1) * h
        F = proj(traj.bearings(ts, edges)).sum(axis=1)
        avg = (0.5 * (F[0] + F[-1]) + F[1:-1].sum(axis=0)) * h / T
        best = min(best, float(np.linalg.eigvalsh(avg)[0]))
    return best


def main() -> None:
    tr = DesiredTrajectory(examples.load("paper-pyramid"))
    T = default_window(tr)
    t0 = time.perf_counter()
    for a in tr.spec.followers:
        pe_closed_form(tr, a.id, T)
    print(
        f"paper-pyramid, all followers, closed form: {time.perf_counter() - t0:.4f} s (budget 0.5 s)"
    )

    big = DesiredTrajectory(parse_spec(big_spec(1000)))
    T = default_window(big)
    t0 = time.perf_counter()
    for a in big.spec.followers:
        pe_closed_form(big, a.id, T)
    t_cf = time.perf_counter() - t0
    print(f"1000 agents, closed form: {t_cf:.3f} s (budget 10 s)")
    sub = [a.id for a in big.spec.followers[:10]]
    t0 = time.perf_counter()
    for aid in sub:
        pe_quadrature(big, aid, T, per_window=400)
    t_q = (time.perf_counter() - t0) / len(sub)
    t0 = time.perf_counter()
    for aid in sub[:3]:
        naive(big, aid, T)
    t_n = (time.perf_counter() - t0) / 3
    print(
        f"per agent: cumulative quadrature {t_q * 1e3:.1f} ms, naive per-window loop {t_n * 1e3:.1f} ms: "
        f"ratio naive/cumulative = {t_n / t_q:.1f}x; naive/closed-form = {t_n / (t_cf / 999):.0f}x"
    )


if __name__ == "__main__":
    main()
