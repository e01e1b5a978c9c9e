"""Benchmark: simulating a 1,000-agent formation for 30 s (budget 5 s), and the vectorised
right-hand side against a per-agent Python loop (the baseline kept here), in one run.

    python bench/bench_simulate.py
"""

from __future__ import annotations

import time

import numpy as np
from bearcert.model.simulate import ClosedLoop, simulate
from bearcert.spec import parse_spec
from bench_pe import big_spec


def loop_rhs(cl: ClosedLoop, t: float, y: np.ndarray) -> np.ndarray:
    """Baseline: eq. [eq:ui] agent by agent, neighbor by neighbor."""
    p, v, _ = cl.split(y)
    ps, vs, us = cl.traj.states_at(t)
    u = np.array(us)
    idx = cl.traj.index
    for a in cl.spec.followers:
        i = idx[a.id]
        for j_id in a.neighbors:
            j = idx[j_id]
            d = p[j] - p[i]
            g = d / np.linalg.norm(d)
            pstar = ps[j] - ps[i]
            u[i] += -float(a.kp) * (pstar - g * (g @ pstar)) + float(a.kd) * (
                (v[j] - v[i]) - (vs[j] - vs[i])
            )
    return np.concatenate([v.ravel(), u.ravel()])


def main() -> None:
    spec = parse_spec(big_spec(1000))
    t0 = time.perf_counter()
    import scipy.integrate  # noqa: F401  (the one-off import, timed apart from the simulation)

    print(f"import scipy.integrate: {time.perf_counter() - t0:.2f} s (once per process)")
    t0 = time.perf_counter()
    res = simulate(spec, 30.0)
    wall = time.perf_counter() - t0
    print(
        f"1000 agents, 30 s simulated: {wall:.2f} s wall (budget 5 s), {res.nfev} RHS evaluations, {res.t.size} samples"
    )
    cl = ClosedLoop(spec)
    y = cl.initial_state()
    reps = 50
    t0 = time.perf_counter()
    for k in range(reps):
        cl.rhs(0.1 * k, y)
    vec = (time.perf_counter() - t0) / reps
    t0 = time.perf_counter()
    for k in range(reps):
        loop_rhs(cl, 0.1 * k, y)
    loop = (time.perf_counter() - t0) / reps
    assert np.allclose(cl.rhs(0.3, y), loop_rhs(cl, 0.3, y))
    print(
        f"RHS: vectorised {vec * 1e3:.3f} ms, per-agent loop {loop * 1e3:.3f} ms: ratio loop/vectorised = {loop / vec:.1f}x"
    )


if __name__ == "__main__":
    main()
