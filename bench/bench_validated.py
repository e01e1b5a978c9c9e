"""Benchmark: the cost of the validated route (issue #12) as a ratio to the rest of `certify`,
measured in one run, on paper-pyramid and on a generated 100-agent formation.

    python bench/bench_validated.py [--n 100]
    python bench/bench_validated.py --growth [10 100 1000 5000]

For each formation it times, in this process, `certify(spec, tf=30, routes=())` (every other
stage) and the validated route alone (`validated_group` on the same model), and prints the ratio
validated / rest, the outcome of the route and, for paper-pyramid, also the ratio of a whole
`certify` with the route to one without (the issue's budget: at most 5x).
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def generated(n: int, seed: int = 1):
    """n agents spread in 3-D, each follower sensing 1 to 3 earlier agents, rotation 0.4 rad/s,
    admissible gains kp = 0.5 / m, kd = 3, initial positions 0.05 off the desired ones."""
    import bearcert

    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1, 1, (n, 3)) * n ** (1 / 3)
    agents = [{"id": 1, "desired": [float(x) for x in pts[0]]}]
    for k in range(1, n):
        m = int(rng.integers(1, min(3, k) + 1))
        nb = sorted(int(x) + 1 for x in rng.choice(k, size=m, replace=False))
        off = rng.normal(size=3) * 0.05
        agents.append(
            {
                "id": k + 1,
                "neighbors": nb,
                "kp": round(0.5 / m, 6),
                "kd": 3.0,
                "desired": [float(x) for x in pts[k]],
                "position": [float(x) for x in pts[k] + off],
            }
        )
    return bearcert.Spec.from_dict(
        {
            "name": f"gen-{n}",
            "motion": {"rotation": {"axis": [0, 0, 1], "rate": 0.4}},
            "agent": agents,
        }
    )


def measure(spec) -> dict:
    import bearcert
    from bearcert.certificate.ratecert import analyse_rates
    from bearcert.certificate.validated import validated_group
    from bearcert.model.formation import Formation

    t0 = time.perf_counter()
    rest = bearcert.certify(spec, tf=30.0, routes=())
    t_rest = time.perf_counter() - t0
    model = Formation(spec)
    _, rows = analyse_rates(spec, model=model)
    t0 = time.perf_counter()
    _hyps, v = validated_group(model, rows)
    t_val = time.perf_counter() - t0
    return {"rest": t_rest, "validated": t_val, "ok": v.ok, "summary": v.summary,
            "verdict_rest": rest.verdict.value}  # fmt: skip


def growth(sizes: list[int]) -> None:
    """The route alone (``route.run`` on the model, no other stage) on generated(n) for each n:
    wall seconds, the route's work (enclosure pieces, its deterministic budget unit), the outcome,
    and the growth exponent: the least-squares slope of log(wall) against log(n) (issue #24's
    goal: <= 1.2), with the same slope for the work."""
    from bearcert.model.formation import Formation
    from bearcert.model.validated import route

    rows = []
    for n in sizes:
        model = Formation(generated(n))
        t0 = time.perf_counter()
        res = route.run(model)
        wall = time.perf_counter() - t0
        rows.append((n, wall, res.work, res.ok, res.summary))
        print(
            f"n = {n:>6}: route {wall:8.2f} s, work {res.work:>7} pieces, "
            f"{'CERTIFIED by the route' if res.ok else 'fell back'}: {res.summary[:160]}",
            flush=True,
        )
    if len(rows) >= 2:
        x = np.log([r[0] for r in rows])
        for name, k in (("wall", 1), ("work", 2)):
            y = np.log([max(r[k], 1e-9) for r in rows])
            slope = float(np.polyfit(x, y, 1)[0])
            print(f"growth exponent of the route's {name} in n: {slope:.2f} (goal <= 1.2)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument(
        "--growth",
        nargs="*",
        type=int,
        metavar="N",
        help="time the route alone at these sizes (default 10 100 1000 5000) and print the "
        "growth exponent",
    )
    args = ap.parse_args()
    if args.growth is not None:
        growth(args.growth or [10, 100, 1000, 5000])
        return
    import bearcert

    pyramid = bearcert.examples.load("paper-pyramid")
    r = measure(pyramid)
    t0 = time.perf_counter()
    bearcert.certify(pyramid, tf=30.0)
    t_full = time.perf_counter() - t0
    print(
        f"paper-pyramid: rest of certify {r['rest']:.2f} s, validated route {r['validated']:.2f} s "
        f"(ratio {r['validated'] / r['rest']:.2f}); whole certify with / without the route "
        f"{t_full / r['rest']:.2f}x (budget 5x); route: {r['summary']}"
    )
    big = generated(args.n)
    r = measure(big)
    print(
        f"{args.n} agents: rest of certify {r['rest']:.2f} s, validated route {r['validated']:.2f} s "
        f"(ratio {r['validated'] / r['rest']:.2f}); route: {'ok' if r['ok'] else 'fell back'}: "
        f"{r['summary']}"
    )


if __name__ == "__main__":
    main()
