"""Section 4: the closed-loop error equations and the Lyapunov identity."""

from __future__ import annotations

import sympy as sp

from ..core import EV_IDENTITY, Domain, blocks, proj, unit_vector
from ..registry import claim
from ..steps import from_result, matrix_eq
from ._symbols import I3, Z3, finish, kd, kp, lyapunov_identity, lyapunov_matrices, m


@claim(
    "closedloop.cascade_B",
    "eqs. [eq:states_f], [eq:ui], [eq:dotx_1], [eq:3states_12], [eq:states_i_re]",
    "Under the control law, x~_ij' = -A_i(g_i) x~_ij + B x_up, with B derived explicitly; for the first follower B = 0 ([eq:dotx_1]). "
    "Special case checked: N_i = {j, l} (m_i = 2) and N_j = {q} (m_j = 1)",
    "B x_up = [0; (u_j - u_j*) - kp sum_{l in N_i, l != j} pi_il p~_jl - kd sum_{l != j} v~_jl], "
    "u_j - u_j* = sum_{q in N_j} (kp pi_jq p~_jq + kd v~_jq) (0 for the leader)",
    "symbolic identity",
    "N_i = {j, l} (m_i = 2), N_j = {q}; actual bearings g in S^2 with pi_g p = 0; p~_il = p~_ij + p~_jl",
)
def _closedloop():
    gj, gl, gq = unit_vector("g"), unit_vector("h"), unit_vector("k")
    syms = lambda n: sp.Matrix(sp.symbols(f"{n}1:4", real=True))  # noqa: E731
    pij, vij, pjl, vjl, pjq, vjq = (syms(n) for n in ("a", "b", "c", "e", "f", "w"))
    dj, dl, dq = sp.symbols("dj dl dq", positive=True)
    kpj, kdj = sp.symbols("kpj kdj", positive=True)
    Pij, Pil, Pjq = dj * sp.Matrix(gj), dl * sp.Matrix(gl), dq * sp.Matrix(gq)
    pil, vil = pij + pjl, vij + vjl
    ui_minus = kp * (proj(gj) * pij + proj(gl) * pil) + kd * (vij + vil)
    star = lambda P, e: P - e  # noqa: E731
    ui_law = -kp * (proj(gj) * star(Pij, pij) + proj(gl) * star(Pil, pil)) + kd * (vij + vil)
    uj_minus = -kpj * proj(gq) * star(Pjq, pjq) + kdj * vjq
    vdot = uj_minus - ui_law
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
    steps = [
        matrix_eq("u_i - u_i* = kp sum pi p~ + kd sum v~ (pi p = 0)", ui_law, ui_minus, d),
        matrix_eq("x~_ij' = -A_i x~_ij + B x_up", lhs, -A * x + Bx, d),
        matrix_eq("first follower: B = 0 ([eq:dotx_1])", lhs1, -first * x, d),
    ]
    return finish(
        steps,
        "x~_ij' = -A_i x~_ij + B x_up holds with the B above (entries are gains times projections: bounded); "
        "for i = 2 (leader neighbor, u_1 = u_1*) B = 0, which is [eq:dotx_1]",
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
