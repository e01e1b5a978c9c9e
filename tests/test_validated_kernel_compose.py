"""Unit tests of the compositional certificate (compose.py), the every-pair distance bound
(pairs.py) and the route's safe rounding and reference levels (issue #24 item 6, #22 item 3).

As in test_validated_kernel.py, each bound is checked against an exact computation made here
(Fractions, arb balls or mpmath at 50 digits) on a case where the guarded term matters, so that
weakening the bound makes a test fail (tests/mutation/ applies such weakenings).  The entry test
is exercised on hand-built per-follower data (compose.Local with chosen gains, coupling
constants and margins), so that every term of S_ij and K is a known rational.  The comparison
solution is written here from its ODE, v' = -lam v + K e^{-r tau}, v(0) = b:
    v(tau) = b e^{-lam tau} + K (e^{-r tau} - e^{-lam tau}) / (lam - r)      (r < lam),
and its supremum is found by mpmath root finding on v', not from compose's closed form in x.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction as Fr
from types import SimpleNamespace

import mpmath
import numpy as np
import pytest
from bearcert.model.validated import compose as cp
from bearcert.model.validated import pairs, route
from bearcert.model.validated.region import LEADER, Formation

from .exact import arb_bounds, arb_of, fr, prec, sqrt_lo

EPS = Fr(
    1, 10
)  # the documented rate loss of a follower with follower parents (docs/validated.md 4)


# ============================================================ exact references
def _mp(x: Fr) -> mpmath.mpf:
    return mpmath.mpf(x.numerator) / x.denominator


def _exp_lower(x: Fr) -> Fr:
    with prec(200):
        return arb_bounds(arb_of(x).exp())[0]


def _exp_upper(x: Fr) -> Fr:
    with prec(200):
        return arb_bounds(arb_of(x).exp())[1]


def _sup_v(lam: Fr, r: Fr, b: Fr, K: Fr) -> tuple[Fr, Fr]:
    """(lower, upper) rationals around sup_{tau >= 0} v(tau), v the comparison solution (module
    docstring): v(0) = b if v'(0) <= 0 (then v decreases: one sign change of v' at most), else
    the root of v' (mpmath, 50 digits), bracketed by a float grid."""
    with mpmath.workdps(50):
        L, R, B0, K0 = _mp(lam), _mp(r), _mp(b), _mp(K)

        def v(t):
            return B0 * mpmath.exp(-L * t) + K0 * (mpmath.exp(-R * t) - mpmath.exp(-L * t)) / (
                L - R
            )

        def dv(t):
            return -L * B0 * mpmath.exp(-L * t) + K0 * (
                L * mpmath.exp(-L * t) - R * mpmath.exp(-R * t)
            ) / (L - R)

        if dv(0) <= 0:
            return b, b
        hi = mpmath.mpf(1)
        while dv(hi) > 0:
            hi *= 2
        t = mpmath.findroot(dv, (mpmath.mpf(0), hi), solver="anderson")
        val = Fr(mpmath.nstr(v(t), 45))
    tol = Fr(1, 10**40) * (1 + val)
    return val - tol, val + tol


# ============================================================ the scalar bounds
def test_post_rate_is_below_lambda_and_every_parent_rate() -> None:
    lam = Fr(3, 10)
    assert cp.post_rate(lam, []) == lam  # leader only: K = 0, v = b e^{-lam tau}
    assert cp.post_rate(lam, [Fr(1)]) == lam * (1 - EPS)  # faster parent: r < lam strictly
    assert cp.post_rate(lam, [Fr(1), Fr(1, 10)]) == Fr(1, 10)
    # why r < lam matters: a parent decaying at lam itself drives v = (b + K tau) e^{-lam tau},
    # not bounded by any A e^{-lam tau}, but by envelope_constant(lam, r, b, K) e^{-r tau}: the sup
    # of (b + K tau) e^{-(lam - r) tau} is at tau* = 1/(lam - r) - b/K (exact reference)
    r = cp.post_rate(lam, [lam])
    b, K = Fr(1, 10), Fr(1, 2)
    A = cp.envelope_constant(lam, r, b, K)
    ts = 1 / (lam - r) - b / K
    assert (b + K * ts) * _exp_upper(-(lam - r) * ts) <= A


