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
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from .gains import lyapunov_constants, p_eigenvalues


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


def lambda_pair(kp: float, kd: float, m: int) -> tuple[float, float]:
    """(lambda_M, lambda_min(M)) for the constants of follower with gains kp, kd and m neighbors."""
    c1, c2, c3 = lyapunov_constants(kp, kd, m)
    lam_M = (c1 * c3 - c2 * c2) / (c1 + c3)
    lam_min = 0.5 * ((c1 + c3) - math.sqrt((c1 - c3) ** 2 + 4 * c2 * c2))
    return lam_M, lam_min


def gamma_bound(
    agent: int, kp: float, kd: float, m: int, x0_norm: float, dist_ranges: list[tuple[float, float]]
) -> Gamma:
    """gamma_i from the initial error norm and the range of ||p_il*(t)|| over each neighbor l."""
    lam1, lam2 = p_eigenvalues(kd, m)
    r = math.sqrt(lam2 / lam1) * x0_norm
    a_paper = min(dmin * dmin / (r + dmax) ** 2 for dmin, dmax in dist_ranges)
    a_tight = min((dmin / (dmin + r)) ** 2 for dmin, _ in dist_ranges)
    lam_M, lam_min = lambda_pair(kp, kd, m)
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


def c_bound(agent: int, kp: Fraction, kd: Fraction, m: int) -> CBound:
    """c_i: the corrected lemma's value and the tight one (exact re-check)."""
    kpf, kdf = float(kp), float(kd)
    c1, c2, c3 = lyapunov_constants(kpf, kdf, m)
    c4, c5 = kpf, kdf * m
    l_Q = float(np.linalg.eigvalsh(np.array([[c3, c2], [c2, c1]]))[0])
    l_A = float(np.linalg.eigvalsh(np.array([[c4 * c4, c5 * c4], [c5 * c4, c5 * c5 + 1]]))[-1])
    lemma = m * l_A / l_Q if l_Q > 0 else math.inf
    Qm, Wm = _pencil(kp, kd, m, Fraction(m))
    Qf = np.array(Qm, dtype=float)
    Wf = np.array(Wm, dtype=float)
    # largest generalised eigenvalue of (W, Q) at s = m: c Q - W >= 0 iff c >= it
    L = np.linalg.cholesky(Qf)
    Li = np.linalg.inv(L)
    c_float = float(np.linalg.eigvalsh(Li @ Wf @ Li.T)[-1])
    Q0, W0 = _pencil(kp, kd, m, Fraction(0))
    c_float = max(c_float, float(W0[1][1] / Q0[1][1]))
    # round up to a rational and verify exactly at s = m and s = 0 (sufficient by lemmaA2.tight_c)
    ok = False
    for rel in (1e-12, 1e-9, 1e-6):
        cand = Fraction(c_float * (1 + rel)).limit_denominator(10**12)
        if cand < c_float:
            cand += Fraction(1, 10**12)
        if _psd2_exact(cand, Qm, Wm) and _psd2_exact(cand, Q0, W0):
            ok = True
            break
    return CBound(agent, lemma, float(cand), ok)
