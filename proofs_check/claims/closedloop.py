"""Section 4: the closed-loop error equations and the Lyapunov identity."""

from __future__ import annotations

import sympy as sp

from ..core import EV_IDENTITY, Domain, Step, blocks, proj, unit_vector
from ..registry import claim
from ..steps import from_result, matrix_eq, rule
from ._symbols import I3, Z3, finish, kd, kp, lyapunov_identity, lyapunov_matrices, m, sym3, vec3


def cascade_b_steps(*, m_coeff: sp.Expr | None = None) -> list[Step]:
    """Steps of closedloop.cascade_B for any N_i (|N_i| = m_i symbolic) and any N_j.

    A generic neighbour l of i stands for every member of N_i (the per-term identity is proven for
    symbols), the finite sum is the kernel rule ``finite-sum``, and the assembly is an identity in
    the aggregated symbols S = sum_l pi_il (symmetric), m = m_i, U = u_j - u_j*, W = sum_l (kp pi_il
    p~_jl + kd v~_jl).  ``m_coeff`` replaces the coefficient kd m of v~_ij in the assembly (a test
    mutation)."""
    g = unit_vector("g")  # g_il, l a generic member of N_i (l = j allowed: p~_jj = v~_jj = 0)
    pij, vij, pjl, vjl = (vec3(n) for n in ("a", "b", "c", "e"))
    dl = sp.Symbol("dl", positive=True)
    Pil = dl * sp.Matrix(g)  # the actual p_il, so pi_il p_il = 0
    pil, vil = pij + pjl, vij + vjl  # p~_il = p~_ij + p~_jl (p_il = p_ij + p_jl, same for p*)
    # one term of [eq:ui]: -kp pi_il p*_il + kd v~_il
    term_law = -kp * proj(g) * (Pil - pil) + kd * vil
    term = matrix_eq(
        "one term of [eq:ui], generic l in N_i: -kp pi_il p*_il + kd v~_il = (kp pi_il p~_ij + kd v~_ij) + "
        "(kp pi_il p~_jl + kd v~_jl), p*_il = p_il - p~_il, pi_il p_il = 0, p~_il = p~_ij + p~_jl "
        "(p~_jj = v~_jj = 0 for l = j); with j := q, l := q it is agent j's own term kp_j pi_jq p~_jq + kd_j v~_jq",
        term_law,
        (kp * proj(g) * pij + kd * vij) + (kp * proj(g) * pjl + kd * vjl),
        Domain(unit_vectors=[g], positive=[dl, kp, kd], real=[*pij, *vij, *pjl, *vjl]),
    )
    summed = rule(
        "sum over N_i (any m_i = |N_i|) and over N_j: u_i - u_i* = kp S_i p~_ij + kd m_i v~_ij + W, "
        "u_j - u_j* = sum_{q in N_j} (kp_j pi_jq p~_jq + kd_j v~_jq) (0 for the leader, N_1 empty)",
        "finite-sum",
        [term],
        "a_l = the l-th term of [eq:ui], S_i = sum_l pi_il, sum_l kd v~_ij = m_i kd v~_ij, "
        "W = sum_l (kp pi_il p~_jl + kd v~_jl)",
    )
    S, U, W = sym3("S"), vec3("U"), vec3("W")
    x = sp.Matrix([*pij, *vij])
    mc = kd * m if m_coeff is None else m_coeff
    ui_minus = kp * S * pij + mc * vij + W  # u_i - u_i* after the sum
    # [eq:states_f]: (p~_ij', v~_ij') = (v~_ij, U - (u_i - u_i*))
    lhs = sp.Matrix([*vij, *(U - ui_minus)])
    A = blocks(Z3, -I3, kp * S, kd * m * I3)  # A_i of [eq:Ai_Pi]
    Bx = sp.Matrix([*sp.zeros(3, 1), *(U - W)])
    assembled = matrix_eq(
        "x~_ij' = -A_i x~_ij + B x_up for symbolic m_i and S_i = sum_l pi_il (any symmetric S): "
        "B x_up = [0; (u_j - u_j*) - W]",
        lhs,
        -A * x + Bx,
        Domain(positive=[kp, kd, m], real=[*pij, *vij, *S, *U, *W]),
    )
    # the first follower: N_2 = {1}, j = 1 (leader: U = 0), the only l is j itself (W = 0), m_2 = 1
    gj = unit_vector("h")
    dj = sp.Symbol("dj", positive=True)
    Pj1 = dj * sp.Matrix(gj)
    first = blocks(Z3, -I3, kp * proj(gj), kd * I3)
    lhs1 = sp.Matrix([*vij, *(-(-kp * proj(gj) * (Pj1 - pij) + kd * vij))])
    first_step = matrix_eq(
        "first follower: B = 0 ([eq:dotx_1]), from the control law with N_2 = {1}, u_1 = u_1*",
        lhs1,
        -first * x,
        Domain(unit_vectors=[gj], positive=[dj, kp, kd], real=[*pij, *vij]),
    )
    return [term, summed, assembled, first_step]


