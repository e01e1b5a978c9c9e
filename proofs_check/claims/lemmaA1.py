"""Lemma A1 [lem:Matirx PE] (appendix): Gamma >= gamma Sigma on the manifold pi_y x1 = 0."""

from __future__ import annotations

import sympy as sp

from ..core import (
    EV_COUNTEREXAMPLE,
    EV_LDL,
    EV_MINORS,
    EV_SIGN,
    PROVEN,
    REFUTED,
    UNDECIDED,
    Domain,
    Step,
    blocks,
    proj,
    skew,
    unit_vector,
)
from ..registry import claim
from ..steps import identity, matrix_eq, psd_rational, rule
from ._symbols import I3, Z3, finish, lambda_M, sym3


def _gamma_prime(al, c1, c2, c3, y, ys):
    return blocks(
        al**2 * c3 * proj(ys), -al * c2 * skew(ys) * skew(y), -al * c2 * skew(y) * skew(ys), c1 * I3
    )


def manifold_identity_step(name: str = "x^T Gamma x = x^T Gamma' x where pi_y1 x1 = 0") -> Step:
    y, ys = unit_vector("y"), unit_vector("z")
    r, rs, c1, c2, c3 = sp.symbols("r rs c1 c2 c3", positive=True)
    x2 = sp.Matrix(sp.symbols("w1:4", real=True))
    x1t = r * sp.Matrix(y) - rs * sp.Matrix(ys)
    xt = sp.Matrix([*x1t, *x2])
    G = blocks(c3 * proj(y), c2 * proj(y), c2 * proj(y), c1 * I3)
    Gp = _gamma_prime(rs / r, c1, c2, c3, y, ys)
    d = Domain(unit_vectors=[y, ys], positive=[r, rs, c1, c2, c3], real=list(x2))
    return identity(
        name, (xt.T * (G - Gp) * xt)[0], d, note="uses y1*^T pi_y1 y1* = y1^T pi_y1* y1"
    )


@claim(
    "lemmaA1.identity",
    "Lemma A1 [lem:Matirx PE], proof",
    "x^T Gamma x = x^T Gamma' x on the set where pi_{y1} x1 = 0",
    "Gamma = [[c3 pi_y1, c2 pi_y1],[c2 pi_y1, c1 I]], Gamma' = [[alpha^2 c3 pi_y1*, -alpha c2 [y1*]x[y1]x],[-alpha c2 [y1]x[y1*]x, c1 I]]",
    "symbolic identity",
    "x1 = r y1, x1* = r* y1*, y1, y1* in S^2, r, r* > 0, alpha = r*/r; x~2 arbitrary",
)
def _a1_identity():
    return finish([manifold_identity_step()], "the quadratic forms agree on the manifold")


@claim(
    "lemmaA1.factorisation",
    "Lemma A1 [lem:Matirx PE], proof",
    "Gamma' = S^T Lambda M Lambda S",
    "S = blkdiag([y1*]x, I), Lambda = blkdiag(alpha I, I), M = [[c3 I, c2 [y1]x],[-c2 [y1]x, c1 I]]",
    "symbolic identity",
    "y1, y1* in S^2",
)
def _a1_fact():
    y, ys = unit_vector("y"), unit_vector("z")
    al, c1, c2, c3 = sp.symbols("alpha c1 c2 c3", positive=True)
    S = blocks(skew(ys), Z3, Z3, I3)
    L = blocks(al * I3, Z3, Z3, I3)
    M = blocks(c3 * I3, c2 * skew(y), -c2 * skew(y), c1 * I3)
    d = Domain(unit_vectors=[y, ys], positive=[al, c1, c2, c3])
    return finish(
        [
            matrix_eq(
                "Gamma' = S^T Lambda M Lambda S",
                S.T * L * M * L * S,
                _gamma_prime(al, c1, c2, c3, y, ys),
                d,
            )
        ],
        "factorisation holds entrywise modulo |y1| = |y1*| = 1",
    )


