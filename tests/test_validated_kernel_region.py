"""Unit tests of the validated route's certificate, per-follower and route bounds (issue #22 item
3): square-root bounds, the exact positive-definiteness test, the local certificate and cap checks
(lyapunov.py), output gains and coupling constants (region.py) with the entry test, edge bound and
distance bound they feed on real certificates (compose.py), exponential-polynomial bounds and
envelopes (region.py), the beta bound of a box and the route's entry records (route.py).

As in test_validated_kernel.py every bound is checked against an exact computation made here
(tests/exact.py) on a case where the guarded term matters; tests/mutation/ checks that weakening
the bound makes one of these tests fail.  The witnesses are explicit: a rational state or
perturbation that violates the claim a weakened check would accept.  The compositional scalar
bounds on hand-built data are in test_validated_kernel_compose.py.
"""

from __future__ import annotations

import itertools
import math
from fractions import Fraction as Fr
from typing import Any

import mpmath
import numpy as np
import pytest
from bearcert.model.validated import compose as cp
from bearcert.model.validated import lyapunov as ly
from bearcert.model.validated import region as rg
from bearcert.model.validated import route
from bearcert.model.validated.region import ExpPoly, Formation

from .exact import arb_bounds, arb_of, fr, inv, mm, prec, quad, rayleigh, sqrt_lo, tr
from .helpers import two_agent_spec

W = Fr(2, 5)
EZ = (0, 0, 1)


# ============================================================ square roots, PD test
@pytest.mark.parametrize("x", [2, 3, 5, 7, 10, Fr(1, 3), Fr(2, 7), 10**20 + 1, Fr(1, 10**30)])
def test_sqrt_bounds_bracket_the_root(x) -> None:
    x = Fr(x)
    up, down = ly.sqrt_up(x), ly.sqrt_down(x)
    assert down * down <= x <= up * up
    assert up - down <= Fr(2, 2**64)


def test_positive_definite_check_is_strict() -> None:
    pd = ly.is_positive_definite
    assert pd([[Fr(2), Fr(1)], [Fr(1), Fr(2)]])
    assert not pd([[Fr(1), Fr(1)], [Fr(1), Fr(1)]])  # singular PSD: a zero pivot
    assert not pd([[Fr(1), Fr(0)], [Fr(0), Fr(0)]])
    assert not pd([[Fr(1), Fr(2)], [Fr(2), Fr(1)]])


# ============================================================ local certificate and cap
@pytest.fixture(scope="module")
def cert_sdp():
    return ly.certify_local(3, 10, [(0, -1, 0)], 1, W, EZ, lam_frac=0.5)


def _B() -> list[list[Fr]]:
    B, exact = ly.build_B(3, 10, [(0, -1, 0)], W, EZ)
    assert exact
    return B


def _exact_rate(B) -> Fr:
    """-max Re eig(B) at 50 digits (mpmath), rounded down to a rational."""
    with mpmath.workdps(50):
        ev = mpmath.eig(
            mpmath.matrix([[mpmath.mpf(x.numerator) / x.denominator for x in r] for r in B])
        )[0]
        return Fr(mpmath.nstr(-max(mpmath.re(e) for e in ev), 40))


def _N(B, P, lam) -> list[list[Fr]]:
    """-(B^T P + P B + 2 lam P), exact."""
    BtP, PB = mm(tr(B), P), mm(P, B)
    return [[-(BtP[i][j] + PB[i][j] + 2 * lam * P[i][j]) for j in range(6)] for i in range(6)]


def test_local_certificate_cannot_claim_a_rate_above_the_exact_rate() -> None:
    """P from a certificate at 0.9 x the exact rate: the check at 1.05 x the exact rate must
    fail, since B^T P + P B + 2 lam P < 0 with P > 0 implies Re eig(B) < -lam."""
    B = _B()
    rate = _exact_rate(B)
    c = ly.certify_local(3, 10, [(0, -1, 0)], 1, W, EZ, lam_frac=0.9, method="lyapunov")
    assert ly.verify_local(B, c.P, c.lambda_, c.q0)
    assert c.lambda_ < rate
    assert not ly.verify_local(B, c.P, rate * Fr(105, 100), Fr(1, 10**12))


