"""Rigorous Assumption-1 and PE steps for expression motions (issue #16, item 2).

The parsed components (sympy trees from :mod:`bearcert.expr`) are decided, not sampled:

* :func:`prove_period` -- f(t + P) - f(t) == 0 for every component (the motion is periodic, so
  "for all t" reduces to one period).  Proven symbolically (sympy's automatic reduction of
  shifted trigonometric arguments, then ``rewrite(exp)`` + ``expand`` / ``simplify`` under a time
  limit), refuted by a ball evaluation at some t (searched over many periods) whose enclosure
  excludes 0, else undecided.
* :func:`prove_bounds` -- Assumption 1 of the paper: sup ||v_i*(t)||, sup ||u_i*(t)|| and a lower
  bound of ||p_ij*(t)|| over one proven period by an adaptive cover of [0, P] with ``arb``
  enclosures (:mod:`bearcert.model.arbexpr`); a pole ends as "Assumption 1 fails: unbounded desired
  trajectory" (proven by ``sympy.limit`` where possible), a vanishing p_ij* as "bearing undefined".
* :func:`prove_pe_level` -- Definition 1 [def:pe of matrix]: a rigorous lower bound of
  mu_i(T) = inf_s lambda_min((1/T) int_s^{s+T} sum_j pi_{g_ij*}) by interval Riemann sums over the
  cover (mean-value form with the proven bound ||d/dt pi_g|| = ||g'|| <= ||v_ij*|| / ||p_ij*||),
  window starts on the cell grid and the exact check of lambda_min of each window's midpoint matrix
  (LDL^T in ball arithmetic, Weyl's inequality for the radius).

Every function takes a :class:`~bearcert.model.budget.WorkBudget` (work units: ball evaluations
of cells, lambda_min checks, symbolic calls) and returns a small frozen result with a
three-valued :class:`~bearcert.status.Status`: the same spec gives the same results on a quiet
and on a loaded machine.  Nothing here ever hangs: the covers have cell caps, the symbolic calls a
size bound, and wall time is a safety net whose expiry raises
:class:`~bearcert.errors.CannotProveError` (budget_reached), named by the caller.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np
from flint import arb, fmpq  # a hard dependency (pyproject)

from ..errors import CannotProveError
from ..status import Evidence, Status
from ..tolerances import (
    EXPR_BOUND_RTOL,
    EXPR_COVER_INITIAL_CELLS,
    EXPR_COVER_MAX_CELLS,
    EXPR_PE_INITIAL_CELLS,
    EXPR_PE_MAX_CELLS,
    EXPR_PE_RTOL,
    EXPR_PERIOD_CANDIDATE_RTOL,
    EXPR_PERIOD_MAX_DENOMINATOR,
    EXPR_PERIOD_NOISE_RTOL,
    EXPR_PERIOD_SEARCH_PERIODS,
    EXPR_PERIOD_SEARCH_POINTS,
    EXPR_POLE_WIDTH,
    EXPR_SYMBOLIC_MAX_OPS,
    EXPR_SYMBOLIC_SECONDS,
)
from .arbexpr import _ipow, compile_exprs, lower, precision, upper
from .budget import WorkBudget
from .validated.system import to_fraction

_BITS = 128  # working precision of the refutations (a mismatch of 1e-16 is still resolved)


def _t():
    import sympy

    return sympy.Symbol("t", real=True)


def _clip(text: str) -> str:
    return text if len(text) <= 200 else text[:197] + "..."


@dataclass(frozen=True)
class StepResult:
    """One proof step: ``status`` (holds / fails / undecided), how (``evidence``), a short
    ``detail`` (<= 200 characters) and the time ``t`` of a counterexample or witness."""

    step: str
    status: Status
    evidence: Evidence
    detail: str
    t: float | None = None
    value: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "detail", _clip(self.detail))


# ----------------------------------------------------------------------------- budgets
class _Timeout(Exception):
    pass


@contextlib.contextmanager
def _alarm(seconds: float) -> Iterator[None]:
    """Raise :class:`_Timeout` in the block after ``seconds`` of wall time (SIGALRM: main
    thread only; :func:`_bounded_call` runs other threads' calls on a helper thread)."""
    if seconds <= 0:
        raise _Timeout

    def handler(signum: int, frame: object) -> None:
        raise _Timeout

    old = signal.signal(signal.SIGALRM, handler)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _bounded_call(fn: Callable[..., Any], seconds: float, *args: Any) -> Any:
    """``fn(*args)`` with a wall-clock limit in any thread (issue #23: Dask workers too).

    On the main thread SIGALRM interrupts the call; elsewhere it runs on a daemon helper thread
    that is abandoned (not waited for) past the limit.  Raises :class:`_Timeout` past it."""
    if threading.current_thread() is threading.main_thread() and hasattr(signal, "setitimer"):
        with _alarm(seconds):
            return fn(*args)
    if seconds <= 0:
        raise _Timeout
    box: dict[str, Any] = {}

    def run() -> None:
        try:
            box["value"] = fn(*args)
        except BaseException as exc:  # re-raised in the caller's thread below
            box["error"] = exc

    helper = threading.Thread(target=run, daemon=True, name="bearcert-sympy")
    helper.start()
    helper.join(seconds)
    if helper.is_alive():
        raise _Timeout
    if "error" in box:
        raise box["error"]
    return box.get("value")


def _symbolic(fn: Callable[..., Any], budget: WorkBudget, *args: Any, size: Any = None) -> Any:
    """``fn(*args)``, a sympy transformation that may prove a step; None when it is not tried
    or sympy cannot do it (an unsupported transformation is "not proven", never an error).

    Deterministic bounds (issue #23): one work unit of ``budget`` per call (none left: not
    tried) and the size of the expression ``size`` (``sympy.count_ops`` above
    EXPR_SYMBOLIC_MAX_OPS: not tried).  The wall-clock limit EXPR_SYMBOLIC_SECONDS is a safety
    net only: past it :class:`~bearcert.errors.CannotProveError` (budget_reached) names the
    step."""
    if budget.tick():
        return None
    if size is not None:
        import sympy

        if sympy.count_ops(size) > EXPR_SYMBOLIC_MAX_OPS:
            return None
    left = min(EXPR_SYMBOLIC_SECONDS, budget.seconds_left())
    try:
        return _bounded_call(fn, left, *args)
    except _Timeout:
        raise CannotProveError(
            budget.step,
            f"a symbolic call exceeded the wall-clock safety net of {EXPR_SYMBOLIC_SECONDS:g} s",
            budget_reached=True,
        ) from None
    except (ValueError, TypeError, NotImplementedError, AttributeError, RecursionError):
        return None  # sympy's own "cannot": not proven


def _const_ball(expr):
    """Enclosure of a constant sympy expression (e.g. 2*pi) at the working precision."""
    return compile_exprs([expr]).ball(arb(0))[0]


# ----------------------------------------------------------------------------- periodicity
@dataclass(frozen=True)
class PeriodResult(StepResult):
    """Periodicity (the motion reduces "for all t" to one period).  ``period`` is the exact
    sympy period proven (HOLDS), ``agent``/``component`` locate a refutation, ``noise`` is True
    when the only refutation is a float-noise-level mismatch of a float period."""

    period: Any = None  # the proven exact period (a sympy constant)
    agent: int | None = None
    component: int | None = None
    mismatch: float | None = None
    noise: bool = False


def period_candidates(declared) -> list:
    """Exact candidates for a declared period: a sympy constant as is; for a float, the rational
    multiples of pi and the rationals with denominators <= EXPR_PERIOD_MAX_DENOMINATOR within
    EXPR_PERIOD_CANDIDATE_RTOL of it, then the float's exact binary value.  A motion periodic with
    ANY of them is periodic (the later steps use that exact period)."""
    import sympy

    if isinstance(declared, sympy.Basic):
        return [declared]
    x = float(declared)
    out = []
    for scale in (math.pi, 1.0):
        r = Fraction(x / scale).limit_denominator(EXPR_PERIOD_MAX_DENOMINATOR)
        if r > 0 and abs(float(r) * scale - x) <= EXPR_PERIOD_CANDIDATE_RTOL * x:
            c = sympy.Rational(r.numerator, r.denominator) * (sympy.pi if scale != 1.0 else 1)
            if c not in out:
                out.append(c)
    exact = sympy.Rational(*Fraction(x).as_integer_ratio())
    if exact not in out:
        out.append(exact)
    return out


def _describe_period(p) -> str:
    return str(p).replace(" ", "")


def _refute_shift(comp: Any, P, p_float: float, budget: WorkBudget):
    """Search t in [0, K P] (floats) for the largest |f(t+P) - f(t)|, then prove it by balls.
    Returns (k, t, |mismatch| lower bound, relative size) or None."""
    n = EXPR_PERIOD_SEARCH_PERIODS * EXPR_PERIOD_SEARCH_POINTS
    ts = np.linspace(0.0, EXPR_PERIOD_SEARCH_PERIODS * p_float, n + 1)
    a = comp.floats(ts)
    b = comp.floats(ts + p_float)
    p_ball = _const_ball(P)
    best = None
    with precision(_BITS):
        for k in range(comp.n_out):
            d = np.abs(b[k] - a[k])
            scale = 1.0 + np.maximum(np.abs(a[k]), np.abs(b[k]))
            rel = np.where(np.isfinite(d / scale), d / scale, -1.0)
            order = np.argsort(rel)[::-1][:6]
            for idx in [0, *order.tolist()]:
                if budget.tick():
                    return best
                tb = arb(float(ts[idx]))
                fa = comp.ball(tb)[k]
                fb = comp.ball(tb + p_ball)[k]
                if not (fa.is_finite() and fb.is_finite()):
                    continue
                diff = fb - fa
                if diff.contains(0):
                    continue
                mis = float(diff.abs_lower().mid())
                size = mis / (1.0 + max(abs(float(fa.mid())), abs(float(fb.mid()))))
                if best is None or size > best[3]:
                    best = (k, float(ts[idx]), mis, size)
    return best


def _shift_is_zero(f, P, budget: WorkBudget) -> bool:
    """f(t + P) - f(t) == 0 proven symbolically (identities only; False = not proven)."""
    import sympy

    t = _t()
    d = f.subs(t, t + P) - f
    if d == 0:
        return True

    def attempt(d):
        e = sympy.expand(d.rewrite(sympy.exp), power_exp=False)
        if e == 0:
            return True
        return sympy.simplify(e) == 0

    return _symbolic(attempt, budget, d, size=d) is True


def prove_period(
    components: Sequence[Sequence], declared, *, budget: WorkBudget, agents: Sequence[int] | None = None
) -> PeriodResult:
    """Decide f(t + P) = f(t) for every component f of every agent (``components[k]`` the three
    parsed components of the k-th agent, ids in ``agents``) for the declared period (a float, or
    an exact sympy constant such as 2*pi).

    HOLDS (EXACT) when one candidate of :func:`period_candidates` is proven for every component;
    FAILS (VALIDATED: a ball excludes 0) with agent, component and t when every candidate is
    refuted and the declared one by more than float noise; else UNDECIDED."""
    agents = list(agents) if agents is not None else list(range(1, len(components) + 1))
    flat = [f for comps in components for f in comps]
    where = [(agents[k], q) for k, comps in enumerate(components) for q in range(len(comps))]
    cands = period_candidates(declared)
    try:
        comp = compile_exprs(flat)
    except NotImplementedError:  # e.g. Abs from an even root: no ball refutation, proofs still run
        comp = None
    dec = f"{float(declared):.6g}" if not hasattr(declared, "free_symbols") else str(declared)
    refuted = {}
    for P in cands:
        p_float = float(P)
        pending = [k for k, f in enumerate(flat) if not _shift_is_zero_quick(f, P)]
        if not pending:
            return _period_holds(P, declared, dec)
        ref = (
            _refute_shift(_sub(comp, flat, pending), P, p_float, budget)
            if comp is not None
            else None
        )
        if ref is not None:
            k, tt, mis, size = ref
            refuted[P] = (pending[k], tt, mis, size)
            continue
        if all(_shift_is_zero(flat[k], P, budget) for k in pending):
            return _period_holds(P, declared, dec)
    if len(refuted) == len(cands):
        k, tt, mis, size = refuted[cands[-1] if not hasattr(declared, "free_symbols") else cands[0]]
        worst = max(refuted.values(), key=lambda r: r[3])
        # a declared period written with a constant such as pi (e.g. "2*pi") is its only
        # candidate and its ball refutation is rigorous at any size; only the tiny mismatch of a
        # number (a float, or a rational that may be a float's exact value) reads as noise
        symbolic = hasattr(declared, "free_symbols") and not declared.is_Rational
        if worst[3] > EXPR_PERIOD_NOISE_RTOL or (symbolic and not declared.is_Float):
            k, tt, mis, size = worst
            a, q = where[k]
            return PeriodResult(
                "periodicity", Status.FAILS, Evidence.VALIDATED,
                f"not periodic with period {dec}: agent {a} component {q} differs by "
                f"{mis:.3g} between t = {tt:.6g} and t + period (ball arithmetic)",
                tt, mis, None, a, q, mis, False,
            )  # fmt: skip
        a, q = where[k]
        return PeriodResult(
            "periodicity", Status.UNDECIDED, Evidence.VALIDATED,
            f"period {dec} is a float: mismatch {mis:.2g} at t = {tt:.6g} (float noise); "
            'write the exact period, e.g. period = "2*pi"',
            tt, mis, None, a, q, mis, True,
        )  # fmt: skip
    return PeriodResult(
        "periodicity", Status.UNDECIDED, Evidence.NUMERIC,
        f"period {dec}: neither proven symbolically nor refuted on "
        f"{EXPR_PERIOD_SEARCH_PERIODS} periods within the budget",
    )  # fmt: skip


def _shift_is_zero_quick(f, P) -> bool:
    t = _t()
    return f.subs(t, t + P) - f == 0


def _sub(comp, flat, idx):
    return compile_exprs([flat[k] for k in idx]) if len(idx) != len(flat) else comp


def _period_holds(P, declared, dec: str) -> PeriodResult:
    text = _describe_period(P)
    note = "" if hasattr(declared, "free_symbols") or text == dec else f" (declared {dec})"
    return PeriodResult(
        "periodicity", Status.HOLDS, Evidence.EXACT,
        f"period {text} proven symbolically{note}: f(t + P) - f(t) = 0 for every component",
        None, float(P), P,
    )  # fmt: skip


# ----------------------------------------------------------------------------- the cover
@dataclass
class _Cover:
    """Cells [P a, P b] of [0, P] (a, b dyadic Fractions), the period P as a ball."""

    P: Any  # a sympy constant
    p_ball: Any  # an arb
    cells: list = field(default_factory=list)

    def ball(self, a: Fraction, b: Fraction):
        lo = self.p_ball * arb(fmpq(a.numerator, a.denominator))
        hi = self.p_ball * arb(fmpq(b.numerator, b.denominator))
        return lo.union(hi)

    def point(self, a: Fraction):
        return self.p_ball * arb(fmpq(a.numerator, a.denominator))


def _norm_ball(xs):
    s = arb(0)
    for x in xs:
        s = s + _ipow(x, 2)
    if not s.is_finite():
        return arb.nan()
    return s.nonnegative_part().sqrt() if s.lower() <= 0 else s.sqrt()


@dataclass(frozen=True)
class BoundsResult:
    """Assumption 1 over one proven period: ``bounded`` (sup ||v*||, sup ||u*|| finite) and
    ``bearings`` (every ||p_ij*|| bounded away from 0).  ``vmax``/``umax`` map agent id to a
    rigorous upper bound, ``dmin`` maps edge (i, j) to a rigorous lower bound of ||p_ij*||."""

    bounded: StepResult
    bearings: StepResult
    vmax: dict
    umax: dict
    dmin: dict
    cells: int
    evmax: dict = field(default_factory=dict)  # edge (i, j) -> sup ||v_ij*|| (rigorous)

    def derivative_bound(self, edges: Sequence[tuple[int, int]]) -> float:
        """Proven sup_t ||d/dt sum_j pi_{g_ij*(t)}||_2 over these edges: ||d/dt pi_g|| = ||g'||
        <= ||v_ij*|| / ||p_ij*|| (g' is orthogonal to g), summed (inf when not bounded)."""
        total = 0.0
        for e in edges:
            d, v = self.dmin.get(e, 0.0), self.evmax.get(e, math.inf)
            if not (d > 0 and math.isfinite(v)):
                return math.inf
            total += v / d
        return math.nextafter(total * (1 + 1e-12), math.inf)


def undecided_bounds(why: str, edges) -> BoundsResult:
    """Both Assumption-1 steps undecided (named), no bounds: the callers fall back to samples."""
    return BoundsResult(
        StepResult("bounded v*, u*", Status.UNDECIDED, Evidence.NUMERIC, why),
        StepResult("bearings defined", Status.UNDECIDED, Evidence.NUMERIC, why),
        {}, {}, {e: 0.0 for e in edges}, 0,
    )  # fmt: skip


def prove_bounds(
    components: Sequence[Sequence],
    edges: Sequence[tuple[int, int]],
    period,
    *,
    budget: WorkBudget,
    agents: Sequence[int] | None = None,
) -> BoundsResult:
    """Adaptive cover of [0, P] (P the exact proven period): rigorous sup ||v_i*||, sup ||u_i*||
    per agent and a rigorous lower bound of ||p_ij*|| per edge (i, j) (agent ids; ``components``
    in the order of ``agents``).  By periodicity the bounds hold for all t (Assumption 1)."""
    import sympy

    t = _t()
    agents = list(agents) if agents is not None else list(range(1, len(components) + 1))
    pos = {a: k for k, a in enumerate(agents)}
    n = len(agents)
    exprs = []
    for comps in components:
        exprs += [sympy.diff(c, t) for c in comps]
    for comps in components:
        exprs += [sympy.diff(c, t, 2) for c in comps]
    for i, j in edges:  # not expanded: a multinomial power would expand without a time limit
        exprs += [components[pos[j]][q] - components[pos[i]][q] for q in range(3)]
    ne = len(edges)
    exprs += [sympy.diff(c, t) for c in exprs[6 * n : 6 * n + 3 * ne]]  # v_ij*
    # p_i* itself must be enclosed finitely on every cell too: a jump (atan(tan t)) can cancel in
    # every p_ij* and vanish from v* after sympy's simplification (red team, issue #16)
    exprs += [c for comps in components for c in comps]
    try:
        comp = compile_exprs(exprs)
    except NotImplementedError as exc:  # a node outside the ball evaluator's language
        why = f"undecided: no ball evaluator for {exc}"
        return undecided_bounds(why, edges)
    n_obj = 3 * n + 2 * ne
    is_max = [True] * (2 * n) + [False] * ne + [True] * ne + [True] * n
    p_ball = _const_ball(period)
    cover = _Cover(period, p_ball)

    def objectives(x):
        vals = comp.ball(x)
        out = []
        for k in range(2 * n):
            out.append(upper(_norm_ball(vals[3 * k : 3 * k + 3])))
        for e in range(ne):
            off = 6 * n + 3 * e
            out.append(lower(_norm_ball(vals[off : off + 3])))
        for e in range(ne):
            off = 6 * n + 3 * ne + 3 * e
            out.append(upper(_norm_ball(vals[off : off + 3])))
        for k in range(n):
            off = 6 * n + 6 * ne + 3 * k
            out.append(upper(_norm_ball(vals[off : off + 3])))
        return out

    # targets: attained values (floats on samples) that the cover must approach
    ts = np.linspace(0.0, float(period), 4097)
    fv = comp.floats(ts)
    target = []
    for k in range(2 * n):
        target.append(float(np.nanmax(np.linalg.norm(np.array(fv[3 * k : 3 * k + 3]), axis=0))))
    for e in range(ne):
        off = 6 * n + 3 * e
        target.append(float(np.nanmin(np.linalg.norm(np.array(fv[off : off + 3]), axis=0))))
    for e in range(ne):
        off = 6 * n + 3 * ne + 3 * e
        target.append(float(np.nanmax(np.linalg.norm(np.array(fv[off : off + 3]), axis=0))))
    for k in range(n):
        off = 6 * n + 6 * ne + 3 * k
        target.append(float(np.nanmax(np.linalg.norm(np.array(fv[off : off + 3]), axis=0))))

    def fine(vals) -> bool:
        for k in range(n_obj):
            v, g = vals[k], target[k]
            if not math.isfinite(v):
                return False
            if is_max[k] and v > g * (1 + EXPR_BOUND_RTOL) + EXPR_BOUND_RTOL * 1e-3:
                return False
            if not is_max[k] and v < g * (1 - EXPR_BOUND_RTOL):
                return False
        return True

    n0 = EXPR_COVER_INITIAL_CELLS
    work = [(Fraction(k, n0), Fraction(k + 1, n0)) for k in range(n0)]
    done: list = []  # (a, b, vals)
    stuck: list = []  # cells at the pole width or left when the budget ended
    total = n0
    min_w = Fraction(1, 2**40) if EXPR_POLE_WIDTH <= 0 else Fraction(EXPR_POLE_WIDTH).limit_denominator(2**50)
    with precision(64):
        while work:
            a, b = work.pop()
            vals = objectives(cover.ball(a, b))
            out_of_budget = budget.tick() or total >= EXPR_COVER_MAX_CELLS
            if fine(vals) or (out_of_budget and all(math.isfinite(v) for v in vals)):
                done.append((a, b, vals))
            elif out_of_budget or b - a <= min_w:
                stuck.append((a, b, vals))
            else:
                m = (a + b) / 2
                work += [(a, m), (m, b)]
                total += 1
    cells = len(done) + len(stuck)
    allv = [c[2] for c in done + stuck]
    vmax = {a: max(v[k] for v in allv) for k, a in enumerate(agents)}
    umax = {a: max(v[n + k] for v in allv) for k, a in enumerate(agents)}
    dmin = {e: min(v[2 * n + q] for v in allv) for q, e in enumerate(edges)}
    evmax = {e: max(v[2 * n + ne + q] for v in allv) for q, e in enumerate(edges)}
    p_txt = _describe_period(period)
    unbounded = [
        c
        for c in stuck
        if not all(math.isfinite(v) for v in c[2][: 2 * n] + c[2][2 * n + 2 * ne :])
    ]
    if unbounded:
        bounded = _pole(unbounded, components, agents, cover, budget, p_txt)
    else:
        bounded = StepResult(
            "bounded v*, u*", Status.HOLDS, Evidence.VALIDATED,
            f"sup ||v*|| <= {max(vmax.values()):.4g}, sup ||u*|| <= {max(umax.values()):.4g} "
            f"(ball arithmetic on a cover of one period {p_txt}, {cells} cells)",
            None, max(max(vmax.values()), max(umax.values())),
        )  # fmt: skip
    bad = [e for e, d in dmin.items() if not d > 0]
    if not bad:
        dm = min(dmin.values()) if dmin else math.inf
        bearings = StepResult(
            "bearings defined", Status.HOLDS, Evidence.VALIDATED,
            f"min ||p_ij*(t)|| >= {dm:.4g} over one period {p_txt} (ball arithmetic, "
            f"{cells} cells): every g_ij* is defined for all t",
            None, dm,
        )  # fmt: skip
    else:
        bearings = _vanish(bad[0], edges, components, pos, cover, done + stuck, n, budget)
    return BoundsResult(bounded, bearings, vmax, umax, dmin, cells, evmax)


def _exact_time(t_float: float, width: float):
    """Exact candidates (rational multiples of pi, rationals; denominators <= 64) within
    ``width`` of t, smallest denominators first."""
    import sympy

    out = []
    for q in range(1, EXPR_PERIOD_MAX_DENOMINATOR + 1):
        for scale in (math.pi, 1.0):
            lo = math.ceil((t_float - width) * q / scale - 1e-9)
            hi = math.floor((t_float + width) * q / scale + 1e-9)
            for k in range(lo, min(hi, lo + 3) + 1):
                c = sympy.Rational(k, q) * (sympy.pi if scale != 1.0 else 1)
                if c not in out:
                    out.append(c)
        if len(out) > 12:
            break
    return out


def _narrow(fn, lo: float, hi: float, budget: WorkBudget) -> tuple[float, float]:
    """Locate the minimiser of the float function ``fn`` (array -> array) on [lo, hi] by
    repeated sampling (locating only: the proof is the exact check at the candidate)."""
    for _ in range(12):
        if hi - lo < 1e-10 or budget.tick():
            break
        xs = np.linspace(lo, hi, 201)
        v = np.where(np.isfinite(fn(xs)), fn(xs), -np.inf)
        k = int(np.argmin(v))
        step = (hi - lo) / 200
        lo, hi = max(lo, xs[k] - 2 * step), min(hi, xs[k] + 2 * step)
    return lo, hi


def _pole(stuck, components, agents, cover, budget: WorkBudget, p_txt) -> StepResult:
    import sympy

    t = _t()
    a, b, _ = stuck[0]
    tm = float(cover.point((a + b) / 2).mid())
    width = float(cover.P) * float(b - a)
    for cand in _exact_time(tm, width):
        for k, comps in enumerate(components):
            for q, f in enumerate(comps):
                for target in (f, sympy.diff(f, t)):
                    lims = [
                        _symbolic(lambda d: sympy.limit(target, t, cand, d), budget, d, size=target)
                        for d in ("+", "-")
                    ]
                    if any(lim in (sympy.oo, -sympy.oo, sympy.zoo) for lim in lims):
                        return StepResult(
                            "bounded v*, u*", Status.FAILS, Evidence.EXACT,
                            f"Assumption 1 fails: unbounded desired trajectory: agent {agents[k]} "
                            f"component {q} -> infinity as t -> {cand} = {float(cand):.6g} "
                            "(sympy.limit)",
                            float(cand),
                        )  # fmt: skip
    return StepResult(
        "bounded v*, u*", Status.UNDECIDED, Evidence.VALIDATED,
        f"no finite enclosure of v*, u* near t = {tm:.6g} within the cover's budget (possible "
        f"pole; one period {p_txt})",
        tm,
    )  # fmt: skip


def _vanish(edge, edges, components, pos, cover, cells, n, budget: WorkBudget) -> StepResult:
    import sympy

    t = _t()
    e = list(edges).index(edge)
    i, j = edge
    worst = min(cells, key=lambda c: c[2][2 * n + e] if math.isfinite(c[2][2 * n + e]) else -1)
    a, b, _ = worst
    tm = float(cover.point((a + b) / 2).mid())
    width = float(cover.P) * float(b - a)
    diff = [components[pos[j]][q] - components[pos[i]][q] for q in range(3)]
    try:
        comp = compile_exprs(diff)
    except NotImplementedError:
        return StepResult(
            "bearings defined", Status.UNDECIDED, Evidence.NUMERIC,
            f"||p_{i}{j}*(t)|| not bounded away from 0 near t = {tm:.6g}", tm,
        )  # fmt: skip
    lo0 = float(cover.point(a).mid())
    lo, hi = _narrow(
        lambda x: np.linalg.norm(np.array(comp.floats(x)), axis=0), lo0, lo0 + width, budget
    )
    tm = float((lo + hi) / 2)
    width = max(hi - lo, 1e-6 * (1 + abs(tm)))  # floats resolve a double zero to ~1e-8 only
    def roots():  # exact zeros of one nonzero component near tm (e.g. t = acos(3/10))
        d0 = next((d for d in diff if d != 0), None)
        if d0 is None:
            return []
        near = sympy.Interval(sympy.Rational(lo) - 1, sympy.Rational(hi) + 1)
        sol = sympy.solveset(d0, t, near)
        return list(sol) if isinstance(sol, sympy.FiniteSet) else []

    found = _symbolic(roots, budget, size=sympy.Add(*diff)) or []
    for cand in [*_exact_time(tm, width), *found]:
        zero = _symbolic(
            lambda: all(sympy.simplify(d.subs(t, cand)) == 0 for d in diff), budget,
            size=sympy.Add(*diff),
        )
        if zero:
            return StepResult(
                "bearings defined", Status.FAILS, Evidence.EXACT,
                f"p_{i}{j}*(t) = 0 at t = {cand} = {float(cand):.6g} (exact): the desired "
                f"bearing g_{i}{j}* is undefined (Assumption 1)",
                float(cand),
            )  # fmt: skip
    return StepResult(
        "bearings defined", Status.UNDECIDED, Evidence.VALIDATED,
        f"||p_{i}{j}*(t)|| not bounded away from 0 near t = {tm:.6g} (ball arithmetic; "
        "not shown to vanish exactly)",
        tm,
    )  # fmt: skip


# ----------------------------------------------------------------------------- PE level
@dataclass(frozen=True)
class PEProof(StepResult):
    """Rigorous PE level of one follower (Definition 1): ``value`` = mu_lower (a proven lower
    bound of mu_i(T) for all window starts when ``status`` is HOLDS), ``dbound`` a proven bound
    of sup_t ||d/dt sum_j pi_{g_ij*(t)}||_2 (<= sum_j ||v_ij*|| / ||p_ij*||), ``cells`` the grid
    of the last attempt and ``argmin_t`` the start of the worst window."""

    dbound: float | None = None
    cells: int = 0
    argmin_t: float | None = None


def _mid_float(x) -> float:
    return float(x.mid())


def _pd_ball(M, ell: float) -> bool:
    """M - ell I positive definite, proven: LDL^T (Sylvester) of the float matrix M in ball
    arithmetic (the entries and ell are exact floats; every pivot ball certainly > 0)."""
    from .validated.lyapunov import is_positive_definite

    n = len(M)
    A = [[arb(float(M[i][j])) - (arb(ell) if i == j else 0) for j in range(n)] for i in range(n)]
    with precision(128):
        return bool(is_positive_definite(A))


def _lmin_float(B) -> tuple[float, float]:
    """(lambda_min of the midpoint, Frobenius norm of the radii) in floats: only to choose the
    grid; the proof is :func:`_lmin_lower_box`."""
    Mf = np.array([[_mid_float(B[a][b]) for b in range(3)] for a in range(3)])
    Rf = np.array([[float(B[a][b].rad()) for b in range(3)] for a in range(3)])
    if not (np.all(np.isfinite(Mf)) and np.all(np.isfinite(Rf))):
        return -math.inf, math.inf
    return float(np.linalg.eigvalsh(0.5 * (Mf + Mf.T))[0]), float(np.linalg.norm(Rf))


def _lmin_lower_box(B) -> tuple[float, float]:
    """(proven lower bound, float estimate) of lambda_min over the symmetric 3x3 ball matrix B:
    lambda_min(M) - ||B - M||_F with M the float midpoint (Weyl), lambda_min(M) >= ell proven by
    the LDL^T of M - ell I in ball arithmetic."""
    Mf = np.array([[_mid_float(B[a][b]) for b in range(3)] for a in range(3)])
    Mf = 0.5 * (Mf + Mf.T)
    rad = arb(0)
    for a in range(3):
        for b in range(3):
            rad = rad + _ipow(B[a][b] - arb(float(Mf[a, b])), 2)
    r = upper(arb(rad.upper()).sqrt()) if rad.is_finite() else math.inf  # sum of squares >= 0
    if not (math.isfinite(r) and np.all(np.isfinite(Mf))):
        return -math.inf, math.nan
    lam = float(np.linalg.eigvalsh(Mf)[0])
    if not math.isfinite(lam):
        return -math.inf, lam
    ell = lam - 1e-12 * (1 + abs(lam))
    for _ in range(8):
        if _pd_ball(Mf, ell):
            return lower(arb(ell) - arb(r)), lam  # rounded down
        ell -= 1e-8 * (1 + abs(ell))
    return -math.inf, lam


def prove_pe_level(
    edge_exprs: Sequence[Sequence],
    period,
    window: float,
    *,
    budget: WorkBudget,
    max_cells: int | None = None,
) -> PEProof:
    """Rigorous lower bound of mu_i(T) = inf_s lambda_min((1/T) int_s^{s+T} sum_j pi_{g_ij*})
    (Definition 1 [def:pe of matrix]) for the relative positions ``edge_exprs`` (one 3-tuple of
    sympy expressions p_ij*(t) per neighbour j) of a motion with the proven exact ``period``.

    Cells of width h = P/N: int_cell F in h F(c) +/- (h^2/4) sup_cell ||F'|| entrywise, with the
    proven ||F'|| <= sum_j ||v_ij*|| / ||p_ij*|| over the cell's enclosure.  For a start s in
    [s_k, s_k + h] the window [s, s + T] contains the W - 1 cells after cell k (W = floor(T/h))
    and F >= 0, so A(s) >= (1/T) sum of those cells: one rigorous matrix per grid start; the
    window average is P-periodic in s, so N starts cover all s.  The grid is doubled until the
    bound is positive, the cell cap or the end of the work budget."""
    import sympy

    t = _t()
    m = len(edge_exprs)
    exprs = [c for e in edge_exprs for c in e]  # not expanded (a multinomial power would hang)
    exprs += [sympy.diff(c, t) for c in exprs[:]]
    p_txt = _describe_period(period)
    try:
        comp = compile_exprs(exprs)
    except NotImplementedError as exc:
        return PEProof(
            "PE level", Status.UNDECIDED, Evidence.NUMERIC, f"undecided: no ball evaluator for {exc}"
        )
    p_ball = _const_ball(period)
    T = to_fraction(window)  # the exact binary value of the float window
    t_ball = arb(fmpq(T.numerator, T.denominator))
    cap = max_cells or EXPR_PE_MAX_CELLS
    N = EXPR_PE_INITIAL_CELLS
    best: PEProof | None = None
    last_positive: PEProof | None = None  # a proven level kept while the grid is refined
    dbound = math.inf
    eye = [[arb(1) if a == b else arb(0) for b in range(3)] for a in range(3)]
    while cap >= N:
        h = p_ball / N
        W = int(math.floor(window / (float(period) / N) * (1 - 1e-12)))
        while W >= 2 and not (h * W <= t_ball):  # W cells must fit in the window, proven
            W -= 1
        if W < 2:
            N *= 2
            continue
        cells = []
        lsup = 0.0
        timed_out = False
        with precision(64):
            for k in range(N):
                if budget.tick():
                    timed_out = True
                    break
                cell = (p_ball * k / N).union(p_ball * (k + 1) / N)
                mid = p_ball * (2 * k + 1) / (2 * N)
                enc = comp.ball(cell)
                pt = comp.ball(mid)
                L = arb(0)
                F = [[arb(0)] * 3 for _ in range(3)]
                for e in range(m):
                    pe_ = enc[3 * e : 3 * e + 3]
                    ve = enc[3 * m + 3 * e : 3 * m + 3 * e + 3]
                    L = L + _norm_ball(ve) / _norm_ball(pe_) if _norm_ball(pe_) > 0 else arb.nan()
                    p = pt[3 * e : 3 * e + 3]
                    r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
                    F = [[F[a][b] + eye[a][b] - p[a] * p[b] / r2 for b in range(3)] for a in range(3)]
                lu = upper(L) if L.is_finite() else math.inf
                lsup = max(lsup, lu)
                err = (h * h / 4) * arb(lu) if math.isfinite(lu) else arb.nan()
                cells.append([[F[a][b] * h + arb(0, upper(err) if err.is_finite() else math.inf) for b in range(3)] for a in range(3)])
        if timed_out:
            break
        dbound = min(dbound, lsup)
        if not math.isfinite(lsup):
            if N >= 4 * EXPR_PE_INITIAL_CELLS:  # a pole or a vanishing p_ij*: no grid helps
                break
            N *= 2
            continue
        # prefix sums (ball matrices) over N + W cells (the integrand is P-periodic: a window
        # longer than the period wraps around), then the W - 1 cells after each start
        pre = [[[arb(0)] * 3 for _ in range(3)]]
        for k in range(N + W):
            c = cells[k % N]
            last = pre[-1]
            pre.append([[last[a][b] + c[a][b] for b in range(3)] for a in range(3)])
        mats, fl = [], []
        for k in range(N):
            lo_, hi_ = pre[k + 1], pre[k + W]
            B = [[(hi_[a][b] - lo_[a][b]) / t_ball for b in range(3)] for a in range(3)]
            mats.append([[B[max(a, b)][min(a, b)] for b in range(3)] for a in range(3)])
            fl.append(_lmin_float(mats[-1]))
        est_min = min(e for e, _ in fl)
        mu_float = min(e - r for e, r in fl)
        accept = mu_float > 0 and (mu_float >= (1 - EXPR_PE_RTOL) * est_min or cap < 2 * N)
        worst = (-math.inf, 0.0, int(np.argmin([e - r for e, r in fl])))
        if accept or (mu_float > 0 and last_positive is None):
            worst = (math.inf, 0.0, 0)  # the proof: every window start, in ball arithmetic
            for k in range(N):
                if budget.tick():
                    timed_out = True
                    break
                lo, est = _lmin_lower_box(mats[k])
                if lo < worst[0]:
                    worst = (lo, est, k)
            if timed_out:
                break
        mu, _, k = worst
        s_k = float(period) * k / N
        best = PEProof(
            "PE level", Status.HOLDS if mu > 0 else Status.UNDECIDED, Evidence.VALIDATED,
            f"mu >= {mu:.4g} proven for all window starts (T = {window:.4g} s; {N} cells of one "
            f"period {p_txt}; ||d/dt sum pi_g|| <= {lsup:.3g})",
            s_k, mu, dbound, N, s_k,
        )  # fmt: skip
        if mu > 0 and (mu >= (1 - EXPR_PE_RTOL) * est_min or cap < 2 * N):
            return best
        if mu > 0:
            last_positive = best
        if est_min <= 0 and lsup * float(period) / N < 1e-6:
            break  # the level itself is ~0: refining cannot make it positive
        # the error is ~ (3/4) L h (radius, Frobenius) + 2 m h / T (cells left out): a grid
        # that could reach the float estimate needs h below est / (that rate); beyond the cap
        # refining is hopeless, so stop now rather than spend the budget
        if est_min > 0:
            need = float(period) * (0.75 * lsup + 2 * m / window) / est_min
            # a grid of `need` cells costs ~2 need work units (cells, then window checks)
            if need > cap or 2 * need > budget.remaining():
                N = min(2 * cap, max(2 * N, int(need)))
                break
        N *= 2
    if last_positive is not None:
        return last_positive
    why = (
        f"the motion varies too fast for the cover (derivative bound L = {dbound:.3g}) within "
        f"the budget (~{N} cells of one period {p_txt} needed, cap {cap}, or the work budget spent)"
    )
    if best is not None and best.value is not None and best.value > -math.inf:
        why = f"mu >= {best.value:.3g} only (not > 0): " + why
    return PEProof(
        "PE level", Status.UNDECIDED, Evidence.VALIDATED, why,
        best.argmin_t if best else None, best.value if best else None,
        dbound if math.isfinite(dbound) else None, min(N, cap), best.argmin_t if best else None,
    )  # fmt: skip
