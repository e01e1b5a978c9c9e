"""The compositional validated route (issue #24, compose.py): the scalar comparison bounds against
exact solutions, the rate rule along deep chains, and the held-out shapes CERTIFIED with their
envelopes, distances and times checked against the independent inertial-frame simulator of
tests/test_validated_route.py (DOP853, rtol 1e-11; shares no code with bearcert)."""

from __future__ import annotations

import math
from fractions import Fraction as Fr

import bearcert
import numpy as np
import pytest
from bearcert.model.validated import compose as cp
from bearcert.model.validated.lyapunov import certify_local
from bearcert.model.validated.region import Formation
from bearcert.status import Verdict
from scipy.integrate import solve_ivp

from . import validated_shapes as shapes
from .test_validated_route import _exact_local_rate, reference

# (lambda, r, b, K): b >= B, b < B with the maximiser inside, b = 0, K = 0 (r = lambda)
CASES = [
    (Fr(3, 10), Fr(27, 100), Fr(2), Fr(1, 50)),
    (Fr(3, 10), Fr(27, 100), Fr(1, 10), Fr(1, 2)),
    (Fr(1, 7), Fr(1, 9), Fr(0), Fr(3)),
    (Fr(2, 5), Fr(2, 5), Fr(5, 4), Fr(0)),
]


def _w(lam: float, r: float, b: float, K: float, tau: np.ndarray) -> np.ndarray:
    """The comparison bound in closed form, written here (float)."""
    if K == 0:
        return b * np.exp(-lam * tau)
    return b * np.exp(-lam * tau) + K * (np.exp(-r * tau) - np.exp(-lam * tau)) / (lam - r)


@pytest.mark.parametrize("lam, r, b, K", CASES)
def test_post_bound_is_the_solution_of_the_comparison_ode(lam, r, b, K) -> None:
    """Equality case of the comparison lemma: v' = -lam v + K e^{-r tau}, v(0) = b is solved by
    w (compose.post_bound), checked against a numerical solution of the ODE."""
    lf, rf, bf, Kf = map(float, (lam, r, b, K))
    tau = np.linspace(0, 200, 2001)
    sol = solve_ivp(
        lambda t, v: [-lf * v[0] + Kf * math.exp(-rf * t)], (0, 200), [bf], t_eval=tau,
        method="DOP853", rtol=1e-12, atol=1e-15,
    )  # fmt: skip
    w = cp.post_bound(lam, r, b, K)
    got = np.array([w.value_float(t) for t in tau])
    assert np.allclose(got, sol.y[0], rtol=1e-8, atol=1e-12 * max(bf, Kf, 1e-300))


@pytest.mark.parametrize("lam, r, b, K", CASES)
def test_envelope_constant_and_peak_are_sharp_upper_bounds(lam, r, b, K) -> None:
    lf, rf, bf, Kf = map(float, (lam, r, b, K))
    C = cp.envelope_constant(lam, r, b, K)
    assert (b if K == 0 else max(b, K / (lam - r))) == C  # the closed form, exact
    tau = np.linspace(0, 400, 400001)
    w = _w(lf, rf, bf, Kf, tau)
    shifted = np.exp(rf * tau) * w
    assert np.all(shifted <= float(C) * (1 + 1e-12))
    assert shifted.max() >= float(C) * (1 - 1e-3)  # attained at tau = 0 or approached at infinity
    peak = cp.peak_upper(lam, r, b, K)
    assert w.max() <= float(peak) * (1 + 1e-12)
    assert float(peak) <= w.max() * (1 + 1e-6) + 1e-300  # and tight (dense grid step 1e-3)


def test_peak_is_far_below_the_envelope_constant_when_the_input_dominates() -> None:
    """The cap test uses the peak of w, not C: bounded by K/lam instead of K/(lam - r)."""
    lam, r, K = Fr(3, 10), Fr(297, 1000), Fr(1)
    peak = cp.peak_upper(lam, r, Fr(0), K)
    assert peak <= K / lam
    assert cp.envelope_constant(lam, r, Fr(0), K) == K / (lam - r)  # 100 x larger
    assert 50 * peak < K / (lam - r)


def test_invalid_arguments_are_rejected() -> None:
    with pytest.raises(ValueError):
        cp.envelope_constant(Fr(1, 2), Fr(1, 2), Fr(1), Fr(1))  # r = lambda with input
    with pytest.raises(ValueError):
        cp.post_rate(Fr(1, 2), [Fr(1, 3)], Fr(0))


