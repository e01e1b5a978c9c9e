"""Unit tests of the validated route's trusted kernel (issue #22 item 3): interval arithmetic,
the rotating-frame field, and the enclosure's weight, defect, log-norm and Gronwall bounds.

Each test checks a bound against an exact computation (tests/exact.py: Fractions, arb balls,
closed-form solutions of the real field) on a case where the term the bound needs matters, so
that dropping the term makes the bound FALSE and the test fail.  ``tests/mutation/`` applies such
weakenings to a copy of the package and asserts these tests catch each one.  The region,
certificate and route bounds are in ``test_validated_kernel_region.py``.

The closed-form cases use omega = 0 and every error along d = e_x: then q = s d - y stays
parallel to d, the bearing term h(q) vanishes exactly, and the real nonlinear field reduces to
y' = u, u' = -kd u, i.e. y(t) = y0 + u0 (1 - e^{-kd t})/kd, u(t) = u0 e^{-kd t}.
"""

from __future__ import annotations

import itertools
import math
from fractions import Fraction as Fr

import numpy as np
import pytest
from bearcert.model.validated import enclosure as en
from bearcert.model.validated.interval import Interval, imatmul
from bearcert.model.validated.system import FormationSystem

from .exact import (
    ExactField,
    arb_bounds,
    arb_of,
    fmat,
    fr,
    inv,
    lmax_lower,
    mm,
    prec,
    sym,
    to_float,
)

# ============================================================ interval arithmetic (exact)
# Operands whose exact results are not floats: a result without the outward step excludes them.
PAIRS = [(0.1, 0.2), (0.1, 0.7), (1.0 / 3.0, 0.3), (2.0, 1e-17), (-0.3, 0.6), (1e300, 3e-5)]


def _inside(box: Interval, exact: Fr) -> bool:
    return bool(box.contains_fraction(exact))


@pytest.mark.parametrize(("a", "b"), PAIRS)
def test_add_sub_mul_div_contain_the_exact_result(a: float, b: float) -> None:
    A, B = Interval(a), Interval(b)
    x, y = fr(a), fr(b)
    assert _inside(A + B, x + y) and _inside(A + b, x + y) and _inside(b + A, x + y)
    assert _inside(A - B, x - y) and _inside(A - b, x - y) and _inside(b - A, y - x)
    assert _inside(A * B, x * y) and _inside(A * b, x * y)
    assert _inside(A / B, x / y) and _inside(b / A, y / x)


def test_rounding_cases_are_real() -> None:
    """Non-vacuity: for each pair the float result differs from the exact one somewhere."""
    for a, b in PAIRS:
        x, y = fr(a), fr(b)
        assert any(fr(v) != e for v, e in ((a + b, x + y), (a * b, x * y), (a / b, x / y)))


def test_sqr_and_sqrt_contain_the_exact_result() -> None:
    xs = [2.0, 3.0, 5.0, 0.1, 7.0, 10.0, 1.0 / 3.0, 1e-300, 123.456]
    for x in xs:
        X = Interval(x)
        r = X.sqrt()
        assert fr(r.lo) ** 2 <= fr(x) <= fr(r.hi) ** 2, x
        s = X.sqr()
        assert _inside(s, fr(x) ** 2), x
        sq = Interval(-x, x).sqr()
        assert sq.lo == 0 and fr(sq.hi) >= fr(x) ** 2


def test_sum_covers_cancellation_exactly() -> None:
    v = np.array([1.0, 1e-17, -1.0, 3e-18])
    s = Interval.point(v).sum()
    assert _inside(s, sum(map(fr, v)))
    M = np.array([[0.1, 0.2, 0.3, 1e16, -1e16], [1.0 / 3, 2.0 / 3, -1.0, 1e-20, 0.7]])
    S = Interval.point(M).sum(-1)
    for k in range(2):
        assert _inside(S[k], sum(map(fr, M[k])))


def test_imatmul_contains_the_exact_product() -> None:
    rng = np.random.default_rng(7)
    A = rng.normal(size=(5, 6)) / 3
    B = rng.normal(size=(6, 4)) / 7
    exact = mm(fmat(A), fmat(B))
    C = imatmul(A, B)
    assert np.all(C.contains_fraction(exact))
    # interval operands: exact products of corners must be inside (radius terms)
    Ar, Br = np.abs(A) * 1e-3, np.abs(B) * 1e-3
    CI = imatmul(Interval(A - Ar, A + Ar), Interval(B - Br, B + Br))
    for sa, sb in ((1, 1), (1, -1), (-1, 1)):
        ex = mm(fmat(A + sa * Ar), fmat(B + sb * Br))
        assert np.all(CI.contains_fraction(ex))
    ex = mm(fmat(A + Ar), fmat(B))
    assert np.all(imatmul(Interval(A - Ar, A + Ar), B).contains_fraction(ex))
    assert np.all(imatmul(A, Interval(B - Br, B + Br)).contains_fraction(mm(fmat(A), fmat(B - Br))))


