"""Theorem 1 [thm:shape]: the position estimator and its convergence."""

from __future__ import annotations

import sympy as sp

from ..core import Domain, proj, unit_vector
from ..registry import claim
from ..steps import argument, matrix_eq
from ._symbols import finish


def _sym3(name: str) -> sp.Matrix:
    return sp.Matrix(3, 3, lambda r, c: sp.Symbol(f"{name}{min(r, c)}{max(r, c)}", real=True))


@claim(
    "thm1.estimator_error",
    "Theorem 1 [thm:shape], eqs. [eq:observer], [eq:dot_p2], [eq:dot_p3], [eq:dot_pi]",
    "The estimator error p~_i = p^_i - p_i obeys p~_i' = -K sum_j pi_ij p~_i + K sum_{j != 1} pi_ij p~_j. "
    "Special case checked: N_i = {1, j} (one leader term, one upstream term)",
    "p^_i' = v_i - K sum_j pi_ij (p^_i - p^_j), p^_1 = p_1, pi_ij p_ij = 0",
    "symbolic identity",
    "N_i = {1, j} (covers [eq:dot_p2] with the leader term and [eq:dot_p3]/[eq:dot_pi] with an upstream term); g_ij in S^2; K a symmetric 3x3 matrix",
)
def _thm1():
    g1, g2 = unit_vector("g"), unit_vector("h")
    K = _sym3("K")
    pi_ = sp.Matrix(sp.symbols("p1:4", real=True))
    e2 = sp.Matrix(sp.symbols("e1:4", real=True))  # p~_j of the upstream follower
    ei = sp.Matrix(sp.symbols("f1:4", real=True))  # p~_i
    d1, d2 = sp.symbols("d1 d2", positive=True)
    p1, pj = pi_ + d1 * sp.Matrix(g1), pi_ + d2 * sp.Matrix(g2)
    hat_i, hat_1, hat_j = pi_ + ei, p1, pj + e2
    v = sp.Matrix(sp.symbols("v1:4", real=True))
    rhs_observer = v - K * (proj(g1) * (hat_i - hat_1) + proj(g2) * (hat_i - hat_j))
    err_dot = rhs_observer - v  # p_i' = v_i
    claimed = -K * (proj(g1) + proj(g2)) * ei + K * proj(g2) * e2
    d = Domain(unit_vectors=[g1, g2], positive=[d1, d2], real=[*K, *pi_, *e2, *ei, *v])
    steps = [matrix_eq("p~_i' from eq. [eq:observer] with pi_ij p_ij = 0", err_dot, claimed, d)]
    return finish(steps, "the leader's estimate is exact, so it contributes no p~ term")


@claim(
    "thm1.convergence",
    "Theorem 1 [thm:shape], conclusion (UGE of the estimator)",
    "For symmetric K > 0 the first follower's estimator error p~' = -K S(t) p~ (S = sum pi_ij, PE) is an instance of "
    "Theorem 3 with P = K^-1 (V = p~^T K^-1 p~): A^T P + P A = 2 S, Q = 2 S = 2 Sigma, and c Q - A^T A >= 0 with c = m ||K||^2 / 2; "
    "followers i >= 3 are cascades driven by the upstream errors: conditional on the cascade step of Theorem 2 "
    "(thm2.cascade_step, which rests on hypothesis H); only the first follower is established here",
    "V' = -2 p~^T S p~;  (K S)^T K^-1 + K^-1 (K S) = 2 S;  A^T A = S K^2 S <= ||K||^2 S^2 <= m ||K||^2 S",
    "symbolic identity",
    "K symmetric positive definite (checked with the adjugate: K^-1 = adj(K)/det K), S = sum of m projections",
)
def _thm1_conv():
    K = _sym3("K")
    W = K.adjugate()  # det(K) K^-1
    detK = sp.Symbol("detK", positive=True)
    ys = [unit_vector("y"), unit_vector("z")]
    S = proj(ys[0]) + proj(ys[1])
    p = sp.Matrix(sp.symbols("q1:4", real=True))
    d = Domain(unit_vectors=ys, real=[*K, *p])
    # V = p^T (W/detK) p with W K = detK I; V' along p' = -K S p
    pdot = -K * S * p
    Vdot = 2 * (p.T * W * pdot)[0]
    steps = [
        matrix_eq("adj(K) K = det(K) I", W * K, K.det() * sp.eye(3), d),
        matrix_eq(
            "det(K) (A^T P + P A) = 2 det(K) S with A = K S, P = K^-1",
            (K * S).T * W + W * (K * S),
            2 * K.det() * S,
            d,
        ),
        matrix_eq(
            "det(K) V' = -2 det(K) p~^T S p~",
            sp.Matrix([Vdot]),
            sp.Matrix([-2 * K.det() * (p.T * S * p)[0]]),
            d,
        ),
        argument(
            "Theorem 3's remaining hypotheses",
            "Sigma = S is PE (the formation is bearing PE), Q = 2 Sigma (gamma = 2), ||A|| <= m ||K|| is bounded, "
            "and A^T A = S K^2 S <= ||K||^2 S^2 <= m ||K||^2 S (0 <= S <= m I), so c = m ||K||^2/2 works: "
            "Theorem 3 gives UGE for the first follower (its only neighbor is the leader, whose estimate is exact)",
            fact="Theorem 3 of the paper (claims thm3.*) and ||K x|| <= ||K|| ||x|| (operator norm)",
        ),
    ]
    del detK
    return finish(
        steps,
        "first follower: the Lyapunov identity with P = K^-1 is machine-checked and Theorem 3 applies; followers "
        "i >= 3 are conditional on the cascade step (thm2.cascade_step, which rests on hypothesis H, undecided)",
    )
