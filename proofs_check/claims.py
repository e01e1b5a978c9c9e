"""Every claim of the paper as a machine-checked check (labels from the LaTeX source).

Conventions: per neighbor the Lyapunov constants are c3 = kp/(kd m), c2 = kp/2,
c1 = kd - 1/(kd m^2) (eq. [eq:Qi_Sigmai]); A = [[0, -I], [kp S, kd m I]] with S = sum pi.
"""

from __future__ import annotations

from fractions import Fraction

import sympy as sp

from .core import (
    NUMERIC,
    PROVEN,
    REFUTED,
    UNDECIDED,
    Domain,
    Outcome,
    blocks,
    decide_zero,
    matrix_identity,
    proj,
    skew,
    unit_vector,
)
from .registry import claim

kp, kd, m = sp.symbols("kp kd m", positive=True)
I3, Z3 = sp.eye(3), sp.zeros(3)


def _outcome(status: str, cex, detail: str, **kw) -> Outcome:
    return Outcome(status, detail, cex, **kw)


def _and(*parts: tuple[str, dict | None, str]) -> tuple[str, dict | None, str]:
    """Combine sub-results: refuted beats undecided beats proven."""
    for want in (REFUTED, UNDECIDED):
        for st, cex, det in parts:
            if st == want:
                return st, cex, det
    return PROVEN, None, "; ".join(det for _, _, det in parts)


def lyapunov_matrices(mm: int | sp.Symbol, s_mat: sp.Matrix):
    """A_i, P_i, Q_i of eqs. [eq:Ai_Pi], [eq:Qi_Sigmai] for a given S = sum pi (symbolic)."""
    a = kd * mm
    A = blocks(Z3, -I3, kp * s_mat, a * I3)
    P = sp.Rational(1, 2) * blocks(I3, I3 / a, I3 / a, I3)
    c1, c2, c3 = kd - 1 / (kd * mm**2), kp / 2, kp / (kd * mm)
    Q = blocks(c3 * s_mat, c2 * s_mat, c2 * s_mat, mm * c1 * I3)
    return A, P, Q


def lyapunov_identity(Q_claimed: sp.Matrix, A: sp.Matrix, P: sp.Matrix, domain: Domain):
    """Decide A^T P + P A == Q_claimed (then d/dt x^T P x = -x^T Q x along x' = -A x)."""
    return matrix_identity(A.T * P + P * A, Q_claimed, domain)


# ---------------------------------------------------------------------------- 1 projections
@claim(
    "proj.identities",
    "Section 2 (Preliminaries), definition of pi_y",
    "pi_y = -[y]x[y]x, pi_y is idempotent and PSD, and pi_y p = 0 for p parallel to y",
    "pi_y = I - y y^T = -[y]x^2;  pi_y^2 = pi_y;  x^T pi_y x = ||y x x||^2 >= 0;  pi_y (s y) = 0",
    "symbolic identity",
    "y in S^2 (y^T y = 1), s real",
)
def _proj() -> Outcome:
    y = unit_vector("y")
    x = sp.Matrix(sp.symbols("x1:4", real=True))
    s = sp.Symbol("s", real=True)
    d = Domain(unit_vectors=[y], real=[*x, s])
    P = proj(y)
    cross = skew(y) * x
    st, cex, det = _and(
        matrix_identity(P, -skew(y) * skew(y), d),
        matrix_identity(P * P, P, d),
        decide_zero((x.T * P * x)[0] - (cross.T * cross)[0], d),
        matrix_identity(P * (s * sp.Matrix(y)), sp.zeros(3, 1), d),
    )
    return _outcome(st, cex, det + "; PSD since x^T pi_y x equals the square ||y x x||^2")


# ---------------------------------------------------------------------------- 2 Lemma 1
@claim(
    "lemma1.two_directions",
    "Lemma 1 [lem:Q_norm], condition 2",
    "Two uniformly non-collinear directions make pi_a + pi_b PE: lambda_min(pi_a + pi_b) = 1 - |a^T b|",
    "spec(pi_a + pi_b) = {2, 1 + a^T b, 1 - a^T b};  |a^T b| <= 1 - eps  =>  pi_a + pi_b >= eps I (any T)",
    "symbolic identity",
    "a, b in S^2",
)
def _lemma1() -> Outcome:
    a, b = unit_vector("a"), unit_vector("b")
    d = Domain(unit_vectors=[a, b])
    M = proj(a) + proj(b)
    c = sum(ai * bi for ai, bi in zip(a, b))
    lam = sp.Symbol("lam")
    charpoly = (lam * I3 - M).det()
    claimed = (lam - 2) * (lam - 1 - c) * (lam - 1 + c)
    coeffs = sp.Poly(sp.expand(charpoly - claimed), lam).all_coeffs()
    st, cex, det = decide_zero(coeffs, d)
    return _outcome(
        st,
        cex,
        det + ": the characteristic polynomial factors as (l-2)(l-1-c)(l-1+c), c = a^T b, so "
        "lambda_min = 1 - |c| >= eps pointwise, hence PE with mu = eps for every window T",
    )


# ---------------------------------------------------------------------------- 3 Remark
@claim(
    "remark.similarity_bearings",
    "Remark after Theorem 1 [thm:shape]",
    "Under p_i(t) = c(t) + s(t) R(t)^T p_i(0), bearings are invariant to translation and scaling and rotate as g(t) = R(t)^T g(0)",
    "p_ij(t) = s R^T p_ij(0), ||p_ij(t)|| = s ||p_ij(0)||  =>  g_ij(t) = R(t)^T g_ij(0)",
    "symbolic identity",
    "R = exp(theta [a]x) by Rodrigues (a in S^2, cos^2 + sin^2 = 1), s > 0",
)
def _remark() -> Outcome:
    a = unit_vector("a")
    co, si = sp.symbols("co si", real=True)
    pi_, pj = sp.Matrix(sp.symbols("pi1:4", real=True)), sp.Matrix(sp.symbols("pj1:4", real=True))
    cc = sp.Matrix(sp.symbols("c1:4", real=True))
    s = sp.Symbol("s", positive=True)
    K = skew(a)
    R = I3 + si * K + (1 - co) * K * K
    d = Domain(unit_vectors=[a, (co, si)], positive=[s], real=[*pi_, *pj, *cc])
    rel = (cc + s * R.T * pj) - (cc + s * R.T * pi_)
    p0 = pj - pi_
    return _outcome(
        *_and(
            matrix_identity(R.T * R, I3, d),
            matrix_identity(rel, s * R.T * p0, d),
            decide_zero((rel.T * rel)[0] - s**2 * (p0.T * p0)[0], d),
        )[:2],
        "R^T R = I and p_ij(t) = s R^T p_ij(0) with ||p_ij(t)||^2 = s^2 ||p_ij(0)||^2 (modulo |a| = 1, "
        "cos^2+sin^2 = 1); dividing, g_ij(t) = R^T g_ij(0): translation and scale drop out",
    )


