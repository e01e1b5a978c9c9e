"""The appendix's Lemmas A1 [lem:Matirx PE] and A2 [lem:c] as printed, once their proofs are
corrected (issue #28): which part of each statement survives, with exact counterexamples for the
parts that do not."""

from __future__ import annotations

import sympy as sp

from ..core import (
    EV_COUNTEREXAMPLE,
    EV_EXACT,
    EV_SIGN,
    PROVEN,
    REFUTED,
    UNDECIDED,
    Domain,
    Step,
    blocks,
    proj,
    unit_vector,
)
from ..registry import claim
from ..steps import cites, given, identity, matrix_eq, psd_rational, rule
from ._symbols import I3, Z3, a2_matrices, finish

# the cited claims' modules (imported so that the proofs cache keys these claims on their sources)
from .lemmaA1 import _a1_statement as _lemmaA1_dep  # noqa: F401
from .lemmaA2 import _a2_hyp as _lemmaA2_dep  # noqa: F401
from .preliminaries import _remark as _preliminaries_dep  # noqa: F401


def a1_printed_counterexample(*, decay: sp.Expr | None = None) -> Step:
    """Lemma A1 with exactly its printed hypotheses: x1 = e1 (bounded, nonzero), x1*(t) = e2/(1 + t)
    (bounded, nonzero, y1* = e2 well defined), x2 = x2*; Gamma and Sigma of the Lemma evaluated here
    as functions of t.  For every gamma > 0 the inequality fails at t = c3/gamma (exact sign of the
    gap for a symbolic gamma) and at gamma = 1/10, t = 10 (exact rationals).  ``decay`` replaces
    x1*(t) (a test mutation: a non-vanishing x1* gives no counterexample)."""
    c1, c2, c3 = sp.Integer(1), sp.Rational(1, 2), sp.Integer(1)
    t = sp.Symbol("t", nonnegative=True)
    gam = sp.Symbol("gamma", positive=True)
    e1, e2 = sp.Matrix([1, 0, 0]), sp.Matrix([0, 1, 0])
    x1 = e1
    x1s = e2 / (1 + t) if decay is None else decay * e2
    y1 = x1 / sp.sqrt((x1.T * x1)[0])
    y1s = sp.Matrix([sp.cancel(v) for v in x1s / sp.sqrt(sp.factor((x1s.T * x1s)[0]))])
    Gamma = blocks(c3 * proj(y1), c2 * proj(y1), c2 * proj(y1), c1 * I3)
    Sigma = blocks(proj(y1s), Z3, Z3, I3)
    xt = sp.Matrix([*(x1 - x1s), 0, 0, 0])  # x~2 = x2 - x2* = 0
    lhs = sp.cancel((xt.T * Gamma * xt)[0])
    form = sp.cancel((xt.T * Sigma * xt)[0])
    gap = sp.factor(
        sp.cancel(gam * form - lhs).subs(t, c3 / gam)
    )  # gamma x^T Sigma x - x^T Gamma x
    g0, t0 = sp.Rational(1, 10), sp.Integer(10)
    l0, r0 = lhs.subs(t, t0), g0 * form.subs(t, t0)
    hyp = c1 * c3 > c2**2 > 0 and c1 > 0 and c2 > 0 and c3 > 0
    wrong = bool(hyp and gap.is_positive and l0 < r0)
    return Step(
        "the printed hypotheses admit inf_t ||x1*(t)|| = 0: x1 = e1, x1*(t) = e2/(1 + t), x2 = x2*, "
        "c1 = 1, c2 = 1/2, c3 = 1 (c1 c3 > c2^2 > 1/8): no gamma > 0",
        REFUTED if wrong else UNDECIDED,
        EV_COUNTEREXAMPLE,
        f"from the Lemma's Gamma and Sigma: x^T Gamma x = {lhs}, x^T Sigma x = {form}; at t = c3/gamma, "
        f"gamma x^T Sigma x - x^T Gamma x = {gap} ({'> 0 for every gamma > 0' if gap.is_positive else 'sign not inferred'}"
        f", sign inference); at gamma = {g0}, t = {t0}: {l0} < {r0}"
        + ("" if wrong else "; no counterexample"),
        {
            "c1": c1,
            "c2": c2,
            "c3": c3,
            **{f"x1_{k + 1}": x1[k] for k in range(3)},
            **{f"x1_star_{k + 1}": x1s[k].subs(t, t0) for k in range(3)},  # x1*(t) at t = t0
            "gamma": g0,
            "t": t0,
            "lhs_xGammax": l0,
            "rhs_gamma_xSigmax": r0,
        }
        if wrong
        else None,
    )