@pytest.mark.parametrize(
    ("lam", "r", "b", "K"),
    [(Fr(3, 10), Fr(27, 100), Fr(2), Fr(1, 50)), (Fr(3, 10), Fr(27, 100), Fr(1, 10), Fr(1, 2))],
)
def test_envelope_constant_is_the_sup_of_the_scaled_comparison_solution(lam, r, b, K) -> None:
    """e^{r tau} v(tau) = b x + (1 - x) K/(lam - r), x = e^{-(lam - r) tau}: its sup is b at
    tau = 0 or approached as tau -> oo; both are lower bounds of any valid constant."""
    A = cp.envelope_constant(lam, r, b, K)
    assert b <= A  # tau = 0
    T = Fr(2000)
    x_up = _exp_upper(-(lam - r) * T)
    B = K / (lam - r)
    assert b * _exp_lower(-(lam - r) * T) + (1 - x_up) * B <= A  # at tau = T, exact lower bound
    assert max(b, B) >= A  # and it is the sup (the two cases: b > B, then b < B)


CASES = [
    (Fr(3, 10), Fr(27, 100), Fr(1, 10), Fr(1, 2)),  # interior maximiser, x* < 1
    (Fr(1, 7), Fr(1, 9), Fr(0), Fr(3)),  # b = 0
    (Fr(2, 5), Fr(9, 25), Fr(1, 1000), Fr(7, 3)),  # p = 9, sharp peak
    (Fr(3, 10), Fr(27, 100), Fr(2), Fr(1, 50)),  # b >= B: the peak is b
    (Fr(3, 10), Fr(1, 10), Fr(1, 2), Fr(1, 5)),  # b < B but x* >= 1: the peak is b
]


@pytest.mark.parametrize(("lam", "r", "b", "K"), CASES)
def test_peak_upper_is_above_and_close_to_the_sup_of_the_comparison_solution(lam, r, b, K) -> None:
    lo, hi = _sup_v(lam, r, b, K)
    peak = cp.peak_upper(lam, r, b, K)
    assert peak >= hi  # above the exact sup (mpmath, 50 digits)
    assert peak <= hi * (1 + Fr(1, 10**12)) + Fr(1, 10**14)  # ... and the closed form is the sup
    assert lo > 0 or b == 0


@pytest.mark.parametrize(("lam", "r", "b", "K"), CASES[:3] + [(Fr(2, 5), Fr(2, 5), Fr(5, 4), 0)])
def test_post_bound_solves_the_comparison_ode_exactly(lam, r, b, K) -> None:
    """w = sum c e^{-mu tau} with w(0) = sum c = b and w' + lam w = sum c (lam - mu) e^{-mu tau}
    = K e^{-r tau}, term by term in exact rationals."""
    w = cp.post_bound(lam, r, b, K)
    assert all(n == 0 for (n, _mu) in w.terms)
    assert sum(w.terms.values(), Fr(0)) == b
    rhs = {mu: c * (lam - mu) for (_n, mu), c in w.terms.items() if c * (lam - mu) != 0}
    assert rhs == ({r: Fr(K)} if K else {})


# ============================================================ the entry test (hand-built data)
FORM = Formation(
    (1, 2, 3),
    {1: (LEADER,), 2: (1,), 3: (LEADER, 2)},
    {},
    {},
    {},
    Fr(1),
    Fr(0),
    (Fr(0), Fr(0), Fr(1)),
)
BIG = Fr(10**6)


def _local(lam: Fr, gy: Fr, gz: Fr, L: dict, parents: tuple) -> cp.Local:
    cert = SimpleNamespace(lambda_=lam)  # try_enter reads only the certificate's lambda
    return cp.Local(cert, gy, gz, L, {j: BIG for j in parents}, {j: BIG for j in parents})  # type: ignore[arg-type]


L21 = Fr(1000003, 1000033)  # no short decimal: K = L c is not on the rounding grid
L32 = Fr(2000003, 999983)
LOC = {
    1: _local(Fr(3, 10), Fr(2), Fr(3), {}, (LEADER,)),
    2: _local(Fr(1, 4), Fr(5, 4), Fr(7, 4), {1: L21}, (1,)),
    3: _local(Fr(2, 5), Fr(3, 2), Fr(2), {2: L32}, (LEADER, 2)),
}
B1, T2, B2, T3, B3 = Fr(1, 10), Fr(5), Fr(1, 1000), Fr(80), Fr(1, 10**9)


