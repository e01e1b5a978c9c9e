"""Rotating-frame error equations of a similarity motion (issue #12), the exact linear form of the
vector field, and the cap condition."""

from __future__ import annotations

import sympy as sp

from ..core import EV_MINORS, PROVEN, UNDECIDED, Domain, Step, skew, unit_vector
from ..registry import claim
from ..steps import argument, identity, matrix_eq
from ._symbols import I3, finish


def rproj(q: sp.Matrix) -> sp.Matrix:
    """pi(q) = I - q q^T / |q|^2, rational in q (no square roots)."""
    return I3 - q * q.T / (q.T * q)[0]


def _rot_z(th):
    return sp.Matrix([[sp.cos(th), -sp.sin(th), 0], [sp.sin(th), sp.cos(th), 0], [0, 0, 1]])


@claim(
    "rotating.error_equations",
    "issue #12: the rotating-frame error equations (eqs. [eq:states_f], [eq:ui] with p*_i = c + s R^T p*_i(0))",
    "With e_i = p_i - p_i*, y = R e, u = R e', R = exp(w t [a]x), s constant: y' = w K y + u and "
    "u' = w K u + sum_j [kp pi(q_ij)(y_j - y_i) + kd (u_j - u_i)], q_ij = s d_ij + y_j - y_i, d_ij = p*_j(0) - p*_i(0)",
    "R' = w K R;  R pi(p) R^T = pi(R p);  R p_ij = s d_ij + y_j - y_i;  e_i'' = sum_j [kp pi(p_ij)(e_j - e_i) + kd (e_j' - e_i')]",
    "symbolic identity",
    "explicit Rodrigues R for a = e_z, and for a generic unit axis (modulo |a| = 1, cos^2 + sin^2 = 1); s > 0 constant",
)
def _rot_eq():
    t = sp.Symbol("t", real=True)
    w, s, kp, kd = sp.symbols("w s kp kd", positive=True)
    Kz = skew((0, 0, 1))
    Rz = _rot_z(w * t)
    # generic unit axis: R = I + sin(wt) K + (1 - cos(wt)) K^2
    a = unit_vector("a")
    Ka = skew(a)
    co, si = sp.symbols("co si", real=True)
    Ra_t = I3 + sp.sin(w * t) * Ka + (1 - sp.cos(w * t)) * Ka * Ka
    dRa = Ra_t.diff(t).subs({sp.cos(w * t): co, sp.sin(w * t): si})
    Ra = Ra_t.subs({sp.cos(w * t): co, sp.sin(w * t): si})
    da = Domain(unit_vectors=[a, (co, si)], positive=[w])
    # errors as generic functions of t; after differentiating, e, e', e'' and cos, sin become symbols
    ei = sp.Matrix([sp.Function(f"ei{k}")(t) for k in range(3)])
    ej = sp.Matrix([sp.Function(f"ej{k}")(t) for k in range(3)])
    E0, E1, E2 = (sp.Matrix(sp.symbols(f"{n}1:4", real=True)) for n in ("ei", "vi", "ai"))
    F0, F1 = (sp.Matrix(sp.symbols(f"{n}1:4", real=True)) for n in ("ej", "vj"))
    c_, s_ = sp.symbols("cz sz", real=True)

    def flat(M: sp.Matrix) -> sp.Matrix:
        sub = {}
        for k in range(3):
            sub[ei[k].diff(t, 2)] = E2[k]
            sub[ei[k].diff(t)] = E1[k]
            sub[ej[k].diff(t)] = F1[k]
        M = M.subs(sub)
        M = M.subs({**{ei[k]: E0[k] for k in range(3)}, **{ej[k]: F0[k] for k in range(3)}})
        return M.subs({sp.cos(w * t): c_, sp.sin(w * t): s_})

    d = sp.Matrix(sp.symbols("d1:4", real=True))
    dz = Domain(unit_vectors=[(c_, s_)], positive=[w, s], real=[*E0, *E1, *E2, *F0, *F1, *d])
    Rf = flat(Rz)
    yi, yj = Rf * E0, Rf * F0
    ui, uj = Rf * E1, Rf * F1
    pij = s * Rf.T * d + F0 - E0  # actual relative position p_j - p_i (inertial)
    q = s * d + yj - yi
    p = sp.Matrix(sp.symbols("p1:4", real=True))
    steps = [
        matrix_eq("R' = w K R (a = e_z)", Rz.diff(t) - w * Kz * Rz, sp.zeros(3)),
        matrix_eq("R' = w K R (generic unit axis)", dRa, w * Ka * Ra, da),
        matrix_eq("R^T R = I (generic unit axis)", Ra.T * Ra, I3, da),
        identity(
            "|R p|^2 = |p|^2 (generic unit axis)",
            ((Ra * p).T * (Ra * p))[0] - (p.T * p)[0],
            Domain(unit_vectors=[a, (co, si)], real=list(p)),
        ),
        matrix_eq(
            "R (|p|^2 I - p p^T) R^T = |p|^2 I - (R p)(R p)^T, hence R pi(p) R^T = pi(R p) (generic unit axis)",
            Ra * ((p.T * p)[0] * I3 - p * p.T) * Ra.T,
            (p.T * p)[0] * I3 - (Ra * p) * (Ra * p).T,
            Domain(unit_vectors=[a, (co, si)], real=list(p)),
        ),
        matrix_eq("R p_ij = s d_ij + y_j - y_i (a = e_z)", Rf * pij, q, dz),
        matrix_eq(
            "R (e_j - e_i) = y_j - y_i and R (e_j' - e_i') = u_j - u_i",
            Rf * sp.Matrix.hstack(F0 - E0, F1 - E1),
            sp.Matrix.hstack(yj - yi, uj - ui),
            dz,
        ),
        matrix_eq("y' = w K y + u (a = e_z)", flat((Rz * ei).diff(t)), w * Kz * yi + ui, dz),
        matrix_eq(
            "u' = w K u + R e'' (a = e_z)",
            flat((Rz * ei.diff(t)).diff(t)),
            w * Kz * ui + Rf * E2,
            dz,
        ),
        argument(
            "assembling u'",
            "with e_i'' = sum_j [kp pi(p_ij)(e_j - e_i) + kd (e_j' - e_i')] (closedloop.cascade_B's u_i - u_i*, using "
            "pi(p_ij) p*_ij = -pi(p_ij) p~_ij), R e_i'' = sum_j [kp R pi(p_ij) R^T R (e_j - e_i) + kd R (e_j' - e_i')] = "
            "sum_j [kp pi(q_ij)(y_j - y_i) + kd (u_j - u_i)] by the steps above; the same differentiation holds for a "
            "generic axis since only R' = w K R, R^T R = I and R pi(p) R^T = pi(R p) are used",
        ),
    ]
    return finish(
        steps,
        "the rotating-frame system is autonomous: the time enters only through R, which cancels",
    )


