"""Exact signs of closed-form numbers: rationals exactly, the rest by arb balls (python-flint).

A sympy number without free symbols (``exp(50)*(sin(1/3)**2 + ...)``) is evaluated in ball
arithmetic (Arb: every operation returns a ball proven to contain the true value).  Its sign is
*decided* only when the ball excludes 0; otherwise the precision is doubled up to a cap and the
answer is ``None`` (not decided).  A rational number is decided exactly, without balls.

Nothing here rounds a float: a ``sympy.Float`` in an expression is taken at its exact binary value.
"""

from __future__ import annotations

from collections.abc import Callable

import sympy as sp
from flint import arb, ctx, fmpq, fmpz

PRECISIONS = (64, 128, 256, 512, 1024)


class NotEvaluable(Exception):
    """The expression has a node the ball evaluator does not know (reported as 'not decided')."""


def _rational(q: sp.Rational) -> arb:
    return arb(fmpq(fmpz(int(q.p)), fmpz(int(q.q))))


_UNARY: dict[type, Callable[[arb], arb]] = {
    sp.sin: arb.sin,
    sp.cos: arb.cos,
    sp.tan: arb.tan,
    sp.exp: arb.exp,
    sp.log: arb.log,
    sp.sinh: arb.sinh,
    sp.cosh: arb.cosh,
    sp.tanh: arb.tanh,
    sp.atan: arb.atan,
    sp.asin: arb.asin,
    sp.acos: arb.acos,
    sp.Abs: abs,
}


def to_arb(e: sp.Expr) -> arb:
    """A ball containing the value of the closed-form real number ``e`` (at the current
    ``flint.ctx.prec``).  Raises :class:`NotEvaluable` on free symbols or unknown nodes."""
    if e.free_symbols:
        raise NotEvaluable(f"free symbols {sorted(map(str, e.free_symbols))}")
    if e.is_Rational:
        return _rational(e)
    if isinstance(e, sp.Float):
        return _rational(sp.Rational(e))  # the exact binary value
    if e is sp.pi:
        return arb.pi()
    if e is sp.E:
        return arb.const_e()
    if isinstance(e, sp.Add):
        out = arb(0)
        for a in e.args:
            out += to_arb(a)
        return out
    if isinstance(e, sp.Mul):
        out = arb(1)
        for a in e.args:
            out *= to_arb(a)
        return out
    if isinstance(e, sp.Pow):
        base, ex = e.args
        if ex.is_Integer:
            b = to_arb(base)
            n = int(ex)
            return b**n if n >= 0 else 1 / b**-n
        if ex == sp.Rational(1, 2):
            return to_arb(base).sqrt()
        b = to_arb(base)
        if not b > 0:
            raise NotEvaluable(f"real power of a base not proven positive: {e}")
        return (to_arb(ex) * b.log()).exp()
    fn = _UNARY.get(type(e))
    if fn is not None and len(e.args) == 1:
        return fn(to_arb(e.args[0]))
    raise NotEvaluable(f"no ball rule for {type(e).__name__}")


def exact_sign(e: sp.Expr) -> tuple[int | None, str]:
    """(sign, value as text) of a closed-form real number: the sign is -1, 0 or 1 when proven
    (0 only for an exact rational zero), None when no ball up to 1024 bits excludes 0."""
    e = sp.sympify(e)
    if e.is_Rational:
        return (int(sp.sign(e)), str(e))
    if e in (sp.nan, sp.zoo, sp.oo, -sp.oo) or e.has(sp.I):
        return None, str(e)
    old = ctx.prec
    try:
        ball = arb(0)
        for prec in PRECISIONS:
            ctx.prec = prec
            ball = to_arb(e)
            if not ball.is_finite():
                return None, str(ball)
            if ball > 0:
                return 1, ball.str(radius=True)
            if ball < 0:
                return -1, ball.str(radius=True)
        return None, ball.str(radius=True)
    finally:
        ctx.prec = old