def test_fraction_and_arb_enclosures_contain_the_value() -> None:
    from flint import arb

    vals = [Fr(1, 3), Fr(2, 7), Fr(-1, 10), Fr(10**20 + 1, 3)]
    assert np.all(Interval.from_fraction(vals).contains_fraction(vals))
    # at the working precision of the callers (80-128 bits: _exp_upper, FormationSystem) the end
    # points of a ball have more bits than a double, and float() of them rounds to nearest
    with prec(200):
        one = arb(1)
        balls = [one / 3, arb(2).sqrt(), one.exp(), arb(-7) / 11, arb.pi(), arb(3).log()]
        balls += [(-1) ** k * arb(k).sqrt() / 7 for k in range(2, 12)]
        box = Interval.from_arb(balls)
    for k, ball in enumerate(balls):
        blo, bhi = arb_bounds(ball)
        assert fr(box.lo[k]) <= blo and bhi <= fr(box.hi[k]), k


def test_exp_upper_is_above_exp() -> None:
    for x in [0.1 * k for k in range(-20, 21)] + [1e-8, 3.7, 12.5, -30.25]:
        with prec(200):
            _, hi = arb_bounds(arb_of(fr(x)).exp())
        assert fr(en._exp_upper(x)) >= hi, x


# ============================================================ the field (exact Jacobian)
PAPER1 = dict(parents=[[0]], kp=[3], kd=[Fr(1, 2)], d=[[(0, -1, 0)]], s=1, omega=Fr(2, 5))
PAPER = dict(parents=[[0]], kp=[3], kd=[10], d=[[(0, -1, 0)]], s=1, omega=Fr(2, 5))  # follower 2
CHAIN = dict(
    parents=[[0], [1]],
    kp=[3, 2],
    kd=[Fr(1, 2), 1],
    d=[[(0, -1, 0)], [(1, Fr(1, 2), 0)]],
    s=Fr(3, 2),
    omega=Fr(2, 5),
)


def _system(data) -> FormationSystem:
    return FormationSystem(
        data["parents"], data["kp"], data["kd"], data["d"], data["s"], data["omega"], (0, 0, 1)
    )


def _exact(data) -> ExactField:
    return ExactField(data["parents"], data["kp"], data["kd"], data["d"], data["s"], data["omega"])


def test_field_and_jacobian_enclose_the_exact_values() -> None:
    S, X = _system(CHAIN), _exact(CHAIN)
    rng = np.random.default_rng(3)
    z = rng.normal(size=12) * 0.2
    w = np.full(12, 0.05)
    box = Interval(z - w, z + w)
    J = S.jac_interval(box)
    for signs in ([1] * 12, [-1] * 12, [1, -1] * 6, [0] * 12):
        p = z + np.array(signs) * w
        assert np.all(J.contains_fraction(X.jac(p)))
        assert np.all(S.f_interval(Interval.point(p)).contains_fraction(X.f(p)))
    assert np.all(S.f_interval(box).contains_fraction(X.f(z + w)))


# ============================================================ weight W and ||.||_W
@pytest.fixture(scope="module")
def weighted():
    S = _system(PAPER)
    W = en.lyapunov_weight(S)
    return S, W, en._make_weight(W, 6)


def _rotated_weight(cond: float) -> np.ndarray:
    """W = Q diag(1 .. 1/cond) Q^T, Q a fixed orthogonal matrix (W has entries of both signs)."""
    Q, _ = np.linalg.qr(np.random.default_rng(11).normal(size=(6, 6)))
    return (Q * np.geomspace(1.0, 1.0 / cond, 6)) @ Q.T


