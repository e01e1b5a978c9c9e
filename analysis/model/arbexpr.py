"""Ball-arithmetic (python-flint ``arb``) evaluators of the parsed trajectory expressions.

The whitelist parser (:mod:`bearcert.expr`) builds sympy trees in the real symbol ``t``; their
derivatives come from ``sympy.diff``.  This module walks such a tree ONCE (after ``sympy.cse``,
so that shared subexpressions are evaluated once) and builds closures over ``arb`` balls:
nothing is ever ``eval``'d or lambdified from text.  Given a ball ``t = arb(mid, rad)`` (the
interval [mid - rad, mid + rad]) the closures return balls that contain the value of the
expression at EVERY point of the interval -- the interval extension used by the cover of one
period in :mod:`bearcert.model.exprproof` (Assumption 1 of the paper: bounded v*, u*, well-defined
bearings; Definition 1: the PE level).

Soundness conventions:

* exact constants are enclosed exactly: ``pi`` as ``arb.pi()``, rationals as ``arb(fmpq(p, q))``;
* a domain violation never yields a wrong finite ball: ``log`` of a ball that is not certainly
  positive, ``sqrt`` (a half-integer power) of a ball reaching below 0, a non-integer power of a
  ball that is not certainly positive, division by a ball containing 0 and ``tan`` across a pole
  all give a non-finite ball (``nan`` or infinite radius); callers test ``is_finite()``;
* an unknown node type raises ``NotImplementedError`` (callers report "undecided").

The same walker also builds float (numpy) closures, used only to locate candidates (the worst
sample of a mismatch, a cell to refine); a float result is never a proof.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
from flint import arb, fmpq

from .validated.lyapunov import _prec as precision  # noqa: F401  (flint precision context)

_FUNCS = ("sin", "cos", "tan", "exp", "log", "sinh", "cosh", "tanh", "atan")


def _nan():
    return arb.nan()


# ----------------------------------------------------------------------------- arb primitives
def _square(x):
    """x**2, tight on balls containing 0 ([0, a**2], not [-a**2, a**2])."""
    if not x.is_finite():
        return _nan()
    if x.contains(0):
        a = arb(x.abs_upper())
        return arb(0).union(a * a)
    lo, hi = abs(x.lower()), abs(x.upper())  # exact end points, one sign: x * x would be wider
    return (lo * lo).union(hi * hi)


def _ipow(x, n: int):
    """x**n for an integer n by repeated squaring (rigorous; arb's own ``**`` goes through
    exp(n log x), which is nan on balls containing 0 and wide on negative balls)."""
    if n == 0:
        return arb(1)
    if n < 0:
        d = _ipow(x, -n)
        return arb(1) / d if not d.contains(0) else _nan()
    if not x.is_finite():
        return _nan()
    if n == 1:
        return x
    half = _ipow(x, n // 2)
    sq = _square(half)
    return sq * x if n % 2 else sq


def _rpow(x, num: int, den: int):
    """x**(num/den), den > 1 (sympy's principal real power: x must be >= 0)."""
    if den == 2:
        if not (x >= 0):  # the ball reaches below 0 (or is nan)
            return _nan()
        return _ipow(x.sqrt(), num)
    if not (x > 0):
        return _nan()
    return (x.log() * arb(fmpq(num, den))).exp()


def _log(x):
    return x.log() if x > 0 else _nan()


def _tan(x):
    # tan is finite on a ball iff the ball contains no odd multiple of pi/2: arb's tan returns a
    # non-finite ball in that case (cos of the ball contains 0)
    c = x.cos()
    if c.contains(0):
        return _nan()
    return x.sin() / c


_ARB_FUNCS: dict[str, Callable] = {
    "sin": lambda x: x.sin(),
    "cos": lambda x: x.cos(),
    "tan": _tan,
    "exp": lambda x: x.exp(),
    "log": _log,
    "sinh": lambda x: x.sinh(),
    "cosh": lambda x: x.cosh(),
    "tanh": lambda x: x.tanh(),
    "atan": lambda x: x.atan(),
}


def _np_rpow(x, num: int, den: int):
    with np.errstate(all="ignore"):
        return np.where(x >= 0, np.power(np.abs(x), num / den), np.nan)


_NP_FUNCS: dict[str, Callable] = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "exp": np.exp,
    "log": lambda x: np.log(np.where(x > 0, x, np.nan)),
    "sinh": np.sinh,
    "cosh": np.cosh,
    "tanh": np.tanh,
    "atan": np.arctan,
}