def test_local_certificate_checks_the_margin_q0(cert_sdp) -> None:
    B, P = _B(), [list(r) for r in cert_sdp.P]
    N = _N(B, P, cert_sdp.lambda_)
    q0 = 1 + sum(abs(x) for r in N for x in r)  # > lambda_max(N): N - q0 I < 0
    assert not ly.verify_local(B, P, cert_sdp.lambda_, q0)


def test_local_certificate_requires_P_positive_definite() -> None:
    """B = I (unstable) and P = -I satisfy -(B^T P + P B + 2 P) - I = 3 I > 0: only P > 0
    rejects them."""
    eye = [[Fr(int(i == j)) for j in range(6)] for i in range(6)]
    minus = [[-x for x in r] for r in eye]
    assert not ly.verify_local(eye, minus, Fr(1), Fr(1))


def _cap_witness(cert) -> tuple[Fr, list[Fr]]:
    """rho_w^2 and a rational v such that X = t a b^T (a = P_u^T v, b = E v, ||X|| = rho_w)
    makes v^T (N - P_u X E - E^T X^T P_u^T) v = 0: the cap LMI fails for ||X|| <= rho_w."""
    from scipy.optimize import minimize

    B, P = _B(), [list(r) for r in cert.P]
    N = _N(B, P, cert.lambda_)
    Nf, Pf = ly.mfloat(N), ly.mfloat(P)

    def ratio(v):
        return (v @ Nf @ v) / (2 * np.linalg.norm(Pf[:, 3:].T @ v) * np.linalg.norm(v[:3]))

    rng = np.random.default_rng(4)
    best = min(
        (
            minimize(
                ratio,
                rng.normal(size=6),
                method="Nelder-Mead",
                options=dict(maxiter=4000, xatol=1e-12, fatol=1e-14),
            )
            for _ in range(6)
        ),
        key=lambda r: r.fun,
    )
    v = [fr(x) for x in best.x]
    a2 = sum(sum(P[i][3 + k] * v[i] for i in range(6)) ** 2 for k in range(3))
    b2 = sum(x * x for x in v[:3])
    vNv = quad(N, v)
    return vNv**2 / (4 * a2 * b2), v


def test_cap_check_rejects_a_cap_with_an_exact_violation(cert_sdp) -> None:
    B, P = _B(), [list(r) for r in cert_sdp.P]
    rho_w2, _ = _cap_witness(cert_sdp)
    assert cert_sdp.cap_rho2 < rho_w2  # the certificate stays below the witness
    assert rho_w2 < 2 * cert_sdp.cap_rho2  # ... and is nearly tight (the bound matters)
    for k in range(-4, 5):  # no eps may accept the violated cap
        eps = cert_sdp.cap_eps * Fr(10) ** k
        assert not ly.verify_cap(B, P, cert_sdp.lambda_, eps, rho_w2), k


def test_cap_split_keeps_the_sum_of_sines_within_rho(cert_sdp) -> None:
    s = cert_sdp.kp * sum(cert_sdp.sin_caps)
    assert all(c > 0 for c in cert_sdp.sin_caps)
    assert s * s <= cert_sdp.cap_rho2


# ============================================================ per-follower constants, entry test
def _one(d=(0, -1, 0)) -> Formation:
    des = {0: (0, 0, 0), 1: tuple(-Fr(x) for x in d)}
    return Formation.from_positions(des, {1: (0,)}, 3, 10, 1, W, EZ, followers=(1,))


def _prepared(form: Formation) -> tuple[Formation, dict, dict]:
    certs = rg.certify_formation(form, {i: 0.5 for i in form.followers}, method="lyapunov")
    return form, certs, cp.prepare(form, certs)


@pytest.fixture(scope="module")
def one():
    return _prepared(_one())


def _gain_lower(P, block: slice) -> Fr:
    """Exact lower bound of sup |z_block|^2 / z^T P z = lambda_max((P^{-1})_block)."""
    Pi = inv([list(r) for r in P])
    Y = [r[block] for r in Pi[block]]
    _, V = np.linalg.eigh(ly.mfloat(Y))
    return rayleigh(Y, V[:, -1])


