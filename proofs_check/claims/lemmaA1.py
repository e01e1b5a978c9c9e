"""Lemma A1 [lem:Matirx PE] (appendix): Gamma >= gamma Sigma on the manifold pi_y x1 = 0."""

from __future__ import annotations

from fractions import Fraction

import sympy as sp

from ..core import (
    EV_COUNTEREXAMPLE,
    EV_MINORS,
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
from ..steps import argument, identity, matrix_eq, psd_rational
from ._symbols import I3, Z3, finish, lambda_M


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
        identity(
            "l_min - lambda_M = l_min^2/(l_min + l_max) >= 0",
            sp.expand(sp.together(tight - tight * big / (tight + big) - tight**2 / (tight + big))),
        ),
    ]
    return finish(
        steps,
        "M - lambda_M I >= 0 by the Schur complement with positive pivot c3 - lambda_M; the exact lambda_min(M) is "
        "the smaller eigenvalue of the 2x2 symbol and exceeds lambda_M = det/trace",
    )


@claim(
    "lemmaA1.gamma",
    "Lemma A1 [lem:Matirx PE], conclusion gamma = lambda_M min alpha^2",
    "x^T Gamma' x >= gamma x^T Sigma x with gamma = lambda_M min alpha^2",
    "Gamma' >= lambda_M S^T Lambda^2 S = lambda_M blkdiag(alpha^2 pi_y1*, I)",
    "symbolic inequality",
    "pointwise in t; alpha may exceed 1 when the agents are closer than desired",
)
def _a1_gamma():
    # counterexample at one instant, exact: alpha = 2, y1 = y1* = e1, x~1 = -1/2 e1, x~2 = e2
    c1, c2, c3 = Fraction(1), Fraction(1, 10), Fraction(1)
    lam = (c1 * c3 - c2**2) / (c1 + c3)
    alpha = Fraction(2)
    lhs = c1 * 1  # x~^T Gamma x~ with pi_y1 x~1 = 0, x~2 = e2
    rhs = lam * alpha**2 * 1
    al = sp.Symbol("alpha", positive=True)
    y = unit_vector("z")
    lower = blocks(al**2 * proj(y), Z3, Z3, I3)
    S = blocks(skew(y), Z3, Z3, I3)
    L = blocks(al * I3, Z3, Z3, I3)
    wrong = lhs < rhs
    steps = [
        Step(
            "alpha = 2, y1 = y1* = e1, x~1 = -e1/2, x~2 = e2 (exact)",
            REFUTED if wrong else UNDECIDED,
            EV_COUNTEREXAMPLE,
            f"x^T Gamma x = {lhs} < gamma x^T Sigma x = {rhs}",
            {
                "c1": c1,
                "c2": c2,
                "c3": c3,
                "alpha": alpha,
                "x1_tilde": Fraction(-1, 2),
                "x2_tilde": 1,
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
        argument(
            "min(1, alpha^2) factor",
            "alpha^2 pi* >= min(1, alpha^2) pi* and I >= min(1, alpha^2) I for every alpha > 0, so "
            "Gamma' >= lambda_M blkdiag(alpha^2 pi*, I) >= lambda_M min(1, alpha^2) Sigma",
            role="correction",
        ),
    ]
    return finish(
        steps,
        f"with alpha = 2 (||x1|| = ||x1*||/2), y1 = y1* = e1, x~1 = -0.5 e1, x~2 = e2: x^T Gamma x = {lhs} < "
        f"gamma x^T Sigma x = {rhs}; the velocity block of S^T Lambda^2 S is I, not alpha^2 I. "
        "The paper's final lower bound on gamma (a ratio <= 1) is unaffected",
        correction="gamma = lambda_M min(1, min_t alpha(t)^2), since S^T Lambda^2 S = blkdiag(alpha^2 pi_y1*, I) "
        ">= min(1, alpha^2) Sigma",
    )


@claim(
    "lemmaA1.multi_neighbor",
    "Lemma A1 [lem:Matirx PE] for m_i >= 2, as analysis/model/bounds.py uses it",
    "For the unforced system (upstream agents on their desired trajectories) x~_ij = x~_i for every neighbor j, and "
    "x^T Q_i x >= lambda min(1, min_j alpha_j^2) x^T Sigma_i x, Sigma_i = blkdiag(sum_j pi_j*, I)",
    "Q_i = sum_j Gamma_j (Gamma_j = [[c3 pi_j, c2 pi_j],[c2 pi_j, c1 I]]); per j Lemma A1; sum_j blkdiag(pi_j*, I) = blkdiag(sum pi*, m I) >= Sigma_i",
    "symbolic identity",
    "m = 2, 3 explicit; c1 here is the per-neighbor constant of eq. [eq:Qi_Sigmai] (the (2,2) block of Q_i is m c1 I)",
)
def _a1_multi():
    c1, c2, c3 = sp.symbols("c1 c2 c3", positive=True)
    steps = []
    for mm in (2, 3):
        ys = [unit_vector(f"y{k}_") for k in range(mm)]
        S = sum((proj(y) for y in ys), sp.zeros(3))
        Q = blocks(c3 * S, c2 * S, c2 * S, mm * c1 * I3)
        G = sum(
            (blocks(c3 * proj(y), c2 * proj(y), c2 * proj(y), c1 * I3) for y in ys), sp.zeros(6)
        )
        steps.append(
            matrix_eq(
                f"Q_i = sum_j Gamma_j (m = {mm})",
                Q,
                G,
                Domain(unit_vectors=ys, positive=[c1, c2, c3]),
            )
        )
    steps.append(
        manifold_identity_step(
            "per neighbor: x^T Gamma_j x = x^T Gamma_j' x (the same x~ for every j)"
        )
    )
    for mm in (2, 3):
        steps.append(
            psd_rational(
                f"blkdiag(sum pi*, m I) - Sigma_i = blkdiag(0, (m - 1) I) >= 0 (m = {mm})",
                sp.diag(0, 0, 0, mm - 1, mm - 1, mm - 1),
            )
        )
    steps.append(
        argument(
            "the same x~ for every neighbor",
            "in the unforced system p_j = p_j* for every upstream j, so p~_ij = p_i - p_i* - (p_j - p_j*) = p~_i for "
            "all j and the manifold condition pi_{y_j} x1 = 0 of each term holds with x1 = p_ij; summing the "
            "per-neighbor bounds (lemmaA1.lambda_M, corrected lemmaA1.gamma) gives the claim with min over j",
        )
    )
    return finish(steps, "valid for the unforced system only (x~_ij the same for every neighbor)")
