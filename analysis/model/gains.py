"""Gain conditions and the Lyapunov matrices of Section 4 (eqs. [eq:ui], [eq:Ai_Pi], [eq:Qi_Sigmai]).

The gain inequalities are decided in exact rational arithmetic on the decimal text of the
gains: kd_i > 1/m_i and kp_i < 4/m_i - 4/(kd_i^2 m_i^3).  proofs_check (check ``gains.psd``)
proves that these are exactly the conditions for P_i > 0 and Q_i(g) >= 0 for every bearing
configuration (with equality cases on the boundary).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np


@dataclass(frozen=True)
class Inequality:
    """``lhs rel rhs`` with an exact margin (positive when satisfied)."""

    name: str
    text: str
    lhs: Fraction
    rhs: Fraction
    holds: bool

    @property
    def margin(self) -> Fraction:
        return self.rhs - self.lhs if "<" in self.text else self.lhs - self.rhs


@dataclass(frozen=True)
class GainCheck:
    agent: int
    m: int
    kp: Fraction
    kd: Fraction
    kd_condition: Inequality
    kp_condition: Inequality

    @property
    def ok(self) -> bool:
        return self.kd_condition.holds and self.kp_condition.holds


def kp_bound(kd: Fraction, m: int) -> Fraction:
    """The upper bound 4/m - 4/(kd^2 m^3) on kp (Section 4, after eq. [eq:ui])."""
    return Fraction(4, m) - Fraction(4) / (kd * kd * m**3)


def check_gains(agent: int, m: int, kp: Fraction, kd: Fraction) -> GainCheck:
    """Decide both gain inequalities exactly."""
    kd_rhs = Fraction(1, m)
    kd_cond = Inequality("kd > 1/m", f"kd = {_f(kd)} > 1/m = {_f(kd_rhs)}", kd, kd_rhs, kd > kd_rhs)
    bound = kp_bound(kd, m)
    kp_cond = Inequality(
        "kp < 4/m - 4/(kd^2 m^3)",
        f"kp = {_f(kp)} < 4/m - 4/(kd^2 m^3) = {_f(bound)}",
        kp,
        bound,
        kp < bound,
    )
    return GainCheck(agent, m, kp, kd, kd_cond, kp_cond)


def _f(x: Fraction) -> str:
    return str(x.numerator) if x.denominator == 1 else f"{float(x):.10g}"


# ----------------------------------------------------------------------------- matrices
def lyapunov_constants(kp: float, kd: float, m: int) -> tuple[float, float, float]:
    """(c1, c2, c3) of Q_i written per neighbor as [[c3 pi, c2 pi], [c2 pi, c1 I]] (eq. [eq:Qi_Sigmai]):
    c3 = kp/(kd m), c2 = kp/2, c1 = kd - 1/(kd m^2)."""
    return kd - 1.0 / (kd * m * m), kp / 2.0, kp / (kd * m)


def p_matrix(kd: float, m: int) -> np.ndarray:
    """P_i = 1/2 [[I, I/(kd m)], [I/(kd m), I]] (eq. [eq:Ai_Pi])."""
    a = 1.0 / (kd * m)
    eye = np.eye(3)
    return 0.5 * np.block([[eye, a * eye], [a * eye, eye]])


def p_eigenvalues(kd: float, m: int) -> tuple[float, float]:
    """(lambda_1, lambda_2) = (lambda_min(P_i), lambda_max(P_i)) = ((1 - 1/(kd m))/2, (1 + 1/(kd m))/2)."""
    a = 1.0 / (kd * m)
    return 0.5 * (1.0 - a), 0.5 * (1.0 + a)


def a_matrix(kp: float, kd: float, s_sum: np.ndarray) -> np.ndarray:
    """A_i(g_i) = [[0, -I], [kp S, kd m I]] with S = sum_l pi_{g_il} (eq. [eq:Ai_Pi]); m is read
    from the trace of S (trace pi = 2).  Accepts a stack ``(..., 3, 3)`` of S matrices."""
    s_sum = np.asarray(s_sum, dtype=float)
    m = np.rint(np.trace(s_sum, axis1=-2, axis2=-1) / 2.0)
    eye = np.broadcast_to(np.eye(3), s_sum.shape)
    zero = np.zeros_like(s_sum)
    top = np.concatenate([zero, -eye], axis=-1)
    bottom = np.concatenate([kp * s_sum, (kd * m)[..., None, None] * eye], axis=-1)
    return np.concatenate([top, bottom], axis=-2)


def q_matrix(kp: float, kd: float, s_sum: np.ndarray, m: int) -> np.ndarray:
    """Q_i(g_i) = [[kp/(kd m) S, kp/2 S], [kp/2 S, m (kd - 1/(kd m^2)) I]] (eq. [eq:Qi_Sigmai])."""
    c1, c2, c3 = lyapunov_constants(kp, kd, m)
    eye = np.eye(3)
    return np.block([[c3 * s_sum, c2 * s_sum], [c2 * s_sum, m * c1 * eye]])