def test_output_gains_bound_the_exact_sup(one) -> None:
    """|y| <= gy ||z||_P and |z| <= gz ||z||_P: gy^2 >= lambda_max((P^{-1})_yy), gz^2 >=
    lambda_max(P^{-1}); also for a P whose y-block of P^{-1} is the large one."""
    _form, certs, loc = one
    skew = [
        [Fr(1, 100) if i == j and i < 3 else Fr(int(i == j)) for j in range(6)] for i in range(6)
    ]
    skew[0][3] = skew[3][0] = Fr(1, 200)
    for P in (certs[1].P, skew):
        assert rg.output_gain(P, "y") ** 2 >= _gain_lower(P, slice(0, 3))
        assert rg.output_gain(P, "z") ** 2 >= _gain_lower(P, slice(0, 6))
    assert loc[1].gy ** 2 >= _gain_lower(certs[1].P, slice(0, 3))
    assert loc[1].gz ** 2 >= _gain_lower(certs[1].P, slice(0, 6))


def _cap_distance(form: Formation, certs: dict, e) -> Fr:
    """s |d| sin_cap, |d| rational here."""
    i, j = e
    dd = sum(x * x for x in form.d[e])
    k = form.parents[i].index(j)
    r = math.isqrt(dd.numerator)
    assert Fr(r * r, 1) == dd  # |d| = 1 in these cases
    return form.s * r * certs[i].sin_caps[k]


def test_entry_rejects_a_ball_that_leaves_the_cap_at_t0(one) -> None:
    """beta with beta * g_true = 1.25 x (s |d| sin_cap): some state of the ball has
    |y_j - y_i| beyond the cap distance already at t0, so the entry test must fail."""
    form, certs, loc = one
    cap = _cap_distance(form, certs, (1, 0))
    g2 = _gain_lower(certs[1].P, slice(0, 3))
    b = Fr(5, 4) * cap / sqrt_lo(g2)  # b^2 g2 >= (1.25 cap)^2
    assert isinstance(cp.try_enter(1, 0, Fr(0), b, form, loc, {}), str)
    inside = cp.try_enter(1, 0, Fr(0), cap / (2 * sqrt_lo(g2) + 1), form, loc, {})
    assert not isinstance(inside, str)  # non-vacuity: a ball well inside


@pytest.fixture(scope="module")
def chain():
    des = {0: (0, 0, 0), 1: (0, 1, 0), 2: (1, 1, 0)}
    form = Formation.from_positions(des, {1: (0,), 2: (1,)}, 3, 10, 1, W, EZ, followers=(1, 2))
    return _prepared(form)


B_CHAIN = {1: Fr(1, 1000), 2: Fr(1, 3000)}
T_CHAIN = Fr(60)  # the child enters later, once the parent's envelope has decayed


def _chain_entered(chain) -> tuple[dict, dict]:
    """The two entry records and beta's exact bounds at the child's entry time: b_2 and the
    parent's envelope c_1* = C_1 e^{-r_1 t} (arb, rounded down)."""
    form, _certs, loc = chain
    e1 = cp.try_enter(1, 0, Fr(0), B_CHAIN[1], form, loc, {})
    assert not isinstance(e1, str), e1
    e2 = cp.try_enter(2, 0, T_CHAIN, B_CHAIN[2], form, loc, {1: e1})
    assert not isinstance(e2, str), e2
    with prec(200):
        c1 = arb_bounds(arb_of(e1.C) * (-arb_of(e1.r * T_CHAIN)).exp())[0]
    return {1: e1, 2: e2}, {1: c1, 2: B_CHAIN[2]}


def test_cap_bound_includes_both_ends(chain) -> None:
    """S_21 >= sup |y_1 - y_2| over the two balls at t_2 = b1 g1 + b2 g2 (the worst states of
    the two balls point in opposite directions), g_i^2 = lambda_max((P_i^{-1})_yy) (exact), and
    the distance bound is s|d| - S (s|d| = 1 here)."""
    _form, certs, loc = chain
    E, b = _chain_entered(chain)
    lo = sum(b[i] * sqrt_lo(_gain_lower(certs[i].P, slice(0, 3))) for i in (1, 2))
    assert E[2].S[1] >= lo
    assert cp.min_distance(E[2], loc)[1] <= 1 - lo


def test_edge_envelope_at_t0_bounds_the_worst_initial_states(chain) -> None:
    """f_21(0) >= sup ||z_1 - z_2|| over the two balls at t_2 = b1 g1 + b2 g2, g_i^2 =
    lambda_max(P_i^{-1}); f(0) is the sum of the tau^0 coefficients (exact)."""
    _form, certs, loc = chain
    E, b = _chain_entered(chain)
    f = cp.edge_post(E[2], 1, loc, E)
    f0 = sum(c for (n, _mu), c in f.terms.items() if n == 0)
    lo = sum(b[i] * sqrt_lo(_gain_lower(certs[i].P, slice(0, 6))) for i in (1, 2))
    assert f0 >= lo


