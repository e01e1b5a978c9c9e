"""Theorem 1 [thm:shape]: the position estimator and its convergence."""

from __future__ import annotations

import sympy as sp

from ..core import EV_SIGN, PROVEN, UNDECIDED, Domain, Step, proj, unit_vector
from ..registry import claim
from ..steps import cites, given, identity, matrix_eq, monotone, rule
from ._symbols import finish, sym3, vec3


def neighbour_term_step() -> Step:
    """One neighbour's term of [eq:observer] for a generic j in N_i (symbols standing for any member)."""
    g = unit_vector("g")
    K = sym3("K")
    pi_, ei, ej = (vec3(n) for n in ("p", "f", "e"))
    dj = sp.Symbol("d", positive=True)
    # one neighbour's term of [eq:observer]: p^_j = p_j + p~_j (p~_1 = 0 for the leader), p_j = p_i + d g
    term = K * proj(g) * ((pi_ + ei) - (pi_ + dj * sp.Matrix(g) + ej))
    return matrix_eq(
        "one neighbour's term of [eq:observer], generic j in N_i: K pi_ij (p^_i - p^_j) = K pi_ij p~_i - "
        "K pi_ij p~_j (pi_ij p_ij = 0), p~_1 = 0 for the leader (p^_1 = p_1)",
        term,
        K * proj(g) * ei - K * proj(g) * ej,
        Domain(unit_vectors=[g], positive=[dj], real=[*K, *pi_, *ei, *ej]),
    )


def estimator_error_steps() -> list[Step]:
    """thm1.estimator_error for any N_i: the generic term, the finite sum, the assembly in the
    aggregated symbols S = sum_j pi_ij (symmetric) and W = sum_{j != 1} pi_ij p~_j."""
    term = neighbour_term_step()
    summed = rule(
        "sum over N_i (any m_i = |N_i|): sum_j K pi_ij (p^_i - p^_j) = K S_i p~_i - K W_i",
        "finite-sum",
        [term],
        "a_j = the j-th term of [eq:observer], S_i = sum_{j in N_i} pi_ij, W_i = sum_{j in N_i, j != 1} pi_ij p~_j "
        "(the leader's term has p~_1 = 0)",
    )
    K, S = sym3("K"), sym3("S")
    ei, W, v = vec3("f"), vec3("W"), vec3("v")
    observer = v - (K * S * ei - K * W)  # p^_i' by [eq:observer] after the sum
    assembled = matrix_eq(
        "p~_i' = p^_i' - v_i = -K S_i p~_i + K W_i ([eq:dot_pi]) for any symmetric S_i and K",
        observer - v,
        -K * S * ei + K * W,
        Domain(real=[*K, *S, *ei, *W, *v]),
    )
    return [term, summed, assembled]


@claim(
    "thm1.estimator_error",
    "Theorem 1 [thm:shape], eqs. [eq:observer], [eq:dot_p2], [eq:dot_p3], [eq:dot_pi]",
    "The estimator error p~_i = p^_i - p_i obeys p~_i' = -K sum_{j in N_i} pi_ij p~_i + K sum_{j in N_i, j != 1} "
    "pi_ij p~_j for every neighbour set N_i (any m_i = |N_i|)",
    "p^_i' = v_i - K sum_j pi_ij (p^_i - p^_j), p^_1 = p_1, pi_ij p_ij = 0",
    "symbolic identity",
    "a generic neighbour j of i (the per-term identity is proven for symbols standing for any member of N_i, the "
    "leader with p~_1 = 0), the finite sum by the kernel rule finite-sum; g_ij in S^2; K a symmetric 3x3 matrix",
)
def _thm1():
    return finish(
        estimator_error_steps(), "the leader's estimate is exact, so it contributes no p~ term"
    )


