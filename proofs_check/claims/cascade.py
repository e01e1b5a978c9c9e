"""Theorem 2 [thm:fullstate], Lemma 3 [lem:3agent] and the Proposition [prop:rate]: the cascade step."""

from __future__ import annotations

from fractions import Fraction

import sympy as sp

from ..core import EV_EXACT, EV_OPEN, EV_SIGN, PROVEN, REFUTED, UNDECIDED, Domain, Step
from ..registry import claim
from ..steps import given, identity, monotone, rule
from ._symbols import finish

HYPOTHESIS_H = (
    "H: for every follower i, the transition matrix Phi_i(t, s) of the unforced error system x' = -A_i(g_i(t)) x along "
    "the ACTUAL bearings g_i(t) obeys ||Phi_i(t, s)|| <= K_i exp(-b_i (t - s)) for all t >= s >= 0, uniformly in s. "
    "Theorem 3 gives such a bound from s = 0 with constants that depend on the initial error through gamma (alpha), "
    "and g_i(t) depends on the upstream errors, so neither the uniformity in s nor K_i is established in general; "
    "the paper's Lemma 3 / Theorem 2 (via Khalil Thm 4.9) take this step without proof"
)


def integral_bound_steps(*, role: str = "claim") -> list[Step]:
    """int_0^t e^{-b (t-s)} e^{-c s} ds = (e^{-ct} - e^{-bt})/(b - c) <= e^{-min(b,c) t}/|b - c|."""
    b, c, t, s = sp.symbols("b c t s", positive=True)
    integrand = sp.exp(-b * (t - s)) * sp.exp(-c * s)
    F = sp.exp(-b * t) * sp.exp((b - c) * s) / (b - c)  # an antiderivative in s (b != c)
    closed = (sp.exp(-c * t) - sp.exp(-b * t)) / (b - c)
    d = sp.Symbol("d", positive=True)  # b = c + d > c (the other case is symmetric)
    anti = identity(
        "F(s) = e^{-b t} e^{(b - c) s}/(b - c): F' = e^{-b(t-s)} e^{-c s} and F(t) - F(0) = (e^{-ct} - e^{-bt})/(b - c)",
        [sp.diff(F, s) - integrand, F.subs(s, t) - F.subs(s, 0) - closed],
        role=role,
    )
    return [
        anti,
        rule(
            "int_0^t e^{-b(t-s)} e^{-c s} ds = (e^{-ct} - e^{-bt})/(b - c)",
            "fundamental-theorem",
            [anti],
            "f(s) = e^{-b(t-s)} e^{-c s} on [0, t], b != c, F above",
            role=role,
        ),
        identity(
            "dropping the negative term: for b = c + d, d > 0, the bound e^{-ct}/d minus the "
            "integral is e^{-(c+d)t}/d (> 0: a positive exponential over d > 0)",
            sp.exp(-c * t) / d - closed.subs(b, c + d) - sp.exp(-(c + d) * t) / d,
            role=role,
            note="c > b is the same with b, c swapped",
        ),
    ]


def resonant_bound_steps(*, role: str = "claim") -> list[Step]:
    """t e^{-a t} <= e^{-a' t}/(e (a - a')) for 0 < a' < a, t >= 0."""
    t, dd = sp.symbols("t d", positive=True)  # d = a - a'
    ap, e = sp.symbols("a' e", positive=True)
    h = t * sp.exp(-dd * t)
    return [
        identity(
            "h(t) = t e^{-d t}: h'(t) = e^{-d t} (1 - d t)",
            sp.diff(h, t) - sp.exp(-dd * t) * (1 - dd * t),
            role=role,
            note="h' > 0 for t < 1/d and < 0 after: h is maximal at t = 1/d",
        ),
        identity(
            "h(1/d) = 1/(e d)",
            h.subs(t, 1 / dd) - 1 / (sp.E * dd),
            role=role,
            note="so t e^{-a t} = h(t) e^{-a' t} <= e^{-a' t}/(e (a - a'))",
        ),
        Step(
            "glue: h' > 0 before 1/d and h' < 0 after (the sign of 1 - d t), so h <= h(1/d)",
            PROVEN if (1 - dd * t).subs(t, (1 - e) / dd).is_positive
            and (-(1 - dd * t).subs(t, (1 + e) / dd)).is_positive
            else UNDECIDED,
            EV_SIGN,
            f"t = (1 - e)/d: 1 - d t = {sp.expand((1 - dd * t).subs(t, (1 - e) / dd))}; "
            f"t = (1 + e)/d: 1 - d t = {sp.expand((1 - dd * t).subs(t, (1 + e) / dd))} (e > 0); "
            "e^{-d t} > 0",
            role=role,
        ),
        identity(
            "glue: t e^{-a t} = h(t) e^{-a' t} with a = a' + d",
            t * sp.exp(-(ap + dd) * t) - h * sp.exp(-ap * t),
            role=role,
        ),
    ]


