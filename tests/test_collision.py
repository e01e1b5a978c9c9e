"""Collision detection (issue #18, 'Wrong collision reasons'): a meeting between samples cannot be
missed, the first one is reported, and the reason names the run; only the closed loop speaks to
Assumption 3."""

from __future__ import annotations

import numpy as np
import pytest
from bearcert.errors import CollisionError
from bearcert.model.simulate import hermite_min_distance, simulate
from bearcert.spec import parse_spec


def _curve(D0, V0, D1, V1, s):
    """Cubic Hermite basis written out here (independent of the code under test)."""
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00[:, None] * D0 + h10[:, None] * V0 + h01[:, None] * D1 + h11[:, None] * V1


def test_off_grid_dip_with_small_turn_is_found() -> None:
    # x(s) = 1 + s (s - 1)(a + b s) dips to ~7e-4 near s = 0.63 and comes back; y(s) = 0.02 s^3:
    # both ends at distance >= 1 and the direction turns by ~1 degree, so neither the endpoints,
    # a grid at s = 1/4, 1/2, 3/4 nor a 'turned by more than 90 degrees' test sees it
    a, b = 1.2, 4.9
    x0, x1 = 1.0, 1.0
    dx0, dx1 = -a, a + b  # x'(0), x'(1)
    D0, D1 = np.array([[x0, 0.0, 0.0]]), np.array([[x1, 0.02, 0.0]])
    V0, V1 = np.array([[dx0, 0.0, 0.0]]), np.array([[dx1, 0.06, 0.0]])  # h = 1
    s = np.linspace(0.0, 1.0, 200001)
    d = np.linalg.norm(_curve(D0[0], V0[0], D1[0], V1[0], s), axis=-1)
    assert d.min() < 0.009 and min(d[50000], d[100000], d[150000]) > 0.03  # the premise
    first = s[np.argmax(d < 0.01)]
    hit = hermite_min_distance(D0, V0, D1, V1, 1.0, 0.01)
    assert hit is not None
    dist, s_hit, k = hit
    assert k == 0 and abs(s_hit - first) < 1e-4 and dist <= 0.01 + 1e-9


def test_random_cubics_never_missed_never_invented() -> None:
    rng = np.random.default_rng(7)
    s = np.linspace(0.0, 1.0, 20001)
    thr = 0.2
    n_hit = 0
    for _ in range(150):
        D0, D1 = rng.normal(size=(2, 3)) * rng.uniform(0.05, 0.6)
        V0, V1 = rng.normal(size=(2, 3)) * rng.uniform(0.1, 3.0)
        d = np.linalg.norm(_curve(D0, V0, D1, V1, s), axis=-1)
        hit = hermite_min_distance(D0[None], V0[None], D1[None], V1[None], 1.0, thr)
        if d.min() < thr * (1 - 1e-6):
            n_hit += 1
            assert hit is not None, d.min()
            assert abs(hit[1] - s[np.argmax(d < thr)]) < 2e-4
        elif d.min() > thr * (1 + 1e-6):
            assert hit is None
    assert n_hit > 10  # the sample exercises both branches


def test_first_meeting_among_many_edges() -> None:
    # two edges meet in the same interval; the earlier one is reported
    D0 = np.array([[-1.0, 0.001, 0.0], [-1.0, 0.0, 0.002]])
    D1 = np.array([[1.0, 0.001, 0.0], [3.0, 0.0, 0.002]])
    V0 = D1 - D0
    V1 = D1 - D0  # straight lines: D(s) = D0 + s (D1 - D0)
    hit = hermite_min_distance(D0, V0, D1, V1, 1.0, 0.01)
    # edge 0 reaches distance 0.01 at s = (1 - sqrt(1e-4 - 1e-6))/2, edge 1 at (1 - sqrt(1e-4 - 4e-6))/4
    s0 = (1 - np.sqrt(1e-4 - 1e-6)) / 2
    s1 = (1 - np.sqrt(1e-4 - 4e-6)) / 4
    assert s1 < s0 and hit is not None and hit[2] == 1 and abs(hit[1] - s1) < 1e-9


# Agent 3 senses 2, 2 senses 1 (static formation along x).  Agent 2 starts 0 m off but moving at
# 2 m/s in y; agent 3 has the same relative position as desired and a relative velocity of 6 m/s
# straight at agent 2.  In the unforced run agent 2 is on its desired (static) state, so agent 3
# flies into p_2* (x(t) = 2 - 1.2 (1 - exp(-5 t)) reaches 1 at t = ln(6)/5 = 0.358 s); in the real
# loop agent 2 brakes in y (kd = 5) while agent 3 keeps its y velocity, and they pass apart.
THREE = """
name = "unforced-only"
[motion]
rotation = { axis = [0, 0, 1], rate = 0.0 }
[[agent]]
id = 1
desired = [0, 0, 0]
[[agent]]
id = 2
neighbors = [1]
kp = 1.0
kd = 5.0
desired = [1, 0, 0]
position = [1, 0, 0]
velocity = [0, 2, 0]
[[agent]]
id = 3
neighbors = [2]
kp = 1.0
kd = 5.0
desired = [2, 0, 0]
position = [2, 0, 0]
velocity = [-6, 2, 0]
"""


def test_unforced_meeting_is_not_assumption3() -> None:
    spec = parse_spec(THREE)
    closed = simulate(spec, 3.0)  # no meeting in the real loop: no exception
    d = np.min(np.linalg.norm(closed.p[:, 2] - closed.p[:, 1], axis=-1))
    assert d > 0.05
    un = simulate(spec, 3.0, mode="unforced", on_collision="stop")
    assert un.meeting is not None and un.meeting.run == "unforced"
    assert (un.meeting.i, un.meeting.j) == (3, 2)
    assert abs(un.meeting.t - np.log(6) / 5) < 0.02
    assert un.t[-1] <= un.meeting.t + 1e-12
    assert "unforced" in un.meeting.describe() and "not Assumption 3" in un.meeting.describe()
    with pytest.raises(CollisionError) as info:
        simulate(spec, 3.0, mode="unforced")
    assert "unforced" in str(info.value) and not str(info.value).startswith("Assumption 3")


def test_closed_loop_meeting_names_the_run_and_first_time() -> None:
    # the follower flies through the leader at 30 m/s from 0.5 m: first meeting near t = 0.5/30
    spec = parse_spec(
        THREE.replace(
            "position = [1, 0, 0]\nvelocity = [0, 2, 0]",
            "position = [0, 0.5, 0]\nvelocity = [0, -30, 0]",
        ).replace("velocity = [-6, 2, 0]", "velocity = [0, 0, 0]")
    )
    with pytest.raises(CollisionError) as info:
        simulate(spec, 2.0)
    e = info.value
    assert (e.i, e.j) == (2, 1) and 0.0 < e.t < 0.5 / 30 * 1.2
    assert (
        "closed loop" in str(e) and "first meeting" in str(e) and str(e).startswith("Assumption 3")
    )