def a1_alpha_steps() -> list[Step]:
    """alpha(t) = ||x1*(t)||/||x1(t)|| >= d_min/X with d_min = inf ||x1*|| > 0, X = sup ||x1|| < oo."""
    dmin, n = sp.symbols("d_min n", positive=True)
    u, v = sp.symbols("u v", nonnegative=True)  # ||x1*(t)|| = d_min + u, X = ||x1(t)|| + v
    num = dmin * v + u * n + u * v
    split = identity(
        "alpha - d_min/X = (d_min v + u n + u v)/(n (n + v)), ||x1*(t)|| = d_min + u, ||x1(t)|| = n, X = n + v",
        (dmin + u) / n - dmin / (n + v) - num / (n * (n + v)),
        Domain(positive=[dmin, n], real=[u, v], ranges={u: (0.0, 3.0), v: (0.0, 3.0)}),
    )
    sign = Step(
        "the difference is >= 0: alpha(t) >= alpha_min = d_min/X > 0",
        PROVEN if num.is_nonnegative and (n * (n + v)).is_positive else UNDECIDED,
        EV_SIGN,
        f"numerator {num} >= 0 and denominator n (n + v) > 0 (sign inference: d_min, n > 0, u, v >= 0)",
    )
    return [split, sign]


@claim(
    "lemmaA1.as_printed",
    "Lemma A1 [lem:Matirx PE], statement with its printed hypotheses",
    "For bounded x1(t), x1*(t) in R^3 minus {0} and bounded x2, x2*, with c1 c3 > c2^2 > eps1 > 0, there is a positive "
    "constant gamma with x~^T Gamma(t) x~ >= gamma x~^T Sigma(t) x~ for all t",
    "x~ = (x1 - x1*, x2 - x2*), Gamma = [[c3 pi_y1, c2 pi_y1],[c2 pi_y1, c1 I]], Sigma = blkdiag(pi_y1*, I), "
    "y1 = x1/||x1||, y1* = x1*/||x1*||",
    "symbolic inequality",
    "only the Lemma's printed hypotheses (no lower bound on ||x1*(t)||)",
)
def _a1_printed():
    cex = a1_printed_counterexample()
    h_inf = given(
        "added hypothesis: inf_t ||x1*(t)|| = d_min > 0",
        "inf_t ||x1*(t)|| = d_min > 0 (presupposed by the proof's own bound gamma >= lambda_M min ||x1*(t)||^2/"
        "max(...)^2 > 0), and X = sup_t ||x1(t)|| < oo (printed: x1 bounded)",
        role="correction",
    )
    alpha = a1_alpha_steps()
    alpha = [
        Step(s.name, s.status, s.evidence, s.detail, s.counterexample, "correction", s.certificate)
        for s in alpha
    ]
    steps = [
        cex,
        h_inf,
        *alpha,
        cites(
            "then Lemma A1's conclusion holds with gamma = lambda_M min(1, alpha_min^2) > 0",
            "lemmaA1.statement",
            role="correction",
            uses="alpha(t) >= alpha_min > 0, the step above",
        ),
        cites(
            "in the paper's use (Lemma 2, similarity motions) ||p_21*(t)|| = s ||p_21*(0)|| > 0: the added hypothesis "
            "holds for a constant scale s",
            "remark.similarity_bearings",
            role="correction",
        ),
    ]
    return finish(
        steps,
        "with x1*(t) = e2/(1 + t) -> 0 the ratio x^T Gamma x / x^T Sigma x = c3/(1 + t)^2 tends to 0, so no gamma > 0 "
        "works: the printed hypotheses (x1* bounded and nonzero) do not bound alpha(t) = ||x1*||/||x1|| away from 0, and "
        "the proof's own bound min ||x1*||^2/max(...)^2 is 0 here. The Lemma holds once inf_t ||x1*(t)|| > 0 is added",
        correction="add inf_t ||x1*(t)|| > 0: with X = sup ||x1|| < oo, alpha(t) >= inf ||x1*||/X > 0 and gamma = "
        "lambda_M min(1, alpha_min^2) > 0 (lemmaA1.statement)",
    )