def _with_margin(loc: dict, i: int, j: int, m: Fr) -> dict:
    out = dict(loc)
    out[i] = dataclasses.replace(loc[i], margin={**loc[i].margin, j: m})
    return out


def _enter_chain(loc: dict = LOC) -> dict:
    e1 = cp.try_enter(1, 0, Fr(0), B1, FORM, loc, {})
    assert not isinstance(e1, str), e1
    e2 = cp.try_enter(2, 3, T2, B2, FORM, loc, {1: e1})
    assert not isinstance(e2, str), e2
    e3 = cp.try_enter(3, 7, T3, B3, FORM, loc, {1: e1, 2: e2})
    assert not isinstance(e3, str), e3
    return {1: e1, 2: e2, 3: e3}


def test_entry_is_strict_at_the_cap_margin() -> None:
    """Leader-only follower: K = 0, sup beta = b, S = gy b.  S = margin exactly is not invariant
    (the first-exit argument needs S < margin); the next rational above is."""
    S = LOC[1].gy * B1
    assert isinstance(cp.try_enter(1, 0, Fr(0), B1, FORM, _with_margin(LOC, 1, 0, S), {}), str)
    assert isinstance(
        cp.try_enter(1, 0, Fr(0), B1, FORM, _with_margin(LOC, 1, 0, S * 2 / 3), {}), str
    )
    e = cp.try_enter(1, 0, Fr(0), B1, FORM, _with_margin(LOC, 1, 0, S + Fr(1, 10**40)), {})
    assert not isinstance(e, str) and e.S[0] == S and e.peak == B1 and e.r == Fr(3, 10)


def _c_lower(e: cp.Entered, t: Fr) -> Fr:
    """Exact lower bound of the parent's proven envelope C e^{-r t} at the child's entry time."""
    return e.C * _exp_lower(-e.r * t)


def test_parent_envelope_decays_at_its_proven_rate_and_the_child_is_shifted() -> None:
    """c_j >= C_j e^{-r_j t} (r_j < lam_j: the parent's rate, not its lambda); beta_i(t) <= b <=
    C_i e^{-r_i t} at the entry time; K >= sum_j L_ij c_j."""
    E = _enter_chain()
    e1, e2, e3 = E[1], E[2], E[3]
    assert e2.r == min(e1.r, Fr(1, 4) * (1 - EPS)) < e2.lam  # the decay rate matters below
    assert e2.c[1] >= _c_lower(e1, T2) and e3.c[2] >= _c_lower(e2, T3)
    assert e3.c[2] > e2.C * _exp_upper(-e2.lam * T3)  # non-vacuity: lam_2 would be too fast
    for e, t, b in ((e2, T2, B2), (e3, T3, B3)):
        assert e.C * _exp_lower(-e.r * t) >= b  # the envelope holds at t_i itself
    assert L21 * e2.c[1] <= e2.K and L32 * e3.c[2] <= e3.K  # exact, no rounding down
    assert L21 * _c_lower(e1, T2) <= e2.K


def test_child_peak_and_envelope_bound_the_exact_comparison_solution() -> None:
    """With the parent's true input K* = L c_j* (c_j* = C_j e^{-r_j t} from the parent's record),
    the child's peak is >= sup v and C e^{-r t} >= e^{r tau} v at tau -> oo (the K/(lam - r) end)."""
    E = _enter_chain()
    e1, e2 = E[1], E[2]
    Kstar = L21 * _c_lower(e1, T2)
    _lo, hi = _sup_v(e2.lam, e2.r, B2, Kstar)
    assert e2.peak >= hi and hi > 10 * B2  # the input dominates: the peak is far above b
    assert e2.C * _exp_lower(-e2.r * T2) >= Kstar / (e2.lam - e2.r)