@claim(
    "lemmaA1.lambda_M",
    "Lemma A1 [lem:Matirx PE], proof",
    "M >= lambda_M I with lambda_M = (c3 c1 - c2^2)/(c3 + c1) when c1 c3 > c2^2; the tight value is lambda_min(M) = ((c1+c3) - sqrt((c1-c3)^2 + 4 c2^2))/2 >= lambda_M",
    "Schur complement of M - l I: (c1 - l) I - c2^2/(c3 - l) pi_y = det/(c3 - l) pi_y + (c1 - l) y y^T; at l = lambda_M, det = lambda_M^2",
    "symbolic inequality",
    "c1, c2, c3 > 0, c1 c3 > c2^2; y1 in S^2",
)
def _a1_lambda():
    c1, c2, c3 = sp.symbols("c1 c2 c3", positive=True)
    g = sp.Symbol("g", positive=True)  # g = c1 c3 - c2^2 > 0: substitute c1 = (g + c2^2)/c3
    lm = lambda_M(c1, c2, c3)
    det2 = sp.Matrix([[c3 - lm, c2], [c2, c1 - lm]]).det()
    y = unit_vector("y")
    K = skew(y)
    yy = sp.Matrix(y) * sp.Matrix(y).T
    l = sp.Symbol("l", real=True)
    schur = (c1 - l) * I3 - c2**2 / (c3 - l) * (K.T * K)
    split = (((c3 - l) * (c1 - l) - c2**2) / (c3 - l)) * proj(y) + (c1 - l) * yy
    minors = [
        sp.factor(sp.together((c3 - lm).subs(c1, (g + c2**2) / c3))),
        sp.factor(sp.together((c1 - lm).subs(c1, (g + c2**2) / c3))),
        sp.factor(sp.together(lm.subs(c1, (g + c2**2) / c3))),
    ]
    ok = all(e.is_positive for e in minors)
    tight = ((c1 + c3) - sp.sqrt((c1 - c3) ** 2 + 4 * c2**2)) / 2
    big = ((c1 + c3) + sp.sqrt((c1 - c3) ** 2 + 4 * c2**2)) / 2
    rr = sp.sqrt((c1 - c3) ** 2 + 4 * c2**2)
    gap = sp.expand(rr**2 - (c1 - c3) ** 2 - 4 * c2**2)
    sign_ok = gap == 0 and rr.is_nonnegative is True
    steps = [
        identity(
            "det([[c3 - l, c2],[c2, c1 - l]]) at l = lambda_M equals lambda_M^2",
            sp.together(det2 - lm**2),
        ),
        Step(
            "principal minors at l = lambda_M are > 0 (c1 = (g + c2^2)/c3, g = c1 c3 - c2^2 > 0)",
            PROVEN if ok else UNDECIDED,
            EV_MINORS,
            "c3 - lambda_M, c1 - lambda_M, lambda_M = "
            + ", ".join(map(str, minors))
            + (" (all > 0)" if ok else ""),
        ),
        matrix_eq("[y]x^T [y]x = pi_y", K.T * K, proj(y), Domain(unit_vectors=[y])),
        matrix_eq(
            "Schur complement of M - l I splits as det/(c3 - l) pi_y + (c1 - l) y y^T (>= 0 at l = lambda_M)",
            schur,
            split,
            Domain(unit_vectors=[y], positive=[c1, c2, c3], ranges={l: (-3.0, -1.0)}, real=[l]),
        ),
        identity("l_min l_max = c1 c3 - c2^2", sp.expand(tight * big - (c1 * c3 - c2**2))),
        identity("l_min + l_max = c1 + c3", sp.expand(tight + big - (c1 + c3))),
        # lambda_M is the claim's own (c1 c3 - c2^2)/(c1 + c3), not l_min l_max/(l_min + l_max)
        identity(
            "l_min - lambda_M = l_min^2/(c1 + c3) >= 0 (lambda_M = (c1 c3 - c2^2)/(c1 + c3))",
            tight - lm - tight**2 / (c1 + c3),
        ),
        # the tight value bounds.Gamma.tight uses: at l = l_min the Schur complement above is
        # (c1 - l_min) y y^T (det = 0), with pivot c3 - l_min > 0: M - l_min I >= 0 and singular
        identity(
            "l_min is a root: (l_min - c1)(l_min - c3) = c2^2", (tight - c1) * (tight - c3) - c2**2
        ),
        Step(
            "l_min <= min(c1, c3): c1 - l_min, c3 - l_min = (r +- (c1 - c3))/2 with "
            "r^2 - (c1 - c3)^2 = 4 c2^2 >= 0, r = sqrt((c1 - c3)^2 + 4 c2^2)",
            PROVEN if sign_ok else UNDECIDED,
            EV_SIGN,
            f"r^2 - (c1 - c3)^2 - 4 c2^2 = {gap} and r >= 0, so r > |c1 - c3| (c2 > 0): the "
            "pivot c3 - l_min > 0 and the Schur complement at l_min is (c1 - l_min) y y^T >= 0, "
            "singular: lambda_min(M) = l_min (the tight value)",
        ),
    ]
    return finish(
        steps,
        "M - lambda_M I >= 0 by the Schur complement with positive pivot c3 - lambda_M; the exact lambda_min(M) is "
        "the smaller eigenvalue of the 2x2 symbol and exceeds lambda_M = det/trace",
    )