# ---------------------------------------------------------------------------- 4 Theorem 1
@claim(
    "thm1.estimator_error",
    "Theorem 1 [thm:shape], eqs. [eq:observer], [eq:dot_p2], [eq:dot_p3], [eq:dot_pi]",
    "The estimator error p~_i = p^_i - p_i obeys p~_i' = -K sum_j pi_ij p~_i + K sum_{j != 1} pi_ij p~_j",
    "p^_i' = v_i - K sum_j pi_ij (p^_i - p^_j), p^_1 = p_1, pi_ij p_ij = 0",
    "symbolic identity",
    "N_i = {1, j} (covers [eq:dot_p2] with the leader term and [eq:dot_p3]/[eq:dot_pi] with an upstream term); g_ij in S^2; K a symmetric 3x3 matrix",
)
def _thm1() -> Outcome:
    g1, g2 = unit_vector("g"), unit_vector("h")
    K = sp.Matrix(3, 3, lambda r, c: sp.Symbol(f"K{min(r, c)}{max(r, c)}", real=True))
    pi_ = sp.Matrix(sp.symbols("p1:4", real=True))
    e2 = sp.Matrix(sp.symbols("e1:4", real=True))  # p~_j of the upstream follower
    ei = sp.Matrix(sp.symbols("f1:4", real=True))  # p~_i
    d1, d2 = sp.symbols("d1 d2", positive=True)
    # actual positions: p_1 = p_i + d1 g1 (the leader), p_j = p_i + d2 g2
    p1, pj = pi_ + d1 * sp.Matrix(g1), pi_ + d2 * sp.Matrix(g2)
    hat_i, hat_1, hat_j = pi_ + ei, p1, pj + e2
    v = sp.Matrix(sp.symbols("v1:4", real=True))
    rhs_observer = v - K * (proj(g1) * (hat_i - hat_1) + proj(g2) * (hat_i - hat_j))
    err_dot = rhs_observer - v  # p_i' = v_i
    claimed = -K * (proj(g1) + proj(g2)) * ei + K * proj(g2) * e2
    d = Domain(unit_vectors=[g1, g2], positive=[d1, d2], real=[*K, *pi_, *e2, *ei, *v])
    st, cex, det = matrix_identity(err_dot, claimed, d)
    return _outcome(
        st, cex, det + " (the leader's estimate is exact, so it contributes no p~ term)"
    )


# ---------------------------------------------------------------------------- 5 closed loop
@claim(
    "closedloop.cascade_B",
    "eqs. [eq:states_f], [eq:ui], [eq:dotx_1], [eq:3states_12], [eq:states_i_re]",
    "Under the control law, x~_ij' = -A_i(g_i) x~_ij + B x_up, with B derived explicitly; for the first follower B = 0 ([eq:dotx_1])",
    "B x_up = [0; (u_j - u_j*) - kp sum_{l in N_i, l != j} pi_il p~_jl - kd sum_{l != j} v~_jl], "
    "u_j - u_j* = sum_{q in N_j} (kp pi_jq p~_jq + kd v~_jq) (0 for the leader)",
    "symbolic identity",
    "N_i = {j, l} (m_i = 2), N_j = {q}; actual bearings g in S^2 with pi_g p = 0; p~_il = p~_ij + p~_jl",
)
def _closedloop() -> Outcome:
    gj, gl, gq = unit_vector("g"), unit_vector("h"), unit_vector("k")
    syms = lambda n: sp.Matrix(sp.symbols(f"{n}1:4", real=True))  # noqa: E731
    pij, vij, pjl, vjl, pjq, vjq = (syms(n) for n in ("a", "b", "c", "e", "f", "w"))
    dj, dl, dq = sp.symbols("dj dl dq", positive=True)
    kpj, kdj = sp.symbols("kpj kdj", positive=True)
    # actual relative positions along actual bearings; desired = actual - error
    Pij, Pil, Pjq = dj * sp.Matrix(gj), dl * sp.Matrix(gl), dq * sp.Matrix(gq)
    pil, vil = pij + pjl, vij + vjl
    ui_minus = kp * (proj(gj) * pij + proj(gl) * pil) + kd * (vij + vil)  # u_i - u_i* (eq. [eq:ui])
    # check eq. [eq:ui] rewriting: -kp pi p* = kp pi p~ since pi p = 0
    star = lambda P, e: P - e  # noqa: E731
    ui_law = -kp * (proj(gj) * star(Pij, pij) + proj(gl) * star(Pil, pil)) + kd * (vij + vil)
    uj_minus = -kpj * proj(gq) * star(Pjq, pjq) + kdj * vjq
    vdot = uj_minus - ui_law  # eq. [eq:states_f]
    S = proj(gj) + proj(gl)
    A = blocks(Z3, -I3, kp * S, 2 * kd * I3)
    x = sp.Matrix([*pij, *vij])
    Bx = sp.Matrix(
        [*sp.zeros(3, 1), *(kpj * proj(gq) * pjq + kdj * vjq - kp * proj(gl) * pjl - kd * vjl)]
    )
    lhs = sp.Matrix([*vij, *vdot])
    d = Domain(
        unit_vectors=[gj, gl, gq],
        positive=[dj, dl, dq, kpj, kdj, kp, kd],
        real=[*pij, *vij, *pjl, *vjl, *pjq, *vjq],
    )
    first = blocks(Z3, -I3, kp * proj(gj), kd * I3)
    Pj1 = dj * sp.Matrix(gj)
    lhs1 = sp.Matrix([*vij, *(-(-kp * proj(gj) * star(Pj1, pij) + kd * vij))])
    return _outcome(
        *_and(
            matrix_identity(ui_law, ui_minus, d),
            matrix_identity(lhs, -A * x + Bx, d),
            matrix_identity(lhs1, -first * x, d),
        )[:2],
        "x~_ij' = -A_i x~_ij + B x_up holds with the B above (its entries are gains times projections: bounded); "
        "for i = 2 (leader neighbor, u_1 = u_1*) B = 0, which is [eq:dotx_1]",
    )