# ----------------------------------------------------------------------------- the walker
class _Builder:
    """Turns one sympy node into a closure ``env -> value`` (env: list of cse values + t)."""

    def __init__(self, backend: str, t, slots: dict) -> None:
        self.arb = backend == "arb"
        self.t = t
        self.slots = slots  # cse symbol -> index into env

    def const(self, node) -> Callable:
        import sympy

        if self.arb:
            v: Any
            if isinstance(node, sympy.Rational):
                v = arb(fmpq(int(node.p), int(node.q)))
            elif node is sympy.pi:  # recomputed at the working precision
                return lambda env: arb.pi()
            elif node is sympy.E:
                return lambda env: arb(1).exp()
            elif isinstance(node, sympy.Float):  # its exact binary value, as a rational
                q = sympy.Rational(node)
                v = arb(fmpq(int(q.p), int(q.q)))
            elif node in (sympy.zoo, sympy.oo, -sympy.oo, sympy.nan):
                return lambda env: _nan()
            else:
                raise NotImplementedError(f"constant {node} is not supported")
            return lambda env: v
        if node in (sympy.zoo, sympy.nan):
            v = float("nan")
        else:
            v = float(node)
        return lambda env: v

    def build(self, node) -> Callable:
        import sympy

        if node == self.t:
            return lambda env: env[0]
        if node in self.slots:
            k = self.slots[node]
            return lambda env: env[k]
        if node.is_Number or node.is_NumberSymbol or node in (sympy.zoo, sympy.nan):
            return self.const(node)
        if isinstance(node, sympy.Add):
            parts = [self.build(a) for a in node.args]

            def add(env, parts=parts):
                acc = parts[0](env)
                for p in parts[1:]:
                    acc = acc + p(env)
                return acc

            return add
        if isinstance(node, sympy.Mul):
            parts = [self.build(a) for a in node.args]

            def mul(env, parts=parts):
                acc = parts[0](env)
                for p in parts[1:]:
                    acc = acc * p(env)
                return acc

            return mul
        if isinstance(node, sympy.Pow):
            base, ex = node.args
            if ex.is_Integer:
                n = int(ex)
                b = self.build(base)
                if self.arb:
                    return lambda env: _ipow(b(env), n)
                return lambda env: _np_ipow(b(env), n)
            if ex.is_Rational:
                num, den = int(ex.p), int(ex.q)
                b = self.build(base)
                f = _rpow if self.arb else _np_rpow
                return lambda env: f(b(env), num, den)
            if base is sympy.E:  # exp written as a power
                e = self.build(ex)
                g: Callable[[Any], Any] = _ARB_FUNCS["exp"] if self.arb else np.exp
                return lambda env: g(e(env))
            raise NotImplementedError(f"power with exponent {ex} is not supported")
        name = type(node).__name__
        if isinstance(node, sympy.Function) and name in _FUNCS and len(node.args) == 1:
            a = self.build(node.args[0])
            f = (_ARB_FUNCS if self.arb else _NP_FUNCS)[name]
            return lambda env: f(a(env))
        raise NotImplementedError(f"expression node {name} is not supported")


def _np_ipow(x, n: int):
    with np.errstate(all="ignore"):
        return np.power(np.asarray(x, dtype=float), float(n)) if n < 0 else np.asarray(x) ** n


