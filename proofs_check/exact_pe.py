"""mu for rotations, certified in exact arithmetic (issue #13, item 4).

For R(t) = exp(w t [a]x) and desired relative positions d_ij (rational), M0 = sum_j pi(d_j) is
rational (pi(d) = I - d d^T/|d|^2, no square roots).  The window average over [0, T] is
(claim ``pe.rotation_average``)

    A(0) = C0 + f1 C1 + f2 S1h + f3 C2 + f4 S2h,
    f1 = sin(th)/th,  f2 = (1 - cos th)/(th |a|),  f3 = sin(2 th)/(2 th),  f4 = (1 - cos 2 th)/(2 th |a|),

th = w T, with C0, C1, C2 rational in (M0, a) and S1h = |a| S1, S2h = |a| S2 rational too.  The f_k
are transcendental (e.g. f2 = 2/(pi |a|) for a half-period window), so they are enclosed in
rational intervals (mpmath interval arithmetic, outward rounded, 60 digits).  A(0) - mu I is affine
in (f1..f4), so it is PSD on the whole box iff it is PSD at every vertex (the PSD cone is convex):
each vertex is checked by an exact LDL^T.  Every window has the spectrum of A(0)
(``pe.rotation_window``), so mu_q is a proven PE level for all t.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

import sympy as sp

from .steps import ldl_psd

DIGITS = 60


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


def _frac(x) -> Fraction:
    if isinstance(x, Fraction):
        return x
    if isinstance(x, str):
        return Fraction(x)
    return Fraction(x)  # ints exactly; floats: their exact binary value


def _iv_frac(x) -> tuple[Fraction, Fraction]:
    """Rational endpoints of an mpmath interval (its raw mpf tuples: sign, mantissa, exponent)."""

    def f(t) -> Fraction:
        sign, man, exp, _bc = t
        v = Fraction(man) * (Fraction(2) ** exp)
        return -v if sign else v

    lo, hi = x._mpi_
    return f(lo), f(hi)


def _pd_fraction(V: sp.Matrix, mu: Fraction) -> bool:
    """V - mu I > 0, decided by an exact Cholesky-type elimination in Fractions (every pivot > 0)."""
    n = V.rows
    A = [
        [Fraction(int(V[i, j].p), int(V[i, j].q)) - (mu if i == j else 0) for j in range(n)]
        for i in range(n)
    ]
    for k in range(n):
        piv = A[k][k]
        if piv <= 0:
            return False
        for i in range(k + 1, n):
            f = A[i][k] / piv
            for j in range(k + 1, n):
                A[i][j] -= f * A[k][j]
    return True


def _mat(rows) -> sp.Matrix:
    return sp.Matrix(rows).applyfunc(
        lambda v: (
            sp.Rational(v.numerator, v.denominator) if isinstance(v, Fraction) else sp.Rational(v)
        )
    )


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
    angle : w T, the rotation angle over one window, as a rational (radians), or
    angle_over_pi : w T / pi as a rational (the default window pi/|w| is ``angle_over_pi=1``;
        a full period is 2).  Neither given: constant bearings (w = 0), A(0) = M0.
    mu_float : the floating-point level to certify just below (default: computed here).
    """
    import mpmath
    import numpy as np

    floats = any(isinstance(v, float) for d in d_list for v in d) or any(
        isinstance(v, float) for v in axis
    )
    ds = [[_frac(v) for v in d] for d in d_list]
    a = [_frac(v) for v in axis]
    I3 = sp.eye(3)
    M0 = sp.zeros(3)
    for d in ds:
        dv = _mat([[v] for v in d])
        M0 += I3 - dv * dv.T / (dv.T * dv)[0]
    av = _mat([[v] for v in a])
    n2 = (av.T * av)[0]
    P = av * av.T / n2
    Pp = I3 - P
    Kh = sp.Matrix([[0, -av[2], av[1]], [av[2], 0, -av[0]], [-av[1], av[0], 0]])
    C0 = P * M0 * P + (Pp * M0 * Pp - Kh * M0 * Kh / n2) / 2
    C1 = P * M0 * Pp + Pp * M0 * P
    S1h = P * M0 * Kh - Kh * M0 * P
    C2 = (Pp * M0 * Pp + Kh * M0 * Kh / n2) / 2
    S2h = (Pp * M0 * Kh - Kh * M0 * Pp) / 2
    if angle is None and angle_over_pi is None:
        terms: list[tuple[sp.Matrix, Fraction, Fraction]] = []
        base = M0
    else:
        base = C0
        with mpmath.workdps(DIGITS):
            iv = mpmath.iv
            iv.dps = DIGITS
            if angle_over_pi is not None:
                th = (
                    iv.mpf(_frac(angle_over_pi).numerator)
                    / _frac(angle_over_pi).denominator
                    * iv.pi
                )
            else:
                fa = _frac(angle)
                th = iv.mpf(fa.numerator) / fa.denominator
            na = iv.sqrt(iv.mpf(n2.p) / n2.q)
            fs = [
                iv.sin(th) / th,
                (1 - iv.cos(th)) / (th * na),
                iv.sin(2 * th) / (2 * th),
                (1 - iv.cos(2 * th)) / (2 * th * na),
            ]
            terms = [
                (Mk, *_iv_frac(f)) for Mk, f in zip((C1, S1h, C2, S2h), fs) if Mk != sp.zeros(3)
            ]
    # floating-point level at the box centre
    centre = base + sum(((lo + hi) / 2 * Mk for Mk, lo, hi in terms), sp.zeros(3))
    lam = float(np.linalg.eigvalsh(np.array(centre.evalf(30), dtype=float))[0])
    target = lam if mu_float is None else min(mu_float, lam)
    nvert = 2 ** sum(1 for _, lo, hi in terms if lo != hi)

    def vertices():
        choices = [(lo,) if lo == hi else (lo, hi) for _, lo, hi in terms]
        for pick in itertools.product(*choices):
            yield base + sum(
                (
                    sp.Rational(f.numerator, f.denominator) * Mk
                    for (Mk, _, _), f in zip(terms, pick)
                ),
                sp.zeros(3),
            )

    def ok(mu: Fraction) -> bool:
        # strictly positive definite (exact Fraction pivots) implies PSD; only when that fails is
        # the slower general LDL^T with diagonal pivoting (which also decides semi-definiteness) run
        muI = sp.Rational(mu.numerator, mu.denominator) * I3
        return all(_pd_fraction(V, mu) or ldl_psd(V - muI)[0] for V in vertices())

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
        if ok(mu):
            return MuCertificate(
                mu,
                label,
                f"A(0) - mu_q I >= 0 by exact LDL^T at {nvert} vertex(es)"
                + (
                    f" of the coefficient box ({DIGITS}-digit interval enclosures of the harmonic averages)"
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