@pytest.mark.parametrize("which", ["lyapunov", "ill-conditioned"])
def test_weight_inverse_and_row_norms_enclose_the_exact_inverse(which, weighted) -> None:
    """W^{-1} enclosure and c_i >= ||row_i(W^{-1})||_2 against the exact inverse; the
    ill-conditioned W (cond 1e4) makes the float inverse's error matter."""
    W = weighted[1] if which == "lyapunov" else _rotated_weight(1e4)
    wd = en._make_weight(W, 6)
    Vx = inv(fmat(W))
    assert np.all(wd.Winv.contains_fraction(Vx))
    for i in range(6):
        assert fr(wd.c[i]) ** 2 >= sum(x * x for x in Vx[i])  # |e_i| <= c_i ||e||_W


def test_weighted_norm_upper_bound() -> None:
    """_wnorm_upper(M) >= || |W| M ||_2 (exact) for a W with entries of both signs."""
    W = _rotated_weight(10.0)
    assert np.any(W < 0)
    wd = en._make_weight(W, 6)
    M = np.abs(np.random.default_rng(5).normal(size=(3, 6)))
    got = en._wnorm_upper(wd, M)
    aW = fmat(np.abs(W))
    for k in range(3):
        v = [sum(aW[i][j] * fr(M[k, j]) for j in range(6)) for i in range(6)]
        assert fr(got[k]) ** 2 >= sum(x * x for x in v)


# ============================================================ defect and jump (closed form)
# |d| = 100 and kp = 1/100 keep the interval Taylor remainder of the bearing term (0 exactly,
# but enclosed with dependency overestimation) far below the true defect: D is then within 1%
LINE = dict(parents=[[0]], kp=[Fr(1, 100)], kd=[Fr(1, 2)], d=[[(100, 0, 0)]], s=1, omega=0)


def _line_poly(y0: float, u0: float, kd: float, N: int) -> np.ndarray:
    """Float Taylor coefficients (N+1, 6) of the closed-form line solution (x components)."""
    A = np.zeros((N + 1, 6))
    A[0, 0], A[0, 3] = y0, u0
    for m in range(1, N + 1):
        A[m, 0] = u0 * (-kd) ** (m - 1) / math.factorial(m)
        A[m, 3] = u0 * (-kd) ** m / math.factorial(m)
    return A


def _poly_exact(A: np.ndarray, tau: Fr) -> list[Fr]:
    return [sum(fr(A[m, c]) * tau**m for m in range(A.shape[0])) for c in range(A.shape[1])]


def test_defect_and_jump_bound_the_exact_integrated_defect() -> None:
    """D >= int_0^h ||delta||_2 >= ||int_0^h delta||_2 (exact), delta = P' - F(P) on the line,
    where F(P) = (P_u, -kd P_u) exactly; jump >= ||P(h) - x_next||_2 (exact)."""
    S = _system(LINE)
    N, h, kd = 4, 1.0, 0.5
    A = _line_poly(0.1, 1.0, kd, N)
    xnext = _poly_exact(A, Fr(1))
    xnext = np.array([float(v) for v in xnext])
    xnext[3] += 1e-7
    eng = en._Engine(S, en._make_weight(None, 6), N, 4, 1.0, False, None)
    ev = eng.evaluate(A[None], np.array([0.0]), np.array([h]), xnext[None])
    # exact int_0^h delta: coefficients of P_y' - P_u and P_u' + kd P_u
    a = [fr(A[m, 0]) for m in range(N + 1)] + [Fr(0)]
    b = [fr(A[m, 3]) for m in range(N + 1)] + [Fr(0)]
    kdx = fr(kd)
    dy = [(m + 1) * a[m + 1] - b[m] for m in range(N + 1)]
    du = [(m + 1) * b[m + 1] + kdx * b[m] for m in range(N + 1)]
    Iy = sum(c * fr(h) ** (m + 1) / (m + 1) for m, c in enumerate(dy))
    Iu = sum(c * fr(h) ** (m + 1) / (m + 1) for m, c in enumerate(du))
    assert Iy**2 + Iu**2 > Fr(1, 10**12)  # the defect is large enough to matter
    assert fr(ev["D"][0]) ** 2 >= Iy**2 + Iu**2
    assert fr(ev["D"][0]) ** 2 <= 2 * (Iy**2 + Iu**2)  # tight: the whole defect bound matters
    Ph = _poly_exact(A, fr(h))
    assert fr(ev["jump"][0]) ** 2 >= sum((p - fr(x)) ** 2 for p, x in zip(Ph, xnext))
    assert np.all(ev["endbox"][0].contains_fraction(Ph))
    # every sub-interval hull contains P on its part of [0, h]
    for j in range(4):
        for t in (Fr(j, 4), Fr(2 * j + 1, 8), Fr(j + 1, 4)):
            assert np.all(ev["subs"][0, j].contains_fraction(_poly_exact(A, t)))