def min_factor_steps(role: str = "correction") -> list[Step]:
    """blkdiag(alpha^2 pi*, I) >= min(1, alpha^2) Sigma, Sigma = blkdiag(pi*, I), in the two cases
    alpha^2 = 1 + e and alpha^2 = 1 - e (0 <= e < 1): each difference is e times a Gram form
    (x^T D x = e ||y* x x1||^2, resp. e ||x2||^2), checked as an identity."""
    e = sp.Symbol("e", nonnegative=True)
    y = unit_vector("z")
    x = sp.Matrix(sp.symbols("x1:7", real=True))
    x1, x2 = x[:3, :], x[3:, :]
    Sigma = blocks(proj(y), Z3, Z3, I3)
    d = Domain(unit_vectors=[y], real=[*x], ranges={e: (0.0, 0.99)}, positive=[e])
    out = []
    for case, al2, mn, gram in (
        ("alpha >= 1", 1 + e, 1, (skew(y) * x1).T * (skew(y) * x1)),
        ("alpha < 1", 1 - e, 1 - e, x2.T * x2),
    ):
        D = blocks(al2 * proj(y), Z3, Z3, I3) - mn * Sigma
        out.append(
            identity(
                f"min(1, alpha^2) factor, case {case}: x^T (blkdiag(alpha^2 pi*, I) - "
                f"min(1, alpha^2) Sigma) x = e * (a sum of squares) >= 0",
                (x.T * D * x)[0] - e * gram[0],
                d,
                role=role,
            )
        )
    return out


@claim(
    "lemmaA1.gamma",
    "Lemma A1 [lem:Matirx PE], conclusion gamma = lambda_M min alpha^2",
    "x^T Gamma' x >= gamma x^T Sigma x with gamma = lambda_M min alpha^2",
    "Gamma' >= lambda_M S^T Lambda^2 S = lambda_M blkdiag(alpha^2 pi_y1*, I)",
    "symbolic inequality",
    "pointwise in t; alpha may exceed 1 when the agents are closer than desired",
)
def _a1_gamma():
    # counterexample at one instant, exact: alpha = 2, y1 = y1* = e1, x~1 = -1/2 e1, x~2 = e2;
    # both sides are evaluated from the claim's own Gamma (and Gamma'), Sigma and gamma
    c1, c2, c3 = sp.Integer(1), sp.Rational(1, 10), sp.Integer(1)
    r, rs = sp.Rational(1, 2), sp.Integer(1)  # x1 = r y1, x1* = rs y1*: alpha = rs/r = 2
    alpha = rs / r
    e1, e2 = sp.Matrix([1, 0, 0]), sp.Matrix([0, 1, 0])
    x1t, x2t = r * e1 - rs * e1, e2
    xt = sp.Matrix([*x1t, *x2t])
    Gamma = blocks(c3 * proj(e1), c2 * proj(e1), c2 * proj(e1), c1 * I3)
    Gp = _gamma_prime(alpha, c1, c2, c3, list(e1), list(e1))
    Sigma = blocks(proj(e1), Z3, Z3, I3)
    gamma = lambda_M(c1, c2, c3) * alpha**2  # the printed gamma = lambda_M min alpha^2
    lhs = (xt.T * Gamma * xt)[0]
    lhs_p = (xt.T * Gp * xt)[0]
    rhs = gamma * (xt.T * Sigma * xt)[0]
    al = sp.Symbol("alpha", positive=True)
    y = unit_vector("z")
    lower = blocks(al**2 * proj(y), Z3, Z3, I3)
    S = blocks(skew(y), Z3, Z3, I3)
    L = blocks(al * I3, Z3, Z3, I3)
    wrong = lhs == lhs_p and lhs < rhs
    steps = [
        Step(
            "alpha = 2, y1 = y1* = e1, x~1 = -e1/2, x~2 = e2 (exact)",
            REFUTED if wrong else UNDECIDED,
            EV_COUNTEREXAMPLE,
            f"x^T Gamma x = x^T Gamma' x = {lhs} < gamma x^T Sigma x = {rhs} "
            "(Gamma, Gamma', Sigma and gamma evaluated here)",
            {
                "c1": c1,
                "c2": c2,
                "c3": c3,
                "alpha": alpha,
                "x1_tilde": x1t[0],
                "x2_tilde": x2t[1],
                "lhs_xGammax": lhs,
                "rhs_gamma_xSigmax": rhs,
            }
            if wrong
            else None,
        ),
        matrix_eq(
            "S^T Lambda^2 S = blkdiag(alpha^2 pi_y1*, I)",
            S.T * L * L * S,
            lower,
            Domain(unit_vectors=[y], positive=[al]),
            role="correction",
        ),
        *min_factor_steps(),
    ]
    return finish(
        steps,
        f"with alpha = 2 (||x1|| = ||x1*||/2), y1 = y1* = e1, x~1 = -0.5 e1, x~2 = e2: x^T Gamma x = {lhs} < "
        f"gamma x^T Sigma x = {rhs}; the velocity block of S^T Lambda^2 S is I, not alpha^2 I. "
        "The paper's final lower bound on gamma (a ratio <= 1) is unaffected",
        correction="gamma = lambda_M min(1, min_t alpha(t)^2), since S^T Lambda^2 S = blkdiag(alpha^2 pi_y1*, I) "
        ">= min(1, alpha^2) Sigma",
    )


