"""Section 2 (Preliminaries): projections, Lemma 1 [lem:Q_norm]; the Remark after Theorem 1."""

from __future__ import annotations

import sympy as sp

from ..core import Domain, Step, proj, skew, unit_vector
from ..registry import claim
from ..steps import identity, matrix_eq, rule
from ._symbols import I3, finish, generic_psd_sum


@claim(
    "proj.identities",
    "Section 2 (Preliminaries), definition of pi_y",
    "pi_y = -[y]x[y]x, pi_y is idempotent and PSD, and pi_y p = 0 for p parallel to y",
    "pi_y = I - y y^T = -[y]x^2;  pi_y^2 = pi_y;  x^T pi_y x = ||y x x||^2 >= 0;  pi_y (s y) = 0",
    "symbolic identity",
    "y in S^2 (y^T y = 1), s real",
)
def _proj():
    y = unit_vector("y")
    x = sp.Matrix(sp.symbols("x1:4", real=True))
    s = sp.Symbol("s", real=True)
    d = Domain(unit_vectors=[y], real=[*x, s])
    P = proj(y)
    cross = skew(y) * x
    steps = [
        matrix_eq("pi_y = -[y]x^2", P, -skew(y) * skew(y), d),
        matrix_eq("pi_y^2 = pi_y", P * P, P, d),
        identity(
            "x^T pi_y x = ||y x x||^2 (a square: PSD)",
            (x.T * P * x)[0] - (cross.T * cross)[0],
            d,
        ),
        matrix_eq("pi_y (s y) = 0", P * (s * sp.Matrix(y)), sp.zeros(3, 1), d),
        identity(
            "I - pi_y = y y^T (so 0 <= pi_y <= I and 0 <= sum of m projections <= m I)",
            list(I3 - P - sp.Matrix(y) * sp.Matrix(y).T),
            d,
        ),
    ]
    return finish(steps, "pi_y = -[y]x^2 is idempotent, PSD (x^T pi_y x is a square) and kills y")


@claim(
    "lemma1.two_directions",
    "Lemma 1 [lem:Q_norm], condition 2",
    "Two uniformly non-collinear directions make pi_a + pi_b PE: lambda_min(pi_a + pi_b) = 1 - |a^T b|",
    "spec(pi_a + pi_b) = {2, 1 + a^T b, 1 - a^T b};  |a^T b| <= 1 - eps  =>  pi_a + pi_b >= eps I (any T)",
    "symbolic identity",
    "a, b in S^2",
)
def _lemma1():
    a, b = unit_vector("a"), unit_vector("b")
    d = Domain(unit_vectors=[a, b])
    M = proj(a) + proj(b)
    c = sum(ai * bi for ai, bi in zip(a, b))
    lam = sp.Symbol("lam")
    charpoly = (lam * I3 - M).det()
    claimed = (lam - 2) * (lam - 1 - c) * (lam - 1 + c)
    cp = identity(
        "charpoly(pi_a + pi_b) = (l - 2)(l - 1 - c)(l - 1 + c), c = a^T b",
        sp.Poly(sp.expand(charpoly - claimed), lam).all_coeffs(),
        d,
    )
    # the smallest root: 1 - |c| <= 1 + |c| <= 2 since |c| <= 1 (Cauchy-Schwarz: Lagrange identity)
    ab = sp.Matrix(a).cross(sp.Matrix(b))
    cs = identity(
        "Lagrange: 1 - (a^T b)^2 = |a x b|^2 >= 0, so |c| <= 1", 1 - c**2 - (ab.T * ab)[0], d
    )
    pointwise = rule(
        "pointwise: pi_a + pi_b >= (1 - |c|) I >= eps I",
        "rayleigh",
        [cp, cs],
        "the roots 2, 1 + c, 1 - c have minimum 1 - |c| (|c| <= 1), and 1 - |c| >= eps by hypothesis",
    )
    steps = [
        cp,
        cs,
        pointwise,
        rule(
            "pointwise bound integrates",
            "integral-monotone",
            [pointwise],
            "A = pi_a + pi_b, B = eps I: (1/T) int_t^{t+T} (pi_a + pi_b) >= eps I for every t and T",
        ),
    ]
    return finish(
        steps,
        "lambda_min(pi_a + pi_b) = 1 - |a^T b| >= eps pointwise, hence PE with mu = eps for every T",
    )


def pe_direction_steps() -> list[Step]:
    """lemma1.pe_direction for any number l of directions: a generic term is a Gram form, a finite
    sum of PSD terms is PSD, the window average is monotone."""
    gram, rest = generic_psd_sum(
        "generic direction y_i: x^T pi_{y_i} x = ||y_i x x||^2 >= 0 (a Gram form: pi_{y_i} >= 0)",
        proj,
        lambda y, x: ((skew(y) * x).T * (skew(y) * x))[0],
        "Q - pi_{y_k} = sum_{i != k} pi_{y_i} >= 0 for every l (a sum of l - 1 PSD terms)",
        "the index set {1, ..., l} minus {k}, each term x^T pi_{y_i} x >= 0 (the generic step above)",
    )
    return [
        gram,
        rest,
        rule(
            "monotonicity of the window average",
            "integral-monotone",
            [rest],
            "A = Q, B = pi_{y_k}: (1/T) int Q >= (1/T) int pi_{y_k} >= mu I",
        ),
    ]


@claim(
    "lemma1.pe_direction",
    "Lemma 1 [lem:Q_norm], condition 1",
    "If one direction y_k is PE (pi_{y_k} PE with level mu over windows T), then Q = sum_{i=1}^l pi_{y_i} is PE with "
    "the same mu and T, for every number l of directions",
    "Q - pi_{y_k} = sum_{i != k} pi_{y_i} >= 0  =>  (1/T) int Q >= (1/T) int pi_{y_k} >= mu I",
    "symbolic identity",
    "y_i in S^2; a generic direction y_i (the Gram identity is proven for symbols standing for any of them), any l "
    "by the kernel rule finite-sum",
)
def _lemma1_pe():
    return finish(
        pe_direction_steps(),
        "Q dominates each of its terms; a PE term makes Q PE with the same mu, T",
    )


@claim(
    "remark.similarity_bearings",
    "Remark after Theorem 1 [thm:shape]",
    "Under p_i(t) = c(t) + s(t) R(t)^T p_i(0), bearings are invariant to translation and scaling and rotate as g(t) = R(t)^T g(0)",
    "p_ij(t) = s R^T p_ij(0), ||p_ij(t)|| = s ||p_ij(0)||  =>  g_ij(t) = R(t)^T g_ij(0)",
    "symbolic identity",
    "R = exp(theta [a]x) by Rodrigues (a in S^2, cos^2 + sin^2 = 1), s > 0",
)
def _remark():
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
    steps = [
        matrix_eq("R^T R = I", R.T * R, I3, d),
        matrix_eq("p_ij(t) = s R^T p_ij(0)", rel, s * R.T * p0, d),
        identity("||p_ij(t)||^2 = s^2 ||p_ij(0)||^2", (rel.T * rel)[0] - s**2 * (p0.T * p0)[0], d),
    ]
    return finish(
        steps,
        "R^T R = I and p_ij(t) = s R^T p_ij(0) with ||p_ij(t)|| = s ||p_ij(0)|| (s > 0); dividing, "
        "g_ij(t) = R^T g_ij(0): translation and scale drop out",
    )
