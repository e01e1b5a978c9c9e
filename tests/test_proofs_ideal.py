"""The ring-based numerator and normal form of proofs_check/ideal.py (#28 item 5) against sympy's own
together / groebner / reduced, computed independently here."""

from __future__ import annotations

import random

import sympy as sp
from bearcert.proofs_check.core import PROVEN, REFUTED, Domain, decide_zero, unit_vector
from bearcert.proofs_check.ideal import reduce_numerator


def _random_poly(rng: random.Random, gens, terms: int = 8, deg: int = 5) -> sp.Expr:
    out = sp.Integer(0)
    for _ in range(terms):
        mono = sp.Integer(rng.randint(-5, 5))
        for g in gens:
            mono *= g ** rng.randint(0, deg // 2)
        out += mono
    return out


def test_normal_form_is_zero_exactly_when_sympy_reduced_is_zero() -> None:
    rng = random.Random(28)
    y, z = unit_vector("y"), unit_vector("z")
    c, s = sp.symbols("c s", real=True)
    x = sp.Symbol("x", real=True)
    cons = [sum(v**2 for v in y) - 1, sum(v**2 for v in z) - 1, c**2 + s**2 - 1]
    gens = [*y, *z, c, s]
    G = sp.groebner(cons, *gens, order="grevlex")
    for k in range(40):
        p = _random_poly(rng, [*gens, x])
        # half of the cases: a member of the ideal (p times a constraint plus another)
        e = p * cons[k % 3] + _random_poly(rng, [*gens, x]) * cons[(k + 1) % 3] if k % 2 else p
        ours, _ = reduce_numerator(e, cons, gens)
        ref = sp.reduced(sp.expand(e), list(G.exprs), *gens, x, order="grevlex")[1]
        assert (ours == 0) == (ref == 0), (
            k,
            e,
        )  # the normal forms differ (orders), zero-ness does not
        if k % 2:
            assert ours == 0
        # the remainder is congruent to e: e - ours is in the ideal
        assert sp.reduced(sp.expand(e - ours), list(G.exprs), *gens, x, order="grevlex")[1] == 0


def test_rational_functions_without_gcd() -> None:
    x, t = sp.symbols("x t", real=True)
    assert reduce_numerator(1 / (1 + x) - (1 - x) / (1 - x**2), [], [])[0] == 0
    assert reduce_numerator(1 / (1 + t) ** 2 - 1 / (t**2 + 2 * t + 1), [], [])[0] == 0
    assert reduce_numerator(1 / (1 + x) - 1 / (1 - x), [], [])[0] != 0
    # a denominator that is a constant: a coefficient, not a factor
    assert reduce_numerator((x / 3) ** -2 - 9 / x**2, [], [])[0] == 0


def test_decisions_with_roots_and_overlapping_constraints() -> None:
    y = unit_vector("y")
    d = Domain(unit_vectors=[y])
    # sqrt(1 - y1^2) shares y1 with the sphere: the division route (not the substitution of squares)
    r = sp.sqrt(1 - y[0] ** 2)
    assert decide_zero(r**2 - y[1] ** 2 - y[2] ** 2, d)[0] == PROVEN
    assert decide_zero(y[2] ** 3 - y[2], d)[0] == REFUTED
    t = sp.Symbol("t", real=True)
    assert decide_zero((sp.sin(t) ** 2 + sp.cos(t) ** 2 - 1) * sp.exp(50))[0] == PROVEN