def test_coupling_constant_bounds_an_exact_witness(chain) -> None:
    """L_21 >= ||[0; kp pi y_1 + kd u_1]||_{P_2} / ||z_1||_{P_1} for pi = pi(e_z), at the
    z_1 maximising the ratio (generalised eigenvector, then exact)."""
    _form, certs, loc = chain
    c2, P1 = certs[2], [list(r) for r in certs[1].P]
    P2 = [list(r) for r in c2.P]
    pi = [Fr(1), Fr(1), Fr(0)]  # diagonal of pi(e_z)
    M = [[Fr(0)] * 6 for _ in range(3)] + [
        [c2.kp * pi[a] * int(a == b) for b in range(3)] + [c2.kd * int(a == b) for b in range(3)]
        for a in range(3)
    ]
    A = mm(tr(M), mm(P2, M))
    import scipy.linalg as sla

    _, V = sla.eigh(ly.mfloat(A), ly.mfloat(P1))
    z = [fr(x) for x in V[:, -1]]
    assert loc[2].L[1] ** 2 >= quad(A, z) / quad(P1, z)
    assert rg.coupling_constant(c2, certs[1]) == loc[2].L[1]


# ============================================================ exponential polynomials
def test_sup_upper_is_above_the_closed_form_sup() -> None:
    assert ExpPoly.exp(Fr(1, 3), 1).sup_upper(0) >= Fr(1, 3)
    f = ExpPoly({(0, Fr(1)): Fr(2), (0, Fr(3)): Fr(-1)})  # sup (4/3) sqrt(2/3) at ln(3/2)/2
    S = f.sup_upper(0)
    assert Fr(32, 27) <= S * S and Fr(11, 10) >= S
    g = ExpPoly({(1, Fr(1, 2)): Fr(3)})  # 3 tau e^{-tau/2}: sup 6/e at tau = 2
    with prec(200):
        _, hi = arb_bounds(6 / arb_of(Fr(1)).exp())
    assert g.sup_upper(0) >= hi


def test_first_time_below_is_not_early() -> None:
    f = ExpPoly.exp(1, 1)
    T = f.first_time_below(Fr(1, 100), 0, Fr(1, 100))
    with prec(200):
        lo, hi = arb_bounds(arb_of(Fr(100)).log())
    assert hi <= T <= lo + Fr(3, 100)


def test_single_exponential_dominates_a_polynomial_factor() -> None:
    f = ExpPoly({(1, Fr(1)): Fr(1)})  # tau e^{-tau}
    C, r = rg.single_exponential(f)
    assert 0 < r < 1
    with prec(200):  # sup tau e^{-(1 - r) tau} = 1/((1 - r) e)
        _, hi = arb_bounds(1 / (arb_of(1 - r) * arb_of(Fr(1)).exp()))
    assert hi <= C


@pytest.mark.parametrize("pieces", [[2.0, 1.5, 1.0], [0.1, 0.1, 0.1]])
def test_combine_envelope_covers_pieces_and_post_bound(pieces) -> None:
    """C e^{-r t} >= piece bound on [t_k, t_{k+1}] (worst at t_{k+1}) and >= f(t - t0) after
    t0 = 3 for f = e^{-tau/2}/2; certified 1% time not before the exact one."""
    e = (1, 0)
    f = ExpPoly.exp(Fr(1, 2), Fr(1, 2))
    env = rg.combine([0, 1, 2, 3], [[x] for x in pieces], [e], {e: f}, 3, {e: Fr(2)})[e]
    C, r = env.C, env.r
    assert r == Fr(1, 2)
    with prec(200):
        for k, pb in enumerate(pieces):
            lo, _ = arb_bounds(arb_of(C) * (-arb_of(r) * (k + 1)).exp())
            assert lo >= fr(pb), k
        lo, _ = arb_bounds(arb_of(C) * (-arb_of(r) * 3).exp())
        assert lo >= Fr(1, 2)  # f(0) = 1/2, same rate after
        _, hi = arb_bounds(3 + 2 * arb_of(Fr(25)).log())  # f(tau) <= 2/100 iff tau >= 2 ln 25
    assert env.T[Fr(1, 100)] >= hi


