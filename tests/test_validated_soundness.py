"""Issue #22 items 1, 2, 4 (and #29.2): the validated route certifies what its verdict says.

* every pair of agents, not only sensing edges (pairs.py): two followers that both sense the
  leader and swap sides, two followers with the same desired point;
* exact data: a formation translated by 999,990 at scale 1e-3;
* certified times relative to E_i (certificate/times.py), true for an edge that starts at 0;
* lambda rounded relative to the rate; a deterministic work budget; enclosure bugs propagate.

Every claim is checked against the independent inertial-frame simulator of
tests/test_validated_route.py (paper Section 3, control law [eq:ui]; DOP853, rtol 1e-11), which
shares no code with bearcert; pair distances are the simulator's over EVERY pair of agents.
Reference values are closed forms computed here, or the simulator's.
"""

from __future__ import annotations

from fractions import Fraction

import bearcert
import numpy as np
import pytest
from bearcert import examples
from bearcert.certificate.times import fraction_time, reference_levels, simulated_times
from bearcert.model.formation import Formation
from bearcert.model.validated import pairs, route
from bearcert.status import Status, Verdict

from .test_validated_route import reference

GAINS = "kp = 3.0\nkd = 10.0\n"


def _agent(aid, neighbors, desired, position=None, velocity=None) -> str:
    out = f"[[agent]]\nid = {aid}\ndesired = {desired}\n"
    if neighbors:
        out += f"neighbors = {neighbors}\n" + GAINS
    if position is not None:
        out += f"position = {position}\n"
    if velocity is not None:
        out += f"velocity = {velocity}\n"
    return out


def _spec(name: str, agents: list[str], motion: str = "") -> bearcert.Spec:
    head = f'name = "{name}"\n[motion]\nrotation = {{ axis = [0, 0, 1], rate = 0.4 }}\n{motion}\n'
    return bearcert.parse_spec(head + "\n".join(agents))


def mirror(x: str) -> bearcert.Spec:
    """Followers 2 and 3 both sense the leader at desired [0, +-1, 0] and start on the other
    side, point-symmetric about the rotation axis: p_3(t) = -p_2(t) in x, y for all t, so
    ||p_2 - p_3|| = 2 dist(p_2, z axis), which the sensing edges do not see."""
    return _spec(
        "mirror",
        [
            _agent(1, None, [0, 0, 0]),
            _agent(2, [1], [0, 1, 0], f"[{x}, -1, 1]", [0, 0, 0]),
            _agent(3, [1], [0, -1, 0], f"[-{x}, 1, 1]", [0, 0, 0]),
        ],
    )


def _run(spec: bearcert.Spec) -> route.RouteResult:
    return route.run(Formation(spec))


ATOL = 1e-12  # the reference's own resolution (solve_ivp atol 1e-13), whatever the scale


def _check_claims(spec: bearcert.Spec, res: route.RouteResult, tf: float) -> None:
    """Every envelope, every certified time and the pair distance against the reference."""
    t, err, dist = reference(spec, tf, n=8001, pairs=True)
    sim_min = min(float(d.min()) for key, d in dist.items() if len(key) == 2)
    assert res.min_distance <= sim_min, (res.min_distance, sim_min)
    sight = [float(d.min()) for key, d in dist.items() if len(key) == 3]
    if sight:  # line of sight: no third agent closer to a sensing segment than certified
        assert res.sight_radius is not None and res.sight_radius <= min(sight)
    levels = {}
    for fol in res.followers.values():
        for e in fol.envelopes:
            x = err[e.edge]
            assert np.all(x <= e.constant * np.exp(-e.rate * t) * (1 + 1e-9) + ATOL), e.edge
            assert e.x0 <= x[0] * (1 + 1e-9) + ATOL
            levels[e.edge] = e.level
            for frac, T in e.time_to.items():
                assert T is not None
                assert np.all(x[t >= T] <= float(frac) * e.level * (1 + 1e-9) + ATOL), (
                    e.edge,
                    frac,
                )
    # E_i from the simulator's own initial errors (the definition of times.py)
    x0 = {e: float(v[0]) for e, v in err.items()}
    nbrs = {a.id: tuple(a.neighbors) for a in spec.agents}
    E = reference_levels(x0, nbrs)
    for (i, _j), lev in levels.items():
        assert lev <= E[i] * (1 + 1e-9) and lev >= E[i] * (1 - 1e-6), (i, lev, E[i])


