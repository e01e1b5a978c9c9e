"""gamma_i (Lemma A1, Lemma 2's proof, generalised to m_i neighbors) and c_i (Lemma A2).

Both use the forms proven in proofs_check, not the paper's text where it was refuted:

* gamma_i = lambda * min(1, min_l min_t alpha_il(t)^2) (erratum ``lemmaA1.gamma``: the min(1, .)),
  lambda = lambda_M = (c1 c3 - c2^2)/(c1 + c3) on the paper route (erratum ``lemma2.gamma2``: the
  printed closed form is wrong), or the exact lambda_min(M) on the tight route
  (``lemmaA1.lambda_M``).  alpha_il = ||p_il*||/||p_il|| with ||p_il|| <= ||p_il*|| + r,
  r = sqrt(lambda_2/lambda_1) ||x~_i(0)|| (``lemma2.alpha_bound``); the paper route uses
  min||p*||^2/(r + max||p*||)^2, the tight route min_t (||p*||/(||p*|| + r))^2 =
  (d_min/(d_min + r))^2 (x/(x+r) is increasing).
* c_i: the corrected Lemma A2 (``lemmaA2.hypothesis``): c = m l_A/l_Q, and the tight c, the
  largest generalised eigenvalue of the 2x2 pencil at s = m (``lemmaA2.tight_c``), re-checked
  in exact rational arithmetic.

Numerics (issue #18): every quantity next to an exactly decided boundary (the kp margin
4/m - 4/(kd^2 m^3) - kp, the kd margin kd - 1/m) is computed from exact rationals with no float
cancellation: det M = c1 c3 - c2^2 = kp/4 (4/m - 4/(kd^2 m^3) - kp) exactly, the smallest
eigenvalue of a 2x2 as det/lambda_max (lambda_max has no cancellation), the tight c as the
largest root of det(c Q - W) = 0 in 50-digit decimal arithmetic then re-checked in rationals.  A
value that a float cannot hold raises :class:`NumericResolutionError` naming the step; there is
no float Cholesky or float sqrt of a difference left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import Context, Decimal
from fractions import Fraction

from ..errors import NumericResolutionError
from ..tolerances import FLOAT_ROUNDING_GUARD
from .gains import Real, exact, lyapunov_constants_exact, p_eigenvalues, to_float

_DEC = Context(prec=50)  # 50 digits: the root of det(c Q - W) to ~1e-48 relative


@dataclass(frozen=True)
class Gamma:
    agent: int
    lambda_M: float  # paper route, (c1 c3 - c2^2)/(c1 + c3)
    lambda_min_M: float  # tight, exact smallest eigenvalue of M
    radius: float  # r = sqrt(lambda_2/lambda_1) max_j ||x~_ij(0)||
    alpha2_paper: float
    alpha2_tight: float

    @property
    def paper(self) -> float:
        return self.lambda_M * min(1.0, self.alpha2_paper)

    @property
    def tight(self) -> float:
        return self.lambda_min_M * min(1.0, self.alpha2_tight)


def _lam_max2(a: Fraction, b: Fraction, d: Fraction) -> float:
    """Largest eigenvalue of the symmetric 2x2 [[a, b], [b, d]] (a, d >= 0) in float: a sum of
    nonnegative terms, so no cancellation (relative error a few ulp)."""
    return 0.5 * (float(a + d) + math.sqrt(float((a - d) ** 2 + 4 * b * b)))


def lambda_pair(kp: Real, kd: Real, m: int, agent: int | None = None) -> tuple[float, float]:
    """(lambda_M, lambda_min(M)) for the constants of follower with gains kp, kd and m neighbors.

    det M = c1 c3 - c2^2 is formed exactly (it is kp/4 times the kp margin, which can be 1e-35);
    lambda_min = det/lambda_max, rounded down by FLOAT_ROUNDING_GUARD so the float is a lower
    bound.  A nonpositive det (kp outside the admissible region) gives its exact sign, as floats."""
    c1, c2, c3 = lyapunov_constants_exact(kp, kd, m)
    det = c1 * c3 - c2 * c2
    if det <= 0 or c1 + c3 <= 0:  # outside the admissible region: only the sign matters
        v = min(float(det), 0.0)
        return v, v
    lam_M = to_float(det / (c1 + c3), "lambda_M = (c1 c3 - c2^2)/(c1 + c3)", agent) * (
        1.0 - FLOAT_ROUNDING_GUARD
    )
    lam_min = (
        to_float(det, "det M_i = c1 c3 - c2^2", agent)
        / _lam_max2(c3, c2, c1)
        * (1.0 - FLOAT_ROUNDING_GUARD)
    )
    # det/tr <= det/lambda_max exactly (tr >= lambda_max): keep the order after the roundings
    lam_min = max(lam_min, lam_M)
    if lam_min <= 0 or not math.isfinite(lam_min):
        raise NumericResolutionError(
            "lambda_min(M_i)", "below floating-point resolution (exact value > 0)", agent
        )
    return lam_M, lam_min


def gamma_bound(
    agent: int, kp: Real, kd: Real, m: int, x0_norm: float, dist_ranges: list[tuple[float, float]]
) -> Gamma:
    """gamma_i from the initial error norm and the range of ||p_il*(t)|| over each neighbor l.

    Pass the exact Fraction gains: with floats, the constants are those of the float gains (the
    kp margin of the rounded kp can have the other sign when the exact one is below 1e-16)."""
    lam1, lam2 = p_eigenvalues(kd, m, agent)
    r = math.sqrt(lam2 / lam1) * x0_norm
    a_paper = min(dmin * dmin / (r + dmax) ** 2 for dmin, dmax in dist_ranges)
    a_tight = min((dmin / (dmin + r)) ** 2 for dmin, _ in dist_ranges)
    a_tight = max(
        a_tight, a_paper
    )  # exact: dmin/(dmin + r) >= dmin/(dmax + r); keep it after rounding
    lam_M, lam_min = lambda_pair(kp, kd, m, agent)
    return Gamma(agent, lam_M, lam_min, r, a_paper, a_tight)


# ----------------------------------------------------------------------------- c (Lemma A2)
@dataclass(frozen=True)
class CBound:
    agent: int
    lemma: float  # m l_A / l_Q (corrected Lemma A2)
    tight: float  # smallest valid c, rounded up to a rational that passed the exact check
    exact_check: bool  # c_tight verified in rational arithmetic at s = 0 and s = m
    sdp: float | None = None
    sdp_status: str | None = None


def _pencil(kp: Fraction, kd: Fraction, m: int, s: Fraction):
    """(Q_s, W_s): the 2x2 blocks of Q_i and A_i^T A_i on an eigenvector of S with eigenvalue s."""
    c1 = kd - 1 / (kd * m * m)
    c2 = kp / 2
    c3 = kp / (kd * m)
    c4, c5 = kp, kd * m
    Q = ((c3 * s, c2 * s), (c2 * s, m * c1))
    W = ((c4 * c4 * s * s, c4 * c5 * s), (c4 * c5 * s, 1 + c5 * c5))
    return Q, W


def _psd2_exact(c: Fraction, Q, W) -> bool:
    a = c * Q[0][0] - W[0][0]
    b = c * Q[0][1] - W[0][1]
    d = c * Q[1][1] - W[1][1]
    return a >= 0 and d >= 0 and a * d - b * b >= 0


def _largest_root(Q, W) -> Fraction | None:
    """The largest c with det(c Q - W) = 0 for symmetric 2x2 Q > 0 (exact inputs), rounded UP in
    50-digit decimal arithmetic; None when Q is not positive definite."""
    dq = Q[0][0] * Q[1][1] - Q[0][1] ** 2
    if Q[0][0] <= 0 or dq <= 0:
        return None
    dw = W[0][0] * W[1][1] - W[0][1] ** 2
    B = Q[0][0] * W[1][1] + Q[1][1] * W[0][0] - 2 * Q[0][1] * W[0][1]
    disc = B * B - 4 * dq * dw  # >= 0 for a definite pencil
    dec = lambda x: _DEC.divide(Decimal(x.numerator), Decimal(x.denominator))  # noqa: E731
    root = _DEC.divide(_DEC.add(dec(B), _DEC.sqrt(dec(max(disc, Fraction(0))))), dec(2 * dq))
    return Fraction(root) if root > 0 else Fraction(0)


def c_bound(agent: int, kp: Real, kd: Real, m: int) -> CBound:
    """c_i: the corrected lemma's value and the tight one (exact re-check).

    Every step is exact or cancellation-free: l_Q = det/lambda_max of [[c3, c2], [c2, c1]] (det
    exact), l_A = lambda_max of [[c4^2, c4 c5], [c4 c5, c5^2 + 1]], the tight c the largest root
    of the quadratic det(c Q_m - W_m) = 0 (no float Cholesky: Q_m is nearly singular when the kp
    margin is 1e-15 or less).  Outside the admissible region (Q_m not positive definite) there is
    no finite c: lemma = tight = inf and exact_check False."""
    kp, kd = exact(kp), exact(kd)
    c1, c2, c3 = lyapunov_constants_exact(kp, kd, m)
    c4, c5 = kp, kd * m
    Qm, Wm = _pencil(kp, kd, m, Fraction(m))
    Q0, W0 = _pencil(kp, kd, m, Fraction(0))
    det_q = c1 * c3 - c2 * c2
    root = _largest_root(Qm, Wm)
    if det_q <= 0 or c1 <= 0 or root is None:
        return CBound(agent, math.inf, math.inf, False)
    l_Q = to_float(det_q, "det of [[c3, c2], [c2, c1]] (Lemma A2)", agent) / _lam_max2(c3, c2, c1)
    l_A = _lam_max2(c4 * c4, c5 * c4, c5 * c5 + 1)
    lemma = m * l_A * (1.0 + FLOAT_ROUNDING_GUARD) / (l_Q * (1.0 - FLOAT_ROUNDING_GUARD))
    if not math.isfinite(lemma):
        raise NumericResolutionError("c_i = m l_A/l_Q (Lemma A2)", "overflows a float", agent)
    # s = 0: c Q_0 - W_0 = diag(0, c m c1 - (1 + c5^2)) >= 0 iff c >= W_0[1][1]/Q_0[1][1]
    low = max(root, W0[1][1] / Q0[1][1])
    # round up to a rational and verify exactly at s = m and s = 0 (sufficient by lemmaA2.tight_c)
    ok = False
    cand = low
    for rel in (Fraction(1, 10**12), Fraction(1, 10**9), Fraction(1, 10**6)):
        cand = _round_up(low * (1 + rel))
        if _psd2_exact(cand, Qm, Wm) and _psd2_exact(cand, Q0, W0):
            ok = True
            break
    tight = to_float(cand, "tight c_i (Lemma A2)", agent) * (1.0 + FLOAT_ROUNDING_GUARD)
    return CBound(agent, lemma, tight, ok)


def _round_up(x: Fraction) -> Fraction:
    """x rounded up to 15 significant decimal digits (a short exact rational >= x)."""
    if x <= 0:
        return Fraction(0)
    e = math.floor(math.log10(x.numerator) - math.log10(x.denominator)) - 14
    q = Fraction(10) ** e
    return math.ceil(x / q) * q
