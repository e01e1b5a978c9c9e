"""Machine checks for the steps of a claim, each returning a :class:`~.core.Step`.

* ``identity``: a symbolic identity decided by :func:`~.core.decide_zero` (three-valued).
* ``psd_rational``: a rational symmetric matrix is PSD, decided exactly by LDL^T with diagonal
  pivoting; a failure comes with the vector x (rational) and the value x^T M x < 0.
* ``nonneg_bernstein``: a polynomial in u is >= 0 on [0, 1] when every Bernstein coefficient is
  manifestly >= 0 (sympy's sign inference on positive symbols); otherwise undecided.
* ``positive_on_interval``: a univariate rational polynomial is > 0 on [a, b]: no real root in
  [a, b] (exact isolation, ``Poly.count_roots``) and positive at a; a negative value at a
  rational point is a refutation.
* ``monotone``: the sign of an exact derivative (sign inference on positive symbols, or
  ``positive_on_interval`` on the derivative's numerator for a univariate rational function).
* ``rule``: one of a closed catalogue of textbook facts (:data:`RULES`, each with its reference)
  applied to premises that are machine-checked steps of the same claim: proven only when every
  premise is proven, undecided otherwise.
* ``argument``: a written step, kept visible as such.

Nothing here turns "not proven" into "refuted": a refuted step always carries the point that
was evaluated in this run.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

import sympy as sp

from .core import (
    EV_ARGUMENT,
    EV_BERNSTEIN,
    EV_DERIVATIVE,
    EV_IDENTITY,
    EV_LDL,
    EV_ROOTS,
    EV_RULE,
    PROVEN,
    REFUTED,
    UNDECIDED,
    Domain,
    Step,
    decide_zero,
    last_certificate,
    matrix_identity,
)

NO_CONSTRAINTS = Domain()


def identity(
    name: str, exprs, domain: Domain = NO_CONSTRAINTS, *, role: str = "claim", note: str = ""
) -> Step:
    """Step: every expression in ``exprs`` vanishes on the domain."""
    st, cex, det = decide_zero(exprs, domain)
    cert = last_certificate() if st == PROVEN else None
    return Step(name, st, EV_IDENTITY, det + (f"; {note}" if note else ""), cex, role, cert)


def matrix_eq(
    name: str,
    lhs: sp.Matrix,
    rhs: sp.Matrix,
    domain: Domain = NO_CONSTRAINTS,
    *,
    role: str = "claim",
) -> Step:
    """Step: ``lhs == rhs`` entrywise on the domain."""
    st, cex, det = matrix_identity(lhs, rhs, domain)
    cert = last_certificate() if st == PROVEN else None
    return Step(name, st, EV_IDENTITY, det, cex, role, cert)


def argument(name: str, text: str, *, fact: str, role: str = "claim") -> Step:
    """A written step (not machine-checked), reported as such, naming the textbook fact it uses."""
    if not fact.strip():
        raise ValueError("a prose step names the textbook fact it uses")
    return Step(name, PROVEN, EV_ARGUMENT, f"{text} [textbook fact: {fact}]", None, role)


# the kernel's inference rules: textbook facts, each stated exactly and cited; a rule step is only
# as strong as its premises, which are machine-checked steps listed next to it
RULES: dict[str, str] = {
    "rayleigh": "for real symmetric M, lambda_min(M) |x|^2 <= x^T M x <= lambda_max(M) |x|^2 with lambda_min, "
    "lambda_max the smallest and largest roots of det(l I - M); the eigenvalues of M^-1 are the reciprocals of "
    "those of M (Rayleigh-Ritz, spectral theorem, Horn & Johnson, Matrix Analysis, Thm 4.2.2)",
    "integral-monotone": "if x^T (A(t) - B(t)) x >= 0 for every t and x, then (1/T) int_t^{t+T} A >= "
    "(1/T) int_t^{t+T} B (monotonicity and linearity of the integral, Rudin, Real and Complex Analysis 1.24, 1.32)",
    "integral-linear": "a constant matrix leaves the integral, int C^T X(s) C ds = C^T (int X(s) ds) C, and "
    "tau = t + s changes variables; an orthogonal similarity keeps the spectrum (linearity of the integral)",
    "monotone-from-derivative": "a differentiable L with L'(t) <= 0 on an interval is non-increasing "
    "there (mean value theorem, Rudin, Principles of Mathematical Analysis, Thm 5.11)",
    "fundamental-theorem": "if F is differentiable on [a, b] with F' = f continuous, then int_a^b f = F(b) - F(a) "
    "(fundamental theorem of calculus, Rudin, Principles of Mathematical Analysis, Thm 6.21)",
    "cauchy-schwarz-integral": "for f square-integrable on [a, b] with values in R^n: |int_a^b f|^2 <= (b - a) "
    "int_a^b |f|^2 (Cauchy-Schwarz inequality in L^2, Rudin, Real and Complex Analysis, Thm 3.5 with p = q = 2)",
    "dini-monotone": "a continuous v on [a, b) whose upper right Dini derivative satisfies D+ v(t) <= 0 for every t "
    "in [a, b) is non-increasing there; and for C^1 phi > 0 and C^1 w, D+(phi (u - w)) = phi (D+ u - w') + phi' (u - w) "
    "(limit laws) (monotonicity theorem for Dini derivatives, e.g. Hagood & Thomson, Recovering a function from a "
    "Dini derivative, Amer. Math. Monthly 113 (2006); the fact behind Khalil, Nonlinear Systems, 3rd ed., Lemma 3.4)",
    "cayley-hamilton": "every square matrix satisfies its characteristic polynomial: det(l I - D) = "
    "p(l) implies p(D) = 0 (Cayley-Hamilton theorem, Horn & Johnson, Matrix Analysis, Thm 2.4.3.2)",
    "operator-norm": "for a real symmetric K with K <= k I (k >= 0) and K >= 0, |K v| <= ||K|| |v| = lambda_max(K) |v| "
    "<= k |v| for every v (spectral norm of a symmetric matrix, Horn & Johnson, Matrix Analysis, 5.6.6)",
    "variation-of-constants": "the solution of x' = A(t) x + u(t) (A, u piecewise continuous) is x(t) = Phi(t, 0) x(0) + "
    "int_0^t Phi(t, s) u(s) ds with Phi the transition matrix; with |int g| <= int |g| and |M v| <= ||M|| |v| "
    "(Khalil, Nonlinear Systems, 3rd ed., Sec. 4.6; Rugh, Linear System Theory, Thm 3.3)",
    "induction": "if P(1) holds and P(N-1) implies P(N) for every integer N >= 2, then P(N) holds for every integer "
    "N >= 1 (induction on the natural numbers, Rudin, Principles of Mathematical Analysis, 1.7)",
    "finite-sum": "for a finite index set N with |N| = m (any m >= 0; the empty sum is 0): if a_l = b_l + c_l for "
    "every l in N (an identity proven for a generic index l, i.e. for symbols standing for any member of N), then "
    "sum_N a_l = sum_N b_l + sum_N c_l; sum_N (C_l x) = (sum_N C_l) x; sum_N c = m c for c independent of l; and a "
    "sum of terms each >= 0 (of PSD quadratic forms) is >= 0 (commutativity, associativity and distributivity of "
    "finite sums, by induction on m; Rudin, Principles of Mathematical Analysis, 1.12 and 1.7)",
    "spectral-blocks": "a real symmetric S is U diag(s_k) U^T with U orthogonal; a 2x2 block matrix whose "
    "blocks are polynomials in S is congruent by blkdiag(U, U) to the direct sum of its 2x2 symbols at s_k, so "
    "it is PSD iff the symbol is PSD at every eigenvalue s_k (spectral theorem, Horn & Johnson Thm 4.1.5)",
}


def rule(
    name: str,
    rule_id: str | tuple[str, ...],
    premises: Sequence[Step],
    applied: str,
    *,
    role: str = "claim",
) -> Step:
    """Step: the kernel rule ``rule_id`` (or several, applied in turn) applied to ``premises``
    (steps of the same claim: machine-checked, or hypotheses of the claim's statement)."""
    ids = (rule_id,) if isinstance(rule_id, str) else tuple(rule_id)
    for rid in ids:
        if rid not in RULES:
            raise ValueError(f"unknown kernel rule {rid!r}")
    if not premises:
        raise ValueError("a rule step needs machine-checked premises")
    open_ = [p.name for p in premises if p.status != PROVEN or p.evidence == EV_ARGUMENT]
    detail = (
        "; ".join(f"rule {rid}: {RULES[rid]}" for rid in ids)
        + f"; applied to: {applied}; premises: "
        + "; ".join(p.name for p in premises)
    )
    if open_:
        return Step(
            name, UNDECIDED, EV_RULE, detail + "; not proven: " + "; ".join(open_), None, role
        )
    return Step(name, PROVEN, EV_RULE, detail, None, role)


def given(name: str, text: str, *, role: str = "claim") -> Step:
    """Step: an assumption of the claim's own statement (a premise for the rules, never a
    conclusion): proven in the sense of "given", with evidence ``hypothesis``."""
    from .core import EV_HYPOTHESIS

    return Step(name, PROVEN, EV_HYPOTHESIS, f"hypothesis of the claim: {text}", None, role)


def cites(name: str, cid: str, *, role: str = "claim", uses: str = "") -> Step:
    """Step: the registered claim ``cid``, with its effective status (an erratum's correction).

    proven -> proven (evidence "registered claim"); proven-by-argument -> a prose step naming the
    cited claim's own prose steps and their textbook facts (so the citing claim is argued too);
    undecided / numeric -> the same; refuted (no correction) -> refuted with its counterexample."""
    from .core import ARGUED, EV_CLAIM, NUMERIC
    from .registry import outcome_of
    from .status import effective

    out = outcome_of(cid)
    st, ev, det = effective(out)
    what = f"registered claim {cid}" + (f" ({uses})" if uses else "") + f": {det}"
    if st == PROVEN:
        return Step(name, PROVEN, EV_CLAIM, what + f" [evidence: {ev}]", None, role)
    if st == ARGUED:
        own = [s for s in out.steps if s.evidence == EV_ARGUMENT]
        facts = "; ".join(
            s.detail.rsplit("[textbook fact: ", 1)[-1].rstrip("]")
            for s in own
            if "[textbook fact: " in s.detail
        )
        return Step(
            name,
            PROVEN,
            EV_ARGUMENT,
            f"{what} [textbook fact: {facts or 'see ' + cid}]",
            None,
            role,
        )
    if st == REFUTED:
        cex = out.counterexample or {"claim": cid}
        return Step(name, REFUTED, EV_CLAIM, what, cex, role)
    return Step(name, NUMERIC if st == NUMERIC else UNDECIDED, EV_CLAIM, what, None, role)


def from_result(
    name: str, result: tuple[str, dict | None, str], evidence: str, *, role: str = "claim"
) -> Step:
    st, cex, det = result
    cert = last_certificate() if st == PROVEN and evidence == EV_IDENTITY else None
    return Step(name, st, evidence, det, cex, role, cert)


# ----------------------------------------------------------------------------- exact PSD
def _q(x) -> sp.Rational:
    if isinstance(x, Fraction):
        return sp.Rational(x.numerator, x.denominator)
    r = sp.nsimplify(x) if isinstance(x, float) else sp.sympify(x)
    if not r.is_Rational:
        raise ValueError(f"psd_rational needs rational entries, got {x!r}")
    return r


def ldl_psd(M) -> tuple[bool, list[sp.Rational], list[sp.Rational] | None]:
    """Exact PSD test of a symmetric rational matrix: (is_psd, pivots, witness).

    LDL^T with diagonal pivoting on the Schur complements.  If a Schur complement has a negative
    diagonal entry, or a zero diagonal with a nonzero off-diagonal entry, ``witness`` is a
    rational vector x with x^T M x < 0."""
    A = sp.Matrix(M).applyfunc(_q)
    n = A.rows
    if A != A.T:
        raise ValueError("ldl_psd needs a symmetric matrix")
    elim: list[int] = []
    pivots: list[sp.Rational] = []
    while True:
        rest = [k for k in range(n) if k not in elim]
        if not rest:
            return True, pivots, None
        if elim:
            AEE = A.extract(elim, elim)
            AER = A.extract(elim, rest)
            S = A.extract(rest, rest) - AER.T * AEE.inv() * AER
        else:
            S = A.extract(rest, rest)

        def lift(z: sp.Matrix) -> list[sp.Rational]:
            x = sp.zeros(n, 1)
            for k, r in enumerate(rest):
                x[r] = z[k]
            if elim:
                xe = -AEE.inv() * AER * z
                for k, e in enumerate(elim):
                    x[e] = xe[k]
            return list(x)

        diag = [S[k, k] for k in range(len(rest))]
        neg = [k for k, d in enumerate(diag) if d < 0]
        if neg:
            z = sp.zeros(len(rest), 1)
            z[neg[0]] = 1
            return False, pivots + [diag[neg[0]]], lift(z)
        j = max(range(len(rest)), key=lambda k: diag[k])
        if diag[j] == 0:
            for a in range(len(rest)):
                for b in range(len(rest)):
                    if S[a, b] != 0:
                        z = sp.zeros(len(rest), 1)
                        z[a], z[b] = 1, -sp.sign(S[a, b])
                        return False, pivots, lift(z)
            return True, pivots + [sp.Integer(0)] * len(rest), None
        pivots.append(diag[j])
        elim.append(rest[j])


def ldl_certificate(M) -> dict | None:
    """P M P^T = L D L^T (L unit lower triangular, D >= 0 diagonal), exact rationals, with the
    symmetric pivoting order; None when a zero pivot leaves a nonzero column (not PSD)."""
    A = sp.Matrix(M).applyfunc(_q)
    n = A.rows
    order: list[int] = []
    S = A.copy()
    rest = list(range(n))
    L = sp.zeros(n, n)
    D = [sp.Integer(0)] * n
    for k in range(n):
        # largest remaining diagonal entry of the current Schur complement
        j = max(rest, key=lambda r: S[r, r])
        order.append(j)
        rest.remove(j)
        d = S[j, j]
        D[k] = d
        if d == 0:
            if any(S[j, r] != 0 for r in rest):
                return None
            continue
        for r in rest:
            S_rj = S[r, j]
            for c in rest:
                S[r, c] -= S_rj * S[j, c] / d
    # L from the pivot order: L[a, b] = (P A P^T) factor, recomputed by elimination in that order
    Pm = A.extract(order, order)
    L = sp.eye(n)
    W = Pm.copy()
    for k in range(n):
        if W[k, k] == 0:
            continue
        for r in range(k + 1, n):
            L[r, k] = W[r, k] / W[k, k]
        for r in range(k + 1, n):
            for c in range(k + 1, n):
                W[r, c] -= L[r, k] * W[k, c]
    Dd = [W[k, k] for k in range(n)]
    return {
        "kind": "ldl",
        "matrix": [[str(v) for v in A.row(i)] for i in range(n)],
        "order": order,
        "L": [[str(v) for v in L.row(i)] for i in range(n)],
        "D": [str(v) for v in Dd],
    }


def psd_rational(name: str, M, *, role: str = "claim", what: str = "M") -> Step:
    """Step: the rational symmetric matrix ``M`` is PSD (exact LDL^T)."""
    ok, piv, x = ldl_psd(M)
    if ok:
        pd = all(p > 0 for p in piv) and len(piv) == sp.Matrix(M).rows
        cert = ldl_certificate(M)
        return Step(
            name,
            PROVEN,
            EV_LDL,
            f"{what} {'> 0' if pd else '>= 0'}: exact LDL^T pivots "
            + ", ".join(str(p) if len(str(p)) < 24 else f"{float(p):.6g}" for p in piv),
            None,
            role,
            cert,
        )
    A = sp.Matrix(M).applyfunc(_q)
    assert x is not None  # ldl_psd returns a witness whenever it says "not PSD"
    xv = sp.Matrix(x)
    val = (xv.T * A * xv)[0]
    assert val < 0  # the witness is evaluated here, exactly
    cex = {f"x{k + 1}": str(v) for k, v in enumerate(x)} | {"xMx": str(val)}
    cert = {
        "kind": "psd-witness",
        "matrix": [[str(v) for v in A.row(i)] for i in range(A.rows)],
        "x": [str(v) for v in x],
    }
    return Step(
        name, REFUTED, EV_LDL, f"{what} is not PSD: x^T {what} x = {val} < 0", cex, role, cert
    )


# ----------------------------------------------------------------------------- polynomials
def bernstein_coefficients(p: sp.Expr, u: sp.Symbol) -> list[sp.Expr]:
    """Bernstein coefficients b_k of p on [0, 1]: p(u) = sum_k b_k C(n,k) u^k (1-u)^(n-k)."""
    P = sp.Poly(sp.expand(p), u)
    n = P.degree()
    a = [P.coeff_monomial(u**i) for i in range(n + 1)]
    # exact rational arithmetic, then factored (sign inference reads products of positive symbols)
    return [
        sp.factor(
            sp.expand(sum(sp.binomial(k, i) / sp.binomial(n, i) * a[i] for i in range(k + 1)))
        )
        for k in range(n + 1)
    ]


def nonneg_bernstein(name: str, p: sp.Expr, u: sp.Symbol, *, role: str = "claim") -> Step:
    """Step: p(u) >= 0 for u in [0, 1], from manifestly nonnegative Bernstein coefficients."""
    bs = bernstein_coefficients(p, u)
    unknown = [b for b in bs if b.is_nonnegative is not True]
    if not unknown:
        return Step(
            name,
            PROVEN,
            EV_BERNSTEIN,
            f"{len(bs)} Bernstein coefficients on [0, 1], each >= 0: " + ", ".join(map(str, bs)),
            None,
            role,
        )
    return Step(
        name,
        UNDECIDED,
        EV_BERNSTEIN,
        f"sign of Bernstein coefficient(s) {', '.join(map(str, unknown))} not inferred",
        None,
        role,
    )


def positive_on_interval(
    name: str, p: sp.Expr, x: sp.Symbol, a, b, *, role: str = "claim", closed: bool = True
) -> Step:
    """Step: the univariate rational polynomial p is > 0 on [a, b] (or (a, b) with
    ``closed=False``), by exact real-root isolation."""
    P = sp.Poly(sp.expand(p), x)
    if not P.free_symbols <= {x} or not all(c.is_Rational for c in P.all_coeffs()):
        return Step(name, UNDECIDED, EV_ROOTS, "not a rational univariate polynomial", None, role)
    a, b = sp.Rational(a), sp.Rational(b)
    n_roots = P.count_roots(a, b)
    inner = [r for r in P.real_roots() if a <= r <= b] if n_roots else []
    if not closed:
        inner = [r for r in inner if r != a and r != b]
    mid = (a + b) / 2
    if not inner and P.eval(mid) > 0:
        return Step(
            name,
            PROVEN,
            EV_ROOTS,
            f"no real root of {P.as_expr()} in {'[' if closed else '('}{a}, {b}{']' if closed else ')'} "
            f"(exact count {n_roots} on the closed interval) and p({mid}) = {P.eval(mid)} > 0",
            None,
            role,
        )
    # look for a rational point with p < 0: endpoints, midpoints between isolated roots
    pts = [a, b, mid]
    ivs = P.intervals(inf=a, sup=b, eps=sp.Rational(1, 10**6))
    edges = sorted(
        {a, b, *[sp.Rational(lo) for (lo, hi), _ in ivs], *[sp.Rational(hi) for (lo, hi), _ in ivs]}
    )
    pts += [(u + v) / 2 for u, v in zip(edges, edges[1:])]
    for q in pts:
        if (closed or a < q < b) and P.eval(q) < 0:
            return Step(
                name,
                REFUTED,
                EV_ROOTS,
                f"p({q}) = {P.eval(q)} < 0",
                {str(x): q, "p": P.eval(q)},
                role,
            )
    return Step(
        name,
        UNDECIDED,
        EV_ROOTS,
        f"{len(inner)} root(s) in the interval, no negative value found",
        None,
        role,
    )


def monotone(
    name: str,
    f: sp.Expr,
    x: sp.Symbol,
    *,
    increasing: bool = True,
    interval: tuple | None = None,
    role: str = "claim",
) -> Step:
    """Step: f is strictly increasing (decreasing) in x, from the exact sign of df/dx: sign
    inference on positive symbols, or root isolation of the numerator on ``interval``."""
    df = sp.factor(sp.together(sp.diff(f, x)))
    target = df if increasing else -df
    if target.is_positive:
        return Step(name, PROVEN, EV_DERIVATIVE, f"d/d{x} = {df}, sign inferred", None, role)
    if interval is not None:
        num, den = sp.fraction(sp.together(target))

        def sign(e) -> int:
            for sgn in (1, -1):
                if (
                    positive_on_interval(
                        name, sgn * e, x, *interval, role=role, closed=False
                    ).status
                    == PROVEN
                ):
                    return sgn
            return 0

        sn, sd = sign(num), sign(den)
        if sn * sd == 1:
            return Step(
                name,
                PROVEN,
                EV_DERIVATIVE,
                f"d/d{x} = {df}: numerator and denominator have constant signs on the open interval "
                f"{interval} (exact root isolation)",
                None,
                role,
            )
    return Step(name, UNDECIDED, EV_DERIVATIVE, f"sign of d/d{x} = {df} not decided", None, role)


def all_proven(steps: Sequence[Step]) -> bool:
    return all(s.status == PROVEN for s in steps)


__all__ = [
    "argument",
    "cites",
    "given",
    "from_result",
    "identity",
    "ldl_psd",
    "matrix_eq",
    "monotone",
    "nonneg_bernstein",
    "positive_on_interval",
    "psd_rational",
    "rule",
    "RULES",
    "bernstein_coefficients",
    "EV_ARGUMENT",
]