# ----------------------------------------------------------------------------- pairs.py
def _boxes(ylo: list, yhi: list) -> tuple[np.ndarray, np.ndarray]:
    """One piece: follower k's y box [ylo[k], yhi[k]], u = 0."""
    lo = np.concatenate([np.r_[np.asarray(a, float), np.zeros(3)] for a in ylo])[None, :]
    hi = np.concatenate([np.r_[np.asarray(b, float), np.zeros(3)] for b in yhi])[None, :]
    return lo, hi


def test_pair_bound_closed_form() -> None:
    """Leader at 0, followers at (1,0,0) (y in [-0.1, 0.1]^3) and (0,1,0) (y = 0), after t_end
    |y| <= 1/10 for both.  By hand: pair (0,1) on the piece ||(1,0,0) + y|| >= 0.9 (mignitude),
    afterwards 1 - 1/10 = 0.9; pair (0,2) >= 0.9 afterwards; pair (1,2) >= min(0.9 sqrt 2,
    sqrt 2 - 0.2) = 1.2142...: the minimum is 0.9, attained by (0, 1)."""
    desired = [(Fraction(0),) * 3, (Fraction(1), Fraction(0), Fraction(0)),
               (Fraction(0), Fraction(1), Fraction(0))]  # fmt: skip
    lo, hi = _boxes([[-0.1] * 3, [0, 0, 0]], [[0.1] * 3, [0, 0, 0]])
    after = [Fraction(0), Fraction(1, 10), Fraction(1, 10)]
    pb = pairs.min_pair_distance(desired, lo, hi, after)
    assert pb.pair in {(0, 1), (0, 2)}
    assert 0.9 - 1e-12 <= float(pb.distance) <= 0.9
    assert pb.distance <= Fraction(9, 10)
    # an independent, larger lower bound of a pair is taken
    pb2 = pairs.min_pair_distance(desired, lo, hi, after, {(0, 1): Fraction(95, 100),
                                                           (0, 2): Fraction(95, 100)})  # fmt: skip
    assert float(pb2.distance) == pytest.approx(min(0.95, 2**0.5 - 0.2), abs=1e-12)


def test_pair_screen_is_not_quadratic_and_agrees_with_brute_force() -> None:
    n = 20
    desired = [
        (Fraction(a), Fraction(b), Fraction((a * b) % 3, 7)) for a in range(n) for b in range(n)
    ]
    after = [Fraction(k % 7, 1000) for k in range(len(desired))]
    lo = hi = np.zeros((0, 6 * (len(desired) - 1)))
    pb = pairs.min_pair_distance(desired, lo, hi, after)
    P = np.array([[float(x) for x in p] for p in desired])
    e = np.array([float(x) for x in after])
    D = np.linalg.norm(P[:, None] - P[None, :], axis=-1) - e[:, None] - e[None, :]
    D[np.diag_indices(len(P))] = np.inf
    assert float(pb.distance) == pytest.approx(float(D.min()), abs=1e-12)
    assert float(pb.distance) <= D.min() + 1e-15
    assert pb.checked < 10 * len(desired) < len(desired) * (len(desired) - 1) // 2


def test_same_desired_point_is_refused() -> None:
    assert pairs.coincident_desired([(0, 0, 0), (0, 1, 0), (0, 1, 0)]) == (1, 2)
    spec = _spec(
        "same-point",
        [_agent(1, None, [0, 0, 0]), _agent(2, [1], [0, 1, 0], "[-1, 2, 1]", [0, 1, 0]),
         _agent(3, [1], [0, 1, 0], "[1, 1, 0]", [0, 0, 0])],
    )  # fmt: skip
    assert not _run(spec).ok and "same desired point" in _run(spec).summary
    cert = bearcert.certify(spec, tf=5.0)
    assert cert.verdict is Verdict.NOT_CERTIFIED
    bad = [h for h in cert.hypotheses if h.status is Status.FAILS]
    assert bad and "agents 2 and 3" in bad[0].detail


