"""Ideal membership, the kernel's only way to prove an identity (used by :mod:`.core`).

The numerator of an expression is reduced modulo a Groebner basis of the constraints (unit
vectors) and of the relations its non-polynomial atoms satisfy (:func:`atomize`: sin^2 + cos^2 = 1,
roots, exponentials).  A zero remainder is a proof; its certificate (numerator, relations, basis,
cofactors over QQ) is recorded lazily for ``bearcert proofs --export``.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import sympy as sp

_TRIG = (sp.sin, sp.cos)


def atomize(expr: sp.Expr) -> tuple[sp.Expr, list[sp.Expr], list[sp.Symbol], str]:
    """Replace the non-polynomial atoms of ``expr`` by fresh symbols with the relations they
    satisfy: sin(u), cos(u) -> s, c with s^2 + c^2 = 1 (after ``expand_trig``, so sin(2u) is
    2 s c), sqrt(x) -> r with r^2 = x, any other function value (exp(50), log(k)) -> a free
    symbol.  An identity proven for the fresh symbols under these relations holds for the atoms.
    Returns (expr', relations, fresh symbols, note)."""
    e = sp.expand_trig(expr) if expr.has(*_TRIG) else expr
    if e.has(sp.exp):  # exp(a + b) -> exp(a) exp(b), so equal exponentials share one atom
        e = e.replace(lambda x: isinstance(x, sp.exp), lambda x: sp.exp(sp.expand(x.args[0])))
        e = sp.expand(e, power_exp=True, mul=False, multinomial=False)
        e = e.replace(
            lambda x: (
                isinstance(x, sp.exp)
                and isinstance(x.args[0], sp.Mul)
                and x.args[0].args[0].is_Integer
                and abs(x.args[0].args[0]) > 1
            ),
            lambda x: sp.exp(x.args[0] / x.args[0].args[0]) ** x.args[0].args[0],
        )
    fresh: dict[sp.Expr, sp.Symbol] = {}
    rels: list[sp.Expr] = []
    notes: set[str] = set()

    def sym(atom: sp.Expr, tag: str) -> sp.Symbol:
        if atom not in fresh:
            fresh[atom] = sp.Dummy(f"{tag}{len(fresh)}", real=True)
        return fresh[atom]

    repl: dict[sp.Expr, sp.Expr] = {}  # atom -> its polynomial stand-in
    funcs = sorted(e.atoms(sp.Function), key=sp.default_sort_key)
    for f in funcs:
        if isinstance(f, _TRIG):
            arg = f.args[0]
            s, c = sym(sp.sin(arg), "s"), sym(sp.cos(arg), "c")
            repl[f] = s if isinstance(f, sp.sin) else c
            rel = s**2 + c**2 - 1
            if rel not in rels:
                rels.append(rel)
            notes.add("sin^2 + cos^2 = 1")
        elif isinstance(f, sp.exp) and f.args[0].could_extract_minus_sign():
            repl[f] = 1 / sym(sp.exp(-f.args[0]), "f")  # exp(-x) = 1/exp(x)
            notes.add("exp(-x) = 1/exp(x)")
        else:
            repl[f] = sym(f, "f")
            notes.add("other function values as free symbols")
    for p in sorted(e.atoms(sp.Pow), key=sp.default_sort_key):
        ex = p.exp
        if ex.is_Rational and not ex.is_Integer:
            q = int(ex.q)
            root = p.base ** sp.Rational(1, q)
            new = root not in fresh
            r = sym(root, "r")
            repl[p] = r ** int(ex.p)  # x^(n/q) = (x^(1/q))^n
            if new:
                rels.append(sp.numer(sp.together(r**q - p.base)))
            notes.add("(x^(1/q))^q = x")
    if not fresh:
        return e, [], [], ""
    # replace the largest atoms first (sqrt(x) before x, sin(u) whole)
    out = e.xreplace(repl)
    # relations may mention other atoms (the base of a root): replace those too
    rels = [sp.expand(sp.numer(sp.together(r.xreplace(repl)))) for r in rels]
    if out.atoms(sp.Function) or any(
        p.exp.is_Rational and not p.exp.is_Integer for p in out.atoms(sp.Pow)
    ):
        return expr, [], [], ""  # nested atoms: leave to the counterexample search
    return out, rels, list(fresh.values()), "atoms replaced: " + ", ".join(sorted(notes))


def _polydict(e: sp.Expr, gens: Sequence[sp.Symbol]) -> list[list[Any]] | None:
    """[[coefficient "p/q", [exponents]], ...] over QQ in ``gens``, or None (non-rational data)."""
    try:
        P = sp.Poly(e, *gens, domain="QQ")
    except (sp.PolynomialError, sp.CoercionFailed, sp.GeneratorsError):
        return None
    return [[str(c), list(m)] for m, c in P.terms()]


@dataclass(frozen=True)
class _LazyCert:
    """Ideal membership of the numerator: num = sum_i q_i G_i, G a Groebner basis of ``cons``.
    Built on call from the atomized expression (numerator by ``together``, basis and cofactors by
    ``sympy.reduced``): only ``bearcert proofs --export`` pays for it; picklable (expressions only)."""

    expr: Any  # the atomized expression (a polynomial or rational function over QQ)
    cons: tuple
    gens: tuple  # the constraint generators first, then the other symbols

    def __call__(self) -> dict[str, Any] | None:
        e = self.expr
        num = sp.fraction(sp.together(e))[0] if _has_negative_power(e) else e
        num = sp.expand(num)
        gens = list(self.gens)
        if not self.cons or num == 0:
            return _certificate_now(num, [], [], [], gens) if num == 0 else None
        cg = [g for g in gens if any(g in c.free_symbols for c in self.cons)]
        others = [g for g in gens if g not in cg]
        basis = list(_groebner(tuple(self.cons), tuple(cg)))
        quot, rem = sp.reduced(num, basis, *cg, *others, order="grevlex")
        if sp.expand(rem) != 0:
            return None  # the decision's numerator reduced to 0, this one does not: no certificate
        return _certificate_now(num, basis, quot, self.cons, [*cg, *others])


@dataclass(frozen=True)
class _LazyIdentities:
    certs: tuple

    def __call__(self) -> dict[str, Any] | None:
        entries = [c() for c in self.certs]
        return {"kind": "identities", "entries": entries} if all(entries) else None


def _certificate_now(num, basis, quotients, cons, gens) -> dict[str, Any] | None:
    gens = list(gens) or [sp.Symbol("one")]  # a constant: one dummy generator
    names = [str(g) for g in gens]
    cert: dict[str, Any] = {
        "kind": "ideal-membership",
        "gens": names,
        "numerator": _polydict(num, gens),
        "relations": [_polydict(c, gens) for c in cons],
        "basis": [_polydict(g, gens) for g in basis],
        "cofactors": [_polydict(q, gens) for q in quotients],
    }
    parts = [cert["numerator"], *cert["relations"], *cert["basis"], *cert["cofactors"]]
    return cert if all(x is not None for x in parts) else None


_LAST_CERT: list[Any] = []


def _identities(certs: list) -> _LazyIdentities:
    return _LazyIdentities(tuple(certs))


def _has_negative_power(e: sp.Expr) -> bool:
    return any(p.exp.is_negative for p in e.atoms(sp.Pow))


@functools.lru_cache(maxsize=512)
def _groebner(cons: tuple, gens: tuple) -> tuple:
    return tuple(sp.groebner(list(cons), *gens, order="grevlex").exprs)


class _NotRational(Exception):
    """An expression that is not a rational function over QQ in the ring's generators."""


def _numerator(e: sp.Expr, R: Any) -> Any:
    """N in the polynomial ring R (over QQ) with e = N / D exactly, D a product of powers of e's own
    denominators (equal denominators merged, no gcd is taken): e vanishes where it is defined iff N
    does.  Raises _NotRational for floats, symbolic or fractional powers, functions."""
    from sympy.polys.domains import QQ

    def key(p: Any) -> frozenset:
        return frozenset(p.items())

    def pw(p: Any, k: int, cache: dict) -> Any:
        kk = (key(p), k)
        if kk not in cache:
            cache[kk] = p**k
        return cache[kk]

    cache: dict = {}
    memo: dict = {}  # repeated subexpressions (matrix products repeat their entries) converted once

    def rec(x: sp.Expr) -> tuple[Any, dict]:
        if x in memo:
            return memo[x]
        out = conv(x)
        memo[x] = out
        return out

    def conv(x: sp.Expr) -> tuple[Any, dict]:
        if x.is_Rational:
            return R(QQ(int(x.p), int(x.q))), {}
        if x.is_Symbol:
            return R(x), {}
        if x.is_Add:
            parts = [rec(a) for a in x.args]
            den: dict = {}
            for _n, d in parts:
                for k, (f, m) in d.items():
                    if den.get(k, (f, 0))[1] < m:
                        den[k] = (f, m)
            num = R.zero
            for n, d in parts:
                for k, (f, m) in den.items():
                    extra = m - d.get(k, (f, 0))[1]
                    if extra:
                        n = n * pw(f, extra, cache)
                num += n
            return num, den
        if x.is_Mul:
            num, den = R.one, {}
            for a in x.args:
                n, d = rec(a)
                num = num * n
                for k, (f, m) in d.items():
                    den[k] = (f, den.get(k, (f, 0))[1] + m)
            return num, den
        if x.is_Pow and x.exp.is_Integer:
            k = int(x.exp)
            n, d = rec(x.base)
            if k >= 0:
                return n**k, {kk: (f, m * k) for kk, (f, m) in d.items()}
            k = -k
            out = R.one
            for f, m in d.values():
                out = out * pw(f, m * k, cache)
            if n.is_ground:  # a nonzero constant: its inverse is a coefficient
                if not n:
                    raise _NotRational("division by zero")
                return out * R(QQ(1) / n.LC) ** k, {}
            return out, {key(n): (n, k)}
        raise _NotRational(str(type(x)))

    return rec(e)[0]


def _square_substitution(cons: Sequence[Any]) -> list[tuple[int, Any]] | None:
    """[(i, rest)] when every constraint is v_i^2 + rest with rest free of v_i, and the constraints
    have pairwise disjoint variables (unit vectors, sin^2 + cos^2 = 1): then {v_i^2 + rest} is a
    Groebner basis for any order where v_i^2 leads (coprime leading monomials), and replacing
    v_i^2 by -rest gives the unique normal form (every v_i of degree <= 1).  None otherwise."""
    out = []
    seen: set[int] = set()
    for c in cons:
        used = {k for m in c for k, e in enumerate(m) if e}
        if used & seen:
            return None
        seen |= used
        lead = min(used)  # the first generator of the constraint
        sq = [m for m in c if m[lead] == 2]
        if len(sq) != 1 or any(m[lead] not in (0, 2) for m in c):
            return None
        m2 = sq[0]
        if any(e for k, e in enumerate(m2) if k != lead) or c[m2] != 1:
            return None
        out.append((lead, c - c.ring.gens[lead] ** 2))
    return out


def _substitute_squares(num: Any, subs: list[tuple[int, Any]]) -> Any:
    """The normal form of ``num`` modulo {v_i^2 + rest_i} (see :func:`_square_substitution`)."""
    R = num.ring
    for i, rest in subs:
        groups: dict[int, dict] = {}
        for m, c in num.items():
            q, r = divmod(m[i], 2)
            mm = m[:i] + (r,) + m[i + 1 :]
            g = groups.setdefault(q, {})
            g[mm] = g.get(mm, 0) + c
        out = R.zero
        neg = -rest
        for q, terms in groups.items():
            part = R.from_dict({mm: c for mm, c in terms.items() if c})
            out += part * neg**q if q else part
        num = out
    return num


def reduce_numerator(
    expr: sp.Expr, constraints: Sequence[sp.Expr], unit_gens: Sequence[sp.Symbol]
) -> tuple[sp.Expr, str]:
    """(remainder of a numerator of ``expr`` modulo the constraints and its atoms' relations,
    note); a zero remainder records its ideal-membership certificate (:func:`last_certificate`).

    The numerator and its normal form are computed in a sparse polynomial ring over QQ
    (:func:`_numerator`; the normal form by substitution of squares when the constraints allow it,
    else by division by their Groebner basis); anything that is not a rational function over QQ
    goes through ``sympy.together`` and ``sympy.reduced``."""
    from sympy.polys.domains import QQ
    from sympy.polys.rings import ring

    e, rels, atoms, note = atomize(sp.sympify(expr))
    cons = list(constraints) + rels
    gens = sorted(set(unit_gens), key=lambda s: s.name) + atoms
    gens += sorted({s for r in rels for s in r.free_symbols} - set(gens), key=sp.default_sort_key)
    others = sorted(e.free_symbols - set(gens), key=sp.default_sort_key)
    allg = [*gens, *others]
    rem = None
    if allg and not e.has(sp.Float):
        try:
            R = ring(allg, QQ, "grevlex")[0]
            num = _numerator(e, R)
            if not num or not cons:
                rem = num
            else:
                rc = [R.from_expr(c) for c in cons]
                subs = _square_substitution(rc)
                if subs is not None:
                    rem = _substitute_squares(num, subs)
                else:
                    basis = [R.from_expr(b) for b in _groebner(tuple(cons), tuple(gens))]
                    rem = num.div(basis)[1]
        except (_NotRational, ValueError, TypeError, sp.CoercionFailed, sp.PolynomialError):
            rem = None
    if rem is not None:
        out = rem.as_expr() if rem else sp.Integer(0)
    else:  # not a rational function over QQ (floats, irrational coefficients): sympy's route
        num = sp.fraction(sp.together(e))[0] if _has_negative_power(e) else e
        num = sp.expand(num)
        if cons and num != 0:
            basis = list(_groebner(tuple(cons), tuple(gens)))
            others = sorted(num.free_symbols - set(gens), key=sp.default_sort_key)
            out = sp.expand(sp.reduced(num, basis, *gens, *others, order="grevlex")[1])
        else:
            out = num
    _LAST_CERT.append(_LazyCert(e, tuple(cons), tuple(allg)) if out == 0 else None)
    return out, note


def last_certificate() -> Any:
    """The certificate of the last decision that proved all its identities (else None)."""
    return _LAST_CERT[0] if _LAST_CERT else None
