"""Soundness tests for vpkg.interval (exact Fraction checks, python-flint arb cross-checks)."""

import math
from fractions import Fraction

import numpy as np
import pytest
from bearcert.model.validated.interval import (
    Interval,
    arb_enclosure,
    fraction_enclosure,
    imatmul,
    imatmul_elementwise,
)
from hypothesis import given, settings
from hypothesis import strategies as st

finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e300, max_value=1e300)
small = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6)
frac01 = st.floats(min_value=0.0, max_value=1.0)
tiny_or_any = st.one_of(
    finite,
    st.floats(min_value=-1e-300, max_value=1e-300),
    st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 1.0, -1.0, 2.0**-1022]),
)


def _iv(a, b):
    lo, hi = min(a, b), max(a, b)
    return Interval(np.array([lo]), np.array([hi]))


def _pt(X, t):
    lo, hi = float(X.lo[0]), float(X.hi[0])
    x = lo + t * (hi - lo)
    if not math.isfinite(x):
        x = lo
    return min(max(x, lo), hi)


def _inside(X, value: Fraction):
    lo, hi = float(X.lo[0]), float(X.hi[0])
    ok_lo = lo == -math.inf or Fraction(lo) <= value
    ok_hi = hi == math.inf or value <= Fraction(hi)
    return ok_lo and ok_hi


@settings(max_examples=400, deadline=None)
@given(tiny_or_any, tiny_or_any, tiny_or_any, tiny_or_any, frac01, frac01)
def test_add_sub_mul_contain_exact(a, b, c, d, s, t):
    X, Y = _iv(a, b), _iv(c, d)
    x, y = _pt(X, s), _pt(Y, t)
    fx, fy = Fraction(x), Fraction(y)
    assert _inside(X + Y, fx + fy)
    assert _inside(X - Y, fx - fy)
    assert _inside(X * Y, fx * fy)
    assert _inside(X * y, fx * fy)  # interval * exact float
    assert _inside(x - Y, fx - fy)  # reflected op with a float
    assert _inside(-X, -fx)


@settings(max_examples=400, deadline=None)
@given(tiny_or_any, tiny_or_any, tiny_or_any, tiny_or_any, frac01, frac01)
def test_div_contains_exact_or_is_whole_line(a, b, c, d, s, t):
    X, Y = _iv(a, b), _iv(c, d)
    x, y = _pt(X, s), _pt(Y, t)
    Q = X / Y
    if Y.lo[0] <= 0 <= Y.hi[0]:
        assert Q.lo[0] == -math.inf and Q.hi[0] == math.inf
    else:
        assert y != 0
        assert _inside(Q, Fraction(x) / Fraction(y))


@settings(max_examples=300, deadline=None)
@given(st.floats(min_value=0, max_value=1e300), st.floats(min_value=0, max_value=1e300), frac01)
def test_sqrt_and_sqr(a, b, s):
    X = _iv(a, b)
    x = _pt(X, s)
    R = X.sqrt()
    lo, hi = float(R.lo[0]), float(R.hi[0])
    assert lo >= 0
    assert Fraction(lo) ** 2 <= Fraction(x) <= Fraction(hi) ** 2
    Sq = X.sqr()
    assert _inside(Sq, Fraction(x) ** 2)
    Y = _iv(-a, b)  # contains 0
    assert Y.sqr().lo[0] == 0.0


def test_division_by_zero_interval():
    X = Interval(np.array([1.0, -2.0]), np.array([2.0, 3.0]))
    Y = Interval(np.array([-1.0, 0.0]), np.array([1.0, 0.0]))
    Q = X / Y
    assert np.all(Q.lo == -np.inf) and np.all(Q.hi == np.inf)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(small, small), min_size=1, max_size=30), st.randoms())
def test_sum_contains_exact(pairs, rnd):
    lo = np.array([min(p) for p in pairs])
    hi = np.array([max(p) for p in pairs])
    X = Interval(lo, hi)
    pts = [l + rnd.random() * (h - l) for l, h in zip(lo, hi)]
    pts = [min(max(p, l), h) for p, l, h in zip(pts, lo, hi)]
    S = X.sum(axis=0)
    exact = sum(Fraction(p) for p in pts)
    assert Fraction(float(S.lo)) <= exact <= Fraction(float(S.hi))


