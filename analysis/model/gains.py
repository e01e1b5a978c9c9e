"""Gain conditions and the Lyapunov matrices of Section 4 (eqs. [eq:ui], [eq:Ai_Pi], [eq:Qi_Sigmai]).

The gain inequalities are decided in exact rational arithmetic on the decimal text of the
gains: kd_i > 1/m_i and kp_i < 4/m_i - 4/(kd_i^2 m_i^3).  proofs_check (check ``gains.psd``)
proves that these are exactly the conditions for P_i > 0 and Q_i(g) >= 0 for every bearing
configuration (with equality cases on the boundary).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from enum import StrEnum
from fractions import Fraction

import numpy as np

from ..errors import NumericResolutionError


class Sense(StrEnum):
    """The relation of an :class:`Inequality` (strict: the gain conditions of Section 4 are)."""

    LESS = "<"
    GREATER = ">"


@dataclass(frozen=True)
class Inequality:
    """``lhs sense rhs`` decided exactly; ``margin`` is positive when it holds.

    ``text`` is display only (the numbers in words); ``holds`` and ``margin`` are computed from
    ``lhs``, ``rhs`` and ``sense`` (issue #23: no decision reads the text)."""

    name: str
    text: str
    lhs: Fraction
    rhs: Fraction
    sense: Sense

    def __post_init__(self) -> None:
        object.__setattr__(self, "sense", Sense(self.sense))

    @property
    def margin(self) -> Fraction:
        return self.rhs - self.lhs if self.sense is Sense.LESS else self.lhs - self.rhs

    @property
    def holds(self) -> bool:
        return self.margin > 0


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
    kd_cond = Inequality(
        "kd > 1/m", f"kd = {_f(kd)} > 1/m = {_f(kd_rhs)}", kd, kd_rhs, Sense.GREATER
    )
    bound = kp_bound(kd, m)
    kp_cond = Inequality(
        "kp < 4/m - 4/(kd^2 m^3)",
        f"kp = {_f(kp)} < 4/m - 4/(kd^2 m^3) = {_f(bound)}",
        kp,
        bound,
        Sense.LESS,
    )
    return GainCheck(agent, m, kp, kd, kd_cond, kp_cond)


def _f(x: Fraction) -> str:
    return str(x.numerator) if x.denominator == 1 else f"{float(x):.10g}"


# ----------------------------------------------------------------------------- exact -> float
Real = float | Fraction


def exact(x: Real) -> Fraction:
    """``x`` as an exact Fraction (a float is taken as the binary number it is)."""
    return x if isinstance(x, Fraction) else Fraction(x)


def log10_abs(x: Fraction) -> float:
    """log10 |x| of a nonzero Fraction, finite even where float(x) under- or overflows."""
    n, d = abs(x.numerator), x.denominator
    shift = n.bit_length() - d.bit_length()
    # n/d = 2^shift * (n 2^-shift / d) with the second factor in (1/2, 2)
    mant = Fraction(n, d) / (Fraction(2) ** shift)
    return (shift * math.log(2.0) + math.log(float(mant))) / math.log(10.0)


def to_float(x: Fraction, step: str, agent: int | None = None) -> float:
    """A positive exact quantity as a float of full relative precision, or
    :class:`NumericResolutionError` naming ``step`` when the float cannot hold it (underflow to
    a subnormal or 0, overflow).  Never returns 0.0 or inf for a positive exact value."""
    if x <= 0:
        raise ValueError(f"{step}: to_float needs a positive value, got {x}")
    lg = log10_abs(x)
    if lg < math.log10(sys.float_info.min):
        raise NumericResolutionError(
            step, f"below floating-point resolution (exact value > 0, about 1e{lg:.0f})", agent
        )
    if lg > math.log10(sys.float_info.max) - 1e-9:
        raise NumericResolutionError(step, f"overflows a float (about 1e{lg:.0f})", agent)
    return float(x)


# ----------------------------------------------------------------------------- matrices
def lyapunov_constants_exact(kp: Real, kd: Real, m: int) -> tuple[Fraction, Fraction, Fraction]:
    """(c1, c2, c3) of eq. [eq:Qi_Sigmai] in rational arithmetic (c1 = kd - 1/(kd m^2) cancels
    when kd is near 1/m: the float form loses every digit there)."""
    kp, kd = exact(kp), exact(kd)
    return kd - 1 / (kd * m * m), kp / 2, kp / (kd * m)


def lyapunov_constants(kp: Real, kd: Real, m: int) -> tuple[float, float, float]:
    """(c1, c2, c3) of Q_i written per neighbor as [[c3 pi, c2 pi], [c2 pi, c1 I]] (eq. [eq:Qi_Sigmai]):
    c3 = kp/(kd m), c2 = kp/2, c1 = kd - 1/(kd m^2).  Fraction gains give each constant to full
    relative precision (computed exactly, then rounded once)."""
    if isinstance(kp, Fraction) or isinstance(kd, Fraction):
        c1, c2, c3 = lyapunov_constants_exact(kp, kd, m)
        return float(c1), float(c2), float(c3)
    return kd - 1.0 / (kd * m * m), kp / 2.0, kp / (kd * m)


def p_matrix(kd: float, m: int) -> np.ndarray:
    """P_i = 1/2 [[I, I/(kd m)], [I/(kd m), I]] (eq. [eq:Ai_Pi])."""
    a = 1.0 / (kd * m)
    eye = np.eye(3)
    return 0.5 * np.block([[eye, a * eye], [a * eye, eye]])


def p_eigenvalues_exact(kd: Real, m: int) -> tuple[Fraction, Fraction]:
    """(lambda_1, lambda_2) = ((kd m - 1)/(2 kd m), (kd m + 1)/(2 kd m)) exactly."""
    km = exact(kd) * m
    return (km - 1) / (2 * km), (km + 1) / (2 * km)


def p_eigenvalues(kd: Real, m: int, agent: int | None = None) -> tuple[float, float]:
    """(lambda_1, lambda_2) = (lambda_min(P_i), lambda_max(P_i)) = ((1 - 1/(kd m))/2, (1 + 1/(kd m))/2).

    Computed exactly and rounded once, so lambda_1 keeps its relative precision when kd is within
    1e-12 (or less) of 1/m.  Pass the exact Fraction kd: a float kd already carries a rounding
    error of 1e-16, which is all of lambda_1 when kd m - 1 is that small; when the float kd is
    not > 1/m at all, :class:`NumericResolutionError` names the step (kd > 1/m is decided on the
    exact value by :func:`check_gains`)."""
    lam1, lam2 = p_eigenvalues_exact(kd, m)
    if lam1 <= 0:
        raise NumericResolutionError(
            "lambda_1(P_i) = (1 - 1/(kd m))/2",
            "the float kd passed is not > 1/m (pass the exact kd)",
            agent,
        )
    return to_float(lam1, "lambda_1(P_i) = (1 - 1/(kd m))/2", agent), float(lam2)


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