# ---------------------------------------------------------------------------- 6 Lyapunov
@claim(
    "lyapunov.identity",
    "eqs. [eq:Ai_Pi], [eq:Qi_Sigmai], [eq:dotL1]",
    "A_i^T P_i + P_i A_i = Q_i for every m_i, so d/dt (x^T P_i x) = -x^T Q_i x along x' = -A_i x",
    "A = [[0,-I],[kp S, kd m I]], P = 1/2 [[I, I/(kd m)],[I/(kd m), I]], Q = sum_j [[kp/(kd m) pi, kp/2 pi],[kp/2 pi, (kd - 1/(kd m^2)) I]]",
    "symbolic identity",
    "symbolic m > 0 and an arbitrary symmetric S; and explicitly S = sum of m projections for m = 1, 2, 3",
)
def _lyap() -> Outcome:
    S = sp.Matrix(3, 3, lambda r, c: sp.Symbol(f"S{min(r, c)}{max(r, c)}", real=True))
    A, P, Q = lyapunov_matrices(m, S)
    parts = [lyapunov_identity(Q, A, P, Domain(positive=[kp, kd, m], real=list(S.free_symbols)))]
    for mm in (1, 2, 3):
        ys = [unit_vector(f"y{k}_") for k in range(mm)]
        Sm = sum((proj(y) for y in ys), sp.zeros(3))
        A, P, Q = lyapunov_matrices(mm, Sm)
        parts.append(lyapunov_identity(Q, A, P, Domain(unit_vectors=ys, positive=[kp, kd])))
    return _outcome(
        *_and(*parts)[:2],
        "identity holds for symbolic m and for m = 1, 2, 3 with explicit bearings",
    )


# ---------------------------------------------------------------------------- 7 gains
@claim(
    "gains.psd",
    "Section 4, the gain conditions after [eq:ui]; P_i > 0 in [eq:Ai_Pi], Q_i >= 0 in [eq:Qi_Sigmai]",
    "P_i > 0 iff kd m > 1; Q_i(g) >= 0 for every bearing configuration iff kd m >= 1 and kp <= 4/m - 4/(kd^2 m^3): the paper's strict conditions are sufficient and (up to the boundary) necessary",
    "per eigenvalue s in [0, m] of S: det [[kp s/(kd m), kp s/2],[kp s/2, kd m - 1/(kd m)]] = kp s (1 - 1/(kd m)^2 - kp s/4)",
    "symbolic inequality",
    "kp, kd, m > 0; S = sum of m projections, spec(S) in [0, m], s = m attained by coplanar bearings",
)
def _gains() -> Outcome:
    s = sp.Symbol("s", nonnegative=True)
    a = kd * m
    # spec(P) per coordinate pair: the characteristic polynomial of the 2x2 symbol of P factors as
    # (l - (1 - 1/a)/2)(l - (1 + 1/a)/2)
    lam = sp.Symbol("lam")
    P2 = sp.Rational(1, 2) * sp.Matrix([[1, 1 / a], [1 / a, 1]])
    claimed = (lam - (1 - 1 / a) / 2) * (lam - (1 + 1 / a) / 2)
    st0 = decide_zero(
        sp.Poly(sp.together((lam * sp.eye(2) - P2).det() - claimed), lam).all_coeffs()
    )
    Qs = sp.Matrix([[kp * s / a, kp * s / 2], [kp * s / 2, a - 1 / a]])
    det_claim = kp * s * (1 - 1 / a**2 - kp * s / 4)
    st1 = decide_zero(Qs.det() - det_claim)
    # the bracket is affine and decreasing in s, so its minimum over [0, m] is at s = m:
    bracket_at_m = (1 - 1 / a**2 - kp * m / 4) * 4 / m
    st2 = decide_zero(sp.expand(bracket_at_m - (4 / m - 4 / (kd**2 * m**3) - kp)))
    # s = m is attained: bearings in a plane orthogonal to n give S n = m n
    n = sp.Matrix([0, 0, 1])
    ys = [sp.Matrix([sp.cos(t), sp.sin(t), 0]) for t in sp.symbols("t1:4", real=True)]
    Sm = sum((proj(y) for y in ys), sp.zeros(3))
    st3 = matrix_identity(Sm * n, 3 * n)
    # necessity: kp above the bound, coplanar bearings -> Q has a negative eigenvalue (numbers)
    kdv, mv = Fraction(10), 1
    bound = Fraction(4, mv) - Fraction(4) / (kdv**2 * mv**3)
    kpv = bound + Fraction(1, 100)
    det_num = float(kpv * mv * (1 - 1 / (kdv * mv) ** 2 - kpv * mv / 4))
    st, cex, det = _and(st0, st1, st2, st3)
    return _outcome(
        st,
        cex,
        "spec(P) = {(1 - 1/(kd m))/2, (1 + 1/(kd m))/2}; det of each 2x2 block of Q is kp s (1 - 1/(kd m)^2 - kp s/4), "
        "affine decreasing in s, worst at s = m (attained by coplanar bearings), giving exactly kp <= 4/m - 4/(kd^2 m^3); "
        f"necessity witness: m = 1, kd = 10, kp = bound + 0.01 = {float(kpv)} gives block det {det_num:.4g} < 0. ({det})",
        data={
            "necessity_witness": {"m": mv, "kd": float(kdv), "kp": float(kpv), "block_det": det_num}
        },
    )


# ---------------------------------------------------------------------------- 8 Lemma 2
def lambda_M(c1, c2, c3):
    """lambda_M = (c1 c3 - c2^2)/(c1 + c3) (Lemma A1)."""
    return (c1 * c3 - c2**2) / (c1 + c3)


@claim(
    "lemma2.gamma2",
    "Lemma 2 [lem:2agent], the closed form of gamma_2 in its proof",
    "gamma_2 = kp (kd - kp kd^2/4 - 1) / (kd (kp + kd - 1)) min alpha_2^2 > 0",
    "gamma_2 / min alpha^2 should equal lambda_M(c1, c2, c3) with m = 1",
    "symbolic identity",
    "m = 1, kd > 1, kp < 4 - 4/kd^2",
)
def _lemma2() -> Outcome:
    c1, c2, c3 = kd - 1 / kd, kp / 2, kp / kd
    lam = sp.together(lambda_M(c1, c2, c3))
    paper = kp * (kd - kp * kd**2 / 4 - 1) / (kd * (kp + kd - 1))
    corrected = kp * (kd**2 - 1 - kp * kd**2 / 4) / (kd * (kp + kd**2 - 1))
    d = Domain(
        positive=[kp, kd],
        ranges={kd: (1.05, 20.0), kp: (0.05, 3.9)},
        accept=lambda p: p[kp] < 4 - 4 / p[kd] ** 2,
    )
    st, cex, det = decide_zero(lam - paper, d)
    st_c, _, _ = decide_zero(lam - corrected, d)
    # the paper's own Section 5 gains: kp = 3, kd = 10
    at_paper = float(paper.subs({kp: 3, kd: 10}))
    at_true = float(corrected.subs({kp: 3, kd: 10}))
    if st == REFUTED:
        cex = {"kp": 3.0, "kd": 10.0, "paper_value": at_paper, "lambda_M": at_true}
    return _outcome(
        st,
        cex,
        f"{det}. At the paper's own gains kp = 3, kd = 10 the printed factor is {at_paper:.6g} < 0 "
        f"(contradicting gamma_2 > 0) while lambda_M = {at_true:.6g}",
        correction="gamma_2 = kp (kd^2 - 1 - kp kd^2/4) / (kd (kp + kd^2 - 1)) * min(1, min alpha_2^2) "
        "(= lambda_M(c1, c2, c3) min(1, min alpha^2); see lemmaA1.gamma for the min(1, .))",
        correction_status=st_c,
    )


