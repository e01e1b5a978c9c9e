"""Held-out formation shapes for the compositional validated route (issue #24), as TOML text.

Written here, not in the bundled examples: they are the test's fixtures.  Every number is a short
decimal (exact in the spec); the random DAGs use a fixed numpy seed (deterministic).
"""

from __future__ import annotations

import math

import numpy as np

# gains per in-degree m, inside kd > 1/m and kp < 4/m - 4/(kd^2 m^3)
GAINS = {1: ("3.0", "10.0"), 2: ("1.5", "5.0"), 3: ("1.0", "3.5")}


def _vec(v) -> str:
    return "[" + ", ".join(f"{x:.4f}" for x in v) + "]"


def _spec(name: str, axis, rate: float, agents: list[dict]) -> str:
    out = [f'name = "{name}"', "[motion]", f"rotation = {{ axis = {_vec(axis)}, rate = {rate} }}"]
    for a in agents:
        out.append("[[agent]]")
        out.append(f"id = {a['id']}")
        if a.get("neighbors"):
            m = len(a["neighbors"])
            kp, kd = GAINS[m]
            out.append(f"neighbors = {list(a['neighbors'])}")
            out.append(f"kp = {kp}")
            out.append(f"kd = {kd}")
        out.append(f"desired = {_vec(a['desired'])}")
        if "position" in a:
            out.append(f"position = {_vec(a['position'])}")
            out.append(f"velocity = {_vec(a['velocity'])}")
    return "\n".join(out) + "\n"


def _errors(rng: np.random.Generator, n: int, size: float) -> tuple[np.ndarray, np.ndarray]:
    """Initial position and velocity errors, components rounded to 4 decimals."""
    return (
        np.round(rng.uniform(-size, size, (n, 3)), 4),
        np.round(rng.uniform(-size, size, (n, 3)), 4),
    )


def hexagon_previous(size: float = 0.15) -> str:
    """7 agents: leader 1 at the centre, followers 2..7 on a unit hexagon; 2 senses [1], k senses
    [1, k - 1] (ancestor sum 21)."""
    rng = np.random.default_rng(7)
    dp, dv = _errors(rng, 7, size)
    agents = [{"id": 1, "desired": (0.0, 0.0, 0.0)}]
    for k in range(2, 8):
        ang = 2 * math.pi * (k - 2) / 6
        des = (round(math.cos(ang), 4), round(math.sin(ang), 4), 0.0)
        nb = [1] if k == 2 else [1, k - 1]
        agents.append(
            {"id": k, "neighbors": nb, "desired": des, "position": np.add(des, dp[k - 1]),
             "velocity": dv[k - 1]}
        )  # fmt: skip
    return _spec("hexagon-previous", (0, 0, 1), 0.4, agents)


def hexagon_lff(size: float = 0.15) -> str:
    """6 agents on a unit hexagon, leader-first-follower: 2 senses [1], k senses [k-2, k-1]
    (ancestor sum 15)."""
    rng = np.random.default_rng(6)
    dp, dv = _errors(rng, 6, size)
    agents = []
    for k in range(1, 7):
        ang = 2 * math.pi * (k - 1) / 6
        des = (round(math.cos(ang), 4), round(math.sin(ang), 4), 0.0)
        if k == 1:
            agents.append({"id": 1, "desired": des})
            continue
        nb = [1] if k == 2 else [k - 2, k - 1]
        agents.append(
            {"id": k, "neighbors": nb, "desired": des, "position": np.add(des, dp[k - 1]),
             "velocity": dv[k - 1]}
        )  # fmt: skip
    return _spec("hexagon-lff", (0, 0, 1), 0.4, agents)


