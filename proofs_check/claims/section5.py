"""Section 5 [sec:sim]: the paper's example (pyramid rotating about z)."""

from __future__ import annotations

import functools
import itertools
from fractions import Fraction

import sympy as sp

from ..arbeval import exact_sign
from ..core import (
    EV_EXACT,
    EV_INTERVAL,
    EV_NUMERIC,
    NUMERIC,
    PROVEN,
    REFUTED,
    UNDECIDED,
    Step,
    decide_zero,
)
from ..registry import claim
from ._symbols import finish

# p_i*(0) of Section 5, exact
DESIRED = {
    1: sp.Matrix([0, 0, 0]),
    2: sp.Matrix([0, 1, 0]),
    3: sp.Matrix([sp.sqrt(3) / 2, sp.Rational(1, 2), 0]),
    4: sp.Matrix([sp.Rational(1, 2), sp.sqrt(3) / 2, 1]),
}
EDGES = [(2, 1), (3, 2), (4, 3)]  # (i, j): i measures j


@claim(
    "section5.gains",
    "Section 5 (Simulation Results)",
    "The example's gains kp = 3, kd = 10 (m = 1) satisfy kd > 1 and kp < 4 - 4/kd^2",
    "10 > 1 and 3 < 4 - 4/100 = 3.96",
    "exact arithmetic",
    "m_i = 1 for the directed path",
)
def _sec5():
    return gains_outcome(Fraction(3), Fraction(10), 1)


def gains_outcome(kpv: Fraction, kdv: Fraction, mv: int):
    """section5.gains for given gains (the tests' mutant passes other values)."""
    bound = Fraction(4, mv) - Fraction(4) / (kdv**2 * mv**3)
    ok = kdv > Fraction(1, mv) and kpv < bound
    step = Step(
        "kd > 1/m and kp < 4/m - 4/(kd^2 m^3) (exact)",
        PROVEN if ok else REFUTED,
        EV_EXACT,
        f"kd - 1/m = {kdv - Fraction(1, mv)} {'>' if kdv > Fraction(1, mv) else '<='} 0 and "
        f"4/m - 4/(kd^2 m^3) - kp = {bound - kpv} {'>' if kpv < bound else '<='} 0",
        None if ok else {"kp": kpv, "kd": kdv, "m": mv, "bound": bound},
    )
    return finish(
        [step],
        f"kd - 1/m = {kdv - Fraction(1, mv)} and 4/m - 4/(kd^2 m^3) - kp = {bound - kpv} "
        f"= {float(bound - kpv)} (exact)",
    )


@claim(
    "section5.not_bearing_rigid",
    "Section 5: 'the desired formation is not bearing rigid but relaxed bearing rigid'",
    "The desired pyramid with the path graph 2->1, 3->2, 4->3 is not infinitesimally bearing rigid at any t: the bearing rigidity "
    "matrix has a kernel vector that is not a translation or scaling (rank < d n - d - 1 = 8)",
    "R_B = [pi_ij/||p_ij|| (e_j - e_i)^T (x) I3]_{(i,j) in E};  rank R_B <= sum rank pi_ij = 2 |E| = 6",
    "exact arithmetic",
    "Zhao & Zheng's criterion (d = 3, n = 4); the rank is the same at every t since p*(t) is a similarity of p*(0)",
)
def _sec5_rigid():
    rows = []
    for i, j in EDGES:
        p = DESIRED[j] - DESIRED[i]
        n2 = (p.T * p)[0]
        pi = sp.eye(3) - p * p.T / n2
        blk = sp.zeros(3, 12)
        blk[:, 3 * (j - 1) : 3 * j] = pi
        blk[:, 3 * (i - 1) : 3 * i] = -pi
        rows.append(blk)
    RB = sp.Matrix.vstack(*rows)
    need = 3 * 4 - 3 - 1
    # witness of a non-trivial infinitesimal bearing motion: agent 4 slides along its only bearing
    v = sp.zeros(12, 1)
    v[9:12, 0] = DESIRED[3] - DESIRED[4]
    # trivial motions: translations 1 (x) e_k and the scaling p*
    trivial = [sp.Matrix([sp.eye(3)[:, k] for _ in range(4)]) for k in range(3)]
    trivial.append(sp.Matrix.vstack(*(DESIRED[i] for i in (1, 2, 3, 4))))
    W = sp.Matrix.hstack(*trivial, v)
    kernel = decide_zero(list(RB * v))
    # a nonzero 5x5 minor of [trivial | v] proves v is not a trivial motion (rank 5)
    rows5, minor, sign = None, sp.Integer(0), None
    for pick in itertools.combinations(range(12), 5):
        minor = sp.expand(W.extract(list(pick), list(range(5))).det())
        sign, _ = exact_sign(minor)
        if sign:
            rows5 = pick
            break
    ok = kernel[0] == PROVEN and bool(sign)
    step = Step(
        "a non-trivial infinitesimal bearing motion: R_B v = 0, v not in span(translations, scaling)",
        PROVEN if ok else UNDECIDED,
        EV_EXACT
        if minor.is_Rational
        else EV_INTERVAL,  # sqrt(3) in p*: the minor's sign from an arb ball
        f"v moves agent 4 along p3* - p4*: R_B v = 0 ({kernel[2]}); the 5x5 minor of [1 (x) e1..e3, p*, v] "
        f"on rows {rows5} is {minor} != 0 ({'exact' if minor.is_Rational else 'sign from an arb ball'}), so ker R_B "
        f"has dimension > 4 and rank R_B < {need}",
    )
    return finish(
        [step],
        f"rank R_B < {need}: not infinitesimally bearing rigid; PE (relaxed rigidity) is checked by bearcert pe",
    )