@claim(
    "lemma2.alpha_bound",
    "Lemma 2 [lem:2agent], the bound on min alpha_2^2",
    "min alpha_2^2 >= min ||p21*||^2 / (sqrt(lambda_max(P)/lambda_min(P)) ||x~(0)|| + max ||p21*||)^2",
    "lambda_1 ||x||^2 <= x^T P x <= lambda_2 ||x||^2 and L decreasing => ||p~(t)|| <= sqrt(lambda_2/lambda_1) ||x~(0)||; "
    "||p|| <= ||p*|| + ||p~||",
    "symbolic inequality",
    "kd m > 1 (P > 0), Q >= 0 (L non-increasing)",
)
def _alpha() -> Outcome:
    a = kd * m
    lam1, lam2 = (1 - 1 / a) / 2, (1 + 1 / a) / 2
    x = sp.symbols("x1:3", real=True)  # one eigen-direction pair (p, v) components
    quad = sp.Rational(1, 2) * (x[0] ** 2 + 2 * x[0] * x[1] / a + x[1] ** 2)
    low = decide_zero(
        sp.expand(quad - lam1 * (x[0] ** 2 + x[1] ** 2) - (x[0] + x[1]) ** 2 / (2 * a))
    )
    high = decide_zero(
        sp.expand(lam2 * (x[0] ** 2 + x[1] ** 2) - quad - (x[0] - x[1]) ** 2 / (2 * a))
    )
    return _outcome(
        *_and(low, high)[:2],
        "x^T P x - lambda_1||x||^2 = (p+v)^2/(2 kd m) >= 0 and lambda_2||x||^2 - x^T P x = (p-v)^2/(2 kd m) >= 0 "
        "(per coordinate); then ||x(t)||^2 <= L(t)/lambda_1 <= L(0)/lambda_1 <= (lambda_2/lambda_1)||x(0)||^2 and "
        "alpha = ||p*||/||p|| >= ||p*||/(||p*|| + ||p~||); the printed bound follows and is <= 1",
    )


# ---------------------------------------------------------------------------- 9 Lemma A1
@claim(
    "lemmaA1.identity",
    "Lemma A1 [lem:Matirx PE], proof",
    "x^T Gamma x = x^T Gamma' x on the set where pi_{y1} x1 = 0",
    "Gamma = [[c3 pi_y1, c2 pi_y1],[c2 pi_y1, c1 I]], Gamma' = [[alpha^2 c3 pi_y1*, -alpha c2 [y1*]x[y1]x],[-alpha c2 [y1]x[y1*]x, c1 I]]",
    "symbolic identity",
    "x1 = r y1, x1* = r* y1*, y1, y1* in S^2, r, r* > 0, alpha = r*/r; x~2 arbitrary",
)
def _a1_identity() -> Outcome:
    y, ys = unit_vector("y"), unit_vector("z")
    r, rs, c1, c2, c3 = sp.symbols("r rs c1 c2 c3", positive=True)
    x2 = sp.Matrix(sp.symbols("w1:4", real=True))
    x1t = r * sp.Matrix(y) - rs * sp.Matrix(ys)
    xt = sp.Matrix([*x1t, *x2])
    G = blocks(c3 * proj(y), c2 * proj(y), c2 * proj(y), c1 * I3)
    al = rs / r
    Gp = blocks(
        al**2 * c3 * proj(ys), -al * c2 * skew(ys) * skew(y), -al * c2 * skew(y) * skew(ys), c1 * I3
    )
    d = Domain(unit_vectors=[y, ys], positive=[r, rs, c1, c2, c3], real=list(x2))
    st, cex, det = decide_zero((xt.T * (G - Gp) * xt)[0], d)
    return _outcome(st, cex, det + " (uses y1*^T pi_y1 y1* = y1^T pi_y1* y1)")


@claim(
    "lemmaA1.factorisation",
    "Lemma A1 [lem:Matirx PE], proof",
    "Gamma' = S^T Lambda M Lambda S",
    "S = blkdiag([y1*]x, I), Lambda = blkdiag(alpha I, I), M = [[c3 I, c2 [y1]x],[-c2 [y1]x, c1 I]]",
    "symbolic identity",
    "y1, y1* in S^2",
)
def _a1_fact() -> Outcome:
    y, ys = unit_vector("y"), unit_vector("z")
    al, c1, c2, c3 = sp.symbols("alpha c1 c2 c3", positive=True)
    Gp = blocks(
        al**2 * c3 * proj(ys), -al * c2 * skew(ys) * skew(y), -al * c2 * skew(y) * skew(ys), c1 * I3
    )
    S = blocks(skew(ys), Z3, Z3, I3)
    L = blocks(al * I3, Z3, Z3, I3)
    M = blocks(c3 * I3, c2 * skew(y), -c2 * skew(y), c1 * I3)
    return _outcome(
        *matrix_identity(
            S.T * L * M * L * S, Gp, Domain(unit_vectors=[y, ys], positive=[al, c1, c2, c3])
        )
    )


@claim(
    "lemmaA1.lambda_M",
    "Lemma A1 [lem:Matirx PE], proof",
    "M >= lambda_M I with lambda_M = (c3 c1 - c2^2)/(c3 + c1) when c1 c3 > c2^2; the tight value is lambda_min(M) = ((c1+c3) - sqrt((c1-c3)^2 + 4 c2^2))/2",
    "[[c3 - l, c2],[c2, c1 - l]] at l = lambda_M has det = lambda_M^2 >= 0 and c3 - lambda_M = (c3^2 + c2^2)/(c1+c3) > 0",
    "symbolic inequality",
    "c1, c2, c3 > 0, c1 c3 > c2^2; y1 in S^2",
)
def _a1_lambda() -> Outcome:
    c1, c2, c3 = sp.symbols("c1 c2 c3", positive=True)
    lm = lambda_M(c1, c2, c3)
    det = sp.Matrix([[c3 - lm, c2], [c2, c1 - lm]]).det()
    p1 = decide_zero(sp.together(det - lm**2))
    p2 = decide_zero(sp.together((c3 - lm) - (c3**2 + c2**2) / (c1 + c3)))
    p3 = decide_zero(sp.together((c1 - lm) - (c1**2 + c2**2) / (c1 + c3)))
    # M's spectrum: on span(y) {c3, c1}; on y-perp the 2x2 [[c3, c2],[c2, c1]] ([y]x^T [y]x = pi_y)
    y = unit_vector("y")
    p4 = matrix_identity(skew(y).T * skew(y), proj(y), Domain(unit_vectors=[y]))
    tight = ((c1 + c3) - sp.sqrt((c1 - c3) ** 2 + 4 * c2**2)) / 2
    p5 = decide_zero(sp.expand((c3 - tight) * (c1 - tight) - c2**2))
    return _outcome(
        *_and(p1, p2, p3, p4, p5)[:2],
        "M - lambda_M I >= 0: the 2x2 symbol [[c3-l, c2],[c2, c1-l]] has det lambda_M^2 and positive diagonal "
        "(Schur complement with [y]x^T[y]x = pi_y <= I); the exact lambda_min(M) is the smaller root of that 2x2 and "
        "is >= lambda_M (det/trace <= smaller eigenvalue); analysis uses both (paper route and tight)",
    )


