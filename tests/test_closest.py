"""Closest approach of every pair of agents (issue #22.1): the tracker against closed forms and
against a brute-force O(n^2) scan written here, on small and 200-agent formations."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from bearcert import examples
from bearcert.cli import main
from bearcert.model.closest import BRUTE_FORCE_AGENTS, REL_TOL, ClosestTracker
from bearcert.model.simulate import simulate
from bearcert.spec import parse_spec

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

# two followers sensing only the leader, mirror images in the plane y = 0 (constant bearings: the
# reflection is a symmetry of the loop), starting on each other's side: agents 2 and 3 are not
# neighbours and meet where they cross y = 0, away from the leader (issue #22.1)
MIRROR = """
name = "mirror"
[motion]
rotation = { axis = [0, 0, 1], rate = 0.0 }

[[agent]]
id = 1
desired = [0, 0, 0]

[[agent]]
id = 2
neighbors = [1]
kp = 3.0
kd = 10.0
desired = [0, 1, 0]
position = [1, -1, 0.5]
velocity = [0, 0, 0]

[[agent]]
id = 3
neighbors = [1]
kp = 3.0
kd = 10.0
desired = [0, -1, 0]
position = [1, 1, 0.5]
velocity = [0, 0, 0]
"""


def brute_force(t: np.ndarray, p: np.ndarray) -> tuple[float, int, int, float]:
    """min over the samples (K,) of every pair's distance, p (K, n, 3): O(K n^2) by design."""
    best = (math.inf, 0, 1, 0.0)
    n = p.shape[1]
    for a in range(n - 1):
        d = np.linalg.norm(p[:, a + 1 :] - p[:, a : a + 1], axis=-1)  # (K, n - a - 1)
        k, m = np.unravel_index(int(np.argmin(d)), d.shape)
        if d[k, m] < best[0]:
            best = (float(d[k, m]), a, a + 1 + int(m), float(t[k]))
    return best


def _linear_run(tracker: ClosestTracker, p0: np.ndarray, v: np.ndarray, ts: np.ndarray) -> None:
    """Feed agents moving on straight lines p(t) = p0 + v t (the Hermite interpolant is exact)."""
    tracker.start(float(ts[0]), p0 + v * ts[0])
    for t0, t1 in zip(ts[:-1], ts[1:], strict=True):
        tracker.step(float(t0), float(t1), p0 + v * t0, v, p0 + v * t1, v)