# ---- Lemma A2 ------------------------------------------------------------------------------------
C = sp.symbols("c1:6", positive=True)
PAPER_M1 = {  # the paper's gains kp = 3, kd = 10 at m = 1 (eq. [eq:Qi_Sigmai], [eq:Ai_Pi])
    "c1": sp.Rational(99, 10),  # kd - 1/(kd m^2)
    "c2": sp.Rational(3, 2),  # kp/2
    "c3": sp.Rational(3, 10),  # kp/(kd m)
    "c4": sp.Integer(3),  # kp
    "c5": sp.Integer(10),  # kd m
}


def a2_necessity_steps(*, sign: int = 1) -> list[Step]:
    """c1 c3 <= c2^2 (c1 = (c2^2 - g)/c3, g >= 0), m equal bearings y_j = e3 (S = m pi_e3), x = (c2 e1, -c3 e1):
    x^T (c Q - A^T A) x = -c m c3 g - (m c2 c4 - c3 c5)^2 - c3^2 < 0 for every c > 0.  ``sign = -1`` is a
    test mutation (the claimed value with the wrong sign)."""
    c1, c2, c3, c4, c5 = C
    g = sp.Symbol("g", nonnegative=True)
    c, mm = sp.symbols("c m", positive=True)
    S = mm * proj((0, 0, 1))
    A, Q, _H, _D = a2_matrices(S, mm, (c2**2 - g) / c3, c2, c3, c4, c5)
    x = sp.Matrix([c2, 0, 0, -c3, 0, 0])
    claimed = sign * (-c * mm * c3 * g - (mm * c2 * c4 - c3 * c5) ** 2 - c3**2)
    val = identity(
        "c1 c3 = c2^2 - g (g >= 0), m equal bearings (S = m pi_e3), x = (c2 e1, -c3 e1): "
        "x^T (c Q - A^T A) x = -c m c3 g - (m c2 c4 - c3 c5)^2 - c3^2",
        (x.T * (c * Q - A.T * A) * x)[0] - claimed,
        Domain(positive=[c, mm, c2, c3, c4, c5], ranges={g: (0.0, 3.0)}, real=[g]),
    )
    neg = Step(
        "that value is < 0 for every c > 0: no c works when c1 c3 <= c2^2 (necessity)",
        PROVEN if claimed.is_negative else UNDECIDED,
        EV_SIGN,
        f"sign inference on {claimed} (c, m, c3 > 0, g >= 0)",
    )
    return [val, neg]