# ============================================================ route: region entry
def test_beta_box_bounds_the_exact_sup_over_the_box() -> None:
    """sup_{z in box} z^T P z is attained at a vertex (convexity): 64 exact evaluations."""
    rows = [[3, 0, 0, 0, 0, 0], [-2, 2, 0, 0, 0, 0], [1, -1, 2, 0, 0, 0]]
    rows += [[-1, 1, -1, 1, 0, 0], [0, 2, 0, -1, 1, 0], [1, 0, -1, 0, -2, 1]]
    L = [[Fr(x) for x in r] for r in rows]  # P = L L^T > 0 with entries of both signs
    P = mm(L, tr(L))
    D = [[Fr(k + 1) if i == j else Fr(0) for j in range(6)] for i, k in enumerate(range(6))]
    lo = np.array([-0.3, 0.1, -0.2, -0.05, 0.2, -0.4])
    hi = np.array([0.1, 0.2, 0.3, 0.05, 0.7, -0.1])
    for M in (P, D):
        best = max(quad(M, [fr(x) for x in v]) for v in itertools.product(*zip(lo, hi)))
        assert route._beta_box(M, lo, hi) ** 2 >= best


def test_entry_records_are_measured_where_they_are_claimed(monkeypatch) -> None:
    """Every entry record the route makes (first and second proofs) is claimed at the piece end
    whose enclosure box gave its b: t = t_k of the enclosure, and b^2 >= the exact sup of z^T P z
    over the box at node k (a vertex: convexity), so w and the envelope start where beta was
    measured.  The every-pair bound's tail after the enclosure, sup_{t >= t_end} |y_1(t)|, must be
    at least g_y min(peak, C e^{-r t_end}) with g_y^2 = lambda_max((P^{-1})_yy) exact: a state of
    that beta-ball has that |y|."""
    from bearcert.model.formation import Formation as Model
    from bearcert.spec import parse_spec

    recs: list[Any] = []
    encs: list[Any] = []
    locs: list[dict] = []
    tails: list[Any] = []
    real_enclose, real_try, real_prepare = route.enclose, cp.try_enter, cp.prepare

    real_pairs = route.pairs.min_pair_distance

    def min_pair_distance(desired, lo, hi, after, *a, **k):
        tails.append(list(after))
        return real_pairs(desired, lo, hi, after, *a, **k)

    def prepare(*a, **k):
        locs.append(real_prepare(*a, **k))
        return locs[-1]

    def enclose(*a, **k):
        enc = real_enclose(*a, **k)
        encs.append(enc)
        return enc

    def try_enter(*a, **k):
        res = real_try(*a, **k)
        if not isinstance(res, str):
            recs.append(res)
        return res

    monkeypatch.setattr(route, "enclose", enclose)
    monkeypatch.setattr(cp, "try_enter", try_enter)
    monkeypatch.setattr(cp, "prepare", prepare)
    monkeypatch.setattr(route.pairs, "min_pair_distance", min_pair_distance)
    spec = parse_spec(two_agent_spec(position="[0.1, 1.1, 0]", velocity="[0, 0, 0]"))
    res = route.run(Model(spec), budget=60)
    assert res.ok, res.summary
    enc = encs[-1]
    assert len(res.pieces_bound[(2, 1)]) >= 5  # enough pieces before entry for the check to bite
    assert recs and all(e.k >= 5 for e in recs)
    for e in recs:  # the successful attempt is the last one prepared
        assert e.t == fr(enc.t[e.k]), (e.k, e.t)
        P = [list(r) for r in locs[-1][e.follower].cert.P]
        vert = itertools.product(*zip(enc.node_lo[e.k], enc.node_hi[e.k]))
        assert e.b**2 >= max(quad(P, [fr(x) for x in v]) for v in vert), e.k
    first = recs[0]  # follower 1's first proof: the one the tails use
    P1 = [list(r) for r in locs[-1][1].cert.P]
    with prec(200):
        tail = arb_bounds(arb_of(first.C) * (-arb_of(first.r * fr(enc.t[-1]))).exp())[0]
    need = sqrt_lo(_gain_lower(P1, slice(0, 3))) * min(first.peak, tail)
    assert tails[-1][1] >= need
    assert fr(res.min_distance) <= 1 - need  # s |d_21| = 1: the worst state of the ball