@claim(
    "prop.cascade",
    "Proposition [prop:rate]",
    "Conditional on hypothesis H (cascade.hypothesis_H, undecided): the cascade rates c_i = 1/2 min(c_{i-1}, b_i), "
    "c_2 = b_2; checked here: the recursion gives c_i = b/2^(i-2) when all b_i = b",
    "induction: c_{i-1} = b/2^(i-3) <= b  =>  c_i = c_{i-1}/2",
    "exact arithmetic",
    "b > 0; checked by induction and exactly for i = 2..40",
)
def _prop():
    b = Fraction(7, 3)
    c = b
    bad = None
    for i in range(3, 41):
        c = min(c, b) / 2
        if c != b / 2 ** (i - 2):
            bad = i
            break
    bs = sp.Symbol("b", positive=True)
    k = sp.Symbol("k", integer=True, nonnegative=True)
    steps = [
        Step(
            "exact recursion for i = 2..40 (b = 7/3)",
            PROVEN if bad is None else REFUTED,
            EV_EXACT,
            "c_i = b/2^(i-2) exactly" if bad is None else f"mismatch at i = {bad}",
            None if bad is None else {"i": bad, "b": b},
        ),
        identity(
            "induction step: (b/2^k)/2 = b/2^(k+1), with b/2^k <= b",
            bs / 2**k / 2 - bs / 2 ** (k + 1),
        ),
    ]
    return finish(
        steps,
        "conditional on H: only the recursion's closed form is checked; that the cascade has these rates at all is "
        "the cascade step, which rests on hypothesis H (cascade.hypothesis_H, undecided). The rule is conservative: "
        "for rates b != c the cascade decays at min(b, c) (prop.cascade_tight)",
    )


def cascade_tight_steps(*, constant: sp.Expr | None = None) -> list[Step]:
    """prop.cascade_tight: variation of constants on the stated bounds, the integral bound, and the
    envelope as a nonnegative combination (``constant`` replaces M: a test mutation)."""
    hPhi = given("transition bound", "||Phi(t, s)|| <= k exp(-b (t - s)) for all t >= s >= 0 (hypothesis H for this follower)")
    hy = given("input bound", "|y(s)| <= k' exp(-c s) for s >= 0 and ||B(s)|| <= beta, b != c")
    vc = rule(
        "|x(t)| <= k e^{-b t} |x(0)| + k beta k' int_0^t e^{-b(t-s)} e^{-c s} ds",
        "variation-of-constants",
        [hPhi, hy],
        "x' = -A(t) x + B(t) y(t): x(t) = Phi(t, 0) x(0) + int_0^t Phi(t, s) B(s) y(s) ds, then the triangle inequality "
        "and the two bounds",
    )
    k, kk, beta, X0, t = sp.symbols("k k' beta X0 t", positive=True)
    I_, Eb, Em, g = sp.symbols("I E_b E_m g", positive=True)  # the integral, e^{-bt}, e^{-min(b,c) t}, |b - c|
    M = k * X0 + k * beta * kk / g if constant is None else constant
    combo = identity(
        "M e^{-min(b,c) t} - [k e^{-bt} |x(0)| + k beta k' I] = k |x(0)| [E_m - E_b] + k beta k' [E_m/|b - c| - I], "
        "M = k |x(0)| + k beta k'/|b - c|",
        sp.together(M * Em - (k * X0 * Eb + k * beta * kk * I_) - (k * X0 * (Em - Eb) + k * beta * kk * (Em / g - I_))),
        Domain(positive=[k, kk, beta, X0, I_, Eb, Em, g]),
        note="[E_m/|b - c| - I] >= 0 is the integral bound above; weights k |x(0)|, k beta k' >= 0",
    )
    a_ = sp.Symbol("a", positive=True)
    dec = monotone("E_m - E_b >= 0: e^{-a t} is non-increasing in a and min(b, c) <= b", sp.exp(-a_ * t), a_, increasing=False)
    return [hPhi, hy, vc, *integral_bound_steps(), combo, dec]