@claim(
    "rotating.linear_form",
    "issue #12: the exact linear form of the rotating-frame vector field and its linearisation",
    "pi(q_ij)(y_j - y_i) = -s pi(q_ij) d_ij, so the vector field is exactly M(G) Z with G the current projectors; at Z = 0 its "
    "Jacobian has the blocks pi(d_ij)",
    "q = s d + (y_j - y_i), pi(q) q = 0;  d/dZ [pi(q(Z)) (y_j - y_i)] at Z = 0 = pi(d) d(y_j - y_i)",
    "symbolic identity",
    "s > 0, d != 0, y_j - y_i such that q != 0",
)
def _rot_lin():
    s = sp.Symbol("s", positive=True)
    d = sp.Matrix(sp.symbols("d1:4", real=True))
    yi = sp.Matrix(sp.symbols("yi1:4", real=True))
    yj = sp.Matrix(sp.symbols("yj1:4", real=True))
    q = s * d + yj - yi
    f = rproj(q) * (yj - yi)
    J = f.jacobian([*yi, *yj]).subs({**{v: 0 for v in yi}, **{v: 0 for v in yj}})
    Pd = rproj(d)
    dom = Domain(positive=[s], real=[*d, *yi, *yj])
    steps = [
        matrix_eq("pi(q)(y_j - y_i) = -s pi(q) d", f, -s * rproj(q) * d, dom),
        matrix_eq("Jacobian at Z = 0: [-pi(d), pi(d)]", J, sp.Matrix.hstack(-Pd, Pd), dom),
    ]
    return finish(steps, "the vector field is linear in Z with coefficients the current projectors")