@claim(
    "closedloop.cascade_B",
    "eqs. [eq:states_f], [eq:ui], [eq:Ai_Pi], [eq:dotx_1], [eq:3states_12], [eq:states_i_re]",
    "Under the control law, x~_ij' = -A_i(g_i) x~_ij + B x_up for every neighbour set N_i (any m_i = |N_i|, "
    "symbolic) and any N_j, with B derived explicitly; for the first follower B = 0 ([eq:dotx_1])",
    "B x_up = [0; (u_j - u_j*) - kp sum_{l in N_i, l != j} pi_il p~_jl - kd sum_{l != j} v~_jl], "
    "u_j - u_j* = sum_{q in N_j} (kp pi_jq p~_jq + kd v~_jq) (0 for the leader)",
    "symbolic identity",
    "a generic neighbour l of i (the per-term identity is proven for symbols standing for any member of N_i), the "
    "finite sum by the kernel rule finite-sum, the assembly for symbolic m_i and a symmetric S_i = sum_l pi_il; "
    "actual bearings g in S^2 with pi_g p = 0; p~_il = p~_ij + p~_jl",
)
def _closedloop():
    return finish(
        cascade_b_steps(),
        "x~_ij' = -A_i x~_ij + B x_up holds with the B above for every N_i and m_i (entries are gains times "
        "projections: bounded); for i = 2 (leader neighbour, u_1 = u_1*) B = 0, which is [eq:dotx_1]",
    )


@claim(
    "lyapunov.identity",
    "eqs. [eq:Ai_Pi], [eq:Qi_Sigmai], [eq:dotL1]",
    "A_i^T P_i + P_i A_i = Q_i for every m_i, so d/dt (x^T P_i x) = -x^T Q_i x along x' = -A_i x",
    "A = [[0,-I],[kp S, kd m I]], P = 1/2 [[I, I/(kd m)],[I/(kd m), I]], Q = sum_j [[kp/(kd m) pi, kp/2 pi],[kp/2 pi, (kd - 1/(kd m^2)) I]]",
    "symbolic identity",
    "symbolic m > 0 and an arbitrary symmetric S; and explicitly S = sum of m projections for m = 1, 2, 3",
)
def _lyap():
    S = sp.Matrix(3, 3, lambda r, c: sp.Symbol(f"S{min(r, c)}{max(r, c)}", real=True))
    A, P, Q = lyapunov_matrices(m, S)
    steps = [
        from_result(
            "A^T P + P A = Q, symbolic m, symmetric S",
            lyapunov_identity(Q, A, P, Domain(positive=[kp, kd, m], real=list(S.free_symbols))),
            EV_IDENTITY,
        )
    ]
    for mm in (1, 2, 3):
        ys = [unit_vector(f"y{k}_") for k in range(mm)]
        Sm = sum((proj(y) for y in ys), sp.zeros(3))
        A, P, Q = lyapunov_matrices(mm, Sm)
        steps.append(
            from_result(
                f"A^T P + P A = Q, m = {mm} explicit bearings",
                lyapunov_identity(Q, A, P, Domain(unit_vectors=ys, positive=[kp, kd])),
                EV_IDENTITY,
            )
        )
    return finish(steps, "identity holds for symbolic m and for m = 1, 2, 3 with explicit bearings")
