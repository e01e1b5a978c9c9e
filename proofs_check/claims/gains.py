"""Section 4: the gain conditions (P_i > 0, Q_i >= 0) and their equivalent forms."""

from __future__ import annotations

from fractions import Fraction

import sympy as sp

from ..core import EV_EXACT, PROVEN, REFUTED, Step
from ..registry import claim
from ..steps import identity, monotone
from ._symbols import coplanar_steps, finish, kd, kp, m, spectral_rule


@claim(
    "gains.psd",
    "Section 4, the gain conditions after [eq:ui]; P_i > 0 in [eq:Ai_Pi], Q_i >= 0 in [eq:Qi_Sigmai]",
    "P_i > 0 iff kd m > 1; Q_i(g) >= 0 for every bearing configuration iff kd m >= 1 and kp <= 4/m - 4/(kd^2 m^3): the paper's strict conditions are sufficient and (up to the boundary) necessary",
    "per eigenvalue s in [0, m] of S: det [[kp s/(kd m), kp s/2],[kp s/2, kd m - 1/(kd m)]] = kp s (1 - 1/(kd m)^2 - kp s/4)",
    "symbolic inequality",
    "kp, kd, m > 0; S = sum of m projections, spec(S) in [0, m], s = m attained by coplanar bearings",
)
def _gains():
    s = sp.Symbol("s", nonnegative=True)
    a = kd * m
    lam = sp.Symbol("lam")
    P2 = sp.Rational(1, 2) * sp.Matrix([[1, 1 / a], [1 / a, 1]])
    claimed = (lam - (1 - 1 / a) / 2) * (lam - (1 + 1 / a) / 2)
    Qs = sp.Matrix([[kp * s / a, kp * s / 2], [kp * s / 2, a - 1 / a]])
    bracket = 1 - 1 / a**2 - kp * s / 4
    # necessity witness, exact: m = 1, kd = 10, kp = bound + 1/100 at s = m
    kdv, mv = Fraction(10), 1
    bound = Fraction(4, mv) - Fraction(4) / (kdv**2 * mv**3)
    kpv = bound + Fraction(1, 100)
    det_w = kpv * mv * (1 - 1 / (kdv * mv) ** 2 - kpv * mv / 4)
    steps = [
        identity(
            "spec(P) = {(1 - 1/(kd m))/2, (1 + 1/(kd m))/2} (so P > 0 iff kd m > 1)",
            sp.Poly(sp.together((lam * sp.eye(2) - P2).det() - claimed), lam).all_coeffs(),
        ),
        identity("det Q_s = kp s (1 - 1/(kd m)^2 - kp s/4)", Qs.det() - kp * s * bracket),
        monotone("the bracket is decreasing in s (worst case s = m)", bracket, s, increasing=False),
        identity(
            "bracket(s = m) * 4/m = 4/m - 4/(kd^2 m^3) - kp",
            sp.expand(bracket.subs(s, m) * 4 / m - (4 / m - 4 / (kd**2 * m**3) - kp)),
        ),
        *coplanar_steps(),
        Step(
            "necessity witness (exact)",
            PROVEN if det_w < 0 else REFUTED,
            EV_EXACT,
            f"m = 1, kd = 10, kp = bound + 1/100 = {kpv}: block det at s = m is {det_w} < 0",
            None if det_w < 0 else {"kp": kpv, "det": det_w},
        ),
    ]
    steps.insert(1, spectral_rule(steps))  # the spectral reduction, on the 2x2-symbol steps
    return finish(
        steps,
        "principal minors of each 2x2 block: kp s/(kd m) >= 0, kd m - 1/(kd m) >= 0 iff kd m >= 1, and the "
        "determinant kp s (bracket) with the bracket decreasing in s, worst at the attained s = m, giving exactly "
        "kp <= 4/m - 4/(kd^2 m^3)",
        data={
            "necessity_witness": {
                "m": mv,
                "kd": float(kdv),
                "kp": float(kpv),
                "block_det": float(det_w),
            }
        },
    )


@claim(
    "gains.equivalence",
    "Section 4 gain conditions vs Lemma A1/A2's hypothesis c1 c3 > c2^2 (used by analysis/model/gains.py and bounds.py)",
    "With c1 = kd - 1/(kd m^2), c2 = kp/2, c3 = kp/(kd m): c1 c3 - c2^2 = (kp/4)(4/m - 4/(kd^2 m^3) - kp), so c1 c3 > c2^2 iff "
    "kp < 4/m - 4/(kd^2 m^3); c1 > 0 iff kd m > 1; and then l_Q = lambda_min([[c3, c2],[c2, c1]]) > 0",
    "c1 c3 - c2^2 = (kp/4)(4/m - 4/(kd^2 m^3) - kp);  c1 = (kd^2 m^2 - 1)/(kd m^2);  l_Q l_max = c1 c3 - c2^2, l_Q + l_max = c1 + c3",
    "symbolic identity",
    "kp, kd, m > 0",
)
def _gains_eq():
    c1, c2, c3 = kd - 1 / (kd * m**2), kp / 2, kp / (kd * m)
    lq = ((c1 + c3) - sp.sqrt((c1 - c3) ** 2 + 4 * c2**2)) / 2
    lmax = ((c1 + c3) + sp.sqrt((c1 - c3) ** 2 + 4 * c2**2)) / 2
    steps = [
        identity(
            "c1 c3 - c2^2 = (kp/4)(4/m - 4/(kd^2 m^3) - kp)",
            sp.expand(c1 * c3 - c2**2 - kp / 4 * (4 / m - 4 / (kd**2 * m**3) - kp)),
            note="kp/4 > 0, so the signs agree",
        ),
        identity(
            "c1 = (kd^2 m^2 - 1)/(kd m^2)", sp.together(c1 - (kd**2 * m**2 - 1) / (kd * m**2))
        ),
        identity("l_Q l_max = c1 c3 - c2^2", sp.expand(lq * lmax - (c1 * c3 - c2**2))),
        identity(
            "l_Q + l_max = c1 + c3",
            sp.expand(lq + lmax - (c1 + c3)),
            note=("with c1 + c3 > 0, the product is > 0 iff both eigenvalues are > 0"),
        ),
    ]
    return finish(
        steps, "the gain condition on kp is exactly c1 c3 > c2^2, i.e. l_Q > 0 (given kd m > 1)"
    )