def multi_neighbor_steps(*, d_coeff: sp.Expr | None = None) -> list[Step]:
    """lemmaA1.multi_neighbor for any m = m_i >= 1: Lemma A1 per generic neighbour, the finite sums in the
    aggregated symbols S = sum_j pi_j, S* = sum_j pi_j* (symmetric), and D = blkdiag(0, (m - 1) I) >= 0;
    an explicit instance (m = 3, D built from the bearings, exact LDL^T) as a cross-check.  ``d_coeff``
    replaces the m - 1 of D (a test mutation)."""
    c1, c2, c3 = sp.symbols("c1 c2 c3", positive=True)
    lam, mn, mm = sp.symbols("lam mn m", positive=True)
    e = sp.Symbol("e", nonnegative=True)
    per = manifold_identity_step(
        "per neighbor (generic j): x^T Gamma_j x = x^T Gamma_j' x (the same x~ for every j)"
    )
    # the same x~ for every neighbor: with p_j = p_j* (unforced), p~_ij = p_ij - p_ij* = p_i* - p_i
    pi_, pis_, pjs = (sp.Matrix(sp.symbols(f"{n}1:4", real=True)) for n in ("p", "q", "r"))
    same = identity(
        "the same x~ for every neighbor: p~_ij = (p_j - p_i) - (p_j* - p_i*) = p_i* - p_i when p_j = p_j*",
        list((pjs - pi_) - (pjs - pis_) - (pis_ - pi_)),
        Domain(real=[*pi_, *pis_, *pjs]),
    )
    sums = rule(
        "sums over N_i (any m): sum_j Gamma_j = [[c3 S, c2 S], [c2 S, m c1 I]] = Q_i and "
        "sum_j blkdiag(pi_j*, I) = blkdiag(S*, m I)",
        "finite-sum",
        [per],
        "S = sum_j pi_j, S* = sum_j pi_j*, sum_j c1 I = m c1 I, sum_j I = m I",
    )
    S, Ss = sym3("S"), sym3("T")  # S = sum pi_j, S* = sum pi_j* (any symmetric matrices)
    Sig = blocks(Ss, Z3, Z3, I3)  # Sigma_i of [eq:Qi_Sigmai]
    dc = mm - 1 if d_coeff is None else d_coeff
    D = blocks(Z3, Z3, Z3, dc * I3)
    d_step = matrix_eq(
        "D = sum_j blkdiag(pi_j*, I) - Sigma_i = blkdiag(0, (m - 1) I) (symbolic m)",
        blocks(Ss, Z3, Z3, mm * I3) - Sig,
        D,
        Domain(positive=[mm], real=list(Ss)),
    )
    d_psd = Step(
        "D >= 0: m - 1 >= 0 for m = 1 + e, e >= 0",
        PROVEN if sp.expand(dc.subs(mm, 1 + e)).is_nonnegative else UNDECIDED,
        EV_SIGN,
        f"m - 1 at m = 1 + e: {sp.expand(dc.subs(mm, 1 + e))}",
    )
    x = sp.Matrix(sp.symbols("x1:7", real=True))
    q = lambda A: (x.T * A * x)[0]  # noqa: E731
    Qi = blocks(c3 * S, c2 * S, c2 * S, mm * c1 * I3)
    sum_gamma = blocks(c3 * S, c2 * S, c2 * S, mm * c1 * I3)  # sum_j Gamma_j, the rule above
    sum_h = blocks(Ss, Z3, Z3, mm * I3)  # sum_j blkdiag(pi_j*, I)
    assembled = identity(
        "sum over neighbors (any m): x^T Q_i x - l x^T Sigma_i x = sum_j [x^T Gamma_j x - l x^T blkdiag(pi_j*, I) x] "
        "+ l x^T D x, l = lambda min(1, min_j alpha_j^2)",
        q(Qi) - lam * mn * q(Sig) - (q(sum_gamma) - lam * mn * q(sum_h)) - lam * mn * q(D),
        Domain(positive=[c1, c2, c3, lam, mn, mm], real=[*x, *S, *Ss]),
        note="each bracket >= 0 by Lemma A1 per neighbor (lemmaA1.lambda_M, corrected lemmaA1.gamma) on its manifold",
    )
    total = rule(
        "x^T Q_i x >= l x^T Sigma_i x: a sum of m brackets >= 0 and l x^T D x >= 0",
        "finite-sum",
        [sums, d_step, d_psd, assembled],
        "the brackets of the identity above, one per neighbor",
    )
    # cross-check: an explicit instance, D built from m = 3 bearings (the pi_j* blocks cancel)
    ys = [unit_vector(f"z{k}_") for k in range(3)]
    S3 = sum((proj(y) for y in ys), sp.zeros(3))
    lhs = sum((blocks(proj(y), Z3, Z3, I3) for y in ys), sp.zeros(6))
    diff = (lhs - blocks(S3, Z3, Z3, I3)).applyfunc(sp.expand)
    inst = (
        psd_rational(
            "instance m = 3: sum_j blkdiag(pi_j*, I) - Sigma_i >= 0 from the bearings",
            diff,
            what="D",
        )
        if not diff.free_symbols
        else Step(
            "instance m = 3: D is constant",
            UNDECIDED,
            EV_LDL,
            f"depends on {sorted(map(str, diff.free_symbols))}",
        )
    )
    return [per, same, sums, d_step, d_psd, assembled, total, inst]