def test_sum_cancellation_is_covered():
    # catastrophic cancellation: float sum is 0 but exact sum is 1
    x = np.array([1e16, 1.0, -1e16])
    S = Interval(x).sum(axis=0)
    assert S.lo <= 1.0 <= S.hi


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("mm", [imatmul, imatmul_elementwise])
def test_matmul_contains_exact(seed, mm):
    rng = np.random.default_rng(seed)
    m, k, n = 4, 7, 3
    Am = rng.standard_normal((m, k)) * 10.0 ** rng.integers(-5, 5, (m, k))
    Bm = rng.standard_normal((k, n))
    Ar = np.abs(rng.standard_normal((m, k))) * 1e-3
    A = Interval(Am - Ar, Am + Ar)
    B = Interval(Bm, Bm + 1e-2)
    # exact product for points inside
    Ap = Am + Ar * rng.uniform(-1, 1, (m, k))
    Ap = np.clip(Ap, A.lo, A.hi)
    Bp = np.clip(Bm + 1e-2 * rng.uniform(0, 1, (k, n)), B.lo, B.hi)
    for X, Y, Xp, Yp in [(A, B, Ap, Bp), (Am, B, Am, Bp), (A, Bm, Ap, Bm), (Am, Bm, Am, Bm)]:
        C = mm(X, Y)
        for i in range(m):
            for j in range(n):
                ex = sum(Fraction(Xp[i, l]) * Fraction(Yp[l, j]) for l in range(k))
                assert Fraction(C.lo[i, j]) <= ex <= Fraction(C.hi[i, j])


def test_matmul_batched_and_tight():
    rng = np.random.default_rng(1)
    A = rng.standard_normal((5, 6, 6))
    B = rng.standard_normal((6, 6))
    C = imatmul(A, B)
    assert C.shape == (5, 6, 6)
    assert np.all(C.contains(A @ B))
    assert np.max(C.hi - C.lo) < 1e-13


def test_fraction_and_arb_enclosures():
    from flint import arb, ctx

    for x in [Fraction(1, 3), Fraction(-2, 7), Fraction(10) ** 30 + 1, Fraction("0.1"), 0]:
        lo, hi = fraction_enclosure(x)
        assert Fraction(lo) <= Fraction(x) <= Fraction(hi)
        assert hi - lo <= 2 * abs(np.spacing(hi)) + 5e-324
    old = ctx.prec
    ctx.prec = 128
    try:
        b = arb(2).sqrt()
        lo, hi = arb_enclosure(b)
        assert arb(lo) <= b and arb(hi) >= b
        assert hi == np.nextafter(lo, np.inf) or hi == lo
        I = Interval.from_arb([arb(2).sqrt(), arb(1) / 3])
        assert I.shape == (2,)
    finally:
        ctx.prec = old


def _arb_of(x):
    from flint import arb

    return arb(float(x))


@pytest.mark.parametrize("seed", range(20))
def test_compound_expressions_against_arb(seed):
    """(x*y + z)/(x - 3) - sqrt(x*x + y*y) * z, and a polynomial by Horner, vs arb balls."""
    from flint import arb, ctx

    rng = np.random.default_rng(seed)
    x, y, z = rng.uniform(-2, 2, 3)
    X, Y, Z = (Interval(np.array([v])) for v in (x, y, z))
    Ie = (X * Y + Z) / (X - 3.0) - (X.sqr() + Y.sqr()).sqrt() * Z
    old = ctx.prec
    ctx.prec = 200
    try:
        ax, ay, az = _arb_of(x), _arb_of(y), _arb_of(z)
        ae = (ax * ay + az) / (ax - 3) - (ax * ax + ay * ay).sqrt() * az
        assert arb(float(Ie.lo[0])) <= ae and arb(float(Ie.hi[0])) >= ae
        assert float(Ie.hi[0] - Ie.lo[0]) < 1e-13
        # Horner with an interval argument: must contain the arb value at every sample point
        coeffs = rng.standard_normal(8)
        T = Interval(np.array([0.0]), np.array([0.5]))
        acc = Interval(np.array([coeffs[-1]]))
        for c in coeffs[-2::-1]:
            acc = acc * T + c
        for tt in np.linspace(0, 0.5, 11):
            at = _arb_of(tt)
            pa = arb(float(coeffs[-1]))
            for c in coeffs[-2::-1]:
                pa = pa * at + arb(float(c))
            assert arb(float(acc.lo[0])) <= pa and arb(float(acc.hi[0])) >= pa
    finally:
        ctx.prec = old


def test_broadcasting_and_setitem():
    X = Interval.zeros((3, 4))
    X[:, 1] = Interval(np.ones(3), 2 * np.ones(3))
    Y = X * np.arange(4.0) + Interval(np.array([1.0]))
    assert Y.shape == (3, 4)
    assert np.all(Y.lo[:, 1] <= 2.0) and np.all(Y.hi[:, 1] >= 3.0)
    R = np.arange(4.0) - X  # ndarray on the left defers to Interval
    assert isinstance(R, Interval)


def test_inf_and_nan_handling():
    X = Interval(np.array([0.0]), np.array([0.0]))
    Y = Interval(np.array([-np.inf]), np.array([np.inf]))
    P = X * Y
    assert P.lo[0] <= 0 <= P.hi[0]
    big = Interval(np.array([1e308]))
    S = big * 10.0
    assert S.hi[0] == np.inf and np.isfinite(S.lo[0]) and Fraction(S.lo[0]) <= Fraction(1e308) * 10