# ----------------------------------------------------------------------------- every pair
def test_mirror_near_collision_is_not_certified() -> None:
    spec = mirror("1.5414459")
    t, _err, dist = reference(spec, 40.0, n=40001, pairs=True)
    assert float(dist[(2, 3)].min()) < 1e-3  # agents 2 and 3 nearly meet ...
    assert min(float(dist[e].min()) for e in ((1, 2), (1, 3))) > 0.5  # ... the edges stay long
    res = _run(spec)
    assert not res.ok and "agents 2 and 3" in res.summary


def test_mirror_certified_pair_distance_holds() -> None:
    spec = mirror("1.6")
    res = _run(spec)
    assert res.ok, res.summary
    assert res.closest_pair == (2, 3) and res.min_distance > 0
    assert res.sight_radius is not None and res.sight_radius > 0  # certified, checked below
    _check_claims(spec, res, 200.0)


# ----------------------------------------------------------------------------- exact data
FAR = """
[motion]
rotation = { axis = [0, 0, 1], rate = 0.4 }
scale = { kind = "constant", value = 0.001 }
translation = { kind = "constant", value = [999990, 999990, 999990] }
"""


def test_far_translated_formation_claims_hold() -> None:
    """The paper pyramid at scale 1e-3, translated by 999,990: the certificate is for the spec's
    own (float) positions, formed exactly, and every claim holds against the reference, which
    subtracts the translation exactly before integrating."""
    c = "999990"
    spec = bearcert.parse_spec(
        'name = "far"\n' + FAR + "\n".join([
            _agent(1, None, [0, 0, 0], f"[{c}, {c}, {c}]", [0, 0, 0]),
            _agent(2, [1], [0, 1, 0], "[999989.999, 999990.002, 999990.001]", [0, 0.001, 0]),
            _agent(3, [2], [0.8660254037844386, 0.5, 0], "[999989.998, 999989.999, 999989.999]",
                   [0.001, 0, 0]),
            _agent(4, [3], [0.5, 0.8660254037844386, 1], "[999989.9995, 999989.9995, 999990.001]",
                   [0.001, 0, -0.001]),
        ])
    )  # fmt: skip
    res = _run(spec)
    # since the route proves the spec in a power-of-two length unit (units.py) this certifies like
    # the untranslated pyramid at scale 1e-3 (t_entry 182 s, min distance 6.34e-4); a NOT certified
    # would be allowed for soundness, but it would leave the claims below unchecked
    assert res.ok, res.summary
    _check_claims(spec, res, 600.0)
    assert res.min_distance < 1e-3  # the scale: not the translated coordinates


def test_paper_pyramid_keeps_its_validated_numbers() -> None:
    """Before #22 (and #24): rates 0.1238 / 0.1176 / 0.03649 1/s, min distance 0.634; the
    compositional route (#24) may only improve the rates, never beyond the exact local rates of
    the paper's Section 5 (b_2 = b_3 = 0.154775, b_4 = 0.0456114: claim section5.rate_order), and
    keeps the distance (now over every pair), within the safe-direction rounding."""
    res = _run(examples.load("paper-pyramid"))
    assert res.ok
    rates = {f: min(e.rate for e in fr.envelopes) for f, fr in res.followers.items()}
    for f, before, exact in ((2, 0.1238, 0.154775), (3, 0.1176, 0.154775), (4, 0.03649, 0.0456114)):
        assert before * (1 - 5e-4) <= rates[f] < exact, (f, rates[f])
        assert rates[f] >= 0.8 * exact, (f, rates[f])
    assert 0.634 <= res.min_distance <= 0.6345
    assert res.sight_radius is not None and res.sight_radius > 0


# ----------------------------------------------------------------------------- times
def test_zero_initial_error_edges_get_true_times() -> None:
    """Agents 3 and 4 start on their desired states, agent 2 with a velocity error: x~_43(0) = 0
    but x~_43 rises through agent 3 and decays; its certified times are relative to
    E_4 = ||x~_21(0)||, and true."""
    p = examples.load("paper-pyramid")
    spec = _spec(
        "zero-edges",
        [_agent(1, None, [0, 0, 0]), _agent(2, [1], [0, 1, 0], None, [0.4, 0.5, 0]),
         _agent(3, [2], list(p.agent(3).desired)), _agent(4, [3], list(p.agent(4).desired))],
    )  # fmt: skip
    res = _run(spec)
    assert res.ok, res.summary
    (e43,) = res.followers[4].envelopes
    assert e43.x0 == 0.0 and not e43.on_desired
    assert e43.level == pytest.approx(0.5, rel=1e-12)  # ||x~_21(0)|| = |v_2 - v_2*| = 0.5
    _check_claims(spec, res, 800.0)