def test_rate_rule_does_not_compound_along_a_chain_of_depth_50() -> None:
    lam, eps = Fr(1, 5), Fr(1, 10)
    rates = [cp.post_rate(lam, [])]
    for _ in range(49):
        rates.append(cp.post_rate(lam, [rates[-1]], eps))
    assert rates[0] == lam
    assert all(x == lam * (1 - eps) for x in rates[1:])  # not lam (1 - eps)^k
    # a slower parent passes its rate on with no loss; a faster one is capped at lam (1 - eps)
    assert cp.post_rate(lam, [Fr(1, 10), Fr(3, 10)], eps) == Fr(1, 10)
    assert cp.post_rate(lam, [Fr(3, 10)], eps) == lam * (1 - eps)


def _line_chain(depth: int):
    """Followers 1..depth on the x axis, k senses k - 1 (leader 0), one shared certificate."""
    des = {k: (k, 0, 0) for k in range(depth + 1)}
    parents = {k: (k - 1,) for k in range(1, depth + 1)}
    form = Formation.from_positions(des, parents, 3, 10, 1, Fr(2, 5), (0, 0, 1))
    cert = certify_local(3, 10, [(-1, 0, 0)], 1, Fr(2, 5), (0, 0, 1), lam_frac=0.9)
    return form, {k: cert for k in form.followers}, cert


def test_kernel_along_a_chain_of_depth_50_keeps_the_rate() -> None:
    """Every follower of a 50-deep chain enters (synthetic data: beta_k(t) <= e^{-0.95 a t}, a the
    exact local rate) with r = lambda (1 - eps) = 0.81 a, and the entry times grow linearly in
    the depth (the constants geometrically), never the rate."""
    form, certs, cert = _line_chain(50)
    loc = cp.prepare(form, certs)
    a = cert.exact_rate_float
    entered: dict = {}
    t = Fr(0)
    for k in form.followers:
        while True:
            b = Fr(math.exp(-0.95 * a * float(t))) * Fr(1001, 1000)
            e = cp.try_enter(k, 0, t, b, form, loc, entered)
            if not isinstance(e, str):
                entered[k] = e
                break
            t += 1
            assert t < 20000, (k, e)
    lam = cert.lambda_
    assert entered[1].r == lam and all(entered[k].r == lam * Fr(9, 10) for k in range(2, 51))
    assert float(entered[50].r) >= 0.8 * a
    steps = [float(entered[k + 1].t - entered[k].t) for k in range(2, 50)]
    assert max(steps) <= 2 * min(steps) + 2  # linear growth of the entry times


# ---------------------------------------------------------------------------------- held out


@pytest.fixture(scope="module")
def big_budget():
    """The route's budget is counted in work units (enclosure pieces, #22/#23), so machine load
    cannot change a verdict here; nothing to raise (kept as a fixture for the tests' signatures)."""
    yield


def _check_shape(name: str) -> None:
    spec = bearcert.parse_spec(shapes.SHAPES[name]())
    cert = bearcert.certify(spec, tf=30.0)
    assert cert.verdict is Verdict.CERTIFIED, (cert.verdict, cert.reasons, cert.validated.summary)
    v = cert.validated
    T = max(e.time_to["0.001"] for f in v.followers.values() for e in f.envelopes)
    t, ref, dist = reference(spec, 1.2 * T, n=6001)
    p0 = {a.id: np.array(a.desired) for a in spec.agents}
    exact, slowest = {}, {}  # exact local rate; slowest exact rate of the follower and upstream
    for a in spec.agents:  # topological order in these fixtures
        if not a.neighbors:
            continue
        exact[a.id] = _exact_local_rate(
            float(a.kp), float(a.kd), [p0[j] - p0[a.id] for j in a.neighbors],
            spec.motion.rate, spec.motion.axis,
        )  # fmt: skip
        slowest[a.id] = min([exact[a.id]] + [slowest[j] for j in a.neighbors if j in slowest])
    # E_i computed here from the reference's initial errors (ancestors included)
    level = shapes.reference_levels(spec, ref)
    for fid, f in v.followers.items():
        # the rate does not compound along the DAG: >= 0.8 x the slowest exact rate upstream
        assert f.rate >= 0.8 * slowest[fid], (fid, f.rate, exact[fid], slowest[fid])
        for e in f.envelopes:
            err = ref[e.edge]
            assert np.all(err <= v.envelope(e.edge, t) * (1 + 1e-9) + 1e-12), e.edge
            assert np.all(err <= e.constant * np.exp(-e.rate * t) * (1 + 1e-9) + 1e-12), e.edge
            for frac, Tc in e.time_to.items():  # relative to E_i (certificate/times.py)
                assert Tc is not None
                assert np.all(err[t >= Tc] <= float(frac) * level[fid] * (1 + 1e-9)), (e.edge, frac)
    assert min(float(d.min()) for d in dist.values()) >= v.min_distance > 0