def a2_not_needed_steps(c_value: int = 1000) -> list[Step]:
    """The printed hypothesis c3 c5 > c4^2 is not needed: at the paper's gains (m = 1) it fails, yet
    c Q - A^T A >= 0 for every bearing at c = ``c_value``: in the eigenbasis of pi_y it is the 2x2
    symbol W(s) at s in {0, 1}, each PSD by exact LDL^T."""
    y = unit_vector("y")
    c, s = sp.symbols("c s", positive=True)
    c1, c2, c3, c4, c5 = C
    c_value = sp.Integer(c_value)
    A, Q, _H, _D = a2_matrices(proj(y), 1, c1, c2, c3, c4, c5)
    P = proj(y)
    poly = blocks(
        c * c3 * P - c4**2 * P * P,
        (c * c2 - c4 * c5) * P,
        (c * c2 - c4 * c5) * P,
        (c * c1 - 1 - c5**2) * I3,
    )
    form = matrix_eq(
        "m = 1: c Q - A^T A = [[c c3 pi - c4^2 pi^2, (c c2 - c4 c5) pi], [., (c c1 - 1 - c5^2) I]]: a polynomial "
        "in pi with symbol W(s) = [[s (c c3 - c4^2 s), s (c c2 - c4 c5)], [., c c1 - 1 - c5^2]]",
        c * Q - A.T * A,
        poly,
        Domain(unit_vectors=[y], positive=[c, *C]),
    )
    k = PAPER_M1
    printed = k["c3"] * k["c5"] > k["c4"] ** 2
    fails = Step(
        "at the paper's gains (kp = 3, kd = 10, m = 1) the printed hypothesis c3 c5 > c4^2 fails",
        PROVEN if not printed else UNDECIDED,
        EV_EXACT,
        f"c3 c5 = {k['c3'] * k['c5']}, c4^2 = {k['c4'] ** 2} (exact rationals)",
    )
    W = sp.Matrix(
        [
            [s * (c * c3 - c4**2 * s), s * (c * c2 - c4 * c5)],
            [s * (c * c2 - c4 * c5), c * c1 - 1 - c5**2],
        ]
    )
    subs = {c: c_value, **{C[i]: k[f"c{i + 1}"] for i in range(5)}}
    psd = [
        psd_rational(f"W(s = {sv}) >= 0 at c = {c_value}", W.subs({**subs, s: sv}), what="W")
        for sv in (0, 1)
    ]
    return [
        form,
        fails,
        *psd,
        rule(
            f"c Q - A^T A >= 0 for every bearing y at c = {c_value}, although c3 c5 <= c4^2",
            "spectral-blocks",
            [form, *psd],
            "S = pi_y has the eigenvalues 0 and 1 only (pi^2 = pi, proj.identities)",
        ),
    ]


@claim(
    "lemmaA2.statement",
    "Lemma A2 [lem:c], statement (as used by Theorem 3 condition 2: some c > 0 with c Q - A^T A >= 0)",
    "The Lemma's conclusion (there is c > 0 with c Q - A^T A >= 0 for all y_i in S^2) survives the corrected proof "
    "exactly under c1 c3 > c2^2: sufficient (c = m l_A/l_Q, lemmaA2.hypothesis's correction) and necessary (for "
    "m equal bearings and any c); the printed hypothesis c3 c5 > c4^2 is neither sufficient (lemmaA2.hypothesis) "
    "nor needed (the paper's gains violate it and c = 1000 works)",
    "c1 c3 <= c2^2: x^T (c Q - A^T A) x = -c m c3 (c2^2 - c1 c3) - (m c2 c4 - c3 c5)^2 - c3^2 < 0 at x = (c2 e1, -c3 e1)",
    "symbolic inequality",
    "c1..c5 > 0, m >= 1, y_i in S^2 (allowed to coincide); necessity for m equal bearings",
)
def _a2_statement():
    steps = [
        cites(
            "sufficient: c1 c3 > c2^2 gives c Q - A^T A >= 0 for c >= m l_A/l_Q",
            "lemmaA2.hypothesis",
            uses="its correction, with A^T A = K D K (lemmaA2.factorisations' correction)",
        ),
        cites("A^T A = K D K <= l_A K^2 (the corrected factorisation)", "lemmaA2.factorisations"),
        *a2_necessity_steps(),
        *a2_not_needed_steps(),
    ]
    return finish(
        steps,
        "Lemma A2's conclusion holds if and only if c1 c3 > c2^2 (for bearings that may coincide); its printed "
        "hypothesis c3 c5 > c4^2 plays no role: it neither implies the conclusion nor is implied by it",
    )