def random_dag(followers: int, seed: int, size: float = 0.1, name: str = "random-dag") -> str:
    """Leader 1 and ``followers`` followers; follower k senses 1-3 earlier agents (random, fixed
    seed); desired points on a jittered 3-D grid (spacing 1); rotation about a tilted axis."""
    rng = np.random.default_rng(seed)
    n = followers + 1
    side = math.ceil(n ** (1 / 3))
    pts = [(x, y, z) for z in range(side) for y in range(side) for x in range(side)][:n]
    jit = np.round(rng.uniform(-0.15, 0.15, (n, 3)), 4)
    des = [np.add(p, jit[k]) for k, p in enumerate(pts)]
    dp, dv = _errors(rng, n, size)
    agents = [{"id": 1, "desired": des[0]}]
    for k in range(2, n + 1):
        m = int(rng.integers(1, min(3, k - 1) + 1))
        nb = sorted(int(x) for x in rng.choice(np.arange(1, k), size=m, replace=False))
        agents.append(
            {"id": k, "neighbors": nb, "desired": des[k - 1],
             "position": np.add(des[k - 1], dp[k - 1]), "velocity": dv[k - 1]}
        )  # fmt: skip
    return _spec(name, (0.3, 0.2, 1.0), 0.3, agents)


def chain(depth: int, size: float = 0.05) -> str:
    """A chain of ``depth`` followers, k senses k - 1, on a helix (unit steps)."""
    rng = np.random.default_rng(depth)
    dp, dv = _errors(rng, depth + 1, size)
    agents = [{"id": 1, "desired": (0.0, 0.0, 0.0)}]
    for k in range(2, depth + 2):
        ang = 1.1 * (k - 1)
        des = (round(math.cos(ang), 4), round(math.sin(ang), 4), round(0.5 * (k - 1), 4))
        agents.append(
            {"id": k, "neighbors": [k - 1], "desired": des, "position": np.add(des, dp[k - 1]),
             "velocity": dv[k - 1]}
        )  # fmt: skip
    return _spec(f"chain-{depth}", (0, 0, 1), 0.4, agents)


def shallow(followers: int, size: float = 0.05) -> str:
    """Leader 1 at the centre, follower 2 senses [1], followers 3.. sense [1, 2] (depth 2, wide):
    the followers on a tilted ring of radius 2 around the leader, 2 above it; rotation about a
    tilted axis."""
    rng = np.random.default_rng(followers)
    dp, dv = _errors(rng, followers + 1, size)
    agents = [{"id": 1, "desired": (0.0, 0.0, 0.0)}]
    for k in range(2, followers + 2):
        if k == 2:
            des, nb = (0.0, 0.0, 1.0), [1]
        else:
            ang = 2 * math.pi * (k - 3) / (followers - 1)
            des = (
                round(2 * math.cos(ang), 4),
                round(2 * math.sin(ang), 4),
                round(0.3 * math.sin(2 * ang), 4),
            )
            nb = [1, 2]
        agents.append(
            {"id": k, "neighbors": nb, "desired": des, "position": np.add(des, dp[k - 1]),
             "velocity": dv[k - 1]}
        )  # fmt: skip
    return _spec(f"shallow-{followers}", (0.3, 0.2, 1.0), 0.4, agents)


def reference_levels(spec, ref) -> dict[int, float]:
    """E_i computed from an independent reference's initial edge errors ``ref[(k, l)][0]``: the
    largest ||x~_kl(0)|| over the edges (k, l) of follower i and of its ancestors (the level the
    certified times refer to, certificate/times.py)."""
    nbrs = {a.id: tuple(a.neighbors) for a in spec.agents}

    def ancestors(i: int) -> set[int]:
        out, stack = {i}, [i]
        while stack:
            for j in nbrs[stack.pop()]:
                if nbrs[j] and j not in out:
                    out.add(j)
                    stack.append(j)
        return out

    return {
        i: max(float(ref[(k, j)][0]) for k in ancestors(i) for j in nbrs[k])
        for i in nbrs if nbrs[i]
    }  # fmt: skip


SHAPES = {
    "hexagon-previous": hexagon_previous,
    "hexagon-lff": hexagon_lff,
    "random-dag-8": lambda: random_dag(8, 8),
    "random-dag-30": lambda: random_dag(30, 30, name="random-dag-30"),
    "shallow-10": lambda: shallow(10),
    "chain-10": lambda: chain(10),
}
