"""Issue #24, "invariances hold": the closed loop of control law [eq:ui] is equivariant under a
change of length unit (claim ``validated.scale_equivariance``), so the validated route must prove
a formation drawn in millimetres and the same formation in kilometres alike, and must not care
how the agents are numbered.

Reference values: exact powers of two (a spec scaled by 4 is the exact binary image of the
original, so the route's lengths must be exactly 4 times as large and its rates and times
identical), the claims checked against the independent inertial-frame simulator of
tests/test_validated_route.py (via tests/test_validated_soundness._check_claims).
"""

from __future__ import annotations

import math

import pytest
from bearcert.model.formation import Formation
from bearcert.model.validated import route, units
from bearcert.spec import parse_spec

from .test_validated_soundness import _check_claims


def chain(lam: float, ids: tuple[int, int, int] = (1, 2, 3)):
    """Leader + a chain of two followers (the paper's gains and first two edges), every length
    multiplied by ``lam`` (one float product per number, so lam and 4 lam give exact images)."""
    a, b, c = ids

    def f(v) -> str:
        return "[" + ", ".join(repr(float(x) * lam) for x in v) + "]"

    return parse_spec(
        f"""name = "chain"
[motion]
rotation = {{ axis = [0, 0, 1], rate = 0.4 }}
translation = {{ kind = "constant", value = {f([3, -2, 1])} }}
[[agent]]
id = {a}
desired = {f([0, 0, 0])}
[[agent]]
id = {b}
neighbors = [{a}]
kp = 3.0
kd = 10.0
desired = {f([0, 1, 0])}
position = {f([3.1, -0.9, 1.0])}
velocity = {f([0.1, 0.1, 0.05])}
[[agent]]
id = {c}
neighbors = [{b}]
kp = 3.0
kd = 10.0
desired = {f([0.8660254037844386, 0.5, 0])}
position = {f([3.9, -1.6, 1.1])}
"""
    )


def _envelopes(res) -> dict:
    return {e.edge: e for f in res.followers.values() for e in f.envelopes}


@pytest.fixture(scope="module")
def km():
    spec = chain(1e3)
    return spec, route.run(Formation(spec))


def test_units_are_exact_powers_of_two() -> None:
    spec = chain(1e3)
    model, k = units.normalized(Formation(spec))
    assert k == 10  # every desired edge is 1e3 (the median), the nearest power of two 2^10
    L = 2.0**k
    for a, b in zip(spec.agents, model.spec.agents, strict=True):
        assert b.desired == tuple(x / L for x in a.desired)
        if a.position is not None:
            assert tuple(x * L for x in b.position) == a.position  # exact: no rounding
    assert units.unit_of(model) == 0
    assert units.normalized(model)[1] == 0


def test_kilometre_formation_certified_and_true(km) -> None:
    spec, res = km
    assert res.ok, res.summary
    # the lengths are in the user's unit: checked against the independent simulator (over 60 s:
    # the envelopes, the distances and the times to 1% of edge (2, 1); the paper-example tests
    # check times over longer horizons)
    _check_claims(spec, res, 60.0)


def test_power_of_two_images_are_proven_identically(km) -> None:
    _, res1 = km
    res4 = route.run(Formation(chain(4e3)))
    assert res4.ok
    e1, e4 = _envelopes(res1), _envelopes(res4)
    assert e1.keys() == e4.keys()
    for edge in e1:
        assert e4[edge].rate == e1[edge].rate
        assert e4[edge].time_to == e1[edge].time_to
        assert e4[edge].constant == 4 * e1[edge].constant
        assert e4[edge].x0 == 4 * e1[edge].x0
    assert res4.min_distance == 4 * res1.min_distance
    assert res4.sight_radius == 4 * res1.sight_radius


def test_millimetre_and_kilometre_agree(km) -> None:
    """1e-3 and 1e3 differ by 1e6, not a power of two: the normalised problems differ by the
    factor 1e6 / 2^20 = 0.954, so the proofs agree closely, not exactly."""
    _, big = km
    small = route.run(Formation(chain(1e-3)))
    assert small.ok, small.summary
    eb, es = _envelopes(big), _envelopes(small)
    for edge in eb:
        assert es[edge].rate == eb[edge].rate  # rates do not depend on lengths at all
        for frac, T in eb[edge].time_to.items():
            assert math.isclose(es[edge].time_to[frac], T, rel_tol=0.05)
        assert math.isclose(es[edge].constant * 1e6, eb[edge].constant, rel_tol=0.05)
    assert math.isclose(small.min_distance * 1e6, big.min_distance, rel_tol=0.02)


def test_relabelled_agents_are_proven_alike(km) -> None:
    _, res = km
    ids = (30, 10, 20)  # the leader is 30, the chain 10 -> 30, 20 -> 10
    rel = route.run(Formation(chain(1e3, ids)))
    assert rel.ok
    name = dict(zip((1, 2, 3), ids, strict=True))
    e, er = _envelopes(res), _envelopes(rel)
    for (i, j), env in e.items():
        other = er[(name[i], name[j])]
        assert (other.rate, other.constant, other.time_to) == (env.rate, env.constant, env.time_to)
    assert rel.min_distance == res.min_distance


SHORT_EDGE = """name = "short-edge"
[motion]
rotation = { axis = [0, 0, 1], rate = 0.4 }
[[agent]]
id = 1
desired = [0.0, 0.0, 0.0]
[[agent]]
id = 2
neighbors = [1]
kp = 3.0
kd = 10.0
desired = [0.001, 0.0, 0.0]
position = [0.0012, 0.0003, -0.0002]
velocity = [0.0, 0.0, 0.0]
[[agent]]
id = 3
neighbors = [2]
kp = 3.0
kd = 10.0
desired = [0.0, 1.0, 0.0]
position = [0.2, 1.1, 0.2]
velocity = [0.0, 0.0, 0.0]
[[agent]]
id = 4
neighbors = [3]
kp = 3.0
kd = 10.0
desired = [0.5, 0.8, 1.0]
position = [0.3, 0.7, 1.2]
velocity = [0.1, 0.0, 0.0]
"""


def test_mixed_length_scales_use_the_median_edge_and_certify() -> None:
    """The red team of the unit change: an edge of 1e-3 beside edges of ~1.  With the unit of the
    shortest edge (2^-10) the route ran out of work; in the unit of the median edge (2^0) it
    certifies, and its claims hold against the independent simulator."""
    spec = parse_spec(SHORT_EDGE)
    assert units.unit_of(Formation(spec)) == 0  # sorted lengths 1e-3, 1.0, 1.12: median 1.0
    res = route.run(Formation(spec))
    assert res.ok, res.summary
    _check_claims(spec, res, 200.0)


def test_simulator_tolerance_follows_the_length_unit() -> None:
    """The simulator's absolute tolerance is in the formation's unit, so a formation and its
    2^-30 image give the same edge errors up to the factor 2^-30 (with a fixed atol of 1e-10 the
    image, whose states are ~1e-9, was integrated to about one digit; the red team saw a simulated
    collision at 1e-11 and measured rates cut by 400x at 1e-5)."""
    import numpy as np
    from bearcert.model.simulate import simulate

    big, small = chain(1.0), chain(2.0**-30)
    a = simulate(big, 20.0, samples=201)
    b = simulate(small, 20.0, samples=201)
    assert b.atol == a.atol * 2.0**-30
    ea, eb = a.edge_errors, b.edge_errors * 2.0**30
    assert np.allclose(eb, ea, rtol=1e-6, atol=1e-9 * float(ea.max())), float(np.abs(eb - ea).max())