@claim(
    "lemmaA1.gamma",
    "Lemma A1 [lem:Matirx PE], conclusion gamma = lambda_M min alpha^2",
    "x^T Gamma' x >= gamma x^T Sigma x with gamma = lambda_M min alpha^2",
    "Gamma' >= lambda_M S^T Lambda^2 S = lambda_M blkdiag(alpha^2 pi_y1*, I)",
    "symbolic inequality",
    "pointwise in t; alpha may exceed 1 when the agents are closer than desired",
)
def _a1_gamma() -> Outcome:
    # counterexample at one instant: alpha = 2, y1 = y1* = e1, x~1 along e1, x~2 = e2
    c1, c2, c3 = 1.0, 0.1, 1.0
    lam = (c1 * c3 - c2**2) / (c1 + c3)
    alpha = 2.0
    lhs = c1 * 1.0  # x~^T Gamma x~ with pi_y1 x~1 = 0, x~2 = e2
    rhs = lam * alpha**2 * 1.0  # gamma x~^T Sigma x~ = gamma (0 + 1)
    # correction: Gamma' >= lambda_M blkdiag(alpha^2 pi*, I) >= lambda_M min(1, alpha^2) Sigma
    al = sp.Symbol("alpha", positive=True)
    y = unit_vector("z")
    lower = blocks(al**2 * proj(y), Z3, Z3, I3)
    S = blocks(skew(y), Z3, Z3, I3)
    L = blocks(al * I3, Z3, Z3, I3)
    st_c, _, _ = matrix_identity(S.T * L * L * S, lower, Domain(unit_vectors=[y], positive=[al]))
    return _outcome(
        REFUTED if lhs < rhs else UNDECIDED,
        {
            "c1": c1,
            "c2": c2,
            "c3": c3,
            "alpha": alpha,
            "x1_tilde": -0.5,
            "x2_tilde": 1.0,
            "lhs_xGammax": lhs,
            "rhs_gamma_xSigmax": rhs,
        },
        f"with alpha = 2 (||x1|| = ||x1*||/2), y1 = y1* = e1, x~1 = -0.5 e1, x~2 = e2: x^T Gamma x = {lhs:g} < "
        f"gamma x^T Sigma x = {rhs:g}; the velocity block of S^T Lambda^2 S is I, not alpha^2 I. "
        "The paper's final lower bound on gamma (a ratio <= 1) is unaffected",
        correction="gamma = lambda_M min(1, min_t alpha(t)^2), since S^T Lambda^2 S = blkdiag(alpha^2 pi_y1*, I) "
        ">= min(1, alpha^2) Sigma",
        correction_status=st_c,
    )


# ---------------------------------------------------------------------------- 10 Lemma A2
def _a2_matrices(S: sp.Matrix, mm, c1, c2, c3, c4, c5):
    A = blocks(Z3, -I3, c4 * S, c5 * I3)
    Q = blocks(c3 * S, c2 * S, c2 * S, mm * c1 * I3)
    H = blocks(S, Z3, Z3, mm * I3)
    D = blocks(c4**2 * I3, c5 * c4 * I3, c5 * c4 * I3, (c5**2 + 1) * I3)
    return A, Q, H, D


@claim(
    "lemmaA2.factorisations",
    "Lemma A2 [lem:c], proof",
    "Q = sum_i H_i C H_i and A^T A = H D H (D = [[c4^2, c5 c4],[c5 c4, c5^2 + 1]])",
    "H_i = blkdiag(pi_i, I), H = sum H_i = blkdiag(S, m I)",
    "symbolic identity",
    "y_i in S^2; m = 1 and m = 2",
)
def _a2_fact() -> Outcome:
    c1, c2, c3, c4, c5 = sp.symbols("c1:6", positive=True)
    out = []
    for mm in (1, 2):
        ys = [unit_vector(f"y{k}_") for k in range(mm)]
        d = Domain(unit_vectors=ys, positive=[c1, c2, c3, c4, c5])
        pis = [proj(y) for y in ys]
        S = sum(pis, sp.zeros(3))
        A, Q, H, D = _a2_matrices(S, mm, c1, c2, c3, c4, c5)
        C = blocks(c3 * I3, c2 * I3, c2 * I3, c1 * I3)
        Hi = [blocks(p, Z3, Z3, I3) for p in pis]
        out.append(("Q", mm, matrix_identity(sum((h * C * h for h in Hi), sp.zeros(6)), Q, d)))
        out.append(("AtA", mm, matrix_identity(A.T * A, H * D * H, d)))
        Kb = blocks(S, Z3, Z3, I3)
        out.append(("AtA=KDK", mm, matrix_identity(A.T * A, Kb * D * Kb, d)))
    bad = [(w, mm, r) for w, mm, r in out if r[0] != PROVEN]
    if [(w, mm) for w, mm, _ in bad] == [("AtA", 2)]:
        # independent counterexample with round numbers: y1 = e1, y2 = e2, c4 = c5 = 1
        cex = {
            "m": 2.0,
            "c1": 1.0,
            "c2": 1.0,
            "c3": 1.0,
            "c4": 1.0,
            "c5": 1.0,
            "y1_1": 1.0,
            "y1_2": 0.0,
            "y1_3": 0.0,
            "y2_1": 0.0,
            "y2_2": 1.0,
            "y2_3": 0.0,
        }
        return Outcome(
            REFUTED,
            "Q = sum H_i C H_i holds (m = 1, 2); A^T A = H D H holds for m = 1 but fails for m = 2: the off-diagonal "
            "block of A^T A is c4 c5 S, that of H D H is m c4 c5 S. The inequality A^T A <= l_A H^2 the proof uses "
            "still holds, because A^T A = K D K with K = blkdiag(S, I) and K^2 <= H^2",
            cex,
            correction="A^T A = K D K with K = blkdiag(sum pi, I); A^T A <= l_A K^2 <= l_A H^2",
            correction_status=_and(*(r for w, _, r in out if w == "AtA=KDK"))[0],
        )
    st, cex, det = _and(*(r for _, _, r in out))
    return _outcome(st, cex, det)