@pytest.mark.parametrize("decoys", [0, 2 * BRUTE_FORCE_AGENTS])  # all pairs, then the k-d tree
def test_straight_lines_closed_form(decoys: int) -> None:
    # a = (t, 0, 0), b = (0.3, t - 1, 0.1) cross (for t in [0, 2]) at the closed-form minimum:
    # |a - b|^2 = (t - 0.3)^2 + (t - 1)^2 + 0.01, minimal at t = 0.65, distance sqrt(0.255)
    p0 = [[0.0, 0.0, 0.0], [0.3, -1.0, 0.1]]
    v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    for k in range(decoys):  # at rest on a lattice of spacing 5, at least 20 from the pair
        p0.append([20.0 + 5.0 * (k % 5), 5.0 * ((k // 5) % 5), 5.0 * (k // 25)])
        v.append([0.0, 0.0, 0.0])
    P0, V = np.array(p0), np.array(v)
    tr = ClosestTracker(list(range(1, len(p0) + 1)), [(2, 1)])
    _linear_run(tr, P0, V, np.linspace(0.0, 2.0, 9))  # steps of 0.25: the minimum is inside one
    res = tr.result()
    assert (res.i, res.j) == (1, 2) and res.edge
    assert abs(res.t - 0.65) < 1e-9
    assert res.distance <= math.sqrt(0.255) * (1 + 1e-12)
    assert res.distance >= math.sqrt(0.255) * (1 - REL_TOL)


def test_mirror_followers_meet_between_samples() -> None:
    spec = parse_spec(MIRROR)
    sim = simulate(spec, 6.0, samples=6001)
    res = sim.closest
    assert res is not None and (res.i, res.j) == (2, 3) and not res.edge
    # the brute force over samples 1 ms apart: the tracker (between solver steps) is at most that
    d_b, a, b, t_b = brute_force(sim.t, sim.p)
    assert (a, b) == (1, 2)
    assert res.distance <= d_b * (1 + 1e-6)
    assert res.distance < 1e-3  # they do meet (the mirror symmetry makes it a crossing)
    assert abs(res.t - t_b) < 0.01
    # the sampled relative distance in y is 2|y_2|: it changes sign at the meeting
    y2 = sim.p[:, 1, 1]
    k = int(np.nonzero(np.diff(np.sign(y2)))[0][0])
    assert sim.t[k] <= res.t + 1e-3 and res.t <= sim.t[k + 1] + 1e-3


def test_paper_pyramid_against_brute_force() -> None:
    sim = simulate(examples.load("paper-pyramid"), 20.0, samples=8001)
    d_b, a, b, t_b = brute_force(sim.t, sim.p)
    res = sim.closest
    ids = sim.ids
    assert (res.i, res.j) == (ids[a], ids[b])
    assert d_b * (1 - 2 * REL_TOL) <= res.distance <= d_b * (1 + 1e-6)
    assert abs(res.t - t_b) < 0.05


def test_200_agents_against_brute_force() -> None:
    from bench_scale import scale_spec

    spec = scale_spec(200)
    sim = simulate(spec, 3.0, samples=601)
    d_b, a, b, t_b = brute_force(sim.t, sim.p)
    res = sim.closest
    assert len(spec.agents) > BRUTE_FORCE_AGENTS
    assert {res.i, res.j} == {sim.ids[a], sim.ids[b]}
    assert d_b * (1 - 2 * REL_TOL) <= res.distance <= d_b * (1 + 1e-6)


def test_unforced_run_has_no_closest_approach() -> None:
    sim = simulate(examples.load("paper-pyramid"), 2.0, mode="unforced", store_states=False)
    assert sim.closest is None


def test_simulate_cli_reports_the_closest_pair(capsys) -> None:
    assert main(["simulate", "--example", "lff-5", "--tf", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    c = out["closest_approach"]
    assert len(c["agents"]) == 2 and c["distance"] > 0 and 0 <= c["t"] <= 4
    assert main(["simulate", "--example", "lff-5", "--tf", "4"]) == 0
    assert "closest approach of any two agents" in capsys.readouterr().out


def test_rigid_rotation_keeps_the_candidate_set() -> None:
    """200 points rotating rigidly about z (w = 0.4 rad/s): every distance is constant, so the
    closest pair is the one at t = 0 (brute force here); in the frame of the rotation the agents do
    not move, so the k-d tree candidate set is built once and kept for every step."""
    from bearcert.model.geometry import rotation

    rng = np.random.default_rng(5)
    x0 = rng.normal(size=(200, 3)) * 5.0
    w, axis = 0.4, np.array([0.0, 0.0, 1.0])
    ts = np.linspace(0.0, 10.0, 201)

    def state(t: float) -> tuple[np.ndarray, np.ndarray]:
        rt = rotation(axis, np.array([w * t]))[0].T  # R(t)^T, R(t) = exp(w t [a]x)
        p = x0 @ rt.T
        return p, -w * np.cross(axis, p)  # d/dt R^T x0 = -w [a]x R^T x0

    tr = ClosestTracker(list(range(200)), [], (axis, w))
    tr.start(0.0, state(0.0)[0])
    for t0, t1 in zip(ts[:-1], ts[1:], strict=True):
        (p0, v0), (p1, v1) = state(float(t0)), state(float(t1))
        tr.step(float(t0), float(t1), p0, v0, p1, v1)
    d = np.linalg.norm(x0[:, None] - x0[None], axis=-1)[np.triu_indices(200, 1)]
    res = tr.result()
    assert abs(res.distance - d.min()) <= REL_TOL * d.min()
    assert tr.refreshes == 1  # one ball query for 200 steps
