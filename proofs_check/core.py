"""Three-valued symbolic deciders (proven / refuted / undecided) used by every check.

An identity ``expr == 0`` on a variety (unit vectors: y^T y = 1, ...) is decided by reducing
the numerator of ``expr`` modulo a Groebner basis of the constraint ideal (``sympy.reduced``),
not by substituting y3**2 -> 1 - y1**2 - y2**2 (which leaves odd powers such as y3**3 and
wrongly reports true identities as false).  A zero remainder is a proof.  A nonzero remainder
is *not* a refutation on its own: the claim is refuted only when a concrete point of the
variety is found where the expression is numerically nonzero; that point is returned as the
counterexample.  Otherwise the answer is ``undecided``.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

PROVEN, REFUTED, UNDECIDED, NUMERIC = "proven", "refuted", "undecided", "numeric"
# every machine-checkable step is proven, but at least one step is a written argument (named in
# the claim's summary, e.g. "proven, 1 step by argument: spectral reduction"): never a bare proven
ARGUED = "proven-by-argument"
STATUSES = (PROVEN, ARGUED, REFUTED, UNDECIDED, NUMERIC)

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
EV_INTERVAL = "interval arithmetic"  # outward-rounded enclosures (mpmath.iv)
EV_COUNTEREXAMPLE = "counterexample"  # a point evaluated in this run where the claim fails
EV_NUMERIC = "numeric"  # floating point: evidence, never proof
EV_ARGUMENT = "argument"  # a written step, not machine-checked
EV_OPEN = "open"  # a step nobody has established (e.g. hypothesis H): always undecided
EVIDENCE = (
    EV_OPEN,
    EV_IDENTITY,
    EV_LDL,
    EV_MINORS,
    EV_ROOTS,
    EV_BERNSTEIN,
    EV_DERIVATIVE,
    EV_EXACT,
    EV_INTERVAL,
    EV_COUNTEREXAMPLE,
    EV_NUMERIC,
    EV_ARGUMENT,
)


@dataclass(frozen=True)
class Step:
    """One step of a claim's proof: its own status and evidence.  ``role`` says whether it
    belongs to the claim as printed (``claim``) or to its correction (``correction``)."""

    name: str
    status: str
    evidence: str
    detail: str
    counterexample: dict[str, float] | None = None
    role: str = "claim"

    def __post_init__(self) -> None:
        if self.status not in (PROVEN, REFUTED, UNDECIDED, NUMERIC):
            raise ValueError(f"unknown step status {self.status!r}")
        if self.evidence not in EVIDENCE:
            raise ValueError(f"unknown evidence {self.evidence!r}")
        if self.status == REFUTED and not self.counterexample:
            raise ValueError("a refuted step needs the counterexample evaluated in this run")
        if self.evidence == EV_OPEN and self.status != UNDECIDED:
            raise ValueError("an open step is undecided")
        if self.evidence == EV_ARGUMENT and self.status != PROVEN:
            raise ValueError("an argument step is a written proof; it is proven or not a step")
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


def combine(steps: Sequence[Step]) -> tuple[str, dict[str, float] | None]:
    """The status of a list of steps: refuted (with that step's counterexample) beats undecided
    beats numeric beats argued beats proven.  An empty list is undecided, never proven."""
    if not steps:
        return UNDECIDED, None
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
    counterexample: dict[str, float] | None = None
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
    """Where the symbols live: unit vectors (triples of symbols with y^T y = 1), positive
    symbols, and a sampler predicate for extra assumptions (e.g. kd*m > 1)."""

    unit_vectors: Sequence[Sequence[sp.Symbol]] = ()
    positive: Sequence[sp.Symbol] = ()
    real: Sequence[sp.Symbol] = ()
    integers: dict[sp.Symbol, tuple[int, int]] = field(default_factory=dict)
    accept: Callable[[dict[sp.Symbol, float]], bool] | None = None
    ranges: dict[sp.Symbol, tuple[float, float]] = field(default_factory=dict)

    def constraints(self) -> list[sp.Expr]:
        return [sum(c**2 for c in y) - 1 for y in self.unit_vectors]

    def sample(self, rng: random.Random) -> dict[sp.Symbol, float]:
        for _ in range(1000):
            point: dict[sp.Symbol, float] = {}
            for y in self.unit_vectors:
                v = [rng.gauss(0.0, 1.0) for _ in y]
                n = sum(x * x for x in v) ** 0.5
                point.update({s: x / n for s, x in zip(y, v)})
            for s in self.positive:
                lo, hi = self.ranges.get(s, (0.05, 5.0))
                point[s] = rng.uniform(lo, hi)
            for s in self.real:
                lo, hi = self.ranges.get(s, (-3.0, 3.0))
                point[s] = rng.uniform(lo, hi)
            for s, (lo, hi) in self.integers.items():
                point[s] = float(rng.randint(lo, hi))
            if self.accept is None or self.accept(point):
                return point
        raise RuntimeError("domain sampler could not satisfy the assumptions")


def reduce_modulo(expr: sp.Expr, domain: Domain) -> sp.Expr:
    """Numerator of ``expr`` reduced modulo the Groebner basis of the unit-vector ideal."""
    num, _den = sp.fraction(sp.together(sp.expand(expr)))
    num = sp.expand(num)
    cons = domain.constraints()
    if not cons or num == 0:
        return num
    gens = sorted({s for y in domain.unit_vectors for s in y}, key=lambda s: s.name)
    others = sorted(num.free_symbols - set(gens), key=lambda s: s.name)
    basis = sp.groebner(cons, *gens, order="grevlex")
    _, rem = sp.reduced(num, list(basis.exprs), *gens, *others, order="grevlex")
    return sp.expand(rem)


def find_counterexample(
    exprs: Sequence[sp.Expr], domain: Domain, *, tries: int = 200, seed: int = 1, tol: float = 1e-7
) -> dict[str, float] | None:
    """A point of the domain where some expression is numerically nonzero (> tol), or None."""
    rng = random.Random(seed)
    syms = sorted(set().union(*(e.free_symbols for e in exprs)), key=lambda s: s.name)
    funcs = [sp.lambdify(syms, e, modules="math") for e in exprs]
    for _ in range(tries):
        point = domain.sample(rng)
        args = [point.get(s, 0.0) for s in syms]
        for f in funcs:
            try:
                value = float(f(*args))
            except (ZeroDivisionError, ValueError, OverflowError):
                continue
            if abs(value) > tol:
                return {s.name: point[s] for s in point}
    return None


def decide_zero(
    exprs: Sequence[sp.Expr] | sp.Expr, domain: Domain = Domain()
) -> tuple[str, dict | None, str]:
    """Decide ``e == 0`` for every e on the domain: (status, counterexample, detail)."""
    if isinstance(exprs, sp.Basic):
        exprs = [exprs]
    if isinstance(exprs, sp.MatrixBase):
        exprs = list(exprs)
    exprs = list(exprs)
    remainders = [reduce_modulo(e, domain) for e in exprs]
    if all(r == 0 for r in remainders):
        note = " modulo y^T y = 1" if domain.unit_vectors else ""
        return PROVEN, None, f"all {len(exprs)} entries reduce to 0{note}"
    bad = [e for e, r in zip(exprs, remainders) if r != 0]
    cex = find_counterexample(bad, domain)
    if cex is not None:
        return (
            REFUTED,
            cex,
            f"{len(bad)} of {len(exprs)} entries do not vanish; counterexample found",
        )
    simplified = [sp.simplify(e) for e in bad]
    if all(s == 0 for s in simplified):
        return (
            PROVEN,
            None,
            f"all entries vanish (sympy.simplify on {len(bad)} non-polynomial entries)",
        )
    return (
        UNDECIDED,
        None,
        f"{len(bad)} entries have a nonzero remainder but no counterexample was found",
    )


def matrix_identity(
    lhs: sp.Matrix, rhs: sp.Matrix, domain: Domain = Domain()
) -> tuple[str, dict | None, str]:
    """Decide ``lhs == rhs`` entrywise on the domain."""
    if lhs.shape != rhs.shape:
        return REFUTED, {"shape_mismatch": 1.0}, f"shapes differ: {lhs.shape} vs {rhs.shape}"
    return decide_zero(list(lhs - rhs), domain)


def unit_vector(name: str) -> tuple[sp.Symbol, sp.Symbol, sp.Symbol]:
    return sp.symbols(f"{name}1:4", real=True)


def skew(y: Sequence[sp.Expr]) -> sp.Matrix:
    return sp.Matrix([[0, -y[2], y[1]], [y[2], 0, -y[0]], [-y[1], y[0], 0]])


def proj(y: Sequence[sp.Expr]) -> sp.Matrix:
    v = sp.Matrix(y)
    return sp.eye(3) - v * v.T


def blocks(a: sp.Matrix, b: sp.Matrix, c: sp.Matrix, d: sp.Matrix) -> sp.Matrix:
    return sp.Matrix(sp.BlockMatrix([[a, b], [c, d]]))