@claim(
    "section5.rate_order",
    "Section 5: 'the convergence of x~21 is the fastest and of x~43 the slowest' (with Proposition [prop:rate])",
    "For the linearised cascade in the rotating frame the rate of x~_ij is min over i and its ancestors of the followers' exact local "
    "rates b_k, so rate(x~21) >= rate(x~32) >= rate(x~43); the certified lower bounds of the Proposition are strictly ordered "
    "(b, b/2, b/4)",
    "block-triangular linearisation: spec = union of the blocks' spectra; nested ancestor sets {2} < {2,3} < {2,3,4}",
    "numeric",
    "the local rates b_k are floating-point eigenvalues (evidence); the ordering of the bounds is exact",
)
def _sec5_order():
    import numpy as np

    w, kp, kd = 0.4, 3.0, 10.0
    K = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    rates = {}
    for i, j in EDGES:
        d = np.array([float(v) for v in DESIRED[j] - DESIRED[i]])
        pi = np.eye(3) - np.outer(d, d) / (d @ d)
        M = np.block([[w * K, np.eye(3)], [-kp * pi, w * K - kd * np.eye(3)]])
        rates[i] = float(-np.max(np.linalg.eigvals(M).real))
    edge_rate = {f"x{i}{j}": min(rates[k] for k in range(2, i + 1)) for i, j in EDGES}
    b = Fraction(1)
    bounds = [b, b / 2, b / 4]
    steps = [
        Step(
            "the Proposition's bounds are strictly ordered (exact)",
            PROVEN if bounds[0] > bounds[1] > bounds[2] else REFUTED,
            EV_EXACT,
            "c_2 = b > c_3 = b/2 > c_4 = b/4",
        ),
        Step(
            "local rates of the followers' rotating-frame blocks (floating point)",
            NUMERIC,
            EV_NUMERIC,
            "b_2, b_3, b_4 = "
            + ", ".join(f"{rates[k]:.6g}" for k in (2, 3, 4))
            + "; edge rates "
            + ", ".join(f"{k} {v:.6g}" for k, v in edge_rate.items()),
        ),
    ]
    out = finish(
        steps,
        "the ordering holds weakly for the exponential rates (min over nested sets) and strictly for the bounds; "
        f"b_2 = b_3 = {rates[2]:.6g} (bearings in the rotation plane), b_4 = {rates[4]:.6g}",
        data={"local_rates": {str(k): v for k, v in rates.items()}, "edge_rates": edge_rate},
    )
    return out


def _half_turn_average(d: sp.Matrix) -> sp.Matrix:
    """(1/pi) int_0^pi pi(R(s)^T d) ds for R(s) the rotation about e_z (exact, sympy integrate)."""
    s = sp.Symbol("s", real=True)
    Rz = sp.Matrix([[sp.cos(s), -sp.sin(s), 0], [sp.sin(s), sp.cos(s), 0], [0, 0, 1]])
    g = Rz.T * d / sp.sqrt((d.T * d)[0])
    M = sp.eye(3) - g * g.T
    return M.applyfunc(lambda e: _half_turn_mean(sp.expand(e), s))


