"""Lemma 2 [lem:2agent]: the first follower."""

from __future__ import annotations

import sympy as sp

from ..core import EV_COUNTEREXAMPLE, EV_SIGN, PROVEN, REFUTED, UNDECIDED, Domain, Step
from ..registry import claim
from ..steps import identity, monotone
from ._symbols import finish, kd, kp, lambda_M, m


@claim(
    "lemma2.gamma2",
    "Lemma 2 [lem:2agent], the closed form of gamma_2 in its proof",
    "gamma_2 = kp (kd - kp kd^2/4 - 1) / (kd (kp + kd - 1)) min alpha_2^2 > 0",
    "gamma_2 / min alpha^2 should equal lambda_M(c1, c2, c3) with m = 1",
    "symbolic identity",
    "m = 1, kd > 1, kp < 4 - 4/kd^2",
)
def _lemma2():
    c1, c2, c3 = kd - 1 / kd, kp / 2, kp / kd
    lam = sp.together(lambda_M(c1, c2, c3))
    paper = kp * (kd - kp * kd**2 / 4 - 1) / (kd * (kp + kd - 1))
    corrected = kp * (kd**2 - 1 - kp * kd**2 / 4) / (kd * (kp + kd**2 - 1))
    d = Domain(
        positive=[kp, kd],
        ranges={kd: (1.05, 20.0), kp: (0.05, 3.9)},
        accept=lambda p: p[kp] < 4 - 4 / p[kd] ** 2,
    )
    at = {kp: 3, kd: 10}
    at_paper, at_true = paper.subs(at), lam.subs(at)  # exact rationals
    # the claim says gamma_2 > 0: it is refuted by the printed factor's sign, not by its
    # differing from lambda_M (a smaller positive value would be a valid, conservative bound)
    wrong = at_paper <= 0
    rel = "<=" if wrong else ">"
    e = sp.Symbol("e", positive=True)  # kd = 1 + e
    gap = kp**2 * (kd - 1) * (4 + kd**2) / (4 * (kp + kd**2 - 1) * (kp + kd - 1))
    gap_pos = sp.factor(gap.subs(kd, 1 + e)).is_positive is True
    steps = [
        Step(
            "printed factor at the paper's own gains kp = 3, kd = 10 (exact): its sign",
            REFUTED if wrong else UNDECIDED,
            EV_COUNTEREXAMPLE,
            f"printed factor = {at_paper} = {float(at_paper):.6g} {rel} 0 (gamma_2 > 0 claimed), "
            f"lambda_M = {at_true} = {float(at_true):.6g}",
            {"kp": 3, "kd": 10, "paper_value": at_paper, "lambda_M": at_true} if wrong else None,
        ),
        identity(
            "lambda_M(c1, c2, c3) = corrected closed form", lam - corrected, d, role="correction"
        ),
        identity(
            "lambda_M - printed = kp^2 (kd - 1)(4 + kd^2) / (4 (kp + kd^2 - 1)(kp + kd - 1))",
            lam - paper - gap,
            d,
            role="correction",
        ),
        Step(
            "the printed formula is a valid (smaller) bound wherever it is positive: "
            "lambda_M - printed > 0 for kd > 1, kp > 0",
            PROVEN if gap_pos else UNDECIDED,
            EV_SIGN,
            f"with kd = 1 + e: {sp.factor(gap.subs(kd, 1 + e))}, e, kp > 0: "
            + ("positive" if gap_pos else "sign not inferred"),
            role="correction",
        ),
    ]
    return finish(
        steps,
        f"At the paper's own gains kp = 3, kd = 10 the printed factor is {at_paper} "
        f"{rel} 0 (contradicting gamma_2 > 0) while lambda_M = {at_true} = {float(at_true):.6g}; "
        "the printed formula is below lambda_M for every kd > 1, so it is a valid (conservative) "
        "bound wherever it is positive, and the erratum is its sign at the paper's own gains",
        correction="gamma_2 = kp (kd^2 - 1 - kp kd^2/4) / (kd (kp + kd^2 - 1)) * min(1, min alpha_2^2) "
        "(= lambda_M(c1, c2, c3) min(1, min alpha^2); see lemmaA1.gamma for the min(1, .))",
    )