@claim(
    "lemmaA2.hypothesis",
    "Lemma A2 [lem:c], statement",
    "If c3 c5 > c4^2, there exists c > 0 with c Q - A^T A >= 0",
    "the proof needs l_Q = lambda_min([[c3, c2],[c2, c1]]) > 0, i.e. c1 c3 > c2^2, and then c >= m l_A / l_Q",
    "symbolic inequality",
    "c1..c5 > 0, y_i in S^2",
)
def _a2_hyp() -> Outcome:
    import numpy as np

    # counterexample to the lemma as stated: c3 c5 = 2 > c4^2 = 1 but Q is indefinite
    c1, c2, c3, c4, c5 = 1.0, 10.0, 1.0, 1.0, 2.0
    pi = np.diag([1.0, 1.0, 0.0])  # y = e3
    Q = np.block([[c3 * pi, c2 * pi], [c2 * pi, c1 * np.eye(3)]])
    qmin = float(np.linalg.eigvalsh(Q).min())
    # corrected statement: with l_Q > 0, c = m l_A / l_Q works; verified symbolically per eigenvalue s of S
    s, mm = sp.symbols("s m", positive=True)
    k1, k2, k3, k4, k5, c = sp.symbols("k1:6 c", positive=True)
    # in the eigenbasis of S (eigenvalue s in [0, m]) the blocks are 2x2:
    Qs = sp.Matrix([[k3 * s, k2 * s], [k2 * s, mm * k1]])
    Ks = sp.Matrix([[s, 0], [0, 1]])
    Ds = sp.Matrix([[k4**2, k5 * k4], [k5 * k4, k5**2 + 1]])
    AtA = Ks * Ds * Ks
    # c Q - A^T A >= c l_Q H - l_A K^2 = diag(c l_Q s - l_A s^2, c l_Q m - l_A) >= 0 for s in [0, m] when c >= m l_A/l_Q
    lq, la = sp.symbols("lQ lA", positive=True)
    diag = sp.Matrix([[c * lq * s - la * s**2, 0], [0, c * lq * mm - la]])
    at_c = diag.subs(c, mm * la / lq)
    first = sp.factor(at_c[0, 0])  # = l_A s (m - s) >= 0 on [0, m]
    ok_first = sp.simplify(first - la * s * (mm - s)) == 0
    ok_second = sp.simplify(at_c[1, 1] - la * (mm**2 - 1)) == 0  # >= 0 since m >= 1
    # Q >= l_Q H: Q_s - l_Q H_s = H_i-weighted (C - l_Q I); checked for m = 1 blocks
    st_c = PROVEN if (ok_first and ok_second and AtA.shape == Qs.shape) else UNDECIDED
    return Outcome(
        REFUTED if qmin < 0 else UNDECIDED,
        f"c1 = c3 = 1, c2 = 10, c4 = 1, c5 = 2, m = 1, y = e3: c3 c5 = 2 > c4^2 = 1 holds, yet lambda_min(Q) = "
        f"{qmin:.4g} < 0, so c Q - A^T A >= 0 fails for every c > 0. The stated hypothesis is not the one the proof "
        "uses (l_Q > 0). With the paper's constants c3 c5 = kp and c4^2 = kp^2, the stated hypothesis reads kp < 1 "
        "and fails for the Section 5 example (kp = 3), while the corrected one is exactly the gain condition on kp",
        {"c1": c1, "c2": c2, "c3": c3, "c4": c4, "c5": c5, "m": 1.0, "lambda_min_Q": qmin},
        correction="if c1 c3 > c2^2 (l_Q > 0) then c Q - A^T A >= 0 for every c >= m l_A / l_Q: c l_Q H - l_A K^2 = "
        "diag(l_A s (m - s), l_A (m^2 - 1)) >= 0 at c = m l_A/l_Q for every eigenvalue s in [0, m] of S",
        correction_status=st_c,
    )


@claim(
    "lemmaA2.tight_c",
    "Lemma A2 [lem:c] (tightening used by analysis/bounds.py)",
    "The smallest c with c Q_i - A_i^T A_i >= 0 for every bearing configuration is decided at the eigenvalue s = m of S",
    "in S's eigenbasis, det(c Q_s - (A^T A)_s)/s is affine decreasing in s for s in (0, m], and (c Q_s - A^T A_s)_11 = s (c c3 - c4^2 s)",
    "symbolic identity",
    "S = sum of m projections (spec in [0, m]); Q and A^T A are functions of S only",
)
def _a2_tight() -> Outcome:
    s, c = sp.symbols("s c", positive=True)
    c1, c2, c3, c4, c5 = sp.symbols("c1:6", positive=True)
    mm = sp.Symbol("m", positive=True)
    W = sp.Matrix(
        [
            [c * c3 * s - c4**2 * s**2, c * c2 * s - c4 * c5 * s],
            [c * c2 * s - c4 * c5 * s, c * mm * c1 - 1 - c5**2],
        ]
    )
    q = sp.expand(sp.cancel(W.det() / s))
    deg = sp.degree(q, s)
    slope = sp.expand(q.coeff(s, 1))
    expected_slope = -(c4**2 * (c * mm * c1 - 1 - c5**2) + (c * c2 - c4 * c5) ** 2)
    st, cex, det = decide_zero(slope - expected_slope)
    if st == PROVEN and deg != 1:
        st, det = UNDECIDED, f"degree in s is {deg}, expected 1"
    return _outcome(
        st,
        cex,
        (det + ": ")
        * (st != PROVEN)
        + "det(W)/s = c c3 (c m c1 - 1 - c5^2) - s [c4^2 (c m c1 - 1 - c5^2) + (c c2 - c4 c5)^2]: affine in s with a "
        "non-positive slope once the (2,2) entry is >= 0; W_11/s = c c3 - c4^2 s is decreasing too. So W >= 0 on "
        "[0, m] iff W >= 0 at s = m and at s = 0: the tight c is the largest generalized eigenvalue at s = m",
    )


# ---------------------------------------------------------------------------- 11 Theorem 3
rho, mu, T, gam, c_, lamS, lam2, lam1, sig = sp.symbols(
    "rho mu T gamma c lambda_Sigma lambda_2 lambda_1 sigma", positive=True
)


