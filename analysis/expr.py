"""Whitelist parser for trajectory expressions in ``t``.

Nothing a spec contains is ever handed to ``eval``, ``exec`` or ``sympify``: the text is
tokenised and parsed here by a small recursive-descent parser, and the sympy expression is
built node by node from a fixed table of constructors.

Grammar (``**`` and ``^`` are the same operator)::

    expr   := term (('+' | '-') term)*
    term   := unary (('*' | '/') unary)*
    unary  := ('+' | '-') unary | power
    power  := atom (('**' | '^') exponent)?
    exponent := ['+' | '-'] NUMBER | '(' ['+' | '-'] NUMBER ')'
    atom   := NUMBER | 't' | 'pi' | FUNC '(' expr ')' | '(' expr ')'

Exponents are numeric literals with absolute value at most ``MAX_EXPONENT`` so that no input
can ask for a huge power; the text is limited to ``MAX_LENGTH`` characters and the nesting
depth to ``MAX_DEPTH``.
"""

from __future__ import annotations

import re
from decimal import Decimal
from fractions import Fraction
from typing import TYPE_CHECKING

from .errors import SpecError

if TYPE_CHECKING:  # pragma: no cover
    import sympy

MAX_LENGTH = 500
MAX_DEPTH = 40
MAX_EXPONENT = 16
FUNCTIONS = ("sin", "cos", "tan", "exp", "log", "sqrt", "sinh", "cosh", "tanh", "atan")

_TOKEN = re.compile(
    r"\s*(?:(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)|(?P<name>[A-Za-z_]\w*)|(?P<op>\*\*|[-+*/^()]))"
)


def _tokenize(text: str, field: str) -> list[tuple[str, str]]:
    tokens: list[tuple[str, str]] = []
    pos = 0
    while pos < len(text):
        if text[pos:].strip() == "":
            break
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            raise SpecError(field, f"unexpected character {text[pos]!r} at position {pos}")
        kind = m.lastgroup
        assert kind is not None
        tokens.append((kind, m.group(kind)))
        pos = m.end()
    return tokens


class _Parser:
    def __init__(self, tokens: list[tuple[str, str]], field: str) -> None:
        import sympy

        self.sp = sympy
        self.t = sympy.Symbol("t", real=True)
        self.tokens = tokens
        self.i = 0
        self.depth = 0
        self.field = field

    def peek(self) -> tuple[str, str] | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def take(self) -> tuple[str, str]:
        tok = self.peek()
        if tok is None:
            raise SpecError(self.field, "expression ends too early")
        self.i += 1
        return tok

    def expect(self, value: str) -> None:
        tok = self.take()
        if tok[1] != value:
            raise SpecError(self.field, f"expected {value!r}, got {tok[1]!r}")

    def enter(self) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise SpecError(self.field, f"expression nested deeper than {MAX_DEPTH} levels")

    def number(self, text: str) -> sympy.Expr:
        if len(text) > 40:
            raise SpecError(
                self.field, f"numeric literal longer than 40 characters: {text[:20]}..."
            )
        dec = Decimal(text)
        if dec != 0 and not -13 <= dec.adjusted() <= 12:  # never build 10**huge (denial of service)
            raise SpecError(self.field, f"numeric literal {text} is outside [1e-12, 1e12]")
        value = Fraction(dec)
        if abs(value) > Fraction(10) ** 12:
            raise SpecError(self.field, f"numeric literal {text} is larger than 1e12")
        return self.sp.Rational(value.numerator, value.denominator)

    def expr(self) -> sympy.Expr:
        self.enter()
        node = self.term()
        while (tok := self.peek()) is not None and tok[1] in "+-" and tok[0] == "op":
            self.take()
            rhs = self.term()
            node = node + rhs if tok[1] == "+" else node - rhs
        self.depth -= 1
        return node

    def term(self) -> sympy.Expr:
        node = self.unary()
        while (tok := self.peek()) is not None and tok[0] == "op" and tok[1] in ("*", "/"):
            self.take()
            rhs = self.unary()
            node = node * rhs if tok[1] == "*" else node / rhs
        return node

    def unary(self) -> sympy.Expr:
        tok = self.peek()
        if tok is not None and tok[0] == "op" and tok[1] in "+-":
            self.take()
            self.enter()
            inner = self.unary()
            self.depth -= 1
            return -inner if tok[1] == "-" else inner
        return self.power()

    def exponent(self) -> sympy.Expr:
        paren = False
        tok = self.take()
        if tok == ("op", "("):
            paren = True
            tok = self.take()
        sign = 1
        if tok[0] == "op" and tok[1] in "+-":
            sign = -1 if tok[1] == "-" else 1
            tok = self.take()
        if tok[0] != "num":
            raise SpecError(self.field, "an exponent must be a number literal, e.g. t**2")
        value = sign * self.number(tok[1])
        if abs(value) > MAX_EXPONENT:
            raise SpecError(
                self.field, f"exponent {value} exceeds {MAX_EXPONENT} in absolute value"
            )
        if paren:
            self.expect(")")
        return value

    def power(self) -> sympy.Expr:
        base = self.atom()
        tok = self.peek()
        if tok is not None and tok[0] == "op" and tok[1] in ("**", "^"):
            self.take()
            return base ** self.exponent()
        return base

    def atom(self) -> sympy.Expr:
        kind, text = self.take()
        if kind == "num":
            return self.number(text)
        if kind == "name":
            if text == "t":
                return self.t
            if text == "pi":
                return self.sp.pi
            if text in FUNCTIONS:
                self.expect("(")
                arg = self.expr()
                self.expect(")")
                return getattr(self.sp, text)(arg)
            raise SpecError(
                self.field,
                f"unknown name {text!r}; allowed: t, pi, and the functions {', '.join(FUNCTIONS)}",
            )
        if text == "(":
            inner = self.expr()
            self.expect(")")
            return inner
        raise SpecError(self.field, f"unexpected {text!r}")


