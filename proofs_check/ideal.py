"""Ideal membership, the kernel's only way to prove an identity (used by :mod:`.core`).

The numerator of an expression is reduced modulo a Groebner basis of the constraints (unit
vectors) and of the relations its non-polynomial atoms satisfy (:func:`atomize`: sin^2 + cos^2 = 1,
roots, exponentials).  A zero remainder is a proof; its certificate (numerator, relations, basis,
cofactors over QQ) is recorded lazily for ``bearcert proofs --export``.
"""

from __future__ import annotations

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
            lambda x: isinstance(x, sp.exp) and isinstance(x.args[0], sp.Mul)
            and x.args[0].args[0].is_Integer and abs(x.args[0].args[0]) > 1,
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
    """Ideal membership of the numerator: num = sum_i q_i G_i, G a Groebner basis of ``cons``
    (built on call: only ``bearcert proofs --export`` pays for the conversion; picklable)."""

    num: Any
    basis: tuple
    quotients: tuple
    cons: tuple
    gens: tuple

    def __call__(self) -> dict[str, Any] | None:
        return _certificate_now(self.num, self.basis, self.quotients, self.cons, self.gens)


@dataclass(frozen=True)
class _LazyIdentities:
    certs: tuple

    def __call__(self) -> dict[str, Any] | None:
        entries = [c() for c in self.certs]
        return {"kind": "identities", "entries": entries} if all(entries) else None


def _certificate(num, basis, quotients, cons, gens) -> _LazyCert:
    return _LazyCert(num, tuple(basis), tuple(quotients), tuple(cons), tuple(gens))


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


def _expanded(num: sp.Expr) -> sp.Expr:
    """``sp.expand(num)`` for a polynomial with rational coefficients, built in a sparse polynomial
    ring over QQ (exact; several times faster than Expr.expand on the large products of the
    claims, issue #27); anything else (floats, irrational coefficients, negative or symbolic
    powers) goes through ``sp.expand``."""
    from sympy.polys.domains import QQ
    from sympy.polys.rings import ring

    syms = sorted(num.free_symbols, key=sp.default_sort_key)
    if not syms or num.has(sp.Float):
        return sp.expand(num)
    try:
        R = ring(syms, QQ)[0]
        return R.from_expr(num).as_expr()
    except (ValueError, TypeError, sp.CoercionFailed, sp.PolynomialError):
        return sp.expand(num)


def reduce_numerator(
    expr: sp.Expr, constraints: Sequence[sp.Expr], unit_gens: Sequence[sp.Symbol]
) -> tuple[sp.Expr, str]:
    """(remainder of the numerator of ``expr`` modulo the constraints and its atoms' relations,
    note); a zero remainder records its ideal-membership certificate (:func:`last_certificate`)."""
    e, rels, atoms, note = atomize(sp.sympify(expr))
    if any(p.exp.is_negative for p in e.atoms(sp.Pow)):
        num, _den = sp.fraction(sp.together(e))
    else:  # a polynomial: no common denominator to find
        num = e
    num = _expanded(num)
    cons = list(constraints) + rels
    if not cons or num == 0:
        allg = sorted(num.free_symbols, key=sp.default_sort_key)
        _LAST_CERT.append(_certificate(num, [], [], [], allg) if num == 0 else None)
        return num, note
    gens = sorted(set(unit_gens), key=lambda s: s.name) + atoms
    gens += sorted({s for r in rels for s in r.free_symbols} - set(gens), key=sp.default_sort_key)
    others = sorted(num.free_symbols - set(gens), key=sp.default_sort_key)
    basis = sp.groebner(cons, *gens, order="grevlex")
    quot, rem = sp.reduced(num, list(basis.exprs), *gens, *others, order="grevlex")
    rem = sp.expand(rem)
    _LAST_CERT.append(
        _certificate(num, list(basis.exprs), quot, cons, [*gens, *others]) if rem == 0 else None
    )
    return rem, note


def last_certificate() -> Any:
    """The certificate of the last decision that proved all its identities (else None)."""
    return _LAST_CERT[0] if _LAST_CERT else None