def test_entry_counts_the_parent_term_of_the_cap_bound() -> None:
    """S_21 = gy_2 sup beta_2 + gy_1 min(peak_1, c_1): a margin between gy_2 sup beta_2 and S_21
    must be rejected."""
    E = _enter_chain()
    e1, e2 = E[1], E[2]
    Kstar = L21 * _c_lower(e1, T2)
    own = LOC[2].gy * _sup_v(e2.lam, e2.r, B2, Kstar)[1]
    parent = LOC[1].gy * min(e1.peak, _c_lower(e1, T2))
    assert e2.S[1] >= own + parent
    bad = _with_margin(LOC, 2, 1, own + parent / 2)
    assert isinstance(cp.try_enter(2, 3, T2, B2, FORM, bad, {1: e1}), str)


def test_edge_post_and_min_distance_count_both_ends() -> None:
    """f_ij(0) >= gz_i b_i + gz_j c_j (both ends of the edge, exact sum of the coefficients at
    tau = 0); |q_ij| >= s|d_ij| - S_ij with S_ij >= gy_i b_i + gy_j c_j."""
    E = _enter_chain()
    e1, e2, e3 = E[1], E[2], E[3]
    f = cp.edge_post(e3, 2, LOC, E)
    assert sum(c for (n, _mu), c in f.terms.items() if n == 0) >= LOC[3].gz * B3 + LOC[
        2
    ].gz * _c_lower(e2, T3)
    f0 = cp.edge_post(e3, LEADER, LOC, E)
    assert sum(f0.terms.values(), Fr(0)) >= LOC[3].gz * B3
    md = cp.min_distance(e2, LOC)
    assert md[1] <= LOC[2].dist[1] - LOC[2].gy * B2 - LOC[1].gy * min(e1.peak, _c_lower(e1, T2))


# ============================================================ prepare (real certificates)
def test_prepare_rounds_distances_and_margins_down() -> None:
    """|d| = sqrt(2) (irrational): s|d| and s|d| sin_cap must be rounded down, exactly."""
    from bearcert.model.validated import region as rg

    des = {0: (0, 0, 0), 1: (1, 1, 0)}
    form = Formation.from_positions(
        des, {1: (0,)}, 3, 10, Fr(3, 2), Fr(2, 5), (0, 0, 1), followers=(1,)
    )
    certs = rg.certify_formation(form, {1: 0.5}, method="lyapunov")
    loc = cp.prepare(form, certs)
    s2, sin2 = Fr(9, 4) * 2, certs[1].sin_caps[0] ** 2
    assert loc[1].dist[0] ** 2 <= s2 and loc[1].margin[0] ** 2 <= s2 * sin2
    assert loc[1].dist[0] >= sqrt_lo(s2) - Fr(1, 10**15)  # non-vacuity: tight


# ============================================================ pairs.py
DESIRED = [
    (Fr(0), Fr(0), Fr(0)),
    (Fr(1), Fr(0), Fr(0)),
    (Fr(0), Fr(6, 5), Fr(0)),
    (Fr(3), Fr(3), Fr(0)),
]
AFTER = [Fr(0), Fr(1, 100), Fr(3, 10), Fr(1, 3)]


def _worst_case_ok(desired, after, bound: Fr) -> bool:
    """bound <= s||b_a - b_b|| - A_a - A_b for every pair (exact): |y_a| <= A_a, |y_b| <= A_b
    pointing at each other realise that distance, so a larger bound is false."""
    for a in range(len(desired)):
        for b in range(a + 1, len(desired)):
            d2 = sum((desired[a][k] - desired[b][k]) ** 2 for k in range(3))
            x = bound + after[a] + after[b]
            if x > 0 and x * x > d2:
                return False
    return True


def test_pair_bound_is_below_every_worst_case_distance() -> None:
    """No enclosure pieces: only the tails A_a.  The closest worst case is the pair (0, 2),
    1.2 - 0.3 = 0.9 < 1 - 0.01; it lies beyond half the k-d tree radius d_nn + 2 max A = 1.6667."""
    empty = np.zeros((0, 6 * (len(DESIRED) - 1)))
    pb = pairs.min_pair_distance(DESIRED, empty, empty, AFTER)
    assert _worst_case_ok(DESIRED, AFTER, pb.distance)
    assert pb.distance >= Fr(9, 10) - Fr(1, 10**12) and pb.pair == (0, 2)  # non-vacuity