@claim(
    "lemmaA1.multi_neighbor",
    "Lemma A1 [lem:Matirx PE] for m_i >= 2, as analysis/model/bounds.py uses it",
    "For the unforced system (upstream agents on their desired trajectories) x~_ij = x~_i for every neighbor j, and "
    "x^T Q_i x >= lambda min(1, min_j alpha_j^2) x^T Sigma_i x, Sigma_i = blkdiag(sum_j pi_j*, I), for any m_i >= 1",
    "Q_i = sum_j Gamma_j (Gamma_j = [[c3 pi_j, c2 pi_j],[c2 pi_j, c1 I]]); per j Lemma A1; sum_j blkdiag(pi_j*, I) = "
    "blkdiag(sum pi*, m I) >= Sigma_i",
    "symbolic identity",
    "a generic neighbour j (Lemma A1's identity for symbols standing for any member of N_i), the sums by the kernel "
    "rule finite-sum for symbolic m; an explicit m = 3 instance; c1 here is the per-neighbor constant of eq. "
    "[eq:Qi_Sigmai] (the (2,2) block of Q_i is m c1 I)",
)
def _a1_multi():
    return finish(
        multi_neighbor_steps(),
        "valid for the unforced system only (x~_ij the same for every neighbor)",
    )


@claim(
    "lemmaA1.statement",
    "Lemma A1 [lem:Matirx PE], statement (as used by Theorem 3: some gamma > 0 with Gamma >= gamma Sigma)",
    "The Lemma's conclusion as stated (there is gamma > 0 with x^T Gamma x >= gamma x^T Sigma x on the manifold) survives "
    "the erratum of lemmaA1.gamma: gamma = lambda_M min(1, min_t alpha(t)^2) > 0",
    "lambda_M = (c1 c3 - c2^2)/(c1 + c3) > 0 when c1 c3 > c2^2; min(1, alpha^2) > 0 when inf alpha > 0 (lemma2.alpha_bound)",
    "symbolic inequality",
    "c1, c2, c3 > 0, c1 c3 > c2^2; alpha(t) >= alpha_min > 0",
)
def _a1_statement():
    c1, c2, c3, g, a = sp.symbols("c1 c2 c3 g a", positive=True)
    lm = lambda_M((g + c2**2) / c3, c2, c3)  # c1 = (g + c2^2)/c3 with g = c1 c3 - c2^2 > 0
    lm_pos = sp.factor(sp.together(lm)).is_positive is True
    steps = [
        Step(
            "lambda_M > 0 under c1 c3 > c2^2 (c1 = (g + c2^2)/c3, g > 0)",
            PROVEN if lm_pos else UNDECIDED,
            EV_SIGN,
            f"lambda_M = {sp.factor(sp.together(lm))}",
        ),
        *min_factor_steps(role="claim"),
    ]
    return finish(
        steps,
        "the statement survives with gamma = lambda_M min(1, min alpha^2) > 0 (only the printed value of gamma is wrong)",
    )