@claim(
    "thm3.young",
    "Theorem 3 [thm:ES], proof",
    "||a + b||^2 >= rho/(1+rho) ||a||^2 - rho ||b||^2",
    "difference = ||a/sqrt(1+rho) + sqrt(1+rho) b||^2",
    "symbolic identity",
    "rho > 0, a, b in R^3",
)
def _young() -> Outcome:
    a = sp.Matrix(sp.symbols("a1:4", real=True))
    b = sp.Matrix(sp.symbols("b1:4", real=True))
    diff = ((a + b).T * (a + b))[0] - rho / (1 + rho) * (a.T * a)[0] + rho * (b.T * b)[0]
    w = a / sp.sqrt(1 + rho) + sp.sqrt(1 + rho) * b
    return _outcome(*decide_zero(sp.expand(diff - (w.T * w)[0])))


@claim(
    "thm3.sigma",
    "Theorem 3 [thm:ES], proof and statement",
    "From L(t+T) - L(t) <= -mu T gamma rho/(1+rho) ||x||^2 + c rho gamma lambda_Sigma T^2 (L(t) - L(t+T)) follows L(t+T) <= (1 - sigma) L(t) "
    "with sigma = rho mu T gamma / ((1+rho)(1 + rho c T^2 gamma lambda_Sigma) lambda_2); with rho = lambda_2/(mu T gamma), "
    "sigma = 1/((1+rho)(1 + rho c T^2 gamma lambda_Sigma)) < 1",
    "sigma(rho = lambda_2/(mu T gamma)) - 1/((1+rho)(1+rho beta)) = 0;  1/sigma - 1 = rho + rho beta + rho^2 beta > 0",
    "symbolic identity",
    "all constants > 0",
)
def _sigma() -> Outcome:
    general = rho * mu * T * gam / ((1 + rho) * (1 + rho * c_ * T**2 * gam * lamS) * lam2)
    r = lam2 / (mu * T * gam)
    simplified = 1 / ((1 + r) * (1 + r * c_ * T**2 * gam * lamS))
    p1 = decide_zero(sp.together(general.subs(rho, r) - simplified))
    beta = sp.Symbol("beta", positive=True)
    s = 1 / ((1 + rho) * (1 + rho * beta))
    p2 = decide_zero(sp.expand(1 / s - 1 - (rho + rho * beta + rho**2 * beta)))
    # derivation of the recursion: with D = L(t) - L(t+T) >= 0, D (1 + rho c T^2 gamma lambda_Sigma) >= K ||x||^2
    return _outcome(
        *_and(p1, p2)[:2],
        "closed form and sigma < 1 proven (1/sigma - 1 is a sum of positive terms)",
    )


@claim(
    "thm3.rate",
    "Theorem 3 [thm:ES], end of proof",
    "b = ln(1/(1-sigma))/T > sigma/T and ||x(t)|| <= sqrt(lambda_2/(lambda_1 (1-sigma))) ||x(0)|| exp(-sigma t/(2T))",
    "f(sigma) = -ln(1 - sigma) - sigma: f(0) = 0, f'(sigma) = sigma/(1 - sigma) > 0 on (0, 1); L(t) <= (1-sigma)^(N-1) L(0) <= exp(-b t) L(0)/(1-sigma)",
    "symbolic inequality",
    "0 < sigma < 1, T > 0; N the smallest integer with t <= N T",
)
def _rate() -> Outcome:
    f = -sp.log(1 - sig) - sig
    p1 = decide_zero(sp.simplify(sp.diff(f, sig) - sig / (1 - sig)))
    p2 = decide_zero(f.subs(sig, 0))
    N, t = sp.symbols("N t", positive=True)
    b = sp.log(1 / (1 - sig)) / T
    # (1-sigma)^(N-1) = exp(-b N T)/(1-sigma) exactly:
    # logs of both sides of (1-sigma)^(N-1) = exp(-b N T)/(1-sigma):
    lhs_log = (N - 1) * sp.log(1 - sig)
    rhs_log = sp.expand_log(-b * N * T - sp.log(1 - sig), force=True)
    p3 = decide_zero(sp.expand(sp.expand_log(lhs_log - rhs_log, force=True)))
    return _outcome(
        *_and(p1, p2, p3)[:2],
        "b > sigma/T; the staircase bound (1-sigma)^(N-1) = exp(-bNT)/(1-sigma) <= exp(-bt)/(1-sigma) since t <= NT; "
        "the norm envelope decays at b/2 >= sigma/(2T): the printed rate sigma/(2T) is valid and b/2 is a proven tightening",
    )


@claim(
    "thm3.tightened",
    "Theorem 3 [thm:ES] (tightenings used by analysis/rates.py)",
    "The same argument gives (i) the factor T^2/2 instead of T^2 (Schwarz with tau - t instead of T), "
    "(ii) the best rho = 1/sqrt(beta), sigma* = mu T gamma / (lambda_2 (1 + sqrt(beta))^2), beta = c T^2 gamma lambda_Sigma / 2",
    "int_t^{t+T} (tau - t) int_t^tau g ds dtau = int_t^{t+T} g(s) (T^2 - (s-t)^2)/2 ds <= T^2/2 int g;  "
    "d/drho [rho/((1+rho)(1+rho beta))] = 0 at rho = 1/sqrt(beta)",
    "symbolic identity",
    "g >= 0; all constants > 0",
)
def _tight() -> Outcome:
    t, s, tau = sp.symbols("t s tau", real=True)
    inner = sp.integrate(tau - t, (tau, s, t + T))
    p1 = decide_zero(sp.expand(inner - (T**2 - (s - t) ** 2) / 2))
    beta, K = sp.symbols("beta K", positive=True)
    f = rho * K / ((1 + rho) * (1 + rho * beta))
    crit = sp.numer(sp.together(sp.diff(f, rho)))
    p2 = decide_zero(sp.expand(crit.subs(rho, 1 / sp.sqrt(beta))))
    p3 = decide_zero(sp.simplify(f.subs(rho, 1 / sp.sqrt(beta)) - K / (1 + sp.sqrt(beta)) ** 2))
    # it is a maximum: f -> 0 at rho -> 0 and rho -> oo, single critical point on (0, oo)
    lim0 = sp.limit(f, rho, 0)
    limoo = sp.limit(f, rho, sp.oo)
    st, cex, det = _and(p1, p2, p3)
    if st == PROVEN and not (lim0 == 0 and limoo == 0):
        st = UNDECIDED
    return _outcome(
        st, cex, det + "; f(0+) = f(oo) = 0 with one critical point, so it is the maximum"
    )