def test_simulated_times_relative_to_ancestors() -> None:
    """#29.2: an edge starting at 1e-17 gets a time relative to E_i, not 3e10 % of its own
    initial error; E_i = 0 is 'starts on the desired motion', time 0."""

    class Run:
        t = np.linspace(0.0, 10.0, 1001)
        errors = {(2, 1): np.exp(-t), (3, 2): 1e-17 + 0.5 * t * np.exp(-t), (5, 4): 0.0 * t}

        def edge_error(self, i, j):
            return self.errors[(i, j)]

    class A:
        def __init__(self, aid, nb):
            self.id, self.neighbors = aid, nb

    sim = simulated_times(Run(), [A(2, (1,)), A(3, (2,)), A(5, (4,))])
    t = Run.t
    x = Run.errors[(3, 2)]
    ref = t[np.nonzero(x > 0.01 * 1.0)[0][-1] + 1]  # E_3 = ||x~_21(0)|| = 1
    assert sim[3]["0.01"] == ref
    assert sim[5]["0.01"] == 0.0 and fraction_time(t, x, 0.01, 0.0) == 0.0
    assert reference_levels({(2, 1): 1.0, (3, 2): 0.0, (4, 3): 2.0},
                            {1: (), 2: (1,), 3: (2,), 4: (3,)}) == {2: 1.0, 3: 1.0, 4: 2.0}  # fmt: skip


# ----------------------------------------------------------------------------- lambda, budget
def test_lambda_rounded_relative_to_the_rate() -> None:
    from bearcert.model.validated.lyapunov import certify_local, round_down_significant

    assert round_down_significant(Fraction(1, 3)) == Fraction(333333, 10**6)
    assert round_down_significant(Fraction(4, 3) * Fraction(1, 10**9)) == Fraction(133333, 10**14)
    assert round_down_significant(Fraction(12345678)) == 12345600
    # a slow rotation: exact local rate ~ 1e-6 (below the old 1e-6 grid's reach)
    cert = certify_local(3, 10, [(0, 1, 0)], 1, Fraction(1, 1000), (0, 0, 1))
    assert 0 < cert.lambda_ < cert.exact_rate_float < 1.25e-5
    assert cert.reverify()


def test_work_budget_is_deterministic_and_named() -> None:
    model = Formation(examples.load("paper-pyramid"))
    a = route.run(model, budget=200)
    b = route.run(model, budget=200)
    assert not a.ok and a.summary == b.summary and a.work == b.work == 200
    assert "work budget of 200 pieces reached" in a.summary


def test_enclosure_bugs_propagate_and_work_is_counted() -> None:
    from bearcert.model.validated.enclosure import enclose

    from .test_validated_enclosure import linear_case

    S, Z0 = linear_case()

    def broken(_t, _box):
        raise KeyError("a bug in the predicate")

    with pytest.raises(KeyError):
        enclose(S, Z0, 1.0, stop=broken)
    enc = enclose(S, Z0, 50.0, max_work=5)
    assert enc.status == "failed: work budget reached" and enc.work == 5


def test_not_converged_note_is_relative_to_ancestors() -> None:
    """#29.2: followers shifted by one common offset: edge (3, 2) starts at 1e-17 (float noise)
    and falls to 1e-7; the note once said 'agent 3 at 3.15e+10% of the initial error'."""
    from types import SimpleNamespace

    from bearcert.certificate.simgroup import not_converged as _not_converged

    t = np.linspace(0.0, 120.0, 1201)
    errors = {(2, 1): np.exp(-0.2 * t), (3, 2): 1e-17 + 1e-7 * (1 - np.exp(-t))}
    closed = SimpleNamespace(edges=list(errors), edge_error=lambda i, j: errors[(i, j)])
    assert _not_converged(SimpleNamespace(closed=closed, checks=()), 120.0) == []  # both below 1% of E_i = 1
    errors[(2, 1)] = np.exp(-0.01 * t)  # agent 2 at 30% of E_2 = 1 by t = 120 s
    (note,) = _not_converged(SimpleNamespace(closed=closed, checks=()), 120.0)
    assert "agent 2 at 30.1%" in note and "agent 3" not in note