def test_pair_bound_rounds_the_desired_distance_down() -> None:
    desired = [(Fr(0), Fr(0), Fr(0)), (Fr(1), Fr(1), Fr(0))]  # |b_1 - b_0| = sqrt(2)
    after = [Fr(0), Fr(1, 10)]
    empty = np.zeros((0, 6))
    pb = pairs.min_pair_distance(desired, empty, empty, after)
    assert _worst_case_ok(desired, after, pb.distance)


def test_position_error_bounds_are_rounded_up() -> None:
    lo = np.array([[0.1, -0.2, 0.3, 5.0, 5.0, 5.0, -0.7, 0.0, 1 / 3, 0.0, 0.0, 0.0]])
    hi = np.array([[0.1, 0.2, 0.31, 5.0, 5.0, 5.0, -0.1, 0.0, 0.5, 0.0, 0.0, 0.0]])
    err = pairs.position_error_bounds(lo, hi)
    assert 0 <= err[0, 0] <= 1e-150  # the leader (y = 0, outward-rounded square root)
    for a, sl in ((1, slice(0, 3)), (2, slice(6, 9))):
        m = [max(abs(fr(x)), abs(fr(y))) for x, y in zip(lo[0, sl], hi[0, sl])]
        assert fr(err[0, a]) ** 2 >= sum(x * x for x in m), a


# ============================================================ route: safe rounding
@pytest.mark.parametrize("x", [Fr(1, 3), Fr(2, 3), Fr(-1, 7), Fr(10**20 + 1, 3)])
def test_route_rounds_exported_numbers_in_the_safe_direction(x) -> None:
    lo, hi = route._down(x), route._up(x)
    assert fr(lo) < x < fr(hi)
    assert math.nextafter(lo, math.inf) == hi  # the two nearest floats


# ============================================================ route: certified times' level
CHAIN3 = """name = "chain3"
[motion]
rotation = { axis = [0, 0, 1], rate = 0.4 }

[[agent]]
id = 1
desired = [0, 0, 0]
position = [0, 0, 0]

[[agent]]
id = 2
neighbors = [1]
kp = 3.0
kd = 10.0
desired = [0, 1, 0]
position = [0.01, 1, 0]

[[agent]]
id = 3
neighbors = [2]
kp = 3.0
kd = 10.0
desired = [1, 1, 0]
position = [1.0099, 1, 0]
"""


def test_certified_times_are_relative_to_the_ancestors_level(monkeypatch) -> None:
    """Velocities on the desired motion, so x~_ij(0) = |e_j(0) - e_i(0)| with e_i(0) = p_i(0) -
    p_1(0) - (p^0_i - p^0_1) (exact, from the spec's doubles).  Agent 3 starts 100 times closer
    to agent 2 than agent 2 to the leader: its times must be relative to E_3 = max(x~_21(0),
    x~_32(0)) (certificate/times.py), which is what every envelope's level is passed as."""
    from bearcert.model.formation import Formation as Model
    from bearcert.model.validated import region as rg
    from bearcert.spec import parse_spec

    levels: list[dict] = []
    real_combine = rg.combine

    def combine(t_pieces, piece_bounds, edges, post, t0, x0_norms, *a, **k):
        levels.append(dict(x0_norms))
        return real_combine(t_pieces, piece_bounds, edges, post, t0, x0_norms, *a, **k)

    monkeypatch.setattr(rg, "combine", combine)
    res = route.run(Model(parse_spec(CHAIN3)), budget=200)
    assert res.ok, res.summary
    e2 = fr(0.01)
    e3 = fr(1.0099) - 1
    x21, x32 = abs(e2), abs(e3 - e2)
    E3 = max(x21, x32)
    assert x32 < E3 / 50  # the level matters
    (env,) = res.followers[3].envelopes
    assert fr(env.level) <= E3 <= fr(env.level) * (1 + Fr(1, 10**12))
    assert fr(env.x0) <= x32 <= fr(env.x0) * (1 + Fr(1, 10**9))
    got = [lv[(2, 1)] for lv in levels if (2, 1) in lv]  # region numbering: agent 3 -> 2
    assert got and all(g <= E3 <= g * (1 + Fr(1, 10**12)) for g in got)
