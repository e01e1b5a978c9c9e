"""Three-valued symbolic deciders (proven / refuted / undecided) used by every check.

An identity ``expr == 0`` on a variety (unit vectors: y^T y = 1, ...) is decided by reducing
the numerator of ``expr`` modulo a Groebner basis of the constraint ideal (``sympy.reduced``),
not by substituting y3**2 -> 1 - y1**2 - y2**2 (which leaves odd powers such as y3**3 and
wrongly reports true identities as false).  Non-polynomial atoms (sin, cos, roots, exp(50)) are
replaced by fresh symbols with the relations they satisfy (sin^2 + cos^2 = 1, r^2 = x), so
``(sin(t)^2 + cos(t)^2 - 1) exp(50)`` is proven.  A zero remainder is a proof.  A nonzero
remainder is *not* a refutation on its own: the claim is refuted only at an exact rational point
of the domain where the expression is proven nonzero, exactly (rational) or by an arb ball that
excludes 0 (:mod:`.arbeval`); that point and value, as exact text, are the counterexample.
Otherwise the answer is ``undecided``.  No floating-point tolerance and no ``simplify`` decide.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import sympy as sp

from .ideal import _LAST_CERT, _identities, atomize, last_certificate, reduce_numerator

__all__ = ["atomize", "last_certificate"]  # re-exported for steps and tests (and the names below)

# the status words (ARGUED: proven, but at least one step is a written argument), defined in the
# sympy-free labels.py so that certify reads status.KNOWN without importing sympy (issue #27)
from .labels import ARGUED, NUMERIC, PROVEN, REFUTED, STATUSES, UNDECIDED  # noqa: E402

# how a step was established (closed set)
EV_IDENTITY = "symbolic identity"  # numerator reduced to 0 (Groebner basis modulo the constraints)
EV_LDL = "exact LDL^T"  # rational matrix, LDL^T with diagonal pivoting, every pivot >= 0
EV_MINORS = "principal minors"  # symbolic principal minors, each manifestly >= 0
EV_ROOTS = (
    "real-root isolation"  # exact count of real roots of a univariate polynomial on an interval
)
EV_BERNSTEIN = (
    "Bernstein coefficients"  # polynomial >= 0 on [0, 1]: every Bernstein coefficient >= 0
)
EV_DERIVATIVE = "derivative sign"  # monotonicity from the exact sign of the derivative
EV_EXACT = "exact arithmetic"  # rational numbers, no rounding
EV_SIGN = "sign inference"  # sympy's sign of an expression in symbols declared positive
EV_INTERVAL = "interval arithmetic"  # proven enclosures (Arb balls, python-flint)
EV_COUNTEREXAMPLE = "counterexample"  # a point evaluated in this run where the claim fails
EV_NUMERIC = "numeric"  # floating point: evidence, never proof
EV_RULE = "kernel rule"  # a named textbook fact (closed catalogue, steps.RULES) on proven premises
EV_ARGUMENT = "argument"  # a written step, not machine-checked
EV_OPEN = "open"  # a step nobody has established (e.g. hypothesis H): always undecided
EV_HYPOTHESIS = (
    "hypothesis"  # an assumption of the claim's own statement (steps.given): given, not proven
)
EV_CLAIM = (
    "registered claim"  # another registered claim, with that claim's effective status (steps.cites)
)
EVIDENCE = (
    EV_OPEN,
    EV_IDENTITY,
    EV_LDL,
    EV_MINORS,
    EV_ROOTS,
    EV_BERNSTEIN,
    EV_DERIVATIVE,
    EV_EXACT,
    EV_SIGN,
    EV_INTERVAL,
    EV_COUNTEREXAMPLE,
    EV_NUMERIC,
    EV_RULE,
    EV_ARGUMENT,
    EV_CLAIM,
    EV_HYPOTHESIS,
)


@dataclass(frozen=True)
class Step:
    """One step of a claim's proof: its own status and evidence.  ``role`` says whether it
    belongs to the claim as printed (``claim``) or to its correction (``correction``)."""

    name: str
    status: str
    evidence: str
    detail: str
    counterexample: dict[str, Any] | None = None  # values: exact numbers or text
    role: str = "claim"
    # exact objects a checker needs (proofs_check/export.py writes them, recheck.py re-verifies)
    certificate: Any = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.status not in (PROVEN, REFUTED, UNDECIDED, NUMERIC):
            raise ValueError(f"unknown step status {self.status!r}")
        if self.evidence not in EVIDENCE:
            raise ValueError(f"unknown evidence {self.evidence!r}")
        if self.status == REFUTED and not self.counterexample:
            raise ValueError("a refuted step needs the counterexample evaluated in this run")
        if self.counterexample is not None:
            object.__setattr__(self, "counterexample", exact_point(self.counterexample))
        if self.evidence == EV_OPEN and self.status != UNDECIDED:
            raise ValueError("an open step is undecided")
        if self.evidence == EV_ARGUMENT and self.status != PROVEN:
            raise ValueError("an argument step is a written proof; it is proven or not a step")
        if self.evidence == EV_HYPOTHESIS and self.status != PROVEN:
            raise ValueError("a hypothesis step is given (proven), never decided")
        if self.role not in ("claim", "correction"):
            raise ValueError(f"unknown role {self.role!r}")

    def as_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "name": self.name,
            "status": self.status,
            "evidence": self.evidence,
            "detail": self.detail,
        }
        if self.counterexample is not None:
            d["counterexample"] = self.counterexample
        if self.role != "claim":
            d["role"] = self.role
        return d


def combine(steps: Sequence[Step]) -> tuple[str, dict[str, str] | None]:
    """The status of a list of steps: refuted (with that step's counterexample) beats undecided
    beats numeric beats argued beats proven.  An empty list, or one of hypotheses and kernel rules
    only (textbook facts applied to the claim's own assumptions, with no machine-checked object and
    no cited claim), is undecided, never proven."""
    if not steps or all(st.evidence in (EV_HYPOTHESIS, EV_RULE) for st in steps):
        return UNDECIDED, None  # nothing is shown beyond the claim's own hypotheses
    for st in steps:
        if st.status == REFUTED:
            return REFUTED, st.counterexample
    for want in (UNDECIDED, NUMERIC):
        if any(st.status == want for st in steps):
            return want, None
    if any(st.evidence == EV_ARGUMENT for st in steps):
        return ARGUED, None
    return PROVEN, None


def summary_of(status: str, steps: Sequence[Step]) -> str:
    """``proven``, or ``proven, 1 step by argument: <name>``, or the status with the failing step."""
    args = [s.name for s in steps if s.evidence == EV_ARGUMENT]
    if status == ARGUED:
        n = len(args)
        return f"proven, {n} step{'s' * (n != 1)} by argument: " + "; ".join(args)
    if status in (REFUTED, UNDECIDED, NUMERIC):
        bad = [s.name for s in steps if s.status == status]
        return f"{status} ({', '.join(bad)})" if bad else status
    return status


@dataclass(frozen=True)
class Outcome:
    """The outcome of one check: status, human detail, and for a refutation the numbers."""

    status: str
    detail: str
    counterexample: dict[str, Any] | None = None  # values: exact numbers or text
    correction: str | None = None
    correction_status: str | None = None
    data: dict[str, Any] = field(default_factory=dict)
    steps: tuple[Step, ...] = ()

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"unknown status {self.status!r}")
        if self.status == REFUTED and not self.counterexample:
            raise ValueError("a refutation needs a concrete counterexample")
        claim_steps = [s for s in self.steps if s.role == "claim"]
        if claim_steps and combine(claim_steps)[0] != self.status:
            raise ValueError(
                f"status {self.status!r} disagrees with its steps ({combine(claim_steps)[0]!r})"
            )
        if self.status in (PROVEN, ARGUED) and not claim_steps:
            raise ValueError("a proven claim lists its steps")

    @property
    def summary(self) -> str:
        return summary_of(self.status, [s for s in self.steps if s.role == "claim"])


@dataclass(frozen=True)
class Domain:
    """Where the symbols live: unit vectors (tuples of symbols with y^T y = 1, any length),
    positive and real symbols with ``ranges``, integers, and a predicate ``accept`` for extra
    assumptions (e.g. kd*m > 1) evaluated on the exact rational sample point.

    A symbol the domain does not declare is given the range of its sympy assumptions (positive:
    (1/20, 5), otherwise real: (-3, 3)); :func:`decide_zero` says so in its detail."""

    unit_vectors: Sequence[Sequence[sp.Symbol]] = ()
    positive: Sequence[sp.Symbol] = ()
    real: Sequence[sp.Symbol] = ()
    integers: dict[sp.Symbol, tuple[int, int]] = field(default_factory=dict)
    accept: Callable[[dict[sp.Symbol, sp.Rational]], bool] | None = None
    ranges: dict[sp.Symbol, tuple[float, float]] = field(default_factory=dict)

    def constraints(self) -> list[sp.Expr]:
        return [sum(c**2 for c in y) - 1 for y in self.unit_vectors]

    def declared(self) -> set[sp.Symbol]:
        return (
            {s for y in self.unit_vectors for s in y}
            | set(self.positive)
            | set(self.real)
            | set(self.integers)
        )

    def sample(
        self, rng: random.Random, extra: Sequence[sp.Symbol] = ()
    ) -> dict[sp.Symbol, sp.Rational]:
        """An exact rational point of the domain: unit vectors by inverse stereographic
        projection of a rational point (so |y| = 1 exactly), rationals in the open ranges;
        ``extra`` (undeclared) symbols by their sympy assumptions."""
        pos = list(self.positive) + [s for s in extra if s.is_positive]
        real = list(self.real) + [s for s in extra if not s.is_positive]
        for _ in range(1000):
            point: dict[sp.Symbol, sp.Rational] = {}
            for y in self.unit_vectors:
                u = [_rat(rng.gauss(0.0, 1.0), 40) for _ in range(len(y) - 1)]
                n2 = sum(x * x for x in u)
                v = [2 * x / (n2 + 1) for x in u] + [(n2 - 1) / (n2 + 1)]
                k = rng.randrange(len(y))  # which coordinate gets the pole
                v[k], v[-1] = v[-1], v[k]
                point.update(dict(zip(y, v)))
            for s in pos:
                lo, hi = self.ranges.get(s, (0.05, 5.0))
                point[s] = _rat_in(rng, lo, hi)
            for s in real:
                lo, hi = self.ranges.get(s, (-3.0, 3.0))
                point[s] = _rat_in(rng, lo, hi)
            for s, (lo, hi) in self.integers.items():
                point[s] = sp.Integer(rng.randint(lo, hi))
            if self.accept is None or bool(self.accept(point)):
                return point
        raise RuntimeError("domain sampler could not satisfy the assumptions")


def _rat(x: float, den: int) -> sp.Rational:
    return sp.Rational(round(x * den), den)


def _rat_in(rng: random.Random, lo: float, hi: float) -> sp.Rational:
    """A rational strictly inside (lo, hi)."""
    a, b = sp.Rational(str(lo)), sp.Rational(str(hi))
    return a + (b - a) * sp.Rational(rng.randint(1, 999), 1000)


def exact_str(x: Any) -> str:
    """An exact number as text ("-3/5"); floats are refused (a counterexample is exact)."""
    if isinstance(x, bool | float):
        raise TypeError(f"a counterexample holds exact numbers, not {x!r}")
    if isinstance(x, str):
        return x
    if isinstance(x, int | Fraction):
        return str(x)
    e = sp.sympify(x)
    if isinstance(e, sp.Float) or e.has(sp.Float):
        raise TypeError(f"a counterexample holds exact numbers, not {x!r}")
    return str(e)


def exact_point(values: dict[str, Any]) -> dict[str, str]:
    """A counterexample dict with every value as exact text."""
    return {k: exact_str(v) for k, v in values.items()}


# --------------------------------------------------------------------------- proofs
def reduce_modulo(expr: sp.Expr, domain: Domain) -> sp.Expr:
    """Numerator of ``expr`` reduced modulo the Groebner basis of the unit-vector ideal and the
    relations of its non-polynomial atoms (:func:`atomize`)."""
    return _reduce(expr, domain)[0]


def _reduce(expr: sp.Expr, domain: Domain) -> tuple[sp.Expr, str]:
    return reduce_numerator(expr, domain.constraints(), [s for y in domain.unit_vectors for s in y])


# --------------------------------------------------------------------------- refutations
def find_counterexample(
    exprs: Sequence[sp.Expr], domain: Domain, *, tries: int = 60, seed: int = 1
) -> dict[str, str] | None:
    """An exact rational point of the domain where some expression is proven nonzero, or None.

    Candidate points are screened in floating point (a filter only); a point is returned only
    when the expression's value there is an exact nonzero rational or an arb ball excluding 0
    (:func:`.arbeval.exact_sign`).  The returned dict holds the point and the value as exact
    text (``value``), never a float."""
    from .arbeval import exact_sign

    rng = random.Random(seed)
    syms = sorted(set().union(*(e.free_symbols for e in exprs)), key=lambda s: s.name)
    extra = [s for s in syms if s not in domain.declared()]
    funcs = [sp.lambdify(syms, e, modules="math") for e in exprs]
    for _ in range(tries):
        point = domain.sample(rng, extra)
        args = [float(point[s]) for s in syms]
        for f, e in zip(funcs, exprs):
            try:
                value = float(f(*args))
            except (ZeroDivisionError, ValueError, OverflowError, TypeError):
                value = 1.0  # let the exact evaluation decide
            if value == 0.0:
                continue
            exact = e.xreplace({s: point[s] for s in syms})
            if exact.has(sp.nan, sp.zoo) or exact.has(sp.oo):
                continue
            sign, text = exact_sign(exact)
            if sign:
                out = {s.name: str(point[s]) for s in sorted(point, key=lambda s: s.name)}
                out["value"] = text
                return out
    return None


class _Mutation:
    """Test hook (tests/test_proofs_mutants.py): perturb the ``target``-th identity a claim decides.

    ``with mutation(k):`` adds s/7 (s the first free symbol, or 1/7 for a constant) to the first
    expression of the k-th call of :func:`decide_zero`, i.e. it changes that step's target formula;
    the claim must then come out refuted or undecided, never proven."""

    target: int | None = None
    calls: int = 0
    hit: str | None = None


class mutation:  # noqa: N801 - used as a context manager
    def __init__(self, target: int) -> None:
        self.target = target

    def __enter__(self) -> type[_Mutation]:
        _Mutation.target, _Mutation.calls, _Mutation.hit = self.target, 0, None
        return _Mutation

    def __exit__(self, *exc: object) -> None:
        _Mutation.target = None


def _mutate(exprs: list[sp.Expr]) -> list[sp.Expr]:
    if _Mutation.target is None:
        return exprs
    k = _Mutation.calls
    _Mutation.calls += 1
    if k != _Mutation.target or not exprs:
        return exprs
    syms = sorted(exprs[0].free_symbols, key=lambda s: s.name)
    delta = syms[0] / 7 if syms else sp.Rational(1, 7)
    _Mutation.hit = f"{exprs[0]} + {delta}"
    return [exprs[0] + delta, *exprs[1:]]


def decide_zero(
    exprs: Sequence[sp.Expr] | sp.Expr, domain: Domain = Domain()
) -> tuple[str, dict | None, str]:
    """Decide ``e == 0`` for every e on the domain: (status, counterexample, detail).

    proven: every numerator is in the ideal of the constraints (Groebner remainder 0);
    refuted: an exact point where an entry is proven nonzero (exact rational or arb ball);
    undecided otherwise.  No floating-point tolerance decides anything."""
    if isinstance(exprs, sp.Basic):
        exprs = [exprs]
    if isinstance(exprs, sp.MatrixBase):
        exprs = list(exprs)
    exprs = _mutate([sp.sympify(e) for e in exprs])
    _LAST_CERT.clear()
    red = [_reduce(e, domain) for e in exprs]
    notes = sorted({n for _, n in red if n})
    undeclared = sorted(
        {s.name for e in exprs for s in e.free_symbols} - {s.name for s in domain.declared()}
    )
    dom_note = (
        f"; undeclared symbols {', '.join(undeclared)} ranged by their sympy assumptions"
        if undeclared
        else ""
    )
    if all(r == 0 for r, _ in red):
        certs = list(_LAST_CERT)
        _LAST_CERT.clear()
        _LAST_CERT.append(_identities(certs) if all(certs) else None)
        note = " modulo y^T y = 1" if domain.unit_vectors else ""
        extra = f" ({'; '.join(notes)})" if notes else ""
        return PROVEN, None, f"all {len(exprs)} entries reduce to 0{note}{extra}"
    _LAST_CERT.clear()
    bad = [e for e, (r, _) in zip(exprs, red) if r != 0]
    cex = find_counterexample(bad, domain)
    if cex is not None:
        return (
            REFUTED,
            cex,
            f"{len(bad)} of {len(exprs)} entries do not vanish; exact counterexample "
            f"(value {cex['value']}){dom_note}",
        )
    return (
        UNDECIDED,
        None,
        f"{len(bad)} entries have a nonzero remainder but no exact counterexample was found"
        + dom_note,
    )


def matrix_identity(
    lhs: sp.Matrix, rhs: sp.Matrix, domain: Domain = Domain()
) -> tuple[str, dict | None, str]:
    """Decide ``lhs == rhs`` entrywise on the domain."""
    if lhs.shape != rhs.shape:
        shapes = f"{lhs.shape} vs {rhs.shape}"
        return REFUTED, {"shape_mismatch": shapes}, f"shapes differ: {shapes}"
    return decide_zero(list(lhs - rhs), domain)


def unit_vector(name: str) -> tuple[sp.Symbol, sp.Symbol, sp.Symbol]:
    return sp.symbols(f"{name}1:4", real=True)


def skew(y: Sequence[sp.Expr]) -> sp.Matrix:
    return sp.Matrix([[0, -y[2], y[1]], [y[2], 0, -y[0]], [-y[1], y[0], 0]])


def proj(y: Sequence[sp.Expr]) -> sp.Matrix:
    v = sp.Matrix(y)
    return sp.eye(3) - v * v.T


def blocks(a: sp.Matrix, b: sp.Matrix, c: sp.Matrix, d: sp.Matrix) -> sp.Matrix:
    """The explicit 2x2 block matrix [[a, b], [c, d]] (stacked directly: sp.BlockMatrix's explicit
    form costs ~10 ms per call)."""
    return sp.Matrix.vstack(sp.Matrix.hstack(a, b), sp.Matrix.hstack(c, d))