# ============================================================ log-norm bound over the tube
def _mu(S, wd, hull: Interval, rho: float) -> float:
    eng = en._Engine(S, wd, 16, 4, 1.0, False, None)
    m, _ = eng._mu_boxes(hull.reshape(1, -1), np.array([rho]))
    return float(m[0])


def _worst(points, lam_of):
    """The point of largest float lambda_max (search only; the check is exact)."""
    return max(points, key=lambda p: float(lam_of(p)))


def _lam_identity(X: ExactField):
    return lambda p: np.max(np.linalg.eigvalsh(to_float(sym(X.jac(p)))))


def test_log_norm_bound_covers_the_whole_tube() -> None:
    """mu >= lambda_max(sym J(z)) for z in the ball of radius rho around a POINT hull: only the
    tube makes this true (J at the point alone misses the worst z)."""
    S, X = _system(PAPER1), _exact(PAPER1)
    z0 = np.array([0.1, 0.2, 0.0, 0.3, -0.1, 0.2])
    rho = 0.3
    dirs = []
    for k in range(200):  # Fibonacci sphere in y-space (J depends on y only)
        zc = 1 - 2 * (k + 0.5) / 200
        ph = k * math.pi * (3 - math.sqrt(5))
        dirs.append(
            [math.sqrt(1 - zc * zc) * math.cos(ph), math.sqrt(1 - zc * zc) * math.sin(ph), zc]
        )
    pts = [z0 + np.concatenate([rho * (1 - 1e-9) * np.array(v), np.zeros(3)]) for v in dirs]
    p = _worst(pts, _lam_identity(X))
    assert sum((fr(a) - fr(b)) ** 2 for a, b in zip(p, z0)) <= fr(rho) ** 2
    lam = lmax_lower(sym(X.jac(p)))
    lam0 = lmax_lower(sym(X.jac(z0)))
    assert lam > lam0 + Fr(1, 100)  # the tube matters here
    assert fr(_mu(S, en._make_weight(None, 6), Interval.point(z0), rho)) >= lam


def test_log_norm_bound_covers_every_point_of_a_wide_hull() -> None:
    """With rho = 0 the bound must hold over the hull box itself (Weyl's radius term)."""
    S, X = _system(PAPER1), _exact(PAPER1)
    z0 = np.array([0.1, 0.2, 0.0, 0.3, -0.1, 0.2])
    w = np.array([0.05, 0.05, 0.05, 0, 0, 0])
    corners = [z0 + np.array(s + (0, 0, 0)) * w for s in itertools.product((-1, 1), repeat=3)]
    p = _worst(corners, _lam_identity(X))
    lam = lmax_lower(sym(X.jac(p)))
    assert lam > lmax_lower(sym(X.jac(z0))) + Fr(1, 100)
    assert fr(_mu(S, en._make_weight(None, 6), Interval(z0 - w, z0 + w), 0.0)) >= lam


def test_weighted_log_norm_bound_covers_the_tube() -> None:
    """mu_W(J) = lambda_max(sym(W J W^{-1})) over the W-ball of radius rho, with the exact
    W^{-1}; W = diag(1, 1, 1, 2, 2, 2) makes mu_W larger than mu_2 (the weight
    matters)."""
    S, X = _system(PAPER1), _exact(PAPER1)
    W = np.diag([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])
    wd = en._make_weight(W, 6)
    Wx = fmat(W)
    Vx = inv(Wx)
    z0 = np.array([0.1, 0.2, 0.0, 0.3, -0.1, 0.2])
    rho = 0.2  # ||W e||_2 <= rho; J depends on y only and |e_y| <= rho there
    pts = []
    for k in range(3):
        for sgn in (1, -1):
            e = np.zeros(6)
            e[k] = sgn * rho * (1 - 1e-6)
            pts.append(z0 + e)

    def mu_w(p):
        return sym(mm(mm(Wx, X.jac(p)), Vx))

    p = _worst(pts, lambda q: np.max(np.linalg.eigvalsh(to_float(mu_w(q)))))
    e = [sum(Wx[i][j] * (fr(p[j]) - fr(z0[j])) for j in range(6)) for i in range(6)]
    assert sum(x * x for x in e) <= fr(rho) ** 2
    lam0 = lmax_lower(mu_w(z0))
    assert lam0 > lmax_lower(sym(X.jac(z0))) + 1  # the weight matters
    assert fr(_mu(S, wd, Interval.point(z0), 0.0)) >= lam0
    lam = lmax_lower(mu_w(p))
    assert lam > lam0 + Fr(1, 10)  # the tube matters
    assert fr(_mu(S, wd, Interval.point(z0), rho)) >= lam


