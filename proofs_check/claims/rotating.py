"""Rotating-frame error equations of a similarity motion (issue #12), the exact linear form of the
vector field, and the cap condition."""

from __future__ import annotations

import sympy as sp

from ..core import (
    EV_DERIVATIVE,
    EV_IDENTITY,
    EV_SIGN,
    PROVEN,
    UNDECIDED,
    Domain,
    Step,
    skew,
    unit_vector,
)
from ..registry import claim
from ..steps import identity, matrix_eq, rule
from ._symbols import I3, finish


def rproj(q: sp.Matrix) -> sp.Matrix:
    """pi(q) = I - q q^T / |q|^2, rational in q (no square roots)."""
    return I3 - q * q.T / (q.T * q)[0]


@claim(
    "rotating.error_equations",
    "issue #12: the rotating-frame error equations (eqs. [eq:states_f], [eq:ui] with p*_i = c + s R^T p*_i(0))",
    "With e_i = p_i - p_i*, y = R e, u = R e', R = exp(w t [a]x), s constant: y' = w K y + u and "
    "u' = w K u + sum_j [kp pi(q_ij)(y_j - y_i) + kd (u_j - u_i)], q_ij = s d_ij + y_j - y_i, d_ij = p*_j(0) - p*_i(0)",
    "R' = w K R;  R pi(p) R^T = pi(R p);  R p_ij = s d_ij + y_j - y_i;  e_i'' = sum_j [kp pi(p_ij)(e_j - e_i) + kd (e_j' - e_i')]",
    "symbolic identity",
    "a generic unit axis, R by Rodrigues (modulo |a| = 1, cos^2 + sin^2 = 1); s > 0 constant",
)
def _rot_eq():
    t = sp.Symbol("t", real=True)
    w, s = sp.symbols("w s", positive=True)
    # generic unit axis: R = I + sin(wt) K + (1 - cos(wt)) K^2
    a = unit_vector("a")
    Ka = skew(a)
    co, si = sp.symbols("co si", real=True)
    Ra_t = I3 + sp.sin(w * t) * Ka + (1 - sp.cos(w * t)) * Ka * Ka
    ei = sp.Matrix([sp.Function(f"ei{k}")(t) for k in range(3)])
    E0, E1, E2 = (sp.Matrix(sp.symbols(f"{n}1:4", real=True)) for n in ("ei", "vi", "ai"))

    def flat(M: sp.Matrix) -> sp.Matrix:
        """e, e', e'' and cos(wt), sin(wt) as symbols after differentiating."""
        sub = {}
        for k in range(3):
            sub[ei[k].diff(t, 2)] = E2[k]
            sub[ei[k].diff(t)] = E1[k]
        # exact structural replacement (xreplace): the keys occur verbatim after diff
        M = M.xreplace(sub).xreplace({ei[k]: E0[k] for k in range(3)})
        return M.xreplace({sp.cos(w * t): co, sp.sin(w * t): si})

    Ra = flat(Ra_t)
    da = Domain(unit_vectors=[a, (co, si)], positive=[w])
    x = sp.Matrix(sp.symbols("x1:4", real=True))  # e_j - e_i
    d = sp.Matrix(sp.symbols("d1:4", real=True))
    p = sp.Matrix(sp.symbols("p1:4", real=True))
    dx = Domain(unit_vectors=[a, (co, si)], positive=[s], real=[*x, *d, *p])
    de = Domain(unit_vectors=[a, (co, si)], positive=[w], real=[*E0, *E1, *E2])
    # the assembling step as an identity of non-commuting symbols: R pi(p) x - pi(q) R x is a sum of
    # brackets that vanish by the steps above (R, Rt = R^T, P = pi(p), Pr = pi(R p), Pq = pi(q))
    Rn, Rt, Pn, Pr, Pq, Xn = sp.symbols("R Rt P Pr Pq X", commutative=False)
    assembled = sp.expand(
        Rn * Pn * Xn
        - Pq * Rn * Xn
        - ((Rn * Pn * Rt - Pr) * Rn * Xn + Rn * Pn * (1 - Rt * Rn) * Xn + (Pr - Pq) * Rn * Xn)
    )
    steps = [
        matrix_eq("R' = w K R (generic unit axis)", flat(Ra_t.diff(t)), w * Ka * Ra, da),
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
        matrix_eq(
            "R p_ij = s d_ij + y_j - y_i with p_ij = s R^T d_ij + e_j - e_i (generic unit axis)",
            Ra * (s * Ra.T * d + x),
            s * d + Ra * x,
            dx,
        ),
        matrix_eq(
            "y' = w K y + u, y = R e, u = R e' (generic unit axis)",
            flat((Ra_t * ei).diff(t)),
            w * Ka * Ra * E0 + Ra * E1,
            de,
        ),
        matrix_eq(
            "u' = w K u + R e'' (generic unit axis)",
            flat((Ra_t * ei.diff(t)).diff(t)),
            w * Ka * Ra * E1 + Ra * E2,
            de,
        ),
        Step(
            "assembling u': R pi(p_ij)(e_j - e_i) = pi(q_ij)(y_j - y_i), so R e_i'' = sum_j [kp pi(q_ij)"
            "(y_j - y_i) + kd (u_j - u_i)] (e_i'' from closedloop.cascade_B's u_i - u_i*)",
            PROVEN if assembled == 0 else UNDECIDED,
            EV_IDENTITY,
            "R P X - Pq R X = (R P Rt - Pr) R X + R P (1 - Rt R) X + (Pr - Pq) R X holds in the free "
            f"(non-commutative) ring (expanded difference: {assembled}); the brackets vanish by "
            "R pi(p) R^T = pi(R p), R^T R = I and R p_ij = q_ij (steps above); the kd term is "
            "R (e_j' - e_i') = u_j - u_i by the definition of u (linear)",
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
    J = f.jacobian([*yi, *yj]).xreplace({**{v: 0 for v in yi}, **{v: 0 for v in yj}})
    Pd = rproj(d)
    dom = Domain(positive=[s], real=[*d, *yi, *yj])
    steps = [
        matrix_eq("pi(q)(y_j - y_i) = -s pi(q) d", f, -s * rproj(q) * d, dom),
        matrix_eq("Jacobian at Z = 0: [-pi(d), pi(d)]", J, sp.Matrix.hstack(-Pd, Pd), dom),
    ]
    return finish(steps, "the vector field is linear in Z with coefficients the current projectors")


def _ch_consequence() -> Step:
    """(k I - D^2)^2 = k (k I - D^2) in the commutative algebra Q[k][D] modulo D^3 - k D."""
    dd, kk = sp.symbols("D k")
    rem = sum(
        sp.reduced(sp.expand(e), [dd**3 - kk * dd], dd, kk)[1] ** 2
        for e in ((kk - dd**2) ** 2 - kk * (kk - dd**2), dd**4 - kk * dd**2)
    )
    return Step(
        "upper bound: E = k I - D^2 (symmetric) has E^2 = k E, so k x^T E x = |E x|^2 >= 0 and "
        "|D x|^2 = x^T D^2 x <= k |x|^2 (k = 1 - c^2 > 0)",
        PROVEN if rem == 0 else UNDECIDED,
        EV_IDENTITY,
        f"(k - D^2)^2 - k (k - D^2) and D^4 - k D^2 reduced modulo D^3 - k D (Cayley-Hamilton step "
        f"above) in Q[k, D]: remainders {'0' if rem == 0 else 'nonzero'}"
        " (D commutes with itself, so the reduction is valid for the matrix)",
    )


@claim(
    "rotating.cap_norm",
    "issue #12: the cap condition, the projector distance",
    "For unit g, h: ||pi(g) - pi(h)||_2 = sin(angle(g, h))",
    "pi(g) - pi(h) = h h^T - g g^T has characteristic polynomial l (l^2 - (1 - (g^T h)^2))",
    "symbolic identity",
    "g, h in S^2; angle = acos(g^T h) in [0, pi]; ||.||_2 = max |D x|/|x| (upper bound and a maximiser checked)",
)
def _cap_norm():
    g, h = unit_vector("g"), unit_vector("h")
    lam = sp.Symbol("lam")
    D = (I3 - sp.Matrix(g) * sp.Matrix(g).T) - (I3 - sp.Matrix(h) * sp.Matrix(h).T)
    c = sum(x * y for x, y in zip(g, h))
    cp = sp.Poly(sp.expand((lam * I3 - D).det() - lam * (lam**2 - (1 - c**2))), lam).all_coeffs()
    k = 1 - c**2
    Dg = D * sp.Matrix(g)
    cc = sp.Symbol("c", real=True)
    charpoly_step = identity(
        "charpoly(pi(g) - pi(h)) = l (l^2 - (1 - (g^T h)^2))", cp, Domain(unit_vectors=[g, h])
    )
    steps = [
        charpoly_step,
        rule(
            "Cayley-Hamilton: D^3 = (1 - c^2) D, c = g^T h",
            "cayley-hamilton",
            [charpoly_step],
            "p(l) = l^3 - (1 - c^2) l",
        ),
        _ch_consequence(),
        identity(
            "attained: x = D g has |x|^2 = g^T D^2 g = k (> 0 unless g = +-h, where D = 0) and "
            "|D x|^2 = g^T D^4 g = k g^T D^2 g = k |x|^2 (D^4 = k D^2, step above)",
            (Dg.T * Dg)[0] - k,
            Domain(unit_vectors=[g, h]),
        ),
        identity(
            "||D||_2 = sqrt(k) = sin(angle(g, h)): sin(acos(c)) = sqrt(1 - c^2) (angle in [0, pi])",
            sp.sin(sp.acos(cc)) - sp.sqrt(1 - cc**2),
            Domain(real=[cc], ranges={cc: (-1.0, 1.0)}),
        ),
    ]
    return finish(steps, "||pi(g) - pi(h)|| = sin(angle(g, h)) exactly")


def cap_angle_steps(*, sq_sign: int = 1) -> list[Step]:
    """Steps of rotating.cap_angle for a general d != 0 (``sq_sign = -1`` is a test mutation).

    With D2 = |d|^2, p = d^T v, V2 = |v|^2 <= S^2 D2 (S = sin theta): cos angle(d + v, d) >= cos theta
    iff d^T (d + v) > 0 and f = (D2 + p)^2 - (1 - S^2) D2 (D2 + 2 p + V2) >= 0."""
    dv, vv = sp.Matrix(sp.symbols("d1:4", real=True)), sp.Matrix(sp.symbols("v1:4", real=True))
    D2, V2 = (dv.T * dv)[0], (vv.T * vv)[0]
    p = (dv.T * vv)[0]
    S = sp.Symbol("S", positive=True)  # sin(theta), 0 < S < 1
    P2, W2, q = sp.symbols("D2 V2 p", real=True)
    f = (P2 + q) ** 2 - (1 - S**2) * P2 * (P2 + 2 * q + W2)
    u = sp.Symbol("u", positive=True)
    xu = (1 - u) / (1 + u)  # covers (-1, 1)
    dacos = sp.diff(sp.acos(sp.Symbol("x", real=True)), sp.Symbol("x", real=True))
    dacos_u = sp.factor(dacos.subs(sp.Symbol("x", real=True), xu))
    cross = dv.cross(vv)
    dom = Domain(real=[*dv, *vv], positive=[S], ranges={S: (0.05, 0.95)})
    return [
        identity(
            "|d + v|^2 = D2 + 2 p + V2 and d^T (d + v) = D2 + p (D2 = |d|^2, p = d^T v, V2 = |v|^2)",
            [((dv + vv).T * (dv + vv))[0] - (D2 + 2 * p + V2), (dv.T * (dv + vv))[0] - (D2 + p)],
            dom,
        ),
        identity(
            "at the worst V2 = S^2 D2: f = (p + S^2 D2)^2 >= 0",
            sp.expand(f.subs(W2, S**2 * P2) - sq_sign * (q + S**2 * P2) ** 2),
            Domain(real=[P2, q], positive=[S]),
        ),
        Step(
            "f decreases in V2 (coefficient -cos^2(theta) D2 <= 0), so f >= 0 for every V2 <= S^2 D2",
            PROVEN if sp.expand(sp.diff(f, W2) + (1 - S**2) * P2) == 0 else UNDECIDED,
            EV_DERIVATIVE,
            f"df/dV2 = {sp.factor(sp.diff(f, W2))}",
        ),
        identity(
            "Lagrange: S^2 D2^2 - p^2 = D2 (S^2 D2 - V2) + |d x v|^2 >= 0, so |p| <= S D2 and "
            "d^T (d + v) = D2 + p >= (1 - S) D2 > 0 (the cosine is positive, squaring keeps the order)",
            S**2 * D2**2 - p**2 - (D2 * (S**2 * D2 - V2) + (cross.T * cross)[0]),
            dom,
        ),
        Step(
            "acos is decreasing on (-1, 1): cos angle(d + v, d) >= cos(theta) gives angle <= theta",
            PROVEN if dacos_u.is_negative else UNDECIDED,
            EV_SIGN,
            f"d/dx acos(x) = {dacos}; at x = (1 - u)/(1 + u), u > 0: {dacos_u}",
        ),
    ]


@claim(
    "rotating.cap_angle",
    "issue #12: the cap condition, perturbation of a bearing",
    "If |v| <= |d| sin(theta) with 0 < theta < pi/2, then angle(d + v, d) <= theta",
    "D2 = |d|^2, p = d^T v, V2 = |v|^2 <= sin^2 D2: (D2 + p)^2 - cos^2 D2 |d + v|^2 >= (p + sin^2 D2)^2 >= 0",
    "symbolic inequality",
    "d != 0; 0 < theta < pi/2",
)
def _cap_angle():
    return finish(
        cap_angle_steps(),
        "the relative position stays in the cap of half-angle theta around its desired value",
    )