@claim(
    "rotating.cap_norm",
    "issue #12: the cap condition, the projector distance",
    "For unit g, h: ||pi(g) - pi(h)||_2 = sin(angle(g, h))",
    "pi(g) - pi(h) = h h^T - g g^T has characteristic polynomial l (l^2 - (1 - (g^T h)^2))",
    "symbolic identity",
    "g, h in S^2; angle in [0, pi] so sin >= 0",
)
def _cap_norm():
    g, h = unit_vector("g"), unit_vector("h")
    lam = sp.Symbol("lam")
    D = (I3 - sp.Matrix(g) * sp.Matrix(g).T) - (I3 - sp.Matrix(h) * sp.Matrix(h).T)
    c = sum(x * y for x, y in zip(g, h))
    cp = sp.Poly(sp.expand((lam * I3 - D).det() - lam * (lam**2 - (1 - c**2))), lam).all_coeffs()
    steps = [
        identity(
            "charpoly(pi(g) - pi(h)) = l (l^2 - (1 - (g^T h)^2))", cp, Domain(unit_vectors=[g, h])
        ),
        argument(
            "spectral norm of a symmetric matrix",
            "the 2-norm of the symmetric difference is its largest |eigenvalue| = sqrt(1 - cos^2) = sin(angle) (>= 0 on [0, pi])",
        ),
    ]
    return finish(steps, "||pi(g) - pi(h)|| = sin(angle(g, h)) exactly")


def cap_angle_steps(*, sq_sign: int = 1) -> list[Step]:
    """Steps of rotating.cap_angle (``sq_sign = -1`` is a test mutation)."""
    x = sp.Symbol("x", real=True)  # component of v along d (|d| = 1, d = e1)
    S = sp.Symbol("S", positive=True)  # sin(theta), 0 < S < 1
    r2 = sp.Symbol("r2", nonnegative=True)  # |v_perp|^2
    # cos(angle(d + v, d)) >= cos(theta)  <=>  (1 + x)^2 (1 - C^2) >= C^2 r2 with C^2 = 1 - S^2 (when 1 + x > 0)
    f = (1 + x) ** 2 * S**2 - (1 - S**2) * r2
    worst = f.subs(r2, S**2 - x**2)
    e = sp.Symbol("e", positive=True)  # S = 1 - e
    low = sp.expand((1 - S).subs(S, 1 - e))
    return [
        identity(
            "at the worst |v_perp|^2 = sin^2 - x^2: f = (x + sin^2)^2 >= 0",
            sp.expand(worst - sq_sign * (x + S**2) ** 2),
        ),
        Step(
            "f decreases in |v_perp|^2 (coefficient -cos^2 theta <= 0)",
            PROVEN if sp.expand(sp.diff(f, r2) + (1 - S**2)) == 0 else UNDECIDED,
            EV_MINORS,
            f"df/d|v_perp|^2 = {sp.diff(f, r2)} = -cos^2(theta)",
        ),
        Step(
            "1 + x >= 1 - sin(theta) > 0 for theta < pi/2 (so squaring keeps the inequality)",
            PROVEN if low.is_positive else UNDECIDED,
            EV_MINORS,
            f"with sin(theta) = 1 - e, e > 0: 1 - sin(theta) = {low}",
        ),
        argument(
            "normalisation",
            "angles are invariant under scaling and rotation, so |d| = 1, d = e1 and v = (x, v_perp) with x^2 + |v_perp|^2 <= "
            "sin^2(theta); cos(angle) = (1 + x)/|d + v| >= cos(theta) iff (1 + x)^2 sin^2 >= cos^2 |v_perp|^2 (1 + x > 0); "
            "cos is decreasing on [0, pi], so angle(d + v, d) <= theta",
        ),
    ]


@claim(
    "rotating.cap_angle",
    "issue #12: the cap condition, perturbation of a bearing",
    "If |v| <= |d| sin(theta) with 0 < theta < pi/2, then angle(d + v, d) <= theta",
    "|d| = 1, d = e1, v = (x, v_perp): (1 + x)^2 sin^2 - cos^2 |v_perp|^2 >= (x + sin^2)^2 >= 0",
    "symbolic inequality",
    "d != 0; 0 < theta < pi/2",
)
def _cap_angle():
    return finish(
        cap_angle_steps(),
        "the relative position stays in the cap of half-angle theta around its desired value",
    )