@pytest.mark.usefixtures("big_budget")
def test_hexagon_leader_first_follower_is_certified_and_sound() -> None:
    _check_shape("hexagon-lff")


@pytest.mark.slow
@pytest.mark.usefixtures("big_budget")
def test_hexagon_sensing_leader_and_previous_is_certified_and_sound() -> None:
    _check_shape("hexagon-previous")


@pytest.mark.slow
@pytest.mark.usefixtures("big_budget")
def test_random_dag_of_8_followers_is_certified_and_sound() -> None:
    _check_shape("random-dag-8")


def _two_followers():
    """Follower 1 senses the leader, follower 2 senses follower 1 (a 2-chain on the x axis)."""
    form, certs, _cert = _line_chain(2)
    return form, cp.prepare(form, certs)


def test_entry_test_counts_the_parent_sup_and_the_parent_decay() -> None:
    form, loc = _two_followers()
    l1, l2 = loc[1], loc[2]
    # parent at rest far inside (b = 0.9 of what its own cap allows), child exactly at rest
    b1 = Fr(9, 10) * l1.margin[0] / l1.gy
    e1 = cp.try_enter(1, 0, Fr(0), b1, form, loc, {})
    assert not isinstance(e1, str) and e1.peak == b1  # leader-only follower: peak = b, r = lambda
    # the child's caps see the parent (its sup and its input): at t = 0 they are not invariant
    e2 = cp.try_enter(2, 0, Fr(0), Fr(0), form, loc, {1: e1})
    assert isinstance(e2, str) and "(2, 1)" in e2
    # later, the parent's envelope has decayed: c_1 = C_1 e^{-r_1 t} (rounded up, never below)
    t = Fr(60)
    e2 = cp.try_enter(2, 0, t, Fr(0), form, loc, {1: e1})
    c_true = float(e1.C) * math.exp(-float(e1.r) * 60)
    assert not isinstance(e2, str)
    assert c_true <= float(e2.c[1]) <= c_true * (1 + 1e-9)
    assert e2.S[1] >= l1.gy * min(e1.peak, e2.c[1])  # the parent's term is in the cap bound
    assert l2.L[1] * e2.c[1] <= e2.K and e2.r < e2.lam
    # a parent that entered after the child's time is a programming error, not a proof
    with pytest.raises(ValueError):
        cp.try_enter(2, 0, Fr(-1), Fr(0), form, loc, {1: e1})


def test_child_bound_holds_on_the_scalar_comparison_system() -> None:
    """The worst case of the comparison, D+ beta_2 = -lambda beta_2 + L beta_1(t), beta_1 its own
    envelope: the solution stays below w_2 (compose.post_bound) and below peak_2."""
    form, loc = _two_followers()
    e1 = cp.try_enter(1, 0, Fr(0), Fr(1, 10**4), form, loc, {})
    e2 = cp.try_enter(2, 0, Fr(0), Fr(1, 10**5), form, loc, {1: e1})
    assert not isinstance(e2, str)
    lam, L = float(e2.lam), float(loc[2].L[1])
    C1, r1 = float(e1.C), float(e1.r)
    tau = np.linspace(0, 300, 3001)
    sol = solve_ivp(
        lambda t, v: [-lam * v[0] + L * C1 * math.exp(-r1 * t)], (0, 300), [float(e2.b)],
        t_eval=tau, method="DOP853", rtol=1e-11, atol=1e-16,
    )  # fmt: skip
    w = np.array([e2.w().value_float(t) for t in tau])
    assert np.all(sol.y[0] <= w * (1 + 1e-8) + 1e-15)
    assert sol.y[0].max() <= float(e2.peak) * (1 + 1e-9)
    assert np.all(sol.y[0] <= float(e2.C) * np.exp(-float(e2.r) * tau) * (1 + 1e-9))