@functools.cache
def _monomial_integral(a: int, b: int) -> sp.Expr:
    """int_0^pi cos(s)^a sin(s)^b ds (sympy integrate, once per monomial)."""
    s = sp.Symbol("s", real=True)
    return sp.integrate(sp.cos(s) ** a * sp.sin(s) ** b, (s, 0, sp.pi))


def _half_turn_mean(e: sp.Expr, s: sp.Symbol) -> sp.Expr:
    """(1/pi) int_0^pi e ds for e a polynomial in cos(s), sin(s): linearity of the integral, each
    monomial integrated by sympy (the same value as integrating e, far fewer integrations)."""
    c, si = sp.Dummy("c"), sp.Dummy("s")
    try:
        P = sp.Poly(e.xreplace({sp.cos(s): c, sp.sin(s): si}), c, si)
    except sp.PolynomialError:
        P = None
    if P is None or P.free_symbols - {c, si} or P.as_expr().has(s):
        return sp.expand(sp.integrate(e, (s, 0, sp.pi)) / sp.pi)
    return sp.expand(sum(k * _monomial_integral(a, b) for (a, b), k in P.terms()) / sp.pi)


@claim(
    "section5.relaxed_rigid",
    "Section 5: 'the desired formation is not bearing rigid but relaxed bearing rigid' (Definition [def:relaxedLFF])",
    "Every follower's desired bearing of the pyramid rotating about e_z is PE over the half-turn window T = pi/w: "
    "mu_21 = mu_32 = 1/2 exactly, mu_43 > 0; with the similarity motion the formation is relaxed bearing rigid",
    "A = (1/T) int_0^T pi(g_ij*(t)) dt = (1/pi) int_0^pi pi(R(s)^T d_ij) ds (every window: pe.rotation_window)",
    "exact arithmetic",
    "w != 0 (either sign: time reversal), T = pi/|w|; d_ij = p_j*(0) - p_i*(0) as in Section 5",
)
def _sec5_relaxed():
    return relaxed_rigid_outcome()


HALF = sp.Rational(1, 2)


def relaxed_rigid_outcome(level: sp.Rational = HALF):
    """section5.relaxed_rigid with the in-plane level claimed to be ``level`` (tests mutate it)."""
    from ..steps import psd_rational

    steps: list[Step] = []
    levels = {}
    for i, j in EDGES:
        d = DESIRED[j] - DESIRED[i]
        A = _half_turn_average(d)
        name = f"x{i}{j}"
        if d[2] == 0:  # in the rotation plane: A = diag(1/2, 1/2, 1), level exactly 1/2
            st = psd_rational(
                f"{name}: A - mu I >= 0, mu = {level} (A = {list(A)})",
                A - level * sp.eye(3),
                what="A - mu I",
            )
            singular = (A - level * sp.eye(3)).det() == 0
            steps.append(st)
            steps.append(
                Step(
                    f"{name}: A - mu I is singular, so mu_{i}{j} = {level} exactly",
                    PROVEN if singular else UNDECIDED,
                    EV_EXACT,
                    f"det(A - mu I) = {(A - level * sp.eye(3)).det()}",
                )
            )
            levels[name] = str(level)
            continue
        minors = [sp.expand(A[:k, :k].det()) for k in (1, 2, 3)]
        signs = [exact_sign(mm)[0] for mm in minors]
        ok = signs == [1, 1, 1]
        steps.append(
            Step(
                f"{name}: A > 0 (leading principal minors > 0, Arb balls), so mu_{i}{j} > 0",
                PROVEN if ok else UNDECIDED,
                EV_EXACT
                if all(mm.is_Rational for mm in minors)
                else EV_INTERVAL,  # pi in A: arb balls
                "minors " + ", ".join(exact_sign(mm)[1] for mm in minors),
            )
        )
        levels[name] = "> 0"
    return finish(
        steps,
        "every follower's bearing is PE over a half turn: "
        + ", ".join(f"mu_{k[1:]} {v}" for k, v in levels.items()),
        data={"levels": levels},
    )