def _scaled_eigh(factor: float):
    real = np.linalg.eigh

    def eigh(a, *args, **kwargs):
        lam, Q = real(a, *args, **kwargs)
        return lam, Q * factor

    return eigh


def test_log_norm_bound_holds_for_non_orthogonal_eigenvectors(monkeypatch, weighted) -> None:
    """The bound may not trust the float eigensolver: with Q = 0.99 x (orthogonal) the
    Ostrowski factor 1/(1 - eps) is what keeps it above lambda_max (positive lambda_max)."""
    S, X = _system(PAPER1), _exact(PAPER1)
    z0 = np.array([0.1, 0.2, 0.0, 0.3, -0.1, 0.2])
    lam = lmax_lower(sym(X.jac(z0)))
    assert lam > 0
    wd = en._make_weight(None, 6)
    monkeypatch.setattr(np.linalg, "eigh", _scaled_eigh(0.99))
    assert fr(_mu(S, wd, Interval.point(z0), 0.0)) >= lam


def test_log_norm_bound_negative_case_non_orthogonal(monkeypatch, weighted) -> None:
    """Negative lambda_max (weighted norm at the formation): Q = 1.01 x (orthogonal) needs the
    factor 1/(1 + eps)."""
    S, W, wd = weighted
    X = _exact(PAPER)
    Wx = fmat(W)
    M = sym(mm(mm(Wx, X.jac([0] * 6)), inv(Wx)))
    lam = lmax_lower(M)
    assert lam < 0
    monkeypatch.setattr(np.linalg, "eigh", _scaled_eigh(1.01))
    mu = fr(_mu(S, wd, Interval.point(np.zeros(6)), 0.0))
    assert lam <= mu < 0


# ============================================================ Gronwall recursion (closed form)
def _line_exact(y0: Fr, u0: Fr, kd: Fr, t: float):
    """arb balls of (y_x, u_x)(t) on the line (closed form of the real field)."""
    with prec(200):
        e = (-arb_of(kd) * arb_of(fr(t))).exp()
        return arb_of(y0) + arb_of(u0) * (1 - e) / arb_of(kd), arb_of(u0) * e


def test_enclosure_of_a_box_contains_the_closed_form_solutions() -> None:
    """A box of initial states centred at the equilibrium (the approximate solution is exactly
    0): the true solutions from its corners grow in the 2-norm (y_x -> y0 + u0/kd), so the piece
    and node radii must carry the growth factors exp(int mu)."""
    S = FormationSystem([[0]], [1], [Fr(1, 4)], [[(1, 0, 0)]], 1, 0, (0, 0, 1))
    r0, kd = 1e-4, Fr(1, 4)
    lo, hi = np.zeros(6), np.zeros(6)
    lo[[0, 3]], hi[[0, 3]] = -r0, r0
    enc = en.enclose(S, Interval(lo, hi), 10.0)
    assert enc.status == "reached t_end"
    grew = False
    for y0, u0 in itertools.product((-r0, r0), repeat=2):
        y0x, u0x = fr(y0), fr(u0)
        for k in range(len(enc.t) - 1):
            ya, ua = _line_exact(y0x, u0x, kd, enc.t[k])
            yb, ub = _line_exact(y0x, u0x, kd, enc.t[k + 1])
            # y_x and u_x are monotone in t: their range over the piece is spanned by the ends
            for c, (va, vb) in ((0, (ya, yb)), (3, (ua, ub))):
                lo_a, hi_a = arb_bounds(va)
                lo_b, hi_b = arb_bounds(vb)
                assert fr(enc.piece_lo[k, c]) <= min(lo_a, lo_b), (k, c)
                assert max(hi_a, hi_b) <= fr(enc.piece_hi[k, c]), (k, c)
                assert fr(enc.node_lo[k + 1, c]) <= lo_b and hi_b <= fr(enc.node_hi[k + 1, c])
            grew |= max(arb_bounds(yb)[1], -arb_bounds(yb)[0]) > 2 * fr(r0)
        other = [1, 2, 4, 5]
        assert np.all(enc.piece_lo[:, other] <= 0) and np.all(enc.piece_hi[:, other] >= 0)
    assert grew  # the growth really happens (> sqrt(2) r0 = the initial W-radius)
