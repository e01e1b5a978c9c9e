"""Lemma A2 [lem:c] (appendix): c Q - A^T A >= 0."""

from __future__ import annotations

from fractions import Fraction

import sympy as sp

from ..core import (
    EV_IDENTITY,
    EV_LDL,
    EV_MINORS,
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
from ..steps import identity, ldl_psd, matrix_eq, monotone, nonneg_bernstein, rule
from ._symbols import I3, Z3, a2_matrices, finish, spectral_rule, sym3

C1_5 = sp.symbols("c1:6", positive=True)

# a round-number instance of the m = 2 failure of A^T A = H D H (used only if the symbolic
# sub-check refuted the identity in this run, and only after it evaluates nonzero here)
ROUND_CEX = {
    "m": 2,
    "c1": 1,
    "c2": 1,
    "c3": 1,
    "c4": 1,
    "c5": 1,
    "y1_1": 1,
    "y1_2": 0,
    "y1_3": 0,
    "y2_1": 0,
    "y2_2": 1,
    "y2_3": 0,
}


def _round_cex_residual() -> sp.Rational:
    """max |A^T A - H D H| at ROUND_CEX, exactly."""
    c = ROUND_CEX
    y1 = sp.Matrix([c["y1_1"], c["y1_2"], c["y1_3"]])
    y2 = sp.Matrix([c["y2_1"], c["y2_2"], c["y2_3"]])
    S = proj(y1) + proj(y2)
    A, _Q, H, D = a2_matrices(S, c["m"], c["c1"], c["c2"], c["c3"], c["c4"], c["c5"])
    return max(abs(v) for v in (A.T * A - H * D * H))


def subcheck(what: str, mm: int, *, role: str = "claim") -> Step:
    """The factorisation A^T A = H D H for m = mm explicit bearings (``what`` = ``AtA``)."""
    if what != "AtA":
        raise ValueError(f"unknown sub-check {what!r}")
    c1, c2, c3, c4, c5 = C1_5
    ys = [unit_vector(f"y{k}_") for k in range(mm)]
    d = Domain(unit_vectors=ys, positive=list(C1_5))
    S = sum((proj(y) for y in ys), sp.zeros(3))
    A, _Q, H, D = a2_matrices(S, mm, c1, c2, c3, c4, c5)
    return matrix_eq(f"A^T A = H D H (m = {mm})", A.T * A, H * D * H, d, role=role)


def generic_congruence_steps(l_value: sp.Expr | None = None, *, role: str = "claim") -> list[Step]:
    """Q - l H = sum_i H_i (C - l I) H_i for any m: the generic term H_i (C - l I) H_i =
    [[(c3 - l) pi_i, c2 pi_i], [c2 pi_i, (c1 - l) I]] (pi_i^2 = pi_i) and the finite sum (l = 0: Q = sum H_i C H_i)."""
    c1, c2, c3, _c4, _c5 = C1_5
    y = unit_vector("y")
    p = proj(y)
    l = sp.Integer(0) if l_value is None else l_value
    C = blocks((c3 - l) * I3, c2 * I3, c2 * I3, (c1 - l) * I3)
    Hi = blocks(p, Z3, Z3, I3)
    what = "C" if l == 0 else "(C - l I)"
    term = matrix_eq(
        f"generic term: H_i {what} H_i = [[{'c3' if l == 0 else '(c3 - l)'} pi_i, c2 pi_i], [c2 pi_i, "
        f"{'c1' if l == 0 else '(c1 - l)'} I]] (pi_i^2 = pi_i)",
        Hi * C * Hi,
        blocks((c3 - l) * p, c2 * p, c2 * p, (c1 - l) * I3),
        Domain(unit_vectors=[y], positive=list(C1_5), real=list(l.free_symbols)),
        role=role,
    )
    summed = rule(
        f"Q - l H = sum_i H_i {what} H_i for every m"
        if l != 0
        else "Q = sum_i H_i C H_i for every m",
        "finite-sum",
        [term],
        "S = sum_i pi_i, H = sum_i H_i = blkdiag(S, m I), the (2,2) blocks sum to m (c1 - l) I",
        role=role,
    )
    return [term, summed]


def kdk_steps(*, role: str = "correction") -> list[Step]:
    """A^T A = K D K (K = blkdiag(S, I)) for any symmetric S, and H^2 - K^2 = blkdiag(0, (m^2 - 1) I) >= 0."""
    c1, c2, c3, c4, c5 = C1_5
    S = sym3("S")
    mm = sp.Symbol("m", positive=True)
    e = sp.Symbol("e", nonnegative=True)
    A, _Q, H, D = a2_matrices(S, mm, c1, c2, c3, c4, c5)
    K = blocks(S, Z3, Z3, I3)
    return [
        matrix_eq(
            "A^T A = K D K, K = blkdiag(S, I), for any symmetric S (any m)",
            A.T * A,
            K * D * K,
            Domain(positive=list(C1_5), real=list(S)),
            role=role,
        ),
        matrix_eq(
            "H^2 - K^2 = blkdiag(0, (m^2 - 1) I) (symbolic m)",
            H * H - K * K,
            blocks(Z3, Z3, Z3, (mm**2 - 1) * I3),
            Domain(positive=[mm], real=list(S)),
            role=role,
        ),
        Step(
            "K^2 <= H^2: m^2 - 1 >= 0 for m = 1 + e, e >= 0",
            PROVEN if sp.expand((1 + e) ** 2 - 1).is_nonnegative else UNDECIDED,
            EV_MINORS,
            f"m^2 - 1 = {sp.expand((1 + e) ** 2 - 1)}",
            role=role,
        ),
    ]


@claim(
    "lemmaA2.factorisations",
    "Lemma A2 [lem:c], proof",
    "Q = sum_i H_i C H_i and A^T A = H D H (D = [[c4^2, c5 c4],[c5 c4, c5^2 + 1]])",
    "H_i = blkdiag(pi_i, I), H = sum H_i = blkdiag(S, m I)",
    "symbolic identity",
    "y_i in S^2; Q = sum H_i C H_i for any m (generic term, kernel rule finite-sum); A^T A = H D H at m = 1 and m = 2 "
    "explicit, and A^T A - H D H for symbolic m",
)
def _a2_fact():
    c1, c2, c3, c4, c5 = C1_5
    steps = generic_congruence_steps()
    for mm in (1, 2):
        st = subcheck("AtA", mm)
        if st.status == REFUTED and mm == 2:
            res = _round_cex_residual()
            if res != 0:  # evaluated here: a readable counterexample of the same identity
                st = Step(
                    st.name,
                    REFUTED,
                    st.evidence,
                    st.detail
                    + f"; at y1 = e1, y2 = e2, c = 1: max |A^T A - H D H| = {res} (exact)",
                    dict(ROUND_CEX),
                    st.role,
                )
        steps.append(st)
    S, mm = sym3("S"), sp.Symbol("m", positive=True)
    A, _Q, H, D = a2_matrices(S, mm, c1, c2, c3, c4, c5)
    off = (1 - mm) * c4 * c5 * S
    steps.append(
        matrix_eq(
            "A^T A - H D H = [[0, (1 - m) c4 c5 S], [(1 - m) c4 c5 S, (1 - m^2)(1 + c5^2) I]] (symbolic m): "
            "zero only for m = 1",
            A.T * A - H * D * H,
            blocks(Z3, off, off, (1 - mm**2) * (1 + c5**2) * I3),
            Domain(positive=[*C1_5, mm], real=list(S)),
        )
    )
    steps += kdk_steps()
    bad = [s.name for s in steps if s.role == "claim" and s.status != PROVEN]
    if any(s.status == REFUTED for s in steps if s.role == "claim"):
        detail = (
            "Q = sum H_i C H_i holds (any m); A^T A = H D H fails ("
            + ", ".join(bad)
            + "): the off-diagonal block of A^T A is c4 c5 S, that of H D H is m c4 c5 S (and the (2,2) blocks differ by "
            "(m^2 - 1)(1 + c5^2) I). The inequality A^T A <= l_A H^2 the proof uses still holds, because A^T A = K D K "
            "with K = blkdiag(S, I) and K^2 <= H^2"
        )
    elif bad:
        detail = "not decided: " + ", ".join(bad)
    else:
        detail = "all factorisations hold"
    return finish(
        steps,
        detail,
        correction="A^T A = K D K with K = blkdiag(sum pi, I); A^T A <= l_A K^2 <= l_A H^2",
    )


def hypothesis_steps(*, lq_sign: int = 1) -> list[Step]:
    """Steps of lemmaA2.hypothesis.  ``lq_sign = -1`` is the mutation used by the tests (Q >= -l_Q H)."""
    c1, c2, c3, c4, c5 = C1_5
    # ---- the lemma as stated: c3 c5 > c4^2 does not give any c (exact)
    cv = {
        "c1": Fraction(1),
        "c2": Fraction(10),
        "c3": Fraction(1),
        "c4": Fraction(1),
        "c5": Fraction(2),
    }
    pi = sp.diag(1, 1, 0)  # y = e3
    Qn = blocks(cv["c3"] * pi, cv["c2"] * pi, cv["c2"] * pi, cv["c1"] * I3)
    psd, _piv, x = ldl_psd(Qn)
    holds = cv["c3"] * cv["c5"] > cv["c4"] ** 2
    if not psd and holds:
        assert x is not None  # ldl_psd returns a witness when the matrix is not PSD
        xv = sp.Matrix(x)
        xQx = (xv.T * Qn * xv)[0]
        stated = Step(
            "the stated hypothesis c3 c5 > c4^2 admits Q with x^T Q x < 0 (exact LDL^T witness)",
            REFUTED,
            EV_LDL,
            f"c1 = c3 = 1, c2 = 10, c4 = 1, c5 = 2, m = 1, y = e3: c3 c5 = 2 > c4^2 = 1, x^T Q x = {xQx} < 0 for "
            f"x = {list(x)}, so x^T (c Q - A^T A) x <= c x^T Q x < 0 for every c > 0",
            {
                **cv,
                "m": 1,
                **{f"x{k + 1}": v for k, v in enumerate(x)},
                "xQx": xQx,
            },
            certificate={
                "kind": "psd-witness",
                "matrix": [[str(v) for v in Qn.row(i)] for i in range(Qn.rows)],
                "x": [str(v) for v in x],
            },
        )
    else:
        stated = Step("the stated hypothesis", UNDECIDED, EV_LDL, "no witness found")
    # ---- the corrected statement: c1 c3 > c2^2 (l_Q > 0) and c >= m l_A / l_Q
    r = sp.sqrt((c1 - c3) ** 2 + 4 * c2**2)
    lQ = lq_sign * ((c1 + c3) - r) / 2
    l = sp.Symbol("l", real=True)
    s, mm = sp.symbols("s m", positive=True)
    u, e = sp.symbols("u e", nonnegative=True)
    lq, la = sp.symbols("lQ lA", positive=True)
    Qs = sp.Matrix([[c3 * s, c2 * s], [c2 * s, mm * c1]])
    Hs = sp.diag(s, mm)
    det_s = (Qs - l * Hs).det()
    rD = sp.sqrt((c4**2 - c5**2 - 1) ** 2 + 4 * c4**2 * c5**2)
    lA = ((c4**2 + c5**2 + 1) + rD) / 2
    D2 = sp.Matrix([[c4**2, c4 * c5], [c4 * c5, c5**2 + 1]])
    cc = mm * la / lq
    diag_s = sp.diag(cc * lq * s - la * s**2, cc * lq * mm - la)
    corr = [
        identity(
            "det(C - l_Q I) = (c3 - l_Q)(c1 - l_Q) - c2^2 = 0",
            sp.expand((c3 - lQ) * (c1 - lQ) - c2**2),
            role="correction",
        ),
        identity(
            "tr(C - l_Q I) = (c3 - l_Q) + (c1 - l_Q) = sqrt((c1 - c3)^2 + 4 c2^2) >= 0",
            sp.expand((c3 - lQ) + (c1 - lQ) - r),
            role="correction",
            note="product 0 and sum >= 0: both diagonal minors >= 0, so C - l_Q I >= 0 (principal minors)",
        ),
        *generic_congruence_steps(l, role="correction"),
        identity(
            "per eigenvalue s: det(Q_s - l diag(s, m)) = s (m (c3 - l)(c1 - l) - c2^2 s)",
            sp.expand(det_s - s * (mm * (c3 - l) * (c1 - l) - c2**2 * s)),
            role="correction",
            note="at l = l_Q (first step: (c3 - l_Q)(c1 - l_Q) = c2^2) this is s (c1 - l_Q)(c3 - l_Q)(m - s)",
        ),
        nonneg_bernstein(
            "s c2^2 (m - s) >= 0 on [0, m] (s = m u): with the diagonal (c3 - l_Q) s, m (c1 - l_Q) "
            ">= 0 (second step), Q_s >= l_Q H_s",
            sp.expand((mm * u) * C1_5[1] ** 2 * (mm - mm * u)),
            u,
            role="correction",
        ),
        identity(
            "l_A I - D >= 0, l_A = lambda_max(D): det(l_A I - D) = 0",
            sp.expand((lA - c4**2) * (lA - c5**2 - 1) - c4**2 * c5**2),
            role="correction",
        ),
        identity(
            "tr(l_A I - D) = sqrt(...) >= 0",
            sp.expand((lA - c4**2) + (lA - c5**2 - 1) - rD),
            role="correction",
            note="so A^T A = K D K <= l_A K^2 (congruence)",
        ),
        identity(
            "c l_Q H - l_A K^2 at c = m l_A/l_Q is diag(l_A s (m - s), l_A (m^2 - 1))",
            list(diag_s - sp.diag(la * s * (mm - s), la * (mm**2 - 1))),
            role="correction",
        ),
        nonneg_bernstein(
            "l_A s (m - s) >= 0 on [0, m] (s = m u)",
            sp.expand(la * (mm * u) * (mm - mm * u)),
            u,
            role="correction",
        ),
        Step(
            "l_A (m^2 - 1) >= 0 for m = 1 + e, e >= 0",
            PROVEN if sp.expand(la * ((1 + e) ** 2 - 1)).is_nonnegative else UNDECIDED,
            EV_MINORS,
            f"l_A (m^2 - 1) = {sp.factor(la * ((1 + e) ** 2 - 1))}",
            role="correction",
        ),
    ]
    corr.append(spectral_rule(corr[4:], role="correction"))
    del D2
    return [stated, *corr]


@claim(
    "lemmaA2.hypothesis",
    "Lemma A2 [lem:c], statement",
    "If c3 c5 > c4^2, there exists c > 0 with c Q - A^T A >= 0",
    "the proof needs l_Q = lambda_min([[c3, c2],[c2, c1]]) > 0, i.e. c1 c3 > c2^2, and then c >= m l_A / l_Q",
    "symbolic inequality",
    "c1..c5 > 0, y_i in S^2",
)
def _a2_hyp():
    steps = hypothesis_steps()
    return finish(
        steps,
        "c1 = c3 = 1, c2 = 10, c4 = 1, c5 = 2, m = 1, y = e3: c3 c5 = 2 > c4^2 = 1 holds, yet Q is indefinite, "
        "so c Q - A^T A >= 0 fails for every c > 0. The stated hypothesis is not the one the proof uses (l_Q > 0). "
        "With the paper's constants c3 c5 = kp and c4^2 = kp^2, the stated hypothesis reads kp < 1 and fails for "
        "the Section 5 example (kp = 3), while the corrected one is exactly the gain condition on kp (gains.equivalence)",
        correction="if c1 c3 > c2^2 (l_Q > 0) then c Q - A^T A >= 0 for every c >= m l_A / l_Q: Q >= l_Q H "
        "(Q - l_Q H = sum H_i (C - l_Q I) H_i), A^T A = K D K <= l_A K^2, and c l_Q H - l_A K^2 = "
        "diag(l_A s (m - s), l_A (m^2 - 1)) >= 0 at c = m l_A/l_Q for every eigenvalue s in [0, m] of S",
    )


def tight_c_steps(*, slope_sign: int = 1) -> list[Step]:
    """Steps of lemmaA2.tight_c (``slope_sign = -1`` is a mutation used by the tests)."""
    s, c = sp.symbols("s c", positive=True)
    c1, c2, c3, c4, c5 = C1_5
    mm = sp.Symbol("m", positive=True)
    X = sp.Symbol("X", nonnegative=True)  # the (2,2) entry c m c1 - 1 - c5^2 >= 0
    W = sp.Matrix(
        [
            [c * c3 * s - c4**2 * s**2, c * c2 * s - c4 * c5 * s],
            [c * c2 * s - c4 * c5 * s, c * mm * c1 - 1 - c5**2],
        ]
    )
    q = sp.expand(sp.cancel(W.det() / s))
    deg = sp.degree(q, s)
    slope = sp.expand(q.coeff(s, 1))
    expected = -slope_sign * (c4**2 * (c * mm * c1 - 1 - c5**2) + (c * c2 - c4 * c5) ** 2)
    slope_X = -slope_sign * (c4**2 * X + (c * c2 - c4 * c5) ** 2)  # expected with W_22 = X
    return [
        Step(
            "det(W)/s is affine in s",
            PROVEN if deg == 1 else UNDECIDED,
            EV_IDENTITY,
            f"degree in s: {deg}",
        ),
        identity("slope of det(W)/s = -[c4^2 W_22 + (c c2 - c4 c5)^2]", slope - expected),
        Step(
            "the slope is <= 0 when W_22 = X >= 0",
            PROVEN if slope_X.is_nonpositive else UNDECIDED,
            EV_MINORS,
            f"slope = {sp.factor(slope_X)}",
        ),
        monotone(
            "W_11/s = c c3 - c4^2 s is decreasing in s", c * c3 - c4**2 * s, s, increasing=False
        ),
        identity(
            "W at s = 0 is diag(0, W_22)", list(W.subs(s, 0) - sp.diag(0, c * mm * c1 - 1 - c5**2))
        ),
    ]


@claim(
    "lemmaA2.tight_c",
    "Lemma A2 [lem:c] (tightening used by analysis/bounds.py)",
    "The smallest c with c Q_i - A_i^T A_i >= 0 for every bearing configuration is decided at the eigenvalue s = m of S",
    "in S's eigenbasis, det(c Q_s - (A^T A)_s)/s is affine decreasing in s for s in (0, m], and (c Q_s - A^T A_s)_11 = s (c c3 - c4^2 s)",
    "symbolic identity",
    "S = sum of m projections (spec in [0, m]); Q and A^T A are functions of S only",
)
def _a2_tight():
    tc = tight_c_steps()
    steps = [*tc, spectral_rule(tc)]
    return finish(
        steps,
        "W(s) >= 0 iff W_22 >= 0, W_11 >= 0 and det W >= 0 (principal minors); W_11/s and det(W)/s decrease in s, so "
        "W >= 0 on [0, m] iff W >= 0 at s = m (s = 0 gives diag(0, W_22)): the tight c is the largest generalized "
        "eigenvalue at s = m",
    )