@claim(
    "prop.cascade_tight",
    "Proposition [prop:rate] (tightening used by analysis/rates.py)",
    "If the unforced system's transition matrix obeys ||Phi(t, s)|| <= k exp(-b (t - s)) for all t >= s >= 0 (hypothesis H "
    "for this follower) and its input |y(t)| <= k' exp(-c t) with ||B|| <= beta, b != c, the cascade x' = -A(t) x + B(t) y "
    "decays at min(b, c), not only 1/2 min(b, c): |x(t)| <= (k |x(0)| + k beta k'/|b - c|) exp(-min(b, c) t)",
    "int_0^t exp(-b (t-s)) exp(-c s) ds = (exp(-c t) - exp(-b t))/(b - c) <= exp(-min(b, c) t)/|b - c|",
    "symbolic identity",
    "b, c > 0, b != c; variation of constants for x' = -A x + B y with ||Phi(t, s)|| <= k exp(-b (t-s)), ||y|| <= k' exp(-c t)",
)
def _cascade_tight():
    return finish(
        cascade_tight_steps(),
        "variation of constants on the stated bounds (kernel rule), the integral bound and the envelope: machine-checked; "
        "the transition bound is hypothesis H (cascade.hypothesis_H) where this is used",
    )


@claim(
    "cascade.tie_factor",
    "Proposition [prop:rate] tie case (the 0.99 factor of analysis/tolerances.py RATE_TIE_FACTOR, used by rates.py)",
    "When b = c the variation-of-constants integral is t e^{-b t}, and t e^{-b t} <= e^{-0.99 b t}/(e 0.01 b): the tie rate 0.99 b "
    "with constant 1/(e 0.01 b)",
    "t e^{-a t} <= e^{-a' t}/(e (a - a')) for 0 < a' < a, with a' = 0.99 a",
    "symbolic identity",
    "a > 0, t >= 0",
)
def _tie():
    a = sp.Symbol("a", positive=True)
    steps = [
        identity(
            "int_0^t e^{-a(t-s)} e^{-a s} ds = t e^{-a t}",
            (
                sp.integrate(
                    sp.exp(-a * (sp.Symbol("t", positive=True) - sp.Symbol("s")))
                    * sp.exp(-a * sp.Symbol("s")),
                    (sp.Symbol("s"), 0, sp.Symbol("t", positive=True)),
                )
                - sp.Symbol("t", positive=True) * sp.exp(-a * sp.Symbol("t", positive=True))
            ),
        ),
        *resonant_bound_steps(),
        identity(
            "with a' = 99 a/100: 1/(e (a - a')) = 1/(e 0.01 a)",
            1 / (sp.E * (a - sp.Rational(99, 100) * a)) - 1 / (sp.E * a / 100),
        ),
    ]
    return finish(
        steps, "the 0.99 tie factor and its constant are exact consequences of the resonant bound"
    )


@claim(
    "cascade.hypothesis_H",
    "Lemma 3 [lem:3agent], Theorem 2 [thm:fullstate] (the cascade step via Khalil Thm 4.9); used by analysis cascade envelopes",
    "The unforced transition matrix of every follower obeys its Theorem 3 envelope from any initial time (hypothesis H)",
    HYPOTHESIS_H,
    "open",
    "not decidable in general by this toolkit; the validated route (validated.*) replaces it where it succeeds",
)
def _hyp_h():
    steps = [
        Step("hypothesis H", UNDECIDED, EV_OPEN, HYPOTHESIS_H),
    ]
    return finish(steps, "undecided: " + HYPOTHESIS_H)


@claim(
    "thm2.cascade_step",
    "Lemma 3 [lem:3agent] and Theorem 2 [thm:fullstate]: ES of the unforced system + bounded B + ES input => ES of the cascade",
    "x~_ij' = -A_i x~_ij + B x_up is ES when x~_ij' = -A_i x~_ij is ES uniformly (hypothesis H), B is bounded and x_up -> 0 exponentially",
    "||x(t)|| <= K e^{-b t} ||x(0)|| + K ||B|| int_0^t e^{-b (t-s)} K' e^{-c s} ds",
    "symbolic inequality",
    "as in the paper; the uniform envelope of the unforced system is hypothesis H",
)
def _thm2():
    from ..core import Domain, proj, unit_vector

    y = unit_vector("y")
    x = sp.Matrix(sp.symbols("x1:4", real=True))
    steps = [
        identity(
            "B is bounded: ||pi_y x||^2 = ||x||^2 - (y^T x)^2 <= ||x||^2 (entries of B are gains times projections)",
            ((proj(y) * x).T * (proj(y) * x))[0] - (x.T * x)[0] + (sp.Matrix(y).T * x)[0] ** 2,
            Domain(unit_vectors=[y], real=list(x)),
        ),
        *integral_bound_steps(),
        monotone(
            "e^{-b t} is decreasing",
            sp.exp(-sp.Symbol("b", positive=True) * sp.Symbol("t", positive=True)),
            sp.Symbol("t", positive=True),
            increasing=False,
        ),
        Step(
            "uniform envelope of the unforced system (hypothesis H)",
            UNDECIDED,
            EV_OPEN,
            HYPOTHESIS_H,
        ),
    ]
    return finish(
        steps, "every step but hypothesis H is machine-checked; the claim rests on H (undecided)"
    )