def lagrange_steps(*, step_coeff: sp.Expr | None = None) -> list[Step]:
    """Lagrange's identity m sum_{j<=m} |v_j|^2 - |sum_j v_j|^2 = sum_{j<l<=m} |v_j - v_l|^2 >= 0 for every
    m >= 1, by induction on m: F(m) = m W_m - |V_m|^2 - T_m (W = sum |v_j|^2, V = sum v_j, T = sum_{j<l}
    |v_j - v_l|^2) has F(1) = 0 and F(m+1) - F(m) = 0 in the aggregated symbols, with the new agent's
    sum_{j<=m} |v_j - u|^2 = W - 2 u^T V + m |u|^2 from a generic term.  ``step_coeff`` replaces the
    coefficient m of |u|^2 there (a test mutation)."""
    v, u, V = vec3("v"), vec3("u"), vec3("V")
    mm = sp.Symbol("m", positive=True)
    Wm, Tm = sp.symbols("W T", real=True)
    nrm = lambda a: (a.T * a)[0]  # noqa: E731
    term = identity(
        "generic j: |v_j - u|^2 = |v_j|^2 - 2 u^T v_j + |u|^2",
        nrm(v - u) - (nrm(v) - 2 * (u.T * v)[0] + nrm(u)),
        Domain(real=[*v, *u]),
    )
    summed = rule(
        "sum_{j<=m} |v_j - u|^2 = W_m - 2 u^T V_m + m |u|^2",
        "finite-sum",
        [term],
        "the index set {1, ..., m}, sum_j |u|^2 = m |u|^2",
    )
    F = lambda m_, W_, V_, T_: m_ * W_ - nrm(V_) - T_  # noqa: E731
    base = identity("F(1) = 1 |v_1|^2 - |v_1|^2 - 0 = 0", F(1, nrm(v), v, 0), Domain(real=list(v)))
    k = mm if step_coeff is None else step_coeff
    step = identity(
        "F(m+1) - F(m) = 0: W_{m+1} = W_m + |u|^2, V_{m+1} = V_m + u, T_{m+1} = T_m + sum_{j<=m} |v_j - u|^2 "
        "(symbolic m)",
        F(mm + 1, Wm + nrm(u), V + u, Tm + (Wm - 2 * (u.T * V)[0] + k * nrm(u))) - F(mm, Wm, V, Tm),
        Domain(positive=[mm], real=[Wm, Tm, *V, *u]),
    )
    return [
        term,
        summed,
        base,
        step,
        rule(
            "Lagrange: m sum_j |v_j|^2 - |sum_j v_j|^2 = sum_(j<l) |v_j - v_l|^2 >= 0 for every m >= 1",
            ("induction", "finite-sum"),
            [summed, base, step],
            "P(m): F(m) = 0; T_m is a finite sum of squares, so >= 0",
        ),
    ]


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
        "|f|^2 = |K S p~|^2 <= k_max^2 |S p~|^2",
        "operator-norm",
        [hK],
        "v = S p~, ||K|| = lambda_max(K) <= k_max",
    )
    lagrange = lagrange_steps()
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
        sp.together(
            -F / c + 2 * X - (w["a"] * (k**2 * Y - F) + w["b"] * (m * Z - Y) + w["c"] * (X - Z))
        ),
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
    "any m = |N_i| >= 1, the system p~' = -K S(t) p~ is UGE: it is an instance of Theorem 3 (thm3.conclusion) with "
    "L = p~^T K^-1 p~ (lambda_1 = 1/k_max, lambda_2 = 1/k_min), L' = -2 p~^T S p~ (gamma = 2, Sigma = S), lambda_Sigma = m "
    "and c = m k_max^2/2, constants independent of p~(0) and of the initial time. This is the first follower's estimator "
    "error (N_2 = {1}, m = 1, [eq:dot_p2]) and the unforced part of every follower's ([eq:dot_pi]); followers i >= 3 are "
    "cascades driven by the upstream errors (thm1.cascade)",
    "(K S)^T K^-1 + K^-1 (K S) = 2 S;  -|f|^2/c - L' = (2/(m k^2)) [k^2 |S p~|^2 - |f|^2] + (2/m) [m sum |pi_j p~|^2 - "
    "|S p~|^2] >= 0",
    "symbolic identity",
    "K symmetric positive definite (K^-1 = adj(K)/det K); any m >= 1 (Lagrange's identity by induction on m, kernel rules induction and finite-sum); f = -K S p~ is linear in p~, "
    "piecewise continuous in t, f(0, t) = 0",
)
def _thm1_conv():
    # the cited claims' modules (imported so that the proofs cache keys this claim on their sources)
    from .composed import sigma_of as _composed_dep  # noqa: F401
    from .thm3 import T as _thm3_dep  # noqa: F401

    K = sym3("K")
    W = K.adjugate()  # det(K) K^-1
    S = sym3("S")  # S = sum_{j in N_i} pi_ij for any N_i: only its symmetry is used here
    p = sp.Matrix(sp.symbols("q1:4", real=True))
    d = Domain(real=[*K, *S, *p])
    # V = p^T (W/detK) p with W K = detK I; V' along p' = -K S p
    pdot = -K * S * p
    Vdot = 2 * (p.T * W * pdot)[0]
    adj = matrix_eq("adj(K) K = det(K) I", W * K, K.det() * sp.eye(3), d)
    hK, *bounds = bound_steps()
    hPE = given(
        "bearing PE", "(1/T) int_t^{t+T} S(tau) dtau >= mu I for every t (def:pe_formation)"
    )
    steps = [
        adj,
        matrix_eq(
            "det(K) (A^T P + P A) = 2 det(K) S with A = K S, P = K^-1 (any symmetric S)",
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
        "depend on p~(0) or the initial time (uniform, global); followers i >= 3: thm1.cascade",
    )


def cascade_steps(*, tie_rate: sp.Expr | None = None) -> list[Step]:
    """The glue of thm1.cascade (``tie_rate`` replaces the rate 0.99 min(b, c): a test mutation)."""
    h = unit_vector("h")
    v = vec3("v")
    per_neighbour = neighbour_term_step()
    contraction = identity(
        "|v|^2 - |pi_g v|^2 = (g^T v)^2 >= 0: |K pi_ij p~_j| <= k_max |p~_j|",
        (v.T * v)[0] - ((proj(h) * v).T * (proj(h) * v))[0] - ((sp.Matrix(h).T * v)[0]) ** 2,
        Domain(unit_vectors=[h], real=list(v)),
    )
    r, e, tau = sp.symbols("r e tau", positive=True)
    slower = monotone(
        "e^{-r_j tau} <= e^{-r tau} for r_j = r + e >= r: the input is <= k_max (sum_j C_j |p~(t0)|) e^{-r tau}, "
        "r = min_j r_j",
        sp.exp(-(r + e) * tau),
        e,
        increasing=False,
    )
    a = sp.Symbol("a", positive=True)  # a = min(b_i, r)
    rate = sp.Rational(99, 100) * a if tie_rate is None else tie_rate
    relax = Step(
        "a rate of min(b_i, r) is also one of r_i = 0.99 min(b_i, r): e^{-a tau} <= e^{-0.99 a tau}",
        PROVEN if sp.simplify(a - rate).is_positive and rate.is_positive else UNDECIDED,
        EV_SIGN,
        f"a - r_i = {sp.simplify(a - rate)} > 0 and r_i > 0 (sign inference; e^{{-x tau}} is decreasing in x)",
    )
    return [per_neighbour, contraction, slower, relax]


@claim(
    "thm1.cascade",
    "Theorem 1 [thm:shape], conclusion for every follower (eqs. [eq:dot_p3], [eq:dot_pi])",
    "For a leader-follower formation (N_2 = {1}, N_i in {1, ..., i-1}, any m_i = |N_i|) that is bearing PE with common "
    "(mu, T) and symmetric K with k_min I <= K <= k_max I, k_min > 0: every follower's estimator error is UGE, "
    "|p~_i(t)| <= C_i e^{-r_i (t - t0)} max_{k <= i} |p~_k(t0)| for all t >= t0 >= 0, with r_2 = b_2, "
    "r_i = 0.99 min(b_i, min_{j in N_i, j != 1} r_j) (r_i = b_i when N_i = {1}), b_i = sigma_i/(2T) the rate of "
    "thm1.convergence for S_i, and C_i depending only on K, mu, T and the graph. No hypothesis H: S_i(t) is given by the "
    "real bearings (it does not depend on the estimates) and gamma = 2 does not depend on the initial error",
    "p~_i' = -K S_i p~_i + K sum_{j in N_i, j != 1} pi_ij p~_j; ||Phi_i(t, s)|| <= kappa_i e^{-b_i (t - s)} "
    "(thm1.convergence from every initial time); prop.cascade_tight / cascade.tie_factor; induction on i",
    "symbolic identity",
    "as thm1.convergence; the followers numbered as in Definition [def:relaxedLFF]; g_ij in S^2",
)
def _thm1_cascade():
    # the cited claims' modules (imported so that the proofs cache keys this claim on their sources)
    from .cascade import cascade_tight_steps as _cascade_dep  # noqa: F401

    hG = given(
        "leader-follower order",
        "N_2 = {1} and N_i in {1, ..., i-1} for i >= 3 (Definition [def:relaxedLFF])",
    )
    unforced = cites(
        "every follower's unforced system: ||Phi_i(t, s)|| <= kappa_i e^{-b_i (t - s)}, t >= s >= 0",
        "thm1.convergence",
        uses="applied from every initial time s: S_i is PE on every [s, oo) with the same (mu, T) and the constants "
        "do not depend on s or p~(s), so the induced norm of the transition matrix obeys the bound",
    )
    glue = cascade_steps()
    tight = cites(
        "the cascade at min(b_i, r) for b_i != r",
        "prop.cascade_tight",
        uses="its transition bound is the step above",
    )
    tie = cites("the tie b_i = r: rate 0.99 b_i", "cascade.tie_factor")
    ind = rule(
        "all followers: p~_i is UGE with rate r_i",
        "induction",
        [hG, unforced, *glue, tight, tie],
        "P(i): |p~_k(t)| <= C_k e^{-r_k (t - t0)} max_{l <= k} |p~_l(t0)| for k <= i. P(2): N_2 = {1}, no input "
        "(thm1.convergence). P(i-1) => P(i): the input K sum_j pi_ij p~_j (j < i) is <= k_max sum_j C_j e^{-r (t - t0)} "
        "(glue above); the cascade bound (prop.cascade_tight or cascade.tie_factor) gives rate min(b_i, r) >= r_i",
    )
    return finish(
        [hG, unforced, *glue, tight, tie, ind],
        "every follower's estimator error is UGE: the unforced systems by Theorem 3 (gamma = 2, uniform in the "
        "initial time), the cascade by variation of constants, induction along the numbering; no hypothesis H",
    )