def parse_expression(text: object, field: str) -> sympy.Expr:
    """Parse a trajectory component such as ``"0.75*sin(t)"`` into a sympy expression in ``t``.

    Parameters
    ----------
    text : object
        The value found in the spec; anything but a string is an error.
    field : str
        Spec location used in error messages.
    """
    if not isinstance(text, str):
        raise SpecError(field, f"must be a string expression in t, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise SpecError(field, f"expression longer than {MAX_LENGTH} characters")
    if not text.strip():
        raise SpecError(field, "empty expression")
    parser = _Parser(_tokenize(text, field), field)
    node = parser.expr()
    extra = parser.peek()
    if extra is not None:
        raise SpecError(field, f"unexpected {extra[1]!r} after a complete expression")
    _check_real_and_defined(node, field)
    return node


def _check_real_and_defined(node, field: str) -> None:
    """sympy folds constant subexpressions as it builds the tree: sqrt(-1), log(-2), (-1)^0.5 fold
    to complex numbers, 1/0, log(0), tan(pi/2) to complex infinity, atan(1/0) to an interval.
    Each is an input error here (a trajectory is real and defined), never a crash later."""
    import sympy

    bad = (sympy.I, sympy.zoo, sympy.nan, sympy.oo, -sympy.oo)
    if node.has(*bad) or node.atoms(sympy.AccumBounds):
        raise SpecError(
            field, "the expression is not real and finite (e.g. sqrt of a negative number, 1/0, log(0))"
        )
    for sub in sympy.preorder_traversal(node):
        if sub.is_number and sub.is_real is False:
            raise SpecError(field, f"the constant {sub} is not a real number")


def max_frequency(expr: sympy.Expr, ts=None) -> tuple[float, sympy.Expr | None]:
    """The largest angular frequency of a term sin(x(t)), cos(x(t)) or tan(x(t)) in a parsed
    expression, and that term (0 and None when there is none): |a| for an affine argument
    x = a t + b; for any other argument, when sample times ``ts`` are given, the largest sampled
    |x'(t)| (a lower bound of its sup, so a rejection on it is sound: sin(1e6 sin t) oscillates at
    up to 1e6 rad/s).  This is the expression motions' counterpart of the 100 rad/s limit on
    similarity motions (issue #16: a fast term can alias a fixed grid and hang the integrators)."""
    import numpy as np
    import sympy

    t = sympy.Symbol("t", real=True)
    best, where = 0.0, None
    for node in sympy.preorder_traversal(expr):
        if isinstance(node, (sympy.sin, sympy.cos, sympy.tan)):
            arg = node.args[0]
            if not arg.has(t):
                continue
            poly = arg.as_poly(t)
            if poly is not None and poly.degree() == 1:
                a = abs(float(poly.coeff_monomial(t)))
            elif ts is not None:  # the parsed tree (never spec text) compiled to numpy
                rate = sympy.lambdify(t, sympy.diff(arg, t), modules="numpy")
                with np.errstate(all="ignore"):
                    vals = np.abs(np.broadcast_to(rate(ts), np.shape(ts)))
                finite = vals[np.isfinite(vals)]
                a = float(finite.max()) if finite.size else 0.0
            else:
                continue
            if a > best:
                best, where = a, node
    return best, where