@dataclass
class Compiled:
    """Evaluators of several sympy expressions in ``t`` at once (shared subexpressions once).

    ``ball(t)`` takes an ``arb`` ball and returns a list of enclosures (one per expression);
    ``floats(t)`` takes a numpy array and returns a list of arrays (locating only).
    """

    n_out: int
    _arb_steps: list
    _arb_outs: list
    _np_steps: list
    _np_outs: list

    def ball(self, t) -> list:
        env = [t]
        for step in self._arb_steps:
            env.append(step(env))
        return [f(env) for f in self._arb_outs]

    def floats(self, t) -> list:
        t = np.asarray(t, dtype=float)
        env = [t]
        with np.errstate(all="ignore"):
            for step in self._np_steps:
                env.append(step(env))
            return [np.broadcast_to(np.asarray(f(env), dtype=float), t.shape) for f in self._np_outs]


def _as_sympy(e):
    """A sympy tree as given, or a plain number converted exactly; never text (nothing here is
    parsed: the trees come from bearcert.expr's whitelist parser)."""
    import sympy

    if isinstance(e, sympy.Basic):
        return e
    if isinstance(e, bool) or not isinstance(e, (int, float, Fraction)):
        raise TypeError(f"compile_exprs takes sympy trees or numbers, got {type(e).__name__}")
    if isinstance(e, float):
        return sympy.Float(e)
    f = Fraction(e)
    return sympy.Rational(f.numerator, f.denominator)


def compile_exprs(exprs: Sequence, t=None) -> Compiled:
    """Compile sympy expressions in the real symbol ``t`` (default: the parser's ``t``).

    Raises ``NotImplementedError`` for a node outside the parser's language and its derivatives
    (e.g. a symbol other than ``t``)."""
    import sympy

    if arb is None:
        raise NotImplementedError("python-flint is not installed")
    t = t if t is not None else sympy.Symbol("t", real=True)
    exprs = [_as_sympy(e) for e in exprs]
    for e in exprs:
        extra = e.free_symbols - {t}
        if extra:
            raise NotImplementedError(f"unexpected symbols {sorted(map(str, extra))}")
    repl, reduced = sympy.cse(exprs, symbols=sympy.numbered_symbols("_c"), optimizations=None)
    out = {}
    for backend in ("arb", "np"):
        slots: dict = {}
        steps = []
        for k, (sym, sub) in enumerate(repl):
            b = _Builder(backend, t, dict(slots))
            steps.append(b.build(sub))
            slots[sym] = k + 1
        b = _Builder(backend, t, slots)
        out[backend] = (steps, [b.build(e) for e in reduced])
    return Compiled(len(exprs), out["arb"][0], out["arb"][1], out["np"][0], out["np"][1])


# ----------------------------------------------------------------------------- helpers
def ball(lo, hi):
    """The arb ball enclosing [lo, hi] (lo, hi: floats, Fractions or arb balls)."""
    a = lo if isinstance(lo, arb) else _exact(lo)
    b = hi if isinstance(hi, arb) else _exact(hi)
    return a.union(b)


def _exact(x):
    from fractions import Fraction

    if isinstance(x, Fraction):
        return arb(fmpq(x.numerator, x.denominator))
    return arb(x)  # an int or a float is exact in arb


def upper(x) -> float:
    """A float >= every point of the ball (inf when not finite): directed, not nearest."""
    if not x.is_finite():
        return float("inf")
    u = x.upper()  # exact
    f = float(u.mid())
    if arb(f) < u:
        f = float(np.nextafter(f, np.inf))
    return f


def lower(x) -> float:
    """A float <= every point of the ball (-inf when not finite): directed, not nearest."""
    if not x.is_finite():
        return float("-inf")
    lo = x.lower()
    f = float(lo.mid())
    if arb(f) > lo:
        f = float(np.nextafter(f, -np.inf))
    return f
