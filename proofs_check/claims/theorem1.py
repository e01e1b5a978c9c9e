"""Theorem 1 [thm:shape]: the position estimator and its convergence."""

from __future__ import annotations

import sympy as sp

from ..core import EV_SIGN, PROVEN, UNDECIDED, Domain, Step, proj, unit_vector
from ..registry import claim
from ..steps import cites, given, identity, matrix_eq, rule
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


def bound_steps(*, c_value: sp.Expr | None = None) -> list[Step]:
    """Theorem 3's condition 2 for p~' = f = -K S p~, L = p~^T K^-1 p~ (L' = -2 p~^T S p~), as an
    exact linear certificate: with F = |f|^2, Y = |S p~|^2, Z = sum_j |pi_j p~|^2, X = p~^T S p~,

        -F/c - L' = (2/(m k^2)) [k^2 Y - F] + (2/m) [m Z - Y] + 2 [X - Z],  c = m k^2/2,

    [k^2 Y - F] >= 0 (operator norm, k = k_max), [m Z - Y] >= 0 (Lagrange's identity, S p~ = sum_j pi_j p~),
    [X - Z] = 0 (pi_j^2 = pi_j).  ``c_value`` replaces c (a test mutation)."""
    k, m = sp.symbols("k_max m", positive=True)
    F, Y, Z, X = sp.symbols("F Y Z X", real=True)
    c = m * k**2 / 2 if c_value is None else c_value
    hK = given("K > 0", "K symmetric with k_min I <= K <= k_max I, k_min > 0")
    norm = rule(
        "|f|^2 = |K S p~|^2 <= k_max^2 |S p~|^2", "operator-norm", [hK], "v = S p~, ||K|| = lambda_max(K) <= k_max"
    )
    lagrange = []
    for mm in (1, 2, 3):
        vs = [sp.Matrix(sp.symbols(f"v{j}_1:4", real=True)) for j in range(mm)]
        tot = sum(vs, sp.zeros(3, 1))
        sq = sum(((vs[a] - vs[b]).T * (vs[a] - vs[b]))[0] for a in range(mm) for b in range(a + 1, mm))
        lagrange.append(
            identity(
                f"Lagrange: m sum_j |v_j|^2 - |sum_j v_j|^2 = sum_(j<l) |v_j - v_l|^2 >= 0 (m = {mm})",
                sp.expand(mm * sum((v.T * v)[0] for v in vs) - (tot.T * tot)[0] - sq),
            )
        )
    y = unit_vector("y")
    p = sp.Matrix(sp.symbols("q1:4", real=True))
    idem = identity(
        "p~^T pi_y p~ = |pi_y p~|^2 (pi_y symmetric, pi_y^2 = pi_y): X = Z, and S >= 0",
        (p.T * proj(y) * p)[0] - ((proj(y) * p).T * (proj(y) * p))[0],
        Domain(unit_vectors=[y], real=list(p)),
    )
    w = {"a": 2 / (m * k**2), "b": 2 / m, "c": sp.Integer(2)}
    combo = identity(
        "-|f|^2/c - L' = (2/(m k^2)) [k^2 Y - F] + (2/m) [m Z - Y] + 2 [X - Z] with c = m k_max^2/2, L' = -2 X",
        sp.together(-F / c + 2 * X - (w["a"] * (k**2 * Y - F) + w["b"] * (m * Z - Y) + w["c"] * (X - Z))),
        Domain(positive=[k, m], real=[F, Y, Z, X]),
    )
    signs = Step(
        "the weights 2/(m k^2), 2/m, 2 are > 0",
        PROVEN if all(v.is_positive for v in w.values()) else UNDECIDED,
        EV_SIGN,
        "sign inference on k_max, m > 0",
    )
    return [hK, norm, *lagrange, idem, combo, signs]


@claim(
    "thm1.convergence",
    "Theorem 1 [thm:shape], conclusion (UGE of the estimator)",
    "For symmetric K with 0 < k_min I <= K <= k_max I and S(t) = sum_{j in N_i} pi_{g_ij(t)} PE ((1/T) int_t^{t+T} S >= mu I), "
    "m = |N_i| in {1, 2, 3}, the system p~' = -K S(t) p~ is UGE: it is an instance of Theorem 3 (thm3.conclusion) with "
    "L = p~^T K^-1 p~ (lambda_1 = 1/k_max, lambda_2 = 1/k_min), L' = -2 p~^T S p~ (gamma = 2, Sigma = S), lambda_Sigma = m "
    "and c = m k_max^2/2, constants independent of p~(0) and of the initial time. This is the first follower's estimator "
    "error (N_2 = {1}, m = 1, [eq:dot_p2]) and the unforced part of every follower's ([eq:dot_pi]); followers i >= 3 are "
    "cascades driven by the upstream errors: conditional on the cascade step of Theorem 2 (thm2.cascade_step, which "
    "rests on hypothesis H); only the first follower is established here",
    "(K S)^T K^-1 + K^-1 (K S) = 2 S;  -|f|^2/c - L' = (2/(m k^2)) [k^2 |S p~|^2 - |f|^2] + (2/m) [m sum |pi_j p~|^2 - "
    "|S p~|^2] >= 0",
    "symbolic identity",
    "K symmetric positive definite (K^-1 = adj(K)/det K); m = 1, 2, 3 neighbours checked; f = -K S p~ is linear in p~, "
    "piecewise continuous in t, f(0, t) = 0",
)
def _thm1_conv():
    # the cited claims' modules (imported so that the proofs cache keys this claim on their sources)
    from .composed import sigma_of as _composed_dep  # noqa: F401
    from .thm3 import T as _thm3_dep  # noqa: F401

    K = _sym3("K")
    W = K.adjugate()  # det(K) K^-1
    ys = [unit_vector("y"), unit_vector("z")]
    S = proj(ys[0]) + proj(ys[1])
    p = sp.Matrix(sp.symbols("q1:4", real=True))
    d = Domain(unit_vectors=ys, real=[*K, *p])
    # V = p^T (W/detK) p with W K = detK I; V' along p' = -K S p
    pdot = -K * S * p
    Vdot = 2 * (p.T * W * pdot)[0]
    adj = matrix_eq("adj(K) K = det(K) I", W * K, K.det() * sp.eye(3), d)
    hK, *bounds = bound_steps()
    hPE = given("bearing PE", "(1/T) int_t^{t+T} S(tau) dtau >= mu I for every t (def:pe_formation)")
    steps = [
        adj,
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
        hK,
        hPE,
        rule(
            "lambda_1 |p~|^2 <= L <= lambda_2 |p~|^2, lambda_1 = 1/k_max, lambda_2 = 1/k_min",
            "rayleigh",
            [hK, adj],
            "K^-1 = adj(K)/det(K) is symmetric with its eigenvalues 1/k in [1/k_max, 1/k_min]",
        ),
        cites("0 <= S <= m I: lambda_Sigma = m", "thm3.lambda_sigma", uses="S <= m I"),
        *bounds,
        cites("Theorem 3's conclusion at these constants", "thm3.conclusion"),
    ]
    return finish(
        steps,
        "Theorem 3's hypotheses for p~' = -K S p~, each machine-checked or a registered claim; its constants do not "
        "depend on p~(0) or the initial time (uniform, global). Followers i >= 3 are conditional on the cascade step "
        "(thm2.cascade_step, which rests on hypothesis H, undecided)",
    )
