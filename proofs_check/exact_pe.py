"""mu for rotations, certified in exact arithmetic (issue #13, item 4).

For R(t) = exp(w t [a]x) and desired relative positions d_ij (rational), M0 = sum_j pi(d_j) is
rational (pi(d) = I - d d^T/|d|^2, no square roots).  The window average over [0, T] is
(claim ``pe.rotation_average``)

    A(0) = C0 + f1 C1 + f2 S1h + f3 C2 + f4 S2h,
    f1 = sin(th)/th,  f2 = (1 - cos th)/(th |a|),  f3 = sin(2 th)/(2 th),  f4 = (1 - cos 2 th)/(2 th |a|),

th = w T, with C0, C1, C2 rational in (M0, a) and S1h = |a| S1, S2h = |a| S2 rational too.  The f_k
are transcendental (e.g. f2 = 2/(pi |a|) for a half-period window), so they are enclosed in
rational intervals: Arb balls (python-flint, proven error bounds), endpoints taken exactly.  The
sign of the rate matters: f2 and f4 are odd in th, so a negative w T is passed as a negative
angle (``angle_over_pi=-1`` for the default window of a negative rate).  A(0) - mu I is affine
in (f1..f4), so it is PSD on the whole box iff it is PSD at every vertex (the PSD cone is convex):
each vertex is checked by an exact LDL^T.  The rationals are python-flint ``fmpq`` (exact GMP
rationals in C; about 6x faster than ``fractions.Fraction`` on the 2^-52-denominator data of float
specs, issue #17); the certified level is returned as a ``Fraction``.  Every window has the spectrum of A(0)
(``pe.rotation_window``), so mu_q is a proven PE level for all t.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

from flint import arb, fmpq, fmpq_mat

PREC = 200  # bits of the Arb balls enclosing the harmonic averages


@dataclass(frozen=True)
class MuCertificate:
    """A proven PE level: (1/T) int_t^{t+T} sum_j pi(g_ij*) >= mu_q I for every t.

    ``evidence`` is ``exact`` (all coefficients rational) or ``exact + interval`` (transcendental
    coefficients enclosed, every vertex of the box checked exactly); ``proven`` is False when no
    rational mu_q >= 0 could be certified (then mu_q = 0 and nothing is claimed)."""

    mu_q: Fraction
    evidence: str
    detail: str
    mu_float: float
    proven: bool
    vertices: int

    def __iter__(self):  # (mu_q, evidence) unpacking
        yield self.mu_q
        yield self.evidence


def fraction_of_arb(x: arb) -> Fraction:
    """The exact value of an exact (zero-radius) finite arb number, e.g. ``ball.lower()``."""
    if not x.is_finite():
        raise ValueError(f"infinite or NaN endpoint {x}: not an enclosure")
    man, exp = x.man_exp()
    e = int(exp)
    return Fraction(int(man)) * (Fraction(2) ** e)


def _q(x: Fraction) -> fmpq:
    return fmpq(x.numerator, x.denominator)


def _frac(x) -> fmpq:
    """An exact rational: ints exactly, decimal strings as written, floats at their exact
    binary value."""
    if isinstance(x, fmpq):
        return x
    return _q(Fraction(x))


def _to_fraction(x: fmpq) -> Fraction:
    return Fraction(int(x.p), int(x.q))


def _zeros() -> list:
    return [[fmpq(0)] * 3 for _ in range(3)]


def _eye() -> list:
    return [[fmpq(int(i == j)) for j in range(3)] for i in range(3)]


def _add(A, B, c=1) -> list:
    return [[A[i][j] + c * B[i][j] for j in range(3)] for i in range(3)]


def _scale(A, c) -> list:
    return [[c * x for x in row] for row in A]


def _mat(A) -> fmpq_mat:
    return fmpq_mat(3, 3, [x for row in A for x in row])


def _mul3(A, B, C) -> list:
    """A B C exactly (flint's fmpq_mat product, in C), as a list of rows."""
    M = _mat(A) * _mat(B) * _mat(C)
    return [[M[i, j] for j in range(3)] for i in range(3)]


@functools.lru_cache(maxsize=64)
def _harmonic_boxes(key: tuple, n2: Fraction) -> tuple:
    """Rational enclosures (lo, hi) of sin(th)/th, (1 - cos th)/(th |a|), sin(2th)/(2th),
    (1 - cos 2th)/(2 th |a|) for th = w T (either sign): Arb ball arithmetic (python-flint, proven
    error bounds) at PREC bits, the ball endpoints taken exactly.  A ball that is infinite or NaN
    (th = 0 is the constant-bearing case) is an error, never a zero."""
    from flint import ctx

    kind, x = key
    if x == 0:
        raise ValueError(
            "rotation angle w T = 0: constant bearings have no harmonic terms; call "
            "certify_mu_rotation without angle/angle_over_pi (A(0) = M0)"
        )
    old = ctx.prec
    try:
        ctx.prec = PREC
        th = arb(_q(x))
        if kind == "pi":
            th = th * arb.pi()
        na = arb(_q(n2)).sqrt()
        fs = [
            th.sin() / th,
            (1 - th.cos()) / (th * na),
            (2 * th).sin() / (2 * th),
            (1 - (2 * th).cos()) / (2 * th * na),
        ]
        out = []
        for f in fs:
            if not f.is_finite():
                raise ValueError(f"harmonic average enclosure {f} is not finite (angle {x})")
            out.append((_q(fraction_of_arb(f.lower())), _q(fraction_of_arb(f.upper()))))
        return tuple(out)
    finally:
        ctx.prec = old


@functools.lru_cache(maxsize=16)
def _coefficient_map(axis: tuple) -> fmpq_mat:
    """The exact linear map vec(M0) -> (C0, C1, S1h, C2, S2h) of the rotation average for this axis
    (rows 9k + 3i + j: entry (i, j) of the k-th matrix), built from the formulas on the 9 basis
    matrices: C0 = P M P + (Pp M Pp - K M K/|a|^2)/2, C1 = P M Pp + Pp M P,
    S1h = P M K - K M P, C2 = (Pp M Pp + K M K/|a|^2)/2, S2h = (Pp M K - K M Pp)/2 with
    P = a a^T/|a|^2, Pp = I - P, K = [a]x (not normalised)."""
    a = [_q(x) for x in axis]
    n2 = sum(x * x for x in a)
    P = [[a[i] * a[j] / n2 for j in range(3)] for i in range(3)]
    Pp = _add(_eye(), P, -1)
    Kh = [[fmpq(0), -a[2], a[1]], [a[2], fmpq(0), -a[0]], [-a[1], a[0], fmpq(0)]]
    half = fmpq(1, 2)
    L = fmpq_mat(45, 9)
    for b in range(9):
        E = _zeros()
        E[b // 3][b % 3] = fmpq(1)
        PMP, PpMPp, KMK = _mul3(P, E, P), _mul3(Pp, E, Pp), _mul3(Kh, E, Kh)
        mats = (
            _add(PMP, _scale(_add(PpMPp, KMK, -1 / n2), half)),
            _add(_mul3(P, E, Pp), _mul3(Pp, E, P)),
            _add(_mul3(P, E, Kh), _mul3(Kh, E, P), -1),
            _scale(_add(PpMPp, KMK, 1 / n2), half),
            _scale(_add(_mul3(Pp, E, Kh), _mul3(Kh, E, Pp), -1), half),
        )
        for k, Mk in enumerate(mats):
            for i in range(3):
                for j in range(3):
                    L[9 * k + 3 * i + j, b] = Mk[i][j]
    return L


def _frobenius_upper(M) -> fmpq:
    """A rational upper bound of ||M||_F (checked exactly: s^2 >= sum of squares)."""
    import math

    f2 = sum((x * x for row in M for x in row), fmpq(0))
    s = _q(Fraction(math.sqrt(float(f2)) * (1 + 1e-9) + 1e-300))
    while s * s < f2:
        s *= 2
    return s


def _psd_sympy(V, mu: fmpq) -> bool:
    # sympy only here, the fallback when V - mu I is not strictly positive definite: certify's
    # exact mu (certificate/hypotheses.py) does not pay sympy's import otherwise (issue #27)
    import sympy as sp

    from .steps import ldl_psd

    M = sp.Matrix(3, 3, lambda i, j: sp.Rational(int(V[i][j].p), int(V[i][j].q)))
    return ldl_psd(M - sp.Rational(int(mu.p), int(mu.q)) * sp.eye(3))[0]


def _pd_fraction(V, mu: fmpq) -> bool:
    """V - mu I > 0, decided by an exact Cholesky-type elimination in rationals (every pivot > 0)."""
    n = len(V)
    A = [[V[i][j] - (mu if i == j else 0) for j in range(n)] for i in range(n)]
    for k in range(n):
        piv = A[k][k]
        if piv <= 0:
            return False
        for i in range(k + 1, n):
            f = A[i][k] / piv
            for j in range(k + 1, n):
                A[i][j] -= f * A[k][j]
    return True


def certify_mu_rotation(
    d_list: Sequence[Sequence],
    axis: Sequence,
    *,
    angle: Fraction | float | None = None,
    angle_over_pi: Fraction | int | None = None,
    mu_float: float | None = None,
) -> MuCertificate:
    """Certify mu_q <= lambda_min(A(0)) exactly for a constant-rate rotation.

    Parameters
    ----------
    d_list : the desired relative positions p_ij*(0) = p_j*(0) - p_i*(0), j in N_i (rationals:
        Fraction, int, or decimal strings as written in the spec; floats are taken at their exact
        binary value and the evidence says so).
    axis : the rotation axis a (any nonzero rational vector; it need not be unit).
    angle : w T, the rotation angle over one window with the sign of the rate w, as a rational
        (radians), or
    angle_over_pi : w T / pi as a rational (the default window pi/|w| is ``angle_over_pi=1`` for
        w > 0 and ``-1`` for w < 0; a full period is +-2).  Neither given: constant bearings
        (w = 0), A(0) = M0; an angle of 0 is rejected (ValueError).
    mu_float : the floating-point level to certify just below (default: computed here).
    """
    import numpy as np

    floats = any(isinstance(v, float) for d in d_list for v in d) or any(
        isinstance(v, float) for v in axis
    )
    ds = [[_frac(v) for v in d] for d in d_list]
    a = [_frac(v) for v in axis]
    # everything below is exact rational (fmpq) arithmetic on 3x3 matrices (sympy only as a fallback)
    M0 = _zeros()
    for d in ds:
        dd = sum(x * x for x in d)
        M0 = _add(
            M0, [[(1 if i == j else 0) - d[i] * d[j] / dd for j in range(3)] for i in range(3)]
        )
    n2 = sum((x * x for x in a), fmpq(0))
    # (C0, C1, S1h, C2, S2h) are linear in M0 with a map fixed by the axis: computed once per axis
    # and applied as one exact fmpq_mat product (45 x 9 times 9 x 1)
    L = _coefficient_map(tuple(_to_fraction(x) for x in a))
    out = L * fmpq_mat(9, 1, [x for row in M0 for x in row])
    C0, C1, S1h, C2, S2h = (
        [[out[9 * k + 3 * i + j, 0] for j in range(3)] for i in range(3)] for k in range(5)
    )
    if angle is None and angle_over_pi is None:
        terms: list[tuple[list, fmpq, fmpq]] = []
        base = M0
    else:
        base = C0
        if angle_over_pi is not None:
            key = ("pi", Fraction(angle_over_pi))
        else:
            assert angle is not None  # one of the two is given (checked above)
            key = ("rad", Fraction(angle))
        fs = _harmonic_boxes(key, _to_fraction(n2))
        terms = [
            (Mk, lo, hi)
            for Mk, (lo, hi) in zip((C1, S1h, C2, S2h), fs)
            if any(x != 0 for row in Mk for x in row)
        ]
    # floating-point level at the box centre
    centre = base
    for Mk, lo, hi in terms:
        centre = _add(centre, Mk, (lo + hi) / 2)
    lam = float(np.linalg.eigvalsh(np.array([[float(x) for x in r] for r in centre]))[0])
    target = lam if mu_float is None else min(mu_float, lam)
    nvert = 2 ** sum(1 for _, lo, hi in terms if lo != hi)

    def vertices():
        choices = [(lo,) if lo == hi else (lo, hi) for _, lo, hi in terms]
        for pick in itertools.product(*choices):
            V = base
            for (Mk, _, _), f in zip(terms, pick):
                V = _add(V, Mk, f)
            yield V

    # Weyl: V(f) = centre + sum_k (f_k - c_k) M_k with |f_k - c_k| <= r_k, so
    # V(f) - mu I >= centre - (mu + delta) I with delta = sum_k r_k ||M_k||_F (>= sum r_k ||M_k||_2);
    # one exact check at the centre then covers the whole box (the vertices are the fallback)
    delta = fmpq(0)
    for Mk, lo, hi in terms:
        delta += (hi - lo) / 2 * _frobenius_upper(Mk)
    how: list[str] = []

    def ok(mu: fmpq) -> bool:
        # strictly positive definite (exact rational pivots) implies PSD; only when that fails is
        # the general LDL^T with diagonal pivoting (which also decides semi-definiteness) run
        if terms and _pd_fraction(centre, mu + delta):
            how[:] = ["centre"]
            return True
        how[:] = ["vertices"]
        return all(_pd_fraction(V, mu) or _psd_sympy(V, mu) for V in vertices())

    label = "exact + interval" if terms else "exact"
    data_note = (
        "data given as floats: exact for their binary values"
        if floats
        else "data rational as given"
    )
    margin = max(1e-12, 1e-9 * abs(target))
    for _ in range(30):
        if target - margin <= 0:
            mu = Fraction(0)
        else:
            mu = Fraction(target - margin).limit_denominator(10**15)
            if mu > Fraction(target - margin):  # keep below the float value
                mu = Fraction(target - margin)
        if ok(_q(mu)):
            return MuCertificate(
                mu,
                label,
                (
                    "A(0) - mu_q I >= 0 on the whole coefficient box: exact LDL^T of its centre "
                    f"minus (mu_q + {float(delta):.2g}) I (Weyl bound of the box radius)"
                    if how == ["centre"]
                    else f"A(0) - mu_q I >= 0 by exact LDL^T at {nvert} vertex(es)"
                    + (" of the coefficient box" if terms else "")
                )
                + (
                    f" (Arb ball enclosures of the harmonic averages at {PREC} bits)"
                    if terms
                    else ""
                )
                + f"; mu_q = {float(mu):.15g} "
                f"(float lambda_min {lam:.15g}); {data_note}",
                lam,
                True,
                nvert,
            )
        if mu == 0:
            break
        margin *= 10
    return MuCertificate(
        Fraction(0),
        label,
        f"no rational mu_q >= 0 certified (float lambda_min {lam:.3g}); {data_note}",
        lam,
        False,
        nvert,
    )