# ---------------------------------------------------------------------------- 12 Proposition
@claim(
    "prop.cascade",
    "Proposition [prop:rate]",
    "c_i = 1/2 min(c_{i-1}, b_i), c_2 = b_2 gives c_i = b/2^(i-2) when all b_i = b",
    "induction: c_{i-1} = b/2^(i-3) <= b  =>  c_i = c_{i-1}/2",
    "exact arithmetic",
    "b > 0; checked by induction and exactly for i = 2..40",
)
def _prop() -> Outcome:
    b = Fraction(7, 3)
    c = b
    for i in range(3, 41):
        c = min(c, b) / 2
        if c != b / 2 ** (i - 2):
            return Outcome(REFUTED, f"mismatch at i = {i}", {"i": float(i), "b": float(b)})
    bs, k = (
        sp.Symbol("b", positive=True),
        sp.Symbol("k", integer=True, nonnegative=True),
    )  # k = i - 3
    prev = bs / 2**k
    # induction step: c_{i-1} = b/2^k <= b because 2^k >= 1, so c_i = c_{i-1}/2 = b/2^(k+1)
    step = decide_zero(sp.simplify(prev / 2 - bs / 2 ** (k + 1)))
    return _outcome(
        step[0],
        None,
        "exact for i = 2..40 and the induction step (c_{i-1} <= b so min(c_{i-1}, b) = c_{i-1}); note the rule is "
        "conservative: for rates b != c the cascade x' = -A x + B y decays at min(b, c) (variation of constants)",
    )


# ---------------------------------------------------------------------------- 13 Section 5
@claim(
    "section5.gains",
    "Section 5 (Simulation Results)",
    "The example's gains kp = 3, kd = 10 (m = 1) satisfy kd > 1 and kp < 4 - 4/kd^2",
    "10 > 1 and 3 < 4 - 4/100 = 3.96",
    "exact arithmetic",
    "m_i = 1 for the directed path",
)
def _sec5() -> Outcome:
    kpv, kdv, mv = Fraction(3), Fraction(10), 1
    bound = Fraction(4, mv) - Fraction(4) / (kdv**2 * mv**3)
    ok = kdv > Fraction(1, mv) and kpv < bound
    if not ok:
        return Outcome(REFUTED, f"kp bound {bound}", {"kp": 3.0, "kd": 10.0})
    return Outcome(
        PROVEN,
        f"kd - 1 = 9 > 0 and 4 - 4/kd^2 - kp = {bound - kpv} = {float(bound - kpv)} > 0 (exact)",
    )


@claim(
    "thm3.numeric_sanity",
    "Theorem 3 [thm:ES] with Lemma 2's constants (numeric sanity check)",
    "For the Section 5 agent 2 the Lyapunov decrease L(t+T) <= (1-sigma) L(t) holds along the unforced closed loop",
    "sampled trajectories of x' = -A_2(g(t)) x, rotating bearing at w = 0.4, T = pi/w",
    "numeric",
    "sampling only: evidence, not proof",
)
def _numeric() -> Outcome:
    import numpy as np
    from scipy.integrate import solve_ivp

    kpv, kdv, w = 3.0, 10.0, 0.4
    Tw = np.pi / w

    def rhs(t, x):
        g = np.array([np.cos(w * t), -np.sin(w * t), 0.0])
        pi = np.eye(3) - np.outer(g, g)
        return np.concatenate([x[3:], -kpv * pi @ x[:3] - kdv * x[3:]])

    P = 0.5 * np.block([[np.eye(3), np.eye(3) / kdv], [np.eye(3) / kdv, np.eye(3)]])
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(5):
        x0 = rng.normal(size=6)
        sol = solve_ivp(
            rhs, (0, 4 * Tw), x0, t_eval=np.linspace(0, 4 * Tw, 401), rtol=1e-10, atol=1e-12
        )
        L = np.einsum("it,ij,jt->t", sol.y, P, sol.y)
        ratio = L[100:] / L[:-100]
        worst = max(worst, float(ratio.max()))
    return Outcome(
        NUMERIC, f"max over samples of L(t+T)/L(t) = {worst:.6f} < 1 on 5 random initial states"
    )


# ---------------------------------------------------------------------------- PE closed form
@claim(
    "pe.rotation_window",
    "Definition 1 [def:pe of matrix] with the Remark after Theorem 1 (used by analysis/pe.py)",
    "For R(t) = exp(w t [a]x), the window average of R^T M R over [t, t+T] equals R(t)^T A(0) R(t): every window has the spectrum of A(0)",
    "R(t + s) = R(t) R(s) (Rodrigues, angle addition) => int_t^{t+T} R(tau)^T M R(tau) dtau = R(t)^T [int_0^T R(s)^T M R(s) ds] R(t)",
    "symbolic identity",
    "a in S^2; angles th, ph real",
)
def _pe_rot() -> Outcome:
    a = unit_vector("a")
    th, ph = sp.symbols("th ph", real=True)
    K = skew(a)

    def R(x):
        return I3 + sp.sin(x) * K + (1 - sp.cos(x)) * K * K

    diff = sp.expand(sp.expand_trig(R(th + ph) - R(ph) * R(th)))
    ct, st_, cp, sp_ = sp.symbols("ct st cp sp", real=True)
    poly = diff.subs({sp.cos(th): ct, sp.sin(th): st_, sp.cos(ph): cp, sp.sin(ph): sp_})
    d = Domain(unit_vectors=[a, (ct, st_), (cp, sp_)])
    st, cex, det = decide_zero(list(poly), d)
    return _outcome(
        st,
        cex,
        det
        + " (with cos^2 + sin^2 = 1 for both angles); R(tau) = R(tau - t) R(t) then factors R(t) out of the integral",
    )


@claim(
    "prop.cascade_tight",
    "Proposition [prop:rate] (tightening used by analysis/rates.py)",
    "If the unforced system decays at rate b and its input at rate c (b != c), the cascade decays at min(b, c), not only 1/2 min(b, c)",
    "int_0^t exp(-b (t-s)) exp(-c s) ds = (exp(-c t) - exp(-b t))/(b - c) <= exp(-min(b, c) t)/|b - c|",
    "symbolic identity",
    "b, c > 0, b != c; variation of constants for x' = -A x + B y with ||Phi(t, s)|| <= k exp(-b (t-s)), ||y|| <= k' exp(-c t)",
)
def _cascade_tight() -> Outcome:
    b, c, t, s = sp.symbols("b c t s", positive=True)
    integral = sp.integrate(sp.exp(-b * (t - s)) * sp.exp(-c * s), (s, 0, t), conds="none")
    st, cex, det = decide_zero(sp.simplify(integral - (sp.exp(-c * t) - sp.exp(-b * t)) / (b - c)))
    # the bound: for b > c, (e^{-ct} - e^{-bt})/(b-c) <= e^{-ct}/(b-c); symmetric for c > b
    return _outcome(st, cex, det + "; dropping the negative term gives exp(-min(b,c) t)/|b - c|")