def _chain_steps() -> list[Step]:
    """L non-increasing, the norm chain, the triangle inequality and the min/max glue, each checked."""
    from ..core import proj, unit_vector
    from ..steps import rule
    from ._symbols import lyapunov_identity, lyapunov_matrices

    # L' = -x^T Q x along x' = -A x (m = 1: the first follower) and Q >= 0 by a sum of squares
    y = unit_vector("y")
    A, P, Q = lyapunov_matrices(1, proj(y))
    dom = Domain(unit_vectors=[y], positive=[kp, kd])
    lyap = Step(
        "L' = -x^T Q x along x' = -A x (A^T P + P A = Q, m = 1)",
        *_first(lyapunov_identity(Q, A, P, dom)),
    )
    c1, c2, c3 = kd - 1 / kd, kp / 2, kp / kd
    x = sp.Matrix(sp.symbols("x1:7", real=True))
    x1, x2 = x[:3, :], x[3:, :]
    px1 = proj(y) * x1
    sos = ((px1 + c2 / c3 * x2).T * (px1 + c2 / c3 * x2))[0]
    q_sos = identity(
        "Q >= 0: x^T Q x = c3 |pi x1 + (c2/c3) x2|^2 + (c1 c3 - c2^2)/c3 |x2|^2, c1 c3 - c2^2 = "
        "kp (1 - 1/kd^2 - kp/4) >= 0 under the gain condition",
        (x.T * Q * x)[0] - (c3 * sos + (c1 * c3 - c2**2) / c3 * (x2.T * x2)[0]),
        Domain(unit_vectors=[y], positive=[kp, kd], real=list(x)),
    )
    mono = rule(
        "L(t) <= L(0): L is non-increasing", "monotone-from-derivative", [lyap, q_sos],
        "L(t) = x(t)^T P x(t), L' = -x^T Q x <= 0",
    )
    l1, l2, X0, Xt, L0, Lt = sp.symbols("lambda_1 lambda_2 X0 Xt L0 Lt", positive=True)
    chain = identity(
        "the chain: (lambda_2/lambda_1) ||x(0)||^2 - ||x(t)||^2 = [lambda_2 ||x(0)||^2 - L(0)]/lambda_1 + "
        "[L(0) - L(t)]/lambda_1 + [L(t) - lambda_1 ||x(t)||^2]/lambda_1, each bracket >= 0",
        l2 * X0 / l1 - Xt - ((l2 * X0 - L0) + (L0 - Lt) + (Lt - l1 * Xt)) / l1,
        Domain(positive=[l1, l2, X0, Xt, L0, Lt]),
        note="brackets: the two quadratic-form bounds above and L(t) <= L(0)",
    )
    a_, b_ = sp.Matrix(sp.symbols("a1:4", real=True)), sp.Matrix(sp.symbols("b1:4", real=True))
    ab = a_.cross(b_)
    na, nb = sp.symbols("na nb", positive=True)  # |a|, |b|
    tri = identity(
        "triangle inequality ||p|| <= ||p*|| + ||p~||: (|a| + |b|)^2 - |a + b|^2 = 2 (|a||b| - a^T b) and "
        "|a|^2 |b|^2 - (a^T b)^2 = |a x b|^2 >= 0 (Lagrange)",
        [
            ((a_.T * a_)[0] * (b_.T * b_)[0] - (a_.T * b_)[0] ** 2) - (ab.T * ab)[0],
            (na + nb) ** 2 - (na**2 + 2 * (a_.T * b_)[0] + nb**2) - 2 * (na * nb - (a_.T * b_)[0]),
        ],
        Domain(real=[*a_, *b_], positive=[na, nb]),
    )
    dmin, u, v, r = sp.symbols("dmin u v r", positive=True)
    d = dmin + u  # ||p*(t)|| >= min ||p*||
    dmax = d + v  # max ||p*|| >= ||p*(t)||
    glue = sp.factor(sp.together(d / (d + r) - dmin / (dmax + r)))
    last = Step(
        "the printed bound is below it: ||p*||/(||p*|| + r) >= min||p*||/(max||p*|| + r)",
        PROVEN if glue.is_positive else UNDECIDED,
        EV_SIGN,
        f"with ||p*|| = min + u, max = ||p*|| + v (u, v > 0): the difference is {glue}",
    )
    return [lyap, q_sos, mono, chain, tri, last]


def _first(res: tuple) -> tuple:
    from ..core import EV_IDENTITY

    st, cex, det = res
    return st, EV_IDENTITY, det, cex


@claim(
    "lemma2.alpha_bound",
    "Lemma 2 [lem:2agent], the bound on min alpha_2^2",
    "min alpha_2^2 >= min ||p21*||^2 / (sqrt(lambda_max(P)/lambda_min(P)) ||x~(0)|| + max ||p21*||)^2",
    "lambda_1 ||x||^2 <= x^T P x <= lambda_2 ||x||^2 and L decreasing => ||p~(t)|| <= sqrt(lambda_2/lambda_1) ||x~(0)||; "
    "||p|| <= ||p*|| + ||p~||",
    "symbolic inequality",
    "kd m > 1 (P > 0), Q >= 0 (L non-increasing)",
)
def _alpha():
    a = kd * m
    lam1, lam2 = (1 - 1 / a) / 2, (1 + 1 / a) / 2
    x = sp.symbols("x1:3", real=True)
    quad = sp.Rational(1, 2) * (x[0] ** 2 + 2 * x[0] * x[1] / a + x[1] ** 2)
    dd, r = sp.symbols("d r", positive=True)
    steps = [
        identity(
            "x^T P x - lambda_1 ||x||^2 = (p + v)^2/(2 kd m) >= 0 (per coordinate)",
            sp.expand(quad - lam1 * (x[0] ** 2 + x[1] ** 2) - (x[0] + x[1]) ** 2 / (2 * a)),
        ),
        identity(
            "lambda_2 ||x||^2 - x^T P x = (p - v)^2/(2 kd m) >= 0 (per coordinate)",
            sp.expand(lam2 * (x[0] ** 2 + x[1] ** 2) - quad - (x[0] - x[1]) ** 2 / (2 * a)),
        ),
        monotone("d/(d + r) is increasing in d (used with d = ||p*||)", dd / (dd + r), dd),
        *_chain_steps(),
    ]
    return finish(steps, "the two quadratic-form bounds and the monotonicity are machine-checked")


_ = (PROVEN,)
